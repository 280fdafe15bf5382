"""The whole-clip solve (C++ ``clip_solver.h``) and the branch choice that starts it.

A frame solved alone can land on the wrong one of two near-equal minima of eq. 5 — the
camera on the mirrored side of the body, a limb bent towards instead of away from the
camera — and its neighbours on the other. :func:`choose_branches` gives every frame
candidates (its own solve, and solves started from its neighbours' solutions in a pass
forward and a pass backward through the clip) and picks, by dynamic programming over the
clip, the sequence that fits the features and turns the camera-and-body least between
frames. :func:`solve_clip` then solves all frames together with the temporal and contact
terms of docs/reconstruct.md.
"""

from __future__ import annotations

import copy
import math
import os
import signal
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._core import ClipSolverOptions
from .errors import InvalidArgumentError
from .physics import camera_view_directions
from .solver import FrameSolution, solve_frames, solved_rotations

__all__ = ["ClipContact", "ClipSolution", "ClipSolverOptions", "Faults", "choose_branches", "find_faults",
           "gauge_free_orientations", "predicted_features", "solve_clip", "steady_camera_cost",
           "timing_prior_scales", "timing_prior_spread"]

#: Left/right point pairs whose features a detector confuses (legs: where feet cross).
LEFT_RIGHT_PAIRS = (("LeftUpLeg", "RightUpLeg"), ("LeftLeg", "RightLeg"), ("LeftFoot", "RightFoot"),
                    ("LeftToeBase", "RightToeBase"), ("LeftToeBase_End", "RightToeBase_End"))

#: Levenberg-Marquardt iterations per frame for the legs-swapped candidates: a frame whose
#: legs the detector did swap converges in about as many as its own solve (6-7 on average
#: on the pipeline benchmark's 51-frame kick), the others, which the branch choice does not
#: take, ran 18 on average there (up to 41). 15 gave seven conditions of the harder and
#: classic suites to the digit, and so does 10 (the harder suite, its second seed, its f = 8
#: row, the issue's condition, broadcast and 5 px: MPJPE and PA-MPJPE equal to 0.1 mm);
#: 7 loses 0.1-0.2 mm on the harder suite's second seed, 6 up to 1 mm.
SWAPPED_MAX_ITERATIONS = 10

#: The relative cost change at which the branch choice's warm-started passes and legs-swapped
#: candidates stop (the per-frame solve's own default is 1e-6): the whole-clip solve refines
#: whichever is chosen. At 1e-4 the seven conditions of SWAPPED_MAX_ITERATIONS are equal to
#: 0.1 mm (the harder suite's second seed 0.1 mm better) and a warm pass over the 51-frame demo
#: takes 4.1 instead of 6.3 iterations a frame (3.3 -> 2.4 ms); at 1e-3 the f = 8 row loses 0.5 mm.
CANDIDATE_FUNCTION_TOLERANCE = 1e-4


@dataclass(frozen=True)
class ClipContact:
    """A stance foot's contact: skeleton point ``point`` stays at one world position (height
    ``height`` m) from video frame ``first`` to ``last`` (inclusive)."""

    foot: str
    point: int
    first: int
    last: int
    height: float
    interval: int = 0  # index of the foot's contact interval it comes from


@dataclass(frozen=True)
class ClipSolution:
    theta: np.ndarray  # (F, N)
    cameras: np.ndarray  # (F, 6): r (3), gamma, root image (2)
    root_positions: np.ndarray  # (F, 3) world
    anchors: np.ndarray  # (C, 3)
    errors: np.ndarray  # (F,) eq. 13
    contacts: tuple[ClipContact, ...]
    initial_cost: float
    final_cost: float
    iterations: int
    converged: bool
    seconds: float
    report: str
    focal_length: float = math.inf  # the problem's, or the estimate (estimate_focal_length)
    # The proportions' log scales per offset group (motionrecon.proportions), empty when held.
    log_scales: np.ndarray = field(default_factory=lambda: np.zeros(0))


