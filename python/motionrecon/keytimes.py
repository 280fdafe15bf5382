"""Keytimes (paper section 4): the moments of contact marked in a clip, and a detector for them.

A keytime file (docs/keytimes.md) is JSON::

    {"groups": {"left_foot": {"joints": ["LHipJoint", "LeftUpLeg", ...],
                              "times": [0.42, 1.10], "events": ["off", "strike"]}, ...}}

Times are seconds from the start of the clip (or of the chosen reference range), sorted
within a group. ``joints`` are the skeleton joints whose timing the group's keytimes
drive in the timewarp (eq. 1). Events: ``strike`` / ``off`` for a foot group (the foot is
in contact from a strike to the next off; before its first event it is in contact if that
event is ``off``), ``impact``, ``takeoff``, ``landing`` or free names for others. The
reference's and the video's files pair their groups by name and their times by index, so
both list the same events in the same order.

The detector (:func:`detect_keytimes`) finds the contacts of a motion-capture clip from
the height and speed of each foot's points (docs/keytimes.md states the rule and its
thresholds).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from . import _core
from ._io import MAX_FEATURE_POINTS, atomic_write_text, is_json_number, name_problem, read_json, safe_text
from .errors import FileFormatError, InvalidArgumentError

__all__ = [
    "CMU_FEET",
    "load_feet",
    "missing_foot_name",
    "ClipPart",
    "KeytimeGroup",
    "Keytimes",
    "check_keytime_pair",
    "paired_groups",
    "clip_part",
    "detect_foot_contacts",
    "detect_keytimes",
    "load_keytimes",
    "save_keytimes",
]

PathLike = Union[str, "os.PathLike[str]"]

#: Foot groups of the CMU skeleton: the points whose height and speed decide contact
#: (ankle and toe), and the joints whose timing the group drives (the whole leg).
CMU_FEET: dict[str, dict[str, tuple[str, ...]]] = {
    "left_foot": {
        "points": ("LeftFoot", "LeftToeBase"),
        "joints": ("LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"),
    },
    "right_foot": {
        "points": ("RightFoot", "RightToeBase"),
        "joints": ("RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"),
    },
}

FOOT_EVENTS = ("strike", "off")
#: A keytime beyond this (s, about 11.6 days) is no time in a clip.
MAX_SECONDS = 1e6


#: The event names motionrecon gives meaning to or writes: a foot's strike and off (its
#: contacts), and what the contact detector marks besides (a kick's impact, a jump's take-off and
#: landing). Any other name is free, and only marks a time.
KNOWN_EVENTS = ("strike", "off", "impact", "takeoff", "landing")


def _typo_hint(at: str, events: Sequence[str], first: int = 0, last: int | None = None) -> str:
    """'' or, where an event name is not one of KNOWN_EVENTS but nearly is (another case, a
    letter off), which one it may have meant: free names are allowed, so a misspelt 'strike'
    shows only as a foot's events out of turn. Names between ``first`` and ``last`` (where the
    turn was missed) are looked at before the rest."""
    import difflib

    last = len(events) - 1 if last is None else last
    order = list(range(first, last + 1)) + [k for k in range(len(events)) if not first <= k <= last]
    for k in order:
        e = events[k]
        if e in KNOWN_EVENTS:
            continue
        near = difflib.get_close_matches(e.lower(), KNOWN_EVENTS, n=1, cutoff=0.8)
        if near:
            case = " (event names are case-sensitive)" if e.lower() == near[0] else ""
            return f"; {at}.events[{k}] is {safe_text(e)!r}, not a name motionrecon knows: {near[0]!r}?{case}"
    return ""


@dataclass(frozen=True)
class KeytimeGroup:
    """One group: the joints it drives, its sorted times (s) and their events."""

    joints: tuple[str, ...]
    times: tuple[float, ...]
    events: tuple[str, ...]

    @property
    def is_foot(self) -> bool:
        """Whether the group marks foot contacts (has strike / off events)."""
        return any(e in FOOT_EVENTS for e in self.events)

    def contact_intervals(self, duration: float) -> list[tuple[float, float]]:
        """Contact intervals ``[(start, end), ...]`` of a foot group over ``[0, duration]``.

        In contact from a strike to the next off; before the first of these if that is an
        ``off``; after the last if that is a ``strike``. Other events (``impact``) do not
        change contact. A group without strike / off has no contact.
        """
        intervals: list[tuple[float, float]] = []
        start: float | None = None
        marks = [(t, e) for t, e in zip(self.times, self.events) if e in FOOT_EVENTS]
        if marks and marks[0][1] == "off":
            start = 0.0
        for t, e in marks:
            if e == "strike":
                start = t
            elif e == "off" and start is not None:
                intervals.append((start, t))
                start = None
        if start is not None:
            intervals.append((start, duration))
        return intervals


@dataclass(frozen=True)
class Keytimes:
    """The keytime groups of one clip (reference or video)."""

    groups: Mapping[str, KeytimeGroup] = field(default_factory=dict)
    source: str | None = None  # the file it was read from, for messages

    @staticmethod
    def from_dict(data: object, source: str | None = None) -> Keytimes:
        """Parse and check the structure of a keytime document (see the module doc)."""
        where = source or "keytimes"

        def fail(message: str) -> FileFormatError:
            return FileFormatError(f"{where}: {message}", path=source)

        if not isinstance(data, dict) or not isinstance(data.get("groups"), dict):
            raise fail('expected an object {"groups": {name: {"joints", "times", "events"}, ...}}')
        unknown = set(data) - {"groups", "comment", "source"}
        if unknown:
            raise fail(f"unknown key(s) {sorted(unknown)}; allowed: groups, comment, source")
        groups: dict[str, KeytimeGroup] = {}
        if len(data["groups"]) > MAX_FEATURE_POINTS:
            raise fail(f"{len(data['groups'])} groups; at most {MAX_FEATURE_POINTS}")
        for name, g in data["groups"].items():
            problem = name_problem(name)
            if problem:
                raise fail(f"group {safe_text(name)!r}: {problem}")
            at = f"groups.{name}"
            if not isinstance(g, dict):
                raise fail(f"{at} must be an object with joints, times and events")
            missing = {"joints", "times", "events"} - set(g)
            if missing:
                raise fail(f"{at} lacks {sorted(missing)}")
            joints, times, events = g["joints"], g["times"], g["events"]
            if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints) or not joints:
                raise fail(f"{at}.joints must be a non-empty list of joint names")
            for k, j in enumerate(joints):
                problem = name_problem(j)
                if problem:
                    raise fail(f"{at}.joints[{k}] ({safe_text(j)!r}): {problem}")
            if len(set(joints)) != len(joints):
                raise fail(f"{at}.joints lists a joint twice")
            if not isinstance(times, list) or not all(is_json_number(t) and abs(t) <= MAX_SECONDS
                                                      for t in times):
                raise fail(f"{at}.times must be a list of finite numbers of seconds (at most "
                           f"{MAX_SECONDS:g})")
            times = [float(t) for t in times]
            if not isinstance(events, list) or not all(isinstance(e, str) and e for e in events):
                raise fail(f"{at}.events must be a list of event names")
            for k, e in enumerate(events):
                problem = name_problem(e)
                if problem:
                    raise fail(f"{at}.events[{k}] ({safe_text(e)!r}): {problem}")
            if len(times) != len(events):
                raise fail(f"{at} has {len(times)} times but {len(events)} events; give one event per time")
            for k, t in enumerate(times):
                if not math.isfinite(t):
                    raise fail(f"{at}.times[{k}] is not a finite number")
                if k > 0 and not t > times[k - 1]:
                    raise fail(f"{at}.times[{k}] = {t} s is not after times[{k - 1}] = {times[k - 1]} s; "
                               "keytimes must be strictly increasing within a group")
            contacts = [(k, e) for k, e in enumerate(events) if e in FOOT_EVENTS]
            for (j, a), (k, b) in zip(contacts, contacts[1:]):
                if a == b:
                    raise fail(f"{at}.events[{k}] is a second '{b}' in a row; a foot alternates strike and "
                               "off" + _typo_hint(at, events, j + 1, k - 1))
            groups[name] = KeytimeGroup(tuple(joints), tuple(float(t) for t in times), tuple(events))
        joint_owner: dict[str, str] = {}
        for name, g in groups.items():
            for j in g.joints:
                if j in joint_owner:
                    raise fail(f"joint {j!r} is in groups {joint_owner[j]!r} and {name!r}; "
                               "a joint follows one group's warp")
                joint_owner[j] = name
        return Keytimes(groups, source)

    def to_dict(self) -> dict:
        return {"groups": {name: {"joints": list(g.joints), "times": [float(t) for t in g.times],
                                  "events": list(g.events)} for name, g in self.groups.items()}}

    def validate(self, skeleton: _core.Skeleton | None = None, duration: float | None = None) -> None:
        """Check the joint names against ``skeleton`` and the times against ``[0, duration]`` (s)."""
        where = self.source or "keytimes"
        for name, g in self.groups.items():
            if skeleton is not None:
                names = set(skeleton.joint_names)
                for j in g.joints:
                    if j not in names:
                        raise InvalidArgumentError(
                            f"{where}: groups.{name}.joints names {j!r}, which is not a joint of the "
                            f"skeleton (joints: {', '.join(skeleton.joint_names)})")
            if duration is not None:
                for k, t in enumerate(g.times):
                    if t < 0.0 or t > duration + 1e-9:
                        raise InvalidArgumentError(
                            f"{where}: groups.{name}.times[{k}] = {t} s is outside the clip [0, "
                            f"{duration:.6g}] s")

    def window(self, start: float, end: float) -> Keytimes:
        """The keytimes inside ``[start, end]`` (s), shifted to start at 0 (a part of the clip)."""
        if not (math.isfinite(start) and math.isfinite(end) and start <= end):
            raise InvalidArgumentError(f"Keytimes.window({start}, {end}): give a start <= end, in seconds")
        groups = {}
        for name, g in self.groups.items():
            keep = [(t - start, e) for t, e in zip(g.times, g.events) if start <= t <= end]
            groups[name] = KeytimeGroup(g.joints, tuple(t for t, _ in keep), tuple(e for _, e in keep))
        return Keytimes(groups, self.source)


@dataclass(frozen=True)
class ClipPart:
    """A part of a clip with its keytimes, as :func:`clip_part` cuts it."""

    motion: _core.Motion  # the kept frames
    keytimes: Keytimes  # the events inside them, in the part's own time (0 = its first frame)
    start: float  # s, where the part's first frame is in the clip
    end: float  # s, where its last frame is


def clip_part(motion: _core.Motion, keytimes: Keytimes, start: float, end: float) -> ClipPart:
    """The part of a reference clip from ``start`` to ``end`` (s) with its keytimes.

    The range is rounded to whole frames (``end`` may exceed the clip's last frame by half a
    frame: printed durations are rounded), and the keytimes follow the frames actually kept:
    the events inside them, shifted so that the part starts at 0. This is what
    ``motionrecon reconstruct --reference-range START:END`` does; give the result's motion
    and keytimes to :func:`motionrecon.reconstruct`.
    """
    if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
        raise InvalidArgumentError(f"clip part {start}:{end} s: expected 0 <= start < end, in seconds")
    if end > motion.duration + 0.5 * motion.frame_time:
        raise InvalidArgumentError(f"clip part {start:g}:{end:g} s: the clip lasts only "
                                   f"{motion.duration:.6g} s")
    i0 = round(start * motion.fps)
    i1 = min(motion.num_frames, round(end * motion.fps) + 1)
    if i1 - i0 < 2:
        raise InvalidArgumentError(f"clip part {start:g}:{end:g} s: fewer than 2 frames of the clip "
                                   f"at {motion.fps:g} fps")
    a, b = i0 * motion.frame_time, (i1 - 1) * motion.frame_time
    # A tolerance of 1e-9 s at the end: the last kept frame's time is a product of rounding.
    return ClipPart(motion.slice(i0, i1), keytimes.window(a, b + 1e-9), a, b)


def _same_events(reference: Keytimes, video: Keytimes) -> bool:
    return set(reference.groups) == set(video.groups) and all(
        g.events == video.groups[name].events for name, g in reference.groups.items())


def _mirror_hint(reference: Keytimes, video: Keytimes) -> str:
    """A hint when the reference's events match the video's with left and right exchanged."""
    from .mirror import mirror_keytimes

    try:
        mirrored = mirror_keytimes(reference)
    except InvalidArgumentError:
        return ""
    if not _same_events(mirrored, video):
        return ""
    if (reference.source or "").endswith(" (mirrored)"):
        return ("; with left and right exchanged they match: the reference is mirrored and the video "
                "is not, so drop --mirror-reference")
    return ("; with left and right exchanged they match: the video shows the motion the other way "
            "round, so mirror the reference (--mirror-reference; in Python motionrecon.mirror's "
            "mirror_motion and mirror_keytimes)")


def paired_groups(reference: Keytimes, video: Keytimes) -> tuple[Keytimes, Keytimes]:
    """Both sides without the groups that have no events and that the other side lacks: a group
    without events constrains nothing (its joints follow the all-groups map either way), so a
    side-car's empty ``flight`` group pairs with keytimes that have none."""
    def keep(k: Keytimes, other: Keytimes) -> Keytimes:
        groups = {n: g for n, g in k.groups.items() if g.events or n in other.groups}
        return k if len(groups) == len(k.groups) else Keytimes(groups, k.source)

    return keep(reference, video), keep(video, reference)


