"""DOF maps declared in JSON.

Format (``data/dof_maps/cmu_40dof.json`` is the built-in CMU map written out)::

    {"format": "motionrecon.dof_map/1",
     "root_translation": true,
     "joints": {"Hips": "ball", "LeftLeg": [[0.9397, 0.3420, 0.0]], ...}}

Each listed joint gets ``"ball"`` (three DOF about its local x, y, z axes) or a
list of 1-3 axes in its local frame; joints not listed keep the reference
rotation (0 DOF).
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

import numpy as np

from ._core import DofMap, Skeleton
from ._io import atomic_write_text, read_json
from .errors import FileFormatError

__all__ = ["DofMap", "dof_map_from_dict", "dof_map_to_dict", "load_dof_map", "save_dof_map"]

FORMAT = "motionrecon.dof_map/1"


def dof_map_from_dict(skeleton: Skeleton, spec: dict[str, Any], source: str = "<dict>") -> DofMap:
    """Build the DOF map a dict declares for ``skeleton`` (see module doc)."""

    def fail(message: str) -> None:
        raise FileFormatError(f"{source}: {message}", source, 0)

    if not isinstance(spec, dict):
        fail("a DOF map must be a JSON object")
    if spec.get("format", FORMAT) != FORMAT:
        fail(f"unknown format {spec.get('format')!r}; expected {FORMAT!r}")
    unknown = set(spec) - {"format", "root_translation", "joints"}
    if unknown:
        fail(f"unknown keys {sorted(unknown)}; expected format, root_translation, joints")
    root_translation = spec.get("root_translation", True)
    if not isinstance(root_translation, bool):
        fail("root_translation must be true or false")
    joints = spec.get("joints")
    if not isinstance(joints, dict) or not joints:
        fail("'joints' must be an object mapping joint names to \"ball\" or a list of axes")
    names = skeleton.joint_names
    axes: list[Any] = [None] * skeleton.num_joints
    for name, value in joints.items():
        if name not in names:
            fail(f"unknown joint {name!r}; the skeleton's joints are: {', '.join(names)}")
        if value == "ball":
            value = np.eye(3)
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            a = None
        if a is None or a.ndim != 2 or a.shape[1] != 3 or not 1 <= a.shape[0] <= 3:
            fail(f"joint {name!r}: expected \"ball\" or a list of 1 to 3 axes [x, y, z], got {value!r}")
        axes[names.index(name)] = a
    try:
        return DofMap(root_translation, axes)
    except ValueError as e:
        # The core names joints by index: name them as the file does.
        fail(re.sub(r"joint (\d+)", lambda m: f"joint {names[int(m.group(1))]!r}", str(e)))
    raise AssertionError("unreachable")


def dof_map_to_dict(skeleton: Skeleton, dof_map: DofMap | None = None) -> dict[str, Any]:
    """The JSON-ready declaration of a DOF map (default: the skeleton's own)."""
    dm = skeleton.dof_map if dof_map is None else dof_map
    joints: dict[str, Any] = {}
    for j, name in enumerate(skeleton.joint_names):
        a = dm.axes(j)
        if len(a) == 0:
            continue
        joints[name] = "ball" if len(a) == 3 and np.allclose(a, np.eye(3)) else a.tolist()
    return {"format": FORMAT, "root_translation": dm.root_translation, "joints": joints}


def load_dof_map(path: str | os.PathLike[str], skeleton: Skeleton) -> DofMap:
    """Read a DOF map JSON file for ``skeleton``; errors name the file."""
    p = os.fspath(path)
    return dof_map_from_dict(skeleton, read_json(p, "DOF map"), p)


def save_dof_map(path: str | os.PathLike[str], skeleton: Skeleton, dof_map: DofMap | None = None) -> None:
    """Write a DOF map declaration as JSON (atomically: a temporary file, then a rename)."""
    text = json.dumps(dof_map_to_dict(skeleton, dof_map), indent=2) + "\n"
    atomic_write_text(os.fspath(path), text)
