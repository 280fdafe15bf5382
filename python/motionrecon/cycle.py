"""A clip's repeating part, and the clip made longer by repeating it.

A walk, a run or a series of hops repeats: a gait cycle later the body is in the same pose,
moving the same way, only further along and perhaps turned. A video of such a motion can be
longer than the clip, or show a stretch the clip has only once where the alignment needs it
twice (a library clip with the video's own take left out). :func:`find_cycle` finds the
clip's best cycle; :func:`loop_motion` and :func:`loop_keytimes` insert copies of it, so that
the alignment (:func:`motionrecon.align.align_reference`) can match any number of its periods.

**The cycle** (:func:`find_cycle`). Each instant t of the clip (sampled at ``CYCLE_RATE``) is
described by every point's position at t and at t + ``CYCLE_LAG``, relative to the root's
ground position at t and turned by the root's heading at t (the body's pose and how it moves,
wherever it is and whichever way it faces). The cycle is the pair of instants a < b, a
period of ``CYCLE_PERIODS`` apart, whose descriptions differ least (root mean square over the
points); it counts only below ``CYCLE_MAX_DISTANCE``, and only where the body moves in between
(the description travels ``CYCLE_MIN_MOTION`` at least from a to b: a clip's still start and
end repeat too). Refined to the clip's frames around the sampled best. Where the clip has no
whole cycle, a **half cycle** may do: one step against the mirror image of the one before it
(left and right exchanged, ``HALF_CYCLE_PERIODS`` apart, below ``HALF_CYCLE_MAX_DISTANCE``:
a person's two sides differ), whose copies alternate the mirror image and the clip itself.

**The longer clip** (:func:`loop_motion`). Frames 0..b, then k copies of frames a+1..b (of a
half cycle's: the mirror image and the clip in turn), then frames b+1..: each copy is turned
about the vertical and moved on the ground so that its frame a's root lies where the piece
before it ends (frame b's, as placed), and the frames after the copies go on from the last
one, so the clip walks on where it ended. What does not repeat exactly (the piece's last pose
against the copy's frame a: the joints' rotations, the root's height, tilt and the rest of its
turn) is carried into each copy at its start and faded out linearly over ``CYCLE_BLEND``
seconds, so the seam is continuous.

**The keytimes** (:func:`loop_keytimes`): each copy repeats one period of each group's events,
the events after it move by the k periods. A group's period is (a, b] shifted, by up to half a
period, to where its ends lie farthest from the group's events: steps are not exactly periodic,
and an event just before a whose next one falls just after b would be in no copy.

A mirrored copy's groups take their partners' events (left_foot <-> right_foot).

**Hand-marked keytimes** (:func:`loop_to_events`): where the video's keytimes have more events
than the clip's, the fewest copies with which a part of the looped clip has the video's events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import FOOT_EVENTS, KeytimeGroup, Keytimes

__all__ = ["Cycle", "find_cycle", "loop_keytimes", "loop_motion", "loop_to_events", "looped_time"]

#: Rate (Hz) the clip is described at to search for its cycle.
CYCLE_RATE = 30.0
#: Seconds between the two poses that describe an instant (the motion, not only the pose).
CYCLE_LAG = 1.0 / 30.0
#: Shortest and longest period searched for (s): a run's stride to a slow walk's, a hop's.
CYCLE_PERIODS = (0.5, 3.0)
#: ... and for a half cycle, one step whose mirror image is the next (s).
HALF_CYCLE_PERIODS = (0.3, 1.5)
#: A half cycle counts below this (m): a person's two sides, and their two steps, differ more
#: than one step from the same step a cycle later (the shipped walk's best half cycles 4.0-4.3
#: cm, its best whole one 1.7 cm).
HALF_CYCLE_MAX_DISTANCE = 0.06
#: A rig is mirrored on its own skeleton only where every bone's mirror partner is within this
#: of it (m; the shipped CMU clips: 1.7-2.6 cm at most).
MIRROR_ASYMMETRY = 0.05
#: A cycle counts when its two ends' descriptions differ by less than this (m, RMS over the
#: points). The shipped walk's best differs by 1.8 cm.
CYCLE_MAX_DISTANCE = 0.04
#: ... and the body moves in between: the description's path from one end to the other (m, the
#: RMS distances from sample to sample summed; the shipped walk's cycle 0.75, a still 0.5 s 0.03-0.05).
CYCLE_MIN_MOTION = 0.3
#: Seconds over which a copy's seam mismatch fades out.
CYCLE_BLEND = 0.25


@dataclass(frozen=True)
class Cycle:
    """A clip's repeating part: frames ``start`` < ``end`` (the pose and motion at ``end``
    about those at ``start``, ``distance`` m apart, RMS over the points). ``mirrored``: a half
    cycle, the pose and motion at ``end`` about the mirror image of those at ``start`` (one
    step, whose mirror image with left and right exchanged is the next): its copies alternate
    mirrored and not, so they come in pairs."""

    start: int
    end: int
    distance: float
    frame_time: float
    mirrored: bool = False

    @property
    def period(self) -> float:
        """Seconds from one repeat to the next."""
        return (self.end - self.start) * self.frame_time


def _heading_axis(motion: _core.Motion) -> list[float]:
    """Whichever of the root's local z and x axes lies nearer the ground plane over the clip (a
    rig's root may point either up): the axis whose yaw is the body's heading."""
    q = np.ascontiguousarray(motion.rotations[:, 0], dtype=float)
    flat = []
    for axis in ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]):
        d = _core.quat_rotate(q, np.ascontiguousarray(np.broadcast_to(axis, q.shape[:-1] + (3,))))
        flat.append(float(np.mean(np.hypot(d[..., 0], d[..., 2]))))
    return [0.0, 0.0, 1.0] if flat[0] >= flat[1] else [1.0, 0.0, 0.0]


def _headings(root_rotations: np.ndarray, axis: list[float]) -> np.ndarray:
    """(N,) the root's heading about the vertical (radians): the yaw of its local ``axis``."""
    q = np.ascontiguousarray(root_rotations, dtype=float)
    d = _core.quat_rotate(q, np.ascontiguousarray(np.broadcast_to(axis, q.shape[:-1] + (3,))))
    return np.arctan2(d[..., 0], d[..., 2])


