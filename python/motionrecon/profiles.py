"""Skeleton profiles: what the pipeline needs to know about a rig family, in one small file.

The pipeline's defaults speak the CMU skeleton's names: the 17 feature points, the feet
(contact points and leg joints), the paper's 40-DOF map, de Leva's segment masses and the
detectors' virtual points. A profile says which of a rig's points each of those CMU names is,
and how the rig's file is read (unit, up axis). With it, any rig the profile fits runs the
whole pipeline: ``profile.apply(motion)`` gives it the DOF map and the masses,
``profile.feature_points`` and ``profile.feet`` the names ``synthesize_features`` and
``ReconstructOptions.feet`` take.

A profile file (docs/skeletons.md)::

    {"format": "motionrecon.skeleton_profile/1", "name": "mixamo", "about": "...",
     "unit": "auto", "up_axis": "auto",
     "names": {"Hips": "mixamorig:Hips", "LeftUpLeg": "mixamorig:LeftUpLeg", ...,
               "LHipJoint": null},
     "dof": {"Hips": "ball", "LeftLeg": "hinge", ...} | "skeleton",
     "segment_masses": "de_leva" | null}

``names`` maps CMU point names to the rig's (``null``: the rig has none, allowed for the
optional ones); ``dof`` gives the DOF of the CMU joints it names (``"ball"``: 3, ``"hinge"``:
1 about the axis across the bone and the body's facing direction, or a list of unit axes in
the joint's frame), every other joint fixed, the root translating; ``"skeleton"`` keeps the
DOF map the reader gave. Shipped profiles (``data/profiles``): CMU, Mixamo, Bandai-Namco and
LAFAN1; :func:`choose_profile` picks the one a skeleton fits.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Union

import numpy as np

from . import _core
from ._io import atomic_write_text, package_data, read_json, safe_text
from .bvh import UNITS
from .errors import FileFormatError, InvalidArgumentError
from .features import CMU_FEATURE_POINTS
from .keytimes import CMU_FEET

__all__ = ["FORMAT", "REQUIRED_NAMES", "SkeletonProfile", "choose_profile", "init_profile", "load_profile",
           "load_rig", "load_rig_keytimes", "shipped_profiles"]

PathLike = Union[str, "os.PathLike[str]"]
FORMAT = "motionrecon.skeleton_profile/1"

# The CMU names a profile may map, by what uses them.
_MASS_POINTS = ("Head", "Head_End", "Neck", "Spine", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase_End",
                "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1", "RightUpLeg",
                "RightLeg", "RightFoot", "RightToeBase_End", "RightArm", "RightForeArm", "RightHand",
                "RightFingerBase", "RightHandIndex1")
_OPTIONAL = ("LHipJoint", "RHipJoint")  # a leg's first joint in CMU's files; most rigs have none
#: The CMU names every profile must give a point for: the feature points, the feet, the
#: torso the virtual points need.
REQUIRED_NAMES: tuple[str, ...] = tuple(dict.fromkeys(
    CMU_FEATURE_POINTS + tuple(n for f in CMU_FEET.values() for k in ("points", "joints") for n in f[k]
                            if n not in _OPTIONAL) + ("LowerBack", "Spine", "Spine1", "Head_End")))
KNOWN_NAMES: tuple[str, ...] = tuple(dict.fromkeys(REQUIRED_NAMES + _OPTIONAL + _MASS_POINTS))
# The bone a hinge turns across: from the joint to this CMU point.
_HINGE_CHILD = {"LeftLeg": "LeftFoot", "RightLeg": "RightFoot", "LeftForeArm": "LeftHand",
                "RightForeArm": "RightHand"}


@dataclass(frozen=True)
class SkeletonProfile:
    """A rig family's names for the CMU points, its DOF, its masses and how its files read."""

    name: str
    names: Mapping[str, str | None]
    dof: Mapping[str, Any] | str = "skeleton"
    unit: float | None = None  # metres per file unit; None: inferred by the reader
    up_axis: str = "auto"
    segment_masses: bool = True
    about: str = ""
    source: str = ""  # the file it was read from
    todo: tuple[str, ...] = field(default=())  # CMU names `init_profile` could not place

    # --- names
    def point(self, cmu_name: str) -> str | None:
        """The rig's point for a CMU point name (None when the rig has none)."""
        return self.names.get(cmu_name, None)

    @property
    def feature_points(self) -> tuple[str, ...]:
        """The rig's names of the 17 points a detector marks (features.CMU_FEATURE_POINTS)."""
        return tuple(self._required(n) for n in CMU_FEATURE_POINTS)

    @property
    def feet(self) -> dict[str, dict[str, tuple[str, ...]]]:
        """The feet in the rig's names (keytimes.CMU_FEET), a leg's optional joints left out."""
        return {foot: {k: tuple(self.point(n) for n in spec[k] if self.point(n))
                       for k in ("points", "joints")} for foot, spec in CMU_FEET.items()}

    def translate(self, cmu_names: Mapping[str, str]) -> dict[str, str]:
        """A map onto CMU names (a detector's keypoint -> a CMU point) onto the rig's points;
        a CMU name the profile does not give stays as it is."""
        return {k: (self.point(v) or v) for k, v in cmu_names.items()}

    def translate_keytimes(self, keytimes, skeleton: _core.Skeleton):
        """Keytimes whose groups name CMU joints (as a video's keytimes written for the CMU
        skeleton do), with those joints named as the rig's. A group that names only the rig's
        joints stays as it is; in any other, every CMU name is translated (one the rig lacks,
        LHipJoint, is left out) and other names stay (the keytimes' check names them). Two
        joints of a group landing on one of the rig's is an error naming the group."""
        from .keytimes import KeytimeGroup, Keytimes

        have = set(skeleton.joint_names)
        groups = {}
        for name, g in keytimes.groups.items():
            joints = list(g.joints)
            if not set(joints) <= have:
                joints = [self.names[j] if j in self.names else j for j in joints]
                joints = [j for j in joints if j]
            if len(set(joints)) != len(joints):
                raise InvalidArgumentError(
                    f"{keytimes.source or 'keytimes'}: group {name!r}: its joints {', '.join(g.joints)} name "
                    f"one of the rig's joints twice through profile {self.label}; name the rig's joints in "
                    "the file")
            groups[name] = KeytimeGroup(tuple(joints), g.times, g.events)
        return Keytimes(groups, keytimes.source)

    def _required(self, cmu_name: str) -> str:
        rig = self.point(cmu_name)
        if not rig:
            raise InvalidArgumentError(f"profile {self.label}: gives no point for the CMU point "
                                       f"{cmu_name!r}; add it to \"names\"")
        return rig

    @property
    def identity(self) -> bool:
        """Whether the profile changes nothing on a skeleton that has its names: every name its
        own, the reader's DOF map (the CMU profile)."""
        return self.dof == "skeleton" and all(k == v for k, v in self.names.items() if v)

    @property
    def label(self) -> str:
        return f"{self.name!r}" + (f" ({self.source})" if self.source else "")

    # --- fitting a skeleton
    def missing(self, skeleton: _core.Skeleton) -> list[tuple[str, str | None]]:
        """(CMU name, the rig name the profile gives or None) for every required point the
        skeleton lacks."""
        have = set(skeleton.point_names)
        out = []
        for n in REQUIRED_NAMES:
            rig = self.point(n)
            if rig is None or rig not in have:
                out.append((n, rig))
        return out

    def fits(self, skeleton: _core.Skeleton) -> bool:
        return not self.missing(skeleton)

    def check(self, skeleton: _core.Skeleton, what: str = "the skeleton") -> None:
        """Raise InvalidArgumentError naming the profile, the first point it lacks and the fix."""
        missing = self.missing(skeleton)
        if missing:
            cmu, rig = missing[0]
            names = skeleton.point_names
            got = f"names it {rig!r}, which {what} lacks" if rig else "gives it no name"
            raise InvalidArgumentError(
                f"profile {self.label} does not fit {what}: it {got} (the CMU point {cmu!r}"
                f"{f'; {len(missing) - 1} more' if len(missing) > 1 else ''}). The skeleton's points: "
                f"{', '.join(names[:10])}{', ...' if len(names) > 10 else ''}. Give the profile that "
                "names this rig (--profile FILE; `motionrecon profile init CLIP.bvh` writes a start)")

    # --- what it gives a skeleton
    def dof_map(self, skeleton: _core.Skeleton) -> _core.DofMap:
        """The profile's DOF map on ``skeleton`` (its own when ``dof`` is "skeleton")."""
        if self.dof == "skeleton":
            return skeleton.dof_map
        rest = skeleton.rest_positions()
        up = np.array([0.0, 1.0, 0.0])
        left = rest[skeleton.point_index(self._required("LeftUpLeg"))] - \
            rest[skeleton.point_index(self._required("RightUpLeg"))]
        facing = np.cross(left, up)
        if not np.linalg.norm(facing) > 1e-9:
            raise InvalidArgumentError(f"profile {self.label}: the hips are one above the other in the rest "
                                       "pose; give the hinge axes in \"dof\" as lists of axes")
        facing /= np.linalg.norm(facing)
        axes: list[Any] = [None] * skeleton.num_joints
        for cmu, kind in self.dof.items():
            joint = skeleton.joint_index(self._required(cmu))
            if kind == "ball":
                axes[joint] = np.eye(3)
            elif kind == "hinge":
                child = _HINGE_CHILD.get(cmu)
                if child:
                    end = rest[skeleton.point_index(self._required(child))]
                else:
                    kids = [j for j in range(skeleton.num_joints) if skeleton.parents[j] == joint]
                    if not kids:
                        raise InvalidArgumentError(f"profile {self.label}: hinge {cmu!r} has no child "
                                                   "joint to take its bone from; give its axis")
                    end = rest[kids[0]]
                bone = end - rest[joint]
                axis = np.cross(bone, facing)
                # (A bone within ~10 degrees of the facing direction: the rule has no axis.)
                if not np.linalg.norm(axis) > 0.17 * np.linalg.norm(bone):
                    raise InvalidArgumentError(f"profile {self.label}: hinge {cmu!r} points along the body's "
                                               "facing direction in the rest pose; give its axis")
                axes[joint] = (axis / np.linalg.norm(axis))[None, :]
            else:
                axes[joint] = np.asarray(kind, dtype=float).reshape(-1, 3)
        return _core.DofMap(True, axes)

    def apply(self, motion_or_skeleton):
        """The motion (or skeleton) with the profile's DOF map and, when the rig has every point
        of de Leva's table, its segment masses. A skeleton the profile does not fit raises."""
        motion = motion_or_skeleton if isinstance(motion_or_skeleton, _core.Motion) else None
        skeleton = motion.skeleton if motion is not None else motion_or_skeleton
        self.check(skeleton)
        s = skeleton if self.dof == "skeleton" else skeleton.with_dof_map(self.dof_map(skeleton))
        if self.segment_masses and not s.segment_masses:
            try:
                s = s.with_de_leva_masses({k: v for k, v in self.names.items() if v})
            except InvalidArgumentError:
                pass  # a rig without fingers, say: no centre of gravity (flights are then refused)
        if motion is None:
            return s
        return _core.Motion(s, motion.frame_time, motion.root_positions, motion.rotations)

    def to_dict(self) -> dict:
        out = {"format": FORMAT, "name": self.name, "about": self.about,
               "unit": "auto" if self.unit is None else self.unit, "up_axis": self.up_axis,
               "names": dict(self.names), "dof": self.dof if isinstance(self.dof, str) else dict(self.dof),
               "segment_masses": "de_leva" if self.segment_masses else None}
        if self.todo:
            out["todo"] = list(self.todo)
        return out

    def save(self, path: PathLike) -> None:
        atomic_write_text(os.fspath(path), json.dumps(self.to_dict(), indent=2) + "\n")


