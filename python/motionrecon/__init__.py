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
# The top level holds the workflow (read, reconstruct, write) and its types; every other
# function lives in the submodule of its concern (motionrecon.rotation, .kinematics,
# .displacement, .solver, .timewarp, ...), as README.md lists.
_LAZY = {
    "._core": ("ClipSolverOptions", "Motion", "Skeleton"),
    ".bvh": ("load_bvh", "save_bvh"),
    ".dof_maps": ("load_dof_map", "save_dof_map"),
    ".errors": ("ArgumentTypeError", "FileFormatError", "InvalidArgumentError", "MotionreconError"),
    ".features": ("Features", "load_features", "save_features", "synthesize_features"),
    ".keytimes": ("KeytimeGroup", "Keytimes", "detect_keytimes", "load_keytimes", "save_keytimes"),
    ".solver": ("SolverOptions",),
    ".retime": ("RetimeOptions",),
    ".reconstruct": ("ReconstructOptions", "Reconstruction", "reconstruct"),
    ".align": ("Alignment", "align_reference"),
    ".library": ("MotionLibrary",),
}
_WHERE = {name: module for module, names in _LAZY.items() for name in names}
# Submodules that are package attributes by name (`motionrecon.rotation.quat_exp`).
_MODULES = ("accuracy", "align", "batch", "bvh", "clip", "cycle", "displacement", "dof_maps", "errors",
            "evaluate", "features", "keytimes", "kinematics", "library", "mirror", "profiles", "retime",
            "rotation", "solver", "timewarp")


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
    "align_reference",
    "Alignment",
    "ArgumentTypeError",
    "ClipSolverOptions",
    "detect_keytimes",
    "Features",
    "FileFormatError",
    "InvalidArgumentError",
    "KeytimeGroup",
    "Keytimes",
    "load_bvh",
    "load_dof_map",
    "load_features",
    "load_keytimes",
    "Motion",
    "MotionLibrary",
    "MotionreconError",
    "reconstruct",
    "Reconstruction",
    "ReconstructOptions",
    "RetimeOptions",
    "save_bvh",
    "save_dof_map",
    "save_features",
    "save_keytimes",
    "Skeleton",
    "SolverOptions",
    "synthesize_features",
    "accuracy",
    "align",
    "batch",
    "bvh",
    "clip",
    "cycle",
    "displacement",
    "dof_maps",
    "errors",
    "evaluate",
    "features",
    "keytimes",
    "kinematics",
    "library",
    "mirror",
    "profiles",
    "retime",
    "rotation",
    "solver",
    "timewarp",
]
