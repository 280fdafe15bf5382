"""Keytime timewarping (eq. 1, Figs. 2-3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.keytimes import KeytimeGroup, Keytimes, load_keytimes
from motionrecon.timewarp import END_PACE_INTERVALS, END_PACE_RANGE, Timewarp, build_timewarp, end_paces

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
LEFT = ("LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
RIGHT = ("RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase")


@pytest.fixture(scope="module")
def kick() -> mr.Motion:
    return mr.load_bvh(DATA / "cmu_10_05_soccer_kick.bvh")


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (accurate near 0, unlike arccos of the dot)."""
    diff = np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    return 4.0 * np.arcsin(np.clip(diff / 2.0, 0.0, 1.0))


def pair(kick: mr.Motion) -> tuple[Keytimes, Keytimes]:
    ref = Keytimes({"left_foot": KeytimeGroup(LEFT, (0.85, 1.21, 1.91), ("off", "strike", "off")),
                    "right_foot": KeytimeGroup(RIGHT, (1.35, 2.05, 2.52), ("off", "strike", "impact"))})
    vid = Keytimes({"left_foot": KeytimeGroup(LEFT, (0.30, 0.70, 1.20), ("off", "strike", "off")),
                    "right_foot": KeytimeGroup(RIGHT, (0.80, 1.25, 1.55), ("off", "strike", "impact"))})
    return ref, vid


def test_every_keytime_lands_exactly_where_asked(kick: mr.Motion) -> None:
    ref, vid = pair(kick)
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton)
    names = kick.skeleton.joint_names
    for name, g in ref.groups.items():
        target = np.array(vid.groups[name].times)
        assert np.allclose(tw.to_video(np.array(g.times), name), target, atol=1e-12)
        assert np.allclose(tw.to_reference(target, name), g.times, atol=1e-12)
        warped = tw.apply(kick, target, 1 / 30)
        truth = kick.sample(np.array(g.times))[1]
        cols = [names.index(j) for j in g.joints]
        assert angle(warped.rotations[:, cols], truth[:, cols]).max() < 1e-9
    # With the paper's ends the clips' ends map onto each other for every map.
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton, ends="scale")
    for key in tw.knots:
        assert np.allclose(tw.to_reference(np.array([0.0, 2.0]), key), [0.0, kick.duration])


def test_the_ends_run_at_the_marked_parts_pace(kick: mr.Motion) -> None:
    ref, vid = pair(kick)
    # All keytimes by reference time: 0.85, 1.21, 1.35, 1.91, 2.05, 2.52 s at video 0.30, 0.70,
    # 0.80, 1.20, 1.25, 1.55 s; the pace over the two intervals next to each end.
    head, tail = (1.35 - 0.85) / (0.80 - 0.30), (2.52 - 1.91) / (1.55 - 1.20)
    assert END_PACE_INTERVALS == 2
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton)
    early = np.linspace(0.0, 0.30, 7)
    late = np.linspace(1.55, 2.0, 7)
    for key in tw.knots:
        v = tw.knots[key][1]
        first = tw.to_reference(np.array([0.30]), key)[0]  # where the map is at the first keytime
        last = tw.to_reference(np.array([1.55]), key)[0]  # and at the last (of all groups)
        np.testing.assert_allclose(np.diff(tw.to_reference(early, key)) / np.diff(early), head, rtol=1e-9)
        np.testing.assert_allclose(np.diff(tw.to_reference(late, key)) / np.diff(late), tail, rtol=1e-9)
        assert tw.to_reference(np.array([0.0]), key)[0] == pytest.approx(first - head * 0.30)
        assert tw.to_reference(np.array([2.0]), key)[0] == pytest.approx(last + tail * 0.45)
        assert np.all(np.diff(v) > 0) and v[0] == 0.0 and v[-1] == 2.0
    # The paper's ends play the same stretches 0.85 / 0.30 = 2.8x and (T_r - 2.52) / 0.45
    # times the reference's pace.
    scaled = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton, ends="scale")
    assert np.diff(scaled.to_reference(early, None))[0] / np.diff(early)[0] == pytest.approx(0.85 / 0.30)