def more_events(reference: Keytimes, video: Keytimes) -> bool:
    """Whether some group of the video's (paired as :func:`paired_groups` pairs them) marks more
    events than the reference's same group: what looping a repeating reference can meet
    (motionrecon.cycle.loop_to_events)."""
    ours, theirs = paired_groups(reference, video)
    return any(n in ours.groups and len(g.events) > len(ours.groups[n].events)
               for n, g in theirs.groups.items())


def check_keytime_pair(reference: Keytimes, video: Keytimes) -> None:
    """Raise unless both sides have the same groups with the same events in the same order (a
    group without events that the other side lacks counts as absent: paired_groups)."""
    reference, video = paired_groups(reference, video)
    a, b = set(reference.groups), set(video.groups)
    ra, vb = reference.source or "reference keytimes", video.source or "video keytimes"
    if a != b:
        raise InvalidArgumentError(
            f"keytime groups differ: only in {ra}: {sorted(a - b)}, only in {vb}: {sorted(b - a)}; "
            "both sides must mark the same groups" + _mirror_hint(reference, video))
    for name in sorted(a):
        er, ev = reference.groups[name].events, video.groups[name].events
        if er != ev:
            raise InvalidArgumentError(
                f"group {name!r} has events {list(er)} in {ra} but {list(ev)} in {vb}; "
                "both sides must list the same events in the same order" + _mirror_hint(reference, video))


