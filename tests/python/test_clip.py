"""The whole-clip solve, the branch choice and the detector-fault repair (motionrecon.clip)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.accuracy import HARD, run_pairing
from motionrecon.clip import LEFT_RIGHT_PAIRS, find_faults, swap_legs
from motionrecon.features import DetectorNoise, TrackingCamera, synthesize_features
from motionrecon.reconstruct import fit_error

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def kick_video():
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    return actor, synthesize_features(actor, fps=25.0, start=2.25, end=3.45)


def test_find_faults_swaps_back_and_drops_jumps(kick_video) -> None:
    _, clean = kick_video
    names = clean.point_names
    feats = clean.points.copy()
    conf = clean.confidences.copy()
    feats, conf = swap_legs(names, feats, conf, np.isin(np.arange(len(feats)), [5, 6]))
    hand = names.index("RightHand")
    feats[12, hand] += [0.2, 0.1]  # ~215 px at 1080p: a jump to someone else
    mended, mconf, faults = find_faults(names, feats, conf, clean.points, feature_sigma=0.005)
    assert faults.swapped_frames == (5, 6)
    assert faults.outliers == ((12, "RightHand"),)
    assert mconf[12, hand] == 0.0
    ok = mconf > 0
    assert np.allclose(mended[ok], clean.points[ok])


def test_find_faults_leaves_a_clean_clip_alone(kick_video) -> None:
    _, clean = kick_video
    noisy = clean.points + np.random.default_rng(0).normal(scale=0.002, size=clean.points.shape)
    _, conf, faults = find_faults(clean.point_names, noisy, clean.confidences, clean.points,
                                  feature_sigma=0.005)
    assert faults.swapped_frames == () and faults.outliers == ()
    assert np.array_equal(conf, clean.confidences)


def test_detector_noise_swaps_the_legs_it_says(kick_video) -> None:
    actor, clean = kick_video
    only_swaps = DetectorNoise(sigma_px=0.0, offset_px=0.0, swap_fraction=0.1, outlier_fraction=0.0)
    f = synthesize_features(actor, fps=25.0, start=2.25, end=3.45, detector=only_swaps)
    listed = f.notes[0]
    frames = [int(v) for v in listed[listed.index("[") + 1:listed.index("]")].split(",")]
    assert len(frames) >= 3
    a, b = [clean.point_names.index(n) for n in LEFT_RIGHT_PAIRS[2]]  # the ankles
    for k in range(clean.num_frames):
        if k in frames:
            assert np.allclose(f.points[k, a], clean.points[k, b], atol=1e-6)
        else:
            assert np.allclose(f.points[k, a], clean.points[k, a], atol=1e-6)


def test_the_clip_solve_beats_each_frame_alone_under_a_detectors_faults() -> None:
    # One pairing of the harder protocol: a detector's errors (swaps and outliers included),
    # a pitched view, 25 Hz. The whole-clip pipeline must beat the per-frame one and the
    # timewarped reference, keep the camera continuous and find the swapped frames.
    r = run_pairing(DATA, "cmu_10_05_soccer_kick", "cmu_10_01_soccer_kick", "impact", 0, 0, HARD,
                    suite="hard")
    rows = r["rows"]
    clip, frames = rows["spacing 1"], rows["frames pipeline"]
    assert clip["mpjpe_features_mm"] < 0.75 * frames["mpjpe_features_mm"]
    assert clip["mpjpe_features_mm"] < 0.75 * rows["timewarped"]["mpjpe_features_mm"]
    assert clip["camera_turn_max_deg"] < 10.0 < frames["camera_turn_max_deg"]
    assert clip["foot_skating_truth_mm"] < 2.0


def test_structured_and_ceres_backends_agree(kick_video) -> None:
    actor, _ = kick_video
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    rk = mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = mr.load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    feats = synthesize_features(actor, fps=25.0, noise_px=2.0, start=2.25, end=3.45, seed=3)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    out = {}
    for backend in ("structured", "ceres"):
        clip = mr.ClipSolverOptions(backend=backend, max_iterations=60, linear_iterations=40,
                                    function_tolerance=1e-10)
        options = mr.ReconstructOptions(clip=clip, repair_faults=False, adapt_to_noise=False,
                                        retime=mr.RetimeOptions(rounds=0))
        out[backend] = mr.reconstruct(reference, feats, rk, vk, options)
    a, b = out["structured"].clip, out["ceres"].clip
    assert a.final_cost == pytest.approx(b.final_cost, rel=2e-3)
    assert np.max(np.abs(a.theta - b.theta)) < 5e-3
    # The proportions (free in both, kept or held on the same evidence).
    assert a.log_scales.shape == b.log_scales.shape
    np.testing.assert_allclose(a.log_scales, b.log_scales, atol=2e-3)
    with pytest.raises(ValueError, match="backend"):
        mr.ClipSolverOptions(backend="dense")


def test_options_are_checked() -> None:
    with pytest.raises(mr.InvalidArgumentError, match="prior_sigma"):
        mr.ReconstructOptions(prior_sigma=0.0).validate()
    with pytest.raises(mr.InvalidArgumentError, match="solve"):
        mr.ReconstructOptions(solve="spacetime").validate()
    bad = mr.ClipSolverOptions(contact_sigma=-1.0)
    with pytest.raises(mr.InvalidArgumentError, match="contact_sigma"):
        replace(mr.ReconstructOptions(), clip=bad).validate()


@pytest.mark.parametrize("frames, max_fps", [(2, 60.0), (3, 10.0), (4, 10.0)])
def test_tiny_clips_and_strides_reconstruct(kick_video, frames: int, max_fps: float) -> None:
    # Two to four video frames, no keytimes (so no feet and no root stage contacts), and a
    # stride that leaves the clip solve one or two frames: a motion, not a traceback.
    actor, _ = kick_video
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    reference = ref.slice(round(4.2 * ref.fps), round(4.4 * ref.fps) + 1)
    empty = mr.Keytimes.from_dict({"groups": {}})
    f = synthesize_features(actor, fps=30.0, start=2.25, end=2.25 + (frames - 1) / 30.0 + 1e-6, noise_px=1.0)
    r = mr.reconstruct(reference, f, empty, empty, mr.ReconstructOptions(clip_max_fps=max_fps))
    assert r.motion.num_frames >= frames
    assert np.all(np.isfinite(r.motion.root_positions)) and np.all(np.isfinite(r.cameras))
    assert len(r.clip_frames) == len(range(0, frames, int(np.ceil(30.0 / max_fps - 1e-9))))


def test_a_strided_clip_solves_its_frames_only(kick_video) -> None:
    # Above clip_max_fps the per-frame solve runs on the whole-clip solve's frames only, and
    # Table 2's timewarped row still has every video frame, each with its own best camera:
    # started between those frames from their cameras interpolated, it reaches the fits that
    # start from paper 5.3's camera (up to the rounding of another start).
    actor, _ = kick_video
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    reference = ref.slice(round(4.2 * ref.fps), round(4.5 * ref.fps) + 1)
    empty = mr.Keytimes.from_dict({"groups": {}})
    f = synthesize_features(actor, fps=30.0, start=2.25, end=2.55 + 1e-6, noise_px=1.0, seed=3)
    r = mr.reconstruct(reference, f, empty, empty, mr.ReconstructOptions(clip_max_fps=10.0, focal_length=2.0))
    assert list(r.clip_frames) == list(range(0, f.num_frames, 3))
    assert r.solution.num_frames == len(r.clip_frames)
    timewarped = r.errors["timewarped"]
    assert timewarped.shape == (f.num_frames,) and np.all(np.isfinite(timewarped))
    warped = r.timewarp.apply(reference, f.times, 1.0 / f.fps).rotations
    own = fit_error(reference.skeleton, {"timewarped": warped}, f, 2.0)
    np.testing.assert_allclose(timewarped, own["timewarped"][0], rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("field, value", [("swap_fraction", 1.5), ("outlier_fraction", -0.1), ("rho", 1.0),
                                          ("sigma_px", -1.0), ("outlier_px", (300.0, 150.0))])
def test_detector_noise_is_checked(field: str, value: object) -> None:
    with pytest.raises(mr.InvalidArgumentError, match=f"DetectorNoise.{field}"):
        DetectorNoise(**{field: value})


def test_prior_robust_angle_is_checked() -> None:
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.prior_robust_angle"):
        mr.ReconstructOptions(prior_robust_angle=-0.1).validate()


def test_one_thread_means_one_thread_and_the_result_does_not_depend_on_threads(kick_video,
                                                                               monkeypatch) -> None:
    # num_threads=1 runs the branch choice's two passes, the first whole-clip solve with the
    # camera free and steady, the prior evidence's two probes, the final whole-clip solves with
    # the proportions free and held, and the root stage and e(t)'s reference rows one after the
    # other (no Python thread started); 2 threads run each pair side by side; the
    # reconstruction and its e(t) are the same.
    import threading

    import motionrecon.clip as clip_module

    actor, feats = kick_video
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    rk = mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = mr.load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    started = []

    class Counting(threading.Thread):
        def start(self) -> None:
            started.append(self.name)
            super().start()

    monkeypatch.setattr(clip_module.threading, "Thread", Counting)
    one = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(num_threads=1))
    assert started == []
    two = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(num_threads=2))
    # The branch choice's second pass, the first solve with a steady camera, the second probe,
    # the rough solve with the proportions held (between the timewarp's refinements), then the
    # camera fits of e(t)'s original and timewarped rows.
    assert started == ["motionrecon-second-pass"] * 5
    np.testing.assert_array_equal(one.motion.rotations, two.motion.rotations)
    np.testing.assert_array_equal(one.motion.root_positions, two.motion.root_positions)
    for row in ("original", "timewarped", "reconstructed"):
        np.testing.assert_array_equal(one.errors[row], two.errors[row])


@pytest.fixture(scope="module")
def kick_pairing():
    """CMU 10_02's kick (the actor), and 10_01's kick as the reference with both keytimes."""
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    rk = mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = mr.load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    return actor, ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1), rk, vk


def test_the_clip_focal_length_follows_the_video_not_the_start(kick_pairing) -> None:
    # The focal length is an unknown of the whole-clip solves: from starts a factor of 4
    # apart the estimate is the same, and a longer lens gives a longer estimate.
    actor, reference, rk, vk = kick_pairing
    estimates = {}
    for focal in (1.0, 4.0):
        feats = synthesize_features(actor, TrackingCamera(focal_length=focal), fps=25.0, start=2.25, end=3.45,
                                    noise_px=2.0, seed=1)
        got = [mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(focal_start=s)).focal_length
               for s in (1.0, 4.0)]
        assert abs(got[0] - got[1]) < 0.05 * got[0], (focal, got)
        estimates[focal] = got[0]
    assert 0.5 < estimates[1.0] < 1.5 and 2.5 < estimates[4.0] < 6.0, estimates


def test_a_telephoto_video_is_reconstructed_with_its_focal_length_estimated(kick_pairing) -> None:
    # f = 8 at the accuracy suites' 6 m: a search over whole-clip solves from one start failed
    # here ("a feature point is behind its camera" for its candidate at f = 0.5) and, from
    # 12 m, could not go beyond f = 4; the estimate inside the solves moves 1/f from the start
    # a step at a time.
    actor, reference, rk, vk = kick_pairing
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0, distance=6.0,
                                                      focal_length=8.0), fps=25.0, start=2.25, end=3.45,
                                noise_px=2.0, seed=4)
    r = mr.reconstruct(reference, feats, rk, vk)
    assert 6.0 < r.focal_length < 11.0 and r.physics.fit_rms_px < 10.0, (r.focal_length, r.physics.fit_rms_px)
    # Far from the start, the per-frame solves ran again from the first estimate
    # (ReconstructOptions.focal_restart; on the accuracy suites shot at f = 8 it gains 2-8 mm).
    once = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(focal_restart=math.inf))
    assert r.branches["focal_restart"] > 2.0 * 1.73 and "focal_restart" not in once.branches
    assert r.focal_length != once.focal_length
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.focal_restart"):
        mr.ReconstructOptions(focal_restart=1.0).validate()


def test_a_steady_tilt_holds_the_cameras_pitch(kick_pairing) -> None:
    # ClipSolverOptions.camera_tilt_rate_sigma: off by default; on, the solved cameras' pitch
    # varies less over the clip (the video's camera did not tilt at all).
    from motionrecon import _core

    actor, reference, rk, vk = kick_pairing
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0), fps=25.0, start=2.25,
                                end=3.45, noise_px=2.0, seed=2)

    def pitch_range(options: _core.ClipSolverOptions) -> float:
        cams = mr.reconstruct(reference, feats, rk, vk,
                              mr.ReconstructOptions(clip=options, camera="pans")).clip.cameras
        q = _core.quat_exp(np.ascontiguousarray(cams[:, :3]))
        # The camera's z axis in the world, R^T e_z: e_z rotated by the inverse (conjugate).
        view = _core.quat_rotate(q * [1.0, -1.0, -1.0, -1.0], np.tile([0.0, 0.0, 1.0], (len(q), 1)))
        pitch = np.degrees(np.arcsin(view[:, 1]))
        return float(pitch.max() - pitch.min())

    assert np.isinf(_core.ClipSolverOptions().camera_tilt_rate_sigma)
    steady = _core.ClipSolverOptions()
    steady.camera_tilt_rate_sigma = 0.05
    free, held = pitch_range(_core.ClipSolverOptions()), pitch_range(steady)
    assert held < 0.5 * free and held < 1.0, (free, held)
    steady.camera_tilt_rate_sigma = 0.0
    with pytest.raises(ValueError, match="camera_tilt_rate_sigma"):
        mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(clip=steady))


def _view_axes(cams: np.ndarray) -> np.ndarray:
    """(F, 3) each camera's z axis in the world, R^T e_z (minus its viewing direction)."""
    from motionrecon.physics import camera_view_directions

    return -camera_view_directions(cams[:, :3])


