"""The accuracy protocol's quick subset: windows with matching keytimes, and numbers in range."""

from __future__ import annotations

from pathlib import Path

import pytest

from motionrecon.accuracy import Condition, _clusters, matching_windows, run_pairing
from motionrecon.keytimes import load_keytimes

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


def test_matching_windows_hold_the_same_events() -> None:
    a = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json")
    b = load_keytimes(DATA / "cmu_10_05_soccer_kick.keytimes.json")
    impact = lambda k: next(t for g in k.groups.values()  # noqa: E731
                            for t, e in zip(g.times, g.events) if e == "impact")
    (a0, a1), (b0, b1) = matching_windows(a, b, impact(a), impact(b), 6.67, 3.63)
    wa, wb = a.window(a0, a1), b.window(b0, b1)
    assert [c[2] for c in _clusters(wa)] == [c[2] for c in _clusters(wb)]
    assert any(e == "impact" for g in wa.groups.values() for e in g.events)
    assert a0 < impact(a) < a1 and b0 < impact(b) < b1


@pytest.mark.parametrize("pairing", [("cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "impact", 0, 0),
                                     ("cmu_01_01_forward_jumps", "cmu_01_01_forward_jumps", "takeoff", 0, 2)])
def test_quick_suite_numbers_land_in_their_ranges(pairing) -> None:
    r = run_pairing(DATA, *pairing, condition=Condition())
    rows = r["rows"]
    ours = rows["spacing 1"]
    # The reconstruction beats the timewarped reference (by less for the hops, whose
    # reference is another hop of the same take) and the solve without the prior.
    assert ours["mpjpe_mm"] < (0.8 if pairing[2] == "impact" else 0.9) * rows["timewarped"]["mpjpe_mm"]
    assert ours["mpjpe_mm"] < rows["no prior"]["mpjpe_mm"]
    assert ours["pa_mpjpe_mm"] <= ours["mpjpe_mm"]
    assert 5.0 < ours["mpjpe_mm"] < 60.0 and ours["pa_mpjpe_mm"] < 40.0
    assert ours["foot_skating_mm"] < 2.0 and ours["penetration_mm"] < 5.0
    assert ours["eq13"]["mean"] < 3.0 * r["noise_floor"]
    if pairing[2] == "takeoff":
        for g in ours["flight_gravity"]:
            assert g == pytest.approx(9.81, rel=0.1)


def test_detector_style_features_with_virtual_points_reconstruct_as_well() -> None:
    r = run_pairing(DATA, "cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "impact",
                    condition=Condition(style="body25"), baselines=False)
    ours = r["rows"]["spacing 1"]
    assert ours["mpjpe_mm"] < 60.0 and ours["eq13"]["mean"] < 3.0 * r["noise_floor"]


def test_no_foot_goes_below_the_ground() -> None:
    # BODY_25-style features on hops 2 -> 4 put an ankle 5 cm below the ground before the
    # root stage lifted such frames (docs/reconstruct.md).
    r = run_pairing(DATA, "cmu_01_01_forward_jumps", "cmu_01_01_forward_jumps", "takeoff", 2, 4,
                    condition=Condition(style="body25"), baselines=False)
    assert r["rows"]["spacing 1"]["penetration_mm"] < 1.0
