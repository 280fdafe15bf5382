"""motionrecon: 3D human motion from a single uncalibrated video and a motion library.

The method is Park, Choi & Shin (2002). This package wraps the C++ core
(``motionrecon._core``) with numpy arrays in and out. Conventions
(docs/conventions.md): metres, Y up, seconds; quaternions (w, x, y, z);
rotation vectors are axis * full angle in radians.
"""

from __future__ import annotations

from . import errors
from ._core import (
    DofMap,
    MultilevelBSpline,
    add_displacement,
    add_dof_displacement,
    displacement,
    dof_displacement,
    project,
    smooth_dof_displacement,
    Kinematics,
    Motion,
    SegmentMass,
    Skeleton,
    quat_angle,
    quat_exp,
    quat_log,
    quat_multiply,
    slerp,
)
from .bvh import CMU_UNIT_METRES, load_bvh, save_bvh
from .dof_maps import dof_map_from_dict, dof_map_to_dict, load_dof_map, save_dof_map
from . import evaluate  # the metrics module: motionrecon.evaluate.evaluate(...)
from .errors import FileFormatError, InvalidArgumentError, MotionreconError
from .features import Features, TrackingCamera, load_features, save_features, synthesize_features
from .keytimes import KeytimeGroup, Keytimes, detect_foot_contacts, detect_keytimes, load_keytimes, save_keytimes
from .kinematics import centre_of_mass, dof_jacobian, forward_kinematics
from .solver import FrameFlag, FrameSolution, SolverOptions, solve_frames
from ._core import ClipSolverOptions
from .timewarp import Timewarp, build_timewarp
from .reconstruct import ReconstructOptions, Reconstruction, reconstruct
from .align import Alignment, align_reference
from .library import MotionLibrary

__version__ = "0.1.0"

__all__ = [
    "add_displacement",
    "align_reference",
    "add_dof_displacement",
    "build_timewarp",
    "ClipSolverOptions",
    "centre_of_mass",
    "CMU_UNIT_METRES",
    "detect_foot_contacts",
    "detect_keytimes",
    "displacement",
    "dof_displacement",
    "dof_jacobian",
    "dof_map_from_dict",
    "dof_map_to_dict",
    "errors",
    "forward_kinematics",
    "load_bvh",
    "load_dof_map",
    "load_features",
    "load_keytimes",
    "project",
    "quat_angle",
    "quat_exp",
    "quat_log",
    "quat_multiply",
    "reconstruct",
    "save_bvh",
    "save_dof_map",
    "save_features",
    "save_keytimes",
    "slerp",
    "smooth_dof_displacement",
    "solve_frames",
    "synthesize_features",
    "Alignment",
    "DofMap",
    "Features",
    "FileFormatError",
    "FrameFlag",
    "FrameSolution",
    "InvalidArgumentError",
    "KeytimeGroup",
    "Keytimes",
    "Kinematics",
    "Motion",
    "MotionLibrary",
    "MotionreconError",
    "MultilevelBSpline",
    "Reconstruction",
    "ReconstructOptions",
    "SegmentMass",
    "Skeleton",
    "SolverOptions",
    "Timewarp",
    "TrackingCamera",
]
