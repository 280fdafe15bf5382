"""A motion library: clips with keytimes, ranked against a video (the paper's reference
selection, made automatic).

A library is a folder of BVH clips, each with its side-car keytimes ``NAME.keytimes.json``
(made by :func:`motionrecon.keytimes.detect_keytimes` — foot strikes and offs, take-offs and
landings — where a clip has none; ``motionrecon library index`` writes them). Ranking aligns
every clip to the video (:func:`motionrecon.align.align_reference`: camera-only fits of every
pairing of a video frame and a clip time, then dynamic time warping) and orders the clips by
the alignment's mean pair cost. The best clip's matched part and the video keytimes carried
over from it are what ``reconstruct`` needs; docs/align.md says how well that works.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ._core import Motion
from ._io import atomic_write_text
from .align import Alignment, align_reference
from .errors import InvalidArgumentError, MotionreconError
from .features import Features
from .keytimes import CMU_FEET, Keytimes, detect_keytimes, save_keytimes
from .profiles import load_rig, load_rig_keytimes

__all__ = ["INDEX_NAME", "MIRRORED", "LibraryClip", "MotionLibrary", "Ranked"]

#: The index file ``motionrecon library index`` writes into the library's folder.
INDEX_NAME = "library.json"
#: What :meth:`MotionLibrary.with_mirrors` appends to a mirrored clip's name.
MIRRORED = " (mirrored)"


@dataclass(frozen=True)
class LibraryClip:
    """One clip: its name (the file's stem), file, motion and keytimes; ``detected`` when the
    keytimes were made by the contact detector rather than read from a side-car."""

    name: str
    path: str
    motion: Motion
    keytimes: Keytimes
    detected: bool = False
    profile: object = None  # its skeleton profile (profiles.SkeletonProfile), or None
    mirrored: bool = False  # the mirror image of the file's motion (MotionLibrary.with_mirrors)


@dataclass(frozen=True)
class Ranked:
    """A clip's alignment to the video (None with ``reason`` when it cannot be aligned)."""

    clip: LibraryClip
    alignment: Alignment | None
    reason: str = ""

    @property
    def score(self) -> float:
        return self.alignment.score if self.alignment is not None else math.inf


class MotionLibrary:
    """Clips to choose a reference from (:meth:`from_directory`, :meth:`rank`)."""

    def __init__(self, clips: Sequence[LibraryClip]) -> None:
        if not clips:
            raise InvalidArgumentError("MotionLibrary: no clips")
        names = [c.name for c in clips]
        if len(set(names)) != len(names):
            raise InvalidArgumentError(f"MotionLibrary: clip names repeat: {sorted(names)}")
        self.clips = tuple(clips)
        self.without_mirror: tuple[tuple[str, str], ...] = ()  # (with_mirrors: the clips it could not mirror)

    def clip(self, name: str) -> LibraryClip:
        for c in self.clips:
            if c.name == name:
                return c
        raise InvalidArgumentError(f"the library has no clip {name!r} (clips: "
                                   f"{', '.join(c.name for c in self.clips)})")

    @classmethod
    def from_directory(cls, path: str | os.PathLike[str], scale: float | str = "auto",
                       detect_missing: bool = True, profile=None) -> MotionLibrary:
        """Every ``*.bvh`` in the folder (not its subfolders), in name order, with its side-car
        keytimes; a clip without one gets detected keytimes (``detect_missing``) or is an error.
        Each clip gets the skeleton profile ``profile`` (a profiles.SkeletonProfile, checked
        against it), or else the shipped one its joint names fit."""
        folder = Path(path)
        if not folder.is_dir():
            raise InvalidArgumentError(f"{folder}: not a folder (a motion library is a folder of BVH clips)")
        files = sorted(folder.glob("*.bvh"))
        if not files:
            raise InvalidArgumentError(f"{folder}: no .bvh files; a motion library is a folder of BVH clips")
        clips = []
        for f in files:
            # A rig a skeleton profile fits is read in its unit and up axis and gets its DOF map,
            # masses and feet (motionrecon.profiles).
            motion, rig = load_rig(f, scale, profile)
            side_car = f.with_suffix(".keytimes.json")
            if side_car.exists():  # (its groups may name CMU joints: mapped through the profile)
                keys, detected = load_rig_keytimes(side_car, motion.skeleton, rig, motion.duration), False
            elif detect_missing:
                try:
                    feet = rig.feet if rig is not None else CMU_FEET
                    keys, detected = detect_keytimes(motion, feet, flights=True), True
                except MotionreconError as e:
                    raise InvalidArgumentError(f"{f}: no keytime side-car {side_car.name}, and the contact "
                                               f"detector cannot make one ({e}); write the side-car by "
                                               "hand") from None
            else:
                raise InvalidArgumentError(f"{f}: no keytime side-car {side_car.name}; run 'motionrecon "
                                           "library index'")
            clips.append(LibraryClip(f.stem, str(f), motion, keys, detected, rig))
        return cls(clips)

    def index(self, folder: str | os.PathLike[str]) -> dict:
        """Write the detected side-cars and ``library.json`` (each clip's file, frames, rate,
        duration, skeleton size, keytime groups and events, and its cycle where it repeats:
        motionrecon.cycle, what the alignment loops for a longer video) into ``folder``; returns
        the index."""
        from .cycle import find_cycle

        entries = []
        for c in self.clips:
            if c.mirrored:  # (not a file of the folder)
                continue
            if c.detected:
                save_keytimes(c.keytimes, Path(c.path).with_suffix(".keytimes.json"))
            cycle = find_cycle(c.motion)
            entries.append({
                "name": c.name, "file": os.path.basename(c.path), "frames": c.motion.num_frames,
                "fps": c.motion.fps, "duration_s": c.motion.duration, "joints": c.motion.num_joints,
                "keytimes": os.path.basename(str(Path(c.path).with_suffix(".keytimes.json"))),
                "keytimes_detected": c.detected,
                "events": {g: list(grp.events) for g, grp in c.keytimes.groups.items()},
                "cycle_s": None if cycle is None else [cycle.start * cycle.frame_time,
                                                       cycle.end * cycle.frame_time],
                "cycle_distance_m": None if cycle is None else cycle.distance,
                "cycle_mirrored": None if cycle is None else cycle.mirrored})
        index = {"format": "motionrecon-library-1", "clips": entries}
        atomic_write_text(str(Path(folder) / INDEX_NAME), json.dumps(index, indent=2) + "\n")
        return index

    def with_mirrors(self) -> MotionLibrary:
        """This library and the mirror image of each clip (motionrecon.mirror: left and right
        exchanged, so a right-footed kick gives a left-footed one), named ``NAME (mirrored)``,
        after it; a clip whose skeleton has no mirror image (one side named without the other)
        has none: ``without_mirror`` lists those (name, why)."""
        from .mirror import mirror_keytimes, mirror_motion

        clips, without = [], []
        have = {c.name for c in self.clips}
        for c in self.clips:
            clips.append(c)
            if c.mirrored or f"{c.name}{MIRRORED}" in have:
                continue
            try:
                motion, keys = mirror_motion(c.motion), mirror_keytimes(c.keytimes)
            except InvalidArgumentError as e:
                without.append((c.name, str(e)))
                continue
            clips.append(LibraryClip(f"{c.name}{MIRRORED}", c.path, motion, keys, c.detected, c.profile,
                                     mirrored=True))
        out = MotionLibrary(clips)
        out.without_mirror = tuple(without)
        return out

    def rank(self, features: Features, *, max_fps: float = 30.0, num_threads: int = 0,
             exclude: Mapping[str, tuple[float, float]] | None = None) -> list[Ranked]:
        """Every clip aligned to the video, best (lowest score) first; clips that cannot be
        aligned (a skeleton without the features' points, too short) last, with the reason.
        ``exclude`` maps a clip name to a (start, end) span it must not use (leave-one-out)."""
        exclude = exclude or {}
        out = []
        for c in self.clips:
            try:
                a = align_reference(c.motion, c.keytimes, features, max_fps=max_fps, num_threads=num_threads,
                                    exclude=exclude.get(c.name), profile=c.profile)
                out.append(Ranked(c, a))
            except MotionreconError as e:
                out.append(Ranked(c, None, str(e)))
        return sorted(out, key=lambda r: r.score)