def missing_foot_name(skeleton: _core.Skeleton, feet: Mapping[str, Mapping[str, Sequence[str]]],
                      only: Sequence[str] | None = None) -> tuple[str, str, str] | None:
    """The first (foot, "point" or "joint", name) of ``feet`` (of the feet in ``only``, if given)
    that ``skeleton`` lacks, or None."""
    for foot, spec in feet.items():
        if only is not None and foot not in only:
            continue
        for kind, have in (("point", skeleton.point_names), ("joint", skeleton.joint_names)):
            for name in spec.get(kind + "s", ()):
                if name not in have:
                    return foot, kind, name
    return None


def load_feet(path: PathLike,
              skeleton: _core.Skeleton | None = None) -> dict[str, dict[str, tuple[str, ...]]]:
    """Read a feet file for a rig other than CMU's: ``{"left_foot": {"points": [...], "joints":
    [...]}, ...}``, like :data:`CMU_FEET` (the points that touch the ground; the leg joints, hip
    to toe, that a foot's keytime group drives and the root stage may bend). With ``skeleton``,
    every name must be one of its points / joints."""
    p = os.fspath(path)

    def _feet_error(where: str, message: str) -> FileFormatError:
        return FileFormatError(f"{where}: {message}", path=where)

    raw = read_json(p, "feet file")
    if not isinstance(raw, dict) or not raw:
        raise _feet_error(p, 'a feet file is a JSON object of feet, e.g. {"left_foot": {"points": '
                             '["LeftFoot", "LeftToeBase"], "joints": ["LeftUpLeg", "LeftLeg", '
                             '"LeftFoot"]}, "right_foot": {...}}')
    feet: dict[str, dict[str, tuple[str, ...]]] = {}
    for foot, spec in raw.items():
        if not isinstance(spec, dict) or set(spec) != {"points", "joints"}:
            raise _feet_error(p, f"foot {safe_text(foot)!r}: give exactly \"points\" and "
                                 "\"joints\", each a list of names")
        out = {}
        for key in ("points", "joints"):
            names = spec[key]
            if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
                raise _feet_error(p, f"foot {safe_text(foot)!r}: {key!r} must be a non-empty list of "
                                     "names")
            out[key] = tuple(names)
        feet[str(foot)] = out
    missing = None if skeleton is None else missing_foot_name(skeleton, feet)
    if missing:
        foot, kind, name = missing
        have = skeleton.point_names if kind == "point" else skeleton.joint_names
        raise _feet_error(p, f"foot {safe_text(foot)!r}: {kind} {safe_text(name)!r} is not in the "
                             f"skeleton (its {kind}s: {', '.join(have[:8])}, ...)")
    return feet


