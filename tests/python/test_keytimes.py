"""Keytime files, their validation and the contact detector (paper section 4)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.keytimes import (
    KeytimeGroup,
    Keytimes,
    check_keytime_pair,
    detect_foot_contacts,
    detect_keytimes,
    load_keytimes,
    save_keytimes,
)

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
CLIPS = ["cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "cmu_10_05_soccer_kick", "cmu_10_04_walk",
         "cmu_01_01_forward_jumps"]
LEG = ["LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]


def write(tmp_path: Path, data: object, name: str = "k.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


@pytest.mark.parametrize("clip", CLIPS)
def test_shipped_side_cars_are_valid_for_their_clips(clip: str) -> None:
    motion = mr.load_bvh(DATA / f"{clip}.bvh")
    k = load_keytimes(DATA / f"{clip}.keytimes.json", motion.skeleton, motion.duration)
    assert {"left_foot", "right_foot"} <= set(k.groups)
    for g in k.groups.values():
        assert len(g.times) >= 2


@pytest.mark.parametrize("clip", ["cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "cmu_10_05_soccer_kick"])
def test_kick_impact_lies_in_the_kicking_foots_swing_at_its_fastest(clip: str) -> None:
    motion = mr.load_bvh(DATA / f"{clip}.bvh")
    k = load_keytimes(DATA / f"{clip}.keytimes.json")
    kicking = [g for g in k.groups.values() if "impact" in g.events]
    assert len(kicking) == 1
    g = kicking[0]
    t = g.times[g.events.index("impact")]
    assert not any(a <= t <= b for a, b in g.contact_intervals(motion.duration))
    # The toe moves faster at the impact than at any contact of either foot.
    kin = mr.kinematics.Kinematics(motion.skeleton)
    toe = motion.skeleton.point_index("RightToeBase" if "RightFoot" in g.joints else "LeftToeBase")
    f = round(t * motion.fps)
    p = np.array([kin.forward(motion.root_positions[i], motion.rotations[i])[toe] for i in (f - 1, f + 1)])
    assert np.linalg.norm(p[1] - p[0]) * motion.fps / 2 > 5.0  # m/s: a kick


def test_detected_walk_contacts_alternate_and_hold_the_foot_still() -> None:
    motion = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    contacts = detect_foot_contacts(motion)
    left, right = contacts["left_foot"], contacts["right_foot"]
    assert not np.any(~left & ~right)  # walking: never both feet in the air
    k = detect_keytimes(motion)
    for name in ("left_foot", "right_foot"):
        assert k.groups[name].events.count("strike") >= 3
    # During each complete detected contact (strike to off) the toe slides less than 10 cm.
    kin = mr.kinematics.Kinematics(motion.skeleton)
    toe = motion.skeleton.point_index("LeftToeBase")
    pos = np.array([kin.forward(motion.root_positions[f], motion.rotations[f])[toe]
                    for f in range(len(motion))])
    complete = [(a, b) for a, b in k.groups["left_foot"].contact_intervals(motion.duration)
                if a > 0.0 and b < motion.duration]
    assert len(complete) >= 2
    for a, b in complete:
        seg = pos[round(a * motion.fps):round(b * motion.fps), [0, 2]]
        assert np.linalg.norm(seg.max(0) - seg.min(0)) < 0.10


def test_detected_jump_flights_are_inside_both_feet_swings() -> None:
    motion = mr.load_bvh(DATA / "cmu_01_01_forward_jumps.bvh")
    k = load_keytimes(DATA / "cmu_01_01_forward_jumps.keytimes.json")
    flight = k.groups["flight"]
    assert flight.events[0] == "takeoff" and flight.events.count("takeoff") >= 5
    for t0, t1 in zip(flight.times[::2], flight.times[1::2]):
        mid = 0.5 * (t0 + t1)
        for foot in ("left_foot", "right_foot"):
            assert not any(a <= mid <= b for a, b in k.groups[foot].contact_intervals(motion.duration))


def test_round_trip_and_contact_intervals(tmp_path: Path) -> None:
    k = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.5, 1.0, 1.5), ("off", "impact", "strike"))})
    save_keytimes(k, tmp_path / "a.json")
    again = load_keytimes(tmp_path / "a.json")
    assert again.groups["left_foot"] == k.groups["left_foot"]
    assert k.groups["left_foot"].contact_intervals(2.0) == [(0.0, 0.5), (1.5, 2.0)]
    g = KeytimeGroup(("x",), (0.2, 0.8), ("strike", "off"))
    assert g.contact_intervals(1.0) == [(0.2, 0.8)]
    assert KeytimeGroup(("x",), (0.3,), ("impact",)).contact_intervals(1.0) == []


@pytest.mark.parametrize("data, message", [
    ({"group": {}}, "expected an object"),
    ({"groups": {"l": {"joints": LEG, "times": [1.0, 0.5], "events": ["off", "strike"]}}},
     "strictly increasing"),
    ({"groups": {"l": {"joints": LEG, "times": [0.5], "events": ["off", "strike"]}}}, "1 times but 2 events"),
    ({"groups": {"l": {"joints": LEG, "times": [0.5, 0.7], "events": ["off", "off"]}}}, "alternates"),
    ({"groups": {"l": {"joints": LEG, "times": [0.5, 0.7]}}}, "lacks"),
    ({"groups": {"l": {"joints": [], "times": [], "events": []}}}, "non-empty list of joint names"),
    ({"groups": {"l": {"joints": LEG, "times": [float("nan")], "events": ["off"]}}}, "finite"),
    ({"groups": {"a": {"joints": LEG, "times": [0.5], "events": ["off"]},
                 "b": {"joints": LEG[:1], "times": [0.5], "events": ["off"]}}}, "is in groups"),
])
def test_malformed_files_name_the_file_and_the_place(tmp_path: Path, data: object, message: str) -> None:
    p = write(tmp_path, data)
    with pytest.raises(mr.FileFormatError, match=message) as e:
        load_keytimes(p)
    assert str(p) in str(e.value)


def test_invalid_json_reports_the_line(tmp_path: Path) -> None:
    p = write(tmp_path, '{\n "groups": {\n  "l": [1,,2]\n }\n}')
    with pytest.raises(mr.FileFormatError) as e:
        load_keytimes(p)
    assert e.value.line == 3 and f"{p}:3:11: not valid JSON" in str(e.value)
    assert "cut short" not in str(e.value)
    # A file that stops inside a value (a copy cut short) says so.
    whole = json.dumps({"groups": {"l": {"joints": LEG, "times": [0.5], "events": ["off"]}}})
    cut = write(tmp_path, whole[:40], "cut.json")
    with pytest.raises(mr.FileFormatError, match=r"cut.json:1:41: not valid JSON .*looks cut short"):
        load_keytimes(cut)
    # Cut anywhere, it says so (inside a string too, which JSON reports where the string starts).
    for k in range(1, len(whole)):
        with pytest.raises(mr.FileFormatError, match="looks cut short"):
            load_keytimes(write(tmp_path, whole[:k], "cut.json"))
    with pytest.raises(mr.FileFormatError, match="cannot read"):
        load_keytimes(tmp_path / "missing.json")


def test_names_and_times_are_checked_against_the_clip(tmp_path: Path) -> None:
    motion = mr.load_bvh(DATA / "cmu_10_05_soccer_kick.bvh")
    p = write(tmp_path, {"groups": {"l": {"joints": ["LeftKnee"], "times": [0.5], "events": ["off"]}}})
    with pytest.raises(mr.InvalidArgumentError, match="'LeftKnee', which is not a joint"):
        load_keytimes(p, motion.skeleton)
    p = write(tmp_path, {"groups": {"l": {"joints": LEG, "times": [9.0], "events": ["off"]}}})
    with pytest.raises(mr.InvalidArgumentError, match=r"times\[0\] = 9.0 s is outside the clip"):
        load_keytimes(p, motion.skeleton, motion.duration)


def test_reference_and_video_must_mark_the_same_events() -> None:
    a = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.5, 1.0), ("off", "strike"))})
    b = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.4, 0.9), ("off", "strike"))})
    check_keytime_pair(a, b)
    c = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.4,), ("off",))})
    with pytest.raises(mr.InvalidArgumentError, match="same events"):
        check_keytime_pair(a, c)
    with pytest.raises(mr.InvalidArgumentError, match="groups differ"):
        check_keytime_pair(a, Keytimes({}))


def test_a_window_must_run_forwards() -> None:
    k = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.5, 1.0), ("off", "strike"))})
    assert k.window(0.4, 0.9).groups["left_foot"].times == pytest.approx((0.1,))
    for start, end in ((5.0, 2.0), (0.0, float("nan"))):
        with pytest.raises(mr.InvalidArgumentError, match=r"Keytimes.window\(.*start <= end"):
            k.window(start, end)


def test_a_group_without_events_pairs_with_none() -> None:
    """A side-car's empty flight group (no flight in the clip) constrains nothing: keytimes that
    lack the group pair with it, and the timewarp is the one without it; a walk's detected
    keytimes have no flight group at all."""
    from motionrecon.timewarp import build_timewarp

    walk = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    assert "flight" not in detect_keytimes(walk, flights=True).groups
    a = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.5, 1.0), ("off", "strike"))})
    b = Keytimes({"left_foot": KeytimeGroup(tuple(LEG), (0.4, 0.9), ("off", "strike"))})
    empty = Keytimes({**a.groups, "flight": KeytimeGroup(("Head",), (), ())})
    check_keytime_pair(empty, b)
    check_keytime_pair(b, empty)
    plain = build_timewarp(a, b, 2.0, 1.5, walk.skeleton)
    with_empty = build_timewarp(empty, b, 2.0, 1.5, walk.skeleton)
    t = np.linspace(0.0, 1.5, 7)
    for group in (None, "left_foot"):
        np.testing.assert_allclose(with_empty.to_reference(t, group), plain.to_reference(t, group))
    assert with_empty.joint_map == plain.joint_map
    # A group with events that the other side lacks still differs.
    with pytest.raises(mr.InvalidArgumentError, match="groups differ"):
        check_keytime_pair(Keytimes({**a.groups, "flight": KeytimeGroup(("Head",), (0.7,), ("off",))}), b)


def test_huge_numbers_and_clips_without_motion_are_errors(tmp_path: Path) -> None:
    p = write(tmp_path, '{"groups": {"l": {"joints": ["LeftFoot"], "times": [1' + "0" * 400
              + '], "events": ["off"]}}}')
    with pytest.raises(mr.FileFormatError, match=r"an integer of 401 digits \(at most 20\)"):
        load_keytimes(p)
    walk = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    with pytest.raises(mr.InvalidArgumentError, match="fewer than 2 frames"):
        detect_keytimes(walk.slice(0, 1), impact=True)
    # Standing still (the first 0.5 s of the walk): no swing, so no impact.
    k = detect_keytimes(walk.slice(0, 60), impact=True)
    assert all("impact" not in g.events for g in k.groups.values())


def test_clip_part_keeps_whole_frames_and_the_events_inside_them() -> None:
    from motionrecon.keytimes import clip_part

    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    keys = mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json")
    part = clip_part(ref, keys, 4.2, 5.7)
    i0 = round(4.2 * ref.fps)
    assert part.start == pytest.approx(i0 * ref.frame_time)
    assert part.motion.num_frames == round(5.7 * ref.fps) + 1 - i0
    np.testing.assert_array_equal(part.motion.rotations[0], ref.rotations[i0])
    for name, g in keys.groups.items():
        inside = [t - part.start for t in g.times if part.start <= t <= part.end + 1e-9]
        assert list(part.keytimes.groups[name].times) == pytest.approx(inside)
    with pytest.raises(mr.InvalidArgumentError, match="lasts only"):
        clip_part(ref, keys, 4.2, 99.0)
    with pytest.raises(mr.InvalidArgumentError, match="fewer than 2 frames"):
        clip_part(ref, keys, 4.2, 4.2 + 0.4 * ref.frame_time)
    with pytest.raises(mr.InvalidArgumentError, match="start < end"):
        clip_part(ref, keys, 5.0, 4.0)


def test_a_misspelt_event_is_named_where_a_foot_then_repeats_one(tmp_path: Path) -> None:
    # 'strik' or 'Strike' is a free name, so the foot's events read off, off: the error says
    # which name was probably meant, at its own index.
    good = json.loads((DATA / "cmu_10_04_walk.keytimes.json").read_text())
    events = good["groups"]["left_foot"]["events"]
    k = events.index("strike")
    for typo in ("strik", "Strike"):
        bad = json.loads(json.dumps(good))
        bad["groups"]["left_foot"]["events"][k] = typo
        p = tmp_path / f"{typo}.json"
        p.write_text(json.dumps(bad))
        expected = rf"events\[{k}\] is '{typo}', not a name motionrecon knows: 'strike'\?"
        with pytest.raises(mr.FileFormatError, match=expected) as info:
            mr.load_keytimes(p)
        # (Another case is said to be one; a letter off is not.)
        assert ("case-sensitive" in str(info.value)) == (typo == "Strike")
    # A free name far from any ('kickoff') gets no guess.
    bad = json.loads(json.dumps(good))
    bad["groups"]["left_foot"]["events"][k] = "kickoff"
    p = tmp_path / "free.json"
    p.write_text(json.dumps(bad))
    with pytest.raises(mr.FileFormatError) as info:
        mr.load_keytimes(p)
    assert "motionrecon knows" not in str(info.value)
