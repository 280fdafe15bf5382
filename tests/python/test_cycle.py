"""A clip's repeating part (motionrecon.cycle), and videos longer than a clip's repeats."""

from __future__ import annotations

import numpy as np
import pytest

import motionrecon as mr
from conftest import MOCAP
from motionrecon import _core
from motionrecon.align import align_reference
from motionrecon.cycle import CYCLE_MAX_DISTANCE, find_cycle, loop_keytimes, loop_motion, looped_time
from motionrecon.features import TrackingCamera, synthesize_features


def _points(motion: mr.Motion) -> np.ndarray:
    return _core.Kinematics(motion.skeleton).forward(motion.root_positions, motion.rotations)


def _steps(motion: mr.Motion) -> np.ndarray:
    """(F - 1,) the largest move of any point from each frame to the next (m)."""
    p = _points(motion)
    return np.linalg.norm(np.diff(p, axis=0), axis=2).max(axis=1)


def test_the_walk_repeats_every_gait_cycle_and_a_kick_does_not(walk) -> None:
    c = find_cycle(walk)
    assert c is not None
    # CMU 10_04's gait cycle: left off to left off 1.18 s, strike to strike 1.13-1.19 s.
    assert 1.0 < c.period < 1.25
    assert c.distance < CYCLE_MAX_DISTANCE
    assert 0 <= c.start < c.end < walk.num_frames
    for name in ("cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "cmu_10_05_soccer_kick"):
        assert find_cycle(mr.load_bvh(MOCAP / f"{name}.bvh")) is None, name


def test_a_pose_held_still_is_no_cycle(walk) -> None:
    # Standing still repeats at every period; it must not count as a cycle to loop.
    n = 300
    still = mr.Motion(walk.skeleton, walk.frame_time, np.repeat(walk.root_positions[:1], n, axis=0),
                      np.repeat(walk.rotations[:1], n, axis=0))
    assert find_cycle(still) is None


def test_the_cycle_stays_out_of_an_excluded_span(walk) -> None:
    full = find_cycle(walk)
    t_a, t_b = full.start * walk.frame_time, full.end * walk.frame_time
    # The best cycle's own span excluded: another one, clear of it, or none.
    other = find_cycle(walk, exclude=(t_a + 0.1, t_b - 0.1))
    if other is not None:
        a, b = other.start * walk.frame_time, other.end * walk.frame_time
        assert b < t_a + 0.1 or a > t_b - 0.1, (a, b)
    assert find_cycle(walk, exclude=(0.0, walk.duration)) is None


def test_the_looped_walk_is_continuous_and_walks_on(walk) -> None:
    c = find_cycle(walk)
    k = 2
    looped = loop_motion(walk, c, k)
    length = c.end - c.start
    assert looped.num_frames == walk.num_frames + k * length
    # Up to the cycle's end the clip is as it was.
    np.testing.assert_allclose(looped.rotations[:c.end + 1], walk.rotations[:c.end + 1], atol=1e-12)
    np.testing.assert_allclose(looped.root_positions[:c.end + 1], walk.root_positions[:c.end + 1], atol=1e-12)
    # No jump at the seams: the move into each copy (frame b, or the previous copy's b, to the
    # copy's a + 1) is the clip's own moves' size around frame a. Without the blend it is
    # twice that (the mismatch between frames a and b, 1.7 cm RMS, on top).
    own = _steps(walk)[c.start - 3:c.start + 4].max()
    steps = _steps(looped)
    for m in range(k):
        seam = c.end + m * length
        assert steps[seam] <= 1.1 * own, (m, steps[seam], own)
    assert steps[c.end + k * length] <= 1.1 * _steps(walk)[c.end - 3:c.end + 4].max()  # (back onto b + 1)
    # The copies walk on: the root's ground travel grows by one cycle's per copy.
    ground = np.array([1.0, 0.0, 1.0])

    def travel(roots):
        return np.linalg.norm(np.diff(roots * ground, axis=0), axis=1).sum()

    one = travel(walk.root_positions[c.start:c.end + 1])
    assert travel(looped.root_positions) == pytest.approx(travel(walk.root_positions) + k * one, rel=0.02)
    # After the blend a copy's poses are the cycle's own (the joints below the root).
    blend = int(round(0.25 / walk.frame_time))
    i = c.end + 1 + blend + 5
    same = np.abs(np.sum(looped.rotations[i, 1:] * walk.rotations[i - length, 1:], axis=-1))
    np.testing.assert_allclose(same, 1.0, atol=1e-9)
    with pytest.raises(mr.InvalidArgumentError, match="copies"):
        loop_motion(walk, c, -1)


def test_the_looped_keytimes_repeat_the_cycles_events(walk) -> None:
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    c = find_cycle(walk)
    t_a, t_b = c.start * walk.frame_time, c.end * walk.frame_time
    looped = loop_keytimes(keys, c, 3)
    looped.validate(walk.skeleton, walk.duration + 3 * c.period)
    for name, g in keys.groups.items():
        inside = [(t, e) for t, e in zip(g.times, g.events) if t_a < t <= t_b]
        assert inside, name
        lg = looped.groups[name]
        assert len(lg.times) == len(g.times) + 3 * len(inside)
        # Each event of the cycle again one period later, three times; the rest moved on.
        for t, e in inside:
            for m in range(1, 4):
                assert any(abs(s - (t + m * c.period)) < 1e-9 and f == e for s, f in zip(lg.times, lg.events))
        last = g.times[-1]
        assert lg.times[-1] == pytest.approx(float(looped_time(last, c, 3)))


def _walk_part(walk, start, end):
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    i0, i1 = round(start * walk.fps), min(walk.num_frames, round(end * walk.fps) + 1)
    return walk.slice(i0, i1), keys.window(i0 * walk.frame_time, (i1 - 1) * walk.frame_time + 1e-9)


def _event_errors(estimated, truth, fps):
    out = []
    for name, g in truth.groups.items():
        est = estimated.groups.get(name)
        for t, e in zip(g.times, g.events):
            near = [abs(t - s) for s, f in zip(est.times, est.events) if f == e] if est else []
            out.append(min(near, default=np.inf) * fps)
    return np.array(out)


def test_a_video_with_more_steps_than_the_clip_is_aligned_with_its_repeats(walk) -> None:
    # 3.5 s of walking (six steps) against 2.6 s of the same walk's later steps (four): without
    # the repeats the path must run the clip at ~1.4x to cover the video and misplaces the
    # events; with them every event lands within 2 video frames and the reconstruction is as
    # good as the clip's poses allow.
    clip, clip_keys = _walk_part(walk, 2.0, 4.57)
    video = synthesize_features(walk, TrackingCamera(azimuth=60.0, elevation=15.0), fps=25.0, noise_px=2.5,
                                occlusion=0.15, seed=1, start=0.9, end=4.4)
    truth = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton).window(0.9, 4.4)
    plain = align_reference(clip, clip_keys, video, cyclic=False)
    looped = align_reference(clip, clip_keys, video)
    assert plain.cycle is None and plain.loop_info() is None and plain.loop_note() == ""
    assert looped.cycle is not None and looped.copies >= 1
    assert looped.end > clip.duration  # (the path runs into the repeats)
    assert "cycle repeated" in looped.loop_note()
    e_plain, e_looped = _event_errors(plain.keytimes, truth, video.fps), _event_errors(looped.keytimes, truth,
                                                                                       video.fps)
    assert np.sum(e_looped <= 2.0) == len(e_looped), e_looped
    assert np.sum(e_plain <= 2.0) < len(e_plain) - 2, e_plain
    part, part_keys, first = looped.reference_part(clip)
    assert part.duration == pytest.approx(looped.end - looped.start, abs=2 * clip.frame_time)
    part_keys.validate(part.skeleton, part.duration)
    from motionrecon.evaluate import evaluate
    from motionrecon.reconstruct import ReconstructOptions, reconstruct

    opts = ReconstructOptions(check_coverage=False, warp_ends="scale")
    points = [p for p in video.point_names if p in walk.skeleton.point_names]

    def mpjpe(alignment):
        p, pk, _ = alignment.reference_part(clip)
        r = reconstruct(p, video, pk, alignment.keytimes, opts)
        assert not r.physics.flags, r.physics.flags
        return evaluate(r.motion, walk, 0.9, points, truth).as_dict()["mpjpe_features_mm"]

    with_repeats, without = mpjpe(looped), mpjpe(plain)
    assert with_repeats < 20.0 and with_repeats < 0.7 * without, (with_repeats, without)
    # The clip given to reference_part must be the one aligned.
    with pytest.raises(mr.InvalidArgumentError, match="frames"):
        looped.reference_part(clip.slice(0, looped.cycle.end))
    with pytest.raises(mr.InvalidArgumentError, match="frames"):
        looped.reference_part(walk)  # (another clip, long enough for the cycle's frames)