def load_keytimes(path: PathLike, skeleton: _core.Skeleton | None = None,
                  duration: float | None = None) -> Keytimes:
    """Read a keytime JSON file; with ``skeleton`` / ``duration``, also check names and times."""
    p = os.fspath(path)
    k = Keytimes.from_dict(read_json(p, "keytime file"), source=p)
    k.validate(skeleton, duration)
    return k


def save_keytimes(keytimes: Keytimes, path: PathLike) -> None:
    """Write ``keytimes`` as JSON, replacing ``path`` atomically."""
    atomic_write_text(os.fspath(path), json.dumps(keytimes.to_dict(), indent=2) + "\n")


def _clean(mask: np.ndarray, min_run: int, min_gap: int) -> np.ndarray:
    """Fill gaps shorter than min_gap frames inside contact, then drop contacts shorter than min_run."""
    m = mask.copy()

    def runs(values: np.ndarray, value: bool) -> list[tuple[int, int]]:
        out, start = [], None
        for i, v in enumerate(values):
            if v == value and start is None:
                start = i
            elif v != value and start is not None:
                out.append((start, i))
                start = None
        if start is not None:
            out.append((start, len(values)))
        return out

    for a, b in runs(m, False):
        # Short gaps inside a contact, and at the clip's ends next to one (the
        # one-sided speed estimate there is unreliable), are contact.
        if b - a < min_gap and (a > 0 or b < len(m)):
            m[a:b] = True
    for a, b in runs(m, True):
        if b - a < min_run:
            m[a:b] = False
    return m


