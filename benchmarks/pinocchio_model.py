"""The motionrecon skeleton as a Pinocchio model (for side-by-side benchmarks).

The 40-DOF map becomes: a free-flyer root (translation + rotation, 6), a
spherical joint for every ball joint, a revolute joint about the hinge axis for
knees and elbows. Joints without DOF are folded into the fixed placements of
their DOF-carrying descendants, at the base pose's rotations, and every point
(joints and End Sites, 38 on the CMU skeleton) becomes an operational frame.
For a base pose and a DOF vector theta, ``configuration`` gives the Pinocchio
configuration q of base (+) theta, so both libraries evaluate the same pose.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import motionrecon as mr


def _rot(q_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = q_wxyz
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


class PinocchioSkeleton:
    def __init__(self, skeleton: mr.Skeleton, base_rotations: np.ndarray) -> None:
        self.skeleton = skeleton
        dm = skeleton.dof_map
        if not dm.root_translation or dm.joint_dofs[0] != 3:
            raise ValueError("the root must carry translation and 3 rotational DOF")
        model = pin.Model()
        # attach[j] = (pinocchio joint id, placement of joint j's frame in that joint's frame)
        attach: list[tuple[int, pin.SE3]] = []
        self.kinds: list[tuple[int, str]] = []  # (our joint, kind) in Pinocchio joint order
        for j, parent in enumerate(skeleton.parents):
            if parent < 0:
                jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), skeleton.joint_names[j])
                attach.append((jid, pin.SE3.Identity()))
                self.kinds.append((j, "free"))
                continue
            pid, m_parent = attach[parent]
            origin = m_parent * pin.SE3(np.eye(3), skeleton.offsets[j])
            frame = origin * pin.SE3(_rot(base_rotations[j]), np.zeros(3))
            k = dm.joint_dofs[j]
            if k == 0:
                attach.append((pid, frame))
            elif k == 3 and np.allclose(dm.axes(j), np.eye(3)):
                jid = model.addJoint(pid, pin.JointModelSpherical(), frame, skeleton.joint_names[j])
                attach.append((jid, pin.SE3.Identity()))
                self.kinds.append((j, "ball"))
            elif k == 1:
                jid = model.addJoint(pid, pin.JointModelRevoluteUnaligned(dm.axes(j)[0]), frame, skeleton.joint_names[j])
                attach.append((jid, pin.SE3.Identity()))
                self.kinds.append((j, "hinge"))
            else:
                raise ValueError(f"joint {skeleton.joint_names[j]}: only ball and hinge joints are mapped")
        self.frame_ids: list[int] = []
        for p, name in enumerate(skeleton.point_names):
            if p < skeleton.num_joints:
                parent = skeleton.parents[p]
                if parent < 0:
                    jid, placement = attach[0]
                else:
                    jid, m_parent = attach[parent]
                    placement = m_parent * pin.SE3(np.eye(3), skeleton.offsets[p])
            else:
                e = p - skeleton.num_joints
                jid, m_parent = attach[skeleton.end_site_parents[e]]
                placement = m_parent * pin.SE3(np.eye(3), skeleton.end_site_offsets[e])
            self.frame_ids.append(model.addFrame(pin.Frame(name, jid, placement, pin.FrameType.OP_FRAME)))
        self.model = model
        self.data = model.createData()
        self.base_rotations = base_rotations

    def configuration(self, base_root: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Pinocchio q for base (+) theta (quaternions stored x, y, z, w there)."""
        dm = self.skeleton.dof_map
        offsets = dm.joint_offsets
        q = []
        for j, kind in self.kinds:
            inc = mr.quat_exp(dm.axes(j).T @ theta[offsets[j] : offsets[j] + dm.joint_dofs[j]])
            if kind == "free":
                rot = mr.quat_multiply(self.base_rotations[0], inc)
                q += list(base_root + theta[:3]) + [rot[1], rot[2], rot[3], rot[0]]
            elif kind == "ball":
                q += [inc[1], inc[2], inc[3], inc[0]]
            else:
                q.append(theta[offsets[j]])
        return np.array(q)

    def point_positions(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return np.array([self.data.oMf[f].translation for f in self.frame_ids])
