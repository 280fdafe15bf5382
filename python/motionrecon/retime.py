"""The keytime timewarp refined by the solved motion (our extension of paper section 4).

Eq. 1's map is piecewise linear between keytimes: between two events it assumes the actor
moves at the reference's pace. A different performance does not (a kick's leg swings late, a
hop's arms lead), and the prior of eq. 5 then pulls each frame toward a reference pose from
the wrong moment. After a whole-clip solve we keep the solved poses and move each keytime
group's reference time by a shift delta_k per video frame, chosen by dynamic programming to
minimise the prior's own cost against the shifted reference plus a cost on how fast the
shift changes:

    sum_k sum_j rho(|pose_kj (-) ref_j(t_k + delta_gk)|) / prior_sigma^2
      + sum_k ((delta_k - delta_(k-1)) / dt / rate_sigma)^2

(rho: the clip solve's prior Huber at ``robust_angle``; j over the group's joints, the root
joint left out: its orientation is the camera's gauge). For the joints with DOFs the features
do not depend on the shift for fixed poses, so this is a coordinate-descent step on the
whole-clip objective with the shifts as extra unknowns; the clip solve then runs again
against the shifted reference from the same poses. A joint without DOFs has no correction:
its "pose" is the previous reference's, so it holds the shift near the previous one (it is
counted: leaving it out changed the accuracy suites by -0.3 to +0.2 mm, docs/reconstruct.md).
The shifts found at the video frames are bounded (``max_shift``), change by at most
``max_rate`` seconds per second (in steps of a reference frame, or of ``max_rate`` video
frames' time when that is shorter), and keep reference time increasing (or standing still
where the keytime warp holds a pose at an end) and inside the reference; the B-spline that
carries them to every time may pass those bounds slightly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .timewarp import Timewarp

__all__ = ["RetimeOptions", "refine_timewarp", "retimed_start"]


@dataclass(frozen=True)
class RetimeOptions:
    """Options of the timewarp refinement (:func:`refine_timewarp`).

    rounds: how many times the whole-clip solve is followed by a refinement and solved again
        (0: eq. 1's keytime warp only).
    max_shift: seconds of reference time a group's moment may move either way.
    rate_sigma: seconds per second; how much a change of the shift costs (a change of
        rate_sigma per second of video costs as much as one feature sigma).
    max_rate: seconds per second; the fastest the shift may change.
    smoothing: knot spacing, in the whole-clip solve's frames (video frames, or every
        stride-th above ReconstructOptions.clip_max_fps), of the cubic B-spline that carries the
        shifts found at those frames to every time (so that the reference's pace changes
        smoothly).

    Each keytime group (a leg; the joints of no group) gets its own shift: a kick's legs keep
    their own pace.
    """

    rounds: int = 2
    max_shift: float = 0.3
    rate_sigma: float = 0.5
    max_rate: float = 0.6
    smoothing: float = 2.0

    def validate(self) -> None:
        def bad(name: str, what: str) -> InvalidArgumentError:
            return InvalidArgumentError(f"RetimeOptions.{name}: {what}, got {getattr(self, name)!r}")

        if not (isinstance(self.rounds, int) and self.rounds >= 0):
            raise bad("rounds", "must be a whole number >= 0 (0: no refinement)")
        for name in ("max_shift", "rate_sigma", "max_rate", "smoothing"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise bad(name, "must be a finite number of seconds (per second) > 0")


def _best_path(cost: np.ndarray, allowed: np.ndarray, steps: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """Viterbi over states, for G problems at once: cost (G, S, F); transitions by ``steps``
    (state index changes, -h..h) costing ``trans``; ``allowed`` (G, F, 2h + 1) masks the steps
    each frame may take from frame k - 1 to k. The best state per problem and frame (G, F)
    (C++ ``BestStatePaths``)."""
    return _core.best_state_paths(cost, allowed, steps, trans)


def refine_timewarp(reference: _core.Motion, warp: Timewarp, rotations: np.ndarray, times: np.ndarray,
                    prior_sigma: float, robust_angle: float, options: RetimeOptions = RetimeOptions(),
                    num_threads: int = 0) -> tuple[Timewarp, np.ndarray]:
    """The keytime warp ``warp`` refined so that the reference follows the solved poses.

    Args:
        reference: the reference clip the warp was built for.
        warp: eq. 1's keytime warp (the shifts are measured from it).
        rotations: (F, J, 4) the solved poses at the video ``times`` (s, evenly spaced).
        prior_sigma, robust_angle: the whole-clip prior's (radians).
        num_threads: for the shifts' costs (0: every core).

    Returns:
        (the refined warp, (F, G) the shifts found at the video frames, seconds per group in the
        order of ``warp.knots``; the warp carries them smoothed, see RetimeOptions.smoothing).
    """
    f = len(times)
    if f < 2:
        return warp, np.zeros((f, len(warp.knots)))
    dt = float(times[1] - times[0])
    # Shifts in steps of a reference frame, or finer when a video frame would not allow one
    # (a reference at about the video's rate): at least one step per video frame.
    h = min(reference.frame_time, options.max_rate * dt)
    n = int(round(options.max_shift / h))
    shifts = np.arange(-n, n + 1) * h
    joint_times = warp.joint_times(times)  # (F, J)
    names = list(warp.knots)
    # Which group's cost a joint adds to (-1: none); the root's orientation is the camera's gauge.
    groups = [names.index(g) if g in names else -1 for g in warp.joint_map]
    groups[0] = -1
    poses = _core.Motion(reference.skeleton, dt, np.zeros((f, 3)), np.asarray(rotations, dtype=np.float64))
    # (G, S, F): the prior's Huber of every joint's angle to its shifted reference, per group.
    costs = reference.shifted_prior_costs(poses, joint_times, n, groups, len(names), robust_angle,
                                          num_threads, h) / prior_sigma ** 2
    half = int(math.floor(options.max_rate * dt / h + 1e-9))
    steps = np.arange(-half, half + 1)
    trans = (steps * h / dt / options.rate_sigma) ** 2
    bases = np.stack([warp.to_reference(times, name) for name in names])  # (G, F)
    # States outside the reference, and steps that would turn its time back, are out; a
    # tie-break toward the keytimes' own moment (a group with no joints to decide).
    moved = bases[:, None, :] + shifts[None, :, None]  # (G, S, F)
    inside = (moved >= -1e-9) & (moved <= reference.duration + 1e-9)
    cost = np.where(inside, costs + 1e-6 * (shifts[None, :, None] / options.max_shift) ** 2, np.inf)
    # (Where the warp holds a pose, build_timewarp's held ends, the time may stand still.)
    advance = np.diff(bases, axis=1, prepend=bases[:, :1])[:, :, None]
    allowed = (advance + steps * h > 1e-9) | ((advance <= 1e-9) & (steps >= 0))  # (G, F, T)
    allowed[:, 0] = True
    out = shifts[_best_path(cost, allowed, steps, trans)].T  # (F, G)
    # The shifts are whole steps at the solve's frames: a cubic B-spline through them (knot
    # spacing `smoothing` of those frames), sampled at the reference's rate (or finer), keeps
    # the refined reference's pace from jumping at every frame.
    end = warp.video_duration
    # (The clip solve's frame times may pass the video's end by a rounding step.)
    spline = _core.MultilevelBSpline.fit(times, out, options.smoothing * dt,
                                         domain=(0.0, max(end, float(times[-1]))))
    dense = np.linspace(0.0, end, int(math.ceil(end / min(h, dt) - 1e-9)) + 1)
    smooth = spline.evaluate(np.minimum(dense, times[-1]))  # held beyond the last solved frame
    knots = {}
    for g, name in enumerate(warp.knots):
        # (Never back in time; a shift that runs past the reference's end holds its last frame.)
        ref = np.clip(warp.to_reference(dense, name) + smooth[:, g], 0.0, reference.duration)
        knots[name] = (np.maximum.accumulate(ref), dense)
    return Timewarp(warp.reference_duration, warp.video_duration, knots, warp.joint_map), out


def retimed_start(skeleton: _core.Skeleton, reference: _core.Motion, refined: Timewarp, rotations: np.ndarray,
                  times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The refined reference at the video ``times`` ((F, J, 4)) and the solver correction
    (F, N) from it to the solved poses ``rotations``: the next solve's start. A joint with fewer
    DOFs than three keeps what its DOFs can reach; the rest of it is the refined reference's."""
    dt = float(times[1] - times[0]) if len(times) > 1 else 1.0
    ref_rotations = refined.apply(reference, times, dt).rotations
    zeros = np.zeros((len(times), 3))
    full = _core.dof_displacement(_core.Motion(skeleton, dt, zeros, np.asarray(rotations, dtype=np.float64)),
                                  _core.Motion(skeleton, dt, zeros, ref_rotations))
    return ref_rotations, (full[:, 3:] if skeleton.dof_map.root_translation else full)