def detect_foot_contacts(motion: _core.Motion, feet: Mapping[str, Mapping[str, Sequence[str]]] = CMU_FEET,
                         height: float = 0.05, speed: float = 0.5, min_contact: float = 0.1,
                         min_gap: float = 0.05) -> dict[str, np.ndarray]:
    """Per frame, whether each foot is on the ground.

    A foot point is *low* when it is within ``height`` metres of its own lowest height in the
    clip (2nd percentile: the clip's ground, which need not be y = 0) and *slow* when its
    horizontal speed is under ``speed`` m/s (central differences); a foot is in contact when
    one of its points is both. Gaps shorter than ``min_gap`` seconds inside a contact are
    filled and contacts shorter than ``min_contact`` seconds dropped.

    Returns ``{group: bool array (F,)}``.
    """
    return _contacts(motion, _core.forward_kinematics_motion(motion), feet, height, speed, min_contact,
                     min_gap)


def _contacts(motion: _core.Motion, positions: np.ndarray, feet: Mapping[str, Mapping[str, Sequence[str]]],
              height: float = 0.05, speed: float = 0.5, min_contact: float = 0.1,
              min_gap: float = 0.05) -> dict[str, np.ndarray]:
    """detect_foot_contacts with the motion's points (F, P, 3) already computed."""
    s = motion.skeleton
    points = {name: [s.point_index(p) for p in spec["points"]] for name, spec in feet.items()}
    every = sorted({i for idx in points.values() for i in idx})
    pos = positions[:, every]
    where = {i: k for k, i in enumerate(every)}
    dt = motion.frame_time
    vel = (np.gradient(pos[:, :, [0, 2]], dt, axis=0) if motion.num_frames > 1
           else np.zeros_like(pos[:, :, :2]))
    horizontal_speed = np.linalg.norm(vel, axis=2)
    out: dict[str, np.ndarray] = {}
    for name, idx in points.items():
        cols = [where[i] for i in idx]
        y = pos[:, cols, 1]
        floor = np.percentile(y, 2, axis=0)
        low = y - floor < height
        slow = horizontal_speed[:, cols] < speed
        contact = np.any(low & slow, axis=1)
        out[name] = _clean(contact, max(1, round(min_contact / dt)), max(1, round(min_gap / dt)))
    return out