def gauge_free_orientations(camera_rotations: np.ndarray, root_rotations: np.ndarray) -> np.ndarray:
    """(F, 4) exp(r) * q_root: the root's orientation as the camera sees it. Rotating the root by
    Q and the camera by Q^-1 changes nothing in the image; this product does not change either."""
    return _core.quat_multiply(_core.quat_exp(np.asarray(camera_rotations, dtype=float)),
                               np.asarray(root_rotations, dtype=float))


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def _candidate(sol: FrameSolution) -> dict:
    return {"theta": sol.theta,
            "cams": np.concatenate([sol.camera_rotations, sol.gammas[:, None], sol.root_images], 1),
            "objective": sol.objectives, "orientation": gauge_free_orientations(sol.camera_rotations,
                                                                                sol.root_rotations),
            "errors": sol.errors, "root_rotations": sol.root_rotations}


def swap_legs(point_names: Sequence[str], features: np.ndarray, confidences: np.ndarray,
              frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Features and confidences with the left and right leg points exchanged (in ``frames``, a
    boolean mask; default every frame)."""
    names = list(point_names)
    pairs = [(names.index(a), names.index(b)) for a, b in LEFT_RIGHT_PAIRS if a in names and b in names]
    f = np.array(features, dtype=float)
    c = np.array(confidences, dtype=float)
    rows = np.arange(f.shape[0]) if frames is None else np.nonzero(frames)[0]
    for a, b in pairs:
        f[np.ix_(rows, [a, b])] = f[np.ix_(rows, [b, a])]
        c[np.ix_(rows, [a, b])] = c[np.ix_(rows, [b, a])]
    return f, c


def _resolved_threads(num_threads: object) -> int:
    """The threads a num_threads option means (0: every core), as the core resolves it."""
    n = int(num_threads) if isinstance(num_threads, (int, np.integer)) else 0
    return n if n > 0 else (os.cpu_count() or 1)


def _side_by_side(first, second) -> None:
    """first() here and second() on another thread (motionrecon-second-pass); the first error
    of either is raised."""
    errors: list[BaseException] = []

    def run_second() -> None:
        try:
            second()
        except BaseException as e:  # re-raised in the caller's thread below
            errors.append(e)

    other = threading.Thread(target=run_second, name="motionrecon-second-pass")
    # The other thread runs in the core; the interpreter must never unwind or shut down under
    # it (its return into Python then aborts the process). So signals are held while it starts
    # and while it is joined, and a signal's exception (Ctrl-C: KeyboardInterrupt), which Python
    # raises only at a call or a loop's jump back, is kept until the thread is done.
    mask = getattr(signal, "pthread_sigmask", None)
    signals = {signal.SIGINT, signal.SIGTERM}
    held = mask(signal.SIG_BLOCK, signals) if mask else None  # (may raise: nothing started yet)
    started = False
    try:
        other.start()  # with the signals held it cannot be interrupted
        started = True
        if mask:
            mask(signal.SIG_SETMASK, held)
        first()
    finally:
        pending: BaseException | None = None
        while started:
            try:
                if mask:
                    mask(signal.SIG_BLOCK, signals)
                other.join()
                break
            except BaseException as e:  # raised below, once the thread is done
                pending = pending or e
        if mask:
            mask(signal.SIG_SETMASK, held)
        if pending is not None:
            raise pending
    if errors:
        raise errors[0]


def choose_branches(skeleton: _core.Skeleton, reference_rotations: np.ndarray, features: np.ndarray,
                    points: Sequence[int], confidences: np.ndarray, first: FrameSolution,
                    turn_sigma: float, feature_sigma: float, point_names: Sequence[str] | None = None,
                    pose_sigma: float = 0.25, **solver_options: object) -> tuple[dict, dict]:
    """Pick, per frame, one of several per-frame solutions so that the clip is continuous.

    Candidates of frame k: ``first`` (each frame from paper 5.3's camera); a pass forward and
    a pass backward through the clip in which every frame starts from its neighbour's
    solution (camera and correction theta); and, given ``point_names`` with left and right
    leg points, each frame solved with its leg features swapped (a detector's left/right
    confusion); the candidates other than ``first`` stop at CANDIDATE_FUNCTION_TOLERANCE. The
    choice minimises, by dynamic programming over the clip,

        sum_k objective_k / feature_sigma^2
        + sum_k (turn_k / turn_sigma)^2 + |theta_k - theta_(k-1)|^2 / pose_sigma^2,

    with turn_k the angle (radians) between the gauge-free orientations
    (``gauge_free_orientations``) of frames k-1 and k, and the objective eq. 5 at each
    solution. Returns the chosen start (theta (F, N), cams (F, 6), root_rotations, errors,
    swapped (F,) bool) and a summary.
    """
    f = first.num_frames
    cands = [_candidate(first)]
    names = ["own"]
    opts = dict(solver_options)
    opts.pop("estimate_focal_length", None)
    # (A looser tolerance the caller gave stays; a tighter one is not needed for a candidate.)
    opts["function_tolerance"] = max(CANDIDATE_FUNCTION_TOLERANCE, float(opts.get("function_tolerance", 0.0)))
    # The two passes run side by side (the solver releases the GIL); a long clip is cut into
    # chunks of 128 frames, each warm-started from its own first frame, solved in parallel.
    chunk = f if f <= 256 else 128
    passes = {}

    def run_pass(direction: int) -> None:
        order = np.arange(f)[::direction]
        threads = {"num_threads": 1} if chunk == f else {}
        sol = solve_frames(skeleton, reference_rotations[order], features[order], points, confidences[order],
                           estimate_focal_length=False, focal_length=first.focal_length, warm_start=True,
                           warm_start_chunk=max(chunk, 1), **{**opts, **threads})
        c = _candidate(sol)
        back = np.argsort(order)
        passes[direction] = {k: v[back] for k, v in c.items()}

    # (A plain thread: concurrent.futures would cost every command-line run ~5 ms of imports.)
    # On one thread (num_threads=1) the passes run one after the other: no more cores than asked.
    if _resolved_threads(opts.get("num_threads", 0)) == 1:
        run_pass(1)
        run_pass(-1)
    else:
        _side_by_side(lambda: run_pass(1), lambda: run_pass(-1))
    cands += [passes[1], passes[-1]]
    names += ["forward", "backward"]
    for c in cands:
        c["swapped"] = np.zeros(f, dtype=bool)
    if point_names is not None and any(a in point_names and b in point_names for a, b in LEFT_RIGHT_PAIRS):
        sf, sc = swap_legs(point_names, features, confidences)
        cap = min(SWAPPED_MAX_ITERATIONS, int(opts.get("max_iterations", SWAPPED_MAX_ITERATIONS)))
        sol = solve_frames(skeleton, reference_rotations, sf, points, sc, estimate_focal_length=False,
                           focal_length=first.focal_length, **{**opts, "max_iterations": cap})
        c = _candidate(sol)
        c["swapped"] = np.ones(f, dtype=bool)
        cands.append(c)
        names.append("own, legs swapped")
    m = len(cands)
    unary = np.stack([c["objective"] for c in cands], axis=1) / feature_sigma ** 2  # (F, M)
    unary = np.where(np.isfinite(unary), unary, 1e30)
    orient = np.stack([c["orientation"] for c in cands], axis=1)  # (F, M, 4)
    theta = np.stack([c["theta"] for c in cands], axis=1)  # (F, M, N)
    # The pairwise costs of every step at once: (F - 1, M_now, M_prev).
    dots = np.abs(np.einsum("kia,kja->kij", orient[1:], orient[:-1]))
    turn = 2.0 * np.arccos(np.clip(dots, -1.0, 1.0))
    dpose = np.sum((theta[1:, :, None, :] - theta[:-1, None, :, :]) ** 2, axis=3)
    pair = (turn / turn_sigma) ** 2 + dpose / pose_sigma ** 2
    cost = unary[0].copy()
    back_ptr = np.zeros((f, m), dtype=int)
    rows = np.arange(m)
    for k in range(1, f):
        total = cost[None, :] + pair[k - 1]
        back_ptr[k] = np.argmin(total, axis=1)
        cost = total[rows, back_ptr[k]] + unary[k]
    choice = np.zeros(f, dtype=int)
    choice[-1] = int(np.argmin(cost))
    for k in range(f - 1, 0, -1):
        choice[k - 1] = back_ptr[k, choice[k]]
    pick = {key: np.stack([cands[choice[k]][key][k] for k in range(f)]) for key in cands[0]}
    info = {"chosen": [names[c] for c in choice], "changed": int(np.count_nonzero(choice != 0)),
            "swapped_frames": [int(k) for k in np.nonzero(pick["swapped"])[0]]}
    return pick, info


def solve_clip(skeleton: _core.Skeleton, reference_rotations: np.ndarray, features: np.ndarray,
               points: Sequence[int], confidences: np.ndarray, theta: np.ndarray, cameras: np.ndarray,
               root_positions: np.ndarray, contacts: Sequence[ClipContact], frame_time: float,
               focal_length: float, options: ClipSolverOptions | None = None,
               offset_groups: Sequence[int] = (), log_scales: Sequence[float] = (),
               prior_scales: np.ndarray | None = None,
               prior_spread: np.ndarray | None = None) -> ClipSolution:
    """All video frames together (C++ ``SolveClip``): see docs/reconstruct.md for the terms.
    With ``offset_groups`` (motionrecon.proportions) the actor's proportions are unknowns too,
    started at ``log_scales`` (empty: the skeleton's). ``prior_scales`` (F, J): factors on the
    prior's weight per frame and joint (None: 1). ``prior_spread`` (F, solver DOF): how far
    the reference's timing spreads each joint's pose, in prior sigmas: the prior's covariance of
    a joint is prior_sigma^2 (I + e e^T) (None: I)."""
    opts = ClipSolverOptions() if options is None else options
    raw = _core.solve_clip(skeleton, reference_rotations, features, confidences, list(points), theta, cameras,
                           root_positions, [(c.point, c.first, c.last, c.height) for c in contacts],
                           frame_time, focal_length, opts, list(offset_groups),
                           [float(v) for v in log_scales], prior_scales, prior_spread)
    return ClipSolution(theta=raw["theta"], cameras=raw["cameras"], root_positions=raw["root_positions"],
                        anchors=raw["anchors"], errors=raw["errors"], contacts=tuple(contacts),
                        initial_cost=raw["initial_cost"], final_cost=raw["final_cost"],
                        iterations=raw["iterations"], converged=raw["converged"], seconds=raw["seconds"],
                        report=raw["report"], focal_length=raw["focal_length"],
                        log_scales=np.asarray(raw["log_scales"], dtype=float))


def _check_timing(frame_time: float, timing: float, prior_sigma: float, where: str) -> None:
    for name, value in (("frame_time", frame_time), ("prior_sigma", prior_sigma)):
        if not (value > 0 and math.isfinite(value)):
            raise InvalidArgumentError(f"{where}: {name} must be a finite number > 0, got {value}")
    if not (timing >= 0 and math.isfinite(timing)):
        raise InvalidArgumentError(f"{where}: timing must be a finite time >= 0 in seconds, got {timing}")


def timing_prior_scales(reference_rotations: np.ndarray, frame_time: float, timing: float,
                        prior_sigma: float) -> np.ndarray:
    """(F, J) factors on the prior's weight (``solve_clip``'s ``prior_scales``) for a reference
    whose timing is sure to ``timing`` seconds: a joint turning at omega rad/s is, for that,
    omega * timing further from the actor's pose, so its prior's variance is prior_sigma^2 +
    (omega timing)^2 and its weight's factor prior_sigma^2 / that. omega is each joint's local
    rotation's speed by central differences between video frames (one-sided at the ends)."""
    _check_timing(frame_time, timing, prior_sigma, "timing_prior_scales")
    q = np.asarray(reference_rotations, dtype=float)
    f = q.shape[0]
    if f < 2 or timing == 0:
        return np.ones(q.shape[:2])

    def angle(a, b):
        return 2.0 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0))

    turn = np.empty(q.shape[:2])
    turn[1:-1] = 0.5 * angle(q[2:], q[:-2])
    turn[0] = angle(q[1], q[0])
    turn[-1] = angle(q[-1], q[-2])
    spread = turn / frame_time * timing / prior_sigma
    return 1.0 / (1.0 + spread ** 2)


