"""Forward kinematics and its Jacobian, numpy in and out (the C++ core does the work)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import _core
from ._core import Kinematics, Motion, SegmentMass, Skeleton
from .errors import ArgumentTypeError, InvalidArgumentError

__all__ = ["forward_kinematics", "dof_jacobian", "centre_of_mass", "Kinematics", "SegmentMass"]


def forward_kinematics(
    motion_or_skeleton: Motion | Skeleton,
    root_positions: np.ndarray | None = None,
    rotations: np.ndarray | None = None,
) -> np.ndarray:
    """World positions (metres) of all points: the joints, then the End Sites.

    ``forward_kinematics(motion)`` gives (F, P, 3) for every frame.
    ``forward_kinematics(skeleton, root (3,), rotations (J, 4))`` gives (P, 3);
    with (F, 3) and (F, J, 4) it gives (F, P, 3). Rotations are unit
    quaternions (w, x, y, z). Axis 1 is labelled by ``skeleton.point_names``.
    """
    if isinstance(motion_or_skeleton, Motion):
        if root_positions is not None or rotations is not None:
            raise InvalidArgumentError("pass either a Motion, or a Skeleton with root_positions and "
                                       "rotations")
        return _core.forward_kinematics_motion(motion_or_skeleton)
    if not isinstance(motion_or_skeleton, Skeleton):
        raise ArgumentTypeError(f"expected a Motion or a Skeleton, got {type(motion_or_skeleton).__name__}")
    if root_positions is None or rotations is None:
        raise InvalidArgumentError("forward_kinematics(skeleton, ...) needs root_positions and rotations")
    return Kinematics(motion_or_skeleton).forward(root_positions, rotations)


def dof_jacobian(
    skeleton: Skeleton,
    base_root: np.ndarray,
    base_rotations: np.ndarray,
    theta: np.ndarray | None = None,
    points: Sequence[str | int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) and Jacobian (n, 3, N) of points at ``base (+) theta``.

    The DOF vector ``theta`` (N = ``skeleton.dof_map.num_dofs``; None = zeros)
    is laid out and applied as described by :class:`DofMap`:
    ``q_j = q_j_base * exp(B_j theta_j)``, ``root = base_root + t``.
    ``points`` are names or indices (default: all points). For repeated calls
    keep a :class:`Kinematics` object instead; it reuses its workspace.
    """
    return Kinematics(skeleton).jacobian(base_root, base_rotations, theta, points)


def centre_of_mass(motion: Motion) -> np.ndarray:
    """(F, 3) centre of mass of every frame (metres), from ``skeleton.segment_masses``."""
    return _core.centre_of_mass_motion(motion)