def _yaw(angles: np.ndarray) -> np.ndarray:
    """(N, 4) rotations about the vertical (y) by ``angles``."""
    angles = np.asarray(angles, dtype=float)
    zero = np.zeros_like(angles)
    return np.stack([np.cos(angles / 2), zero, np.sin(angles / 2), zero], axis=-1)


def _descriptions(motion: _core.Motion, times: np.ndarray) -> np.ndarray:
    """(N, 2P, 3) every point at t and at t + CYCLE_LAG, about the root's ground position and
    heading at t."""
    kin = _core.Kinematics(motion.skeleton)
    roots, rots = motion.sample(times)
    later_roots, later_rots = motion.sample(np.minimum(times + CYCLE_LAG, motion.duration))
    points = np.concatenate([kin.forward(roots, rots), kin.forward(later_roots, later_rots)], axis=1)
    ground = roots * np.array([1.0, 0.0, 1.0])
    unturn = np.repeat(_yaw(-_headings(rots[:, 0], _heading_axis(motion)))[:, None], points.shape[1], axis=1)
    return _core.quat_rotate(unturn, points - ground[:, None])


def _mirrored(motion: _core.Motion) -> _core.Motion | None:
    """The clip's mirror image (motionrecon.mirror) on the clip's own skeleton, or None where the
    rig has no mirror image (a side without the other, no sides named) or is not nearly
    symmetric (a bone's mirror partner more than MIRROR_ASYMMETRY away: its mirrored poses would
    not be the mirror image on this skeleton)."""
    from .mirror import _POINT, _QUAT, _maps, mirror_skeleton

    try:
        joints, _ = _maps(motion.skeleton)
    except InvalidArgumentError:
        return None
    if joints == list(range(motion.num_joints)):  # (no side names: a reflection, not a mirror image)
        return None
    mirrored = mirror_skeleton(motion.skeleton)
    for own, theirs in ((motion.skeleton.offsets, mirrored.offsets),
                        (motion.skeleton.end_site_offsets, mirrored.end_site_offsets)):
        own, theirs = np.asarray(own).reshape(-1, 3), np.asarray(theirs).reshape(-1, 3)
        if len(own) and np.max(np.linalg.norm(theirs - own, axis=1)) > MIRROR_ASYMMETRY:
            return None
    return _core.Motion(motion.skeleton, motion.frame_time, motion.root_positions * _POINT,
                        motion.rotations[:, joints] * _QUAT)


