"""Reading and writing BVH motion files (the C++ core does the work)."""

from __future__ import annotations

import os
from typing import Literal, Union

from . import _core
from ._core import Motion
from .errors import InvalidArgumentError

__all__ = ["load_bvh", "save_bvh", "CMU_UNIT_METRES"]

#: Metres per unit of the CMU (cgspeed) BVH conversion.
CMU_UNIT_METRES: float = _core.CMU_UNIT_METRES

#: Metres per file unit of the named units a BVH file may be written or read in.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}

PathLike = Union[str, "os.PathLike[str]"]


def load_bvh(path: PathLike, scale: float | Literal["auto"] = "auto",
             up_axis: Literal["auto", "y", "z"] = "auto") -> Motion:
    """Read a BVH file into a :class:`Motion` in metres.

    Args:
        path: the BVH file.
        scale: metres per file unit, or ``"auto"``: 0.056444 for the CMU skeleton,
            otherwise inferred from the rest-pose height (m, cm, mm or inches);
            a height that fits no unit raises and asks for an explicit scale.
        up_axis: the file's up axis: ``"auto"`` (Z-up when the rest pose is more than twice as
            tall along z as along y), ``"y"`` or ``"z"``. A Z-up file is turned Y-up
            (``Skeleton.file_z_up``) and written back Z-up.

    Raises:
        FileFormatError: naming the file and line, for any malformed input.
    """
    if isinstance(scale, str):
        if scale != "auto":
            raise InvalidArgumentError("scale must be a number of metres per file unit or 'auto', got "
                                       f"{scale!r}")
        value = 0.0
    else:
        value = float(scale)
        if not value > 0.0:
            raise InvalidArgumentError(f"scale must be > 0 metres per file unit, got {scale!r}")
    if up_axis not in ("auto", "y", "z"):
        raise InvalidArgumentError(f"up_axis must be 'auto', 'y' or 'z', got {up_axis!r}")
    return _core.read_bvh(os.fspath(path), value, up_axis)


def save_bvh(
    motion: Motion,
    path: PathLike,
    *,
    decimals: int = 6,
    euler: Literal["continuous_root", "continuous", "principal"] = "continuous_root",
    unit: Literal["file", "m", "cm", "mm", "inch"] | float = "file",
) -> None:
    """Write a motion as BVH in its skeleton's channel orders.

    ``unit``: ``"file"`` (default) writes in the skeleton's file unit (the reference's, e.g. CMU's
    0.056444 m), ``"m"`` in metres, ``"cm"`` in centimetres (Blender's BVH importer scales by
    its own setting), ``"mm"``, ``"inch"``, or a number of metres per unit. ``load_bvh`` reads
    every one of them back in its unit (it takes the unit in which the rest pose is a person's
    height).

    The file is replaced atomically (a temporary file in the same folder, then a
    rename), so a failure never leaves a partial file. ``euler`` picks which of
    the equivalent angle triplets is written: ``"continuous_root"`` (default)
    keeps the root's angles continuous from frame to frame and writes principal
    angles for the other joints; ``"continuous"`` does so for every joint;
    ``"principal"`` writes the middle angle in [-90, 90] deg everywhere.
    """
    units = {"file": 0.0, **UNITS}
    if isinstance(unit, str):
        if unit not in units:
            raise InvalidArgumentError("unit must be 'file', 'm', 'cm', 'mm', 'inch' or metres per unit, got "
                                       f"{unit!r}")
        value = units[unit]
    else:
        value = float(unit)
        if not value > 0.0:
            raise InvalidArgumentError(f"unit must be > 0 metres per file unit, got {unit!r}")
    _core.write_bvh(motion, os.fspath(path), int(decimals), euler, value)
