"""The whole reconstruction (paper Fig. 1): timewarp, per-frame solve, smoothing, root.

``reconstruct(reference, features, reference_keytimes, video_keytimes, options)`` turns a
reference clip and a video's 2D features into the actor's motion at the reference's dense
rate spanning the video. Python orchestrates; FK, the solver and the B-splines run in the
C++ core. docs/reconstruct.md describes every stage and its choices.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from . import _core
from .clip import (
    ClipContact,
    ClipSolution,
    Faults,
    _resolved_threads,
    _side_by_side,
    choose_branches,
    find_faults,
    predicted_features,
    prior_evidence,
    solve_clip,
    steady_camera_cost,
    swap_legs,
    timing_prior_scales,
    timing_prior_spread,
)
from .errors import InvalidArgumentError
from .features import Features
from .keypoints import VIRTUAL_POINTS, with_virtual_points
from .keytimes import CMU_FEET, Keytimes, missing_foot_name
from .physics import PhysicsReport, check_physics, feature_aspect
from .proportions import offset_groups, scaled_skeleton
from .retime import RetimeOptions, refine_timewarp, retimed_start
from .root import RootOptions, contact_intervals, estimate_root, flight_intervals, in_intervals
from .solver import FrameSolution, solve_frames, solved_rotations
from .solver import dof_vectors as solver_dof_vectors
from .timewarp import Timewarp, build_timewarp

__all__ = ["MAX_OUTPUT_FRAMES", "ReconstructOptions", "Reconstruction", "check_feet", "fit_error",
           "reconstruct"]

#: (Levenberg-Marquardt, conjugate-gradient) iterations of the whole-clip solves before the last.
FIRST_PASS_ITERATIONS = (4, 3)

#: The whole-clip solves' conjugate-gradient budgets (ClipSolverOptions.linear_iterations and
#: FIRST_PASS_ITERATIONS[1]) are for video at CG_RATE Hz or slower; above it they grow with the
#: square of the rate, to at most MAX_LINEAR_ITERATIONS. The pose's smoothness couples
#: neighbouring frames by 1/dt^4 against the features' per-frame terms, and the step's
#: preconditioner holds that coupling by a diagonal bound, so a faster video needs more
#: iterations for the same step (docs/reconstruct.md, "The step at higher frame rates").
CG_RATE = 25.0
MAX_LINEAR_ITERATIONS = 20

#: Most output frames reconstruct() makes (e.g. 2.3 hours at 120 Hz).
MAX_OUTPUT_FRAMES = 1_000_000
#: Normalised image units: the feature noise up to which the proportions' prior keeps its
#: proportion_sigma (2.5 px at 1080p); above it the prior tightens with the noise squared. Also
#: the least unit of the evidence for them (PROPORTION_EVIDENCE).
PROPORTION_NOISE = 2.5 / 960.0
#: How much lower (in feature sigma^2, at least PROPORTION_NOISE^2, of 1/2 the whole-clip
#: objective) the deciding solve's minimum (the first after the timewarp's refinement, or the
#: only one) must be with the proportions free than with the reference's held for them to be
#: kept: with nine of them, chance alone lowers it by about 4.5.
PROPORTION_EVIDENCE = 30.0
#: The corrections' usual spread (radians per DOF) by clip.prior_evidence's tau on the harder
#: suite's pairings of different performances (0.13-0.62; a near-copy of the actor's motion:
#: 0.03-0.05 at 2.5 px): with prior_from_clip, a clip whose tau is below it tightens prior_sigma by
#: sqrt(tau / PRIOR_TAU), at most PRIOR_TIGHTEST-fold.
PRIOR_TAU = 0.16
PRIOR_TIGHTEST = 0.3
#: The most (every stride-th) video frames the proportions are decided on.
PROPORTION_FRAMES = 128
#: At most this many video frames (every k-th) give physics.feature_aspect's median.
ASPECT_FRAMES = 200
#: rad/s: a steady camera's heading and tilt rates (ClipSolverOptions.camera_heading_rate_sigma
#: and camera_tilt_rate_sigma) with ``camera`` "steady", or "auto" when the clip shows it.
STEADY_HEADING_SIGMA = 0.1
STEADY_TILT_SIGMA = 0.1
#: With camera="auto", the camera is held steady when that raises the first whole-clip solve's
#: objective (without the steady terms themselves) by less than this many feature sigma^2 per
#: pair of neighbouring video frames (per pair: a steady camera held over more frames costs
#: more, panning or not). Chosen on the harder suite's pairings at 0, 20 and 45 deg/s of pan
#: (docs/reconstruct.md).
STEADY_EVIDENCE = 0.3
#: Normalised image units: the measured feature noise below which the prior makes room for the
#: reference's timing (``prior_timing``) in full, and above which not at all (linear between):
#: about 3 and 5 px at 1080p. Where the features are noisy (a detector's errors are correlated in
#: time and offset per point) a looser prior fits the noise instead (docs/reconstruct.md).
PRIOR_TIMING_NOISE = (0.003, 0.005)
#: The same band for the camera's tilt: with camera="auto" and the camera not held steady, the
#: solves after the first hold its tilt rate to STEADY_TILT_SIGMA where the measured noise is
#: below the band, not at all above it, and to STEADY_TILT_SIGMA / share between (share falling
#: from 1 to 0 across it). A camera that pans rarely tilts as fast, and a free tilt trades with
#: the body's pitch; under a detector's errors the free tilt takes up some of the slowly moving
#: noise instead (docs/reconstruct.md, "The tilt where the features are clean").
TILT_NOISE = PRIOR_TIMING_NOISE
#: The loosest proportions' prior (log scale): looser, the overall size (which the camera's
#: distance trades for) drifts.
MAX_PROPORTION_SIGMA = 0.2


@dataclass(frozen=True)
class ReconstructOptions:
    """Options of :func:`reconstruct`.

    prior_weight: omega of eq. 5 (normalised units^2 per rad^2).
    knot_spacing: finest knot spacing of the smoothing (eq. 8), in video frames (1 follows
        the features, 4 smooths).
    loss / loss_scale: robust loss of the feature terms ("none", "huber", "cauchy") and its
        scale in normalised image units.
    focal_length: normalised units; None estimates it over the clip; math.inf is weak perspective.
    num_threads: solver threads (0: all cores).
    output_fps: frame rate of the output motion (None: the reference's).
    actor_scale: the actor's size relative to the reference skeleton (ignored with ``actor``).
    actor: the actor's skeleton (same topology as the reference's), or None.
    root: "contacts" (section 6: contacts and flights from the video keytimes) or
        "reference" (the timewarped reference's root path, scaled to the actor).
    feet: foot group -> {"points": contact candidate points, "joints": the leg joints};
        default the CMU skeleton's.
    solve: "clip" (default: the per-frame solve, the branch choice, then the whole-clip solve
        of all frames together with temporal and contact terms; docs/reconstruct.md) or
        "frames" (each frame alone, as the paper; the root stage then plants the feet).
    clip: the whole-clip solve's options (None: ClipSolverOptions(); they include a Huber
        loss at twice the feature sigma: a detector's faults are the rule). With
        adapt_to_noise their feature_sigma, loss_scale, prior_weight and prior_robust_angle
        are set from the measured noise, prior_sigma and prior_robust_angle below; their
        estimate_focal_length is set by focal_length and clip_focal (the focal length is
        estimated when not given). Their linear_iterations (and the rough solves' budget) are
        for video at CG_RATE Hz or slower: above it they grow with the square of the rate, to at
        most MAX_LINEAR_ITERATIONS (a value set above that is kept).
    repair_faults: after a first whole-clip solve, swap back frames whose left and right leg
        features a detector confused and drop outlier features (clip.find_faults), then solve
        again; what was mended is in ``Reconstruction.faults``.
    clip_max_fps: above this video rate the whole-clip solve takes every stride-th frame
        (stride = ceil(fps / clip_max_fps)); the others get their correction from the
        smoothing and their camera interpolated.
    prior_sigma: radians; how far (per DOF, full angle) the whole-clip solve believes the
        actor's pose to be from the reference's: its prior weight is (feature sigma /
        prior_sigma)^2 (with adapt_to_noise).
    prior_robust_angle: radians; with adapt_to_noise, a joint's prior grows only linearly
        beyond this correction (ClipSolverOptions.prior_robust_angle): the reference pulls
        hard on small corrections and gives way where the actor clearly differs.
    adapt_to_noise: measure the features' noise on the first whole-clip
        solve (a robust standard deviation of the residuals) and solve again with it as the
        feature sigma of every weight.
    prior_from_clip: with adapt_to_noise, the first whole-clip solve also measures how far the
        clip says the actor is from the reference (clip.prior_evidence: MacKay's estimate tau of
        the prior's scale); where tau is below the usual PRIOR_TAU (the reference is nearly
        the actor's motion, and the corrections would mostly fit noise) the later solves use
        prior_sigma * sqrt(tau / PRIOR_TAU) (at least PRIOR_TIGHTEST * prior_sigma); never
        looser. ``branches["prior_evidence"]`` holds tau, gamma and the prior_sigma used.
    prior_timing, prior_timing_along: seconds; how sure the timewarped reference's timing is.
        A joint the reference turns fast is that much less sure: its prior's variance is
        prior_sigma^2 + (speed * prior_timing)^2 in every direction (clip.timing_prior_scales)
        and (speed * prior_timing_along)^2 more along the reference's motion
        (clip.timing_prior_spread), for the solves after the first, in full where the measured
        feature noise is below PRIOR_TIMING_NOISE[0], not at all above [1]
        (``branches["prior_timing"]``); 0 and 0: every joint's prior is prior_sigma at all times.
    turn_sigma: radians per video frame; how much a frame-to-frame turn of the body as the
        camera sees it costs in the branch choice (clip.choose_branches).
    check_coverage: refuse keytimes that mark only part of the clips (build_timewarp); False
        for keytimes an alignment carried over (motionrecon.align), whose ends are its own.
    warp_ends: the timewarp before the first keytime and after the last (build_timewarp's
        ``ends``): "pace" (default), the reference runs at the pace of the marked part next
        to each end and holds its end pose where it has no more (with fewer than two distinct
        keytimes: as "scale"); "scale", the paper's Fig. 3b, the clips' ends map onto each
        other (docs/keytimes.md: what each costs on the accuracy suites).
    clip_focal: with the focal length estimated and solve="clip", the whole-clip solves
        estimate it, 1/f one more of their unknowns (ClipSolverOptions.estimate_focal_length);
        the per-frame solves, a start, then use ``focal_start`` instead of their own search
        (which the noise of single frames misled).
    focal_start: normalised units; see clip_focal. 1.73 is a 60 degree field of view across
        the image's long side; 1.4 and 3.0 gave the harder suite's accuracy to 0.2 mm.
    focal_restart: with the focal length estimated by the whole-clip solves: when their
        estimate is more than this factor from ``focal_start``, the per-frame solves and the
        whole-clip solves run once more, from the estimate (the minimum they reach depends on
        the focal length the per-frame solves started at: a long lens, docs/reconstruct.md);
        ``math.inf``: never. ``Reconstruction.branches["focal_restart"]`` holds the first
        estimate when it happened.
    retime: the keytime warp refined by the whole-clip solve's poses, each round followed by
        another whole-clip solve against it (motionrecon.retime; ``RetimeOptions(rounds=0)``:
        eq. 1's warp as it is). The refined warp is ``Reconstruction.retimed``.
    proportions: "estimate" (default with solve="clip"): the whole-clip solves after the first
        take the actor's segment lengths as unknowns too (motionrecon.proportions: one log
        scale per segment the feature points bound); the first solve after the timewarp's
        refinement (or the only one) runs beside the same solve with them held, and they are
        kept when they lower its objective by PROPORTION_EVIDENCE feature sigma^2 or more
        (``branches["proportion_evidence"]``); the solves after it keep them free, or the
        reference's held. The output motion is then
        on the skeleton found (``Reconstruction.proportions``, None when held); "reference": the
        reference's (times ``actor_scale``) are held. With ``actor`` given, or root="reference",
        they are held too. Skeletons without the CMU names hold theirs.
    proportion_sigma: log scale; how far a segment's length may be from the reference's
        (ClipSolverOptions.proportion_sigma) on features as clean as PROPORTION_NOISE; with
        adapt_to_noise it shrinks with (PROPORTION_NOISE / measured noise)^2 above that: a
        detector's noisy track has per-joint offsets of its own that lengths would absorb
        (docs/reconstruct.md: what each costs).
    camera: how the video's camera may turn, with solve="clip". Turning the camera about the
        vertical (a pan) or about its own x axis (a tilt) and the body the other way changes
        nothing in the image, so only an assumption decides which of the two turned.
        "pans": the camera may pan and tilt (its angular acceleration is smoothed), the
        reference decides how the body turns; "steady": the camera neither pans nor tilts
        (a tripod, or a camera that follows the actor without turning), the image decides
        (heading and tilt rates at STEADY_HEADING_SIGMA / STEADY_TILT_SIGMA rad/s unless
        ``clip`` sets them); "auto" (default): the first whole-clip solve runs both ways and
        the camera is held steady when that raises its objective (without the steady terms)
        by less than STEADY_EVIDENCE feature sigma^2 per pair of neighbouring video frames
        (``branches["steady_camera"]``; a clip longer than PROPORTION_FRAMES decides on its
        middle PROPORTION_FRAMES frames); not held steady, its tilt rate is still held in the
        solves after the first as far as the measured noise allows (TILT_NOISE), unless ``clip``
        sets a rate. ``clip`` setting both rates leaves "auto" as "steady".
    profile: the reference's skeleton profile (motionrecon.profiles), for its names of the
        points the features' virtual points (MidHip, ...) are defined on; default: the shipped
        one the skeleton fits. (Its feet are ``feet``; profile.apply gives its DOF map.)
    """

    prior_weight: float = 1e-3
    knot_spacing: float = 1.0
    loss: str = "none"
    loss_scale: float = 0.02
    focal_length: float | None = None
    num_threads: int = 0
    output_fps: float | None = None
    actor_scale: float = 1.0
    actor: _core.Skeleton | None = None
    root: str = "contacts"
    strategy: str = "joint"  # the per-frame solve: "joint" (default) or "alternating" (Fig. 4)
    feet: Mapping[str, Mapping[str, Sequence[str]]] = field(default_factory=lambda: CMU_FEET)
    root_options: RootOptions = RootOptions()
    solve: str = "clip"
    clip: _core.ClipSolverOptions | None = None
    turn_sigma: float = 0.15
    repair_faults: bool = True
    clip_max_fps: float = 60.0
    prior_sigma: float = 0.087
    prior_robust_angle: float = 0.1
    adapt_to_noise: bool = True
    prior_from_clip: bool = True
    prior_timing: float = 0.04
    prior_timing_along: float = 0.08
    check_coverage: bool = True
    warp_ends: str = "pace"
    clip_focal: bool = True
    focal_start: float = 1.73
    focal_restart: float = 2.0
    retime: RetimeOptions = RetimeOptions()
    proportions: str = "estimate"
    proportion_sigma: float = 0.02
    camera: str = "auto"
    profile: object = None  # a profiles.SkeletonProfile

    def validate(self) -> None:
        def bad(name: str, what: str) -> InvalidArgumentError:
            return InvalidArgumentError(f"ReconstructOptions.{name}: {what}")

        if not (self.prior_weight >= 0 and math.isfinite(self.prior_weight)):
            raise bad("prior_weight", f"must be a finite number >= 0, got {self.prior_weight}")
        if not (self.knot_spacing > 0 and math.isfinite(self.knot_spacing)):
            raise bad("knot_spacing", f"must be > 0 video frames, got {self.knot_spacing}")
        if self.focal_length is not None and not self.focal_length > 0:
            raise bad("focal_length",
                      f"must be > 0 (normalised units), inf, or None to estimate; got {self.focal_length}")
        if self.output_fps is not None and not (self.output_fps > 0 and math.isfinite(self.output_fps)):
            raise bad("output_fps", f"must be > 0 frames per second, got {self.output_fps}")
        if not (self.actor_scale > 0 and math.isfinite(self.actor_scale)):
            raise bad("actor_scale", f"must be > 0, got {self.actor_scale}")
        if self.root not in ("contacts", "reference"):
            raise bad("root", f"must be 'contacts' or 'reference', got {self.root!r}")
        if self.strategy not in ("joint", "alternating"):
            raise bad("strategy", f"must be 'joint' or 'alternating', got {self.strategy!r}")
        if self.solve not in ("clip", "frames"):
            raise bad("solve", f"must be 'clip' or 'frames', got {self.solve!r}")
        if self.proportions not in ("estimate", "reference"):
            raise bad("proportions", f"must be 'estimate' or 'reference', got {self.proportions!r}")
        if not (0 < self.proportion_sigma <= MAX_PROPORTION_SIGMA):
            raise bad("proportion_sigma",
                      f"must be a log scale in (0, {MAX_PROPORTION_SIGMA:g}] (the overall size is held "
                      f"only by this prior), got {self.proportion_sigma}")
        if self.camera not in ("auto", "steady", "pans"):
            raise bad("camera", f"must be 'auto', 'steady' or 'pans', got {self.camera!r}")
        if self.warp_ends not in ("pace", "scale"):
            raise bad("warp_ends", f"must be 'pace' or 'scale', got {self.warp_ends!r}")
        if not (self.clip_max_fps > 0):
            raise bad("clip_max_fps", f"must be > 0 frames per second, got {self.clip_max_fps}")
        for name in ("prior_timing", "prior_timing_along"):
            value = getattr(self, name)
            if not (value >= 0 and math.isfinite(value)):
                raise bad(name, f"must be a finite time >= 0 in seconds (0: off), got {value}")
        if not (self.prior_robust_angle >= 0 and math.isfinite(self.prior_robust_angle)):
            raise bad("prior_robust_angle",
                      f"must be a finite angle >= 0 (0: quadratic), got {self.prior_robust_angle}")
        if not (self.prior_sigma > 0 and math.isfinite(self.prior_sigma)):
            raise bad("prior_sigma", f"must be > 0 radians, got {self.prior_sigma}")
        if not (self.focal_start > 0):
            raise bad("focal_start", f"must be > 0 (normalised units) or inf, got {self.focal_start}")
        if not (self.focal_restart > 1):
            raise bad("focal_restart", f"must be a factor > 1 (inf: never), got {self.focal_restart}")
        if not (self.turn_sigma > 0 and math.isfinite(self.turn_sigma)):
            raise bad("turn_sigma", f"must be > 0 radians, got {self.turn_sigma}")
        if self.clip is not None:
            problem = self.clip.validate()
            if problem:
                raise InvalidArgumentError(f"ReconstructOptions.clip: {problem}")
        if self.num_threads < 0:
            raise bad("num_threads", f"must be >= 0 (0: all cores), got {self.num_threads}")
        if self.profile is not None:
            from .profiles import SkeletonProfile

            if not isinstance(self.profile, SkeletonProfile):
                raise bad("profile", "must be a profiles.SkeletonProfile or None, got "
                                     f"{type(self.profile).__name__}")
        if not isinstance(self.retime, RetimeOptions):
            raise bad("retime", f"must be a RetimeOptions, got {type(self.retime).__name__}")
        try:
            self.retime.validate()
        except InvalidArgumentError as e:
            raise bad("retime", str(e)) from None


@dataclass(frozen=True)
class Reconstruction:
    """The result of :func:`reconstruct`.

    motion: the reconstructed motion at ``output_fps``; frame n at n / fps video seconds.
    cameras: (F, 6) per video frame r (3), gamma, root image (2); ``focal_length`` clip-wide.
    errors: eq. 13 per video frame for the rows "original" (the reference scaled to the
        video's duration), "timewarped" and "reconstructed", each with its best camera;
        NaN at frames without any feature.
    solution: the per-frame solve (with solve="clip", at the frames the whole-clip solve
        takes, clip_frames). timings: seconds per stage. root_info: see estimate_root.
    clip: the whole-clip solve (None with solve="frames") at the video frames ``clip_frames``
        (every one up to clip_max_fps, then every stride-th); branches: the branch choice's summary.
    physics: the plausibility checks of motionrecon.physics (camera turn, root speed, stance
        feet, 2D fit) with their flags.
    timewarp: eq. 1's keytime warp (the "timewarped" row, and the reference the output's
        displacements are of); retimed: that warp refined by the whole-clip solve
        (motionrecon.retime), the reference its prior pulled toward (None without it).
    """

    motion: _core.Motion
    cameras: np.ndarray
    focal_length: float
    errors: dict
    solution: FrameSolution
    timewarp: Timewarp
    timings: dict
    root_info: dict
    video_fps: float
    clip: ClipSolution | None = None
    branches: dict | None = None
    physics: PhysicsReport | None = None
    faults: Faults | None = None
    clip_frames: np.ndarray | None = None  # the video frames the whole-clip solve took
    retimed: Timewarp | None = None
    # segment group -> the actor's length / the reference skeleton's (times actor_scale, or actor's)
    proportions: dict | None = None

    def contact_points(self) -> dict:
        """(foot, contact interval index) -> the point the whole-clip solve planted."""
        if self.clip is None:
            return {}
        names = self.motion.skeleton.point_names
        return {(c.foot, c.interval): names[c.point] for c in self.clip.contacts if c.point < len(names)}

    def retime_shifts(self) -> dict:
        """Keytime group ("" for the joints of no group) -> (F,) seconds the refined warp moves
        the reference at each video frame, against eq. 1's (empty without a refinement)."""
        if self.retimed is None:
            return {}
        t = np.arange(len(self.errors["reconstructed"])) / self.video_fps
        t = np.minimum(t, self.timewarp.video_duration)
        return {name or "": self.retimed.to_reference(t, name) - self.timewarp.to_reference(t, name)
                for name in self.timewarp.knots}

    def held_note(self) -> str | None:
        """A sentence for the user when the warp the prior pulled toward (the refined one, else
        eq. 1's) holds the reference's first or last pose for a video frame or more: the
        reference, or its range, has no motion left there at its keytimes' pace, and the prior
        pulls towards a still pose. None otherwise."""
        warp = self.retimed if self.retimed is not None else self.timewarp
        start, end = warp.held()
        ends = [(what, seconds) for what, seconds in (("first", start), ("last", end))
                if seconds >= 1.0 / self.video_fps - 1e-9]
        if not ends:
            return None
        one = len(ends) == 1
        span = " and ".join(f"the video's {what} {seconds:.3f} s" for what, seconds in ends)
        poses = f"{ends[0][0]} pose is" if one else "first and last poses are"
        wider = {"first": "starts earlier", "last": "ends later"}
        fix = " and ".join(wider[what] for what, _ in ends)
        return (f"The reference has no motion for {span} at the pace of its keytimes: its {poses} "
                f"held there (for some joints or all), and the prior pulls the actor towards "
                f"{'it' if one else 'them'}. A reference range that {fix} "
                "(--reference-range; in Python, keytimes.clip_part), a longer clip, or the video's "
                "features cut to the reference's motion (--start/--end) would give the prior motion to "
                "follow.")

    def table(self) -> list[dict]:
        """Table 2's rows: min / max / mean of e(t) over the frames that have features (frames
        without any are NaN in ``errors`` and left out; ``frames`` counts those used)."""
        return [{"row": name, "min": float(np.nanmin(e)), "max": float(np.nanmax(e)),
                 "mean": float(np.nanmean(e)), "frames": int(np.count_nonzero(np.isfinite(e)))}
                for name, e in self.errors.items()]

    def report(self) -> str:
        lines = ["| row | min e(t) | max e(t) | mean e(t) |", "|---|---:|---:|---:|"]
        for r in self.table():
            lines.append(f"| {r['row']} | {r['min']:.3g} | {r['max']:.3g} | {r['mean']:.3g} |")
        return "\n".join(lines)


def fit_error(skeleton: _core.Skeleton, rotations: Mapping[str, np.ndarray], features: Features,
              focal_length: float, num_threads: int = 0,
              starts: Mapping[str, np.ndarray] | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Eq. 13 per frame of given motions against the features, each frame with its best camera.

    ``rotations`` maps a row name to its poses (F, J, 4); a row in ``starts`` starts its
    camera fit from those cameras (F, 6), the others from paper 5.3's initial camera. Rows
    are solved with the solver's camera_only strategy, in one call per kind of start.
    Returns ``{name: (errors (F,), cameras (F, 6))}``.
    """
    starts = starts or {}
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for group in ([n for n in rotations if n not in starts], [n for n in rotations if n in starts]):
        if group:
            out.update(_camera_fits(skeleton, rotations, features, focal_length, num_threads, group, starts))
    return {n: out[n] for n in rotations}


def check_feet(skeleton: _core.Skeleton, feet: Mapping[str, Mapping[str, Sequence[str]]],
                video_keytimes: Keytimes) -> None:
    """Raise InvalidArgumentError, naming the name and the fix, when a foot that the video's
    keytimes mark names a point or joint the skeleton lacks (the default feet are CMU's)."""
    missing = missing_foot_name(skeleton, feet, list(video_keytimes.groups))
    if missing:
        foot, kind, name = missing
        have = skeleton.point_names if kind == "point" else skeleton.joint_names
        default = " (the default feet are the CMU skeleton's)" if feet is CMU_FEET else ""
        raise InvalidArgumentError(
            f"foot {foot!r} names the {kind} {name!r}, which the skeleton lacks{default}; its "
            f"{kind}s are {', '.join(have[:12])}{', ...' if len(have) > 12 else ''}. Give "
            f"ReconstructOptions.feet with your rig's foot points and leg joints, or root="
            f"'reference' (--root reference) to keep the reference's root path")


def _camera_fits(skeleton, rotations, features, focal_length, num_threads, names, starts):
    f = features.num_frames
    stacked = np.concatenate([rotations[n] for n in names], axis=0)
    tile = (len(names), 1, 1)
    init = np.concatenate([starts[n] for n in names], axis=0) if names[0] in starts else None
    sol = solve_frames(skeleton, stacked, np.tile(features.points, tile), features.point_names,
                       np.tile(features.confidences, (len(names), 1)), strategy="camera_only",
                       focal_length=focal_length, num_threads=num_threads, initial_cameras=init)
    cams = np.concatenate([sol.camera_rotations, sol.gammas[:, None], sol.root_images], axis=1)
    return {n: (sol.errors[i * f:(i + 1) * f], cams[i * f:(i + 1) * f]) for i, n in enumerate(names)}


def _actor_skeleton(reference: _core.Motion, options: ReconstructOptions) -> tuple[_core.Skeleton, float]:
    ref = reference.skeleton
    if options.actor is not None:
        if not options.actor.same_topology(ref):
            raise InvalidArgumentError("the actor skeleton must have the reference's joints in the same tree")
        a = options.actor.with_dof_map(ref.dof_map)
        scale = float(np.linalg.norm(a.offsets, axis=1).sum()
                      / max(np.linalg.norm(ref.offsets, axis=1).sum(), 1e-12))
        return a, scale
    if options.actor_scale == 1.0:
        return ref, 1.0
    return ref.scaled(options.actor_scale), options.actor_scale


def reconstruct(reference: _core.Motion, features: Features, reference_keytimes: Keytimes,
                video_keytimes: Keytimes,
                options: ReconstructOptions = ReconstructOptions()) -> Reconstruction:
    """Reconstruct the actor's motion from the reference and the video's features.

    Args:
        reference: the reference clip (the part to use: slice it first).
        features: the video's 2D features (normalised), mapped to the reference's skeleton points.
        reference_keytimes / video_keytimes: the keytimes of both sides (seconds into each).
        options: see :class:`ReconstructOptions`.

    Raises:
        InvalidArgumentError / FileFormatError naming the problem, before any work is done.
    """
    options.validate()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    skeleton, scale = _actor_skeleton(reference, options)
    for name in features.point_names:
        if name not in VIRTUAL_POINTS:
            skeleton.point_index(name)  # raises naming the point
    if options.root == "contacts":
        check_feet(skeleton, options.feet, video_keytimes)
    ref = reference.with_skeleton(skeleton)
    if scale != 1.0:
        ref = _core.Motion(skeleton, ref.frame_time, ref.root_positions * scale, ref.rotations)
    fps_out = options.output_fps or reference.fps
    video_times = features.times
    tv = features.duration
    # Output frames n / fps_out up to the first one at or after the video's last frame (so
    # that the output spans the video; within 1 % of a frame counts as at it: a BVH's frame
    # time is rounded, CMU's 0.0083333 s put frame 144 5 us before a 1.2 s video's end and
    # added a frame); the timewarp is sampled at min(n / fps_out, end).
    n_out = int(math.ceil(tv * fps_out - 0.01)) + 1
    if n_out > MAX_OUTPUT_FRAMES:
        raise InvalidArgumentError(
            f"ReconstructOptions.output_fps: {fps_out:g} fps over the video's {tv:.3f} s gives {n_out} "
            f"output frames, more than {MAX_OUTPUT_FRAMES}; choose a lower rate")
    dense_times = np.minimum(np.arange(n_out) / fps_out, tv)
    try:
        warp = build_timewarp(reference_keytimes, video_keytimes, ref.duration, tv, skeleton,
                              options.check_coverage, options.warp_ends)
    except InvalidArgumentError as e:
        hint = _loop_hint(reference, reference_keytimes, video_keytimes, tv)
        if not hint:
            raise
        raise InvalidArgumentError(str(e) + hint) from None
    end = float(dense_times[-1] if n_out == 1 else (n_out - 1) / fps_out)
    # (To the video's end: its last frame may lie up to 1 % of an output frame past the output's.)
    contacts = contact_intervals(video_keytimes, max(tv, end)) if options.root == "contacts" else {}
    if contacts and options.root_options.flight and not skeleton.segment_masses:
        flights = flight_intervals(contacts, end) if all(f in contacts for f in options.feet) else []
        if flights:
            raise InvalidArgumentError(
                f"the video keytimes hold a flight ({flights[0][0]:.3f}-{flights[0][1]:.3f} s, both feet "
                "off the ground), whose ballistic centre of gravity needs segment masses, which only "
                "the CMU skeleton has; keep the solved root path in flights with ReconstructOptions("
                "root_options=RootOptions(flight=False)), or use root='reference' (--root reference)")
    warped_video = warp.apply(ref, video_times, 1.0 / features.fps)
    warped_dense = warp.apply(ref, dense_times, 1.0 / fps_out)

    # Virtual feature points (a detector's mid-hip, mid-shoulder, mid-ears) become End Sites of
    # the skeleton the solve uses; smoothing, root and output keep the reference's skeleton (at
    # the proportions the whole-clip solve found, when it found any).
    virtual = [n for n in features.point_names if n not in skeleton.point_names]
    solve_skeleton = with_virtual_points(skeleton, ref, virtual, options.profile) if virtual else skeleton
    reference_solve_skeleton = solve_skeleton
    timings["timewarp"] = time.perf_counter() - t0

    t = time.perf_counter()
    focal = math.inf if options.focal_length is None else options.focal_length
    search = options.focal_length is None
    if search and options.solve == "clip" and options.clip_focal:
        focal, search = options.focal_start, False  # the whole-clip solve estimates it
    # Above clip_max_fps the whole-clip solve takes every stride-th video frame: neighbouring
    # frames add little, and at high rates the correction's smoothness is stiff and slow. The
    # per-frame solve, which starts it, then solves those frames only.
    stride = (max(1, int(math.ceil(features.fps / options.clip_max_fps - 1e-9))) if options.solve == "clip"
              else 1)
    clip_frames = np.arange(0, features.num_frames, stride)

    def each_frame(focal_length: float, estimate: bool) -> FrameSolution:
        return solve_frames(solve_skeleton, warped_video.rotations[clip_frames], features.points[clip_frames],
                            features.point_names, features.confidences[clip_frames],
                            prior_weight=options.prior_weight, loss=options.loss,
                            loss_scale=options.loss_scale, focal_length=focal_length,
                            estimate_focal_length=estimate, num_threads=options.num_threads,
                            strategy=options.strategy)

    sol = each_frame(focal, search)
    timings["solve"] = time.perf_counter() - t

    clip = branches = faults = retimed = proportions = None
    focal = float(sol.focal_length)
    dof_vectors = sol.dof_vectors()
    if options.solve == "clip":
        t = time.perf_counter()
        sub = replace(features, fps=features.fps / stride, points=features.points[clip_frames],
                      confidences=features.confidences[clip_frames])
        sub_warped = _core.Motion(warped_video.skeleton, stride / features.fps,
                                  warped_video.root_positions[clip_frames],
                                  warped_video.rotations[clip_frames])
        clip, branches, faults, retimed, focal = _clip_solve(solve_skeleton, sub_warped, sub, sol, contacts,
                                                      options, (ref, warp))
        if (options.focal_length is None and options.clip_focal
                and max(focal / options.focal_start, options.focal_start / focal) > options.focal_restart):
            # Far from the start (a long lens, or a wide one): the per-frame solves, whose
            # solutions start the clip, again at the estimate, and the whole-clip solves after
            # them. (On the condition shot at f = 8: 27.0 -> 19.5 mm, 19.3 with the
            # focal length known.)
            first_estimate = focal
            sol = each_frame(focal, False)
            clip, branches, faults, retimed, focal = _clip_solve(solve_skeleton, sub_warped, sub, sol,
                                                          contacts, options, (ref, warp))
            branches["focal_restart"] = first_estimate
        if clip.log_scales.size and np.any(clip.log_scales):
            # The actor's proportions as the whole-clip solve found them: the rest of the
            # pipeline and the output motion are on that skeleton.
            groups, names = offset_groups(skeleton)
            proportions = {n: float(math.exp(v)) for n, v in zip(names, clip.log_scales)}
            logs = clip.log_scales
            skeleton = scaled_skeleton(skeleton, groups, logs)
            solve_skeleton = scaled_skeleton(solve_skeleton, offset_groups(solve_skeleton)[0], logs)
            ref = ref.with_skeleton(skeleton)
            warped_video = warped_video.with_skeleton(skeleton)
            warped_dense = warped_dense.with_skeleton(skeleton)
        dof_vectors = solver_dof_vectors(solve_skeleton, clip.theta)
        if retimed is not None:
            # The output carries the solved poses at the video frames, as displacements of eq. 1's
            # reference: between video frames it keeps that reference's smooth pace (the shifts,
            # found from noisy poses, hold at the video frames only; following the refined warp
            # there raised the acceleration error by 8% for 0.1 mm of MPJPE, docs/reconstruct.md).
            # Joints without DOFs keep eq. 1's reference (taking them from the refined warp
            # changed MPJPE by < 0.1 mm and raised the acceleration error by another 10%).
            on_refined = retimed.apply(ref, video_times[clip_frames], stride / features.fps).rotations
            poses = solved_rotations(solve_skeleton, on_refined, clip.theta)
            zeros = np.zeros((len(clip_frames), 3))
            dof_vectors = _core.dof_displacement(
                _core.Motion(solve_skeleton, 1.0, zeros, poses),
                _core.Motion(solve_skeleton, 1.0, zeros, warped_video.rotations[clip_frames]))
        timings["clip"] = time.perf_counter() - t
    solved_times = video_times[clip_frames]
    # Table 2's rows of the reference (original, timewarped) need only the final focal length:
    # with two threads or more their camera fits run beside the smoothing and the root stage (the
    # fits run in the core, without the interpreter's lock, on the pool's threads; the result
    # does not depend on them), then the output's row.
    original_times = np.arange(features.num_frames) / features.fps * (ref.duration / tv)
    original = ref.sample(np.minimum(original_times, ref.duration))[1]
    # The timewarped row starts where the solve did (paper 5.3's camera for the same pose),
    # the reconstructed one from the solved cameras; the original row needs its own start.
    # (With a stride the per-frame solve's cameras are at clip_frames: between them the
    # timewarped row starts from theirs interpolated.)
    starts = {"timewarped": _every_frame_cameras(sol.initial_cameras, clip_frames, features.num_frames)}
    rows: dict = {}
    stage: dict = {}

    def reference_rows() -> None:
        rows.update(fit_error(reference_solve_skeleton,
                              {"original": original, "timewarped": warped_video.rotations},
                              features, focal, options.num_threads, starts=starts))

    def smooth_and_root() -> None:
        t = time.perf_counter()
        try:
            # (The last video frame may lie up to 1 % of an output frame past the output's last.)
            smoothed = _core.smooth_dof_displacement(warped_dense, np.minimum(solved_times, end), dof_vectors,
                                                     options.knot_spacing / features.fps)
        except InvalidArgumentError as e:
            raise InvalidArgumentError(f"ReconstructOptions.knot_spacing {options.knot_spacing:g} video "
                                       f"frames at {features.fps:g} fps: {e}") from None
        if clip is not None and clip.contacts:
            # The root's world path of the clip solve, as a displacement of the timewarped
            # reference's path (its detail between video frames stays), carried to the output rate.
            shift = clip.root_positions - warped_video.root_positions[clip_frames]
            spacing = (float(solved_times[1] - solved_times[0]) if len(solved_times) > 1
                       else 1.0 / features.fps)
            spline = _core.MultilevelBSpline.fit(solved_times, shift, spacing, domain=(0.0, max(tv, end)))
            roots = warped_dense.root_positions + spline.evaluate(np.arange(n_out) / fps_out)
            smoothed = _core.Motion(smoothed.skeleton, smoothed.frame_time, roots, smoothed.rotations)
        timings["smooth"] = time.perf_counter() - t
        t = time.perf_counter()
        root_info: dict = {}
        motion = smoothed
        if options.root == "contacts":
            feet = {f: spec["points"] for f, spec in options.feet.items() if f in contacts}
            legs = {f: spec["joints"] for f, spec in options.feet.items() if f in contacts}
            # Flights need every foot marked: an unmarked foot may be on the ground.
            root_options = options.root_options
            if not all(f in contacts for f in options.feet):
                root_options = replace(root_options, flight=False)
            # With the whole-clip solve the feet are planted at the video frames already; the
            # root stage's shift and stance-leg IK then only mend what the interpolation to the
            # output rate leaves between them (measured on the quick accuracy pairings: MPJPE
            # unchanged to 0.1 mm, foot skating 2.1 -> 0.1 mm per output frame).
            planted = None
            if clip is not None and clip.contacts:
                planted = {(c.foot, c.interval): (c.point, clip.anchors[i])
                           for i, c in enumerate(clip.contacts)}
            motion, root_info = estimate_root(smoothed, warped_dense, feet, contacts, legs, root_options,
                                              planted)
        timings["root"] = time.perf_counter() - t
        stage["motion"], stage["root_info"] = motion, root_info

    t = time.perf_counter()
    if _resolved_threads(options.num_threads) > 1:
        _side_by_side(smooth_and_root, reference_rows)
    else:
        smooth_and_root()
        reference_rows()
    motion, root_info = stage["motion"], stage["root_info"]
    overlap = time.perf_counter() - t

    t = time.perf_counter()
    recon_video = motion.sample(np.minimum(video_times, motion.duration))[1]
    clip_cameras = None if clip is None else _every_frame_cameras(clip.cameras, clip_frames,
                                                                  features.num_frames)
    solved = (clip_cameras if clip is not None
              else np.concatenate([sol.camera_rotations, sol.gammas[:, None], sol.root_images], axis=1))
    # (The output's row on the actor's skeleton when the proportions were estimated.)
    rows.update(fit_error(solve_skeleton, {"reconstructed": recon_video}, features, focal,
                          options.num_threads, starts={"reconstructed": solved}))
    rows = {name: rows[name] for name in ("original", "timewarped", "reconstructed")}
    # A frame without features has nothing to fit: NaN, not a perfect 0.
    empty = ~np.any(features.confidences > 0, axis=1)
    errors = {name: np.where(empty, np.nan, e) for name, (e, _) in rows.items()}
    # The cameras of the output: the whole-clip solve's (continuous by construction; the
    # per-frame camera-only fits behind e(t) may jump where a detector's features do).
    cameras = clip_cameras if clip is not None else rows["reconstructed"][1]
    # e(t): the output's row, and the reference's rows where they ran alone (beside the root
    # stage, only what they took longer than it).
    timings["errors"] = (time.perf_counter() - t
                         + max(0.0, overlap - timings["smooth"] - timings["root"]))
    present = int(np.count_nonzero(features.confidences > 0))
    rms_px = math.sqrt(float(np.nansum(errors["reconstructed"])) / max(present, 1)) * features.scale
    planted = {} if clip is None else {(c.foot, c.interval): skeleton.point_names[c.point]
                                       for c in clip.contacts
                                        if c.point < skeleton.num_points}
    # The features' width for their height against the timewarped reference's own camera fits
    # (a width and height given the wrong way round: physics.feature_aspect), a median over at
    # most ASPECT_FRAMES frames spread over the video.
    every = slice(None, None, max(1, math.ceil(features.num_frames / ASPECT_FRAMES)))
    tw_points = predicted_features(reference_solve_skeleton, warped_video.rotations[every],
                                   [reference_solve_skeleton.point_index(n) for n in features.point_names],
                                   np.zeros((len(warped_video.rotations[every]), sol.theta.shape[1])),
                                   rows["timewarped"][1][every], focal)
    aspect = feature_aspect(features.points[every], features.confidences[every], tw_points)
    physics = check_physics(motion, cameras, features.fps, contacts,
                            {f: spec["points"] for f, spec in options.feet.items()}, rms_px,
                            contact_points=planted, reference_roots=warped_dense.root_positions,
                            aspect=aspect)
    timings["total"] = time.perf_counter() - t0
    return Reconstruction(motion, cameras, focal, errors, sol, warp, timings, root_info,
                          features.fps, clip, branches, physics, faults, clip_frames, retimed, proportions)


def _loop_hint(reference: _core.Motion, reference_keytimes: Keytimes, video_keytimes: Keytimes,
               video_duration: float) -> str:
    """Where the video's keytimes have more events than a repeating reference's and a part of it
    looped has them (motionrecon.cycle.loop_to_events), how to get that part; else ''."""
    from .keytimes import more_events

    if not more_events(reference_keytimes, video_keytimes):
        return ""
    from .cycle import loop_to_events

    try:
        fitted = loop_to_events(reference, reference_keytimes, video_keytimes, video_duration)
    except InvalidArgumentError:
        fitted = None
    if fitted is None:
        return ""
    a, b = fitted[2]["cycle_s"]
    return (f"; the reference repeats (its {a:.2f}-{b:.2f} s cycle): motionrecon.cycle.loop_to_events("
            "reference, reference_keytimes, video_keytimes, features.duration) gives a part of it looped "
            "with the video's events (the command line does this itself)")


def _every_frame_cameras(cameras: np.ndarray, frames: np.ndarray, count: int) -> np.ndarray:
    """(count, 6) cameras at every video frame from those at ``frames`` (ascending, from 0):
    rotations by slerp, distance and root image linearly, held beyond the last."""
    if len(frames) == count:
        return cameras
    k = np.arange(count)
    last = len(frames) - 1
    j = np.clip(np.searchsorted(frames, k, side="right") - 1, 0, last)
    nxt = np.minimum(j + 1, last)
    exact = (frames[j] == k) | (j == last)
    u = np.where(exact, 0.0, (k - frames[j]) / np.where(exact, 1, frames[nxt] - frames[j]))
    q = _core.quat_exp(cameras[:, :3])
    a = q[j]
    # slerp(a, b, u) = a exp(u log(a^-1 b)), log on the short arc.
    step = _core.quat_log(_core.quat_multiply(a * np.array([1.0, -1.0, -1.0, -1.0]), q[nxt]))
    between = _core.quat_log(_core.quat_multiply(a, _core.quat_exp(u[:, None] * step)))
    out = np.empty((count, 6))
    out[:, :3] = np.where(exact[:, None], cameras[j, :3], between)
    out[:, 3:] = (1 - u)[:, None] * cameras[j, 3:] + u[:, None] * cameras[nxt, 3:]
    return out


def _rows_contacts(skeleton: _core.Skeleton, warped_video: _core.Motion, times: np.ndarray, rows: np.ndarray,
                   frame_time: float, contacts: Mapping[str, Sequence[tuple[float, float]]],
                   feet: Mapping[str, Mapping[str, Sequence[str]]]) -> list[ClipContact]:
    """_clip_contacts of the video frames ``rows`` alone, ``frame_time`` apart."""
    sub = _core.Motion(warped_video.skeleton, frame_time, warped_video.root_positions[rows],
                       warped_video.rotations[rows])
    return _clip_contacts(skeleton, sub, times[rows], contacts, feet)


def _clip_contacts(skeleton: _core.Skeleton, warped_video: _core.Motion, times: np.ndarray,
                   contacts: Mapping[str, Sequence[tuple[float, float]]],
                   feet: Mapping[str, Mapping[str, Sequence[str]]]) -> list[ClipContact]:
    """One contact per foot contact interval: its point is the foot point lowest on average in
    the timewarped reference during the contact, at the reference's mean height for it."""
    pos = _core.Kinematics(skeleton).forward(warped_video.root_positions, warped_video.rotations)
    out = []
    for foot, intervals in contacts.items():
        if foot not in feet:
            continue
        idx = [skeleton.point_index(p) for p in feet[foot]["points"]]
        for i, (a, b) in enumerate(intervals):
            frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
            if len(frames) == 0:
                continue
            heights = pos[np.ix_(frames, idx)][:, :, 1].mean(axis=0)
            j = int(np.argmin(heights))
            out.append(ClipContact(foot, idx[j], int(frames[0]), int(frames[-1]), float(heights[j]), i))
    return out


def _cg_factor(fps: float) -> float:
    """How much larger than at CG_RATE the conjugate-gradient budgets are at ``fps``."""
    return max(1.0, fps / CG_RATE) ** 2


def _cg_budget(iterations: int, factor: float) -> int:
    return min(max(iterations, MAX_LINEAR_ITERATIONS), math.ceil(iterations * factor - 1e-9))


def _rough(options: _core.ClipSolverOptions, factor: float) -> _core.ClipSolverOptions:
    """``options`` with at most FIRST_PASS_ITERATIONS (its conjugate gradients times the rate's
    ``factor``, _cg_factor)."""
    rough = copy.copy(options)
    rough.max_iterations = min(rough.max_iterations, FIRST_PASS_ITERATIONS[0])
    rough.linear_iterations = min(rough.linear_iterations, _cg_budget(FIRST_PASS_ITERATIONS[1], factor))
    return rough


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _steady(options: _core.ClipSolverOptions) -> _core.ClipSolverOptions:
    """``options`` for a camera that neither pans nor tilts: its heading and tilt rates at
    STEADY_HEADING_SIGMA / STEADY_TILT_SIGMA unless ``options`` sets them."""
    steady = copy.copy(options)
    if math.isinf(steady.camera_heading_rate_sigma):
        steady.camera_heading_rate_sigma = STEADY_HEADING_SIGMA
    if math.isinf(steady.camera_tilt_rate_sigma):
        steady.camera_tilt_rate_sigma = STEADY_TILT_SIGMA
    return steady


def _clean_share(sigma: float, band: tuple[float, float]) -> float:
    """1 where the measured feature noise ``sigma`` is below ``band``, 0 above it, linear between."""
    low, high = band
    return min(1.0, max(0.0, (high - sigma) / (high - low)))


def _free_and_held(solve, options: _core.ClipSolverOptions, num_threads: int):
    """solve(options, True) and solve(options, False) (the proportions free and held, or the
    camera free and steady): side by side on one thread each where there are two (a solve gains
    little from a second thread)."""
    if _resolved_threads(num_threads) <= 1:
        return solve(options, True), solve(options, False)
    one = copy.copy(options)
    one.num_threads = 1
    pair: dict = {}
    _side_by_side(lambda: pair.__setitem__("free", solve(one, True)),
                  lambda: pair.__setitem__("held", solve(one, False)))
    return pair["free"], pair["held"]


def _timing_prior(skeleton, reference_rotations, frame_time, timing, along, prior_sigma):
    """solve_clip's prior_scales and prior_spread for the reference's timing (None: off): the
    covariance prior_sigma^2 + (speed timing)^2 in every direction, (along v)(along v)^T more."""
    scales = timing_prior_scales(reference_rotations, frame_time, timing, prior_sigma) if timing > 0 else None
    spread = (timing_prior_spread(skeleton, reference_rotations, frame_time, along, prior_sigma, scales)
              if along > 0 else None)
    return scales, spread


def _clip_solve(skeleton: _core.Skeleton, warped_video: _core.Motion, features: Features, sol: FrameSolution,
                contacts: Mapping[str, Sequence[tuple[float, float]]], options: ReconstructOptions,
                keytime_warp: tuple[_core.Motion, Timewarp]):
    """The branch choice, a first whole-clip solve, the faults and the noise it shows, then the
    final solve (after each of ``options.retime.rounds`` refinements of the timewarp). Returns
    (clip solution, branches, faults, the refined warp or None, the focal length)."""
    adapt = options.adapt_to_noise
    clip_options = copy.copy(options.clip) if options.clip is not None else _core.ClipSolverOptions()
    if clip_options.num_threads == 0:  # unset: the pipeline's thread count
        clip_options.num_threads = options.num_threads
    factor = _cg_factor(features.fps)  # (the conjugate gradients' budgets at this rate: CG_RATE)
    clip_options.linear_iterations = _cg_budget(clip_options.linear_iterations, factor)
    # With the focal length unknown, it is one more unknown of every whole-clip solve (1/f,
    # started at the per-frame solves' focal_start, then at the previous solve's estimate).
    clip_options.estimate_focal_length = options.focal_length is None and options.clip_focal
    if adapt:
        clip_options.prior_weight = (clip_options.feature_sigma / options.prior_sigma) ** 2
        clip_options.prior_robust_angle = options.prior_robust_angle
    points = [skeleton.point_index(n) for n in features.point_names]
    feats = np.where(features.confidences[..., None] > 0, features.points, 0.0)
    start, branches = choose_branches(skeleton, warped_video.rotations, feats, points, features.confidences,
                                      sol, options.turn_sigma, clip_options.feature_sigma,
                                      point_names=features.point_names if options.repair_faults else None,
                                      prior_weight=options.prior_weight, loss=options.loss,
                                      loss_scale=options.loss_scale, num_threads=options.num_threads,
                                      strategy=options.strategy)
    clip_contacts = _clip_contacts(skeleton, warped_video, features.times, contacts, options.feet)
    # (With root="reference" the output's root path is the reference's, at its hip height: it
    # keeps the reference's legs, so the proportions are held; an actor skeleton given is the
    # actor's, held as given.)
    estimate = options.proportions == "estimate" and options.root == "contacts" and options.actor is None
    groups = offset_groups(skeleton)[0] if estimate else []
    focal = float(sol.focal_length)
    confidences = features.confidences
    if np.any(start["swapped"]):
        feats, confidences = swap_legs(features.point_names, feats, confidences, start["swapped"])
    # A first, rough solve: what it is for (the faults, the noise, the timewarp's refinement)
    # does not need the last millimetre, the next solve starts from it.
    # (Without a prior there is nothing to refine the timewarp for.)
    rounds = options.retime.rounds if clip_options.prior_weight > 0 else 0
    rough_first = bool(adapt or options.repair_faults or rounds)
    first = _rough(clip_options, factor) if rough_first else clip_options
    clip_options.proportion_sigma = options.proportion_sigma
    # camera="auto" has nothing to choose when the options set both steady terms themselves.
    camera = options.camera
    if camera == "auto" and math.isfinite(clip_options.camera_heading_rate_sigma) \
            and math.isfinite(clip_options.camera_tilt_rate_sigma):
        camera = "steady"
    if camera == "steady":
        clip_options = _steady(clip_options)
        first = _rough(clip_options, factor) if rough_first else clip_options
    # The proportions are unknowns of the solves after the first (they need the noise it
    # measures; the first of those decides on them): the first holds the reference's.

    def first_solve(opts, rows=slice(None), cts=clip_contacts):
        return solve_clip(skeleton, warped_video.rotations[rows], feats[rows], points, confidences[rows],
                          start["theta"][rows], start["cams"][rows], warped_video.root_positions[rows], cts,
                          1.0 / features.fps, focal, opts)

    camera_pair = None  # (free, steady, video frames) of the first solve, for camera="auto"
    n = len(features.times)
    # A long clip shows its camera and the prior's scale on its middle PROPORTION_FRAMES frames,
    # at its own rate: their rows and contacts.
    middle = slice(None), clip_contacts
    if n > PROPORTION_FRAMES:
        lo = (n - PROPORTION_FRAMES) // 2
        rows = np.arange(lo, lo + PROPORTION_FRAMES)
        middle = rows, _rows_contacts(skeleton, warped_video, features.times, rows, 1.0 / features.fps,
                                      contacts, options.feet)
    if camera == "auto":
        # Both ways side by side (one thread each where there are two): the camera free to pan
        # and tilt, and held steady; which one the clip shows is decided once the noise is known.
        # A long clip: that pair on its middle frames, then the first solve of all frames free.
        rows, cts = middle
        free_first, steady_first = _free_and_held(
            lambda opts, free: first_solve(opts if free else _steady(opts), rows, cts), first,
            options.num_threads)
        camera_pair = (free_first, steady_first, min(n, PROPORTION_FRAMES))
        clip = free_first if n <= PROPORTION_FRAMES else first_solve(first)
    else:
        clip = first_solve(first)
    focal = clip.focal_length
    prior_sigma = options.prior_sigma
    if adapt and options.prior_from_clip and clip_options.prior_weight > 0:
        # (A long clip is probed on its middle PROPORTION_FRAMES frames: two single-thread
        # iterations over all of 3000 frames cost 13 % of the pipeline. Not every stride-th
        # frame: the smoothness terms, per second^2, then hold the corrections far less, and
        # gamma grows, tau shrinks (3000 frames: 0.012 against 0.042).)
        rows, window = middle
        probed = clip
        if n > PROPORTION_FRAMES:
            probed = replace(clip, theta=clip.theta[rows], cameras=clip.cameras[rows],
                             root_positions=clip.root_positions[rows], contacts=tuple(window))
        evidence = prior_evidence(skeleton, warped_video.rotations[rows], feats[rows], points,
                                  confidences[rows], probed, 1.0 / features.fps, first, options.num_threads)
        prior_sigma *= max(PRIOR_TIGHTEST, min(1.0, math.sqrt(evidence["tau"] / PRIOR_TAU)))
        branches["prior_evidence"] = {**evidence, "prior_sigma": prior_sigma}
    faults = None
    mended, conf = feats, confidences
    again = False
    if options.repair_faults or adapt:
        predicted = predicted_features(scaled_skeleton(skeleton, groups, clip.log_scales),
                                       warped_video.rotations, points, clip.theta, clip.cameras, focal)
    if options.repair_faults:
        mended, conf, faults = find_faults(features.point_names, feats, confidences, predicted,
                                           clip_options.feature_sigma)
        # Frames the branch choice swapped back count as swapped (a second swap undoes one).
        twice = set(faults.swapped_frames) & set(branches["swapped_frames"])
        once = sorted((set(faults.swapped_frames) | set(branches["swapped_frames"])) - twice)
        again = bool(faults.swapped_frames or faults.outliers)
        faults = Faults(tuple(once), faults.outliers)
        mended = np.where(conf[..., None] > 0, mended, 0.0)
    if adapt:
        # The features' noise, measured on the first solve's residuals (a robust standard
        # deviation per coordinate), sets the feature yardstick and with it every weight:
        # the prior believes the reference to prior_sigma radians per DOF, whatever the noise.
        residual = (mended - predicted)[(conf > 0) & np.all(np.isfinite(predicted), axis=2)]
        if residual.size:
            sigma = 1.4826 * float(np.median(np.abs(residual)))
            sigma = float(np.clip(sigma, 0.2 * clip_options.feature_sigma, 2.0 * clip_options.feature_sigma))
            clip_options = copy.copy(clip_options)
            clip_options.feature_sigma = sigma
            clip_options.loss_scale = 2.0 * sigma
            clip_options.prior_weight = (sigma / prior_sigma) ** 2
            clip_options.proportion_sigma = (options.proportion_sigma
                                             * min(1.0, (PROPORTION_NOISE / sigma) ** 2))
            branches["feature_sigma"] = sigma
            again = True
    if camera_pair is not None:
        # The steady camera's cost of fitting the clip: its objective without its own terms,
        # against the free camera's, in units of the measured feature sigma^2 (both solves
        # weigh every term with the first solve's yardstick, first.feature_sigma).
        free_first, steady_first, m = camera_pair
        unit = branches.get("feature_sigma", first.feature_sigma)
        # (Both without the heading and tilt rate terms: the free solve has those of the options,
        # if they set one of them.)
        dt = 1.0 / features.fps
        cost = steady_first.final_cost - steady_camera_cost(steady_first.cameras, dt, _steady(first))
        free_cost = free_first.final_cost - steady_camera_cost(free_first.cameras, dt, first)
        evidence = (cost - free_cost) / unit ** 2
        per_pair = evidence / max(m - 1, 1)
        steady = per_pair < STEADY_EVIDENCE
        branches["steady_camera"] = {"evidence": float(evidence), "per_frame_pair": float(per_pair),
                                     "steady": bool(steady)}
        if steady:
            clip_options = _steady(clip_options)
            if m == n:  # (a long clip's later solves start from its free first solve)
                clip = steady_first
                focal = clip.focal_length
    else:
        branches["steady_camera"] = {"evidence": None, "per_frame_pair": None, "steady": camera == "steady"}
    # A rough first solve is always followed by a full one.
    solves = max(rounds, int(again or rough_first or bool(groups)))
    if (camera == "auto" and solves and math.isinf(clip_options.camera_tilt_rate_sigma)
            and math.isinf(clip_options.camera_heading_rate_sigma)):
        # Not steady, and the options set neither rate: the pan is free; the tilt as far as the
        # measured noise allows (TILT_NOISE), in the solves after the first.
        share = _clean_share(clip_options.feature_sigma, TILT_NOISE)
        if share > 0:
            clip_options = copy.copy(clip_options)
            clip_options.camera_tilt_rate_sigma = STEADY_TILT_SIGMA / share
    # The rates the later solves hold the camera to (None: no term), for the report.
    branches["steady_camera"].update(
        {"heading_rate_sigma": _finite_or_none(clip_options.camera_heading_rate_sigma),
         "tilt_rate_sigma": _finite_or_none(clip_options.camera_tilt_rate_sigma)})
    # The reference's timing in the later solves' prior, as far as the measured noise allows.
    share = _clean_share(clip_options.feature_sigma, PRIOR_TIMING_NOISE)
    if clip_options.prior_weight <= 0:
        share = 0.0
    timing, along = options.prior_timing * share, options.prior_timing_along * share
    # (Against prior_sigma as given: where the clip shows a near copy, its tightening scales the
    # whole covariance, the timing's share with it, as tau measured the corrections' spread with
    # it. Without adapt_to_noise, the sigma of the options' own prior_weight.)
    joint_sigma = options.prior_sigma
    if not adapt and (timing or along):
        joint_sigma = clip_options.feature_sigma / math.sqrt(clip_options.prior_weight)
    branches["prior_timing"] = {"timing_s": timing, "along_s": along,
                                "feature_sigma": clip_options.feature_sigma}
    reference, warp = keytime_warp
    ref_rotations, theta, retimed = warped_video.rotations, clip.theta, None
    # The proportions are decided once, by a solve with them free beside one with them held: the
    # first of these solves where there are two or more (a rough one, between refinements; the
    # solves after it, the final one too, run once with the choice), else the only one.
    decided = None  # the kept log scales (empty: the reference's lengths held) once decided
    decide_at = 0 if solves >= 2 else solves - 1
    for i in range(solves):
        if i < rounds:
            # Coordinate descent on the clip's objective with the warp's shifts as unknowns: the
            # prior's cost against a shifted reference (motionrecon.retime), same poses.
            poses = solved_rotations(skeleton, ref_rotations, clip.theta)
            retimed, _ = refine_timewarp(reference, warp, poses, features.times,
                                         clip_options.feature_sigma / math.sqrt(clip_options.prior_weight),
                                         clip_options.prior_robust_angle, options.retime, options.num_threads)
            ref_rotations, theta = retimed_start(skeleton, reference, retimed, poses, features.times)
        # Only the last solve needs the last millimetre: the ones between refinements are rough.
        final = i == solves - 1
        start = clip
        here = clip_options if final else _rough(clip_options, factor)
        every = (slice(None), 1.0 / features.fps, clip_contacts)  # (rows, frame time, contacts)

        def timing_prior(frames, ref_rotations=ref_rotations):
            # solve_clip's prior_scales and prior_spread on these frames (the same for the free
            # and the held proportions: the DOF map is the skeleton's).
            rows, dt, _ = frames
            return _timing_prior(skeleton, ref_rotations[rows], dt, timing, along, joint_sigma)

        prior_every = timing_prior(every)

        def solve(opts, proportions, frames=every, prior=prior_every, on=skeleton, start=start,
                  ref_rotations=ref_rotations, theta=theta, focal=focal):
            rows, dt, cts = frames
            scales, spread = prior
            return solve_clip(on, ref_rotations[rows], mended[rows], points, conf[rows], theta[rows],
                              start.cameras[rows], start.root_positions[rows], cts, dt, focal, opts,
                              groups if proportions else [],
                              np.clip(start.log_scales, -1.0, 1.0) if proportions else (), scales, spread)

        def held_at(logs, here=here, solve=solve):
            # Every frame on the skeleton with those log scales (empty: the reference's), held.
            return replace(solve(here, False, on=scaled_skeleton(skeleton, groups, logs)), log_scales=logs)

        if groups and decided is None and i == decide_at:
            # The proportions are kept only when they explain the clip clearly better than the
            # reference's: the same solve with them held beside it, and the objective's drop in
            # units of the feature sigma^2 against PROPORTION_EVIDENCE. A long clip decides on
            # every stride-th frame (at most PROPORTION_FRAMES; the lengths are the clip's
            # own, a few dozen frames show them), to the last millimetre (its choice is then held
            # in every solve), then solves all frames with the choice held.
            stride = max(1, math.ceil(n / PROPORTION_FRAMES))
            frames, pair, pair_options = every, solve, here
            if stride > 1:
                pair_options = clip_options
                pick = np.arange(0, n, stride)
                dt = stride / features.fps
                frames = (pick, dt, _rows_contacts(skeleton, warped_video, features.times, pick, dt, contacts,
                                                   options.feet))
                pair = functools.partial(solve, frames=frames, prior=timing_prior(frames))
            free, held = _free_and_held(pair, pair_options, options.num_threads)
            # (In units of at least PROPORTION_NOISE: below it the residuals are the reference's
            # poses' misfit more than noise, and lengths would take some of it.)
            unit = max(clip_options.feature_sigma, PROPORTION_NOISE)
            evidence = (held.final_cost - free.final_cost) / unit ** 2
            branches["proportion_evidence"] = float(evidence)
            keep = evidence >= PROPORTION_EVIDENCE
            decided = free.log_scales if keep else np.zeros(0)
            clip = (free if keep else held) if frames is every else held_at(decided)
        elif decided is not None and len(decided) and n > PROPORTION_FRAMES:
            clip = held_at(decided)  # (a long clip: the lengths it decided on, held)
        else:  # (kept lengths stay free in a short clip's later solves; no groups: none)
            clip = solve(here, decided is not None and bool(len(decided)))
        focal = clip.focal_length
    return clip, branches, faults, retimed, focal