def _distance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.sum((x - y) ** 2, axis=-1), axis=-1))


def _search(d: np.ndarray, d_start: np.ndarray, times: np.ndarray, periods: tuple[float, float],
            allowed: np.ndarray, blocked: np.ndarray, travel: np.ndarray) -> tuple[float, int, int]:
    """(distance, a, b) of the sampled pair a < b ``periods`` apart whose descriptions d[b] and
    d_start[a] differ least, the body travelling CYCLE_MIN_MOTION between, outside exclusions."""
    step = times[1] - times[0]
    n = len(times)
    near = int(math.ceil(periods[0] / step - 1e-9))
    far = min(int(math.floor(periods[1] / step + 1e-9)), n - 1)
    best = (math.inf, -1, -1)
    for lag in range(near, far + 1):
        a = np.arange(n - lag)
        b = a + lag
        ok = (allowed[a] & allowed[b] & (blocked[a] == blocked[b])
              & (travel[b] - travel[a] >= CYCLE_MIN_MOTION))
        if not np.any(ok):
            continue
        a, b = a[ok], b[ok]
        dist = _distance(d[b], d_start[a])
        k = int(np.argmin(dist))
        if dist[k] < best[0]:
            best = (float(dist[k]), int(a[k]), int(b[k]))
    return best


def find_cycle(motion: _core.Motion, exclude: tuple[float, float] | None = None,
               half: bool = True) -> Cycle | None:
    """The clip's best cycle (module doc), or None where it has none. ``exclude``: a span
    (s) the cycle's frames must stay out of (leave-one-out). Where the clip has no whole cycle
    (outside ``exclude``) and ``half``, its best mirrored half cycle (one step against the
    mirror image of the one before: ``Cycle.mirrored``) where the rig has a mirror image."""
    step = 1.0 / CYCLE_RATE
    times = np.arange(0.0, motion.duration - CYCLE_LAG + 1e-9, step)
    if len(times) < 2 or motion.duration < HALF_CYCLE_PERIODS[0]:
        return None
    d = _descriptions(motion, times)
    n = len(times)
    allowed = np.ones(n, dtype=bool)
    if exclude is not None:
        allowed = (times + CYCLE_LAG < exclude[0]) | (times > exclude[1])
    blocked = np.cumsum(~allowed)  # (a and b on the same side of every excluded span)
    # How far the description travels from each sample to the next, summed: a still stretch
    # repeats too, but hardly travels.
    travel = np.concatenate([[0.0], np.cumsum(_distance(d[1:], d[:-1]))])
    found = _refine(motion, motion, _search(d, d, times, CYCLE_PERIODS, allowed, blocked, travel), times,
                    CYCLE_PERIODS, exclude, False)
    if found is not None or not half:
        return found
    mirror = _mirrored(motion)
    if mirror is None:
        return None
    dm = _descriptions(mirror, times)
    return _refine(motion, mirror, _search(d, dm, times, HALF_CYCLE_PERIODS, allowed, blocked, travel), times,
                   HALF_CYCLE_PERIODS, exclude, True)


