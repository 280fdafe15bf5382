"""Keytime timewarping (paper section 4, eq. 1, Figs. 2-3).

The reference clip ``[0, T_r]`` is put on the video's timeline ``[0, T_v]``: first scaled to
the video's duration (Fig. 3b), then, for every keytime group, bent piecewise linearly so
that the group's reference keytimes land exactly on the video's (eq. 1, Figs. 3c-d). Both
steps together are one piecewise-linear map per group through ``(0, 0)``, the keytime
pairs ``(t_k, t̄_k)`` and ``(T_r, T_v)`` (``ends="scale"``). By default (``ends="pace"``,
our change) the stretches before the first keytime and after the last run at the pace of the
marked part next to them instead: a reference range and a video cut whose ends are not the same moment
of the motion (the rule, not the exception) would otherwise play the reference's ends up to
several times too fast or too slow. A group's map drives the joints it lists; joints of
no group (and the root position, unless the root joint is in a group) follow the map
through the keytimes of all groups together. The warped reference at video time ``t'``
takes each joint from the reference at the inverse of its map (rotations by short-arc
slerp, the root position linearly): :meth:`Timewarp.apply`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import Keytimes, check_keytime_pair, paired_groups

__all__ = ["Timewarp", "build_timewarp"]

# Keytimes of different groups closer than this (s) in the reference count as one
# moment in the all-groups map (a few frames at 120 Hz).
_SAME_MOMENT = 0.05


@dataclass(frozen=True)
class Timewarp:
    """Piecewise-linear maps from reference time to video time, one per group plus the all-groups map.

    ``knots[name] = (reference_knots, video_knots)``: video knots strictly increasing over
    ``[0, video_duration]``, reference knots inside ``[0, reference_duration]``, increasing
    except where the map holds a pose (an end the reference has no more for; a warp refined
    by motionrecon.retime anywhere); with ``ends="scale"`` from ``(0, 0)`` to
    ``(reference_duration, video_duration)``, strictly increasing; ``None`` names the all-groups map
    (absent when every joint follows a group and the groups' keytimes admit none).
    ``joint_map[j]`` is the name of the map joint ``j`` follows (``None``: the all-groups map).
    """

    reference_duration: float
    video_duration: float
    knots: dict
    joint_map: tuple

    def to_video(self, reference_times: np.ndarray, group: str | None = None) -> np.ndarray:
        """Video times of reference times under a group's map (eq. 1). Where the map holds a
        pose, its reference time gives the end of the hold; reference times the map leaves out
        (before its first knot, after its last) give the video's start or end."""
        r, v = self.knots[group]
        return np.interp(np.asarray(reference_times, dtype=float), r, v)

    def to_reference(self, video_times: np.ndarray, group: str | None = None) -> np.ndarray:
        """Reference times that a group's map sends to ``video_times`` (its inverse)."""
        r, v = self.knots[group]
        t = np.asarray(video_times, dtype=float)
        if t.size and (not np.all(np.isfinite(t)) or t.min() < -1e-9 or t.max() > self.video_duration + 1e-9):
            raise InvalidArgumentError(
                f"video times must lie in [0, {self.video_duration:.6g}] s (the video's span); "
                f"got [{t.min():.6g}, {t.max():.6g}]")
        return np.clip(np.interp(t, v, r), 0.0, self.reference_duration)

    def held(self) -> tuple[float, float]:
        """Video seconds at the start and at the end where the map of some joint holds the
        reference's first or last pose: the reference (its range) has no motion there at the
        pace its keytimes set (``ends="pace"``), or a refinement's shifts ran past its ends
        (motionrecon.retime). The longest over the maps the joints follow; 0 where none holds."""
        start = end = 0.0
        for name in set(self.joint_map):
            r, v = (np.asarray(x, dtype=float) for x in self.knots[name])
            first = r <= 1e-9  # (keytimes may pass a clip's ends by validate's 1e-9 s)
            if first[0]:
                k = len(r) if first.all() else int(np.argmin(first))  # knots at the first pose
                start = max(start, float(v[k - 1] - v[0]))
            last = r >= self.reference_duration - 1e-9
            if last[-1]:
                k = len(r) if last.all() else int(np.argmin(last[::-1]))
                end = max(end, float(v[-1] - v[len(r) - k]))
        return start, end

    def joint_times(self, video_times: np.ndarray) -> np.ndarray:
        """(N, J) reference time of every joint at every video time."""
        t = np.asarray(video_times, dtype=float).reshape(-1)
        by_map = {name: self.to_reference(t, name) for name in set(self.joint_map)}
        return np.stack([by_map[name] for name in self.joint_map], axis=1)

    def apply(self, reference: _core.Motion, video_times: np.ndarray, frame_time: float) -> _core.Motion:
        """The warped reference at ``video_times`` (s) as a Motion with ``frame_time``."""
        if reference.num_joints != len(self.joint_map):
            raise InvalidArgumentError(
                f"the reference has {reference.num_joints} joints but the timewarp was built for "
                f"{len(self.joint_map)}")
        if abs(reference.duration - self.reference_duration) > 1e-6:
            raise InvalidArgumentError(
                f"the reference lasts {reference.duration:.6g} s but the timewarp was built for "
                f"{self.reference_duration:.6g} s")
        return reference.sample_per_joint(self.joint_times(video_times), frame_time)


def _end_knots(ref: Sequence[float], vid: Sequence[float], tr: float, tv: float,
               pace: tuple[float, float] | None) -> tuple[list, list, list, list]:
    """(reference, video) knots before the first keytime and after the last. ``pace`` None:
    the clips' ends (Fig. 3b). Else from the first (last) keytime at ``pace[0]`` (``pace[1]``)
    reference seconds per video second, as far as the reference goes; where it ends first,
    its end pose is held."""
    if pace is None or not len(ref):
        return [0.0], [0.0], [tr], [tv]
    head, tail = pace
    # (Keytimes may pass the clips' ends by validate's rounding allowance.)
    first, last = max(float(ref[0]), 0.0), min(float(ref[-1]), tr)
    if first >= head * vid[0]:
        head_r, head_v = [first - head * vid[0]], [0.0]
    else:  # the reference starts later than the video: its first pose until then
        head_r, head_v = [0.0, 0.0], [0.0, vid[0] - first / head]
    if tr - last >= tail * (tv - vid[-1]):
        tail_r, tail_v = [last + tail * (tv - vid[-1])], [tv]
    else:  # the reference ends sooner than the video: its last pose from then
        tail_r, tail_v = [tr, tr], [vid[-1] + (tr - last) / tail, tv]
    return head_r, head_v, tail_r, tail_v


#: The ends' pace is the marked part's over this many intervals between the keytimes (of all
#: groups) next to each end (or all of them, if fewer), held within END_PACE_RANGE times the
#: pace of all the marked part (two keytimes a frame apart on one side would otherwise set it).
END_PACE_INTERVALS = 2
END_PACE_RANGE = 2.0


def end_paces(merged_r: Sequence[float], merged_v: Sequence[float]) -> tuple[float, float] | None:
    """(head, tail) pace, reference seconds per video second, of the END_PACE_INTERVALS
    intervals between the sorted keytime moments ``merged_r`` / ``merged_v`` next to each end
    (within END_PACE_RANGE of the whole marked part's); None with fewer than two distinct
    moments."""
    n = len(merged_r)
    if n < 2 or not (merged_r[-1] - merged_r[0] > 1e-6 and merged_v[-1] - merged_v[0] > 1e-6):
        return None
    whole = (merged_r[-1] - merged_r[0]) / (merged_v[-1] - merged_v[0])
    a = min(END_PACE_INTERVALS, n - 1)

    def pace(dr: float, dv: float) -> float:
        # Moments on one video frame, or in another order than the reference's (the maps
        # then fail by themselves, naming the keytimes): the whole part's pace.
        p = dr / dv if dv > 1e-9 and dr > 0.0 else whole
        return min(max(p, whole / END_PACE_RANGE), whole * END_PACE_RANGE)

    return (pace(merged_r[a] - merged_r[0], merged_v[a] - merged_v[0]),
            pace(merged_r[-1] - merged_r[-1 - a], merged_v[-1] - merged_v[-1 - a]))


def _group_knots(name: str, ref: Sequence[float], vid: Sequence[float], tr: float, tv: float,
                 where: str, pace: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    # Knots: the ends (_end_knots) and the keytime pairs. A keytime at an end on both sides
    # coincides with that end's knot and is kept once; a held end keeps the reference time.
    head_r, head_v, tail_r, tail_v = _end_knots(ref, vid, tr, tv, pace)
    r = head_r + list(ref) + tail_r
    v = head_v + list(vid) + tail_v
    held = {1} if len(head_r) == 2 else set()
    if len(tail_r) == 2:
        held.add(len(r) - 1)
    keep_r, keep_v = [r[0]], [v[0]]
    for k in range(1, len(r)):
        dr, dv = r[k] - keep_r[-1], v[k] - keep_v[-1]
        if abs(dr) <= 1e-9 and abs(dv) <= 1e-9:
            continue
        if not ((dr > 1e-9 or (k in held and dr >= -1e-9)) and dv > 1e-9):
            ends = " (the clips' start and end count as keytimes)" if pace is None else ""
            raise InvalidArgumentError(
                f"{where}: the keytimes of {name} cannot be mapped: reference {r[k]:.6g} s -> video "
                f"{v[k]:.6g} s does not come after reference {keep_r[-1]:.6g} s -> video {keep_v[-1]:.6g} s"
                f"{ends}; a timewarp keeps the order of time on both sides, so fix the keytimes that are "
                "out of order")
        keep_r.append(r[k]), keep_v.append(v[k])
    return np.array(keep_r), np.array(keep_v)


#: Before the first and after the last keytime, the rest of each clip: a stretch whose speed
#: (the rest of the reference over the rest of the video) differs from the marked part's by
#: more than this factor, and that lasts COVERAGE_MIN_S or more on one side, is not the same
#: motion (keytimes for a part of the features only): an error, whichever ends the warp uses.
COVERAGE_SPEED_FACTOR = 4.0
COVERAGE_MIN_S = 0.5


def coverage_problem(ref: Sequence[float], vid: Sequence[float], tr: float, tv: float) -> str | None:
    """Why keytimes at reference times ``ref`` and video times ``vid`` (sorted) do not cover
    a reference of ``tr`` s and a video of ``tv`` s (COVERAGE_SPEED_FACTOR), or None."""
    if len(ref) < 2 or not (ref[-1] - ref[0] > 1e-6 and vid[-1] - vid[0] > 1e-6):
        return None
    speed = (ref[-1] - ref[0]) / (vid[-1] - vid[0])  # reference seconds per video second, marked part
    for what, dr, dv in (("before the first keytime", ref[0], vid[0]),
                         ("after the last keytime", tr - ref[-1],
                                                                          tv - vid[-1])):
        if max(dr, dv) < COVERAGE_MIN_S:
            continue
        ratio = (dr / dv) / speed if dv > 1e-9 else math.inf
        if not (1.0 / COVERAGE_SPEED_FACTOR <= ratio <= COVERAGE_SPEED_FACTOR):
            return ("the keytimes cover only part of the clips: the video's keytimes span "
                    f"{vid[0]:.3f}-{vid[-1]:.3f} s of its 0-{tv:.3f} s, the reference's "
                    f"{ref[0]:.3f}-{ref[-1]:.3f} s of its 0-{tr:.3f} s; {what} the video runs {dv:.3f} s and "
                    f"the reference {dr:.3f} s, not the same motion")
    return None


def _check_coverage(ref: Sequence[float], vid: Sequence[float], tr: float, tv: float, where: str) -> None:
    problem = coverage_problem(ref, vid, tr, tv)
    if problem:
        raise InvalidArgumentError(
            f"{where}: {problem}. Mark the video's events over all of it, or cut the features (motionrecon "
            "import --start/--end) or the reference (--reference-range) to the marked part")


def build_timewarp(reference_keytimes: Keytimes, video_keytimes: Keytimes, reference_duration: float,
                   video_duration: float, skeleton: _core.Skeleton, check_coverage: bool = True,
                   ends: str = "pace") -> Timewarp:
    """The timewarp of eq. 1 from the keytimes of both sides.

    Args:
        reference_keytimes: keytimes of the reference (seconds into the reference clip or range).
        video_keytimes: the same groups and events in the video (seconds into the video).
        reference_duration: the reference's span, s (its last frame's time).
        video_duration: the video's span, s (``(frames - 1) / fps``).
        skeleton: the reference's skeleton (joint names for the groups).
        check_coverage: refuse keytimes that mark only part of the clips (COVERAGE_SPEED_FACTOR);
            off for keytimes an alignment carried over, whose ends are the alignment's own.
        ends: before the first keytime and after the last (of all groups), "pace": the
            reference runs at the marked part's pace next to that end (reference seconds per
            video second over the END_PACE_INTERVALS intervals between keytimes there),
            holding its first or last pose where it has no more;
            "scale": the paper's Fig. 3b, both clips' starts and ends map onto each other, so
            an end runs as fast or as slow as the two clips' remaining spans make it.

    Raises:
        InvalidArgumentError: groups or events that do not pair up, unknown joints, keytimes
            outside either clip, or keytimes whose order differs between the two sides.
    """
    if ends not in ("pace", "scale"):
        raise InvalidArgumentError(f"build_timewarp: ends must be 'pace' or 'scale', got {ends!r}")
    if not (reference_duration > 0.0 and np.isfinite(reference_duration)):
        raise InvalidArgumentError(f"the reference must last > 0 s, got {reference_duration}")
    if not (video_duration > 0.0 and np.isfinite(video_duration)):
        raise InvalidArgumentError(f"the video must last > 0 s (at least two frames), got {video_duration}")
    reference_keytimes, video_keytimes = paired_groups(reference_keytimes, video_keytimes)
    check_keytime_pair(reference_keytimes, video_keytimes)  # (its own pairing then keeps both as they are)
    reference_keytimes.validate(skeleton, reference_duration)
    video_keytimes.validate(skeleton, video_duration)
    where = (f"{reference_keytimes.source or 'reference keytimes'} / "
             f"{video_keytimes.source or 'video keytimes'}")
    knots: dict = {}
    owner = {j: name for name, g in reference_keytimes.groups.items() for j in g.joints}
    joint_map = tuple(owner.get(j) for j in skeleton.joint_names)
    # The all-groups map: every keytime pair, by reference time; keytimes of different
    # groups within _SAME_MOMENT s of each other in the reference (e.g. both feet leaving
    # the ground in a jump, a frame or two apart) merge into one knot at their means.
    pairs = sorted((t, video_keytimes.groups[name].times[k])
                   for name, g in reference_keytimes.groups.items() for k, t in enumerate(g.times))
    clusters: list[list[tuple[float, float]]] = []
    for pr in pairs:
        if clusters and pr[0] - clusters[-1][0][0] <= _SAME_MOMENT:
            clusters[-1].append(pr)
        else:
            clusters.append([pr])
    merged_r = [float(np.mean([p[0] for p in c])) for c in clusters]
    merged_v = [float(np.mean([p[1] for p in c])) for c in clusters]
    if check_coverage:
        _check_coverage(merged_r, merged_v, reference_duration, video_duration, where)
    # The marked part's pace next to each end (reference seconds per video second), from the
    # keytimes of all groups together (a group's own two keytimes may be a fraction of a second
    # apart), the same for every map.
    pace = end_paces(merged_r, merged_v) if ends == "pace" else None
    for name, g in reference_keytimes.groups.items():
        knots[name] = _group_knots(f"group {name!r}", g.times, video_keytimes.groups[name].times,
                                   reference_duration, video_duration, where, pace)
    try:
        knots[None] = _group_knots("all groups together (the map of joints in no group)", merged_r, merged_v,
                                   reference_duration, video_duration, where, pace)
    except InvalidArgumentError:
        if None in joint_map:
            raise
        # Every joint follows its own group: the all-groups map is not needed.
    if pace is not None and None in knots:
        # A group without keytimes (a window of keytimes can leave one empty) follows the
        # all-groups map, so that its ends keep the others' pace.
        for name, g in reference_keytimes.groups.items():
            if not g.times:
                knots[name] = knots[None]
    return Timewarp(float(reference_duration), float(video_duration), knots, joint_map)