def timing_prior_spread(skeleton: _core.Skeleton, reference_rotations: np.ndarray, frame_time: float,
                        timing: float, prior_sigma: float, scales: np.ndarray | None = None) -> np.ndarray:
    """(F, solver DOF): ``solve_clip``'s ``prior_spread`` e for a reference whose timing is sure
    to ``timing`` seconds along its motion: a timing error moves a pose along the reference's
    motion, so the prior's covariance of a joint grows by (timing v)(timing v)^T, v the joint's
    DOF velocity (its turn to the frames before and after, each from the frame itself, projected
    on its DOF axes; one-sided at the ends). e = timing v / prior_sigma; with ``scales`` (F, J,
    ``timing_prior_scales``' factors s on the same prior) e is sqrt(s) timing v / prior_sigma,
    in units of the joint's loosened sigma, so that together the covariance is prior_sigma^2 / s
    I + (timing v)(timing v)^T."""
    _check_timing(frame_time, timing, prior_sigma, "timing_prior_spread")
    q = np.asarray(reference_rotations, dtype=float)
    f = q.shape[0]
    dofs = skeleton.dof_map
    skip = 3 if dofs.root_translation else 0
    n = dofs.num_dofs - skip
    if f < 2 or timing == 0:
        return np.zeros((f, n))

    def step(later, earlier):  # DOF displacement taking `earlier` to `later`, per frame
        zero = np.zeros((len(later), 3))
        return _core.dof_displacement(_core.Motion(skeleton, 1.0, zero, later),
                                      _core.Motion(skeleton, 1.0, zero, earlier))[:, skip:]

    velocity = np.empty((f, n))
    if f > 2:
        velocity[1:-1] = 0.5 * (step(q[2:], q[1:-1]) - step(q[:-2], q[1:-1]))
    velocity[0] = step(q[1:2], q[:1])[0]
    velocity[-1] = -step(q[-2:-1], q[-1:])[0]
    spread = velocity / frame_time * (timing / prior_sigma)
    if scales is not None:
        scales = np.asarray(scales, dtype=float)
        for j in range(skeleton.num_joints):
            k = dofs.joint_dofs[j]
            if k:
                o = dofs.joint_offsets[j] - skip
                spread[:, o:o + k] *= np.sqrt(scales[:, j:j + 1])
    return spread


