"""motionrecon: 3D human motion from a single uncalibrated video and a motion library.

The method is Park, Choi & Shin (2002). This package wraps the C++ core
(``motionrecon._core``) with numpy arrays in and out. Conventions
(docs/conventions.md): metres, Y up, seconds; quaternions (w, x, y, z);
rotation vectors are axis * full angle in radians.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

# The package's names, imported on first use (PEP 562): `import motionrecon` and the command
# line's start-up (`motionrecon --help`) do not pay for numpy, the C++ core and every module.
_LAZY = {
    "._core": ("DofMap", "MultilevelBSpline", "add_displacement", "add_dof_displacement", "displacement",
               "dof_displacement", "project", "smooth_dof_displacement", "Kinematics", "Motion",
               "SegmentMass", "Skeleton", "quat_angle", "quat_exp", "quat_log", "quat_multiply", "slerp",
               "ClipSolverOptions"),
    ".bvh": ("CMU_UNIT_METRES", "load_bvh", "save_bvh"),
    ".dof_maps": ("dof_map_from_dict", "dof_map_to_dict", "load_dof_map", "save_dof_map"),
    ".errors": ("ArgumentTypeError", "FileFormatError", "InvalidArgumentError", "MotionreconError"),
    ".features": ("Features", "TrackingCamera", "load_features", "save_features", "synthesize_features"),
    ".keytimes": ("KeytimeGroup", "Keytimes", "detect_foot_contacts", "detect_keytimes", "load_keytimes",
                  "save_keytimes"),
    ".kinematics": ("centre_of_mass", "dof_jacobian", "forward_kinematics"),
    ".solver": ("FrameFlag", "FrameSolution", "SolverOptions", "solve_frames"),
    ".timewarp": ("Timewarp", "build_timewarp"),
    ".retime": ("RetimeOptions", "refine_timewarp"),
    ".reconstruct": ("ReconstructOptions", "Reconstruction", "reconstruct"),
    ".align": ("Alignment", "align_reference"),
    ".library": ("MotionLibrary",),
}
_WHERE = {name: module for module, names in _LAZY.items() for name in names}
_MODULES = ("batch", "errors", "evaluate")  # submodules that are package attributes by name


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    elif name in _MODULES:
        value = importlib.import_module("." + name, __name__)
    else:
        raise AttributeError(f"module 'motionrecon' has no attribute {name!r}")
    if name != "reconstruct":  # (kept by the class below)
        globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE) | set(_MODULES))


class _Package(types.ModuleType):
    """``motionrecon.reconstruct`` is the function, also once the submodule of that name is
    imported (which would otherwise bind the module to the package's attribute)."""

    @property
    def reconstruct(self):
        return importlib.import_module(".reconstruct", __name__).reconstruct

    @reconstruct.setter
    def reconstruct(self, value) -> None:
        pass  # the import system binding the submodule: the function stays


sys.modules[__name__].__class__ = _Package

__all__ = [
    "add_displacement",
    "align_reference",
    "add_dof_displacement",
    "batch",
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
    "evaluate",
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
    "ArgumentTypeError",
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
    "RetimeOptions",
    "refine_timewarp",
    "SegmentMass",
    "Skeleton",
    "SolverOptions",
    "Timewarp",
    "TrackingCamera",
]