def test_the_ends_pace_stays_near_the_marked_parts() -> None:
    # Three keytimes a video frame apart but 0.3 s apart in the reference: their intervals'
    # pace (15) is held to END_PACE_RANGE times the whole marked part's.
    r, v = [0.2, 0.5, 0.8, 2.5], [0.2, 0.22, 0.24, 2.4]
    whole = (2.5 - 0.2) / (2.4 - 0.2)
    head, tail = end_paces(r, v)
    assert head == pytest.approx(whole * END_PACE_RANGE)
    assert tail == pytest.approx((2.5 - 0.5) / (2.4 - 0.22))
    r, v = [0.2, 0.22, 0.24, 2.5], [0.2, 0.5, 0.8, 2.4]  # and at a fifteenth: held from below
    assert end_paces(r, v)[0] == pytest.approx((2.5 - 0.2) / (2.4 - 0.2) / END_PACE_RANGE)
    assert end_paces([0.2], [0.3]) is None and end_paces([0.2, 0.2], [0.3, 0.3]) is None


def test_both_ends_held_at_their_own_pace(kick: mr.Motion) -> None:
    # Keytimes (reference -> video) 0.1 -> 0.45, 0.7 -> 0.75, 1.3 -> 1.05, 1.5 -> 1.25 over a
    # 1.6 s reference and a 1.6 s video: over two intervals, head pace 2.0, tail 1.6.
    j = ("LeftUpLeg", "LeftLeg")
    ref = Keytimes({"left": KeytimeGroup(j, (0.1, 0.7, 1.3, 1.5), ("off", "strike", "off", "strike"))})
    vid = Keytimes({"left": KeytimeGroup(j, (0.45, 0.75, 1.05, 1.25), ("off", "strike", "off", "strike"))})
    head, tail = (1.3 - 0.1) / (1.05 - 0.45), (1.5 - 0.7) / (1.25 - 0.75)
    assert end_paces([0.1, 0.7, 1.3, 1.5], [0.45, 0.75, 1.05, 1.25]) == pytest.approx((head, tail))
    assert head != tail
    tw = build_timewarp(ref, vid, 1.6, 1.6, kick.skeleton)
    start, stop = 0.45 - 0.1 / head, 1.25 + (1.6 - 1.5) / tail  # where the reference runs
    t = np.array([0.0, start - 0.01, start, start + 0.05, 0.45, 1.25, stop - 0.05, stop, stop + 0.01, 1.6])
    want = [0.0, 0.0, 0.0, 0.05 * head, 0.1, 1.5, 1.6 - 0.05 * tail, 1.6, 1.6, 1.6]
    for key in ("left", None):
        np.testing.assert_allclose(tw.to_reference(t, key), want, atol=1e-12)


