"""`motionrecon batch` on a LocalCluster of 1 and of 2 worker processes, and what the batch costs per clip.

    .venv/bin/python benchmarks/run_batch_benchmarks.py [--clips 100] [--rounds 3]

The clips: synthetic 30 Hz videos (motionrecon.synthesize_features) of CMU 10_02's kick
(2.25-3.45 s, 37 frames), each from its own camera (azimuth around the actor, elevation,
distance), noise (1-3 px), share of missing features (0-20%) and seed, reconstructed with CMU
10_01's kick (4.2-5.7 s) as the reference, with the default options (figures included). One
manifest row per clip.

Measured, in this order:
* bare: ``motionrecon.reconstruct()`` of every clip in this process on one thread, its inputs
  already loaded: the compute a clip needs;
* in-process job: ``motionrecon.batch._run_job`` of every clip in this process (what a worker
  runs: read the files, reconstruct, write the result folder);
* batches: ``motionrecon.batch.run(..., force=True)`` of all the clips on an already started
  LocalCluster of 1 worker and on one of 2 workers (one thread each), the two alternating, the
  first of each pair chosen at random per round; wall time from the call to its return (the
  manifest's checks, the hashes, the scheduling, the results and the summary included).
Both clusters are warmed up first (each worker imports motionrecon). Writes
benchmarks/results/batch_benchmarks.{json,md} (with fewer than 100 clips, a smoke run:
batch_benchmarks_quick.{json,md}): per setting min / median / max clips per second, per round the
ratio of 2 workers' rate to 1 worker's (min / median / max), and the per-clip overhead of the
batch machinery: a 1-worker batch's seconds per clip less its jobs' mean time on the worker (paired
per batch), less the in-process job's, and less the bare reconstruct().
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import motionrecon as mr  # noqa: E402
from bench_results import write_results  # noqa: E402
from motionrecon import batch  # noqa: E402
from motionrecon.features import TrackingCamera, load_features, save_features, synthesize_features  # noqa: E402

DATA = ROOT / "data" / "mocap"
REFERENCE = DATA / "cmu_10_01_soccer_kick.bvh"


def make_clips(work: Path, n: int) -> list[dict]:
    """n synthetic videos of 10_02's kick, each its own view and noise; the manifest's rows."""
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    keys = mr.load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    mr.save_keytimes(keys, work / "keytimes.json")
    rng = random.Random(0)
    rows = []
    for i in range(n):
        camera = TrackingCamera(azimuth=360.0 * i / n, elevation=rng.uniform(0.0, 20.0),
                                distance=rng.uniform(4.5, 8.0))
        video = synthesize_features(actor, camera, fps=30.0, noise_px=rng.uniform(1.0, 3.0),
                                    occlusion=rng.uniform(0.0, 0.2), seed=i, start=2.25, end=3.45)
        save_features(video, work / f"clip{i:03d}.json")
        rows.append({"name": f"clip{i:03d}", "features": str(work / f"clip{i:03d}.json"),
                     "keytimes": str(work / "keytimes.json"), "reference": str(REFERENCE),
                     "options": {"reference_range": "4.2:5.7"}})
    return rows


def bare_seconds(jobs: list[batch.Job]) -> list[float]:
    """reconstruct() alone per clip, one thread, the inputs loaded beforehand."""
    from motionrecon.keytimes import clip_part
    from motionrecon.reconstruct import ReconstructOptions, reconstruct

    ref = mr.load_bvh(REFERENCE)
    part = clip_part(ref, mr.load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json"), 4.2, 5.7)
    video_keys = mr.load_keytimes(jobs[0].keytimes, part.motion.skeleton)
    options = ReconstructOptions(num_threads=1)
    out = []
    for job in jobs:
        features = load_features(job.features, part.motion.skeleton)
        t = time.perf_counter()
        reconstruct(part.motion, features, part.keytimes, video_keys, options)
        out.append(time.perf_counter() - t)
    return out


def in_process_seconds(jobs: list[batch.Job], work: Path) -> list[float]:
    """What a worker runs per clip (batch._run_job), here: files read, reconstruct, folder written."""
    out = []
    for job in jobs:
        spec = {"name": job.name, "features": job.features, "keytimes": job.keytimes,
                "reference": job.reference, "library": job.library, "args": job.args, "threads": 1,
                "files": job.files(), "mark": "{}\n", "out": str(work / "in_process" / job.name)}
        t = time.perf_counter()
        record = batch._run_job(spec)
        out.append(time.perf_counter() - t)
        if record["status"] != "done":
            raise SystemExit(f"{job.name}: {record.get('error')}")
    return out


def summary(values: list[float]) -> dict:
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=3, help="batches of each setting (at least 2)")
    args = parser.parse_args()
    if args.rounds < 2 or args.clips < 2:
        raise SystemExit("give --rounds 2 or more and --clips 2 or more")
    import logging

    import distributed

    logging.getLogger("distributed").setLevel(logging.WARNING)  # the clusters' start and close notes
    work = Path(tempfile.mkdtemp(prefix="motionrecon-batch-bench-"))
    clusters = {}
    try:
        rows = make_clips(work, args.clips)
        manifest = work / "jobs.json"
        manifest.write_text(json.dumps({"jobs": rows}))
        jobs = batch.load_manifest(manifest)
        bare = bare_seconds(jobs)
        in_process = in_process_seconds(jobs, work)
        started = {}
        for n in (1, 2):
            t = time.perf_counter()
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                               resources={batch.RESOURCE: 1}, dashboard_address=":0")
            clusters[n] = (cluster, distributed.Client(cluster))
            batch.run(jobs[:2 * n], work / f"warm{n}", client=clusters[n][1], force=True)
            started[n] = time.perf_counter() - t
        rng = random.Random(1)
        walls: dict[int, list[float]] = {1: [], 2: []}
        job_seconds: list[float] = []  # per 1-worker batch: the mean of its jobs' times on the worker
        for r in range(args.rounds):
            order = [1, 2] if rng.random() < 0.5 else [2, 1]
            for n in order:
                t = time.perf_counter()
                results = batch.run(jobs, work / f"out{n}", client=clusters[n][1], force=True)
                walls[n].append(time.perf_counter() - t)
                failed = [x for x in results if x.status != "done"]
                if failed:
                    raise SystemExit(f"{failed[0].name}: {failed[0].error}")
                if n == 1:
                    job_seconds.append(statistics.mean(x.seconds for x in results))
            print(f"round {r + 1}: 1 worker {args.clips / walls[1][-1]:.2f} clips/s, 2 workers "
                  f"{args.clips / walls[2][-1]:.2f} clips/s", flush=True)
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
        shutil.rmtree(work, ignore_errors=True)

    n = args.clips
    rate = {k: [n / w for w in v] for k, v in walls.items()}
    ratio = [b / a for a, b in zip(rate[1], rate[2])]
    per_clip_1 = [w / n for w in walls[1]]
    bare_mean = statistics.mean(bare)
    job_mean = statistics.mean(in_process)
    worker_mean = statistics.mean(job_seconds)  # (the overhead against it is paired per batch)
    data = {
        "clips": n, "rounds": args.rounds, "video_frames": 37, "threads_per_worker": 1,
        "bare_reconstruct_s": {**summary(bare), "mean": bare_mean},
        "in_process_job_s": {**summary(in_process), "mean": job_mean},
        "worker_job_s_mean": worker_mean,
        "cluster_start_and_warm_up_s": {str(k): v for k, v in started.items()},
        "batch_wall_s": {str(k): v for k, v in walls.items()},
        "clips_per_s": {str(k): summary(v) for k, v in rate.items()},
        "ratio_2_to_1_workers": summary(ratio),
        "overhead_per_clip_s": {
            "over_in_process_job": summary([p - job_mean for p in per_clip_1]),
            "over_bare_reconstruct": summary([p - bare_mean for p in per_clip_1]),
            "over_worker_job_time": summary([p - w for p, w in zip(per_clip_1, job_seconds)]),
        },
    }
    o = data["overhead_per_clip_s"]
    lines = [
        f"{n} clips (37-frame synthetic videos of CMU 10_02's kick, reference CMU 10_01), {args.rounds} "
        "batches per setting, 1- and 2-worker batches alternating; one thread per worker.", "",
        "| setting | clips/s min | median | max |", "|---|---:|---:|---:|",
        *(f"| {k} worker{'s' if k > 1 else ''} | {min(v):.2f} | {statistics.median(v):.2f} | {max(v):.2f} |"
          for k, v in rate.items()),
        "", f"Ratio of 2 workers' clips/s to 1 worker's, per round: min {min(ratio):.2f}, median "
            f"{statistics.median(ratio):.2f}, max {max(ratio):.2f}.", "",
        "Per clip (ms): | mean |", "|---|---:|",
        f"| bare reconstruct(), inputs loaded, 1 thread | {bare_mean * 1e3:.1f} |",
        f"| in-process job (read, reconstruct, write the folder) | {job_mean * 1e3:.1f} |",
        f"| the job as timed on the worker (1-worker batches) | {worker_mean * 1e3:.1f} |",
        f"| 1-worker batch, wall / clips (median) | {statistics.median(per_clip_1) * 1e3:.1f} |",
        "", "Overhead of the batch machinery per clip, 1-worker batch (ms; min / median / max over rounds):",
        "", "| against | min | median | max |", "|---|---:|---:|---:|",
        *(f"| {label} | {o[key]['min'] * 1e3:.1f} | {o[key]['median'] * 1e3:.1f} | "
          f"{o[key]['max'] * 1e3:.1f} |"
          for key, label in (("over_worker_job_time", "the job's time on the worker (scheduling, "
                                                      "serialisation, results, checks and summary)"),
                             ("over_in_process_job", "the in-process job"),
                             ("over_bare_reconstruct", "bare reconstruct()"))),
        "", f"Cluster start and warm-up (s): 1 worker {started[1]:.1f}, 2 workers {started[2]:.1f} "
            "(not in the rates).",
    ]
    text = "\n".join(lines)
    stem = "batch_benchmarks" if n >= 100 else "batch_benchmarks_quick"
    write_results(stem, data, "Batch benchmarks (motionrecon batch on Dask distributed)",
                  f"Command: `.venv/bin/python benchmarks/run_batch_benchmarks.py --clips {n} --rounds "
                  f"{args.rounds}` ({os.cpu_count()} cores)\n\n{text}", indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