def _bad(where: str, message: str) -> FileFormatError:
    return FileFormatError(f"{where}: {message}", path=where)


def profile_from_dict(raw: Any, where: str = "<profile>") -> SkeletonProfile:
    """A profile from its JSON form; errors name ``where`` and the field."""
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise _bad(where, f'not a skeleton profile: expected an object with "format": "{FORMAT}"')
    fields = ("format", "name", "about", "unit", "up_axis", "names", "dof", "segment_masses", "todo")
    unknown = set(raw) - set(fields)
    if unknown:
        first = safe_text(sorted(unknown)[0])
        raise _bad(where, f"unknown field {first!r} (fields: {', '.join(fields[1:])})")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise _bad(where, '"name" must be a non-empty string')
    names = raw.get("names")
    if not isinstance(names, dict) or not names:
        raise _bad(where, '"names" must map CMU point names to the rig\'s ("Hips": "mixamorig:Hips", ...)')
    for k, v in names.items():
        if k not in KNOWN_NAMES:
            raise _bad(where, f'"names": {safe_text(k)!r} is not a CMU point a profile maps (they are '
                              f"{', '.join(KNOWN_NAMES)})")
        if v is not None and not (isinstance(v, str) and v):
            raise _bad(where, f'"names": {k!r} must name a point (a string) or be null')
        if v is None and k in REQUIRED_NAMES:
            raise _bad(where, f'"names": {k!r} is needed (a feature point, a foot or the torso); name '
                              "the rig's point for it")
    unit = raw.get("unit", "auto")
    if unit == "auto":
        metres = None
    elif isinstance(unit, str) and unit in UNITS:
        metres = UNITS[unit]
    elif isinstance(unit, (int, float)) and not isinstance(unit, bool) and math.isfinite(unit) and unit > 0:
        metres = float(unit)
    else:
        raise _bad(where, f'"unit" must be "auto", one of {", ".join(UNITS)} or metres per file unit > 0, '
                          f"got {safe_text(unit)!r}")
    up = raw.get("up_axis", "auto")
    if up not in ("auto", "y", "z"):
        raise _bad(where, f'"up_axis" must be "auto", "y" or "z", got {safe_text(up)!r}')
    dof = raw.get("dof", "skeleton")
    if isinstance(dof, dict):
        for k, v in dof.items():
            if not names.get(k):
                raise _bad(where, f'"dof": {safe_text(k)!r} is not one of the profile\'s "names"')
            ok = v in ("ball", "hinge") or (isinstance(v, list) and 1 <= len(v) <= 3 and all(
                isinstance(a, list) and len(a) == 3 and all(isinstance(x, (int, float)) for x in a)
                for a in v))
            if not ok:
                raise _bad(where, f'"dof": {k!r} must be "ball", "hinge" or a list of 1-3 axes [x, y, z]')
    elif dof != "skeleton":
        raise _bad(where, '"dof" must be "skeleton" (the reader\'s map) or an object of CMU joint: "ball" | '
                          '"hinge" | [[x, y, z], ...]')
    masses = raw.get("segment_masses", "de_leva")
    if masses not in ("de_leva", None):
        raise _bad(where, '"segment_masses" must be "de_leva" or null')
    todo = raw.get("todo", [])
    return SkeletonProfile(name=name, names=dict(names), dof=dof if isinstance(dof, str) else dict(dof),
                           unit=metres, up_axis=up, segment_masses=masses is not None,
                           about=str(raw.get("about", "")), source=where if where != "<profile>" else "",
                           todo=tuple(str(t) for t in todo) if isinstance(todo, list) else ())


