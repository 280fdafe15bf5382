"""The timewarp refined by the solved poses (motionrecon.retime)."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core
from motionrecon.features import synthesize_features
from motionrecon.retime import _best_path, refine_timewarp, retimed_start

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def kick():
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    rk = mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    vk = mr.load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    warp = mr.timewarp.build_timewarp(rk, vk, reference.duration, 1.2, reference.skeleton)
    return reference, rk, vk, warp


def test_shifted_prior_costs_are_the_huber_of_the_shifted_angles_per_group(kick) -> None:
    reference = kick[0]
    rng = np.random.default_rng(2)
    f, j = 6, reference.skeleton.num_joints
    poses = _core.Motion(reference.skeleton, 0.04, np.zeros((f, 3)),
                         reference.rotations[rng.integers(0, reference.num_frames, f)])
    times = rng.uniform(0.0, reference.duration, size=(f, j))
    groups = rng.integers(-1, 3, size=j)
    angles = reference.shifted_angles(poses, times, 5, 1, 0.01)  # (S, F, J)
    c = 0.1
    huber = np.where(angles <= c, angles ** 2, 2 * c * angles - c * c)
    want = np.stack([huber[:, :, groups == g].sum(axis=2) for g in range(3)])  # (G, S, F)
    got = reference.shifted_prior_costs(poses, times, 5, groups.tolist(), 3, c, 2, 0.01)
    assert got.shape == (3, 11, f)
    assert np.any(angles > c) and np.any(angles < c)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    with pytest.raises(mr.InvalidArgumentError, match="groups"):
        reference.shifted_prior_costs(poses, times, 5, groups.tolist()[:-1], 3, c)


def test_best_path_is_the_cheapest_path() -> None:
    rng = np.random.default_rng(4)
    steps = np.array([-1, 0, 1])
    trans = np.array([0.7, 0.0, 0.7])
    costs = rng.uniform(0.0, 3.0, size=(5, 4, 5))  # five problems, solved together
    allowed = rng.uniform(size=(5, 5, 3)) > 0.2
    allowed[:, :, 1] = True  # staying put is always possible: some path exists
    costs[:, 0, 2] = costs[:, 3, 4] = np.inf  # states that are out
    got = _best_path(costs, allowed, steps, trans)
    for cost, ok, path_got in zip(costs, allowed, got):
        best, best_path = np.inf, None
        for path in itertools.product(range(4), repeat=5):
            total = cost[path[0], 0]
            for k in range(1, 5):
                t = path[k] - path[k - 1] + 1
                if not (0 <= t < 3 and ok[k, t]):
                    total = np.inf
                    break
                total += trans[t] + cost[path[k], k]
            if total < best:
                best, best_path = total, path
        assert tuple(path_got) == best_path


def test_best_path_refuses_what_it_cannot_read() -> None:
    costs, allowed = np.zeros((2, 4, 5)), np.ones((2, 5, 3), dtype=bool)
    steps, trans = np.array([-1, 0, 1]), np.zeros(3)
    with pytest.raises(ValueError, match="allowed"):
        _best_path(costs, allowed[:, :4], steps, trans)
    with pytest.raises(ValueError, match="trans"):
        _best_path(costs, allowed, steps, trans[:2])
    costs[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        _best_path(costs, allowed, steps, trans)
    with pytest.raises(ValueError, match="whole numbers"):
        _best_path(np.zeros((2, 4, 5)), allowed, steps + 0.5, trans)
    with pytest.raises(ValueError, match="whole numbers"):
        _best_path(np.zeros((2, 4, 5)), allowed, steps * 1e10, trans)
    costs[1, 2, 3] = -np.inf
    with pytest.raises(ValueError, match="-inf"):
        _best_path(costs, allowed, steps, trans)


def test_best_path_without_a_finite_path_stays_at_state_0() -> None:
    costs = np.zeros((2, 3, 4))
    costs[1] = np.inf  # every state of every frame out
    steps, trans = np.array([-1, 0, 1]), np.zeros(3)
    got = _best_path(costs, np.ones((2, 4, 3), dtype=bool), steps, trans)
    assert got[1].tolist() == [0, 0, 0, 0]
    assert np.all((got[0] >= 0) & (got[0] < 3))


def _poses_at(reference, warp, times, shift):
    """The reference under ``warp`` with every group's time moved by shift(t)."""
    jt = warp.joint_times(times) + shift(times)[:, None]
    return reference.sample_per_joint(np.clip(jt, 0.0, reference.duration), times[1] - times[0]).rotations


