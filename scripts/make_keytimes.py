"""Regenerate the keytime side-cars of the shipped reference clips with the contact detector.

    .venv/bin/python scripts/make_keytimes.py

Writes data/mocap/<clip>.keytimes.json next to each BVH (docs/keytimes.md).
"""

from __future__ import annotations

from pathlib import Path

import motionrecon as mr
from motionrecon.keytimes import detect_keytimes, save_keytimes

ROOT = Path(__file__).resolve().parents[1]
CLIPS = {
    "cmu_10_01_soccer_kick": {"impact": True},
    "cmu_10_02_soccer_kick": {"impact": True},
    "cmu_10_05_soccer_kick": {"impact": True},
    "cmu_10_04_walk": {},
    "cmu_01_01_forward_jumps": {"flights": True},
}


def main() -> int:
    for clip, options in CLIPS.items():
        motion = mr.load_bvh(ROOT / "data" / "mocap" / f"{clip}.bvh")
        keytimes = detect_keytimes(motion, **options)
        out = ROOT / "data" / "mocap" / f"{clip}.keytimes.json"
        save_keytimes(keytimes, out)
        counts = ", ".join(f"{name}: {len(g.times)}" for name, g in keytimes.groups.items())
        print(f"{out.relative_to(ROOT)}  ({counts})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