def test_a_video_longer_than_twice_the_clip_needs_its_repeats(walk) -> None:
    clip, clip_keys = _walk_part(walk, 2.9, 4.57)
    video = synthesize_features(walk, TrackingCamera(azimuth=60.0), fps=25.0, noise_px=1.0, seed=2,
                                start=0.9, end=4.4)
    with pytest.raises(mr.InvalidArgumentError, match="more than twice as long"):
        align_reference(clip, clip_keys, video, cyclic=False)
    a = align_reference(clip, clip_keys, video)
    truth = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton).window(0.9, 4.4)
    errors = _event_errors(a.keytimes, truth, video.fps)
    assert np.mean(errors <= 2.0) >= 0.8, errors


def test_hand_keytimes_with_more_steps_than_the_reference_get_a_looped_part(walk, kick) -> None:
    # The paper's way (keytimes marked on both sides) with six video steps and a reference of
    # four: the events cannot pair, so reconstruct() refuses; the reference looped once has a
    # part with the video's events, and the reconstruction with it is as good as a near copy.
    from motionrecon.cycle import loop_to_events
    from motionrecon.evaluate import evaluate
    from motionrecon.keytimes import check_keytime_pair
    from motionrecon.reconstruct import reconstruct

    clip, clip_keys = _walk_part(walk, 2.0, 4.57)
    video = synthesize_features(walk, TrackingCamera(azimuth=60.0, elevation=15.0), fps=25.0, noise_px=2.5,
                                occlusion=0.15, seed=1, start=0.9, end=4.4)
    truth = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton).window(0.9, 4.4)
    with pytest.raises(mr.InvalidArgumentError, match="same events in the same order.*loop_to_events"):
        reconstruct(clip, video, clip_keys, truth)
    part, part_keys, info = loop_to_events(clip, clip_keys, truth, video.duration)
    check_keytime_pair(part_keys, truth)
    assert info["copies"] == 1 and 1.0 < info["period_s"] < 1.25
    s0, s1 = info["part_s"]
    assert part.duration == pytest.approx(s1 - s0, abs=clip.frame_time)
    assert s1 > clip.duration  # (into the copy)
    # The part reaches before its first event and after its last as the video does, at its pace.
    first = min(t for g in part_keys.groups.values() for t in g.times)
    v_first = min(t for g in truth.groups.values() for t in g.times)
    assert first == pytest.approx(v_first, abs=0.1)
    r = reconstruct(part, video, part_keys, truth)
    assert not r.physics.flags, r.physics.flags
    points = [p for p in video.point_names if p in walk.skeleton.point_names]
    assert evaluate(r.motion, walk, 0.9, points, truth).mpjpe_features_mm < 20.0
    # A clip that does not repeat has nothing to loop.
    kick_keys = mr.load_keytimes(MOCAP / "cmu_10_01_soccer_kick.keytimes.json", kick.skeleton)
    assert loop_to_events(kick, kick_keys, truth, video.duration) is None


