"""The whole reconstruction from Python, split by stage, on 1 and 2 threads (issue 5's benchmark).

    .venv/bin/python benchmarks/run_pipeline_benchmarks.py

Cases (all inputs made by motionrecon.synthesize_features from shipped CMU clips):
* 51 frames: reference CMU 10_01's kick (4.2-5.7 s), video CMU 10_02's kick (2.25-3.45 s) at
  41.7 Hz (51 frames over the 1.2 s between the two kicks' matching keytimes, both ends
  included), 2 px noise, 10% missing; focal length given (2.0) and estimated.
* 3000 frames: reference CMU 01_01 (forward jumps, 22.9 s), video the same clip seen from
  another side at 131 Hz (3000 frames), 1 px noise, 5% missing; focal length given.
Each case runs both pipelines ("frames" solves each video frame alone, the paper's pipeline;
"clip" adds the branch choice and the whole-clip solve, docs/reconstruct.md) on 1 and 2 threads,
every setting once per round in a random order. Writes
benchmarks/results/pipeline_benchmarks.{json,md} and prints the table, with min / median / max
over the rounds of the paired ratios clip / frames and 1 thread / 2 threads.
"""

from __future__ import annotations

import random
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import motionrecon as mr  # noqa: E402
from bench_results import write_results  # noqa: E402
from motionrecon.features import TrackingCamera, synthesize_features  # noqa: E402
from motionrecon.keytimes import load_keytimes  # noqa: E402
from motionrecon.reconstruct import ReconstructOptions, reconstruct  # noqa: E402

DATA = ROOT / "data" / "mocap"
STAGES = ("timewarp", "solve", "clip", "smooth", "root", "errors", "total")
KICK_FPS = 50 / 1.2  # 51 frames from 2.25 s to 3.45 s, both ends included


def kick_case(fps: float):
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0,
                                                      focal_length=2.0),
                                fps=fps, noise_px=2.0, occlusion=0.1, seed=1, start=2.25, end=3.45)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    return reference, feats, rk, vk


def long_case():
    clip = mr.load_bvh(DATA / "cmu_01_01_forward_jumps.bvh")
    k = load_keytimes(DATA / "cmu_01_01_forward_jumps.keytimes.json")
    fps = 2999 / clip.duration
    feats = synthesize_features(clip, TrackingCamera(azimuth=120.0, focal_length=2.0), fps=fps, noise_px=1.0,
                                occlusion=0.05, seed=2)
    return clip, feats, k, k.window(0.0, feats.duration)


def summarise(case, runs: list, last) -> dict:
    reference, feats, rk, vk = case
    out = {stage: statistics.median(run.get(stage, 0.0) for run in runs) * 1e3 for stage in STAGES}
    rows = {row["row"]: row["mean"] for row in last.table()}
    out.update(frames=feats.num_frames, output_frames=last.motion.num_frames, e_timewarped=rows["timewarped"],
               e_reconstructed=rows["reconstructed"], focal=last.focal_length)
    return out


def paired(case, settings: list[tuple[str, int]], focal, repeats: int, seed: int = 0) -> dict:
    """Every setting (pipeline, threads) once per round, in a new random order each round.

    Returns {setting: (summary, [total seconds per round])}: the totals of one round were
    measured side by side, so their ratios pair like for like on a busy machine.
    """
    rng = random.Random(seed)
    runs = {k: [] for k in settings}
    last = {}
    for _ in range(repeats):
        order = list(settings)
        rng.shuffle(order)
        for solve, threads in order:
            r = reconstruct(*case, ReconstructOptions(focal_length=focal, num_threads=threads, solve=solve))
            runs[(solve, threads)].append(r.timings)
            last[(solve, threads)] = r
    return {k: (summarise(case, runs[k], last[k]), [t["total"] for t in runs[k]]) for k in settings}


def spread(a: list[float], b: list[float]) -> dict:
    """min / median / max of the paired ratios a / b."""
    ratios = [x / y for x, y in zip(a, b)]
    return {"min": min(ratios), "median": statistics.median(ratios), "max": max(ratios), "pairs": len(ratios)}


def fmt(r: dict | None) -> str:
    return f"{r['min']:.2f} / {r['median']:.2f} / {r['max']:.2f}" if r else ""


def main() -> int:
    kick = kick_case(KICK_FPS)
    if kick[1].num_frames != 51:
        raise SystemExit(f"the 51-frame case has {kick[1].num_frames} frames")
    cases = {"51 frames": kick, "3000 frames": long_case()}
    results = []
    for name, case in cases.items():
        short = name == "51 frames"
        focal_options = [("given", 2.0), ("estimated", None)] if short else [("given", 2.0)]
        for focal_name, focal in focal_options:
            threads_list = (1, 2) if short else (2,)
            settings = [(solve, t) for solve in ("frames", "clip") for t in threads_list]
            for solve, t in settings:  # warm-up: the pool's threads, caches
                reconstruct(*case, ReconstructOptions(focal_length=focal, num_threads=t, solve=solve))
            got = paired(case, settings, focal, 21 if short else 3)
            for (solve, t), (summary, totals) in got.items():
                summary.update(case=name, focal_mode=focal_name, threads=t, pipeline=solve)
                summary["ratio_clip_over_frames"] = spread(totals,
                                                           got[("frames", t)][1]) if solve == "clip" else None
                summary["speedup_2_over_1_thread"] = (spread(got[(solve, 1)][1], totals)
                                                      if t == 2 and (solve, 1) in got else None)
                results.append(summary)
                print(f"{name}, focal {focal_name}, {solve}, {t} thread(s): {summary['total']:.1f} ms",
                      flush=True)
    lines = ["| case | focal | threads | pipeline | timewarp | solve | clip | smooth | root | "
             "errors (Table 2 rows) | total ms | per video frame µs | mean e(t) timewarped / reconstructed | "
             "clip / frames | 1 thread / 2 threads |",
             "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---|"]
    for t in results:
        lines.append(f"| {t['case']} ({t['output_frames']} output frames) | {t['focal_mode']} | "
                     f"{t['threads']} | {t['pipeline']} | "
                     + " | ".join(f"{t[s]:.1f}" for s in STAGES[:-1])
                     + f" | {t['total']:.1f} | {t['total'] * 1e3 / t['frames']:.0f} | "
                       f"{t['e_timewarped']:.3g} / {t['e_reconstructed']:.3g} | "
                       f"{fmt(t['ratio_clip_over_frames'])} | {fmt(t['speedup_2_over_1_thread'])} |")
    text = "\n".join(lines)
    write_results("pipeline_benchmarks", {"runs": results}, "Pipeline benchmarks",
                  "Medians (ms) of `Reconstruction.timings` from Python over rounds in which every setting "
                  "of a case runs once, in random order; the ratio columns are min / median / max over the "
                  "rounds of the paired totals (clip / frames: the same threads; 1 thread / 2 threads: the "
                  "same pipeline, > 1 means 2 threads are faster). The paper took 19.34 s for its 51-frame "
                  "reconstruction.\n\nCommand: `.venv/bin/python "
                  f"benchmarks/run_pipeline_benchmarks.py`\n\n{text}", indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
