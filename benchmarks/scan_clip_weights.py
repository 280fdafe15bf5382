"""Scan of the whole-clip solve's weights on the harder accuracy protocol.

    .venv/bin/python benchmarks/scan_clip_weights.py [--params NAME ...] [--factors 0.25,0.5,1,2,4]

One weight at a time is multiplied by each factor, the others at their defaults (the
temporal and contact sigmas of ClipSolverOptions, prior_sigma / prior_robust_angle /
turn_sigma / focal_start of ReconstructOptions and the timewarp refinement's rate_sigma /
max_rate / smoothing; the feature sigma is measured by the pipeline); every
setting reconstructs all pairings of benchmarks/accuracy_hard.py under motionrecon.accuracy.HARD
with the default (whole-clip) pipeline at knot spacing 1 and reports the means of MPJPE and
PA-MPJPE over the feature points, foot skating on the truth's contacts and the largest camera
turn. The defaults are meant to sit at (or near) the minimum of each row. Writes
benchmarks/results/clip_weight_scan.{json,md}.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import motionrecon as mr
from accuracy_hard import DATA, pairings
from bench_results import write_results
from motionrecon.accuracy import HARD, pairing_inputs
from motionrecon.evaluate import evaluate, truth_contact_intervals
from motionrecon.reconstruct import ReconstructOptions, reconstruct

CLIP_PARAMS = ["pose_accel_sigma", "camera_accel_sigma", "camera_roll_sigma", "distance_accel_sigma",
               "root_image_accel_sigma", "root_accel_sigma", "contact_sigma", "contact_height_sigma"]
OPTION_PARAMS = ["prior_sigma", "prior_robust_angle", "turn_sigma", "focal_start"]
RETIME_PARAMS = ["retime.rate_sigma", "retime.max_rate", "retime.smoothing"]  # RetimeOptions'
PARAMS = OPTION_PARAMS + RETIME_PARAMS + CLIP_PARAMS


def prepared(condition=HARD):
    """Every pairing's inputs, made once: (reference, features, reference keytimes, video
    keytimes, truth, truth start, the truth's contacts)."""
    out = []
    for pairing in pairings(False):
        x = pairing_inputs(DATA, *pairing, condition)
        out.append((x.reference, x.features, x.reference_keytimes, x.video_keytimes, x.truth, x.truth_start,
                    truth_contact_intervals(x.truth, x.truth_start, x.features.duration)))
    return out


def score(cases, clip: mr.ClipSolverOptions, **options) -> dict:
    m, pa, skate, turn, root = [], [], [], [], []
    for reference, feats, rk, vk, truth, v0, contacts in cases:
        r = reconstruct(reference, feats, rk, vk, ReconstructOptions(clip=clip, **options))
        e = evaluate(r.motion, truth, v0, [n for n in feats.point_names if n in truth.skeleton.point_names],
                     vk, truth_contacts=contacts)
        m.append(e.mpjpe_features_mm)
        pa.append(e.pa_mpjpe_features_mm)
        skate.append(e.foot_skating_truth_mm)
        turn.append(float(r.physics.camera_turn_deg.max()))
        root.append(e.root_error_mm)
    return {"mpjpe": float(np.mean(m)), "pa_mpjpe": float(np.mean(pa)), "skating": float(np.nanmean(skate)),
            "turn_max": float(np.max(turn)), "root_error": float(np.mean(root)), "mpjpe_per_pairing": m}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--params", nargs="*", default=PARAMS)
    parser.add_argument("--factors", default="0.25,0.5,1,2,4")
    args = parser.parse_args()
    factors = [float(v) for v in args.factors.split(",")]
    t = time.perf_counter()
    cases = prepared()
    base = mr.ClipSolverOptions()
    base_options = ReconstructOptions()
    rows = []
    for name in args.params:
        if name in RETIME_PARAMS:
            default = getattr(base_options.retime, name.split(".")[1])
        else:
            default = getattr(base_options if name in OPTION_PARAMS else base, name)
        row = {"param": name, "default": default, "runs": []}
        for k in factors:
            o = mr.ClipSolverOptions()
            extra = {}
            if name in OPTION_PARAMS:
                extra[name] = default * k
            elif name in RETIME_PARAMS:
                extra["retime"] = replace(base_options.retime, **{name.split(".")[1]: default * k})
            else:
                setattr(o, name, default * k)
            s = score(cases, o, **extra)
            s["factor"] = k
            row["runs"].append(s)
            print(f"{name:>24} x{k:<5g} MPJPE {s['mpjpe']:.1f} PA {s['pa_mpjpe']:.1f} skating "
                  f"{s['skating']:.2f} turn {s['turn_max']:.1f}", flush=True)
        rows.append(row)
    head = "| weight (default) | " + " | ".join(f"×{k:g}" for k in factors) + " |"
    lines = ["Mean MPJPE / PA-MPJPE over the feature points / root path error (mm) of all harder-protocol "
             "pairings, one weight scaled at a time (bold: the lowest MPJPE of the row):", "", head,
             "|---|" + "---:|" * len(factors)]
    for row in rows:
        best = int(np.argmin([r["mpjpe"] for r in row["runs"]]))
        cells = [(f"**{r['mpjpe']:.1f}**" if i == best else f"{r['mpjpe']:.1f}")
                 + f" / {r['pa_mpjpe']:.1f} / {r['root_error']:.0f}" for i, r in enumerate(row["runs"])]
        lines.append(f"| {row['param']} ({row['default']:g}) | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    write_results("clip_weight_scan", {"rows": rows}, "Whole-clip solve: weight scan",
                  f"{__doc__.split(chr(10) + chr(10))[2]}\n\n{time.perf_counter() - t:.0f} s in "
                  f"all.\n\n{text}")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
