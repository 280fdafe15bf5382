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


#: Videos with more steps than their clip: the walk's (clip, video) spans (s) of CMU 10_04; the
#: clips are later steps of the take than most of the video shows.
LONGER = {"6 video steps against a clip of 4": ((2.0, 4.57), (0.9, 4.4)),
          "6 video steps against a clip of 3": ((2.9, 4.57), (0.9, 4.4))}


def longer_videos() -> list[dict]:
    """The walk's part as the clip, a longer stretch of the take as the video, aligned with and
    without the clip's repeats (motionrecon.cycle): events placed and MPJPE of the result."""
    from motionrecon import load_bvh, load_keytimes
    from motionrecon.align import align_reference
    from motionrecon.errors import MotionreconError
    from motionrecon.features import synthesize_features

    walk = load_bvh(DATA / "cmu_10_04_walk.bvh")
    keys = load_keytimes(DATA / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    out = []
    for cname, cond in CONDITIONS.items():
        for case, ((c0, c1), (v0, v1)) in LONGER.items():
            i0, i1 = round(c0 * walk.fps), min(walk.num_frames, round(c1 * walk.fps) + 1)
            clip = walk.slice(i0, i1)
            clip_keys = keys.window(i0 * walk.frame_time, (i1 - 1) * walk.frame_time + 1e-9)
            feats = synthesize_features(walk, cond.camera(), fps=cond.fps, noise_px=cond.noise_px,
                                        occlusion=cond.occlusion, seed=cond.seed, image_size=cond.image_size,
                                        start=v0, end=v1, style=cond.style, detector=cond.detector)
            truth_keys = keys.window(v0, v0 + feats.duration)
            names = [n for n in feats.point_names if n in walk.skeleton.point_names]
            for cyclic in (False, True):
                row = {"condition": cname, "case": case, "clip_s": [c0, c1], "video_s": [v0, v1],
                       "cyclic": cyclic, "error": None}
                try:
                    a = align_reference(clip, clip_keys, feats, cyclic=cyclic)
                except MotionreconError as e:
                    row["error"] = str(e)
                    out.append(row)
                    print(f"{cname:>15} {case:<18} cyclic {cyclic!s:<5} refused", flush=True)
                    continue
                part, part_keys, _ = a.reference_part(clip)
                r = reconstruct(part, feats, part_keys, a.keytimes,
                                ReconstructOptions(check_coverage=False, warp_ends="scale"))
                row.update({"looped": a.loop_info(),
                            "event_errors_frames": event_errors(a.keytimes, truth_keys, feats.fps),
                            "mpjpe_mm": evaluate(r.motion, walk, v0, names, truth_keys).mpjpe_features_mm,
                            "flags": list(r.physics.flags)})
                out.append(row)
                print(f"{cname:>15} {case:<18} cyclic {cyclic!s:<5} MPJPE {row['mpjpe_mm']:.0f} mm",
                      flush=True)
    return out


def longer_table(rows: list[dict]) -> str:
    lines = ["| condition | video (clip) | repeats | copies | events within 2 frames | MPJPE (mm) | "
             "flagged |", "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        (v0, v1), (c0, c1) = r["video_s"], r["clip_s"]
        what = f"{r['case']} ({v0}-{v1} s; clip {c0}-{c1} s)"
        if r["error"]:
            lines.append(f"| {r['condition']} | {what} | {'yes' if r['cyclic'] else 'no'} | — | — | — | "
                         f"refused: {r['error'].split(';')[0]} |")
            continue
        e = np.array(r["event_errors_frames"])
        copies = r["looped"]["copies"] if r["looped"] else 0
        lines.append(f"| {r['condition']} | {what} | {'yes' if r['cyclic'] else 'no'} | {copies} | "
                     f"{int(np.sum(e <= 2.0))}/{len(e)} | {r['mpjpe_mm']:.1f} | "
                     f"{'yes' if r['flags'] else 'no'} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one kick, one hop and one walk pairing")
    args = parser.parse_args()
    t = time.perf_counter()
    rows = run(args.quick)
    longer = longer_videos()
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
        "|---|---:|---:|---:|---|---|", *summary, "", table(rows), "",
        "**Videos with more steps than their clip** (the walk's later steps as the clip, a longer "
        "stretch of the same take as the video: the clip's poses are the truth's own, so this measures "
        "the alignment, not the method): aligned without and with the clip's repeats "
        "(`align_reference(..., cyclic=...)`, motionrecon.cycle), the events placed and the "
        "reconstruction's MPJPE over the feature points.", "", longer_table(longer)])
    write_results("library_quick" if args.quick else "library", {"rows": rows, "longer_videos": longer},
                  "Motion library and automatic keytimes", body)
    print(body)


if __name__ == "__main__":
    main()