def _refine(motion: _core.Motion, start_source: _core.Motion, best: tuple[float, int, int],
            times: np.ndarray, periods: tuple[float, float], exclude: tuple[float, float] | None,
            mirrored: bool) -> Cycle | None:
    """The sampled best refined to the clip's own frames within a sample, keeping the period
    within ``periods`` and the whole cycle out of the excluded span (None where it fails)."""
    limit = HALF_CYCLE_MAX_DISTANCE if mirrored else CYCLE_MAX_DISTANCE
    if not best[0] < limit:
        return None
    lo, hi = periods
    step = times[1] - times[0]
    fa, fb = (int(round(times[i] * motion.fps)) for i in best[1:])
    r = max(1, int(round(step * motion.fps)))
    last = int(math.floor((motion.duration - CYCLE_LAG) * motion.fps + 1e-9))
    cand_a = np.arange(max(0, fa - r), min(last, fa + r) + 1)
    cand_b = np.arange(max(0, fb - r), min(last, fb + r) + 1)
    if not (len(cand_a) and len(cand_b)):
        return None
    da = _descriptions(start_source, cand_a * motion.frame_time)
    db = _descriptions(motion, cand_b * motion.frame_time)
    dist = _distance(db[None, :], da[:, None])  # (A, B)
    span_a, span_b = np.meshgrid(cand_a * motion.frame_time, cand_b * motion.frame_time, indexing="ij")
    period = span_b - span_a
    ok = (period >= lo - 1e-9) & (period <= hi + 1e-9)
    if exclude is not None:
        ok &= (span_b + CYCLE_LAG < exclude[0]) | (span_a > exclude[1])
    if not np.any(ok):
        return None
    dist = np.where(ok, dist, np.inf)
    i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
    if not dist[i, j] < limit:
        return None
    return Cycle(int(cand_a[i]), int(cand_b[j]), float(dist[i, j]), motion.frame_time, mirrored)


def looped_time(t: np.ndarray | float, cycle: Cycle, copies: int) -> np.ndarray | float:
    """Where time ``t`` of the clip lies in the clip looped ``copies`` times (its first
    occurrence: times after the cycle's end move by the copies' periods)."""
    if copies < 0:
        raise InvalidArgumentError(f"looped_time: copies must be >= 0, got {copies}")
    end = cycle.end * cycle.frame_time
    return np.where(np.asarray(t) > end + 1e-9, np.asarray(t) + copies * cycle.period, t)


def _ground(roots: np.ndarray, rots: np.ndarray, f: int, axis: list[float]) -> tuple[float, np.ndarray]:
    """Frame f's root heading (radians about the vertical) and ground point."""
    return float(_headings(rots[f:f + 1, 0], axis)[0]), roots[f] * np.array([1.0, 0.0, 1.0])


