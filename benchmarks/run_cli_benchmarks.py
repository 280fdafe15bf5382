"""Whole `motionrecon` processes as a user starts them: start-up, `--help`, and `reconstruct`.

    .venv/bin/python benchmarks/run_cli_benchmarks.py [--rounds 15]

Commands (each a new process, wall time from spawn to exit):
* bare Python (`python -c pass`): the floor every command pays;
* `motionrecon --help`;
* `motionrecon reconstruct` on the demo's inputs (CMU 10_01's kick as the reference, 4.2-5.7 s;
  CMU 10_02's kick seen by a synthetic 30 Hz camera, 37 frames, focal length estimated), with
  the figures and with `--no-figures`;
* the same on a 51-frame video of the same kick (41.7 Hz);
* that 51-frame `--no-figures` run through the same `main()` with Python's ordinary exit
  instead of the command's `os._exit` (docs/cli.md): the teardown the command skips.
A round runs every command once, in a new random order, so that a busy moment of the machine
falls on a random command rather than on one. Writes benchmarks/results/cli_benchmarks.{json,md}
with min / median / max per command and the paired ratio to bare Python per round.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_results import write_results  # noqa: E402

PY = sys.executable
CLI = str(Path(sys.executable).with_name("motionrecon"))
DATA = ROOT / "data" / "mocap"


def inputs(work: Path) -> dict[str, tuple[Path, Path]]:
    """The demo's features and keytimes (written by `motionrecon demo`), and a 51-frame video."""
    import motionrecon as mr
    from motionrecon.features import TrackingCamera, save_features, synthesize_features

    demo = work / "demo"
    subprocess.run([CLI, "demo", "--out", str(demo), "--no-figures", "--quiet"], check=True,
                   capture_output=True)
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    f51 = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0,
                                                    focal_length=2.0),
                              fps=50 / 1.2, noise_px=2.0, occlusion=0.1, seed=1, start=2.25, end=3.45)
    if f51.num_frames != 51:
        raise SystemExit(f"the 51-frame video has {f51.num_frames} frames")
    save_features(f51, work / "features51.json")
    return {"demo (37 frames)": (demo / "features.json", demo / "keytimes.json"),
            "51 frames": (work / "features51.json", demo / "keytimes.json")}


def commands(work: Path) -> dict[str, list[str]]:
    out = {"bare Python": [PY, "-c", "pass"], "motionrecon --help": [CLI, "--help"]}
    for name, (features, keytimes) in inputs(work).items():
        base = [CLI, "reconstruct", "--reference", str(DATA / "cmu_10_01_soccer_kick.bvh"),
                "--reference-range", "4.2:5.7", "--features", str(features), "--keytimes", str(keytimes),
                "--quiet"]
        out[f"reconstruct, {name}, figures"] = base + ["--out", str(work / "out-figures")]
        out[f"reconstruct, {name}, --no-figures"] = base + ["--out", str(work / "out-plain"), "--no-figures"]
    plain = out["reconstruct, 51 frames, --no-figures"]
    out["reconstruct, 51 frames, --no-figures, ordinary exit"] = [PY, "-c", ORDINARY_EXIT] + plain[1:]
    return out


# The command's own start (one BLAS thread) and main(), then Python's exit with its teardown.
ORDINARY_EXIT = ("import os, sys\nos.environ.setdefault('OPENBLAS_NUM_THREADS', '1')\n"
                 "from motionrecon.cli import main\nsys.exit(main())")


# As on a user's machine: Python writes (and then reads) the .pyc files. A shell that sets
# PYTHONDONTWRITEBYTECODE would make every run compile the package's modules again (the
# command line's own module alone is ~11 ms of it).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def run_once(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()}")
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="motionrecon-cli-bench-"))
    try:
        cmds = commands(work)
        for cmd in cmds.values():  # warm-up: the page cache, the .pyc files
            run_once(cmd)
        rng = random.Random(0)
        times: dict[str, list[float]] = {name: [] for name in cmds}
        for _ in range(args.rounds):
            order = list(cmds)
            rng.shuffle(order)
            for name in order:
                times[name].append(run_once(cmds[name]))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    bare = times["bare Python"]
    rows = []
    for name, t in times.items():
        over = [a - b for a, b in zip(t, bare)]
        rows.append({"command": name, "min_s": min(t), "median_s": statistics.median(t), "max_s": max(t),
                     "over_bare_python_median_s": statistics.median(over), "rounds": len(t)})
    lines = ["| command | min ms | median ms | max ms | median above bare Python, paired per round (ms) |",
             "|---|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['command']} | {r['min_s'] * 1e3:.0f} | {r['median_s'] * 1e3:.0f} | "
                     f"{r['max_s'] * 1e3:.0f} | {r['over_bare_python_median_s'] * 1e3:.0f} |")
    fast = times["reconstruct, 51 frames, --no-figures"]
    ordinary = times["reconstruct, 51 frames, --no-figures, ordinary exit"]
    ratios = [a / b for a, b in zip(fast, ordinary)]
    saved = statistics.median(b - a for a, b in zip(fast, ordinary))
    exit_pair = {"ratio_min": min(ratios), "ratio_median": statistics.median(ratios),
                 "ratio_max": max(ratios), "saved_median_s": saved}
    lines.append("")
    lines.append(f"The command's os._exit against the ordinary exit (51 frames, --no-figures), paired per "
                 f"round: ratio min {min(ratios):.2f} / median {statistics.median(ratios):.2f} / max "
                 f"{max(ratios):.2f}, median {saved * 1e3:.0f} ms saved.")
    text = "\n".join(lines)
    write_results("cli_benchmarks", {"rows": rows, "exit_pair": exit_pair}, "Command-line benchmarks",
                  f"Whole processes, {args.rounds} rounds, every command once per round in random order.\n\n"
                  "Command: `.venv/bin/python benchmarks/run_cli_benchmarks.py --rounds "
                  f"{args.rounds}`\n\n{text}",
                  indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