_SHIPPED = ("cmu", "mixamo", "bandai_namco", "lafan1")


def shipped_profiles() -> dict[str, SkeletonProfile]:
    """The profiles that ship with the package, by name (the order :func:`choose_profile` tries)."""
    return dict(_shipped())


@functools.lru_cache(maxsize=1)
def _shipped() -> tuple[tuple[str, SkeletonProfile], ...]:
    folder = package_data() / "profiles"
    out = {}
    for name in _SHIPPED:
        text = (folder / f"{name}.json").read_text()
        p = profile_from_dict(json.loads(text), f"{name}.json")
        # (Read-only names: the shipped profiles are shared by every caller.)
        dof = p.dof if isinstance(p.dof, str) else MappingProxyType(dict(p.dof))
        out[name] = SkeletonProfile(**{**p.__dict__, "source": "", "names": MappingProxyType(dict(p.names)),
                                       "dof": dof})
    return tuple(out.items())


def load_profile(name_or_path: PathLike) -> SkeletonProfile:
    """A shipped profile by name ("cmu", "mixamo", "bandai_namco", "lafan1") or a profile file."""
    s = os.fspath(name_or_path)
    shipped = shipped_profiles()
    if s in shipped:
        return shipped[s]
    if not os.path.exists(s):
        raise InvalidArgumentError(f"profile {s!r}: no such file, and not a shipped profile "
                                   f"({', '.join(shipped)})")
    return profile_from_dict(read_json(s, "skeleton profile"), s)