def test_the_repeated_events_alternate_where_steps_are_not_exactly_periodic(walk) -> None:
    # With 3.1-3.7 s left out, the walk's cycle is 1.93-3.07 s; its right strike at 1.917 s is
    # just before it and the next at 3.083 s just after: repeating only the cycle's own span
    # would give each copy a right off and no strike. The repeated span moves for each group
    # to where its ends are far from the group's events.
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    c = find_cycle(walk, exclude=(3.1, 3.7))
    assert c is not None and c.end * walk.frame_time < 3.1
    looped = loop_keytimes(keys, c, 2, walk.duration)
    mr.Keytimes.from_dict(looped.to_dict())  # (strikes and offs alternate; raises otherwise)
    for name, g in keys.groups.items():
        assert len(looped.groups[name].times) > len(g.times), name
    video = synthesize_features(walk, TrackingCamera(azimuth=60.0), fps=25.0, noise_px=1.0, seed=2,
                                start=0.3, end=4.5)
    a = align_reference(walk, keys, video, exclude=(3.1, 3.7))
    assert a.copies >= 1
    mr.Keytimes.from_dict(a.keytimes.to_dict())


def test_the_repeated_span_stays_clear_of_an_excluded_span(walk) -> None:
    # Leave-one-out (the library benchmark's 10_04#3 -> #5): with 3.87-4.64 s left out, the
    # cycle is 2.52-3.62 s, and the left foot's repeated span, shifted to be far from its events,
    # reached 2.88-3.97 s, into the excluded take. It stays clear of it, and what is repeated
    # still alternates.
    from motionrecon.cycle import _window_shift

    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    exclude = (3.87, 4.64)
    c = find_cycle(walk, exclude=exclude)
    t_a, t_b = c.start * c.frame_time, c.end * c.frame_time
    assert t_b <= exclude[0]
    left = tuple(sorted(keys.groups["left_foot"].times))
    assert t_b + _window_shift(left, t_a, t_b, walk.duration) > exclude[0]  # (unconstrained: into it)
    for name, g in keys.groups.items():
        s = _window_shift(tuple(sorted(g.times)), t_a, t_b, walk.duration, exclude)
        assert t_b + s <= exclude[0] + 1e-9 or t_a + s >= exclude[1] - 1e-9, name
    looped = loop_keytimes(keys, c, 2, walk.duration, exclude)
    mr.Keytimes.from_dict(looped.to_dict())