def steady_camera_cost(cameras: np.ndarray, frame_time: float, options: ClipSolverOptions) -> float:
    """The share of a whole-clip objective that the camera's heading and tilt rates add
    (``options.camera_heading_rate_sigma`` / ``camera_tilt_rate_sigma``, 0 for an infinite
    one) at ``cameras`` (F, 6): 1/2 sum over neighbouring video frames of (sigma_f / (sigma
    dt))^2 times the squared change of the heading's sine and of the pitch's sine, as
    clip_costs.h's CameraHeadingRateCost and CameraTiltRateCost count them."""
    cameras = np.asarray(cameras, dtype=float)
    if len(cameras) < 2:
        return 0.0
    # The viewing direction -R^T e_z: the sine of the heading's change and the change of the
    # pitch's sine, squared, are those of R^T e_z.
    axis = camera_view_directions(cameras[:, :3])
    cost = 0.0
    if math.isfinite(options.camera_heading_rate_sigma):
        horizontal = axis[:, [0, 2]]
        norm = np.linalg.norm(horizontal, axis=1)
        h = np.where(norm[:, None] > 1e-9, horizontal / np.maximum(norm, 1e-300)[:, None], 0.0)
        sine = h[:-1, 1] * h[1:, 0] - h[:-1, 0] * h[1:, 1]
        scale = options.feature_sigma / (options.camera_heading_rate_sigma * frame_time)
        cost += 0.5 * float(np.sum((scale * sine) ** 2))
    if math.isfinite(options.camera_tilt_rate_sigma):
        scale = options.feature_sigma / (options.camera_tilt_rate_sigma * frame_time)
        cost += 0.5 * float(np.sum((scale * np.diff(axis[:, 1])) ** 2))
    return cost