def test_the_steady_camera_terms_cost_what_the_solver_counts(kick_pairing) -> None:
    # clip.steady_camera_cost (the evidence for a steady camera leaves these terms out) against
    # the core's objective: the same start with and without the heading and tilt rates.
    from motionrecon import _core
    from motionrecon.clip import solve_clip, steady_camera_cost

    actor, reference, rk, vk = kick_pairing
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0, pan=30.0), fps=25.0,
                                start=2.25, end=3.45, noise_px=2.0, seed=2)
    r = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions(camera="pans"))
    cams = r.clip.cameras  # a panning camera's, as solved
    skeleton = reference.skeleton
    points = [skeleton.point_index(n) for n in feats.point_names]
    f, j = feats.num_frames, skeleton.num_joints
    rest = np.tile([1.0, 0.0, 0.0, 0.0], (f, j, 1))
    theta = np.zeros((f, _core.solver_dof_count(skeleton)))
    plain = _core.ClipSolverOptions()
    plain.max_iterations = 0
    steady = _core.ClipSolverOptions()
    steady.max_iterations = 0
    steady.camera_heading_rate_sigma = 0.2
    steady.camera_tilt_rate_sigma = 0.3
    pts = np.where(feats.confidences[..., None] > 0, feats.points, 0.0)

    def cost(opts):
        # (Everything but the cameras is arbitrary: the two objectives differ by the steady terms.)
        return solve_clip(skeleton, rest, pts, points, feats.confidences, theta, cams, np.zeros((f, 3)),
                             (), 1.0 / feats.fps, r.focal_length, opts).initial_cost

    added = cost(steady) - cost(plain)
    assert added > 0.0
    assert steady_camera_cost(cams, 1.0 / feats.fps, steady) == pytest.approx(added, rel=1e-9)
    assert steady_camera_cost(cams, 1.0 / feats.fps, plain) == 0.0


