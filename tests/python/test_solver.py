"""The per-frame pose + camera solver from Python: accuracy on synthetic views of real mocap, and bad
input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import motionrecon as mr

FEATURES = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
            "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
            "RightHand"]


def synthetic(kick: mr.Motion, frames: int = 5, perturb: float = 0.15, noise: float = 0.0,
              focal: float = math.inf, seed: int = 0):
    """Truth = reference (+) random theta, seen by a known tracking camera."""
    s = kick.skeleton
    rng = np.random.default_rng(seed)
    k = mr.kinematics.Kinematics(s)
    idx = [s.point_index(n) for n in FEATURES]
    ref = kick.rotations[500 : 500 + 4 * frames : 4]
    feats = np.zeros((frames, len(idx), 2))
    for f in range(frames):
        theta = np.concatenate([np.zeros(3), rng.uniform(-perturb, perturb, mr._core.solver_dof_count(s))])
        _, rots = k.apply_dofs(np.zeros(3), ref[f], theta)
        pts = k.forward(np.zeros(3), rots)[idx]
        feats[f] = mr.solver.project(pts, np.array([0.05, 1.5, 0.0]), 2.3, np.array([0.1, 0.0]), focal)
    return ref, feats + noise * rng.normal(size=feats.shape)


def test_zero_noise_fits_exactly(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick)
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, prior_weight=1e-8,
                                 function_tolerance=1e-14, parameter_tolerance=1e-14)
    assert sol.errors.max() < 1e-10
    assert np.all(sol.initial_errors > 1e-3)
    assert all(c == "pelvis_and_hips" for c in sol.initial_camera)
    assert np.all(sol.flags & mr.solver.FrameFlag.CONVERGED)
    assert sol.theta.shape == (5, 37) and sol.dof_vectors().shape == (5, 40)
    assert "PoseSolver: 5 frames" in sol.report
    # The solved poses reproduce the features through the solved cameras.
    k = mr.kinematics.Kinematics(kick.skeleton)
    rots = sol.rotations()
    idx = [kick.skeleton.point_index(n) for n in FEATURES]
    for f in range(5):
        pts = k.forward(np.zeros(3), rots[f])[idx]
        img = mr.solver.project(pts, sol.camera_rotations[f], sol.gammas[f], sol.root_images[f])
        np.testing.assert_allclose(img, feats[f], atol=1e-5)


def test_perspective_and_missing_root(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, focal=3.0, noise=0.002, seed=1)
    feats[1, 0] = np.nan  # root feature missing in frame 1
    feats[3, [4, 13]] = np.nan
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, focal_length=3.0, prior_weight=1e-4)
    assert sol.flags[1] & mr.solver.FrameFlag.ROOT_IMAGE_ESTIMATED
    assert not sol.flags[0] & mr.solver.FrameFlag.ROOT_IMAGE_ESTIMATED
    present = np.isfinite(feats[..., 0]).sum(axis=1)
    floor = 2 * present * 0.002**2  # expected eq. 13 of the truth
    assert np.all(sol.errors < 3 * floor)
    joint = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, focal_length=3.0, prior_weight=1e-4,
                                   strategy="alternating", max_rounds=200)
    np.testing.assert_allclose(joint.errors, sol.errors, rtol=0.3, atol=1e-6)


def test_thread_count_does_not_change_results(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=6, noise=0.002, seed=2)
    a = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, num_threads=1)
    b = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, num_threads=2)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.gammas, b.gammas)


def test_options_object_and_overrides(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=2)
    opts = mr.SolverOptions(prior_weight=1e-2, loss="cauchy", loss_scale=0.01)
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, options=opts, max_iterations=5)
    assert np.all(sol.iterations <= 5 + 5)  # per sub-solve limit
    with pytest.raises(TypeError, match="unknown option 'omega'"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, omega=1.0)
    with pytest.raises(ValueError, match="SolverOptions.focal_length"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, focal_length=-2.0)
    with pytest.raises(ValueError, match="'joint', 'alternating'"):
        mr.SolverOptions(strategy="random")


@pytest.mark.parametrize(
    "change, error, says",
    [
        (lambda r, f, c: (r[:, :30], f, c), ValueError, r"reference_rotations: expected .* \(any, 31, 4\)"),
        (lambda r, f, c: (r, f[:, :5], c), ValueError, r"features: expected .* \(2, 17, 2\)"),
        (lambda r, f, c: (r, f, -c), ValueError, r"PoseProblem.weights\[frame 0, point 'Hips'\]"),
        (lambda r, f, c: (r, f, 0 * c), ValueError, "every feature of every frame is missing"),
        (lambda r, f, c: (r * 2.0, f, c), ValueError, "not a unit quaternion"),
        (lambda r, f, c: (r, np.where(np.arange(17)[None, :, None] == 3, np.nan, f), c), ValueError,
         r"PoseProblem.features\[frame 0, point 'LeftFoot'\]: not finite"),
        (lambda r, f, c: (r, f, c[:, :3]), ValueError, "confidences"),
        (lambda r, f, c: (r, "text", c), TypeError, "features"),
    ],
)
def test_bad_input_raises_never_aborts(kick: mr.Motion, change, error, says) -> None:
    ref, feats = synthetic(kick, frames=2)
    conf = np.ones(feats.shape[:2])
    r, f, c = change(ref, feats, conf)
    with pytest.raises(error, match=says):
        mr.solver.solve_frames(kick.skeleton, r, f, FEATURES, confidences=c)


def test_unknown_point_names(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=1)
    with pytest.raises(ValueError, match="unknown point 'Nose'"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES[:-1] + ["Nose"])
    with pytest.raises(TypeError, match="single string"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, "Hips")  # type: ignore[arg-type]


def test_frame_with_too_few_features_is_flagged(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=3)
    feats[1, 1:] = np.nan
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES)
    assert sol.flags[1] & mr.solver.FrameFlag.TOO_FEW_FEATURES
    assert "TOO_FEW_FEATURES" in sol.flag_names(1)
    np.testing.assert_array_equal(sol.theta[1], 0.0)


def test_focal_length_estimate(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=8, focal=2.0, seed=3)
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, estimate_focal_length=True,
                                 prior_weight=1e-6)
    assert sol.focal_length == pytest.approx(2.0, rel=0.1)
    assert "focal length" in sol.report


def test_review_regressions(kick: mr.Motion) -> None:
    s = kick.skeleton
    # A DOF map without rotational DOF: a clear error, not a Ceres CHECK.
    none = s.with_dof_map(mr.dof_maps.DofMap(True, [None] * s.num_joints))
    feats = np.array([[[0, 0], [0.1, 0], [-0.1, 0], [0, 0.5]]], dtype=float)
    with pytest.raises(ValueError, match="no rotational DOF"):
        mr.solver.solve_frames(none, kick.rotations[:1], feats, ["Hips", "LeftUpLeg", "RightUpLeg", "Head"],
                               backend="ceres")
    # Pixels instead of normalised coordinates are named as such.
    ref, good = synthetic(kick, frames=1)
    with pytest.raises(ValueError, match="not pixels"):
        mr.solver.solve_frames(s, ref, good * 1e4, FEATURES)
    # An extreme wide angle: a frame that cannot start is a failure, never "converged with inf".
    ref, feats = synthetic(kick, frames=3, focal=1.0, seed=5)
    with pytest.raises(ValueError, match="check focal_length"):
        mr.solver.solve_frames(s, ref, feats, FEATURES, focal_length=0.05)
    sol = mr.solver.solve_frames(s, ref, feats, FEATURES, focal_length=1.0)
    assert np.all(np.isfinite(sol.errors)) and np.all(sol.iterations >= 0)


def test_a_warm_start_fits_paper_cameras_only_where_it_needs_one(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, frames=7, noise=0.002, seed=6)
    # Frames 3 and 5 have no torso features: no camera of their own (paper 5.3), the nearest
    # frames' instead.
    torso = [FEATURES.index(n) for n in ("Hips", "LeftUpLeg", "RightUpLeg", "Neck", "Head", "LeftArm",
                                         "RightArm")]
    feats[3, torso] = feats[5, torso] = np.nan
    cold = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES)
    warm = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, warm_start=True, warm_start_chunk=3)
    assert list(cold.initial_camera) == (["pelvis_and_hips"] * 3 + ["neighbour_frame", "pelvis_and_hips",
                                                                      "neighbour_frame", "pelvis_and_hips"])
    # A chunk's first frame starts as the cold solve does (frame 3 too: its chunk waits for the
    # other frames' cameras), every other frame from its predecessor's solution.
    assert list(warm.initial_camera) == (["pelvis_and_hips", "previous_frame", "previous_frame",
                                          "neighbour_frame", "previous_frame", "previous_frame",
                                          "pelvis_and_hips"])
    # The flag still marks the frames whose features lack the pelvis and hips, warm-started or not.
    fallback = (warm.flags & mr.solver.FrameFlag.CAMERA_FALLBACK) != 0
    assert list(fallback) == [False, False, False, True, False, True, False]
    assert list(fallback) == list((cold.flags & mr.solver.FrameFlag.CAMERA_FALLBACK) != 0)
    np.testing.assert_allclose(warm.initial_cameras[[0, 3, 6]], cold.initial_cameras[[0, 3, 6]], atol=1e-12)
    solved = np.concatenate([warm.camera_rotations, warm.gammas[:, None], warm.root_images], axis=1)
    np.testing.assert_allclose(warm.initial_cameras[[1, 2, 4, 5]], solved[[0, 1, 3, 4]], atol=1e-12)


def test_given_initial_cameras_replace_the_initial_camera_fit(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, noise=0.002, seed=4)
    first = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES)
    # Starting where the first solve started gives the same solve (to the solver's tolerance:
    # the start comes back on the short arc, the same rotation as another vector).
    again = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, initial_cameras=first.initial_cameras)
    assert all(c == "given" for c in again.initial_camera)
    assert np.allclose(again.errors, first.errors, rtol=1e-5, atol=1e-15)
    # Camera-only from the solved cameras keeps the solved pose's fit for theta = 0 frames.
    cams = np.concatenate([first.camera_rotations, first.gammas[:, None], first.root_images], axis=1)
    fit = mr.solver.solve_frames(kick.skeleton, first.rotations(), feats, FEATURES, strategy="camera_only",
                                 initial_cameras=cams)
    assert np.all(fit.errors <= first.errors * (1 + 1e-6) + 1e-15)
    with pytest.raises(ValueError, match="initial_cameras"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, initial_cameras=cams[:2])
    bad = cams.copy()
    bad[1, 3] = -1.0
    with pytest.raises(ValueError, match="initial_cameras"):
        mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES, initial_cameras=bad)


def test_camera_rotation_vectors_are_on_the_short_arc(kick: mr.Motion) -> None:
    ref, feats = synthetic(kick, noise=0.002, seed=4)
    sol = mr.solver.solve_frames(kick.skeleton, ref, feats, FEATURES)
    for r in (sol.camera_rotations, sol.initial_cameras[:, :3]):
        assert np.all(np.linalg.norm(r, axis=1) <= np.pi + 1e-9)