def predicted_features(skeleton: _core.Skeleton, reference_rotations: np.ndarray, points: Sequence[int],
                       theta: np.ndarray, cameras: np.ndarray, focal_length: float) -> np.ndarray:
    """(F, P, 2) where the solved poses and cameras put the feature points in the image."""
    f = theta.shape[0]
    rotations = solved_rotations(skeleton, reference_rotations, theta)
    pos = _core.Kinematics(skeleton).forward(np.zeros((f, 3)), rotations)[:, list(points)]
    # The camera model (docs/conventions.md), every frame at once: u = u0 + (R p)_xy / s,
    # s = gamma - (R p)_z / f.
    cameras = np.asarray(cameras, dtype=float)
    finite = np.all(np.isfinite(cameras), axis=1)
    rotation = np.where(finite[:, None], cameras[:, :3], 0.0)
    c = _core.quat_rotate(np.repeat(_core.quat_exp(rotation)[:, None, :], pos.shape[1], axis=1), pos)
    gamma = cameras[:, 3:4]
    s = gamma - (0.0 if math.isinf(focal_length) else c[..., 2] / focal_length)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = cameras[:, None, 4:6] + c[..., :2] / s[..., None]
        # A frame with a point behind its camera (or no camera) has nothing to compare with.
        bad = ~finite | ~(gamma[:, 0] > 0) | ~np.all(s > 1e-9 * gamma, axis=1)
    out[bad] = np.nan
    return out