def test_the_camera_is_held_steady_where_the_clip_shows_it(kick_pairing) -> None:
    # camera="auto" (the default): a camera that follows the actor without turning is held
    # steady, its heading then nearly constant; one that pans at 45 deg/s is left to pan.
    actor, reference, rk, vk = kick_pairing

    def run(pan: float, camera: str = "auto", threads: int = 2, clip=None):
        feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0, pan=pan), fps=25.0,
                                    start=2.25, end=3.45, noise_px=2.5, seed=2)
        r = mr.reconstruct(reference, feats, rk, vk,
                           mr.ReconstructOptions(camera=camera, num_threads=threads, clip=clip))
        v = _view_axes(r.clip.cameras)
        heading = np.degrees(np.unwrap(np.arctan2(v[:, 0], v[:, 2])))
        return r, float(heading.max() - heading.min())

    still, still_span = run(0.0)
    assert still.branches["steady_camera"]["steady"] is True, still.branches["steady_camera"]
    moving, moving_span = run(45.0)
    assert moving.branches["steady_camera"]["steady"] is False, moving.branches["steady_camera"]
    assert moving_span > 30.0  # it pans about 54 degrees over the 1.2 s
    _, free_span = run(0.0, "pans")
    assert still_span < 0.5 * free_span, (still_span, free_span)
    # One thread solves the pair one after the other: the same choice and motion, bit for bit.
    alone, _ = run(0.0, threads=1)
    assert alone.branches["steady_camera"] == still.branches["steady_camera"]
    np.testing.assert_array_equal(alone.motion.rotations, still.motion.rotations)
    # Options that set both steady terms leave "auto" nothing to choose: held, no evidence.
    both = mr.ClipSolverOptions()
    both.camera_heading_rate_sigma = both.camera_tilt_rate_sigma = 0.5
    given, _ = run(45.0, clip=both)
    assert given.branches["steady_camera"]["evidence"] is None
    assert given.branches["steady_camera"]["heading_rate_sigma"] == 0.5
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.camera"):
        mr.ReconstructOptions(camera="tripod").validate()