def _transitions(mask: np.ndarray, dt: float, rise: str, fall: str) -> tuple[list[float], list[str]]:
    """Times (s) and names of the frames where ``mask`` turns on (``rise``) and off (``fall``)."""
    times, events = [], []
    for f in range(1, len(mask)):
        if mask[f] != mask[f - 1]:
            times.append(f * dt)
            events.append(rise if mask[f] else fall)
    return times, events


def detect_keytimes(motion: _core.Motion, feet: Mapping[str, Mapping[str, Sequence[str]]] = CMU_FEET,
                    impact: bool = False, flights: bool = False, **contact_options: float) -> Keytimes:
    """Keytimes of a motion-capture clip from its foot contacts (:func:`detect_foot_contacts`).

    Each foot group gets a ``strike`` at the first frame of every contact and an ``off`` at
    the first frame after it (none at the clip's ends). With ``impact`` (kicks), the kicking
    foot's group also gets one ``impact``: the frame where a foot point moves fastest while
    its foot is off the ground; the kicking foot is the one with the fastest such point.
    With ``flights`` (jumps), a group ``flight`` driving the joints of no foot group (trunk,
    head, arms) gets a ``takeoff`` / ``landing`` pair around every interval with neither
    foot on the ground (and there is no such group when there is no such interval).
    """
    if motion.num_frames < 2:
        raise InvalidArgumentError("detect_keytimes: the clip has fewer than 2 frames; contacts need motion")
    positions = _core.forward_kinematics_motion(motion)
    contacts = _contacts(motion, positions, feet, **contact_options)
    dt = motion.frame_time
    groups: dict[str, dict] = {}
    for name, mask in contacts.items():
        times, events = _transitions(mask, dt, "strike", "off")
        groups[name] = {"joints": list(feet[name]["joints"]), "times": times, "events": events}
    if flights:
        airborne = ~np.any(np.stack(list(contacts.values())), axis=0)
        times, events = _transitions(airborne, dt, "takeoff", "landing")
        # A flight group drives the trunk and arms: the joints of no foot group. (None without a
        # flight: an empty group would be one the video's keytimes must mark too.)
        used = {j for spec in feet.values() for j in spec["joints"]}
        trunk = [j for j in motion.skeleton.joint_names if j not in used]
        if events:
            groups["flight"] = {"joints": trunk, "times": times, "events": events}
    if impact:
        s = motion.skeleton
        best = (-1.0, None, 0)
        for name, spec in feet.items():
            pos = positions[:, [s.point_index(p) for p in spec["points"]]]
            v = np.linalg.norm(np.gradient(pos, dt, axis=0), axis=2).max(axis=1)
            v[contacts[name]] = 0.0
            edge = max(1, round(0.1 / dt))  # one-sided speeds at the clip's ends are unreliable
            v[:edge] = v[-edge:] = 0.0
            f = int(np.argmax(v))
            if v[f] > 0.0 and v[f] > best[0]:  # no swing (v all 0): no impact
                best = (float(v[f]), name, f)
        if best[1] is not None:
            g = groups[best[1]]
            pairs = sorted(zip(g["times"] + [best[2] * dt], g["events"] + ["impact"]))
            # The impact joins the kicking foot's group (its timing is that foot's).
            g["times"], g["events"] = [p[0] for p in pairs], [p[1] for p in pairs]
    return Keytimes.from_dict({"groups": groups}, source=None)
