"""The root trajectory (paper section 6, eqs. 9-12).

A tracking camera sees the body relative to its root, so the video alone cannot tell where
the actor goes. The root path starts as the timewarped reference's (scaled to the actor:
the horizontal path is the reference's) and is then made plausible:

* **Contact** (6.1): at every frame where a foot is on the ground (from the video's
  keytimes), its contact point — the foot point lowest in the timewarped reference during
  that contact — should be at the reference's height for it and stay put for the whole contact.
  The root shift that does this, averaged over the feet on the ground, is sampled at the
  contact frames and smoothed over time with multilevel B-splines (eq. 8; finest knots
  0.1 s apart, so that the root moves as a body does), as the paper corrects the stance
  foot's height; what one smooth shift cannot do for two feet at once is done by a damped
  least-squares IK on each stance leg (hip, knee, ankle DOF), whose change is smoothed the
  same way at the output's frame time (in the spirit of Lee & Shin 1999).
* **Flight** (6.2): between a take-off and a landing no foot is on the ground, so the
  centre of gravity (eqs. 10-11, the skeleton's segment masses) follows a parabola under
  gravity. The reference's does, but the timewarp scales its time and so its curvature;
  the root is corrected so that the reconstructed centre of gravity follows the parabola
  with g = 9.81 m/s² through its positions at the take-off and the landing (eq. 12 with the
  time scale undone), which keeps the root continuous at both ends.

docs/reconstruct.md states the choices and what is left out.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import Keytimes

__all__ = ["GRAVITY", "RootOptions", "contact_intervals", "flight_intervals", "estimate_root", "in_intervals"]

GRAVITY = 9.81  # m/s^2, along -y


@dataclass(frozen=True)
class RootOptions:
    """Options of the root trajectory.

    knot_spacing: seconds, finest knot spacing of the B-spline that carries the stance-leg
        IK change between contact frames; None (default) = the output's frame time, so that
        contact frames are met (the per-frame poses move the foot between video frames, and
        a coarser spline cannot cancel that).
    shift_spacing: seconds, finest knot spacing of the B-spline that carries the root shift;
        None = knot_spacing's. Default 0.1 s: the root moves as a body does, and the IK takes
        what the shift leaves. The shift is an average over the feet on the ground, which
        jumps where a foot lands or lifts, and it follows whatever jitter the poses have at the
        output rate (a reference's capture noise): at the output's frame time it made the root
        jump at up to 8-10 m/s between output frames (docs/reconstruct.md, "The root stage's
        shift").
    ik_iterations: Gauss-Newton iterations of the stance-leg IK per frame.
    ik_damping: damping of the IK (m^2 per rad^2): larger = smaller joint changes.
    ik_blend: seconds over which a stance leg's IK change fades to none in its swing.
    flight: apply the ballistic correction to flights between two contacts.
    ground / ground_blend: lift the root where a foot point would go below y = 0, blended over
        ground_blend seconds on each side.

    """

    knot_spacing: float | None = None
    shift_spacing: float | None = 0.1
    ik_iterations: int = 3
    ik_damping: float = 1e-4
    ik_blend: float = 0.1
    flight: bool = True
    ground: bool = True
    ground_blend: float = 0.1

    def validate(self) -> None:
        """Raise InvalidArgumentError naming the first field out of range."""
        def bad(name: str, rule: str) -> InvalidArgumentError:
            return InvalidArgumentError(f"RootOptions.{name} must be {rule}, got {getattr(self, name)!r}")

        def real(value) -> bool:  # numbers.Real takes numpy's scalars too
            return isinstance(value, numbers.Real) and math.isfinite(value)

        for name in ("knot_spacing", "shift_spacing"):
            spacing = getattr(self, name)
            if spacing is not None and not (real(spacing) and spacing > 0):
                raise bad(name, "None or > 0 seconds")
        if not (isinstance(self.ik_iterations, numbers.Integral) and 0 <= self.ik_iterations <= 1000):
            raise bad("ik_iterations", "an integer from 0 to 1000")
        for name in ("ik_damping", "ik_blend"):
            if not (real(getattr(self, name)) and getattr(self, name) >= 0):
                raise bad(name, "a finite number >= 0")
        if not (real(self.ground_blend) and self.ground_blend > 0):
            raise bad("ground_blend", "> 0 seconds")


def contact_intervals(keytimes: Keytimes, duration: float) -> dict[str, list[tuple[float, float]]]:
    """Contact intervals (video seconds) of every foot group of ``keytimes``."""
    return {name: g.contact_intervals(duration) for name, g in keytimes.groups.items() if g.is_foot}


def flight_intervals(contacts: Mapping[str, Sequence[tuple[float, float]]],
                     duration: float) -> list[tuple[float, float]]:
    """Intervals with no foot on the ground that begin and end at a contact (interior flights)."""
    # Contact starts (+1) and ends (-1) in time order, starts first at equal times.
    events = [(a, 1) for iv in contacts.values() for a, _ in iv] + [(b, -1) for iv in contacts.values()
                                                                    for _, b in iv]
    out, depth, start = [], 0, None
    for t, step in sorted(events, key=lambda e: (e[0], -e[1])):
        depth += step
        if depth == 0 and step == -1:
            start = t
        elif depth == 1 and step == 1 and start is not None:
            if t > start:
                out.append((start, t))
            start = None
    return [(a, b) for a, b in out if a > 0.0 and b < duration]


def in_intervals(times: np.ndarray, intervals: Sequence[tuple[float, float]]) -> np.ndarray:
    """Which of ``times`` lie in any of the closed intervals (1e-9 s of slack)."""
    mask = np.zeros(len(times), dtype=bool)
    for a, b in intervals:
        mask |= (times >= a - 1e-9) & (times <= b + 1e-9)
    return mask


def _smooth(times: np.ndarray, sample_mask: np.ndarray, values: np.ndarray, spacing: float) -> np.ndarray:
    """MBA fit of values (F, C) at the masked times, evaluated at every time (0 without samples)."""
    if not np.any(sample_mask):
        return np.zeros_like(values)
    spline = _core.MultilevelBSpline.fit(times[sample_mask], values[sample_mask], spacing,
                                         domain=(float(times[0]), float(times[-1])))
    return spline.evaluate(times)


def estimate_root(motion: _core.Motion, reference: _core.Motion, feet: Mapping[str, Sequence[str]],
                  contacts: Mapping[str, Sequence[tuple[float, float]]],
                  leg_joints: Mapping[str, Sequence[str]], options: RootOptions = RootOptions(),
                  planted: Mapping[tuple[str, int],
                                   tuple[int, np.ndarray]] | None = None) -> tuple[_core.Motion, dict]:
    """The motion with its root trajectory (and stance legs) made consistent with the contacts.

    Args:
        motion: the reconstructed motion (rotations x^c(t)) with the timewarped reference's
            root path, at the output rate; frame n at n * frame_time video seconds.
        reference: the timewarped reference at the same times (its feet define the contact
            points and their heights).
        feet: foot group -> its contact candidate points (e.g. ankle and toe).
        contacts: foot group -> contact intervals in video seconds.
        leg_joints: foot group -> the joints whose DOF the stance-leg IK may change.
        planted: (foot, contact interval index) -> (point, anchor (3,)) where an earlier stage
            (the whole-clip solve) planted that contact; it is held there.

    Returns:
        (motion, info): info has the flights and, per foot, the largest slide of a contact point
        during a contact and the deepest it goes below its anchor height.
    """
    options.validate()
    s = motion.skeleton
    n = motion.num_frames
    times = np.arange(n) * motion.frame_time
    kin = _core.Kinematics(s)
    spacing = motion.frame_time if options.knot_spacing is None else options.knot_spacing
    shift_spacing = spacing if options.shift_spacing is None else options.shift_spacing
    roots = motion.root_positions.copy()
    rotations = motion.rotations.copy()
    ref_pos = kin.forward(reference.root_positions, reference.rotations)
    point_idx = {f: [s.point_index(p) for p in pts] for f, pts in feet.items()}
    masks = {f: in_intervals(times, contacts.get(f, [])) for f in feet}
    contact_point = _contact_points(times, ref_pos, point_idx, contacts, planted)
    pos = kin.forward(roots, rotations)
    anchors = _anchors(times, pos, ref_pos, contact_point, contacts, planted)
    roots = roots + _root_shift(times, pos, contact_point, anchors, masks, shift_spacing)
    shifted = _core.Motion(s, motion.frame_time, roots, rotations)
    rotations = _stance_legs(shifted, rotations, times, contact_point, anchors, masks, leg_joints, options,
                             spacing)
    flights = flight_intervals(contacts, float(times[-1])) if options.flight else []
    if flights:
        with_legs = _core.Motion(s, motion.frame_time, roots, rotations)
        roots = _ballistic_flights(with_legs, times, flights)
    if options.ground and feet:
        roots = _above_ground(kin, times, roots, rotations, point_idx, contacts, options.ground_blend)
    out = _core.Motion(s, motion.frame_time, roots, rotations)
    report = _contact_report(times, kin.forward(roots, rotations), contact_point, anchors, contacts)
    return out, {"flights": flights, "feet": report}


def _contact_points(times, ref_pos, point_idx, contacts, planted) -> dict[str, np.ndarray]:
    """Per foot and output frame, the skeleton point that is its contact point: in each contact
    the foot point lowest on average in the reference during it (one point per contact, so
    that "stays put" is one point), or the point an earlier stage planted."""
    n = len(times)
    contact_point = {f: np.full(n, idx[0]) for f, idx in point_idx.items()}
    for f, idx in point_idx.items():
        for i, (a, b) in enumerate(contacts.get(f, [])):
            frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
            if len(frames):
                heights = ref_pos[np.ix_(frames, idx)][:, :, 1].mean(axis=0)
                contact_point[f][frames] = idx[int(np.argmin(heights))]
                if planted and (f, i) in planted:
                    contact_point[f][frames] = planted[(f, i)][0]
    return contact_point


def _anchors(times, pos, ref_pos, contact_point, contacts, planted) -> dict[str, np.ndarray]:
    """Stage 1, per foot (n, 3), NaN outside contacts: where each contact's point should stay,
    its mean horizontal position in the motion so far at the reference's height for it (or
    where an earlier stage planted it)."""
    anchors: dict[str, np.ndarray] = {}
    for f in contact_point:
        target = np.full((len(times), 3), np.nan)
        for i, (a, b) in enumerate(contacts.get(f, [])):
            frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
            if len(frames) == 0:
                continue
            if planted and (f, i) in planted:
                target[frames] = planted[(f, i)][1]
                continue
            p = pos[frames, contact_point[f][frames]]
            q = ref_pos[frames, contact_point[f][frames]]
            target[frames] = [p[:, 0].mean(), q[:, 1].mean(), p[:, 2].mean()]
        anchors[f] = target
    return anchors


def _root_shift(times, pos, contact_point, anchors, masks, spacing) -> np.ndarray:
    """Stage 2, (n, 3): the root shift that puts the contact points on their anchors, averaged
    over the feet on the ground, smoothed over time (samples at contact frames only)."""
    n = len(times)
    shift = np.zeros((n, 3))
    count = np.zeros(n)
    for f in anchors:
        frames = np.nonzero(masks[f] & np.all(np.isfinite(anchors[f]), axis=1))[0]
        shift[frames] += anchors[f][frames] - pos[frames, contact_point[f][frames]]
        count[frames] += 1
    constrained = count > 0
    shift[constrained] /= count[constrained, None]
    return _smooth(times, constrained, shift, spacing)


def _stance_legs(shifted: _core.Motion, rotations: np.ndarray, times, contact_point, anchors, masks,
                 leg_joints, options: RootOptions, spacing) -> np.ndarray:
    """Stage 3, the rotations (``rotations``, those of ``shifted``, when nothing changes): a
    stance-leg IK for what the shared shift leaves (C++ point_targets.h), smoothed as a DOF
    change, each leg with samples at its own contact frames."""
    s = shifted.skeleton
    n = len(times)
    dm = s.dof_map
    offsets, counts = dm.joint_offsets, dm.joint_dofs
    total_change = np.zeros((n, dm.num_dofs))
    for f, joints in leg_joints.items():
        cols = [int(offsets[s.joint_index(j)]) + k for j in joints
                for k in range(int(counts[s.joint_index(j)]))]
        frames = np.nonzero(masks[f] & np.all(np.isfinite(anchors[f]), axis=1))[0]
        if not cols or len(frames) == 0 or options.ik_iterations == 0:
            continue
        change = np.zeros((n, len(cols)))
        change[frames] = _core.solve_point_targets(shifted, frames, contact_point[f][frames],
                                                   anchors[f][frames], np.array(cols), options.ik_iterations,
                                                   options.ik_damping)
        # Samples: the IK change at the contact frames, and no change at swing frames more
        # than ik_blend from a contact; in between the spline blends.
        mask = np.zeros(n, dtype=bool)
        mask[frames] = True
        # Distance to the nearest contact frame (frames are sorted): O(n log m), no n x m array.
        contact_times = times[frames]
        k = np.clip(np.searchsorted(contact_times, times), 1,
                    len(contact_times) - 1) if len(frames) > 1 else 0
        nearest = np.minimum(np.abs(times - contact_times[k]),
                             np.abs(times - contact_times[np.maximum(k - 1, 0)]))
        mask |= ~(nearest <= options.ik_blend)
        total_change[:, cols] += _smooth(times, mask, change, spacing)
    if np.any(total_change != 0.0):
        return _core.add_dof_displacement(shifted, total_change).rotations
    return rotations


def _ballistic_flights(motion: _core.Motion, times, flights) -> np.ndarray:
    """Stage 4, the root positions (``motion``'s, corrected): in each flight the centre of gravity
    on a parabola through its take-off and landing positions."""
    roots = motion.root_positions.copy()
    cog = _core.centre_of_mass_motion(motion)
    for a, b in flights:
        frames = np.nonzero((times > a) & (times < b))[0]
        if len(frames) == 0:
            continue
        ia, ib = int(frames[0]) - 1, int(frames[-1]) + 1
        ta, tb = times[ia], times[ib]
        u = (times[frames] - ta) / (tb - ta)
        line = cog[ia] + np.outer(u, cog[ib] - cog[ia])
        # y(t) = linear + g/2 (t - ta)(tb - t): the parabola with -g through both ends.
        line[:, 1] += 0.5 * GRAVITY * (times[frames] - ta) * (tb - times[frames])
        roots[frames] += line - cog[frames]
    return roots


def _above_ground(kin, times, roots, rotations, point_idx, contacts, blend: float) -> np.ndarray:
    """Stage 5, the root positions: a foot point (or its toe's End Site) below the ground
    (y = 0) lifts the root by the depth, spread over ``blend`` seconds on each side by a tent
    so that the root stays continuous. This also lifts contact frames where the pose puts
    another point of the stance foot (e.g. the heel) below the ground, and with them that
    contact's anchor."""
    s = kin.skeleton
    foot_joints = {i for idx in point_idx.values() for i in idx}
    ends = {s.num_joints + e for e, parent in enumerate(s.end_site_parents) if int(parent) in foot_joints}
    every_foot = sorted(foot_joints | ends)
    depth = np.maximum(0.0, -kin.forward(roots, rotations)[:, every_foot, 1].min(axis=1))
    # While some foot is on the ground (overlapping contacts of any feet, merged), the lift
    # is that stretch's deepest: raising the root for one foot must not bounce the other,
    # planted one.
    spans = sorted((a, b) for f in point_idx for a, b in contacts.get(f, []))
    merged: list[list[float]] = []
    for a, b in spans:
        if merged and a <= merged[-1][1] + 1e-9:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    for a, b in merged:
        frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
        if len(frames) and np.any(depth[frames] > 0.0):
            depth[frames] = depth[frames].max()
    roots = roots.copy()
    if np.any(depth > 0.0):
        lift = np.zeros(len(times))
        below = np.nonzero(depth > 0.0)[0]
        for start in range(0, len(below), 256):  # (256 tents at a time: bounded memory)
            i = below[start:start + 256]
            tents = depth[i, None] * np.maximum(0.0, 1.0 - np.abs(times[None, :] - times[i, None]) / blend)
            lift = np.maximum(lift, tents.max(axis=0))
        roots[:, 1] += lift
    return roots


def _contact_report(times, final, contact_point, anchors, contacts) -> dict[str, dict[str, float]]:
    """Per foot, the largest slide of a contact point during a contact and the deepest it goes
    below its anchor height."""
    out = {}
    for f in contact_point:
        slides, depth = [], 0.0
        for a, b in contacts.get(f, []):
            frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
            if len(frames) == 0:
                continue
            p = final[frames, contact_point[f][frames]]
            slides.append(float(np.linalg.norm(p[:, [0, 2]].max(0) - p[:, [0, 2]].min(0))))
            depth = max(depth, float(np.max(anchors[f][frames, 1] - p[:, 1])))
        out[f] = {"max_slide_m": max(slides) if slides else 0.0, "max_below_m": depth}
    return out