def test_a_panning_camera_keeps_its_tilt_where_the_features_are_clean(kick_pairing, monkeypatch) -> None:
    # camera="auto" with the camera left to pan: the solves after the first hold its tilt rate
    # as far as the measured noise allows (reconstruct.TILT_NOISE), not at all at 8 px;
    # camera="pans", or options that set the heading's rate, leave it as they say.
    import sys

    from motionrecon.outputs import _camera_line

    rec = sys.modules["motionrecon.reconstruct"]  # (the package's reconstruct() shadows the module)
    tilts: list[float] = []
    solve = rec.solve_clip

    def spy(*args, **kwargs):
        tilts.append(args[11].camera_tilt_rate_sigma)
        return solve(*args, **kwargs)

    monkeypatch.setattr(rec, "solve_clip", spy)
    actor, reference, rk, vk = kick_pairing

    def branch(noise: float, camera: str = "auto", clip=None) -> dict:
        feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0, pan=45.0), fps=25.0,
                                    start=2.25, end=3.45, noise_px=noise, seed=2)
        tilts.clear()
        options = mr.ReconstructOptions(camera=camera, clip=clip)
        return mr.reconstruct(reference, feats, rk, vk, options).branches

    clean = branch(2.5)
    assert clean["steady_camera"]["steady"] is False and clean["steady_camera"]["heading_rate_sigma"] is None
    share = rec._clean_share(clean["feature_sigma"], rec.TILT_NOISE)
    assert share > 0.5, clean["feature_sigma"]
    held = rec.STEADY_TILT_SIGMA / share
    assert clean["steady_camera"]["tilt_rate_sigma"] == pytest.approx(held)
    # The first pair: free (no tilt term) and steady (0.1); every solve after them: held.
    assert tilts[:2] == [np.inf, rec.STEADY_TILT_SIGMA] or tilts[:2] == [rec.STEADY_TILT_SIGMA, np.inf]
    assert len(tilts) > 2 and all(t == pytest.approx(held) for t in tilts[2:]), tilts
    assert "free to pan, its tilt rate sigma" in _camera_line(clean["steady_camera"])
    noisy = branch(8.0)
    assert noisy["feature_sigma"] > rec.TILT_NOISE[1]
    assert noisy["steady_camera"]["tilt_rate_sigma"] is None
    assert branch(2.5, "pans")["steady_camera"]["tilt_rate_sigma"] is None
    heading = mr.ClipSolverOptions()
    heading.camera_heading_rate_sigma = 5.0
    own = branch(2.5, clip=heading)["steady_camera"]
    assert own["heading_rate_sigma"] == 5.0
    assert own["tilt_rate_sigma"] in (None, rec.STEADY_TILT_SIGMA)  # (steady or not, by the evidence)
    assert own["tilt_rate_sigma"] is None or own["steady"] is True
    # The share across the band: 1 below it, 0 above, linear between.
    low, high = rec.TILT_NOISE
    assert rec._clean_share(0.5 * low, rec.TILT_NOISE) == 1.0
    assert rec._clean_share(2 * high, rec.TILT_NOISE) == 0.0
    assert rec._clean_share(0.5 * (low + high), rec.TILT_NOISE) == pytest.approx(0.5)