def test_awkward_keytimes_build_or_fail_as_with_the_papers_ends(kick: mr.Motion) -> None:
    j = ("LeftUpLeg", "LeftLeg")
    k = ("RightUpLeg", "RightLeg")
    # Three moments 0.06 s apart in the reference on one video frame (both feet off and a
    # take-off; every joint in a group, so no all-groups map is needed): no pace from them, the
    # whole marked part's instead.
    rest = tuple(n for n in kick.skeleton.joint_names if n not in j + k)
    ref = Keytimes({"left": KeytimeGroup(j, (1.00, 1.6), ("off", "strike")),
                    "right": KeytimeGroup(k, (1.06, 1.7), ("off", "strike")),
                    "flight": KeytimeGroup(rest, (1.12, 1.8), ("takeoff", "landing"))})
    vid = Keytimes({"left": KeytimeGroup(j, (0.52, 1.1), ("off", "strike")),
                    "right": KeytimeGroup(k, (0.52, 1.2), ("off", "strike")),
                    "flight": KeytimeGroup(rest, (0.52, 1.3), ("takeoff", "landing"))})
    assert end_paces([1.0, 1.06, 1.12, 1.6, 1.7, 1.8], [0.52] * 3 + [1.1, 1.2, 1.3]) == \
        pytest.approx(((1.8 - 1.0) / (1.3 - 0.52), 1.0))
    for ends in ("pace", "scale"):
        tw = build_timewarp(ref, vid, 2.0, 1.6, kick.skeleton, ends=ends)
        assert None not in tw.knots
        for name, g in ref.groups.items():
            got = tw.to_reference(np.array(vid.groups[name].times), name)
            np.testing.assert_allclose(got, g.times, atol=1e-12)
    # Groups in another order in the video than in the reference: the named error.
    ref = Keytimes({"left": KeytimeGroup(j, (1.0, 1.5), ("off", "strike")),
                    "right": KeytimeGroup(k, (2.0, 3.0), ("off", "strike"))})
    vid = Keytimes({"left": KeytimeGroup(j, (1.0, 2.0), ("off", "strike")),
                    "right": KeytimeGroup(k, (1.0, 3.0), ("off", "strike"))})
    for ends in ("pace", "scale"):
        with pytest.raises(mr.InvalidArgumentError, match="keeps the order of time"):
            build_timewarp(ref, vid, 3.5, 3.5, kick.skeleton, ends=ends)
    # A keytime a rounding step past the reference's end (validate allows 1e-9 s): held there.
    ref = Keytimes({"left": KeytimeGroup(j, (0.5, 1.0, 1.5 + 1e-12), ("off", "strike", "off"))})
    vid = Keytimes({"left": KeytimeGroup(j, (0.5, 1.0, 1.4), ("off", "strike", "off"))})
    tw = build_timewarp(ref, vid, 1.5, 1.8, kick.skeleton)
    assert tw.to_reference(np.array([1.4, 1.6, 1.8]), "left") == pytest.approx([1.5, 1.5, 1.5])
    # A group left without keytimes (a window of keytimes can do that) follows the all-groups
    # map, ends and all.
    ref = Keytimes({"left": KeytimeGroup(j, (0.6, 1.2), ("off", "strike")), "right": KeytimeGroup(k, (), ())})
    vid = Keytimes({"left": KeytimeGroup(j, (0.3, 0.9), ("off", "strike")), "right": KeytimeGroup(k, (), ())})
    tw = build_timewarp(ref, vid, 2.0, 1.4, kick.skeleton)
    t = np.linspace(0.0, 1.4, 15)
    np.testing.assert_allclose(tw.to_reference(t, "right"), tw.to_reference(t, None), atol=1e-12)
    assert tw.to_reference(np.array([0.0]), "right")[0] == pytest.approx(0.3)