def load_rig(path: PathLike, scale: float | str = "auto", profile: SkeletonProfile | None = None):
    """(motion, profile): a BVH clip read in its profile's unit and up axis and given the
    profile's DOF map and masses. ``profile`` None: the shipped one the joint names fit (None
    when none does; the clip is then as load_bvh reads it). A clip whose unit cannot be
    inferred from its height is read in its profile's unit when the profile gives one."""
    from .bvh import load_bvh

    def read(p: SkeletonProfile | None):
        unit = p.unit if p is not None and p.unit and scale == "auto" else scale
        return load_bvh(path, scale=unit, up_axis=p.up_axis if p is not None else "auto")

    if profile is None:
        try:
            motion = read(None)
        except FileFormatError:
            # The names may still say which rig it is, and its profile the unit.
            try:
                named = choose_profile(load_bvh(path, scale=1.0, up_axis="y").skeleton)
            except (FileFormatError, InvalidArgumentError):
                named = None
            if named is None or named.unit is None or scale != "auto":
                raise
            profile, motion = named, read(named)
        else:
            profile = choose_profile(motion.skeleton)
            if profile is not None and (profile.unit or profile.up_axis != "auto"):
                motion = read(profile)
    else:
        try:
            motion = read(profile)
        except FileFormatError:
            # A profile that does not fit the file says so, before its unit question does.
            try:
                names = load_bvh(path, scale=1.0, up_axis="y").skeleton
            except (FileFormatError, InvalidArgumentError):
                names = None
            if names is not None:
                profile.check(names, os.fspath(path))
            raise
    if profile is None:
        return motion, None
    try:
        return profile.apply(motion), profile
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"{os.fspath(path)}: {e}") from None


