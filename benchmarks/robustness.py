"""The harder protocol's pairings filmed in ways the suite does not film them: views around the
actor, a high, a near and a far camera, other frame rates, noise levels, lenses, missing
features and detectors' point sets, another subject, a detector's errors from other views and at
50 Hz, a faster pan, and the suite's condition with two more noise seeds (how far a mean moves
by chance). A search for the conditions where the default pipeline breaks, not a headline
(that is benchmarks/accuracy_hard.py).

    .venv/bin/python benchmarks/robustness.py [--conditions "NAME;NAME"]

Per condition, the means over the 13 pairings of benchmarks/accuracy_hard.py (MPJPE over the
feature points, root-relative, one rotation per clip, mm) of the timewarped reference and the
default reconstruction (whole-clip solve, knot spacing 1, focal length unknown), its PA-MPJPE
and root path error, the median and worst pairing's ratio to its timewarped reference, and the physical
checks' worst camera turn between video frames and root speed. A pairing that raises counts as
failed. Writes benchmarks/results/robustness.{json,md} (with --conditions it only prints).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy import DATA
from accuracy_hard import pairings, short
from bench_results import write_results
from motionrecon.accuracy import HARD, Condition, evaluate, pairing_inputs, truth_contact_intervals
from motionrecon.features import TrackingCamera
from motionrecon.reconstruct import ReconstructOptions, reconstruct


@dataclass(frozen=True)
class Seen(Condition):
    """A Condition whose tracking camera is given by its angles (degrees) and distance (m)."""

    azimuth: float = 60.0
    elevation: float = 15.0
    distance: float = 6.0

    def camera(self) -> TrackingCamera:
        return TrackingCamera(azimuth=self.azimuth, elevation=self.elevation, distance=self.distance,
                              focal_length=self.focal_length, pan=self.pan)


# The suite's measurement condition (60 degrees from the front, 15 down, 25 Hz, 2.5 px, 15 %
# missing) with one thing changed at a time.
BASE = Seen(noise_px=2.5, occlusion=0.15, fps=25.0)
HARD_SEEN = Seen(noise_px=0.0, fps=25.0, detector=HARD.detector)
CONDITIONS = {
    "as the suite (60 deg, 15 down)": BASE,
    **{f"azimuth {a} deg": replace(BASE, azimuth=float(a)) for a in (0, 30, 120, 150, 180, 240, 300)},
    "40 deg down": replace(BASE, elevation=40.0),
    "level, 3.5 m": replace(BASE, elevation=0.0, distance=3.5),
    "15 Hz": replace(BASE, fps=15.0),
    "50 Hz": replace(BASE, fps=50.0),
    "60 Hz, 5 px": replace(BASE, fps=60.0, noise_px=5.0),
    "1 px, 5 % missing": replace(BASE, noise_px=1.0, occlusion=0.05),
    "8 px": replace(BASE, noise_px=8.0),
    "wide lens (f = 1.2)": replace(BASE, focal_length=1.2),
    "panning 60 deg/s": replace(BASE, pan=60.0),
    "30 % missing": replace(BASE, occlusion=0.3),
    "15 m away": replace(BASE, distance=15.0),
    "COCO-17 points": replace(BASE, style="coco"),
    "MediaPipe points": replace(BASE, style="mediapipe"),
    "f = 8, azimuth 0": replace(BASE, azimuth=0.0, focal_length=8.0),
    "other subject, azimuth 0": replace(BASE, azimuth=0.0, other_subject=True),
    "other subject, 50 Hz": replace(BASE, fps=50.0, other_subject=True),
    # The same condition with other noise and missing features: how far a mean moves by chance.
    "as the suite, noise seed 2": replace(BASE, seed=2),
    "as the suite, noise seed 3": replace(BASE, seed=3),
    "detector errors, azimuth 150": replace(HARD_SEEN, azimuth=150.0),
    "detector errors, azimuth 300": replace(HARD_SEEN, azimuth=300.0),
    "detector errors, 50 Hz": replace(HARD_SEEN, fps=50.0),
}


def run_condition(cond: Condition) -> list[dict]:
    out = []
    for ref, vid, anchor, i, j in pairings(False):
        name = short(ref, vid, i, j)
        try:
            inp = pairing_inputs(DATA, ref, vid, anchor, i, j, cond)
        except ValueError:  # no matching windows for this pair of events
            continue
        contacts = truth_contact_intervals(inp.truth, inp.truth_start, inp.features.duration)
        points = [n for n in inp.features.point_names if n in inp.truth.skeleton.point_names]

        def measure(motion, inp=inp, points=points, contacts=contacts):
            return evaluate(motion, inp.truth, inp.truth_start, points, inp.video_keytimes,
                            truth_contacts=contacts).as_dict()

        try:
            r = reconstruct(inp.reference, inp.features, inp.reference_keytimes, inp.video_keytimes,
                            ReconstructOptions(knot_spacing=1.0))
        except Exception as e:
            out.append({"pairing": name, "failed": f"{type(e).__name__}: {e}"})
            continue
        dense = np.minimum(np.arange(r.motion.num_frames) * r.motion.frame_time, inp.features.duration)
        warped = measure(r.timewarp.apply(inp.reference, dense, r.motion.frame_time))
        got = measure(r.motion)
        out.append({"pairing": name, "timewarped_mm": warped["mpjpe_features_mm"],
                    "mpjpe_mm": got["mpjpe_features_mm"], "pa_mpjpe_mm": got["pa_mpjpe_features_mm"],
                    "root_error_mm": got["root_error_mm"],
                    "turn_max_deg": float(r.physics.camera_turn_deg.max()),
                    "root_speed_max_m_s": float(r.physics.root_speed.max()), "flags": list(r.physics.flags)})
    return out


def table(results: dict[str, list[dict]]) -> str:
    lines = ["| condition | pairings (failed) | MPJPE timewarped / reconstructed | PA-MPJPE | root path "
             "| ÷ timewarped: median / worst (pairing) | max turn (deg) | max root speed (m/s) | flagged |",
             "|---|---:|---|---:|---:|---|---:|---:|---:|"]
    for name, rows in results.items():
        ok = [r for r in rows if "failed" not in r]
        if not ok:
            lines.append(f"| {name} | 0 ({len(rows)}) | | | | | | | |")
            continue
        v = {k: np.array([r[k] for r in ok]) for k in ok[0] if k not in ("pairing", "flags")}
        ratio = v["mpjpe_mm"] / v["timewarped_mm"]
        worst = int(np.argmax(ratio))
        lines.append(f"| {name} | {len(ok)} ({len(rows) - len(ok)}) | {v['timewarped_mm'].mean():.1f} / "
                     f"{v['mpjpe_mm'].mean():.1f} | {v['pa_mpjpe_mm'].mean():.1f} | "
                     f"{v['root_error_mm'].mean():.0f} | {np.median(ratio):.2f} / {ratio[worst]:.2f} "
                     f"({ok[worst]['pairing']}) | "
                     f"{v['turn_max_deg'].max():.1f} | {v['root_speed_max_m_s'].max():.1f} | "
                     f"{sum(bool(r['flags']) for r in ok)} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--conditions", help="names separated by ; (default: all)")
    args = parser.parse_args()
    names = list(CONDITIONS) if not args.conditions else [n.strip() for n in args.conditions.split(";")]
    unknown = [n for n in names if n not in CONDITIONS]
    if unknown:
        parser.error(f"unknown conditions {unknown}; known: {list(CONDITIONS)}")
    t = time.perf_counter()
    results = {}
    for name in names:
        results[name] = run_condition(CONDITIONS[name])
        print(table({name: results[name]}).splitlines()[-1], flush=True)
    text = table(results)
    seconds = time.perf_counter() - t
    if args.conditions:  # (a subset is printed, not written over the whole run's results)
        print(text)
        return 0
    write_results("robustness", {"results": results}, "Robustness: the harder protocol's pairings, filmed "
                  "otherwise", f"{__doc__.split(chr(10) + chr(10), 1)[0]}\n\n"
                  f"Command: `.venv/bin/python benchmarks/robustness.py`; {seconds:.0f} s.\n\n{text}",
                  default=float)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