def test_a_known_shift_is_found(kick) -> None:
    reference, _, _, warp = kick
    times = np.arange(31) / 25.0
    # The actor is late by up to 80 ms in the middle of the clip: a smooth bump.
    def late(t):
        return 0.08 * np.sin(np.pi * t / 1.2) ** 2
    poses = _poses_at(reference, warp, times, late)
    refined, shifts = refine_timewarp(reference, warp, poses, times, prior_sigma=0.087, robust_angle=0.1)
    for g, name in enumerate(warp.knots):
        moving = [j for j, m in enumerate(warp.joint_map) if m == name and j > 0]
        if moving:
            assert np.max(np.abs(shifts[:, g] - late(times))) <= 2.5 * reference.frame_time, name
    # The refined warp puts the reference on the poses (to within a frame of the reference:
    # CMU's finger joints jitter by up to 0.15 rad from one frame to the next).
    after = _core.quat_angle(refined.apply(reference, times, 1.0 / 25.0).rotations, poses)[:, 1:]
    before = _core.quat_angle(warp.apply(reference, times, 1.0 / 25.0).rotations, poses)[:, 1:]
    assert after.mean() < 0.2 * before.mean()
    # Reference time still runs forward and stays inside the reference.
    for name in refined.knots:
        r, v = refined.knots[name]
        assert np.all(np.diff(r) >= 0) and r[0] >= 0.0 and r[-1] <= reference.duration + 1e-9
        assert np.all(np.diff(v) > 0) and v[0] == 0.0 and v[-1] == pytest.approx(warp.video_duration)


def test_poses_on_the_warp_keep_it(kick) -> None:
    reference, _, _, warp = kick
    times = np.arange(31) / 25.0
    poses = _poses_at(reference, warp, times, lambda t: 0.0 * t)
    _, shifts = refine_timewarp(reference, warp, poses, times, prior_sigma=0.087, robust_angle=0.1)
    assert np.max(np.abs(shifts)) <= reference.frame_time + 1e-12


def test_a_held_end_is_kept_and_refined(kick) -> None:
    # A reference cut 0.05 s after its last keytime: the warp holds its last pose over the video's
    # last ~0.08 s (timewarp's held ends), where reference time stands still.
    reference, rk, vk, _ = kick
    last = max(t for g in rk.groups.values() for t in g.times)
    short = reference.slice(0, round((last + 0.05) * reference.fps) + 1)
    warp = mr.timewarp.build_timewarp(rk, vk, short.duration, 1.2, short.skeleton)
    times = np.arange(31) / 25.0
    bases = np.stack([warp.to_reference(times, name) for name in warp.knots])
    assert np.any(np.diff(bases, axis=1) == 0.0)  # held
    poses = _poses_at(short, warp, times, lambda t: 0.0 * t)
    refined, shifts = refine_timewarp(short, warp, poses, times, prior_sigma=0.087, robust_angle=0.1)
    assert np.max(np.abs(shifts)) <= short.frame_time + 1e-12
    for name in refined.knots:
        r, v = refined.knots[name]
        assert np.all(np.diff(r) >= 0) and r[-1] <= short.duration + 1e-9


def test_the_shift_rate_is_limited(kick) -> None:
    reference, _, _, warp = kick
    times = np.arange(31) / 25.0
    # A jump of 0.2 s from one frame to the next: faster than max_rate allows.
    poses = _poses_at(reference, warp, times, lambda t: np.where(t > 0.6, 0.2, 0.0))
    options = mr.RetimeOptions(max_rate=0.5)
    _, shifts = refine_timewarp(reference, warp, poses, times, 0.087, 0.1, options)
    step = np.abs(np.diff(shifts, axis=0))
    assert np.max(step) <= 0.5 / 25.0 + 1e-9
    assert np.max(np.abs(shifts)) > 0.1  # it still follows, as fast as it may