def test_an_end_the_reference_has_no_more_for_holds_its_pose(kick: mr.Motion) -> None:
    ref, vid = pair(kick)
    # A reference that ends 0.1 s after its last keytime, a video that goes on 0.45 s.
    short = kick.slice(0, round(2.62 * kick.fps) + 1)
    tr = short.duration
    pace = (2.52 - 1.91) / (1.55 - 1.20)
    tw = build_timewarp(ref, vid, tr, 2.0, kick.skeleton)
    t = np.linspace(0.0, 2.0, 401)
    for key in tw.knots:
        r = tw.to_reference(t, key)
        assert np.all(np.diff(r) >= 0.0) and r[-1] == pytest.approx(tr)
        ends = tw.to_reference(np.array([1.55]), key)[0]
        held = t >= 1.55 + (tr - ends) / pace + 1e-9
        assert held.any() and np.all(r[held] == pytest.approx(tr))
    for name, g in ref.groups.items():  # every keytime still lands where asked
        got = tw.to_reference(np.array(vid.groups[name].times), name)
        np.testing.assert_allclose(got, g.times, atol=1e-12)
    warped = tw.apply(short, t[-3:], 1 / 200)
    assert angle(warped.rotations, short.rotations[-1][None]).max() < 1e-9
    # The start: a video whose first keytime comes 0.45 s in, a reference's 0.2 s in.
    j = ("LeftUpLeg", "LeftLeg")
    late = build_timewarp(Keytimes({"left": KeytimeGroup(j, (0.2, 1.2), ("off", "strike"))}),
                          Keytimes({"left": KeytimeGroup(j, (0.45, 1.45), ("off", "strike"))}),
                          2.0, 1.9, kick.skeleton)
    np.testing.assert_allclose(late.to_reference(np.array([0.0, 0.1, 0.25, 0.45, 1.45, 1.9]), "left"),
                               [0.0, 0.0, 0.0, 0.2, 1.2, 1.65], atol=1e-12)
    # held(): the video seconds each end holds a pose for (the longest over the maps).
    assert late.held() == pytest.approx((0.25, 0.0))
    hold_from = min(1.55 + (tr - tw.to_reference(np.array([1.55]), key)[0]) / pace for key in tw.knots)
    assert tw.held() == pytest.approx((0.0, 2.0 - hold_from)) and 0.0 < tw.held()[1] < 0.45
    # The paper's ends (Fig. 3b) map the clips' ends onto each other: nothing held.
    assert build_timewarp(ref, vid, tr, 2.0, kick.skeleton, ends="scale").held() == (0.0, 0.0)
    # A last keytime a rounding step below the reference's end (validate's 1e-9 s) holds as well.
    near = build_timewarp(Keytimes({"left": KeytimeGroup(j, (0.5, 1.5 - 1e-12), ("off", "strike"))}),
                          Keytimes({"left": KeytimeGroup(j, (0.5, 1.4), ("off", "strike"))}),
                          1.5, 1.8, kick.skeleton)
    assert near.held() == pytest.approx((0.5 - 0.5 * 0.9, 0.4))  # (the pace: 1 / 0.9 at both ends)
    # A refined warp (motionrecon.retime: dense knots, clipped to the reference) holds for the
    # whole run of knots at an end, and only the maps some joint follows count.
    dense = np.linspace(0.0, 1.8, 19)
    r = np.clip(dense - 0.25, 0.0, 1.2)
    refined = Timewarp(1.2, 1.8, {"left": (r, dense), None: (np.linspace(0.0, 1.2, 19), dense)},
                          tuple("left" for _ in kick.skeleton.joint_names))
    assert refined.held() == pytest.approx((0.2, 0.3))
    with pytest.raises(mr.InvalidArgumentError, match="ends must be 'pace' or 'scale'"):
        build_timewarp(ref, vid, tr, 2.0, kick.skeleton, ends="clip")


def test_without_keytimes_the_reference_is_scaled_to_the_video(kick: mr.Motion) -> None:
    tw = build_timewarp(Keytimes({}), Keytimes({}), kick.duration, 1.5, kick.skeleton)
    t = np.linspace(0.0, 1.5, 46)
    jt = tw.joint_times(t)
    assert jt.shape == (46, kick.num_joints)
    assert np.allclose(jt, (t * kick.duration / 1.5)[:, None], atol=1e-12)


def test_joints_of_no_group_follow_all_keytimes_together(kick: mr.Motion) -> None:
    ref, vid = pair(kick)
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton)
    hips = kick.skeleton.joint_names.index("Hips")
    head = kick.skeleton.joint_names.index("Head")
    assert tw.joint_map[hips] is None and tw.joint_map[head] is None
    all_ref = sorted(t for g in ref.groups.values() for t in g.times)
    all_vid = sorted(t for g in vid.groups.values() for t in g.times)
    assert np.allclose(tw.to_video(np.array(all_ref)), all_vid, atol=1e-12)
    # Each map is continuous and increasing.
    t = np.linspace(0.0, 2.0, 601)
    for key in tw.knots:
        r = tw.to_reference(t, key)
        assert np.all(np.diff(r) > 0.0)
    # The warped root position follows the root joint's map.
    warped = tw.apply(kick, t[:5], 1 / 30)
    assert np.allclose(warped.root_positions, kick.sample(tw.to_reference(t[:5]))[0], atol=1e-12)