def _placed(roots: np.ndarray, rots: np.ndarray, turn: float,
            shift: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frames turned about the vertical through the origin by ``turn`` and moved by ``shift``."""
    yaw = _yaw(turn)
    r = _core.quat_rotate(np.repeat(yaw[None], len(roots), axis=0), roots) + shift
    q = rots.copy()
    q[:, 0] = _core.quat_multiply(np.repeat(yaw[None], len(rots), axis=0), rots[:, 0])
    return r, q


def loop_motion(motion: _core.Motion, cycle: Cycle, copies: int) -> _core.Motion:
    """The clip with ``copies`` copies of its cycle inserted after the cycle's end (module
    doc); a mirrored half cycle's copies alternate the mirror image and the clip itself, so
    they come in pairs."""
    if copies < 0:
        raise InvalidArgumentError(f"loop_motion: copies must be >= 0, got {copies}")
    if cycle.mirrored and copies % 2:
        raise InvalidArgumentError(f"loop_motion: a mirrored half cycle's copies come in pairs, got {copies}")
    a, b = cycle.start, cycle.end
    if not (0 <= a < b < motion.num_frames):
        raise InvalidArgumentError(f"loop_motion: the cycle's frames {a}-{b} are not frames of the clip "
                                   f"(0-{motion.num_frames - 1})")
    if copies == 0:
        return motion
    axis = _heading_axis(motion)
    own = (np.array(motion.root_positions), np.array(motion.rotations))
    mirror = _mirrored(motion) if cycle.mirrored else None
    if cycle.mirrored and mirror is None:
        raise InvalidArgumentError("loop_motion: a mirrored half cycle needs a rig with a mirror image")
    flipped = (np.array(mirror.root_positions), np.array(mirror.rotations)) if mirror is not None else own
    blend = max(1, int(round(CYCLE_BLEND / motion.frame_time)))
    # 1 at the seam, fading to 0 within the copy (a copy shorter than the fade: by its last frame).
    weight = np.clip(1.0 - np.arange(b - a) / min(blend, max(b - a - 1, 1)), 0.0, 1.0)
    pieces_r, pieces_q = [own[0][:b + 1]], [own[1][:b + 1]]
    end_heading, end_ground = _ground(*own, b, axis)  # where the last piece ends, as placed
    last_r, last_q = own[0][b], own[1][b]
    for m in range(1, copies + 1):
        roots, rots = flipped if (cycle.mirrored and m % 2) else own
        # The copy turned and moved so that its frame a's ground pose is the last piece's end's.
        heading, ground = _ground(roots, rots, a, axis)
        turn = end_heading - heading
        shift = end_ground - _core.quat_rotate(_yaw(turn), ground)
        start_r, start_q = _placed(roots[a:a + 1], rots[a:a + 1], turn, shift)
        r2, q2 = _placed(roots[a + 1:b + 1], rots[a + 1:b + 1], turn, shift)
        # What the last piece's end has that the copy's frame a has not (each joint's rotation,
        # the root's in world directions, its height): carried in at the seam, fading.
        mismatch = _core.quat_multiply(last_q, start_q[0] * np.array([1.0, -1.0, -1.0, -1.0]))
        mismatch *= np.where(mismatch[:, :1] < 0, -1.0, 1.0)  # (the shorter way round)
        log_mismatch = _core.quat_log(mismatch)
        r2 = r2 + weight[:, None] * (last_r - start_r[0])
        for j in range(q2.shape[1]):
            q2[:, j] = _core.quat_multiply(_core.quat_exp(weight[:, None] * log_mismatch[j]), q2[:, j])
        pieces_r.append(r2)
        pieces_q.append(q2)
        end_heading = _ground(roots, rots, b, axis)[0] + turn
        end_ground = _core.quat_rotate(_yaw(turn), roots[b] * np.array([1.0, 0.0, 1.0])) + shift
        last_r, last_q = r2[-1], q2[-1]
    # The rest of the clip from frame b on, placed where the last copy (the clip's own) ends.
    heading, ground = _ground(*own, b, axis)
    turn = end_heading - heading
    shift = end_ground - _core.quat_rotate(_yaw(turn), ground)
    r2, q2 = _placed(own[0][b + 1:], own[1][b + 1:], turn, shift)
    pieces_r.append(r2)
    pieces_q.append(q2)
    return _core.Motion(motion.skeleton, motion.frame_time, np.concatenate(pieces_r),
                        np.concatenate(pieces_q))


def _window_shift(times: tuple[float, ...], t_a: float, t_b: float, duration: float,
                  exclude: tuple[float, float] | None = None) -> float:
    """The shift s (|s| <= half the period) of a group's repeat window (t_a + s, t_b + s] that
    puts both of its ends farthest from the group's events (the nearest shift among equals),
    the window inside the clip and clear of ``exclude`` (the cycle's own span is)."""
    half = 0.5 * (t_b - t_a)
    shifts = np.arange(-half, half + 1e-9, 1.0 / 240.0)
    keep = (t_a + shifts >= 0.0) & (t_b + shifts <= duration)
    if exclude is not None:
        keep &= (t_b + shifts <= exclude[0]) | (t_a + shifts >= exclude[1])
    shifts = shifts[keep]
    if not len(times) or not len(shifts):
        return 0.0
    shifts = shifts[np.argsort(np.abs(shifts), kind="stable")]
    t = np.asarray(times)[None, :]
    gap = np.minimum(np.abs(t - (t_a + shifts[:, None])), np.abs(t - (t_b + shifts[:, None]))).min(axis=1)
    return float(shifts[int(np.argmax(gap >= gap.max() - 1e-9))])


def loop_keytimes(keytimes: Keytimes, cycle: Cycle, copies: int, duration: float | None = None,
                  exclude: tuple[float, float] | None = None) -> Keytimes:
    """The clip's keytimes for :func:`loop_motion`'s clip: each copy repeats one period of each
    group's events (a mirrored half cycle's mirrored copies: its partner's, left_foot <->
    right_foot), the events after them move by the copies' periods. A group's period is the
    cycle's span (start, end] shifted (by up to half a period, within the clip of ``duration``
    s) so that its ends lie farthest from the group's events: steps are not exactly periodic,
    and an event just before the cycle's start whose next one falls just after its end would
    otherwise be in no copy. The shifted span stays clear of ``exclude`` (seconds of the clip
    left out of an alignment: its events are not repeated). Raises InvalidArgumentError where a
    foot's strikes and offs would not alternate."""
    t_a, t_b = cycle.start * cycle.frame_time, cycle.end * cycle.frame_time
    if duration is None:
        duration = max([t_b] + [t for g in keytimes.groups.values() for t in g.times])
    if copies < 0:
        raise InvalidArgumentError(f"loop_keytimes: copies must be >= 0, got {copies}")
    if cycle.mirrored and copies % 2:
        raise InvalidArgumentError(f"loop_keytimes: a mirrored half cycle's copies come in pairs, got "
                                   f"{copies}")
    from .mirror import side_partner

    groups = {}
    for name, g in keytimes.groups.items():
        # A mirrored copy's events of this group are its partner's (left_foot <-> right_foot).
        partner = g
        if cycle.mirrored and side_partner(name) != name:
            if side_partner(name) not in keytimes.groups:
                raise InvalidArgumentError(f"loop_keytimes: a mirrored half cycle gives {name!r} the events "
                                           f"of {side_partner(name)!r}, which the keytimes lack")
            partner = keytimes.groups[side_partner(name)]
        shift = (_window_shift(tuple(sorted(g.times + partner.times)), t_a, t_b, duration, exclude)
                 if copies else 0.0)
        c0, c1 = t_a + shift, t_b + shift
        pairs = [(t, e) for t, e in zip(g.times, g.events) if t <= c1]
        inside = [(t, e) for t, e in zip(g.times, g.events) if c0 < t <= c1]
        mirrored = [(t, e) for t, e in zip(partner.times, partner.events) if c0 < t <= c1]
        for m in range(1, copies + 1):
            source = mirrored if cycle.mirrored and m % 2 else inside
            pairs += [(t + m * cycle.period, e) for t, e in source]
        pairs += [(t + copies * cycle.period, e) for t, e in zip(g.times, g.events) if t > c1]
        feet = [e for _, e in pairs if e in FOOT_EVENTS]
        if any(x == y for x, y in zip(feet, feet[1:])):
            raise InvalidArgumentError(f"loop_keytimes: group {name!r}'s strikes and offs would not "
                                       "alternate in the looped clip (its steps differ too much from one "
                                       "cycle to the next)")
        groups[name] = KeytimeGroup(g.joints, tuple(t for t, _ in pairs), tuple(e for _, e in pairs))
    return Keytimes(groups, keytimes.source)


def _event_windows(keys: Keytimes, video: Keytimes, duration: float):
    """Every window of the clip (keytimes ``keys``, ``duration`` s) whose events are the
    video's, group by group (groups without events that the other side lacks left out, as
    ``paired_groups`` does): (t0 range, t1 range, first and last matched event times), with t0
    in (lo0, hi0] and t1 in [lo1, hi1) keeping every other event out."""
    from .keytimes import paired_groups

    keys, video = paired_groups(keys, video)
    names = sorted(video.groups)
    if set(names) != set(keys.groups):
        return []

    def spans(name):
        # (t0 range, t1 range, matched times) of each place the group's events can sit.
        ref, vid = keys.groups[name], video.groups[name]
        t, e, n = list(ref.times), list(ref.events), len(vid.events)
        out = []
        for p in range(len(e) - n + 1):
            if tuple(e[p:p + n]) != tuple(vid.events):
                continue
            before = t[p - 1] if p > 0 else -math.inf
            after = t[p + n] if p + n < len(t) else math.inf
            if n == 0:
                out.append(((before, after), (before, after), ()))
            else:
                out.append(((before, t[p]), (t[p + n - 1], after), tuple(t[p:p + n])))
        return out

    windows = [((-math.inf, math.inf), (-math.inf, math.inf), ())]
    for name in names:
        grown = []
        for (a0, b0), (a1, b1), times in windows:
            for (c0, d0), (c1, d1), more in spans(name):
                lo0, hi0, lo1, hi1 = max(a0, c0), min(b0, d0), max(a1, c1), min(b1, d1)
                if lo0 < hi0 and lo1 < hi1 and lo0 < hi1:
                    grown.append(((lo0, hi0), (lo1, hi1), times + more))
        windows = grown
    return [(w0, w1, min(times), max(times)) for w0, w1, times in windows if times
            and w0[0] < duration and w1[1] > 0.0]


def _whole_frames(window, lead: float, tail: float, fps: float, duration: float):
    """A window's part in whole frames: (first frame, last frame, room) with the video's lead
    and tail (s, at the clip's pace) as far as the events left out and the clip allow (room:
    the shortfall, <= 0; None where no whole frames keep the events in and the others out)."""
    (lo0, hi0), (lo1, hi1), first, last = window
    last_frame = int(math.floor(duration * fps + 1e-6))
    f_lo = int(math.floor(lo0 * fps + 1e-9)) + 1 if math.isfinite(lo0) else 0  # after the event before
    f_first = int(math.floor(first * fps + 1e-9))  # at or before the first event
    f_hi = int(math.ceil(hi1 * fps - 1e-9)) - 1 if math.isfinite(hi1) else last_frame  # before the one after
    f_last = int(math.ceil(last * fps - 1e-9))  # at or after the last event
    f_lo, f_hi = max(f_lo, 0), min(f_hi, last_frame)
    if f_lo > f_first or f_last > f_hi:
        return None
    start = min(max(int(round((first - lead) * fps)), f_lo), f_first)
    end = max(min(int(round((last + tail) * fps)), f_hi), f_last)
    if end <= start:
        return None
    room = min(first - start / fps - lead, end / fps - last - tail, 0.0)
    return start, end, (0.0 if room > -0.5 / fps else room)  # (to the frame)


def loop_to_events(motion: _core.Motion, keytimes: Keytimes, video_keytimes: Keytimes, video_duration: float,
                   max_copies: int | None = None) -> tuple[_core.Motion, Keytimes, dict] | None:
    """A reference part with the video's events, from the clip looped: where the video's
    keytimes mark more events than the clip has (a walk of more steps), the fewest copies of
    the clip's cycle (at least one) with which a part of it has, group by group, the video's
    events in the video's order and no others. The part reaches as far before its first event
    and after its last as the video does (at the clip's pace over the events), in whole frames,
    as far as the events left out and the clip allow. Returns (part, its keytimes in its own
    time, {"cycle_s", "period_s", "copies", "part_s"}; seconds of the clip given, the part's of
    the looped one) or None (no cycle, steps that do not repeat, or no copies up to
    ``max_copies`` — default: enough for the video's events — give the events)."""
    from .keytimes import check_keytime_pair, clip_part

    times = [t for g in video_keytimes.groups.values() for t in g.times]
    cycle = find_cycle(motion) if times else None
    if cycle is None:
        return None
    v_first, v_last = min(times), max(times)
    lead, tail = v_first, max(video_duration - v_last, 0.0)
    if max_copies is None:
        # The video's events over the clip's own per cycle, and two more.
        t_a, t_b = cycle.start * cycle.frame_time, cycle.end * cycle.frame_time
        per_cycle = max(1, sum(1 for g in keytimes.groups.values() for t in g.times if t_a < t <= t_b))
        max_copies = int(math.ceil(len(times) / per_cycle)) + 2
    candidates = []
    for copies in range(2 if cycle.mirrored else 1, max_copies + 1, 2 if cycle.mirrored else 1):
        try:
            keys = loop_keytimes(keytimes, cycle, copies, motion.duration)
        except InvalidArgumentError:
            return None
        duration = motion.duration + copies * cycle.period
        for w in _event_windows(keys, video_keytimes, duration):
            first, last = w[2], w[3]
            pace = (last - first) / (v_last - v_first) if v_last > v_first else 1.0
            part = _whole_frames(w, lead * pace, tail * pace, motion.fps, duration)
            if part is not None:
                candidates.append((part[2], copies, keys, part[0], part[1]))
        if any(c[0] == 0.0 for c in candidates):
            break
    # The one with the most of the video's lead and tail, then the fewest copies.
    for _, copies, keys, f0, f1 in sorted(candidates, key=lambda c: (-c[0], c[1])):
        looped = loop_motion(motion, cycle, copies)
        try:
            part = clip_part(looped, keys, f0 * looped.frame_time, f1 * looped.frame_time)
            check_keytime_pair(part.keytimes, video_keytimes)
        except InvalidArgumentError:
            continue
        info = {"cycle_s": [cycle.start * cycle.frame_time, cycle.end * cycle.frame_time],
                "period_s": cycle.period, "copies": copies, "part_s": [part.start, part.end],
                "mirrored": cycle.mirrored}
        return part.motion, part.keytimes, info
    return None
