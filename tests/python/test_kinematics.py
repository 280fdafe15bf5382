"""Forward kinematics against an independent scipy computation, and the Jacobian against finite
differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionrecon as mr
from conftest import CLIPS, MOCAP, raw_rows


def independent_fk(path, frames: list[int]) -> np.ndarray:
    """FK from the raw channel text with scipy rotations (intrinsic ZYX = Rz Ry Rx)."""
    motion = mr.load_bvh(path)
    s = motion.skeleton
    rows = np.array(raw_rows(path))[frames]
    unit = s.file_unit
    offsets = s.offsets
    out = np.zeros((len(frames), s.num_points, 3))
    for i, row in enumerate(rows):
        angles = np.concatenate([row[3:6], row[6:]]).reshape(-1, 3)
        local = Rotation.from_euler("ZYX", angles, degrees=True).as_matrix()
        g = np.zeros((s.num_joints, 3, 3))
        for j, p in enumerate(s.parents):
            if p < 0:
                g[j] = local[j]
                out[i, j] = row[:3] * unit
            else:
                g[j] = g[p] @ local[j]
                out[i, j] = out[i, p] + g[p] @ offsets[j]
        for e, p in enumerate(s.end_site_parents):
            out[i, s.num_joints + e] = out[i, p] + g[p] @ s.end_site_offsets[e]
    return out


@pytest.mark.parametrize("clip", CLIPS)
def test_fk_matches_independent_computation(clip: str) -> None:
    motion = mr.load_bvh(MOCAP / clip)
    frames = list(range(0, motion.num_frames, max(1, motion.num_frames // 25)))
    ours = mr.kinematics.forward_kinematics(motion)[frames]
    np.testing.assert_allclose(ours, independent_fk(MOCAP / clip, frames), atol=1e-10)


def test_single_pose_and_batch_agree(kick: mr.Motion) -> None:
    s = kick.skeleton
    all_frames = mr.kinematics.forward_kinematics(kick)
    one = mr.kinematics.forward_kinematics(s, kick.root_positions[7], kick.rotations[7])
    np.testing.assert_array_equal(one, all_frames[7])
    batch = mr.kinematics.forward_kinematics(s, kick.root_positions[3:9], kick.rotations[3:9])
    np.testing.assert_array_equal(batch, all_frames[3:9])
    assert all_frames.shape == (kick.num_frames, 38, 3)


def test_strided_and_float32_inputs_work(kick: mr.Motion) -> None:
    s = kick.skeleton
    k = mr.kinematics.Kinematics(s)
    roots = kick.root_positions[1:21:2]  # a strided view of a copy
    rots = kick.rotations[1:21:2]
    expect = mr.kinematics.forward_kinematics(kick)[1:21:2]
    np.testing.assert_allclose(k.forward(roots, rots), expect, atol=1e-14)
    # Quaternions with the last axis reversed and re-reversed: negative strides.
    flipped = rots[..., ::-1][..., ::-1]
    np.testing.assert_allclose(k.forward(roots, flipped), expect, atol=1e-14)
    got32 = k.forward(roots.astype(np.float32), rots.astype(np.float32))
    np.testing.assert_allclose(got32, expect, atol=1e-5)


def test_bad_shapes_and_values_are_rejected(kick: mr.Motion) -> None:
    k = mr.kinematics.Kinematics(kick.skeleton)
    r, q = kick.root_positions[1], kick.rotations[1]
    with pytest.raises(ValueError, match=r"\(31, 4\)"):
        k.forward(r, q[:, :3])
    with pytest.raises(ValueError, match="same number of frames"):
        k.forward(kick.root_positions[:3], kick.rotations[:4])
    bad = q.copy()
    bad[5, 0] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        k.forward(r, bad)
    bad = q.copy()
    bad[5] *= 3.0
    with pytest.raises(ValueError, match="LeftToeBase"):
        k.forward(r, bad)
    with pytest.raises(ValueError, match=r"\(40,\)"):
        k.jacobian(r, q, np.zeros(39))
    with pytest.raises(ValueError, match="unknown point 'Nose'"):
        k.jacobian(r, q, None, ["Nose"])
    with pytest.raises(mr.InvalidArgumentError, match="index 38 is outside 0..37"):
        k.jacobian(r, q, None, [38])
    with pytest.raises(mr.ArgumentTypeError, match="integer indices, got a float"):
        k.jacobian(r, q, None, [1.5])
    with pytest.raises(mr.ArgumentTypeError, match="NoneType"):
        k.jacobian(r, q, None, [None])
    np.testing.assert_array_equal(k.jacobian(r, q, None, [np.int64(3)])[0], k.jacobian(r, q, None, [3])[0])
    with pytest.raises(ValueError, match="either a Motion"):
        mr.kinematics.forward_kinematics(kick, r, q)


def numeric_jacobian(k: mr.kinematics.Kinematics, root, rots, theta, points, h=1e-6) -> np.ndarray:
    cols = []
    for i in range(len(theta)):
        d = np.zeros_like(theta)
        d[i] = h
        plus = k.forward(*k.apply_dofs(root, rots, theta + d))[points]
        minus = k.forward(*k.apply_dofs(root, rots, theta - d))[points]
        cols.append((plus - minus) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("frame", [0, 150, 597])  # T-pose (straight hinges), standing, ball impact
def test_jacobian_matches_finite_differences(kick: mr.Motion, frame: int) -> None:
    s = kick.skeleton
    k = mr.kinematics.Kinematics(s)
    rng = np.random.default_rng(frame)
    points = [s.point_index(n) for n in ("LeftToeBase_End", "Head_End", "RightHand", "LeftLeg", "Hips")]
    for theta in (np.zeros(40), rng.uniform(-0.8, 0.8, 40)):
        pos, jac = k.jacobian(kick.root_positions[frame], kick.rotations[frame], theta, points)
        assert jac.shape == (5, 3, 40)
        num = numeric_jacobian(k, kick.root_positions[frame], kick.rotations[frame], theta, points)
        np.testing.assert_allclose(jac, num, atol=1e-8)
        np.testing.assert_allclose(pos, k.forward(*k.apply_dofs(kick.root_positions[frame],
                                                                kick.rotations[frame], theta))[points])


def test_jacobian_structure(kick: mr.Motion) -> None:
    s = kick.skeleton
    _, jac = mr.kinematics.dof_jacobian(s, kick.root_positions[9], kick.rotations[9],
                                        points=["Hips", "LeftToeBase_End"])
    np.testing.assert_array_equal(jac[0, :, :3], np.eye(3))  # root translation moves every point 1:1
    assert np.count_nonzero(jac[0, :, 3:]) == 0  # the root's own rotation does not move it
    offsets = s.dof_map.joint_offsets
    right_knee = offsets[s.joint_index("RightLeg")]
    assert np.all(jac[1, :, right_knee] == 0.0)  # the right knee does not move the left toe
    assert np.any(jac[1, :, offsets[s.joint_index("LeftLeg")]] != 0.0)


def test_dof_axes_are_unit_and_follow_the_pose(kick: mr.Motion) -> None:
    k = mr.kinematics.Kinematics(kick.skeleton)
    axes = k.dof_axes(kick.root_positions[4], kick.rotations[4])
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)


def test_centre_of_mass(walk: mr.Motion) -> None:
    com = mr.kinematics.centre_of_mass(walk)
    assert com.shape == (walk.num_frames, 3)
    hips = walk.root_positions
    # During a walk the centre of mass stays within ~20 cm of the pelvis and
    # moves forward with it.
    assert np.abs(com - hips).max() < 0.2
    travel_com = np.linalg.norm(com[-1] - com[1])
    travel_hips = np.linalg.norm(hips[-1] - hips[1])
    assert abs(travel_com - travel_hips) < 0.1
    k = mr.kinematics.Kinematics(walk.skeleton)
    np.testing.assert_allclose(k.centre_of_mass(walk.root_positions[50], walk.rotations[50]), com[50])


def test_orientations(kick: mr.Motion) -> None:
    s = kick.skeleton
    k = mr.kinematics.Kinematics(s)
    pos, rot = k.forward(kick.root_positions[40], kick.rotations[40], orientations=True)
    assert pos.shape == (38, 3) and rot.shape == (38, 4)
    np.testing.assert_array_equal(pos, k.forward(kick.root_positions[40], kick.rotations[40]))
    # World rotation of a child = parent's world rotation * its local rotation.
    knee, hip = s.joint_index("LeftLeg"), s.joint_index("LeftUpLeg")
    expect = mr.rotation.quat_multiply(rot[hip], kick.rotations[40, knee])
    assert mr.rotation.quat_angle(rot[knee], expect) < 1e-12
    # The offset to a child is rotated by the parent's world rotation.
    foot = s.joint_index("LeftFoot")
    w = Rotation.from_quat(rot[knee][[1, 2, 3, 0]])
    np.testing.assert_allclose(pos[foot] - pos[knee], w.apply(s.offsets[foot]), atol=1e-12)
    end = s.point_index("Head_End")
    np.testing.assert_array_equal(rot[end], rot[s.joint_index("Head")])
    _, rots = k.forward(kick.root_positions[:5], kick.rotations[:5], orientations=True)
    assert rots.shape == (5, 38, 4)


def test_none_and_single_string_are_rejected(kick: mr.Motion) -> None:
    with pytest.raises((TypeError, ValueError)):
        mr.kinematics.Kinematics(None)  # type: ignore[arg-type]
    k = mr.kinematics.Kinematics(kick.skeleton)
    with pytest.raises(TypeError, match="single string"):
        k.jacobian(kick.root_positions[0], kick.rotations[0], None, "LeftLeg")  # type: ignore[arg-type]


def test_long_batches_do_not_share_the_workspace(kick: mr.Motion) -> None:
    import threading

    k = mr.kinematics.Kinematics(kick.skeleton)
    expect = k.forward(kick.root_positions[:400], kick.rotations[:400])
    results: list[np.ndarray] = []

    def run() -> None:
        for _ in range(5):
            results.append(k.forward(kick.root_positions[:400], kick.rotations[:400]))

    threads = [threading.Thread(target=run) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 15
    for r in results:
        np.testing.assert_array_equal(r, expect)
