"""Figures of the accuracy suite (imported by benchmarks/accuracy.py)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import motionrecon as mr
from motionrecon.evaluate import align_rotation
from motionrecon.render import BONES


def _truth_at(kept: dict, motion: mr.Motion) -> mr.Motion:
    truth = kept["truth"]
    t = np.minimum(kept["truth_start"] + np.arange(motion.num_frames) * motion.frame_time, truth.duration)
    roots, rots = truth.sample(t)
    return mr.Motion(truth.skeleton, motion.frame_time, roots, rots)


def errors_plot(kept: dict, title: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=90)
    for name, (_, e) in kept["rows"].items():
        if name in ("reference", "timewarped", "spacing 1", "spacing 4", "no prior"):
            ax.semilogy(kept["video_times"], np.maximum(e, 1e-9), label=name)
    ax.set_xlabel("video time (s)")
    ax.set_ylabel("e(t), eq. 13")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def joints_plot(kept: dict, title: str, path: Path,
                joints=("RightUpLeg", "RightLeg", "LeftLeg", "LowerBack")) -> None:
    rec = kept["rows"]["spacing 1"][0]
    ref = kept["rows"]["timewarped"][0]
    truth = _truth_at(kept, rec)
    t = np.arange(rec.num_frames) * rec.frame_time
    s = rec.skeleton
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 2.0 * len(joints)), dpi=90, sharex=True)
    for ax, j in zip(axes, joints):
        k = s.joint_index(j)
        for motion, label, style in ((truth, "truth", "k-"), (rec, "reconstruction", "C0-"),
                                     (ref, "timewarped reference", "C1--")):
            angle = np.degrees(np.linalg.norm(mr.rotation.quat_log(motion.rotations[:, k]), axis=1))
            ax.plot(t, angle, style, label=label)
        ax.set_ylabel(f"{j} (°)")
    axes[0].legend(fontsize=8, ncol=3)
    axes[0].set_title(title + ": rotation angle of each joint relative to its parent")
    axes[-1].set_xlabel("video time (s)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def sticks_plot(kept: dict, title: str, path: Path, count: int = 6) -> None:
    """Truth and reconstruction, root-relative and aligned (MPJPE's rotation), seen from above and
    from the camera's side view turned by 90° (views the camera never had)."""
    rec = kept["rows"]["spacing 1"][0]
    truth = _truth_at(kept, rec)
    s = rec.skeleton
    p = mr.kinematics.forward_kinematics(rec)
    q = mr.kinematics.forward_kinematics(truth)
    p = p - p[:, :1]
    q = q - q[:, :1]
    r = align_rotation(p, q)
    p = p @ r.T
    frames = np.linspace(0, rec.num_frames - 1, count).round().astype(int)
    az = math.radians(kept["camera_azimuth"] + 90.0)
    side = np.array([math.cos(az), 0.0, -math.sin(az)])  # horizontal axis of a view 90° from the camera's
    fig, axes = plt.subplots(2, count, figsize=(2.2 * count, 5.0), dpi=90)
    for c, f in enumerate(frames):
        for row, (hx, hy, label) in enumerate(((side, np.array([0.0, 1.0, 0.0]), "turned 90°"),
                                               (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                                                "from above"))):
            ax = axes[row, c]
            for pts, color in ((q[f], "0.5"), (p[f], "C0")):
                for a, b in BONES:
                    i, j = s.point_index(a), s.point_index(b)
                    ax.plot([pts[i] @ hx, pts[j] @ hx], [pts[i] @ hy, pts[j] @ hy], color=color, lw=2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"t = {f * rec.frame_time:.2f} s", fontsize=8)
            if c == 0:
                ax.set_ylabel(label)
    fig.suptitle(title + ": truth (grey) and reconstruction (blue)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
