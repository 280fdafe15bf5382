"""Which skeleton points 2D detectors report, and the virtual points they need.

The keypoint layouts of OpenPose BODY_25, COCO-17 and MediaPipe Pose; the map from each to
the CMU skeleton's points (the importers in :mod:`motionrecon.detectors` use it, and
:func:`motionrecon.features.synthesize_features` uses it to make detector-style features);
and the virtual points (the pelvis, the neck, the head between the ears), which no skeleton
joint is, defined on the skeleton and added to it for the solve.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import _core
from .errors import InvalidArgumentError

__all__ = ["BODY_25", "COCO_17", "COCO_TO_CMU", "DETECTOR_STYLES", "MEDIAPIPE_33", "MEDIAPIPE_TO_CMU",
           "OPENPOSE_TO_CMU", "VIRTUAL_POINTS", "detector_style_points", "virtual_point",
           "virtual_point_positions", "with_virtual_points"]

BODY_25 = ("Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "MidHip", "RHip",
           "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar", "LBigToe",
           "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel")
COCO_17 = ("nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
           "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
           "right_knee", "left_ankle", "right_ankle")
MEDIAPIPE_33 = ("nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
                "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
                "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
                "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb", "left_hip",
                "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel",
                "right_heel", "left_foot_index", "right_foot_index")

#: Virtual points: places a detector reports that are no skeleton point, defined on the
#: skeleton and added to it as End Sites of ``parent`` for the solve (with_virtual_points).
#: ("mean", a, b): the mid-point of two points; ("towards", a, b, f): from a, the fraction f
#: of the way to b.
VIRTUAL_POINTS = {
    "MidHip": ("Hips", ("mean", "LeftUpLeg", "RightUpLeg")),
    "MidShoulder": ("Spine1", ("mean", "LeftArm", "RightArm")),
    "MidEars": ("Head", ("towards", "Head", "Head_End", 0.35)),
}


def virtual_point(skeleton, name: str, profile=None) -> tuple[str, tuple]:
    """(parent joint, recipe) of a virtual point on ``skeleton``: VIRTUAL_POINTS' CMU names, or,
    on another rig, the rig's names for them from ``profile`` (a profiles.SkeletonProfile;
    default: the shipped one the skeleton fits)."""
    parent, recipe = VIRTUAL_POINTS[name]
    have = set(skeleton.point_names)
    if {parent, recipe[1], recipe[2]} <= have:
        return parent, recipe
    if profile is None:
        from .profiles import choose_profile  # (profiles imports the features, which import this)

        profile = choose_profile(skeleton)
    if profile is None:
        return parent, recipe  # the callers name what the skeleton lacks

    def rig(n: str) -> str:
        return profile.point(n) or n

    return rig(parent), (recipe[0], rig(recipe[1]), rig(recipe[2]), *recipe[3:])


def virtual_point_positions(skeleton, positions: np.ndarray, name: str, profile=None) -> np.ndarray:
    """World place (..., 3) of a virtual point for skeleton points at ``positions`` (..., P, 3)."""
    _, recipe = virtual_point(skeleton, name, profile)
    a = positions[..., skeleton.point_index(recipe[1]), :]
    b = positions[..., skeleton.point_index(recipe[2]), :]
    return 0.5 * (a + b) if recipe[0] == "mean" else a + recipe[3] * (b - a)


def with_virtual_points(skeleton, reference, names: Sequence[str], profile=None):
    """The skeleton with the virtual points ``names`` added as End Sites (same joints, DOF map).

    Each End Site's offset in its parent joint's frame is the mean, over the reference's
    frames, of where the virtual point sits in that frame: exact for MidEars (one rigid
    segment) and for MidHip (the hip joints hang off the pelvis through joints without DOF),
    close for MidShoulder (the clavicles follow the reference)."""
    kin = _core.Kinematics(skeleton)
    pos, glob_rot = kin.forward(reference.root_positions, reference.rotations, True)
    names = [n for n in names if n not in skeleton.point_names]
    e_names, e_parents = list(skeleton.end_site_names), list(skeleton.end_site_parents)
    e_offsets = list(skeleton.end_site_offsets)
    for n in names:
        if n not in VIRTUAL_POINTS:
            raise InvalidArgumentError(f"{n!r} is neither a skeleton point nor a known virtual point "
                                       f"({', '.join(VIRTUAL_POINTS)})")
        parent = skeleton.joint_index(virtual_point(skeleton, n, profile)[0])
        world = virtual_point_positions(skeleton, pos, n, profile) - pos[:, parent]
        q = glob_rot[:, parent]  # (F, 4) w, x, y, z: joint frame -> world
        inv = q * np.array([1.0, -1.0, -1.0, -1.0])
        local = _core.quat_rotate(inv, world).mean(axis=0)
        e_names.append(n)
        e_parents.append(parent)
        e_offsets.append(local)
    out = _core.Skeleton(skeleton.joint_names, list(skeleton.parents), skeleton.offsets, skeleton.channels,
                         e_names, e_parents, np.array(e_offsets))
    return out.with_dof_map(skeleton.dof_map)


# CMU point (or virtual point) <- detector point, or (a, b) for the mean of two detector
# points. Keypoints at a skeleton point map to it (the limb joints; the big toe / foot index
# to the toe's tip, the End Site); the pelvis, the neck and the head map to the virtual points
# MidHip, MidShoulder and MidEars, which the solve adds to the skeleton (VIRTUAL_POINTS). A
# detector's pelvis given as the mocap root instead (which sits ~10 cm above the hip joints)
# tripled the suite's MPJPE (docs/detectors.md).
OPENPOSE_TO_CMU = {
    "MidHip": "MidHip", "LeftUpLeg": "LHip", "LeftLeg": "LKnee", "LeftFoot": "LAnkle",
    "LeftToeBase_End": "LBigToe", "RightUpLeg": "RHip", "RightLeg": "RKnee", "RightFoot": "RAnkle",
    "RightToeBase_End": "RBigToe", "MidShoulder": "Neck", "MidEars": ("LEar", "REar"), "LeftArm": "LShoulder",
    "LeftForeArm": "LElbow", "LeftHand": "LWrist", "RightArm": "RShoulder", "RightForeArm": "RElbow",
    "RightHand": "RWrist",
}
COCO_TO_CMU = {
    "MidHip": ("left_hip", "right_hip"), "LeftUpLeg": "left_hip", "LeftLeg": "left_knee",
    "LeftFoot": "left_ankle", "RightUpLeg": "right_hip", "RightLeg": "right_knee", "RightFoot": "right_ankle",
    "MidShoulder": ("left_shoulder", "right_shoulder"), "MidEars": ("left_ear", "right_ear"),
    "LeftArm": "left_shoulder", "LeftForeArm": "left_elbow", "LeftHand": "left_wrist",
    "RightArm": "right_shoulder", "RightForeArm": "right_elbow", "RightHand": "right_wrist",
}
MEDIAPIPE_TO_CMU = dict(COCO_TO_CMU, LeftToeBase_End="left_foot_index", RightToeBase_End="right_foot_index")


# Where a detector's keypoints sit, for synthetic detector-style features
# (synthesize_features(style=...)): the points each importer fills. The model
# (docs/detectors.md): every mapped keypoint is exactly at its skeleton or virtual point;
# what a style changes is which points there are.
DETECTOR_STYLES = {"body25": tuple(OPENPOSE_TO_CMU), "coco": tuple(COCO_TO_CMU),
                   "mediapipe": tuple(MEDIAPIPE_TO_CMU)}


def detector_style_points(style: str) -> tuple[str, ...]:
    """The CMU points a ``style`` detector's importer fills (see DETECTOR_STYLES)."""
    if style not in DETECTOR_STYLES:
        raise InvalidArgumentError(f"style must be one of {sorted(DETECTOR_STYLES)} or 'cmu', got {style!r}")
    return DETECTOR_STYLES[style]
