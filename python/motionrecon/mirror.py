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

Partners are found by name: Left <-> Right (any case), a leading L / R before a capital
(CMU's LHipJoint / RHipJoint), a trailing _L / _R, .L / .R, _l / _r. A skeleton that names
one side without the other, or whose two sides do not hang from mirrored parents, has no
mirror image (:class:`motionrecon.InvalidArgumentError` names the joint).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import KeytimeGroup, Keytimes

__all__ = ["mirror_keytimes", "mirror_motion", "mirror_skeleton", "side_partner"]

_WORDS = (("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"))
_PREFIX = re.compile(r"^([LR])(?=[A-Z])")
_SUFFIX = re.compile(r"([._])([LRlr])$")
_FLIP = {"L": "R", "R": "L", "l": "r", "r": "l"}
#: The reflection's effect on a quaternion (w, x, y, z) and on a point (x, y, z).
_QUAT = np.array([1.0, 1.0, -1.0, -1.0])
_POINT = np.array([-1.0, 1.0, 1.0])


def side_partner(name: str) -> str:
    """The name of the other side's joint for ``name`` (``name`` itself when it names no side)."""
    for a, b in _WORDS:
        if a in name or b in name:
            swap = {a: b, b: a}
            return re.sub(f"{a}|{b}", lambda m, swap=swap: swap[m.group(0)], name)
    if _PREFIX.match(name):
        return _PREFIX.sub(lambda m: _FLIP[m.group(1)], name, count=1)
    if _SUFFIX.search(name):
        return _SUFFIX.sub(lambda m: m.group(1) + _FLIP[m.group(2)], name, count=1)
    return name


def _partners(names: Sequence[str], what: str) -> list[int]:
    index = {n: i for i, n in enumerate(names)}
    out = []
    for n in names:
        p = side_partner(n)
        if p not in index:
            raise InvalidArgumentError(f"the {what} {n!r} has no partner {p!r} on the other side: a skeleton "
                                       "needs both sides to be mirrored")
        out.append(index[p])
    return out


def _maps(skeleton: _core.Skeleton) -> tuple[list[int], list[int]]:
    """Each joint's and each End Site's partner index; checks the two sides hang alike."""
    joints = _partners(skeleton.joint_names, "joint")
    ends = _partners(skeleton.end_site_names, "End Site")
    parents = skeleton.parents
    for j, p in enumerate(joints):
        if j and (parents[p] < 0 or joints[parents[j]] != parents[p]):
            raise InvalidArgumentError(
                f"the joints {skeleton.joint_names[j]!r} and {skeleton.joint_names[p]!r} are partners but "
                "their parents are not: the two sides of the skeleton do not mirror each other")
    end_parents = skeleton.end_site_parents
    for e, p in enumerate(ends):
        if joints[end_parents[e]] != end_parents[p]:
            raise InvalidArgumentError(f"the End Sites {skeleton.end_site_names[e]!r} and "
                                       f"{skeleton.end_site_names[p]!r} are partners but their joints are "
                                       "not")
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