def test_a_long_clip_shows_its_camera_on_its_middle_frames(kick_pairing, monkeypatch) -> None:
    # Beyond PROPORTION_FRAMES the steady camera is decided on the middle PROPORTION_FRAMES
    # frames (the evidence per pair of them), then the whole clip is solved with the choice:
    # its later solves start from the free first solve of every frame and hold the camera.
    import sys

    reconstruct_module = sys.modules["motionrecon.reconstruct"]
    actor, reference, rk, vk = kick_pairing
    monkeypatch.setattr(reconstruct_module, "PROPORTION_FRAMES", 24)
    # (This kick's still camera sits near the default threshold on 24 frames: 0.29-0.36.)
    monkeypatch.setattr(reconstruct_module, "STEADY_EVIDENCE", 0.6)
    per_pair = {}
    for pan, steady in ((0.0, True), (45.0, False)):
        feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=15.0, pan=pan), fps=25.0,
                                    start=2.25, end=3.45, noise_px=2.5, seed=2)
        assert feats.num_frames > 24
        r = mr.reconstruct(reference, feats, rk, vk, mr.ReconstructOptions())
        got = r.branches["steady_camera"]
        assert got["steady"] is steady, (pan, got)
        assert got["evidence"] == pytest.approx(23 * got["per_frame_pair"])
        per_pair[pan] = got["per_frame_pair"]
        v = _view_axes(r.clip.cameras)
        span = np.ptp(np.degrees(np.unwrap(np.arctan2(v[:, 0], v[:, 2]))))
        assert (span < 3.0) if steady else (span > 30.0), (pan, span)
    assert per_pair[45.0] > 4 * per_pair[0.0], per_pair


