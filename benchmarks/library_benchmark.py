"""The motion library and the automatic keytimes (docs/align.md), on the harder protocol's videos.

    .venv/bin/python benchmarks/library_benchmark.py [--quick]

For every video of benchmarks/accuracy_hard.py's pairings (conditions ``hard`` and ``classic
default``), with the video's own take excluded from its own clip (leave-one-out):
* **ranking**: the five shipped clips aligned to the video and ranked; is a clip of the same
  kind of motion first?
* **keytimes**: the video's keytimes carried over from its pairing's reference clip (aligned
  whole, not the suite's hand-chosen window): how many of the truth's events lie within 2
  video frames of an estimated event of the same foot and kind?
* **reconstruction**: MPJPE over the feature points of the default pipeline with the chosen
  clip, its matched part and the estimated keytimes, against the suite's hand-chosen
  reference window and true keytimes (the issue's bar: within 1.15x).
Writes benchmarks/results/library.{json,md} and prints the table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy_hard import DATA, pairings, short
from bench_results import write_results
from motionrecon.accuracy import HARD, Condition, pairing_inputs
from motionrecon.evaluate import evaluate
from motionrecon.library import MotionLibrary
from motionrecon.reconstruct import ReconstructOptions, reconstruct

CONDITIONS = {"hard": HARD, "classic default": Condition()}


def kind(name: str) -> str:
    return "kick" if "kick" in name else ("walk" if "walk" in name else "jump")


def event_errors(estimated, truth, fps: float) -> list[float]:
    out = []
    for name, g in truth.groups.items():
        est = estimated.groups.get(name)
        for t, e in zip(g.times, g.events):
            cand = [te for te, ee in zip(est.times, est.events) if ee == e] if est is not None else []
            out.append(min(abs(te - t) for te in cand) * fps if cand else float("inf"))
    return out


def mpjpe(x, reference, ref_keys, video_keys, carried: bool) -> float:
    # Carried keytimes as the command line takes them (the matched part's ends are the video's).
    options = ReconstructOptions(check_coverage=False, warp_ends="scale") if carried else ReconstructOptions()
    r = reconstruct(reference, x.features, ref_keys, video_keys, options)
    names = [n for n in x.features.point_names if n in x.truth.skeleton.point_names]
    return evaluate(r.motion, x.truth, x.truth_start, names, x.video_keytimes).mpjpe_features_mm


def run(quick: bool) -> list[dict]:
    library = MotionLibrary.from_directory(DATA)
    out = []
    for cname, cond in CONDITIONS.items():
        for ref_name, vid_name, anchor, i, j in pairings(quick):
            x = pairing_inputs(DATA, ref_name, vid_name, anchor, i, j, cond)
            t0, t1 = x.windows["target"]
            exclude = {vid_name: (t0 - 0.1, t1 + 0.1)}
            t = time.perf_counter()
            ranked = library.rank(x.features, exclude=exclude)
            seconds = time.perf_counter() - t
            chosen = ranked[0]
            own = next(r for r in ranked if r.clip.name == ref_name)
            # A clip that cannot be aligned (its reason in the ranking) places no event.
            errors = (event_errors(own.alignment.keytimes, x.video_keytimes, x.features.fps) if own.alignment
                      else [float("inf")] * sum(len(g.times) for g in x.video_keytimes.groups.values()))
            part, part_keys, _ = chosen.alignment.reference_part(chosen.clip.motion)
            auto = mpjpe(x, part, part_keys, chosen.alignment.keytimes, True)
            hand = mpjpe(x, x.reference, x.reference_keytimes, x.video_keytimes, False)
            row = {"condition": cname, "pairing": short(ref_name, vid_name, i, j),
                   "video_kind": kind(vid_name), "ranking": [(r.clip.name, r.score) for r in ranked],
                   "chosen": chosen.clip.name, "chosen_right_kind": kind(chosen.clip.name) == kind(vid_name),
                   "chosen_window": [chosen.alignment.start, chosen.alignment.end],
                   "event_errors_frames": errors, "rank_seconds": seconds,
                   "mpjpe_auto_mm": auto, "mpjpe_hand_mm": hand}
            out.append(row)
            within = sum(e <= 2.0 for e in errors)
            print(f"{cname:>15} {row['pairing']:<22} chosen {chosen.clip.name:<24} "
                  f"events {within}/{len(errors)} within 2 fr, MPJPE auto {auto:.0f} / hand {hand:.0f} mm, "
                  f"rank {seconds:.1f} s", flush=True)
    return out


def table(rows: list[dict]) -> str:
    lines = ["| condition | pairing | chosen clip (score) | next (score) | right kind | events within 2 "
             "frames | worst event (frames) | MPJPE auto / hand (mm) | ratio | rank s |",
             "|---|---|---|---|---|---:|---:|---|---:|---:|"]
    for r in rows:
        e = np.array(r["event_errors_frames"])
        (c0, s0), (c1, s1) = r["ranking"][0], r["ranking"][1]
        lines.append(f"| {r['condition']} | {r['pairing']} | {c0} ({s0:.2e}) | {c1} ({s1:.2e}) | "
                     f"{'yes' if r['chosen_right_kind'] else 'NO'} | {int(np.sum(e <= 2.0))}/{len(e)} | "
                     f"{e.max():.1f} | {r['mpjpe_auto_mm']:.0f} / {r['mpjpe_hand_mm']:.0f} | "
                     f"{r['mpjpe_auto_mm'] / r['mpjpe_hand_mm']:.2f} | {r['rank_seconds']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one kick, one hop and one walk pairing")
    args = parser.parse_args()
    t = time.perf_counter()
    rows = run(args.quick)
    summary = []
    for cname in CONDITIONS:
        rs = [r for r in rows if r["condition"] == cname]
        e = np.concatenate([r["event_errors_frames"] for r in rs])
        ratios = [r["mpjpe_auto_mm"] / r["mpjpe_hand_mm"] for r in rs]
        summary.append(f"| {cname} | {len(rs)} | {sum(r['chosen_right_kind'] for r in rs)}/{len(rs)} | "
                       f"{np.mean(e <= 2.0):.0%} ({int(np.sum(e <= 2.0))}/{len(e)}) | "
                       f"{np.mean([r['mpjpe_auto_mm'] for r in rs]):.1f} / "
                       f"{np.mean([r['mpjpe_hand_mm'] for r in rs]):.1f} | {min(ratios):.2f} / "
                       f"{np.median(ratios):.2f} / {max(ratios):.2f} |")
    body = "\n".join([
        __doc__.split("\n\n", 1)[1].strip(), "", f"{time.perf_counter() - t:.0f} s in all.", "",
        "| condition | videos | same kind ranked first | true events within 2 video frames | "
        "mean MPJPE auto / hand (mm) | MPJPE auto ÷ hand (min / median / max) |",
        "|---|---:|---:|---:|---|---|", *summary, "", table(rows)])
    write_results("library_quick" if args.quick else "library", {"rows": rows},
                  "Motion library and automatic keytimes", body)
    print(body)


if __name__ == "__main__":
    main()
