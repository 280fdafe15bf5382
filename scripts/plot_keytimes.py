"""Plot each shipped clip's foot heights and speeds with its keytime side-car, to check the
detected contacts by eye (docs/keytimes.md).

    .venv/bin/python scripts/plot_keytimes.py [OUT_DIR]     (default build/keytimes)
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import motionrecon as mr
from motionrecon.keytimes import CMU_FEET, load_keytimes

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "build" / "keytimes"
    out.mkdir(parents=True, exist_ok=True)
    for bvh in sorted((ROOT / "data" / "mocap").glob("*.bvh")):
        motion = mr.load_bvh(bvh)
        keys = load_keytimes(bvh.with_suffix(".keytimes.json"))
        pos = mr.kinematics.forward_kinematics(motion)
        t = np.arange(motion.num_frames) * motion.frame_time
        fig, axes = plt.subplots(2, 1, figsize=(12, 6), sharex=True, dpi=90)
        for foot, color in (("left_foot", "tab:blue"), ("right_foot", "tab:red")):
            for name, style in zip(CMU_FEET[foot]["points"], ("-", ":")):
                p = pos[:, motion.skeleton.point_index(name)]
                axes[0].plot(t, p[:, 1], style, color=color, label=name)
                speed = np.linalg.norm(np.gradient(p[:, [0, 2]], motion.frame_time, axis=0), axis=1)
                axes[1].plot(t, speed, style, color=color)
            for a, b in keys.groups[foot].contact_intervals(motion.duration):
                for ax in axes:
                    ax.axvspan(a, b, color=color, alpha=0.08)
        for g in keys.groups.values():
            for time, event in zip(g.times, g.events):
                if event not in ("strike", "off"):
                    for ax in axes:
                        ax.axvline(time, color="k", lw=0.8)
                    axes[0].text(time, axes[0].get_ylim()[1], event, fontsize=7, va="top")
        axes[0].set_ylabel("height (m)")
        axes[1].set_ylabel("horizontal speed (m/s)")
        axes[1].set_ylim(0, 3)
        axes[1].set_xlabel("time (s); shaded: contact (blue left, red right)")
        axes[0].legend(fontsize=7, ncol=4)
        axes[0].set_title(bvh.stem)
        fig.tight_layout()
        fig.savefig(out / f"{bvh.stem}.png")
        plt.close(fig)
        print(out / f"{bvh.stem}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
