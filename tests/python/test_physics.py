"""The physical checks (motionrecon.physics) on motions made to move at known speeds."""

from __future__ import annotations

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.physics import PhysicsLimits, check_physics


def _moving(walk: mr.Motion, speed: float, seconds: float = 1.0, fps: float = 120.0) -> mr.Motion:
    """The walk's first pose, its root carried along x at ``speed`` m/s."""
    n = int(seconds * fps) + 1
    t = np.arange(n) / fps
    roots = np.stack([speed * t, np.full(n, 0.9), np.zeros(n)], axis=1)
    rotations = np.repeat(walk.rotations[:1], n, axis=0)
    return mr.Motion(walk.skeleton, 1.0 / fps, roots, rotations)


def _check(motion: mr.Motion, reference: mr.Motion | None = None):
    cameras = np.zeros((31, 6))  # 30 Hz video, a still camera
    return check_physics(motion, cameras, 30.0, {}, {}, 5.0,
                         reference_roots=None if reference is None else reference.root_positions)


def test_the_root_speed_limit_is_the_references_kind_of_motion(walk) -> None:
    # 3.4 m/s (CMU 10_05's kicker at his fastest) is flagged against the plain 3 m/s limit, but
    # not when the reference moves that fast too: the limit is then 1.5 times the reference's.
    fast = _moving(walk, 3.4)
    alone = _check(fast)
    assert alone.root_speed.max() == pytest.approx(3.4)
    assert alone.root_speed_limit == PhysicsLimits.root_speed
    assert any("root moves at 3.4 m/s" in f and "limit 3)" in f for f in alone.flags), alone.flags
    beside = _check(fast, reference=_moving(walk, 3.4))
    assert beside.root_speed_limit == pytest.approx(1.5 * 3.4)
    assert not beside.flags, beside.flags
    assert beside.as_dict()["root_speed_m_s"]["limit"] == pytest.approx(5.1)
    # The summary (report.md's physical checks) names a limit the reference raised, so that a
    # speed over 3 m/s left unflagged is explained; the plain limit is not repeated.
    assert "root speed at most 3.40 m/s (limit 5.10, from the reference's own fastest);" in beside.summary()
    assert "root speed at most 3.40 m/s;" in alone.summary()
    # Faster than half as fast again as the reference: flagged, naming the limit it broke.
    racing = _check(_moving(walk, 5.5), reference=_moving(walk, 3.4))
    assert any("root moves at 5.5 m/s" in f and "limit 5.1)" in f for f in racing.flags), racing.flags
    # A slow reference leaves the plain limit: a walk's 1.4 m/s does not lower it.
    walking = _check(_moving(walk, 2.9), reference=_moving(walk, 1.4))
    assert walking.root_speed_limit == PhysicsLimits.root_speed and not walking.flags
    assert "from the reference" not in walking.summary()


def test_feature_aspect_reads_a_stretch_of_the_image() -> None:
    # Features that are the prediction stretched 2x in x and 0.5x in y: 4; unstretched: 1;
    # too few frames or points: None.
    from motionrecon.physics import feature_aspect

    rng = np.random.default_rng(0)
    pred = rng.normal(size=(10, 8, 2)) * 0.2
    conf = np.ones((10, 8))
    assert feature_aspect(pred * 3.0 + 1.0, conf, pred) == pytest.approx(1.0)
    assert feature_aspect(pred * np.array([2.0, 0.5]), conf, pred) == pytest.approx(4.0)
    conf[:, 3:] = 0.0  # (5 points a frame: too few)
    assert feature_aspect(pred, conf, pred) is None
    assert feature_aspect(pred[:4], np.ones((4, 8)), pred[:4]) is None
