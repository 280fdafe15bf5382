"""Where in a reference clip the video's motion is, and the video's keytimes from it.

The paper picks the reference and marks the keytimes of both sides by hand. With a clip
whose keytimes are known (its side-car file, or :func:`motionrecon.keytimes.detect_keytimes`
on the mocap), the video's part of it and the video's keytimes can be found from the 2D
features alone:

1. **Cost of each pairing of a video frame k and a reference time tau_j** (the reference
   sampled at the video's rate, both at most ``max_fps``): eq. 13 of the reference pose at
   tau_j against frame k's features, each pair with its own best camera (the solver's
   camera-only fit, weak perspective), per present feature, Huber's beyond
   ``ALIGN_LOSS_SCALE``. A camera fit per pair makes the
   cost blind to where the camera is and how it moves, not to the pose.
2. **Dynamic time warping with open ends** on the reference axis: a monotone path j(k) that
   starts and ends anywhere in the reference (the video is a part of it), advancing 0, 1 or 2
   reference samples per video frame (the video's motion at 0-2x the clip's speed), each step
   off the diagonal costing ``slope_penalty`` times the median pair cost (so that the path
   does not wander where the poses match equally well). The path's mean cost is the
   pairing's score (lower is better: :class:`MotionLibrary` ranks by it).
3. **The video's keytimes**: every reference event inside the matched part, carried over to
   the video by the path (linearly between samples), keeping the groups whose events all
   land inside the video.

A clip that repeats (a walk, hops) is aligned with copies of its cycle inserted
(:mod:`motionrecon.cycle`), so a video with more steps than the clip is matched at its own pace.

The path is at the sampling's resolution: an event lands within about one video frame of
where the path puts it; docs/align.md has what was measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core
from .cycle import CYCLE_PERIODS, Cycle, find_cycle, loop_keytimes, loop_motion, looped_time
from .errors import InvalidArgumentError
from .features import Features
from .keypoints import VIRTUAL_POINTS, with_virtual_points
from .keytimes import KeytimeGroup, Keytimes
from .solver import solve_frames
from .timewarp import COVERAGE_MIN_S

__all__ = ["Alignment", "align_reference", "pair_costs", "warp_path"]

#: Most (video frame, reference sample) pairs one alignment fits (about 10 s of solver time).
MAX_PAIRS = 400_000

#: A step off the diagonal of the time warping costs this times the median pair cost. 0.15
#: places 92 % / 93 % of the true events within 2 video frames on the library benchmark's
#: harder / classic videos (0.5: 90 % / 88 %) and follows a kick played at twice its speed
#: (mean 0.03 s off; 0.5: up to 1.2 s off).
SLOPE_PENALTY = 0.15

#: Up to this many (video frame, reference sample) pairs are all fitted; beyond, coarse to fine:
#: the path at every COARSE_STRIDE-th frame and sample, then the pairs within BAND samples of it.
DIRECT_PAIRS = 20_000
COARSE_STRIDE = 3
BAND = 8

#: Normalised image units (19 px at 1920 wide): the pair costs are Huber's beyond this, so that
#: a few points that do not follow any clip (a real actor's arms holding something) do not
#: decide the choice.
ALIGN_LOSS_SCALE = 0.02


@dataclass(frozen=True)
class Alignment:
    """The video matched to a part of a reference clip.

    reference_times: (F,) the reference time (s) matched to each video frame.
    start, end: the matched part of the reference (s), ``reference_times[0]`` and ``[-1]``.
    score: the path's mean pair cost (normalised units^2 per feature; lower is better).
    keytimes: the video's keytimes (seconds into the video) carried over from the reference's.
        They follow the path, ends included, so reconstruct them with
        ``ReconstructOptions(check_coverage=False, warp_ends="scale")``: the timewarp's rule
        against keytimes that mark only part of the clips (docs/keytimes.md) is for keytimes
        marked by hand, and the matched part's ends are the video's.
    reference_keytimes: the reference's keytimes inside [start, end], seconds into that part
        (what ``reconstruct`` takes with the reference sliced to [start, end]).
    dropped: groups left out, with why (an event of theirs fell outside the video).
    cycle, copies: where the clip repeats (a walk's gait cycle: motionrecon.cycle), the clip was
        aligned with ``copies`` copies of its cycle inserted (:meth:`looped`), and the times
        above are that longer clip's; None and 0 where it has no cycle or ``cyclic`` was off.
    """

    reference_times: np.ndarray
    start: float
    end: float
    score: float
    keytimes: Keytimes
    reference_keytimes: Keytimes
    dropped: tuple[str, ...] = ()
    cycle: Cycle | None = None
    copies: int = 0
    clip_frames: int = 0  # (the clip aligned, before it was looped: its frames)

    def looped(self, reference: _core.Motion) -> _core.Motion:
        """The clip as aligned: ``reference`` (the clip given to :func:`align_reference`) with
        :attr:`copies` copies of its :attr:`cycle` inserted (motionrecon.cycle), or as it is
        where the alignment did not loop it."""
        if self.cycle is None or self.copies == 0:
            return reference
        if self.cycle.end >= reference.num_frames or reference.num_frames != (self.clip_frames or
                                                                              reference.num_frames):
            raise InvalidArgumentError(f"Alignment: the clip given has {reference.num_frames} frames; the "
                                       f"one aligned had {self.clip_frames or 'more'} and repeats its frames "
                                       f"{self.cycle.start}-{self.cycle.end}")
        return loop_motion(reference, self.cycle, self.copies)

    def loop_info(self) -> dict | None:
        """The repeats the clip was aligned with (None: none), for reports: the cycle's span in
        the clip (s), its period and the copies inserted after it."""
        if self.cycle is None or self.copies == 0:
            return None
        c = self.cycle
        return {"cycle_s": [c.start * c.frame_time, c.end * c.frame_time], "period_s": c.period,
                "copies": self.copies, "mirrored": c.mirrored}

    def loop_note(self) -> str:
        """'' or, where the clip was looped, what its times are (for messages)."""
        return loop_words(self.loop_info())

    def reference_part(self, reference: _core.Motion) -> tuple[_core.Motion, Keytimes, float]:
        """The matched part of ``reference`` (whole frames, at least two; of the clip looped as
        aligned, :meth:`looped`), its keytimes in its own time (with :attr:`keytimes`, what
        ``reconstruct`` takes) and the time of its first frame in that clip (s)."""
        reference = self.looped(reference)
        i0 = min(int(math.floor(self.start * reference.fps + 1e-6)), max(reference.num_frames - 2, 0))
        i1 = min(reference.num_frames, int(math.ceil(self.end * reference.fps - 1e-6)) + 1)
        i1 = max(i1, min(reference.num_frames, i0 + 2))
        part = reference.slice(i0, i1)
        shift = self.start - i0 * reference.frame_time
        groups = {n: KeytimeGroup(g.joints, tuple(min(t + shift, part.duration) for t in g.times), g.events)
                  for n, g in self.reference_keytimes.groups.items()}
        return part, Keytimes(groups), i0 * reference.frame_time


def loop_words(info: dict | None) -> str:
    """Words for :meth:`Alignment.loop_info` ('' for None): what the part's times are of."""
    if not info:
        return ""
    a, b = info["cycle_s"]
    if info.get("mirrored"):
        return (f"of the clip with its {a:.2f}-{b:.2f} s step repeated {_times(info['copies'])}, in turn "
                "mirrored (left and right exchanged)")
    return f"of the clip with its {a:.2f}-{b:.2f} s cycle repeated {_times(info['copies'])}"


def _times(k: int) -> str:
    return "once more" if k == 1 else f"{k} more times"


def _fit_costs(skeleton, poses: np.ndarray, pts: np.ndarray, conf: np.ndarray, point_names, num_threads: int,
               loss_scale: float) -> np.ndarray:
    """(N,) the cost per present feature of pose n fitted to features n with its own camera."""
    pts = np.where(conf[..., None] > 0, pts, 0.0)
    if loss_scale > 0.0:
        sol = solve_frames(skeleton, poses, pts, point_names, conf, strategy="camera_only",
                           focal_length=math.inf, num_threads=num_threads, loss="huber",
                           loss_scale=loss_scale)
        raw = np.asarray(sol.objectives)  # the Huber cost at the fit
    else:
        sol = solve_frames(skeleton, poses, pts, point_names, conf, strategy="camera_only",
                           focal_length=math.inf, num_threads=num_threads)
        raw = np.asarray(sol.errors)
    cost = raw / np.maximum((conf > 0).sum(axis=1), 1)
    cost[~np.any(conf > 0, axis=1)] = 0.0  # a frame without features says nothing
    return cost


def _solve_skeleton(reference: _core.Motion, features: Features, profile=None):
    virtual = [n for n in features.point_names if n not in reference.skeleton.point_names]
    if not virtual:
        return reference.skeleton
    return with_virtual_points(reference.skeleton, reference, virtual, profile)


def _finite(cost: np.ndarray) -> np.ndarray:
    bad = ~np.isfinite(cost)
    if np.any(bad):
        cost = cost.copy()
        cost[bad] = np.max(cost[~bad]) * 10 + 1.0 if np.any(~bad) else 1.0
    return cost


def pair_costs(reference: _core.Motion, features: Features, reference_times: np.ndarray, frames: np.ndarray,
               num_threads: int = 0, loss_scale: float = ALIGN_LOSS_SCALE,
               pairs: tuple[np.ndarray, np.ndarray] | None = None, solve_skeleton=None) -> np.ndarray:
    """(len(frames), len(reference_times)) eq. 13 per present feature of the reference pose at
    each time against each video frame, each pair with its best weak-perspective camera;
    with ``loss_scale`` > 0 the fit and the cost are Huber's at that scale (normalised units).
    With ``pairs`` (row and column indices) only those entries are fitted, the rest are inf.
    ``solve_skeleton``: the reference's skeleton with the features' virtual points (default:
    made here, with the shipped profile the skeleton fits)."""
    f, m = len(frames), len(reference_times)
    rows, cols = pairs if pairs is not None else (np.repeat(np.arange(f), m), np.tile(np.arange(m), f))
    if len(rows) > MAX_PAIRS:
        raise InvalidArgumentError(
            f"align: {len(rows)} pose fits (video frames x reference samples), more than {MAX_PAIRS}; align "
            "a shorter part of the video (import or reconstruct --start/--end) or a shorter clip")
    poses = reference.sample(np.clip(reference_times, 0.0, reference.duration))[1]  # (M, J, 4)
    skeleton = solve_skeleton if solve_skeleton is not None else _solve_skeleton(reference, features)
    c = _fit_costs(skeleton, poses[cols], features.points[frames][rows],
                   features.confidences[frames][rows], features.point_names, num_threads, loss_scale)
    cost = np.full((f, m), np.inf)
    cost[rows, cols] = _finite(c)
    return cost


def warp_path(cost: np.ndarray, slope_penalty: float = SLOPE_PENALTY,
              penalty: float | None = None) -> tuple[np.ndarray, float]:
    """The monotone path j(k) through ``cost`` (F, M) with open ends on the j axis, steps
    j(k) - j(k-1) in {0, 1, 2}; steps 0 and 2 cost ``penalty`` more (default ``slope_penalty``
    x the median of the finite costs). Returns (j (F,) ints, the path's mean cost without
    penalties)."""
    f, m = cost.shape
    if f == 0 or m == 0:
        raise InvalidArgumentError("align: nothing to align (no video frames or no reference samples)")
    if penalty is None:
        finite = cost[np.isfinite(cost)]
        penalty = slope_penalty * float(np.median(finite)) if finite.size else 0.0
    pen = penalty
    d = np.full((f, m), np.inf)
    back = np.zeros((f, m), dtype=np.int8)
    d[0] = cost[0]
    for k in range(1, f):
        prev = d[k - 1]
        stay = prev + pen                                   # step 0
        one = np.concatenate([[np.inf], prev[:-1]])          # step 1
        two = np.concatenate([[np.inf, np.inf], prev[:-2]]) + pen if m > 2 else np.full(m, np.inf)
        options = np.stack([stay, one, two])
        back[k] = np.argmin(options, axis=0)
        d[k] = options[back[k], np.arange(m)] + cost[k]
    j = np.empty(f, dtype=int)
    j[-1] = int(np.argmin(d[-1]))
    for k in range(f - 1, 0, -1):
        j[k - 1] = j[k] - int(back[k, j[k]])
    return j, float(np.mean(cost[np.arange(f), j]))


def _carry_events(keys: Keytimes, ref_of_video: np.ndarray, video_times: np.ndarray, start: float, end: float
                  ) -> tuple[Keytimes, Keytimes, tuple[str, ...]]:
    """The reference's events inside (start, end) as video keytimes (through the monotone map
    video time -> reference time), and the reference's own keytimes of that part."""
    groups, ref_groups, dropped = {}, {}, []
    edge = 0.5 * (video_times[1] - video_times[0]) if len(video_times) > 1 else 0.0
    # The inverse map reference time -> video time: ref_of_video is non-decreasing; where it
    # stays flat (the video pausing), the middle of the flat stretch.
    r, idx, counts = np.unique(ref_of_video, return_index=True, return_counts=True)
    t_mid = 0.5 * (video_times[idx] + video_times[idx + counts - 1])  # equal values are contiguous
    for name, g in keys.groups.items():
        inside = [(t, e) for t, e in zip(g.times, g.events) if start < t < end]
        tv = [float(np.interp(t, r, t_mid)) if len(r) > 1 else float(t_mid[0]) for t, _ in inside]
        # An event at either end of the video or of the part (within half a frame) says no more
        # than the end itself, which the timewarp holds already: left out.
        keep = [i for i, (t, _) in enumerate(inside)
                if edge < tv[i] < video_times[-1] - edge and start + edge < t < end - edge]
        inside, tv = [inside[i] for i in keep], [tv[i] for i in keep]
        if not inside:
            groups[name] = KeytimeGroup(g.joints, (), ())
            ref_groups[name] = KeytimeGroup(g.joints, (), ())
            continue
        if any(b <= a for a, b in zip(tv, tv[1:])):
            dropped.append(f"{name}: two of its events map to the same video time")
            continue
        groups[name] = KeytimeGroup(g.joints, tuple(tv), tuple(e for _, e in inside))
        ref_groups[name] = KeytimeGroup(g.joints, tuple(t - start for t, _ in inside),
                                        tuple(e for _, e in inside))
    return Keytimes(groups), Keytimes(ref_groups), tuple(dropped)


def align_reference(reference: _core.Motion, reference_keytimes: Keytimes, features: Features, *,
                    max_fps: float = 30.0, slope_penalty: float = SLOPE_PENALTY, num_threads: int = 0,
                    exclude: tuple[float, float] | None = None,
                    loss_scale: float = ALIGN_LOSS_SCALE, profile=None, cyclic: bool = True) -> Alignment:
    """Find the part of ``reference`` the video shows and carry its keytimes over (module doc).

    Args:
        reference: a clip of the same kind of motion (its skeleton's points must include the
            features' points, as for ``reconstruct``).
        reference_keytimes: the clip's keytimes (seconds into the clip).
        features: the video's features.
        max_fps: the rate both sides are sampled at for the alignment (at most the video's).
        slope_penalty: the cost of a step off the diagonal (see :func:`warp_path`).
        exclude: (start, end) seconds of the reference the path must not use (e.g. the
            video's own take when the video was made from the same clip: leave-one-out).
        loss_scale: the pair costs' Huber scale (normalised units; 0: plain least squares).
        profile: the reference's skeleton profile, for the virtual points (default: the shipped
            one its skeleton fits).
        cyclic: where the clip repeats (:func:`motionrecon.cycle.find_cycle`, outside
            ``exclude``) and its longest stretch outside ``exclude`` is shorter than twice the
            video and a period, align the video with enough copies of its cycle inserted for the
            video at up to twice the clip's speed, so that a video with more steps than the clip
            is matched whole (the result's times are then the looped clip's).
    """
    if not (max_fps > 0 and math.isfinite(max_fps)):
        raise InvalidArgumentError(f"align: max_fps must be > 0 frames per second, got {max_fps}")
    if not (loss_scale >= 0 and math.isfinite(loss_scale)):
        raise InvalidArgumentError(f"align: loss_scale must be a finite number >= 0, got {loss_scale}")
    if not (slope_penalty >= 0 and math.isfinite(slope_penalty)):
        raise InvalidArgumentError(f"align: slope_penalty must be a finite number >= 0, got {slope_penalty}")
    for name in features.point_names:
        if name not in VIRTUAL_POINTS:
            reference.skeleton.point_index(name)  # raises naming the point
    solve_skeleton = _solve_skeleton(reference, features, profile)
    # A clip is looped only where its longest usable stretch is shorter than twice the video
    # (and a period): a long clip has the video's steps already, and looping it costs time.
    usable = reference.duration
    if exclude is not None:
        usable = max(min(exclude[0], reference.duration), reference.duration - max(exclude[1], 0.0))
    cycle = find_cycle(reference, exclude) if cyclic and usable < 2.0 * features.duration + CYCLE_PERIODS[1] \
        else None
    if cycle is not None and usable >= 2.0 * features.duration + cycle.period:
        cycle = None
    copies, clip_frames = 0, reference.num_frames
    if cycle is not None:
        # Enough copies for the video at up to twice the clip's speed within the repeats.
        copies = max(1, int(math.ceil(2.0 * features.duration / cycle.period)) - 1)
        copies += copies % 2 if cycle.mirrored else 0  # (a mirrored half cycle's copies come in pairs)
        try:
            looped_keys = loop_keytimes(reference_keytimes, cycle, copies, reference.duration, exclude)
        except InvalidArgumentError:  # (steps too unlike one another to repeat: as it is)
            cycle, copies = None, 0
    if cycle is not None:
        if exclude is not None:
            exclude = tuple(float(looped_time(t, cycle, copies)) for t in exclude)
        reference, reference_keytimes = loop_motion(reference, cycle, copies), looped_keys
    stride = max(1, int(math.ceil(features.fps / max_fps - 1e-9)))
    frames = np.arange(0, features.num_frames, stride)
    dt = stride / features.fps
    samples = np.arange(0.0, reference.duration + 1e-9, dt)
    if len(frames) > 2 * len(samples):
        raise InvalidArgumentError(
            f"align: the video ({features.duration:.2f} s) is more than twice as long as the reference "
            f"({reference.duration:.2f} s); the video's motion must be a part of the clip at up to twice its "
            "speed")
    excluded = np.zeros(len(samples), dtype=bool)
    if exclude is not None:
        excluded = (samples >= exclude[0]) & (samples <= exclude[1])
    penalty = None
    if len(frames) * len(samples) <= DIRECT_PAIRS:
        cost = pair_costs(reference, features, samples, frames, num_threads, loss_scale,
                          solve_skeleton=solve_skeleton)
    else:
        # Coarse to fine: the path at a third of the rate on both sides, then every pair within
        # BAND samples of it (about a seventh of the pairs of a 20 s clip).
        c = COARSE_STRIDE
        coarse = pair_costs(reference, features, samples[::c], frames[::c], num_threads, loss_scale,
                            solve_skeleton=solve_skeleton)
        # The step penalty from all pairs (the coarse ones), not from the band's, which all lie
        # near the path: the same penalty as fitting every pair.
        penalty = slope_penalty * float(np.median(coarse[np.isfinite(coarse)]))
        coarse[:, excluded[::c]] = np.inf
        jc, _ = warp_path(coarse, slope_penalty, penalty)
        centre = np.interp(np.arange(len(frames)), np.arange(len(jc)) * c, jc * c)
        rows, cols = [], []
        for k, centre_k in enumerate(centre):
            lo, hi = max(0, int(centre_k) - BAND), min(len(samples), int(centre_k) + BAND + 1)
            rows.append(np.full(hi - lo, k))
            cols.append(np.arange(lo, hi))
        cost = pair_costs(reference, features, samples, frames, num_threads, loss_scale,
                          (np.concatenate(rows), np.concatenate(cols)), solve_skeleton=solve_skeleton)
    if penalty is None:
        penalty = slope_penalty * float(np.median(cost[np.isfinite(cost)]))
    cost[:, excluded] = np.inf
    j, score = warp_path(cost, slope_penalty, penalty)
    if not math.isfinite(score):
        raise InvalidArgumentError("align: no part of the reference outside the excluded span fits the video")
    path_times = samples[j]
    # A path that holds one instant of the clip at either end of the video for COVERAGE_MIN_S or
    # more: that stretch of the video matches no part of the clip.
    for what, held in (("first", int(np.argmax(j != j[0])) if np.any(j != j[0]) else len(j)),
                       ("last", int(np.argmax(j[::-1] != j[-1])) if np.any(j != j[-1]) else len(j))):
        if (held - 1) * dt >= COVERAGE_MIN_S:
            raise InvalidArgumentError(
                f"align: the video's {what} {(held - 1) * dt:.2f} s match no part of the clip (the alignment "
                "holds one instant of it); cut the features to the clip's motion (--start/--end) or use a "
                "longer clip")
    # Every video frame: the path between the sampled frames, linearly; frames after the last
    # sampled one (a stride that does not divide the clip) at the path's last slope.
    video_times = features.times
    ref_of_video = np.interp(video_times, video_times[frames], path_times)
    tail = video_times > video_times[frames[-1]]
    if np.any(tail) and len(frames) > 1:
        slope = (path_times[-1] - path_times[-2]) / dt
        ahead = video_times[tail] - video_times[frames[-1]]
        ref_of_video[tail] = np.minimum(path_times[-1] + slope * ahead, reference.duration)
    start, end = float(ref_of_video[0]), float(ref_of_video[-1])
    keys, ref_keys, dropped = _carry_events(reference_keytimes, ref_of_video, video_times, start, end)
    return Alignment(ref_of_video, start, end, score, keys, ref_keys, dropped, cycle, copies,
                     clip_frames if cycle is not None else 0)
