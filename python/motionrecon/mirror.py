"""Mirror images of clips: a left-footed kick from a right-footed one.

A clip shows a motion done one way round: a kick with the right foot, a hop that leads with
the left leg. Its mirror image, the motion reflected in a vertical plane with left and right
exchanged, is the same motion done the other way round, and as good a reference for a video
of it. The reconstruction itself never mirrors anything: give it the mirrored clip
(:func:`mirror_motion`, :meth:`motionrecon.MotionLibrary.with_mirrors`, ``--mirror-reference``
and ``--mirrored`` on the command line).

The reflection is M = diag(-1, 1, 1) (x -> -x; any vertical plane would do, the camera is
unknown). Points p -> M p; a rotation R -> M R M, which is a rotation again (about M a, by the
opposite angle), as a quaternion (w, x, y, z) -> (w, x, -y, -z). Joint j of the mirror takes
its partner's (the joint of the other side, or itself) offset and local rotation, reflected:
FK then gives M R_0 M ... M R_k M M o_k = M (R_0 ... R_k o_k), every point the reflection of
its partner's. A rotation about a DOF axis a becomes one about M a by the opposite angle:
where the partner's axis is the mirror image of the joint's (the shipped DOF maps: x axes, and
CMU's tilted knee hinges, mirrored between the sides) a hinge stays a hinge of the map.

Partners are found by name: Left <-> Right (any case), a leading L_ / R_ (l_, L.), a
trailing _L / _R, .L / .R, _l / _r (before an _End too), and an L / R before a capital at the
start or after a namespace (CMU's LHipJoint / RHipJoint, rig:LHipJoint) where the other name
exists; an End Site's partner is the one at its place under its joint's partner. A skeleton that names
one side without the other, or whose two sides do not hang from mirrored parents, has no
mirror image (:class:`motionrecon.InvalidArgumentError` names the joint).
"""

from __future__ import annotations

import re

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import KeytimeGroup, Keytimes

__all__ = ["mirror_keytimes", "mirror_motion", "mirror_skeleton", "side_partner"]

_WORDS = (("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"))
_PREFIX_SEP = re.compile(r"^([LRlr])(?=[_.])")  # L_Hip, l_hip, L.hip
_SUFFIX = re.compile(r"([._])([LRlr])(?=(?:[._]?End\d*)?$)")  # upper_arm.L, foot_l, Hand_L_End
# CMU's LHipJoint, also after a namespace (rig:LHipJoint, x_LHipJoint); an all-caps word
# (LOWERBACK) too, so it counts only where the other name exists.
_PREFIX_CAP = re.compile(r"(^|[:_|])([LR])(?=[A-Z])")
_FLIP = {"L": "R", "R": "L", "l": "r", "r": "l"}
#: The reflection's effect on a quaternion (w, x, y, z) and on a point (x, y, z).
_QUAT = np.array([1.0, 1.0, -1.0, -1.0])
_POINT = np.array([-1.0, 1.0, 1.0])


def _flip(name: str) -> tuple[str, bool]:
    """The other side's name and whether ``name`` surely names a side (a lone capital L / R
    before a capital may be a word: LOWERBACK)."""
    for a, b in _WORDS:
        if a in name or b in name:
            swap = {a: b, b: a}
            return re.sub(f"{a}|{b}", lambda m, swap=swap: swap[m.group(0)], name), True
    if _PREFIX_SEP.match(name):
        return _PREFIX_SEP.sub(lambda m: _FLIP[m.group(1)], name, count=1), True
    if _SUFFIX.search(name):
        return _SUFFIX.sub(lambda m: m.group(1) + _FLIP[m.group(2)], name, count=1), True
    if _PREFIX_CAP.search(name):
        return _PREFIX_CAP.sub(lambda m: m.group(1) + _FLIP[m.group(2)], name, count=1), False
    return name, False


def side_partner(name: str) -> str:
    """The name of the other side's joint for ``name`` (``name`` itself when it names no side)."""
    return _flip(name)[0]


def _maps(skeleton: _core.Skeleton) -> tuple[list[int], list[int]]:
    """Each joint's and each End Site's partner index (an End Site's: the one at its place under
    its joint's partner); checks that the two sides hang alike."""
    names = skeleton.joint_names
    index = {n: i for i, n in enumerate(names)}
    joints = []
    for i, n in enumerate(names):
        p, sure = _flip(n)
        if p in index:
            joints.append(index[p])
        elif sure:
            raise InvalidArgumentError(f"the joint {n!r} has no partner {p!r} on the other side: a skeleton "
                                       "needs both sides to be mirrored")
        else:
            joints.append(i)
    if joints[0] != 0 or any(joints[p] != j for j, p in enumerate(joints)):
        raise InvalidArgumentError("the skeleton's left and right joint names do not pair up one to one (the "
                                   "root must name no side)")
    parents = skeleton.parents
    for j, p in enumerate(joints):
        if j and (parents[p] < 0 or joints[parents[j]] != parents[p]):
            raise InvalidArgumentError(
                f"the joints {names[j]!r} and {names[p]!r} are partners but their parents are not: the two "
                "sides of the skeleton do not mirror each other")
    end_parents = [int(e) for e in skeleton.end_site_parents]
    under = {}
    for e, j in enumerate(end_parents):
        under.setdefault(j, []).append(e)
    ends = []
    for e, j in enumerate(end_parents):
        mine, theirs = under[j], under.get(joints[j], [])
        if len(mine) != len(theirs):
            raise InvalidArgumentError(f"the joints {names[j]!r} and {names[joints[j]]!r} are partners but "
                                       "have different numbers of End Sites")
        ends.append(theirs[mine.index(e)])
    return joints, ends


def mirror_skeleton(skeleton: _core.Skeleton) -> _core.Skeleton:
    """The skeleton whose joint j has its partner's rest offset, reflected (same names, DOF
    map and channels)."""
    joints, ends = _maps(skeleton)
    return skeleton.with_offsets(skeleton.offsets[joints] * _POINT, skeleton.end_site_offsets[ends] * _POINT)


def mirror_motion(motion: _core.Motion) -> _core.Motion:
    """The motion reflected in a vertical plane with left and right exchanged: every point of
    the result at every frame is the reflection (x -> -x) of its partner's in ``motion``."""
    skeleton = motion.skeleton
    joints, _ = _maps(skeleton)
    rotations = motion.rotations[:, joints] * _QUAT
    return _core.Motion(mirror_skeleton(skeleton), motion.frame_time, motion.root_positions * _POINT,
                        rotations)


def mirror_keytimes(keytimes: Keytimes) -> Keytimes:
    """The keytimes of the mirrored clip: each group under its partner's name (left_foot <->
    right_foot) with its joints' partners, the same times and events."""
    groups = {side_partner(name): KeytimeGroup(tuple(side_partner(j) for j in g.joints), g.times, g.events)
              for name, g in keytimes.groups.items()}
    if len(groups) != len(keytimes.groups):
        raise InvalidArgumentError(f"{keytimes.source or 'keytimes'}: two groups mirror to one name "
                                   f"({sorted(keytimes.groups)})")
    source = f"{keytimes.source} (mirrored)" if keytimes.source else None
    return Keytimes(groups, source)