def test_negative_copies_are_refused(walk) -> None:
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    c = find_cycle(walk)
    for call in (lambda: loop_keytimes(keys, c, -1, walk.duration), lambda: looped_time(1.0, c, -1),
                 lambda: loop_motion(walk, c, -1)):
        with pytest.raises(mr.InvalidArgumentError, match="copies must be >= 0, got -1"):
            call()


def test_no_loop_hint_where_no_looped_part_has_the_video_events(walk) -> None:
    # A video event the walk never has (an impact on the left foot): reconstruct() refuses the
    # pairing, and does not point at loop_to_events, which cannot help.
    from motionrecon.reconstruct import reconstruct

    clip, clip_keys = _walk_part(walk, 2.0, 4.57)
    video = synthesize_features(walk, TrackingCamera(azimuth=60.0), fps=25.0, noise_px=1.0, seed=3,
                                start=0.9, end=4.4)
    truth = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton).window(0.9, 4.4)
    left = truth.groups["left_foot"]
    odd = mr.Keytimes({**truth.groups, "left_foot": mr.KeytimeGroup(
        left.joints, (*left.times, 3.45), (*left.events, "impact"))})
    with pytest.raises(mr.InvalidArgumentError) as info:
        reconstruct(clip, video, clip_keys, odd)
    assert "loop_to_events" not in str(info.value), info.value


def test_the_part_reaches_as_far_as_the_video_within_whole_frames(walk) -> None:
    # Videos whose events start 0.8 s later, or end 1.5 s before their end: a walk has no 0.8 s
    # without an event, so the part reaches as far as it can without the looped clip's event
    # before (or its start) and after (or its end), in whole frames, and still pairs; quickly
    # (the copies tried are keytimes, one looped motion is made).
    import time

    from motionrecon.cycle import loop_to_events
    from motionrecon.keytimes import check_keytime_pair

    clip, clip_keys = _walk_part(walk, 2.0, 4.57)
    truth = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton).window(0.9, 4.4)
    later = mr.Keytimes({n: mr.KeytimeGroup(g.joints, tuple(t + 0.8 for t in g.times), g.events)
                         for n, g in truth.groups.items()})
    c = find_cycle(clip)
    t = time.perf_counter()
    for video_keys, duration in ((later, 3.5 + 0.8), (truth, 3.5 + 1.5)):
        part, part_keys, info = loop_to_events(clip, clip_keys, video_keys, duration)
        check_keytime_pair(part_keys, video_keys)
        s0, s1 = info["part_s"]
        keys = loop_keytimes(clip_keys, c, info["copies"], clip.duration)
        times = np.array([t for g in keys.groups.values() for t in g.times])
        before, after = times[times < s0 - 1e-9], times[times > s1 + 1e-9]
        if duration == 3.5 + 0.8:  # (the lead)
            assert s0 - (before.max() if len(before) else 0.0) <= 2.5 * clip.frame_time, (s0, before)
        else:  # (the tail)
            assert len(after) and after.min() - s1 <= 2.5 * clip.frame_time, (s1, after)
    assert time.perf_counter() - t < 2.0


