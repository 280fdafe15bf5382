"""The motionrecon skeleton as a Pinocchio model (for side-by-side benchmarks).

The 40-DOF map becomes: the root as a translation joint (3, world axes) followed
by a spherical joint (3), a spherical joint for every other ball joint, and a
revolute joint about the hinge axis for knees and elbows. The base pose lives in
the model: the translation joint sits at the base root position, every joint
frame carries its base rotation, and joints without DOF are folded into the
fixed placements of their DOF-carrying descendants. So the neutral
configuration is the base pose and ``pin.integrate(model, neutral, theta)`` is
exactly our ``base (+) theta`` (root + t, q_base * exp(B theta)): Pinocchio's
tangent vector v is our theta, in the same order, and ``dIntegrate(..., ARG1)``
is the derivative with respect to theta. With ``free_flyer=True`` the root is
the usual free flyer at the origin instead (one joint fewer), whose
configuration holds the root's world position and rotation; its integrate is
the SE(3) exponential, which couples translation and rotation and so is not our
parametrisation: that model serves the rows that start from a configuration.
Every point (joints and End Sites, 38 on the CMU skeleton) is an operational
frame.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import motionrecon as mr


def _rot(q_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = q_wxyz
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


class PinocchioSkeleton:
    def __init__(self, skeleton: mr.Skeleton, base_root: np.ndarray, base_rotations: np.ndarray,
                 free_flyer: bool = False) -> None:
        self.skeleton = skeleton
        self.base_root, self.base_rotations = np.asarray(base_root, float), np.asarray(base_rotations, float)
        dm = skeleton.dof_map
        if not dm.root_translation or dm.joint_dofs[0] != 3:
            raise ValueError("the root must carry translation and 3 rotational DOF")
        model = pin.Model()
        # attach[j] = (pinocchio joint id, placement of joint j's frame in that joint's frame)
        attach: list[tuple[int, pin.SE3]] = []
        self.kinds: list[tuple[int, str]] = []  # (our joint, kind) in Pinocchio joint order
        for j, parent in enumerate(skeleton.parents):
            k = dm.joint_dofs[j]
            if parent < 0 and free_flyer:
                jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(),
                                     skeleton.joint_names[j])
                attach.append((jid, pin.SE3.Identity()))
                self.kinds.append((j, "free"))
                continue
            if parent < 0:
                tid = model.addJoint(0, pin.JointModelTranslation(), pin.SE3(np.eye(3), self.base_root),
                                     skeleton.joint_names[j] + "_translation")
                pid, frame = tid, pin.SE3(_rot(base_rotations[j]), np.zeros(3))
                self.kinds.append((j, "translation"))
            else:
                pid, m_parent = attach[parent]
                origin = m_parent * pin.SE3(np.eye(3), skeleton.offsets[j])
                frame = origin * pin.SE3(_rot(base_rotations[j]), np.zeros(3))
            if k == 0:
                attach.append((pid, frame))
                continue
            if k == 3 and np.allclose(dm.axes(j), np.eye(3)):
                joint, kind = pin.JointModelSpherical(), "ball"
            elif k == 1:
                joint, kind = pin.JointModelRevoluteUnaligned(dm.axes(j)[0]), "hinge"
            else:
                raise ValueError(f"joint {skeleton.joint_names[j]}: only ball and hinge joints are mapped")
            attach.append((model.addJoint(pid, joint, frame, skeleton.joint_names[j]), pin.SE3.Identity()))
            self.kinds.append((j, kind))
        self.frame_ids: list[int] = []
        for p, name in enumerate(skeleton.point_names):
            if p == 0:
                jid, placement = attach[0]
            elif p < skeleton.num_joints:
                jid, m_parent = attach[skeleton.parents[p]]
                placement = m_parent * pin.SE3(np.eye(3), skeleton.offsets[p])
            else:
                e = p - skeleton.num_joints
                jid, m_parent = attach[skeleton.end_site_parents[e]]
                placement = m_parent * pin.SE3(np.eye(3), skeleton.end_site_offsets[e])
            self.frame_ids.append(model.addFrame(pin.Frame(name, jid, placement, pin.FrameType.OP_FRAME)))
        if model.nv != dm.num_dofs:
            raise ValueError(f"the model has {model.nv} velocity DOF, the DOF map {dm.num_dofs}")
        self.model = model
        self.data = model.createData()
        self.neutral = pin.neutral(model)

    def configuration(self, theta: np.ndarray) -> np.ndarray:
        """Pinocchio q of base (+) theta, built by hand (quaternions stored x, y, z, w there); without
        a free flyer it equals ``pin.integrate(model, neutral, theta)``."""
        dm = self.skeleton.dof_map
        offsets = dm.joint_offsets
        q: list[float] = []
        for j, kind in self.kinds:
            if kind == "free":
                rot = mr.rotation.quat_multiply(self.base_rotations[0],
                                                mr.rotation.quat_exp(dm.axes(0).T @ theta[3:6]))
                q += list(self.base_root + theta[:3]) + [rot[1], rot[2], rot[3], rot[0]]
            elif kind == "translation":
                q += list(theta[:3])
            elif kind == "ball":
                inc = mr.rotation.quat_exp(dm.axes(j).T @ theta[offsets[j] : offsets[j] + 3])
                q += [inc[1], inc[2], inc[3], inc[0]]
            else:
                q.append(theta[offsets[j]])
        return np.array(q)

    def point_positions(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return np.array([self.data.oMf[f].translation for f in self.frame_ids])
