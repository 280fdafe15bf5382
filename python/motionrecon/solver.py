"""The per-frame pose + camera solver (paper section 5, eq. 5), numpy in and out.

The work is done by the C++ core (``pose_solver.h``); this module checks and
shapes the arrays and wraps the result.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import _core
from ._core import FrameFlag, Skeleton, SolverOptions, project
from .errors import ArgumentTypeError, InvalidArgumentError

__all__ = ["FrameFlag", "FrameSolution", "SolverOptions", "project", "solve_frames"]


@dataclass(frozen=True)
class FrameSolution:
    """The solved frames. Arrays have the frame count F first.

    theta: (F, N) the displacement d(i) of eq. 6 in the solver DOF vector (the
    skeleton's DOF map without root translation; full-angle radians).
    root_rotations: (F, 4) solved root rotations (w, x, y, z).
    camera_rotations (F, 3), gammas (F,), root_images (F, 2): the reduced camera.
    errors / initial_errors: (F,) eq. 13 after solving / at the reference pose and initial camera.
    Project a solved pose with ``motionrecon.solver.project(points, camera_rotations[f], gammas[f],
    root_images[f], focal_length)``.
    """

    skeleton: Skeleton
    reference_rotations: np.ndarray
    theta: np.ndarray
    root_rotations: np.ndarray
    camera_rotations: np.ndarray
    gammas: np.ndarray
    root_images: np.ndarray
    errors: np.ndarray
    initial_errors: np.ndarray
    initial_cameras: np.ndarray  # (F, 6): r (3), gamma, root image (2) where each solve started
    objectives: np.ndarray  # (F,) eq. 5 at the solution
    focal_length: float  # the clip-wide focal length used (given or estimated; inf = weak perspective)
    iterations: np.ndarray
    rounds: np.ndarray
    times: np.ndarray
    flags: np.ndarray
    # Where each start came from: pelvis_and_hips, torso_points, neighbour_frame, given,
    # previous_frame (a warm start), none.
    initial_camera: list[str]
    report: str
    total_seconds: float
    num_threads: int

    @property
    def num_frames(self) -> int:
        return int(self.theta.shape[0])

    def dof_vectors(self) -> np.ndarray:
        """(F, skeleton.dof_map.num_dofs): theta with zero root translation in front when the map has it."""
        return dof_vectors(self.skeleton, self.theta)

    def rotations(self) -> np.ndarray:
        """(F, J, 4) local joint rotations of the solved poses, reference (+) theta."""
        return solved_rotations(self.skeleton, self.reference_rotations, self.theta)

    def flag_names(self, frame: int) -> list[str]:
        return [f.name for f in FrameFlag if f & int(self.flags[frame])]  # type: ignore[misc]


def dof_vectors(skeleton: Skeleton, theta: np.ndarray) -> np.ndarray:
    """(F, skeleton.dof_map.num_dofs): solver DOF vectors theta (F, N) with zero root
    translation in front when the map has it."""
    theta = np.asarray(theta, dtype=np.float64)
    if skeleton.dof_map.root_translation:
        return np.concatenate([np.zeros((theta.shape[0], 3)), theta], axis=1)
    return theta.copy()


def solved_rotations(skeleton: Skeleton, reference_rotations: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(F, J, 4) local rotations of reference (+) theta, frame by frame (eq. 7)."""
    f = len(theta)
    base = _core.Motion(skeleton, 1.0, np.zeros((f, 3)), np.asarray(reference_rotations, dtype=np.float64))
    return _core.add_dof_displacement(base, dof_vectors(skeleton, theta)).rotations


def solve_frames(
    skeleton: Skeleton,
    reference_rotations: np.ndarray,
    features: np.ndarray,
    points: Sequence[str | int],
    confidences: np.ndarray | None = None,
    options: SolverOptions | None = None,
    initial_cameras: np.ndarray | None = None,
    **option_values: object,
) -> FrameSolution:
    """Solve every frame for the pose and the camera against its 2D features.

    Args:
        skeleton: the (actor-scaled) skeleton; its DOF map gives the unknowns.
        reference_rotations: (F, J, 4) the timewarped reference pose of every video
            frame, local rotations (w, x, y, z).
        features: (F, P, 2) normalised image coordinates (docs/conventions.md: origin at the image
            centre, v up, the longer side spans [-1, 1]); NaN where a feature is missing.
        points: the P skeleton points (names or indices) the features belong to.
        confidences: (F, P) weights w_i >= 0, 0 = missing. Default: 1 where the feature is
            finite, 0 where it is NaN.
        options: a :class:`SolverOptions`; keyword arguments override its fields
            (``solve_frames(..., prior_weight=1e-2, loss="huber")``).
        initial_cameras: (F, 6) where each frame's solve starts (r (3), gamma, root image (2),
            as ``FrameSolution.initial_cameras``) instead of the initial camera of paper 5.3;
            e.g. another solution's cameras for a pose close to its.

    Raises:
        ValueError / TypeError naming the argument, frame and point for bad input; the
        solver never sees invalid data.
    """
    opts = SolverOptions() if options is None else options
    if option_values:
        merged = copy.copy(opts)  # the caller's options stay as they are
        for name, value in option_values.items():
            if name.startswith("_") or not hasattr(merged, name):
                raise ArgumentTypeError(f"solve_frames: unknown option {name!r}")
            setattr(merged, name, value)
        opts = merged
    if isinstance(points, (str, bytes)):
        raise ArgumentTypeError("points: expected a list of point names or indices, got a single string")
    idx = []
    for p in points:
        if isinstance(p, str):
            idx.append(skeleton.point_index(p))
        else:
            i = int(p)
            if not 0 <= i < skeleton.num_points:
                raise InvalidArgumentError(f"points: index {i} is outside 0..{skeleton.num_points - 1}")
            idx.append(i)
    try:
        feats = np.asarray(features, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ArgumentTypeError(f"features: expected a float array of shape (F, {len(idx)}, 2): "
                                f"{e}") from None
    if confidences is None:
        if feats.ndim != 3 or feats.shape[-1] != 2:
            raise InvalidArgumentError(f"features: expected shape (F, {len(idx)}, 2), got {feats.shape}")
        conf = np.all(np.isfinite(feats), axis=-1).astype(np.float64)
    else:
        conf = np.asarray(confidences, dtype=np.float64)
    raw = _core.solve_frames(skeleton, reference_rotations, feats, conf, idx, opts, initial_cameras)
    return FrameSolution(skeleton=skeleton, reference_rotations=np.array(reference_rotations,
                                                                         dtype=np.float64), **raw)
