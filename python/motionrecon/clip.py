"""The whole-clip solve (C++ ``clip_solver.h``) and the branch choice that starts it.

A frame solved alone can land on the wrong one of two near-equal minima of eq. 5 — the
camera on the mirrored side of the body, a limb bent towards instead of away from the
camera — and its neighbours on the other. :func:`choose_branches` gives every frame
candidates (its own solve, and solves started from its neighbours' solutions in a pass
forward and a pass backward through the clip) and picks, by dynamic programming over the
clip, the sequence that fits the features and turns the camera-and-body least between
frames. :func:`solve_clip` then solves all frames together with the temporal and contact
terms of docs/reconstruct.md.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np

from . import _core
from ._core import ClipSolverOptions
from .solver import FrameSolution, solve_frames

__all__ = ["ClipContact", "ClipSolution", "ClipSolverOptions", "choose_branches", "solve_clip",
           "gauge_free_orientations"]


@dataclass(frozen=True)
class ClipContact:
    """A stance foot's contact: skeleton point ``point`` stays at one world position (height
    ``height`` m) from video frame ``first`` to ``last`` (inclusive)."""

    foot: str
    point: int
    first: int
    last: int
    height: float
    interval: int = 0  # index of the foot's contact interval it comes from


@dataclass(frozen=True)
class ClipSolution:
    theta: np.ndarray  # (F, N)
    cameras: np.ndarray  # (F, 6): r (3), gamma, root image (2)
    root_positions: np.ndarray  # (F, 3) world
    anchors: np.ndarray  # (C, 3)
    errors: np.ndarray  # (F,) eq. 13
    contacts: tuple[ClipContact, ...]
    initial_cost: float
    final_cost: float
    iterations: int
    converged: bool
    seconds: float
    report: str


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _quat_exp(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(half), v * scale], axis=-1)


def gauge_free_orientations(camera_rotations: np.ndarray, root_rotations: np.ndarray) -> np.ndarray:
    """(F, 4) exp(r) * q_root: the root's orientation as the camera sees it. Rotating the root by
    Q and the camera by Q^-1 changes nothing in the image; this product does not change either."""
    return _quat_mul(_quat_exp(camera_rotations), np.asarray(root_rotations, dtype=float))


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def _candidate(sol: FrameSolution) -> dict:
    return {"theta": sol.theta, "cams": np.concatenate([sol.camera_rotations, sol.gammas[:, None], sol.root_images], 1),
            "objective": sol.objectives, "orientation": gauge_free_orientations(sol.camera_rotations, sol.root_rotations),
            "errors": sol.errors, "root_rotations": sol.root_rotations}


def choose_branches(skeleton: _core.Skeleton, reference_rotations: np.ndarray, features: np.ndarray,
                    points: Sequence[int], confidences: np.ndarray, first: FrameSolution,
                    turn_sigma: float, feature_sigma: float, **solver_options: object) -> tuple[dict, dict]:
    """Pick, per frame, one of several per-frame solutions so that the clip is continuous.

    Candidates of frame k: ``first`` (each frame from paper 5.3's camera), and a pass forward
    and a pass backward through the clip in which every frame starts from its neighbour's
    solution (camera and correction theta). The choice minimises, by dynamic programming,
    sum_k objective_k / feature_sigma^2 + sum_k (turn between k-1 and k / turn_sigma)^2, with the
    turn the angle between the gauge-free orientations (``gauge_free_orientations``) of the
    two frames, in radians, and the objective eq. 5 at each solution. Returns the chosen start
    (theta (F, N), cameras (F, 6), root_rotations (F, 4), errors) and a summary (candidates
    used per frame).
    """
    f = first.num_frames
    cands = [_candidate(first)]
    opts = dict(solver_options)
    opts.pop("estimate_focal_length", None)
    for direction in (1, -1):
        order = np.arange(f)[::direction]
        sol = solve_frames(skeleton, reference_rotations[order], features[order], points, confidences[order],
                           estimate_focal_length=False, focal_length=first.focal_length, warm_start=True,
                           warm_start_chunk=max(f, 1), **opts)
        c = _candidate(sol)
        back = np.argsort(order)
        cands.append({k: v[back] for k, v in c.items()})
    m = len(cands)
    unary = np.stack([c["objective"] for c in cands], axis=1) / feature_sigma ** 2  # (F, M)
    unary = np.where(np.isfinite(unary), unary, 1e30)
    cost = unary[0].copy()
    back_ptr = np.zeros((f, m), dtype=int)
    for k in range(1, f):
        turn = np.stack([_angle(cands[j]["orientation"][k][None, :].repeat(m, 0),
                                np.stack([cands[i]["orientation"][k - 1] for i in range(m)]))
                         for j in range(m)], axis=0)  # (M_now, M_prev)
        total = cost[None, :] + (turn / turn_sigma) ** 2
        back_ptr[k] = np.argmin(total, axis=1)
        cost = total[np.arange(m), back_ptr[k]] + unary[k]
    choice = np.zeros(f, dtype=int)
    choice[-1] = int(np.argmin(cost))
    for k in range(f - 1, 0, -1):
        choice[k - 1] = back_ptr[k, choice[k]]
    pick = {key: np.stack([cands[choice[k]][key][k] for k in range(f)]) for key in cands[0]}
    names = ["own", "forward", "backward"]
    info = {"chosen": [names[c] for c in choice], "changed": int(np.count_nonzero(choice != 0))}
    return pick, info


def solve_clip(skeleton: _core.Skeleton, reference_rotations: np.ndarray, features: np.ndarray,
               points: Sequence[int], confidences: np.ndarray, theta: np.ndarray, cameras: np.ndarray,
               root_positions: np.ndarray, contacts: Sequence[ClipContact], frame_time: float, focal_length: float,
               options: ClipSolverOptions | None = None) -> ClipSolution:
    """All video frames together (C++ ``SolveClip``): see docs/reconstruct.md for the terms."""
    opts = ClipSolverOptions() if options is None else options
    raw = _core.solve_clip(skeleton, reference_rotations, features, confidences, list(points), theta, cameras,
                           root_positions, [(c.point, c.first, c.last, c.height) for c in contacts], frame_time,
                           focal_length, opts)
    return ClipSolution(theta=raw["theta"], cameras=raw["cameras"], root_positions=raw["root_positions"],
                        anchors=raw["anchors"], errors=raw["errors"], contacts=tuple(contacts),
                        initial_cost=raw["initial_cost"], final_cost=raw["final_cost"], iterations=raw["iterations"],
                        converged=raw["converged"], seconds=raw["seconds"], report=raw["report"])