def test_near_simultaneous_keytimes_of_two_groups_merge_in_the_all_groups_map(kick: mr.Motion) -> None:
    # Both feet leave 0.02 s apart, in the opposite order in the video.
    ref = Keytimes({"left_foot": KeytimeGroup(LEFT, (1.00,), ("off",)),
                    "right_foot": KeytimeGroup(RIGHT, (1.02,), ("off",))})
    vid = Keytimes({"left_foot": KeytimeGroup(LEFT, (0.51,), ("off",)),
                    "right_foot": KeytimeGroup(RIGHT, (0.50,), ("off",))})
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton)
    assert tw.to_video(np.array([1.01]))[0] == pytest.approx(0.505)
    assert tw.to_video(np.array([1.00]), "left_foot")[0] == pytest.approx(0.51)
    assert tw.to_video(np.array([1.02]), "right_foot")[0] == pytest.approx(0.50)


def test_keytimes_out_of_order_are_an_error(kick: mr.Motion) -> None:
    ref, vid = pair(kick)
    # The right foot's off before the left foot's strike in the video, after it in the reference.
    swapped = Keytimes({"left_foot": vid.groups["left_foot"],
                        "right_foot": KeytimeGroup(RIGHT, (0.60, 1.25, 1.55), ("off", "strike", "impact"))})
    with pytest.raises(mr.InvalidArgumentError, match="keeps the order of time"):
        build_timewarp(ref, swapped, kick.duration, 2.0, kick.skeleton)
    # A keytime past the video's end.
    late = Keytimes({"left_foot": vid.groups["left_foot"],
                     "right_foot": KeytimeGroup(RIGHT, (0.80, 1.25, 2.5), ("off", "strike", "impact"))})
    with pytest.raises(mr.InvalidArgumentError, match="outside the clip"):
        build_timewarp(ref, late, kick.duration, 2.0, kick.skeleton)
    with pytest.raises(mr.InvalidArgumentError, match="groups differ"):
        build_timewarp(ref, Keytimes({"left_foot": vid.groups["left_foot"]}), kick.duration, 2.0,
                       kick.skeleton)
    with pytest.raises(mr.InvalidArgumentError, match="at least two frames"):
        build_timewarp(ref, vid, kick.duration, 0.0, kick.skeleton)
    tw = build_timewarp(ref, vid, kick.duration, 2.0, kick.skeleton)
    with pytest.raises(mr.InvalidArgumentError, match="video's span"):
        tw.to_reference(np.array([2.5]))


def test_shipped_side_cars_warp_a_clip_onto_itself_as_the_identity(kick: mr.Motion) -> None:
    k = load_keytimes(DATA / "cmu_10_05_soccer_kick.keytimes.json")
    tw = build_timewarp(k, k, kick.duration, kick.duration, kick.skeleton)
    t = np.arange(0, kick.num_frames, 7) * kick.frame_time
    assert np.allclose(tw.joint_times(t), t[:, None], atol=1e-12)
    warped = tw.apply(kick, t, kick.frame_time)
    assert angle(warped.rotations, kick.rotations[::7]).max() < 1e-9


def test_keytimes_for_a_part_of_the_video_only_are_an_error(kick: mr.Motion) -> None:
    # The video's events marked in its first 1.2 s of 4 s, the reference's the same events with
    # 0.3 s after the last: the rest of the video (2.6 s) cannot be the rest of the reference.
    j = ("LeftUpLeg", "LeftLeg")
    ref = Keytimes({"left": KeytimeGroup(j, (0.3, 0.8, 1.3), ("off", "strike", "off"))})
    vid = Keytimes({"left": KeytimeGroup(j, (0.2, 0.7, 1.4), ("off", "strike", "off"))})
    with pytest.raises(mr.InvalidArgumentError, match=r"cover only part.*0.200-1.400 s of its 0-4.000 s"):
        build_timewarp(ref, vid, 1.6, 4.0, kick.skeleton)
    # The same keytimes over a video whose rest matches the reference's (0.6 s against 0.3 s,
    # half the marked part's speed): fine.
    build_timewarp(ref, vid, 1.6, 2.0, kick.skeleton)
    # A short stretch (under COVERAGE_MIN_S on both sides) is never checked.
    build_timewarp(ref, vid, 1.6, 1.75, kick.skeleton)
