"""Accuracy metrics on hand-made cases with known answers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.evaluate import align_rotation, eq13_summary, evaluate, similarity_align
from motionrecon.keytimes import KeytimeGroup, Keytimes

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def walk() -> mr.Motion:
    m = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    return m.slice(60, 300)


def rot_y(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def quat_of(r: np.ndarray) -> np.ndarray:
    w = np.sqrt(max(1e-12, 1 + np.trace(r))) / 2
    return np.array([w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w),
                     (r[1, 0] - r[0, 1]) / (4 * w)])


def moved(m: mr.Motion, roots: np.ndarray | None = None, rotations: np.ndarray | None = None) -> mr.Motion:
    return mr.Motion(m.skeleton, m.frame_time, m.root_positions if roots is None else roots,
                     m.rotations if rotations is None else rotations)


def test_a_motion_against_itself_scores_zero(walk: mr.Motion) -> None:
    e = evaluate(walk, walk)
    for name in ("mpjpe_mm", "mpjpe_features_mm", "pa_mpjpe_mm", "joint_angle_deg",
                 "acceleration_error_mm_s2", "root_error_mm"):
        assert getattr(e, name) == pytest.approx(0.0, abs=1e-6), name
    assert e.jitter_mm_s3 == pytest.approx(e.jitter_truth_mm_s3)


def test_one_rotation_and_a_shift_of_the_whole_clip_are_forgiven(walk: mr.Motion) -> None:
    r = rot_y(30.0)
    q = quat_of(r)
    rots = walk.rotations.copy()
    rots[:, 0] = mr.rotation.quat_multiply(np.broadcast_to(q, rots[:, 0].shape), rots[:, 0])
    turned = moved(walk, walk.root_positions @ r.T + np.array([1.0, 0.0, -2.0]), rots)
    e = evaluate(turned, walk)
    assert e.mpjpe_mm == pytest.approx(0.0, abs=1e-6)
    assert e.pa_mpjpe_mm == pytest.approx(0.0, abs=1e-6)
    assert e.root_error_mm == pytest.approx(0.0, abs=1e-6)
    # The root's own rotation is not a DOF joint angle.
    assert e.joint_angle_deg == pytest.approx(0.0, abs=1e-6)


def test_a_bent_joint_gives_its_angle(walk: mr.Motion) -> None:
    s = walk.skeleton
    j = s.joint_index("LeftForeArm")
    rots = walk.rotations.copy()
    bend = mr.rotation.quat_exp(np.array([np.radians(12.0), 0.0, 0.0]))
    rots[:, j] = mr.rotation.quat_multiply(rots[:, j], np.broadcast_to(bend, rots[:, j].shape))
    e = evaluate(moved(walk, rotations=rots), walk)
    dof_joints = [k for k in range(1, s.num_joints) if s.dof_map.joint_dofs[k] > 0]
    assert e.joint_angle_deg == pytest.approx(12.0 / len(dof_joints), rel=1e-6)
    assert e.mpjpe_mm > 0.0 and e.pa_mpjpe_mm > 0.0
    assert e.mpjpe_mm >= e.pa_mpjpe_mm - 1e-9


def test_penetration_and_skating_have_their_known_values(walk: mr.Motion) -> None:
    s = walk.skeleton
    pos = mr.kinematics.forward_kinematics(walk)
    feet = [s.point_index(n) for n in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")]
    drop = 0.2
    e = evaluate(moved(walk, roots=walk.root_positions - [0.0, drop, 0.0]), walk)
    assert e.penetration_mm == pytest.approx((drop - pos[:, feet, 1].min()) * 1000, rel=1e-9)
    # The whole body slides along x at 0.3 m/s while the left foot is "in contact" the whole clip.
    t = np.arange(walk.num_frames) * walk.frame_time
    sliding = moved(walk, roots=walk.root_positions + np.outer(0.3 * t, [1.0, 0.0, 0.0]))
    keys = Keytimes({"left_foot": KeytimeGroup(("LeftFoot",), (walk.duration,), ("off",))})
    e0 = evaluate(walk, walk, video_keytimes=keys)
    e1 = evaluate(sliding, walk, video_keytimes=keys)
    # The foot's own motion is still there; the slide adds 0.3 m/s * dt per frame along x.
    assert e1.foot_skating_mm > e0.foot_skating_mm
    lowest = s.point_index("LeftToeBase")
    steps = np.diff(pos[:, lowest][:, [0, 2]] + np.outer(0.3 * t, [1.0, 0.0])[:, :], axis=0)
    assert e1.foot_skating_mm == pytest.approx(np.linalg.norm(steps, axis=1).mean() * 1000, rel=0.05)


def test_alignment_helpers_remove_known_transforms() -> None:
    rng = np.random.default_rng(3)
    y = rng.normal(size=(20, 3))
    r = rot_y(40.0) @ np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    x = 2.5 * y @ r.T + np.array([0.3, -1.0, 2.0])
    assert np.allclose(similarity_align(x, y), y, atol=1e-12)
    assert np.allclose(align_rotation(y @ r.T, y), r.T, atol=1e-12)


def test_eq13_summary_in_pixels() -> None:
    conf = np.ones((3, 4))
    # 4 features each off by 2 px in x at 1920 wide: e = 4 * (2 / 960)^2.
    e = np.full(3, 4 * (2 / 960) ** 2)
    out = eq13_summary(e, conf, (1920, 1080))
    assert out["rms_px_mean"] == pytest.approx(2.0)
    assert out["mean"] == pytest.approx(e[0])
