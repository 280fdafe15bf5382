"""The classic accuracy suite (docs/evaluation.md): reconstruct real motion capture
from synthetic views and measure against the truth, with the baselines, side by side.

    .venv/bin/python benchmarks/accuracy.py [--quick]

Pairings: every subject-10 kick as the reference for every other kick (anchored on the
impact), and hops of CMU 01_01 reconstructed from other hops (anchored on take-offs).
Conditions: the default protocol (side view, 2 px noise at 1920x1080, 10% occlusion, 30 Hz,
focal length estimated), then one factor at a time: views front / 45 / broadcast, noise
0 / 1 / 5 px, occlusion 0 / 30%, video rate 24 / 60 Hz, focal length known, and features where
COCO-17 / BODY_25 / MediaPipe detectors put their keypoints (virtual mid-points, toe tips;
docs/detectors.md) instead of at the skeleton's points. Writes
benchmarks/results/accuracy.{json,md} (--quick: accuracy_quick.*, one kick pairing and one
hop pairing at the default condition).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_results import write_results  # noqa: E402
from motionrecon.accuracy import Condition, run_pairing  # noqa: E402

DATA = ROOT / "data" / "mocap"
RESULTS = ROOT / "benchmarks" / "results"
KICKS = ["cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "cmu_10_05_soccer_kick"]
JUMP = "cmu_01_01_forward_jumps"
# (reference take-off, target take-off); the 7th take-off (14.8 s) has one foot leaving 0.06 s
# before the other, so it pairs with no other hop.
HOPS = [(0, 2), (2, 4), (4, 7)]
ROWS = ["reference", "timewarped", "no prior", "no smoothing", "spacing 1", "spacing 4", "alternating"]


def pairings(quick: bool) -> list[tuple]:
    kicks = [(a, b, "impact", 0, 0) for a in KICKS for b in KICKS if a != b]
    hops = [(JUMP, JUMP, "takeoff", i, j) for i, j in HOPS]
    return [kicks[0], hops[0]] if quick else kicks + hops


def conditions(quick: bool) -> dict[str, Condition]:
    d = Condition()
    if quick:
        return {"default": d}
    out = {"default": d}
    out.update({f"view {v}": replace(d, view=v) for v in ("front", "45", "broadcast")})
    out.update({f"noise {n:g} px": replace(d, noise_px=n) for n in (0.0, 1.0, 5.0)})
    out.update({f"occlusion {o:.0%}": replace(d, occlusion=o) for o in (0.0, 0.3)})
    out.update({f"{r:g} Hz": replace(d, fps=r) for r in (24.0, 60.0)})
    out["focal known"] = replace(d, focal_known=True)
    out.update({f"{name} style": replace(d, style=style) for name, style in
                (("COCO-17", "coco"), ("BODY_25", "body25"), ("MediaPipe", "mediapipe"))})
    return out


def short(name: str) -> str:
    return name.removeprefix("cmu_").split("_")[0] + "_" + name.removeprefix("cmu_").split("_")[1]


def run(quick: bool) -> list[dict]:
    results = []
    for cname, cond in conditions(quick).items():
        for ref, vid, anchor, i, j in pairings(quick):
            t = time.perf_counter()
            r = run_pairing(DATA, ref, vid, anchor, i, j, cond)
            r["condition_name"] = cname
            r["pairing"] = (f"{short(ref)}#{i} -> {short(vid)}#{j}" if ref == vid
                            else f"{short(ref)} -> {short(vid)}")
            r["kind"] = "kick" if anchor == "impact" else "jump"
            results.append(r)
            print(f"{cname:>16}  {r['pairing']:<24} {time.perf_counter() - t:5.1f} s  MPJPE spacing 1 "
                  f"{r['rows']['spacing 1']['mpjpe_mm']:.0f} mm", flush=True)
    return results


def summary_table(results: list[dict], kind: str) -> str:
    lines = [f"Means over the {kind} pairings (mm unless stated; e(t) as a multiple of the noise floor):", "",
             "| condition | MPJPE: reference / timewarped / no prior / no smoothing / spacing 1 / spacing 4 "
             "/ alternating | MPJPE feature points (1) | PA-MPJPE spacing 1 / 4 | joint angle ° (1) | "
             "skating (1) | penetration (1) | root path (1) | e(t) mean / floor (1 / 4) |",
             "|---|---|---:|---|---:|---:|---:|---:|---|"]
    by_condition: dict[str, list] = {}
    for r in results:
        if r["kind"] == kind:
            by_condition.setdefault(r["condition_name"], []).append(r)
    for cname, rs in by_condition.items():
        m = lambda row, key, rs=rs: float(np.mean([r["rows"][row][key] for r in rs]))  # noqa: E731
        floor = [r["noise_floor"] for r in rs]

        def ratio(row: str, rs: list = rs, floor: list = floor) -> str:
            if min(floor) <= 0:
                return "—"
            return f"{np.mean([r['rows'][row]['eq13']['mean'] / f for r, f in zip(rs, floor)]):.2f}"

        lines.append(f"| {cname} | " + " / ".join(f"{m(row, 'mpjpe_mm'):.0f}" for row in ROWS) +
                     f" | {m('spacing 1', 'mpjpe_features_mm'):.0f}"
                     f" | {m('spacing 1', 'pa_mpjpe_mm'):.0f} / {m('spacing 4', 'pa_mpjpe_mm'):.0f}"
                     f" | {m('spacing 1', 'joint_angle_deg'):.1f} | {m('spacing 1', 'foot_skating_mm'):.2f}"
                     f" | {m('spacing 1', 'penetration_mm'):.1f} | {m('spacing 1', 'root_error_mm'):.0f}"
                     f" | {ratio('spacing 1')} / {ratio('spacing 4')} |")
    return "\n".join(lines)


def table2(results: list[dict], kind: str) -> str:
    r = next(x for x in results if x["kind"] == kind and x["condition_name"] == "default")
    lines = [f"Table 2 for {r['pairing']} ({r['video_frames']} video frames, default condition): e(t) in "
             "normalised units² as the paper, 3D metrics added", "",
             "| row | min e(t) | max e(t) | mean e(t) | MPJPE mm | PA-MPJPE mm | joint angle ° | "
             "acceleration error m/s² |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    names = {"reference": "original", "timewarped": "timewarped", "spacing 1": "reconstructed (spacing 1)",
             "spacing 4": "reconstructed (spacing 4)"}
    for key, label in names.items():
        row = r["rows"][key]
        e = row["eq13"]
        lines.append(f"| {label} | {e['min']:.3g} | {e['max']:.3g} | {e['mean']:.3g} | {row['mpjpe_mm']:.0f} "
                     f"| {row['pa_mpjpe_mm']:.0f} | {row['joint_angle_deg']:.1f} | "
                     f"{row['acceleration_error_mm_s2'] / 1000:.1f} |")
    if kind == "jump":
        g = r["rows"]["spacing 1"]["flight_gravity"]
        lines += ["", "Fitted gravity of the centre of gravity per flight (m/s²): "
                  + ", ".join(f"{v:.2f}" for v in g) + " (reconstructed); "
                  + ", ".join(f"{v:.2f}" for v in r["rows"]["timewarped"]["flight_gravity"])
                  + " (timewarped)."]
    return "\n".join(lines)


def plots(quick: bool) -> list[Path]:
    """e(t) per row, joint curves and stick figures for the first kick and hop pairing (default condition)."""
    import accuracy_plots as ap

    out = []
    stem = "accuracy_quick" if quick else "accuracy"
    for ref, vid, anchor, i, j in pairings(True):
        r = run_pairing(DATA, ref, vid, anchor, i, j, Condition(), keep=True)
        kind = "kick" if anchor == "impact" else "jump"
        title = f"{short(ref)} -> {short(vid)}" + (f" (take-offs {i} -> {j})" if ref == vid else "")
        for name, fn in (("errors", ap.errors_plot), ("joints", ap.joints_plot), ("sticks", ap.sticks_plot)):
            path = RESULTS / f"{stem}_{kind}_{name}.png"
            RESULTS.mkdir(parents=True, exist_ok=True)
            fn(r["kept"], title, path)
            out.append(path)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one kick and one hop pairing, default condition")
    args = parser.parse_args()
    t = time.perf_counter()
    results = run(args.quick)
    figures = plots(args.quick)
    text = "\n\n".join([summary_table(results, "kick"), summary_table(results, "jump"),
                        table2(results, "kick"), table2(results, "jump")])
    stem = "accuracy_quick" if args.quick else "accuracy"
    write_results(stem, {"results": results}, f"Accuracy suite{' (quick)' if args.quick else ''}",
                  "Rows: the reference as is and timewarped (cameras fitted, bodies fixed), the per-frame "
                  "solve without the prior (omega = 1e-9), without smoothing (knot spacing 0.25), our "
                  "reconstruction at knot spacing 1 and 4, and the paper's alternating solve. "
                  f"{time.perf_counter() - t:.0f} s in all."
                  f"\n\n{text}\n\nFigures: " + ", ".join(f"`{p.name}`" for p in figures))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