def prior_evidence(skeleton: _core.Skeleton, reference_rotations: np.ndarray, features: np.ndarray,
                   points: Sequence[int], confidences: np.ndarray, start: ClipSolution,
                   frame_time: float, options: ClipSolverOptions, num_threads: int = 0,
                   seed: int = 0) -> dict:
    """How far the clip says the actor is from the reference: MacKay's evidence estimate of the
    prior's scale, tau^2 = |theta|^2 / gamma, at a whole-clip solution ``start``.

    gamma is the number of the corrections' parameters the features determine (of the F x N
    thetas; the rest the prior holds): the trace of theta's share of the hat matrix, d(the
    features the solve predicts)/d(the features), by Hutchinson's estimator with one probe. One
    Levenberg-Marquardt iteration of the same objective from ``start`` runs twice, side by side,
    on the features as they are and on them moved by eps z (z standard normal per present
    coordinate, eps half the feature sigma); then gamma = z . (p(theta_b) - p(theta_a)) / eps,
    p the features predicted with the first run's cameras (so that the cameras' share is left
    out). Where the reference is nearly the actor's motion the solve's corrections are little
    more than the noise it fits: tau is then well below the corrections' usual spread.
    The two runs go side by side on one thread each unless ``num_threads`` (the pipeline's;
    0: every core) is 1. Returns {"tau" (radians per DOF; inf when gamma < 1 or either run's
    step was rejected: then the probe measured nothing), "gamma", "theta_squared"}.
    One probe's gamma varies by about 15 % with the seed (the kicks' 198-256 over three seeds);
    the tightening is continuous in tau, so that moves a clip near PRIOR_TAU by a few per cent
    of prior_sigma at most.
    """
    one = copy.copy(options)
    one.max_iterations = 1
    one.num_threads = 1
    rng = np.random.default_rng(seed)
    present = confidences > 0
    z = rng.standard_normal(features.shape) * present[..., None]
    eps = 0.5 * options.feature_sigma
    runs: dict = {}

    def run(name: str, f: np.ndarray) -> None:
        runs[name] = solve_clip(skeleton, reference_rotations, f, points, confidences, start.theta,
                                start.cameras, start.root_positions, start.contacts, frame_time,
                                start.focal_length, one)

    if _resolved_threads(num_threads) <= 1:
        run("a", features)
        run("b", features + eps * z)
    else:
        _side_by_side(lambda: run("a", features), lambda: run("b", features + eps * z))
    a, b = runs["a"], runs["b"]
    pa = predicted_features(skeleton, reference_rotations, points, a.theta, a.cameras, a.focal_length)
    pb = predicted_features(skeleton, reference_rotations, points, b.theta, a.cameras, a.focal_length)
    ok = present & np.all(np.isfinite(pa), axis=2) & np.all(np.isfinite(pb), axis=2)
    gamma = float(np.sum(((pb - pa) * z)[ok]) / eps)
    squared = float(np.sum(np.asarray(a.theta) ** 2))
    moved = a.final_cost < a.initial_cost and b.final_cost < b.initial_cost
    tau = math.sqrt(squared / gamma) if moved and gamma >= 1.0 else math.inf
    return {"tau": tau, "gamma": gamma, "theta_squared": squared}


@dataclass(frozen=True)
class Faults:
    """What :func:`find_faults` found and mended: frames whose left and right leg features were
    swapped (swapped back), and features that are outliers (dropped), per frame."""

    swapped_frames: tuple[int, ...]
    outliers: tuple[tuple[int, str], ...]  # (frame, point name)

    def as_dict(self) -> dict:
        return {"swapped_frames": list(self.swapped_frames),
                "outliers": [{"frame": f, "point": p} for f, p in self.outliers]}


