"""The root stage (python/motionrecon/root.py, paper section 6): options, intervals, planted feet."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core
from motionrecon.keytimes import CMU_FEET, detect_foot_contacts
from motionrecon.root import RootOptions, estimate_root, flight_intervals, in_intervals

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.mark.parametrize("field, value", [("knot_spacing", 0.0), ("knot_spacing", float("nan")),
                                          ("ik_iterations", -1), ("ik_iterations", 2.5),
                                          ("ik_damping", -1e-3), ("ik_blend", float("inf")),
                                          ("ground_blend", 0.0), ("shift_spacing", 0.0),
                                          ("shift_spacing", float("inf"))])
def test_root_options_are_checked(field: str, value: object) -> None:
    with pytest.raises(mr.InvalidArgumentError, match=f"RootOptions.{field}"):
        replace(RootOptions(), **{field: value}).validate()
    RootOptions().validate()
    RootOptions(knot_spacing=0.05).validate()
    RootOptions(knot_spacing=np.float32(0.05), ik_iterations=np.int64(2)).validate()  # numpy scalars


def test_flights_are_the_interior_gaps_with_no_foot_down() -> None:
    contacts = {"left_foot": [(0.0, 1.0), (2.0, 3.0)], "right_foot": [(0.0, 1.2), (2.5, 3.0)]}
    assert flight_intervals(contacts, 3.0) == [(1.2, 2.0)]
    # A walk (some foot always down) has none; nor does a clip that ends in the air.
    assert flight_intervals({"left_foot": [(0.0, 1.0)], "right_foot": [(0.8, 2.0)]}, 2.0) == []
    assert flight_intervals({"left_foot": [(0.0, 1.0)], "right_foot": [(0.0, 0.9)]}, 2.0) == []
    times = np.array([0.0, 0.5, 1.0, 1.5])
    np.testing.assert_array_equal(in_intervals(times, [(0.5, 1.0)]), [False, True, True, False])


def _walk_with_a_drifting_root():
    walk = mr.load_bvh(DATA / "cmu_10_04_walk.bvh").slice(200, 440)  # two seconds at 120 Hz
    contacts = detect_foot_contacts(walk)
    times = np.arange(walk.num_frames) * walk.frame_time
    intervals = {}
    for foot, mask in contacts.items():
        edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
        intervals[foot] = [(times[a], times[b - 1]) for a, b in zip(edges[::2], edges[1::2])]
    # The root path as a monocular reconstruction might leave it: sideways drift and a bob.
    roots = walk.root_positions.copy()
    roots[:, 0] += 0.15 * np.sin(2.0 * times)
    roots[:, 1] += 0.03 * np.sin(9.0 * times)
    drifted = _core.Motion(walk.skeleton, walk.frame_time, roots, walk.rotations)
    return walk, drifted, intervals


def test_the_stance_feet_stay_put_and_above_the_ground() -> None:
    walk, drifted, intervals = _walk_with_a_drifting_root()
    feet = {f: spec["points"] for f, spec in CMU_FEET.items()}
    legs = {f: spec["joints"] for f, spec in CMU_FEET.items()}
    _, before = estimate_root(drifted, walk, feet, intervals, legs,
                              RootOptions(ik_iterations=0, ground=False))
    out, info = estimate_root(drifted, walk, feet, intervals, legs)
    assert info["flights"] == []
    for foot in feet:
        # The drift makes the planted feet slide by 10-17 cm; the root shift alone (no IK) leaves
        # 7-10 cm, since one shift cannot hold two feet whose drifts differ; with the stance-leg
        # IK the slide is under a millimetre.
        assert before["feet"][foot]["max_slide_m"] > 0.03, (foot, before["feet"][foot])
        assert info["feet"][foot]["max_slide_m"] < 0.002, (foot, info["feet"][foot])
    pos = mr.kinematics.forward_kinematics(out)
    foot_points = [walk.skeleton.point_index(p) for pts in feet.values() for p in pts]
    assert pos[:, foot_points, 1].min() >= -1e-9  # nothing below the ground
    assert out.num_frames == walk.num_frames
    with pytest.raises(mr.InvalidArgumentError, match="ground_blend"):
        estimate_root(drifted, walk, feet, intervals, legs, RootOptions(ground_blend=-1.0))
