"""Multilevel B-spline fit + evaluate, side by side with scipy's cubic splines.

Run by ``make bench``. 40 channels (a 40-DOF displacement map) sampled at 24 Hz
with 0.01 noise on smooth signals, 51 and 3000 samples, finest knot spacing 1 and 4
samples, evaluated at 120 Hz over the same span. In one run:
  * bench_multilevel_bspline (Google Benchmark, C++),
  * from Python: motionrecon.displacement.MultilevelBSpline.fit + evaluate,
    scipy.interpolate.make_lsq_spline (cubic, knots at the same spacing) and
    scipy.interpolate.make_smoothing_spline (GCV-chosen smoothing, per channel),
with the fit error of each: RMS against the noise-free signals at the 120 Hz times.
Writes benchmarks/results/mba_benchmarks.{json,md}.
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

import numpy as np
from scipy.interpolate import make_lsq_spline, make_smoothing_spline

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))

import motionrecon as mr  # noqa: E402
from bench_results import write_results  # noqa: E402
from run_fk_benchmarks import run_google_benchmark  # noqa: E402


def signals(t: np.ndarray) -> np.ndarray:
    c = np.arange(40)
    return 0.3 * np.sin(2.0 * t[:, None] + c) + 0.1 * np.cos(5.0 * t[:, None] * (1 + c % 3))


def data(samples: int):
    rng = np.random.default_rng(1)
    t = np.arange(samples) / 24.0
    z = signals(t) + rng.normal(scale=0.01, size=(samples, 40))
    dense = np.minimum(np.arange((samples - 1) * 5 + 1) / 120.0, t[-1])
    return t, z, dense, signals(dense)


def best_us(fn, number: int) -> float:
    return float(min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6)


def lsq_knots(t: np.ndarray, spacing: float) -> np.ndarray:
    """Interior knots at the spacing; at spacing 1 sample there would be more
    coefficients than samples, so the first and last interior knots are dropped
    until there are not (the not-a-knot choice)."""
    inner = np.arange(t[0] + spacing, t[-1] - 1e-9, spacing)
    while len(inner) + 4 > len(t):
        inner = inner[1:-1]
    return np.concatenate([[t[0]] * 4, inner, [t[-1]] * 4])


def python_side_by_side() -> list[dict]:
    rows = []
    for samples in (51, 3000):
        t, z, dense, truth = data(samples)
        number = 200 if samples == 51 else 5
        for spacing in (1, 4):
            h = spacing / 24.0

            def ours(t=t, z=z, h=h, dense=dense):
                return mr.displacement.MultilevelBSpline.fit(t, z, h).evaluate(dense)

            knots = lsq_knots(t, h)

            def lsq(t=t, z=z, knots=knots, dense=dense):
                return make_lsq_spline(t, z, knots, k=3)(dense)

            row = {
                "samples": samples,
                "spacing": spacing,
                "ours_us": best_us(ours, number),
                "lsq_us": best_us(lsq, number),
                "ours_rms": float(np.sqrt(np.mean((ours() - truth) ** 2))),
                "lsq_rms": float(np.sqrt(np.mean((lsq() - truth) ** 2))),
            }
            if spacing == 1:  # the smoothing spline has no knot spacing: once per size
                smooth = lambda t=t, z=z, dense=dense: make_smoothing_spline(t, z)(dense)  # noqa: E731
                t0 = timeit.default_timer()
                result = smooth()  # one call: its GCV takes seconds on 3000 samples
                row["smoothing_us"] = (timeit.default_timer() - t0) * 1e6
                row["smoothing_rms"] = float(np.sqrt(np.mean((result - truth) ** 2)))
            rows.append(row)
    return rows


def table(cpp: dict[str, float], rows: list[dict]) -> str:
    lines = [
        "| samples x 40 ch, spacing | C++ fit+eval (µs) | Python ours (µs) | scipy make_lsq_spline (µs) | "
        "ratio lsq/ours | scipy make_smoothing_spline (µs) | RMS error: ours / lsq / smoothing |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        key = f"BM_FitEvaluate/samples:{r['samples']}/spacing:{r['spacing']}"
        smooth_t = f"{r['smoothing_us']:.0f}" if "smoothing_us" in r else "—"
        smooth_e = f"{r['smoothing_rms']:.4f}" if "smoothing_rms" in r else "—"
        lines.append(
            f"| {r['samples']}, {r['spacing']} | {cpp[key] / 1e3:.1f} | {r['ours_us']:.1f} | "
            f"{r['lsq_us']:.1f} | {r['lsq_us'] / r['ours_us']:.2f} | {smooth_t} | {r['ours_rms']:.4f} / "
            f"{r['lsq_rms']:.4f} / {smooth_e} |")
    lines += ["", "Noise on the samples: 0.01 RMS. Errors against the noise-free signals at 120 Hz. "
                  "Ratio > 1: we are faster."]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", default=str(ROOT / "build" / "cpp"))
    args = parser.parse_args()
    cpp = run_google_benchmark(Path(args.build_dir) / "benchmarks" / "bench_multilevel_bspline")
    rows = python_side_by_side()
    text = table(cpp, rows)
    write_results("mba_benchmarks", {"cpp_ns": cpp, "python": rows}, "Multilevel B-spline benchmarks", text,
                  indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