def find_faults(point_names: Sequence[str], features: np.ndarray, confidences: np.ndarray,
                predicted: np.ndarray, feature_sigma: float, swap_ratio: float = 0.5,
                outlier_sigmas: float = 8.0, window: int = 3) -> tuple[np.ndarray, np.ndarray, Faults]:
    """A detector's left/right swaps and outliers, against a robust whole-clip solution.

    ``predicted`` is where a solution that every frame's neighbours constrain puts the points
    (:func:`predicted_features` of a whole-clip solve with a robust loss). A frame's leg
    features are swapped back when a swapped assignment (the whole legs, below the hips, or
    the feet only: detectors often confuse only the crossing feet) fits the prediction with
    less than ``swap_ratio`` of the cost of the given one (costs truncated at
    ``outlier_sigmas`` feature sigmas, so that one outlier does not decide). Then a feature is
    an outlier, and dropped, when it is further than ``outlier_sigmas`` feature sigmas from
    the prediction and more than 3x further than the same point is in the frames around it
    (``window`` on each side): a jump, not a pose the reference does not have. Returns the
    mended features, confidences and what was done.
    """
    feats = np.array(features, dtype=float)
    conf = np.array(confidences, dtype=float)
    names = list(point_names)
    pairs = [(names.index(a), names.index(b)) for a, b in LEFT_RIGHT_PAIRS if a in names and b in names]
    subsets = [pairs, pairs[1:], pairs[2:]] if len(pairs) >= 3 else [pairs]
    cap = (outlier_sigmas * feature_sigma) ** 2
    n = feats.shape[0]
    swapped: list[int] = []
    if pairs:
        ia = np.array([x for x, _ in pairs])
        ib = np.array([y for _, y in pairs])
        # Per frame and pair: truncated squared distances of the given and the swapped
        # assignment, for the pairs whose both points are present.
        both = (conf[:, ia] > 0) & (conf[:, ib] > 0) & np.all(np.isfinite(predicted[:, ia]), axis=2) & \
            np.all(np.isfinite(predicted[:, ib]), axis=2)
        d = lambda x, y: np.minimum(np.sum((x - y) ** 2, axis=2), cap)  # noqa: E731
        pred_a = np.nan_to_num(predicted[:, ia])
        pred_b = np.nan_to_num(predicted[:, ib])
        keep = np.where(both, d(feats[:, ia], pred_a) + d(feats[:, ib], pred_b), 0.0)
        swap = np.where(both, d(feats[:, ib], pred_a) + d(feats[:, ia], pred_b), 0.0)
        used = both.sum(axis=1)
        given = keep.sum(axis=1)
        # Swapping a subset (whole legs, below the hips, the feet): the subsets' pairs swapped,
        # the others kept.
        subsets = [np.arange(len(pairs)), np.arange(1, len(pairs)), np.arange(2, len(pairs))] \
            if len(pairs) >= 3 else [np.arange(len(pairs))]
        costs = np.stack([given - keep[:, sub].sum(axis=1) + swap[:, sub].sum(axis=1) for sub in subsets],
                         axis=1)
        best = np.argmin(costs, axis=1)
        best_cost = costs[np.arange(n), best]
        mend = (used >= 2) & (given > 2 * used * feature_sigma ** 2) & (best_cost < swap_ratio * given) & \
            np.all(np.isfinite(predicted), axis=(1, 2))
        for k in np.nonzero(mend)[0]:
            for i in subsets[best[k]]:
                x, y = pairs[i]
                feats[k, [x, y]] = feats[k, [y, x]]
                conf[k, [x, y]] = conf[k, [y, x]]
            swapped.append(int(k))
    outliers = []
    resid = np.linalg.norm(feats - predicted, axis=2)
    resid = np.where((conf > 0) & np.isfinite(resid), resid, np.nan)
    # The same point's usual residual in the frames around (window on each side, itself out).
    padded = np.pad(resid, ((window, window), (0, 0)), constant_values=np.nan)
    around = np.stack([padded[window + o:window + o + n] for o in range(-window, window + 1) if o != 0],
                      axis=0)
    # (np.nanmedian's value, by one sort: NaN sorts last; its masked-array path took half of
    # this function on a 51-frame clip.)
    ordered = np.sort(around, axis=0)
    count = np.sum(np.isfinite(around), axis=0)
    lo = np.take_along_axis(ordered, np.maximum(count - 1, 0)[None] // 2, axis=0)[0]
    hi = np.take_along_axis(ordered, (count // 2)[None], axis=0)[0]
    usual = np.where(count > 0, (lo + hi) / 2.0, 0.0)  # a point missing in every frame around: 0
    bad = np.isfinite(resid) & (resid > outlier_sigmas * feature_sigma) & (resid > 3.0 * usual)
    for k, i in zip(*np.nonzero(bad)):
        conf[k, i] = 0.0
        outliers.append((int(k), names[i]))
    return feats, conf, Faults(tuple(swapped), tuple(outliers))