def load_rig_keytimes(path: PathLike, skeleton: _core.Skeleton, profile: SkeletonProfile | None,
                      duration: float | None = None):
    """A keytime file for a rig, checked against its skeleton (and ``duration``): with a profile
    that renames, groups that name CMU joints (a file written for the CMU skeleton) get the
    rig's names (SkeletonProfile.translate_keytimes)."""
    from .keytimes import load_keytimes

    if profile is None or profile.identity:
        return load_keytimes(path, skeleton, duration)
    keys = profile.translate_keytimes(load_keytimes(path), skeleton)
    keys.validate(skeleton, duration)
    return keys


def choose_profile(skeleton: _core.Skeleton) -> SkeletonProfile | None:
    """The shipped profile the skeleton fits (CMU first), or None when none does."""
    for profile in shipped_profiles().values():
        if profile.fits(skeleton):
            return profile
    return None


# --- profile init: names guessed from a rig's joint names
# Per CMU name (its side taken off): what rigs call it, most specific first.
_WORDS = {
    "Hips": ("hips", "pelvis", "root"), "UpLeg": ("upleg", "upperleg", "thigh", "femur"),
    "Leg": ("leg", "lowerleg", "knee", "shin", "calf"), "Foot": ("foot", "ankle"),
    "ToeBase": ("toebase", "toes", "toe", "ball"), "ToeBase_End": ("toe_end", "toes_end", "toebase_end"),
    "LowerBack": ("lowerback", "spine", "spine0"), "Spine": ("spine", "spine1", "chest"),
    "Spine1": ("spine1", "spine2", "upperchest", "chest"), "Neck": ("neck",), "Head": ("head",),
    "Head_End": ("headtop_end", "head_end", "headtop"), "Arm": ("arm", "upperarm"),
    "ForeArm": ("forearm", "lowerarm", "elbow"), "Hand": ("hand", "wrist"),
    "FingerBase": ("fingerbase", "hand", "wrist"), "HandIndex1": ("handindex1", "handmiddle1", "hand_end"),
}
# (Tried in this order, a point taken by an earlier name is skipped: LowerBack -> Spine and
# Spine -> Spine1 on a rig without a LowerBack.)
# CMU names that may share the rig's point with another (a rig with fewer bones).
_SHARED = ("FingerBase", "Spine1")