def test_retimed_start_keeps_the_poses(kick) -> None:
    reference, _, _, warp = kick
    times = np.arange(31) / 25.0
    poses = _poses_at(reference, warp, times, lambda t: 0.05 * t)
    refined, _ = refine_timewarp(reference, warp, poses, times, 0.087, 0.1)
    ref_rotations, theta = retimed_start(reference.skeleton, reference, refined, poses, times)
    from motionrecon.solver import solved_rotations
    back = _core.quat_angle(solved_rotations(reference.skeleton, ref_rotations, theta), poses)
    # Joints with every rotation DOF get their poses back; the others keep the part of their
    # pose that the DOF map can move (the rest is the refined reference's).
    full = reference.skeleton.dof_map.joint_dofs == 3
    assert not full.all() and full[1:].any()
    assert np.max(back[:, full]) < 1e-9


def test_reconstruct_refines_and_keeps_the_keytime_row(kick) -> None:
    reference, rk, vk, _ = kick
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    feats = synthesize_features(actor, fps=25.0, noise_px=2.0, start=2.25, end=3.45, seed=3)
    # (The focal length given: estimated, it is the whole-clip solves', which differ.)
    off = mr.reconstruct(reference, feats, rk, vk,
                         mr.ReconstructOptions(retime=mr.RetimeOptions(rounds=0), focal_length=2.0))
    on = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(focal_length=2.0))
    assert off.retimed is None and off.retime_shifts() == {}
    assert on.retimed is not None
    shifts = on.retime_shifts()
    assert set(shifts) == {name or "" for name in on.timewarp.knots}
    assert max(np.abs(v).max() for v in shifts.values()) > 0.0
    # The "timewarped" row is eq. 1's warp either way.
    np.testing.assert_allclose(on.errors["timewarped"], off.errors["timewarped"], rtol=1e-9, atol=1e-15)


def test_options_are_checked() -> None:
    with pytest.raises(mr.InvalidArgumentError, match="RetimeOptions.rounds"):
        mr.RetimeOptions(rounds=-1).validate()
    with pytest.raises(mr.InvalidArgumentError, match="RetimeOptions.max_rate"):
        mr.RetimeOptions(max_rate=0.0).validate()
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.retime"):
        mr.ReconstructOptions(retime=mr.RetimeOptions(rate_sigma=float("nan"))).validate()
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.retime"):
        mr.ReconstructOptions(retime=3).validate()


def test_above_clip_max_fps_the_strided_clip_is_refined(kick) -> None:
    # 125 Hz: the whole-clip solve takes every 3rd frame, whose times end a rounding step past
    # the video's duration (151 frames over 1.2 s).
    reference, rk, vk, _ = kick
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    feats = synthesize_features(actor, fps=125.0, noise_px=1.0, start=2.25, end=3.45, seed=2)
    assert feats.num_frames == 151
    r = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(focal_length=2.0))
    assert r.retimed is not None and list(r.clip_frames[:3]) == [0, 3, 6]
    assert np.all(np.isfinite(r.motion.rotations))


def test_a_reference_at_the_videos_rate_still_shifts(kick) -> None:
    # A 30 Hz reference and a 30 Hz video: a whole reference frame per video frame is more than
    # max_rate allows, so the shifts step by max_rate video frames' time instead.
    reference, _, _, warp = kick
    slow = reference.resample(30.0)
    warp = mr.timewarp.build_timewarp(*kick[1:3], slow.duration, 1.2, slow.skeleton)
    times = np.arange(37) / 30.0
    def late(t):
        return 0.08 * np.sin(np.pi * t / 1.2) ** 2
    poses = _poses_at(slow, warp, times, late)
    _, shifts = refine_timewarp(slow, warp, poses, times, 0.087, 0.1)
    g = list(warp.knots).index(None)
    assert len(np.unique(shifts[:, g])) > 3  # not one frozen shift
    assert np.max(np.abs(shifts[:, g] - late(times))) <= 0.025