def test_a_clip_without_a_whole_cycle_repeats_a_step_as_its_mirror_image(walk) -> None:
    # The walk's last 1.05 s holds no whole gait cycle (1.09 s) but two steps: one step's mirror
    # image (left and right exchanged) is the next. Its copies alternate mirrored and not.
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    i0 = round(3.52 * walk.fps)
    part, part_keys = walk.slice(i0, walk.num_frames), keys.window(i0 * walk.frame_time, walk.duration)
    assert find_cycle(part, half=False) is None
    c = find_cycle(part)
    assert c is not None and c.mirrored and 0.45 < c.period < 0.65
    with pytest.raises(mr.InvalidArgumentError, match="pairs"):
        loop_motion(part, c, 3)
    looped = loop_motion(part, c, 4)
    length = c.end - c.start
    assert looped.num_frames == part.num_frames + 4 * length
    own = _steps(part)[max(c.start - 3, 0):c.start + 4].max()
    steps = _steps(looped)
    for m in range(4):
        assert steps[c.end + m * length] <= 1.15 * own, (m, steps[c.end + m * length], own)
    # The copies walk on, as the steps do.
    ground = np.array([1.0, 0.0, 1.0])
    step_length = np.linalg.norm((part.root_positions[c.end] - part.root_positions[c.start]) * ground)
    advance = np.linalg.norm((looped.root_positions[-1] - part.root_positions[-1]) * ground)
    assert advance == pytest.approx(4 * step_length, rel=0.15)
    # A mirrored copy's left foot does what the right foot did in the step it copies.
    lk = loop_keytimes(part_keys, c, 4, part.duration)
    mr.Keytimes.from_dict(lk.to_dict())
    t_end = c.end * walk.frame_time
    first_copy = {n: [e for t, e in zip(g.times, g.events) if t_end < t <= t_end + c.period]
                  for n, g in lk.groups.items()}
    second_copy = {n: [e for t, e in zip(g.times, g.events) if t_end + c.period < t <= t_end + 2 * c.period]
                   for n, g in lk.groups.items()}
    assert first_copy["left_foot"] == second_copy["right_foot"]
    assert first_copy["right_foot"] == second_copy["left_foot"]
    # A rig far from symmetric (a thigh 10 cm longer than the other) is not mirrored on its own
    # skeleton: no half cycle.
    s = part.skeleton
    offsets = np.array(s.offsets)
    knee = s.joint_names.index("LeftLeg")
    offsets[knee] *= 1.0 + 0.10 / np.linalg.norm(offsets[knee])
    lopsided = mr.Motion(s.with_offsets(offsets, np.array(s.end_site_offsets)), part.frame_time,
                         part.root_positions, part.rotations)
    assert find_cycle(lopsided) is None
    # A foot without its partner's keytimes cannot take them in a mirrored copy.
    alone = mr.Keytimes({"left_foot": part_keys.groups["left_foot"]})
    with pytest.raises(mr.InvalidArgumentError, match="'right_foot', which the keytimes lack"):
        loop_keytimes(alone, c, 2, part.duration)


def test_a_walk_step_left_out_of_its_take_is_found_with_the_mirrored_steps() -> None:
    # The library benchmark's walk video 10_04#0 -> 10_04#2 (step 2, its take left out): the
    # take's rest has no whole cycle after the gap, only steps; aligned with them mirrored and
    # repeated, every event of the video lands within 2 video frames (one missed without).
    from motionrecon.accuracy import Condition, pairing_inputs

    x = pairing_inputs(MOCAP, "cmu_10_04_walk", "cmu_10_04_walk", "strike", 0, 2, Condition())
    t0, t1 = x.windows["target"]
    clip = mr.load_bvh(MOCAP / "cmu_10_04_walk.bvh")
    keys = mr.load_keytimes(MOCAP / "cmu_10_04_walk.keytimes.json", clip.skeleton)
    exclude = (t0 - 0.1, t1 + 0.1)
    plain = align_reference(clip, keys, x.features, exclude=exclude, cyclic=False)
    looped = align_reference(clip, keys, x.features, exclude=exclude)
    assert looped.cycle is not None and looped.cycle.mirrored
    assert looped.loop_info()["mirrored"] and "step repeated" in looped.loop_note()
    e_plain = _event_errors(plain.keytimes, x.video_keytimes, x.features.fps)
    e_looped = _event_errors(looped.keytimes, x.video_keytimes, x.features.fps)
    assert np.all(e_looped <= 2.0), e_looped
    assert np.sum(e_plain <= 2.0) < len(e_plain), e_plain
