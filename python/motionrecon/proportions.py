"""The actor's proportions: which of a skeleton's offsets the whole-clip solve scales together.

The reference skeleton is another person's. A video's actor differs in their segments' lengths
by a few per cent of their height, and a solve that holds the reference's lengths explains the
difference with wrong poses (a shin too long seen from the side bends the knee). The whole-clip
solve (C++ ``SolveClip`` with ``ClipProblem.offset_groups``) can take each segment's length as
an unknown shared by every frame: the offsets of one group are the skeleton's times ``s_g``,
with a prior ``log s_g ~ N(0, proportion_sigma^2)`` (``ClipSolverOptions``). The overall size
stays near the reference's: a camera's distance trades for it, so only the prior decides it.

``CMU_GROUPS`` is the table for the CMU skeleton: one group per segment the 17 feature points
bound, left and right together (apart, the near and far side's sizes traded with the focal
length: docs/reconstruct.md). Offsets that no feature point sees (fingers, thumbs) keep the
reference's length. The virtual points a detector's features add (MidHip, MidShoulder, MidEars:
motionrecon.keypoints) scale with the segments they are made of (``VIRTUAL_GROUPS``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from . import _core

__all__ = ["CMU_GROUPS", "VIRTUAL_GROUPS", "offset_groups", "scaled_skeleton"]

#: Group name -> the CMU points whose offsets (from their parents) it scales.
CMU_GROUPS: Mapping[str, tuple[str, ...]] = {
    "hips": ("LeftUpLeg", "RightUpLeg"), "thighs": ("LeftLeg", "RightLeg"),
    "shins": ("LeftFoot", "RightFoot"),
    "feet": ("LeftToeBase", "LeftToeBase_End", "RightToeBase", "RightToeBase_End"),
    "trunk": ("LowerBack", "Spine", "Spine1", "Neck"), "neck and head": ("Neck1", "Head", "Head_End"),
    "clavicles": ("LeftShoulder", "LeftArm", "RightShoulder", "RightArm"),
    "upper arms": ("LeftForeArm", "RightForeArm"), "forearms": ("LeftHand", "RightHand"),
}

#: A virtual point's End Site -> the group its offset scales with: MidHip is the mean of the hip
#: joints (hips), MidShoulder of the shoulders seen from Spine1 (clavicles), MidEars a point of the
#: head (neck and head).
VIRTUAL_GROUPS: Mapping[str, str] = {"MidHip": "hips", "MidShoulder": "clavicles", "MidEars": "neck and head"}


def offset_groups(skeleton: _core.Skeleton,
                  groups: Mapping[str, Sequence[str]] = CMU_GROUPS) -> tuple[list[int], list[str]]:
    """Per skeleton point (joints, then End Sites) the index of the group its offset is in (-1:
    none), and the names of the groups, for the groups whose points the skeleton has all of.
    Empty lists when it has none of them (a skeleton with other names keeps its proportions).
    The End Sites of VIRTUAL_GROUPS join their group."""
    names = skeleton.point_names
    index = {n: i for i, n in enumerate(names)}
    out = [-1] * len(names)
    kept: list[str] = []
    for group, points in groups.items():
        if not all(p in index for p in points):
            continue
        for p in points:
            out[index[p]] = len(kept)
        kept.append(group)
    for point, group in VIRTUAL_GROUPS.items():
        if point in skeleton.end_site_names and group in kept:
            out[skeleton.num_joints + skeleton.end_site_names.index(point)] = kept.index(group)
    return (out, kept) if kept else ([], [])


def scaled_skeleton(skeleton: _core.Skeleton, groups: Sequence[int],
                    log_scales: np.ndarray) -> _core.Skeleton:
    """``skeleton`` with each grouped offset times exp(its group's log scale)."""
    if not len(groups) or not np.any(log_scales):
        return skeleton
    factor = np.ones(skeleton.num_points)
    g = np.asarray(groups)
    factor[g >= 0] = np.exp(np.asarray(log_scales, dtype=float)[g[g >= 0]])
    nj = skeleton.num_joints
    return skeleton.with_offsets(skeleton.offsets * factor[:nj, None],
                                 skeleton.end_site_offsets * factor[nj:, None])