def test_side_by_side_waits_for_the_other_thread_whatever_signal_lands() -> None:
    # A signal's exception in the caller (Ctrl-C) must not leave the other thread running in
    # the core while the interpreter unwinds or shuts down: that aborted the process.
    import os
    import signal
    import threading
    import time

    from motionrecon.clip import _side_by_side

    class Stop(Exception):
        pass

    def handler(signum, frame):
        raise Stop()

    previous = signal.signal(signal.SIGTERM, handler)
    done = threading.Event()

    def second() -> None:
        time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)  # lands while the caller waits for this thread
        time.sleep(0.3)
        done.set()

    try:
        with pytest.raises(Stop):
            _side_by_side(lambda: None, second)
        assert done.is_set()  # raised only once the other thread was done
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.fixture(scope="module")
def near_copy_and_other():
    # The measurement condition (60 degrees, pitched, 25 Hz, 2.5 px, 15% missing). The
    # walk's steps 3 and 5 are nearly the same motion (the timewarped reference is 10 mm off);
    # two different kicks are not (62 mm).
    from motionrecon.accuracy import Condition, pairing_inputs

    cond = Condition(view="60 pitched", noise_px=2.5, occlusion=0.15, fps=25.0)
    near = pairing_inputs(DATA, "cmu_10_04_walk", "cmu_10_04_walk", "strike", 3, 5, cond)
    other = pairing_inputs(DATA, "cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "impact", 0, 0, cond)
    return near, other


def _mpjpe(x, result) -> float:
    from motionrecon.evaluate import evaluate

    names = [n for n in x.features.point_names if n in x.truth.skeleton.point_names]
    return evaluate(result.motion, x.truth, x.truth_start, names, x.video_keytimes).mpjpe_features_mm


def test_the_prior_tightens_where_the_reference_is_nearly_the_actors_motion(near_copy_and_other,
                                                                          tmp_path) -> None:
    from motionrecon.reconstruct import PRIOR_TAU, PRIOR_TIGHTEST

    near, other = near_copy_and_other
    default = mr.ReconstructOptions()
    run = lambda x, **kw: mr.reconstruct(x.reference, x.features, x.reference_keytimes,  # noqa: E731
                                         x.video_keytimes, replace(default, **kw))
    r_near, r_other = run(near), run(other)
    e_near, e_other = r_near.branches["prior_evidence"], r_other.branches["prior_evidence"]
    # The near copy's corrections spread far less than the different kicks'.
    assert e_near["tau"] < 0.5 * PRIOR_TAU < PRIOR_TAU < e_other["tau"]
    assert PRIOR_TIGHTEST * default.prior_sigma <= e_near["prior_sigma"] < 0.8 * default.prior_sigma
    assert e_other["prior_sigma"] == default.prior_sigma
    # report.json keeps what was measured; report.md says so only where the prior was tightened.
    import json

    from motionrecon.outputs import write_outputs

    for x, r, tightened in ((near, r_near, True), (other, r_other, False)):
        out = tmp_path / ("near" if tightened else "other")
        write_outputs(r, x.features, out, {"test": True}, figures=False)
        saved = json.loads((out / "report.json").read_text())["clip_solve"]["prior_evidence"]
        assert saved["prior_sigma"] == pytest.approx(r.branches["prior_evidence"]["prior_sigma"])
        assert saved["tau"] == pytest.approx(r.branches["prior_evidence"]["tau"])
        assert ("the prior was tightened" in (out / "report.md").read_text()) == tightened
    # And it is closer to the truth for it (14 -> 11 mm when measured); the kick, its prior kept,
    # is exactly as without the probe.
    off_near, off_other = run(near, prior_from_clip=False), run(other, prior_from_clip=False)
    assert "prior_evidence" not in off_near.branches
    assert _mpjpe(near, r_near) < _mpjpe(near, off_near) - 1.0
    np.testing.assert_array_equal(r_other.motion.rotations, off_other.motion.rotations)


def test_timing_prior_scales_follow_each_joints_speed() -> None:
    from motionrecon.clip import timing_prior_scales

    # Joint 1 turns about x at 2 rad/s, joint 0 stands still, at 25 Hz.
    dt, speed = 0.04, 2.0
    angle = speed * dt * np.arange(6)
    q = np.zeros((6, 2, 4))
    q[:, 0, 0] = 1.0
    q[:, 1, 0], q[:, 1, 1] = np.cos(angle / 2), np.sin(angle / 2)
    scales = timing_prior_scales(q, dt, 0.04, 0.087)
    np.testing.assert_allclose(scales[:, 0], 1.0)
    np.testing.assert_allclose(scales[:, 1], 1.0 / (1.0 + (speed * 0.04 / 0.087) ** 2), rtol=1e-9)
    # Faster is less sure; no timing, or one frame, is 1 everywhere.
    assert np.all(timing_prior_scales(np.concatenate([q[::2], q[::2]])[:6], dt, 0.04, 0.087)[1:2, 1]
                  < scales[1:2, 1])
    np.testing.assert_array_equal(timing_prior_scales(q, dt, 0.0, 0.087), 1.0)
    np.testing.assert_array_equal(timing_prior_scales(q[:1], dt, 0.04, 0.087), 1.0)


def test_timing_prior_spread_is_the_references_dof_velocity() -> None:
    from motionrecon.clip import timing_prior_scales, timing_prior_spread

    # The reference's left hip turns about its x axis at 2 rad/s, its knee about its own axis
    # at 3 rad/s, the rest stands still: the spread is that velocity times the timing, in prior
    # sigmas, in their DOF (the solver's: no root translation).
    skeleton = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh").skeleton
    dofs = skeleton.dof_map
    hip, knee = skeleton.joint_names.index("LeftUpLeg"), skeleton.joint_names.index("LeftLeg")
    dt, frames = 0.04, 5
    q = np.zeros((frames, skeleton.num_joints, 4))
    q[..., 0] = 1.0
    t = dt * np.arange(frames)
    q[:, hip] = mr.rotation.quat_exp(np.outer(2.0 * t, [1.0, 0.0, 0.0]))
    q[:, knee] = mr.rotation.quat_exp(np.outer(3.0 * t, dofs.axes(knee)[0]))
    spread = timing_prior_spread(skeleton, q, dt, 0.08, 0.087)
    skip = 3 if dofs.root_translation else 0
    assert spread.shape == (frames, dofs.num_dofs - skip)
    expected = np.zeros_like(spread)
    expected[:, dofs.joint_offsets[hip] - skip] = 2.0 * 0.08 / 0.087
    expected[:, dofs.joint_offsets[knee] - skip] = 3.0 * 0.08 / 0.087
    np.testing.assert_allclose(spread, expected, atol=1e-9)
    np.testing.assert_array_equal(timing_prior_spread(skeleton, q, dt, 0.0, 0.087), 0.0)
    # Speeding up (angle 5 t^2 about the hip's z): central differences give 10 t inside, the
    # ends their one-sided differences; with the isotropic factors s each joint's spread is
    # sqrt(s) of it (in units of its loosened sigma).
    q[:, hip] = mr.rotation.quat_exp(np.outer(5.0 * t ** 2, [0.0, 0.0, 1.0]))
    spread = timing_prior_spread(skeleton, q, dt, 0.08, 0.087)
    z = spread[:, dofs.joint_offsets[hip] - skip + 2] * 0.087 / 0.08
    np.testing.assert_allclose(z[1:-1], 10.0 * t[1:-1], rtol=1e-9)
    np.testing.assert_allclose(z[[0, -1]], [5.0 * dt, 5.0 * (t[-1] ** 2 - t[-2] ** 2) / dt], rtol=1e-9)
    scales = timing_prior_scales(q, dt, 0.04, 0.087)
    scaled = timing_prior_spread(skeleton, q, dt, 0.08, 0.087, scales)
    np.testing.assert_allclose(scaled[:, dofs.joint_offsets[hip] - skip + 2],
                               spread[:, dofs.joint_offsets[hip] - skip + 2] * np.sqrt(scales[:, hip]))
    assert np.all(scales[1:, hip] < 1.0)
    for bad, name in (((dt, -0.1, 0.087), "timing"), ((0.0, 0.08, 0.087), "frame_time"),
                      ((dt, 0.08, 0.0), "prior_sigma")):
        with pytest.raises(mr.InvalidArgumentError, match=f"timing_prior_spread: {name}"):
            timing_prior_spread(skeleton, q, *bad)


def test_the_prior_makes_room_for_the_references_timing_where_the_features_are_clean(
        near_copy_and_other, tmp_path) -> None:
    from motionrecon.reconstruct import PRIOR_TIMING_NOISE

    _, other = near_copy_and_other
    run = lambda x, **kw: mr.reconstruct(x.reference, x.features, x.reference_keytimes,  # noqa: E731
                                         x.video_keytimes, mr.ReconstructOptions(**kw))
    r = run(other)
    timing = r.branches["prior_timing"]
    assert timing["feature_sigma"] < PRIOR_TIMING_NOISE[1] and 0.0 < timing["timing_s"] <= 0.04, timing
    assert timing["along_s"] == pytest.approx(2.0 * timing["timing_s"])
    off = run(other, prior_timing=0.0, prior_timing_along=0.0)
    assert off.branches["prior_timing"]["timing_s"] == off.branches["prior_timing"]["along_s"] == 0.0
    # The kick's fast leg: closer to the truth with room for the timing (2.5 px, measured
    # 18.3 -> 16.9 mm).
    assert _mpjpe(other, r) < _mpjpe(other, off) - 0.3
    from motionrecon.outputs import write_outputs

    write_outputs(r, other.features, tmp_path, {"test": True}, figures=False)
    import json

    saved = json.loads((tmp_path / "report.json").read_text())["clip_solve"]["prior_timing"]
    assert saved["timing_s"] == pytest.approx(timing["timing_s"])
    # Under a detector's errors the measured noise is above the band: nothing changes.
    from motionrecon.accuracy import pairing_inputs

    hard = pairing_inputs(DATA, "cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "impact", 0, 0, HARD)
    noisy = run(hard)
    assert noisy.branches["prior_timing"]["feature_sigma"] > PRIOR_TIMING_NOISE[1]
    assert noisy.branches["prior_timing"]["timing_s"] == 0.0
    np.testing.assert_array_equal(noisy.motion.rotations,
                                  run(hard, prior_timing=0.0, prior_timing_along=0.0).motion.rotations)
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.prior_timing"):
        mr.ReconstructOptions(prior_timing=-0.01).validate()
    with pytest.raises(mr.InvalidArgumentError, match="ReconstructOptions.prior_timing_along"):
        mr.ReconstructOptions(prior_timing_along=math.inf).validate()


def test_prior_evidence_counts_what_the_features_determine(near_copy_and_other) -> None:
    # gamma (the corrections' parameters the features determine) falls as the prior stiffens,
    # and never exceeds the present coordinates; the estimate is repeatable (a seeded probe).
    from motionrecon.clip import prior_evidence, solve_clip

    _, x = near_copy_and_other
    r = mr.reconstruct(x.reference, x.features, x.reference_keytimes, x.video_keytimes)
    sk = x.reference.skeleton
    points = [sk.point_index(n) for n in x.features.point_names]
    feats = np.where(x.features.confidences[..., None] > 0, x.features.points, 0.0)
    warped = r.timewarp.apply(x.reference, x.features.times, 1.0 / x.features.fps)
    gammas = []
    for weight in (1e-5, 1e-3, 1e-1):  # the default's is about 1e-3 at 2.5 px
        opts = mr.ClipSolverOptions()
        opts.prior_weight = weight
        opts.max_iterations = 4
        start = solve_clip(sk, warped.rotations, feats, points, x.features.confidences,
                           np.zeros_like(r.clip.theta), r.clip.cameras, r.clip.root_positions,
                           (), 1.0 / x.features.fps, r.focal_length, opts)
        e = prior_evidence(sk, warped.rotations, feats, points, x.features.confidences, start,
                           1.0 / x.features.fps, opts)
        # On one thread the same (the runs are each on one thread either way).
        assert e == prior_evidence(sk, warped.rotations, feats, points, x.features.confidences, start,
                                   1.0 / x.features.fps, opts, num_threads=1)
        assert math.isfinite(e["tau"])
        gammas.append(e["gamma"])
    present = 2 * int(np.count_nonzero(x.features.confidences > 0))
    # (Measured: 240, 200 and 45 of 824.)
    assert 0.5 * present > gammas[0] > gammas[1] > 3 * gammas[2] > 0
    # A prior so stiff that the features pin nothing down: no estimate (tau inf, no tightening).
    opts.prior_weight = 1e4
    e = prior_evidence(sk, warped.rotations, feats, points, x.features.confidences, start,
                       1.0 / x.features.fps, opts)
    assert e["gamma"] < 1.0 and e["tau"] == math.inf


def test_predicted_features_leave_out_frames_without_a_camera(kick_video) -> None:
    # The features every frame's camera predicts, and NaN for a frame whose camera is missing
    # (NaN), degenerate (gamma <= 0) or has a point behind it; the others as one frame at a time.
    from motionrecon.clip import predicted_features

    actor, feats = kick_video
    sk = actor.skeleton
    points = [sk.point_index(n) for n in feats.point_names]
    f = feats.num_frames
    rotations = actor.sample(feats.times)[1]
    theta = np.zeros((f, mr.solver.solve_frames(sk, rotations[:1], feats.points[:1], points,
                                                 feats.confidences[:1]).theta.shape[1]))
    cams = np.tile([0.1, 0.2, 0.3, 5.0, 0.0, 0.0], (f, 1))
    cams[1, 0] = np.nan
    cams[2, 3] = 0.0
    cams[3, 3] = 1e-3  # a point behind the camera at f = 2
    with np.errstate(all="raise"):
        p = predicted_features(sk, rotations, points, theta, cams, 2.0)
    bad = np.isnan(p).any(axis=(1, 2))
    assert list(np.nonzero(bad)[0]) == [1, 2, 3]
    pos = mr.kinematics.Kinematics(sk).forward(np.zeros((1, 3)), rotations[:1])[0, points]
    one = mr.solver.project(pos, cams[0, :3], float(cams[0, 3]), cams[0, 4:6], 2.0)
    np.testing.assert_allclose(p[0], one, atol=1e-12)


def test_a_long_clip_is_probed_on_its_middle_frames(near_copy_and_other, monkeypatch) -> None:
    # Beyond PROPORTION_FRAMES the probe runs on the middle PROPORTION_FRAMES frames at the clip's
    # own rate (every stride-th frame would loosen the smoothness terms and shrink tau): the kick
    # probed on 24 of its frames tells about what all of them tell, and is not tightened either.
    import sys

    reconstruct_module = sys.modules["motionrecon.reconstruct"]
    from motionrecon.reconstruct import PRIOR_TAU

    _, x = near_copy_and_other
    run = lambda: mr.reconstruct(x.reference, x.features, x.reference_keytimes,  # noqa: E731
                                 x.video_keytimes).branches["prior_evidence"]
    whole = run()
    assert x.features.num_frames > 24
    monkeypatch.setattr(reconstruct_module, "PROPORTION_FRAMES", 24)
    middle = run()
    assert middle["gamma"] < 0.9 * whole["gamma"]  # fewer frames, fewer parameters determined
    assert 0.67 < middle["tau"] / whole["tau"] < 1.5
    assert middle["tau"] > PRIOR_TAU
