"""The whole reconstruction from Python, split by stage, on 1 and 2 threads (issue 5's benchmark).

    .venv/bin/python benchmarks/run_pipeline_benchmarks.py

Cases (all inputs made by motionrecon.synthesize_features from shipped CMU clips):
* 51 frames: reference CMU 10_01's kick (4.2-5.7 s), video CMU 10_02's kick (2.25-3.45 s) at
  42.5 Hz (51 frames over the 1.2 s between the two kicks' matching keytimes), 2 px noise,
  10% missing; focal length given (2.0) and estimated.
* 3000 frames: reference CMU 01_01 (forward jumps, 22.9 s), video the same clip seen from
  another side at 131 Hz (3000 frames), 1 px noise, 5% missing; focal length given.
Every setting runs both pipelines, interleaved (ABBA: frames, clip, clip, frames, ...): "frames"
solves each video frame alone (the paper's pipeline), "clip" adds the branch choice and the
whole-clip solve (docs/reconstruct.md). Writes benchmarks/results/pipeline_benchmarks.{json,md}
and prints the table, with min / median / max of the clip / frames ratio of the totals.
"""

from __future__ import annotations

import statistics
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import motionrecon as mr  # noqa: E402
from motionrecon.features import TrackingCamera, synthesize_features  # noqa: E402
from motionrecon.keytimes import load_keytimes  # noqa: E402
from motionrecon.reconstruct import ReconstructOptions, reconstruct  # noqa: E402
from run_fk_benchmarks import write_results  # noqa: E402

DATA = ROOT / "data" / "mocap"
STAGES = ("timewarp", "solve", "clip", "smooth", "root", "errors", "total")


def kick_case(fps: float):
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0, focal_length=2.0),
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


def interleaved(case, options: ReconstructOptions, repeats: int) -> tuple[dict, dict, list[float]]:
    """ABBA over the two pipelines; returns the summaries and the per-pair ratios clip / frames."""
    reference, feats, rk, vk = case
    runs = {"frames": [], "clip": []}
    last = {}
    order = [("frames", "clip"), ("clip", "frames")]
    for i in range(repeats):
        for solve in order[i % 2]:
            r = reconstruct(reference, feats, rk, vk, replace(options, solve=solve))
            runs[solve].append(r.timings)
            last[solve] = r
    ratios = [c["total"] / f["total"] for f, c in zip(runs["frames"], runs["clip"])]
    return summarise(case, runs["frames"], last["frames"]), summarise(case, runs["clip"], last["clip"]), ratios


def main() -> int:
    cases = {"51 frames": kick_case(51 / 1.2), "3000 frames": long_case()}
    results = []
    for name, case in cases.items():
        focal_options = [("given", 2.0), ("estimated", None)] if name == "51 frames" else [("given", 2.0)]
        for focal_name, focal in focal_options:
            for threads in ((1, 2) if name == "51 frames" else (2,)):
                repeats = 20 if name == "51 frames" else 2
                options = ReconstructOptions(focal_length=focal, num_threads=threads)
                reconstruct(*case, options)  # warm-up
                frames, clip, ratios = interleaved(case, options, repeats)
                for solve, t in (("frames", frames), ("clip", clip)):
                    t.update(case=name, focal_mode=focal_name, threads=threads, pipeline=solve)
                    results.append(t)
                results[-1]["ratio_clip_over_frames"] = {"min": min(ratios), "median": statistics.median(ratios),
                                                         "max": max(ratios), "pairs": len(ratios)}
                print(f"{name}, focal {focal_name}, {threads} thread(s): frames {frames['total']:.1f} ms, "
                      f"clip {clip['total']:.1f} ms", flush=True)
    lines = ["| case | focal | threads | pipeline | timewarp | solve | clip | smooth | root | errors (Table 2 rows) | "
             "total ms | per video frame µs | mean e(t) timewarped / reconstructed | clip / frames (min / median / max) |",
             "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for t in results:
        ratio = t.get("ratio_clip_over_frames")
        ratio_text = f"{ratio['min']:.1f} / {ratio['median']:.1f} / {ratio['max']:.1f}" if ratio else ""
        lines.append(f"| {t['case']} ({t['output_frames']} output frames) | {t['focal_mode']} | {t['threads']} | "
                     f"{t['pipeline']} | "
                     + " | ".join(f"{t[s]:.1f}" for s in STAGES[:-1])
                     + f" | {t['total']:.1f} | {t['total'] * 1e3 / t['frames']:.0f} | "
                       f"{t['e_timewarped']:.3g} / {t['e_reconstructed']:.3g} | {ratio_text} |")
    text = "\n".join(lines)
    write_results("pipeline_benchmarks", {"runs": results}, "Pipeline benchmarks",
                  "Medians (ms) of `Reconstruction.timings` from Python; the paper took 19.34 s for its 51-frame "
                  f"reconstruction.\n\n{text}", indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
