"""The harder accuracy protocol, the headline (docs/evaluation.md): different performances, a
detector's errors, a pitched view 60 degrees from the front, 25 Hz; feet measured against the
truth's own contacts, the root path and the camera's continuity.

    .venv/bin/python benchmarks/accuracy_hard.py [--quick]

Pairings: every subject-10 kick against every other (both directions), hops of CMU 01_01
against each other, and steps of the CMU walk against other steps. Conditions: ``hard``
(motionrecon.accuracy.HARD), the same view and rate with 2.5 px white noise and 15% missing
(and through a long lens), as a row for comparison the classic protocol's default, and three of
them with the target performed by the other shipped subject (its skeleton, whose proportions the
reference's differ from).
Rows per pairing: the timewarped reference, each frame's own solve, the per-frame pipeline
(solve="frames"), the whole-clip pipeline (the default) at knot spacing 1 and 4, and at 1 with
the reference's proportions held (proportions="reference").
Writes benchmarks/results/accuracy_hard.{json,md} (--quick: accuracy_hard_quick.*, three
pairings).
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

from accuracy import DATA, JUMP, KICKS  # noqa: E402  (the classic suite's clips)
from bench_results import write_results  # noqa: E402
from motionrecon.accuracy import HARD, Condition, run_pairing  # noqa: E402

WALK = "cmu_10_04_walk"
HOPS = [(0, 2), (2, 0), (2, 4), (4, 2)]
STEPS = [(0, 2), (2, 0), (3, 5)]  # foot strikes of the walk (windows with the same events)
ROWS = ["timewarped", "per-frame solve", "frames pipeline", "spacing 1", "spacing 4"]
CONDITIONS = {"hard": HARD,
              # The measurement condition without a detector's faults: 2.5 px, 15% missing.
              "60 pitched, 25 Hz, 2.5 px": Condition(view="60 pitched", noise_px=2.5, occlusion=0.15,
                                                     fps=25.0),
              # The same through a long lens (f = 8, about a 14 degree view across the long side),
              # the focal length unknown: the whole-clip estimate's hardest case.
              "60 pitched, 25 Hz, 2.5 px, f = 8": Condition(view="60 pitched", noise_px=2.5, occlusion=0.15,
                                                            fps=25.0, focal_length=8.0),
              "classic default": Condition(),
              # Other people: the target on the other shipped subject's skeleton
              # (accuracy.OTHER_SUBJECT), as the independent measurement of other subjects' takes.
              "60 pitched, 25 Hz, 2.5 px, other subject": Condition(
                  view="60 pitched", noise_px=2.5, occlusion=0.15, fps=25.0, other_subject=True),
              "60 pitched, 25 Hz, 2.5 px, f = 8, other subject": Condition(
                  view="60 pitched", noise_px=2.5, occlusion=0.15, fps=25.0, focal_length=8.0,
                  other_subject=True),
              "hard, other subject": replace(HARD, other_subject=True),
              # A camera that pans while it follows (a hand-held or broadcast camera): the
              # steady camera's automatic choice must let it pan (docs/reconstruct.md).
              "60 pitched, 25 Hz, 2.5 px, panning 30 deg/s": Condition(
                  view="60 pitched", noise_px=2.5, occlusion=0.15, fps=25.0, pan=30.0)}


def pairings(quick: bool) -> list[tuple]:
    kicks = [(a, b, "impact", 0, 0) for a in KICKS for b in KICKS if a != b]
    hops = [(JUMP, JUMP, "takeoff", i, j) for i, j in HOPS]
    steps = [(WALK, WALK, "strike", i, j) for i, j in STEPS]
    return [kicks[0], hops[0], steps[0]] if quick else kicks + hops + steps


def short(ref: str, vid: str, i: int, j: int) -> str:
    s = lambda n: "_".join(n.removeprefix("cmu_").split("_")[:2])  # noqa: E731
    return f"{s(ref)}#{i} -> {s(vid)}#{j}" if ref == vid else f"{s(ref)} -> {s(vid)}"


def run(quick: bool) -> list[dict]:
    out = []
    for cname, cond in CONDITIONS.items():
        for ref, vid, anchor, i, j in pairings(quick):
            t = time.perf_counter()
            try:
                r = run_pairing(DATA, ref, vid, anchor, i, j, cond, suite="hard")
            except ValueError as e:  # no matching windows for this pair of events
                print(f"{cname:>16}  {short(ref, vid, i, j):<24} skipped: {e}", flush=True)
                continue
            r.pop("truth_contacts", None)
            r["condition_name"] = cname
            r["pairing"] = short(ref, vid, i, j)
            r["kind"] = {"impact": "kick", "takeoff": "hop", "strike": "walk"}[anchor]
            out.append(r)
            rows = r["rows"]
            print(f"{cname:>16}  {r['pairing']:<24} {time.perf_counter() - t:5.1f} s  MPJPE (feature points) "
                  + " / ".join(f"{rows[k]['mpjpe_features_mm']:.0f}" for k in ROWS), flush=True)
    return out


def per_pairing_table(results: list[dict], cname: str) -> str:
    lines = [f"Condition `{cname}`: per pairing. MPJPE and PA-MPJPE over the feature points (mm); skating = "
             "slide per 120 Hz output frame during the truth's contacts (mm); root = root path error (mm); "
             "turn = largest camera turn between video frames (deg); speed = largest root speed (m/s).", "",
             "| pairing | frames | MPJPE timewarped / per-frame solve / frames pipeline / clip 1 / clip 4 | "
             "clip 1 ÷ timewarped | PA-MPJPE frames / clip 1 | skating frames / clip 1 | penetration clip 1 "
             "| root frames / clip 1 | turn frames / clip 1 | speed frames / clip 1 |",
             "|---|---:|---|---:|---|---|---:|---|---|---|"]
    for r in results:
        if r["condition_name"] != cname:
            continue
        x = r["rows"]
        f, c = x["frames pipeline"], x["spacing 1"]
        lines.append(
            f"| {r['pairing']} | {r['video_frames']} | " + " / ".join(f"{x[k]['mpjpe_features_mm']:.0f}"
                                                                      for k in ROWS)
            + f" | {c['mpjpe_features_mm'] / x['timewarped']['mpjpe_features_mm']:.2f}"
            + f" | {f['pa_mpjpe_features_mm']:.0f} / {c['pa_mpjpe_features_mm']:.0f}"
            + f" | {f['foot_skating_truth_mm']:.2f} / {c['foot_skating_truth_mm']:.2f} | "
              f"{c['penetration_mm']:.1f}"
            + f" | {f['root_error_mm']:.0f} / {c['root_error_mm']:.0f}"
            + f" | {f['camera_turn_max_deg']:.0f} / {c['camera_turn_max_deg']:.1f}"
            + f" | {f['root_speed_max_m_s']:.1f} / {c['root_speed_max_m_s']:.1f} |")
    return "\n".join(lines)


def means_table(results: list[dict]) -> str:
    lines = ["Means per condition and kind (feature points; mm unless stated):", "",
             "| condition | kind | pairings | MPJPE timewarped / per-frame solve / frames pipeline / clip 1 "
             "/ clip 4 | MPJPE clip 1, proportions held | worst clip 1 ÷ timewarped | "
             "PA-MPJPE clip 1 / held | "
             "skating (truth contacts) clip 1 | root path clip 1 | max turn clip 1 (deg) |",
             "|---|---|---:|---|---:|---:|---|---:|---:|---:|"]
    groups: dict[tuple, list] = {}
    for r in results:
        groups.setdefault((r["condition_name"], r["kind"]), []).append(r)
        groups.setdefault((r["condition_name"], "all"), []).append(r)
    for (cname, kind), rs in groups.items():
        m = lambda row, key, rs=rs: float(np.nanmean([r["rows"][row][key] for r in rs]))  # noqa: E731
        worst = max(r["rows"]["spacing 1"]["mpjpe_features_mm"] / r["rows"]["timewarped"]["mpjpe_features_mm"]
                    for r in rs)
        lines.append(f"| {cname} | {kind} | {len(rs)} | "
                     + " / ".join(f"{m(k, 'mpjpe_features_mm'):.0f}" for k in ROWS[:3])
                     + "".join(f" / {m(k, 'mpjpe_features_mm'):.1f}" for k in ROWS[3:])
                     + f" | {m('proportions held', 'mpjpe_features_mm'):.1f}"
                     + f" | {worst:.2f} | {m('spacing 1', 'pa_mpjpe_features_mm'):.1f} / "
                       f"{m('proportions held', 'pa_mpjpe_features_mm'):.1f}"
                     + f" | {m('spacing 1', 'foot_skating_truth_mm'):.2f} | "
                       f"{m('spacing 1', 'root_error_mm'):.0f}"
                     + f" | {max(r['rows']['spacing 1']['camera_turn_max_deg'] for r in rs):.1f} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one kick, one hop and one walk pairing")
    args = parser.parse_args()
    t = time.perf_counter()
    results = run(args.quick)
    text = "\n\n".join([means_table(results)] + [per_pairing_table(results, c) for c in CONDITIONS])
    write_results("accuracy_hard_quick" if args.quick else "accuracy_hard", {"results": results},
                  f"Accuracy, the harder protocol{' (quick)' if args.quick else ''}",
                  f"{__doc__.split(chr(10) + chr(10), 1)[0]}\n\n{time.perf_counter() - t:.0f} s in "
                  f"all.\n\n{text}",
                  default=float)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