def _side_match(side: str, bare: str) -> re.Match | None:
    """Where ``bare`` (a point's name without a namespace) says ``side``: a leading Left / Right
    (LeftUpLeg), a leading L / R before a capital or a separator (LHipJoint, L_Foot), or a
    trailing _L / _Left at the end or before "_End" (UpperLeg_L, Toes_L_End)."""
    for pattern, flags in ((rf"^{side}(?=[A-Z_.]|$)", 0), (rf"^{side[0]}(?=[A-Z][a-z]|[_.])", 0),
                           (rf"[_.]({side}|{side[0]})(?=$|_End$)", re.I)):
        m = re.search(pattern, bare, flags)
        if m:
            return m
    return None


def _side_and_word(point: str) -> tuple[str, str]:
    """("Left" / "Right" / "", the rest of the name lower-cased) for a rig's point name:
    mixamorig:LeftUpLeg -> (Left, upleg); UpperLeg_L -> (Left, upperleg); Toes_L_End ->
    (Left, toes_end)."""
    bare = point.split(":")[-1].split("|")[-1]
    for side in ("Left", "Right"):
        m = _side_match(side, bare)
        if m:
            rest = (bare[:m.start()] + bare[m.end():]).lower()
            return side, re.sub(r"[^a-z0-9_]", "", rest).strip("_")
    return "", re.sub(r"[^a-z0-9_]", "", bare.lower()).strip("_")


def init_profile(skeleton: _core.Skeleton, name: str) -> SkeletonProfile:
    """A starting profile for ``skeleton``: each CMU point given the rig's point whose name reads
    like it (sides by Left / L / _L, words by common synonyms); what could not be placed is left
    out of ``names`` and listed in ``todo`` for the user to fill in. The DOF are the paper's."""
    by_key: dict[tuple[str, str], str] = {}
    for p in skeleton.point_names:
        by_key.setdefault(_side_and_word(p), p)
    names: dict[str, str | None] = {}
    taken: set[str] = set()
    todo = []
    for cmu in KNOWN_NAMES:
        if cmu in _OPTIONAL:
            names[cmu] = cmu if cmu in skeleton.point_names else None
            continue
        side = next((s for s in ("Left", "Right") if cmu.startswith(s)), "")
        base = cmu[len(side):]
        words = [w for w in _WORDS.get(base, (base.lower(),)) if (side, w) in by_key]
        found = next((by_key[(side, w)] for w in words if by_key[(side, w)] not in taken), None)
        if found is None and base in _SHARED and words:  # a rig with fewer bones: share one
            found = by_key[(side, words[0])]
        if found:
            names[cmu] = found
            taken.add(found)
        else:
            todo.append(cmu)
    dof = {"Hips": "ball", "LowerBack": "ball", "Neck": "ball"}
    for side in ("Left", "Right"):
        dof.update({f"{side}UpLeg": "ball", f"{side}Leg": "hinge", f"{side}Foot": "ball",
                    f"{side}Arm": "ball", f"{side}ForeArm": "hinge", f"{side}Hand": "ball"})
    return SkeletonProfile(name=name, names=names, dof={k: v for k, v in dof.items() if names.get(k)},
                           about="written by `motionrecon profile init`; check every name", todo=tuple(todo))
