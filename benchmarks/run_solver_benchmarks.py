"""The per-frame pose + camera solver: our C++ kernels, and side by side with scipy.

Run by ``make bench``. In one run it
  1. runs bench_pose_solver (Google Benchmark: one frame with each strategy and backend, ours
     and ceres::Problem, and the 51-frame clip on 1 and 2 threads),
  2. solves the same kind of clip from Python with motionrecon.solver.solve_frames and with
     scipy.optimize.least_squares on the same objective (eq. 5: the same features,
     prior weight, start camera and analytic Jacobian from our FK), frame by frame,
     paired: each frame by both, alternating which goes first, three rounds,
and writes benchmarks/results/solver_benchmarks.{json,md}.
The data: CMU 10_01 (a kick) seen from the side at 24 Hz around the ball impact, 17
joint features with 0.002 normalised-units noise; reference: CMU 10_02, aligned on its
impact; 51 frames; the 40-DOF map.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))

import motionrecon as mr  # noqa: E402
from bench_results import write_results  # noqa: E402
from run_fk_benchmarks import run_google_benchmark  # noqa: E402

ROUNDS = 3  # of the paired scipy comparison, over the 51 frames
FEATURES = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
            "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
            "RightHand"]


def clip() -> tuple[mr.Skeleton, np.ndarray, np.ndarray]:
    truth = mr.load_bvh(ROOT / "data" / "mocap" / "cmu_10_01_soccer_kick.bvh")
    ref = mr.load_bvh(ROOT / "data" / "mocap" / "cmu_10_02_soccer_kick.bvh")
    s = truth.skeleton
    k = mr.kinematics.Kinematics(s)
    idx = [s.point_index(n) for n in FEATURES]
    rng = np.random.default_rng(42)
    frames = [597 + 5 * (i - 25) for i in range(51)]
    rframes = [350 + 5 * (i - 25) for i in range(51)]
    feats = np.zeros((51, len(idx), 2))
    for i, f in enumerate(frames):
        pts = k.forward(np.zeros(3), truth.rotations[f])[idx]
        feats[i] = mr.solver.project(pts, np.array([0.05, 1.45, 0.0]), 2.4, np.zeros(2))
    feats += rng.normal(scale=0.002, size=feats.shape)
    return s, ref.rotations[rframes], feats


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def right_jacobian(phi: np.ndarray) -> np.ndarray:
    t = np.linalg.norm(phi)
    k = skew(phi)
    if t < 1e-6:
        return np.eye(3) - 0.5 * k + k @ k / 6.0
    return np.eye(3) - (1 - math.cos(t)) / t**2 * k + (t - math.sin(t)) / t**3 * (k @ k)


def scipy_frame(k: mr.kinematics.Kinematics, idx: list[int], ref: np.ndarray, feats: np.ndarray,
                start: np.ndarray, omega: float) -> tuple[float, float, int]:
    """eq. 5 of one frame with scipy (weak perspective, root feature present).

    Returns (seconds, eq13, nfev)."""
    n = mr._core.solver_dof_count(k.skeleton)
    root_img = feats[0]
    obs = feats[1:]
    pts_idx = idx[1:]
    sw = math.sqrt(omega)

    def unpack(x):
        return np.concatenate([np.zeros(3), x[:n]]), x[n : n + 3], x[n + 3]

    def fun(x):
        dofs, r, g = unpack(x)
        pos, _ = k.jacobian(np.zeros(3), ref, dofs, pts_idx)
        rot = mr._core.quat_exp(r)
        c = _rotate(rot, pos)
        u = root_img + c[:, :2] / g
        return np.concatenate([(obs - u).ravel(), sw * x[:n]])

    def jac(x):
        dofs, r, g = unpack(x)
        pos, jp = k.jacobian(np.zeros(3), ref, dofs, pts_idx)
        rmat = _matrix(mr._core.quat_exp(r))
        c = pos @ rmat.T
        jl = right_jacobian(-r)
        m = len(pts_idx)
        out = np.zeros((2 * m + n, n + 4))
        for i in range(m):
            du_dp = rmat[:2] / g
            out[2 * i : 2 * i + 2, :n] = -du_dp @ jp[i][:, 3:]
            out[2 * i : 2 * i + 2, n : n + 3] = -((-skew(c[i]) @ jl)[:2] / g)
            out[2 * i : 2 * i + 2, n + 3] = c[i, :2] / g**2
        out[2 * m :, :n] = sw * np.eye(n)
        return out

    x0 = np.concatenate([np.zeros(n), start[:3], [start[3]]])
    t0 = time.perf_counter()
    res = least_squares(fun, x0, jac=jac, method="lm", xtol=1e-8, ftol=1e-6, gtol=1e-10)
    seconds = time.perf_counter() - t0
    resid = res.fun[: 2 * len(pts_idx)]
    return seconds, float(resid @ resid), int(res.nfev)


def _matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rotate(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ _matrix(q).T


def python_side_by_side() -> dict:
    s, ref, feats = clip()
    omega = mr.SolverOptions().prior_weight
    # Ours, frame by frame from Python (one call per frame, as a user would loop),
    # and the whole clip in one call.
    per_call = []
    for f in range(51):
        t0 = time.perf_counter()
        mr.solver.solve_frames(s, ref[f : f + 1], feats[f : f + 1], FEATURES, num_threads=1)
        per_call.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    whole = mr.solver.solve_frames(s, ref, feats, FEATURES, num_threads=2)
    whole_seconds = time.perf_counter() - t0
    one = mr.solver.solve_frames(s, ref, feats, FEATURES, num_threads=1)
    k = mr.kinematics.Kinematics(s)
    idx = [s.point_index(n) for n in FEATURES]
    # Paired: each frame solved by both, alternating which goes first (ABBA), for
    # ROUNDS rounds; ours timed inside C++ around the solve (sol.times), scipy around
    # least_squares, both from the same start camera.
    ours_times, scipy_times, scipy_errors, scipy_nfev, ratios = [], [], [], [], []
    turn = 0
    for _ in range(ROUNDS):
        for f in range(51):
            def ours(f: int = f) -> float:
                return float(mr.solver.solve_frames(s, ref[f : f + 1], feats[f : f + 1], FEATURES,
                                                    num_threads=1).times[0])

            def theirs(f: int = f) -> tuple[float, float, int]:
                return scipy_frame(k, idx, ref[f], feats[f], one.initial_cameras[f], omega)

            if turn % 2 == 0:
                mine = ours()
                sec, err, nfev = theirs()
            else:
                sec, err, nfev = theirs()
                mine = ours()
            turn += 1
            ours_times.append(mine)
            scipy_times.append(sec)
            scipy_errors.append(err)
            scipy_nfev.append(nfev)
            ratios.append(sec / mine)
    return {
        "ours_solve_median_us": float(np.median(ours_times) * 1e6),
        "ratio_scipy_over_ours": {"min": float(np.min(ratios)), "median": float(np.median(ratios)),
                                  "max": float(np.max(ratios)), "pairs": len(ratios)},
        "ours_python_call_per_frame_median_us": float(np.median(per_call) * 1e6),
        "ours_clip51_2threads_ms": whole_seconds * 1e3,
        "ours_eq13_mean": float(one.errors.mean()),
        "ours_iterations_mean": float(one.iterations.mean()),
        "scipy_median_us": float(np.median(scipy_times) * 1e6),
        "scipy_eq13_mean": float(np.mean(scipy_errors)),
        "scipy_nfev_mean": float(np.mean(scipy_nfev)),
        "reference_eq13_mean": float(one.initial_errors.mean()),
        "report": whole.report,
    }


# (clip as the video, its centre frame, clip as the reference, its centre frame): the
# kicks aligned on their ball impacts, the jump on two different hops' take-offs, the
# walk against itself 0.1 s later (the only walk shipped).
PAIRS = [
    ("cmu_10_01_soccer_kick.bvh", 597, "cmu_10_02_soccer_kick.bvh", 350),
    ("cmu_10_02_soccer_kick.bvh", 350, "cmu_10_05_soccer_kick.bvh", 303),
    ("cmu_10_05_soccer_kick.bvh", 303, "cmu_10_01_soccer_kick.bvh", 597),
    ("cmu_10_04_walk.bvh", 275, "cmu_10_04_walk.bvh", 287),
    ("cmu_01_01_forward_jumps.bvh", 230, "cmu_01_01_forward_jumps.bvh", 431),
]


def strategies_on_shipped_clips() -> list[dict]:
    """Alternating (Fig. 4) vs joint on every shipped clip: 51 frames at 24 Hz, side view, 0.002 noise."""
    rows = []
    for video, vc, reference, rc in PAIRS:
        truth = mr.load_bvh(ROOT / "data" / "mocap" / video)
        ref = mr.load_bvh(ROOT / "data" / "mocap" / reference)
        s = truth.skeleton
        k = mr.kinematics.Kinematics(s)
        idx = [s.point_index(n) for n in FEATURES]
        rng = np.random.default_rng(7)
        vf = [vc + 5 * (i - 25) for i in range(51)]
        rf = [rc + 5 * (i - 25) for i in range(51)]
        feats = np.stack([mr.solver.project(k.forward(np.zeros(3), truth.rotations[f])[idx],
                                            np.array([0.05, 1.45, 0.0]), 2.4, np.zeros(2)) for f in vf])
        feats += rng.normal(scale=0.002, size=feats.shape)
        row = {"video": video, "reference": reference}
        for strategy in ("joint", "alternating"):
            sol = mr.solver.solve_frames(s, ref.rotations[rf], feats, FEATURES, strategy=strategy,
                                         num_threads=1, max_rounds=100)
            row[strategy] = {
                "eq13_mean": float(sol.errors.mean()),
                "objective_mean": float(sol.objectives.mean()),
                "iterations_mean": float(sol.iterations.mean()),
                "solve_us_median": float(np.median(sol.times) * 1e6),
                "converged": int(np.count_nonzero(sol.flags & mr.solver.FrameFlag.CONVERGED)),
            }
        row["reference_eq13_mean"] = float(sol.initial_errors.mean())
        rows.append(row)
    return rows


def strategy_table(rows: list[dict]) -> str:
    lines = [
        "| video / reference | eq. 13 at reference | joint: eq. 5, eq. 13, iterations, µs | alternating: eq. "
        "5, eq. 13, iterations, µs |",
        "|---|---:|---|---|",
    ]
    for r in rows:
        j, a = r["joint"], r["alternating"]
        lines.append(
            f"| {r['video'].removeprefix('cmu_').removesuffix('.bvh')} / "
            f"{r['reference'].removeprefix('cmu_').removesuffix('.bvh')} | {r['reference_eq13_mean']:.3g} | "
            f"{j['objective_mean']:.3g}, {j['eq13_mean']:.3g}, {j['iterations_mean']:.1f}, "
            f"{j['solve_us_median']:.0f} | {a['objective_mean']:.3g}, {a['eq13_mean']:.3g}, "
            f"{a['iterations_mean']:.1f}, {a['solve_us_median']:.0f} |")
    return "\n".join(lines)


def table(cpp: dict[str, float], py: dict) -> str:
    def us(name: str) -> str:
        return f"{cpp[name] / 1e3:.0f}"

    one = "BM_SolveOneFrame/alternating:{a}/backend:{b}"
    rs = py["ratio_scipy_over_ours"]
    lines = [
        "| per-frame solve (initial camera + solve), C++, 1 thread | mean µs |",
        "|---|---:|",
        f"| joint, structured LM (default) | {us(one.format(a=0, b=0))} |",
        f"| joint, Ceres Problem, DENSE_NORMAL_CHOLESKY | {us(one.format(a=0, b=1))} |",
        f"| alternating (Fig. 4), structured LM | {us(one.format(a=1, b=0))} |",
        f"| alternating, Ceres Problem, DENSE_NORMAL_CHOLESKY | {us(one.format(a=1, b=1))} |",
        "",
        "| 51-frame clip (default options), C++ | ms |",
        "|---|---:|",
        f"| 1 thread | {cpp['BM_SolveClip51/threads:1/real_time'] / 1e6:.1f} |",
        f"| 2 threads | {cpp['BM_SolveClip51/threads:2/real_time'] / 1e6:.1f} |",
        "",
        "| side by side with scipy.optimize.least_squares (same objective, start, analytic Jacobian) | "
        "motionrecon | scipy | scipy / ours, paired per frame: min / median / max |",
        "|---|---:|---:|---|",
        f"| median per-frame solve (µs) | {py['ours_solve_median_us']:.0f} | {py['scipy_median_us']:.0f} | "
        f"{rs['min']:.1f} / {rs['median']:.1f} / {rs['max']:.1f} ({rs['pairs']} pairs) |",
        f"| mean eq. 13 error after the solve | {py['ours_eq13_mean']:.3g} | {py['scipy_eq13_mean']:.3g} | |",
        "",
        f"From Python: one solve_frames call per frame {py['ours_python_call_per_frame_median_us']:.0f} µs "
        "median (initial camera, solve and conversion); the whole clip in one call on 2 threads "
        f"{py['ours_clip51_2threads_ms']:.1f} ms. Mean eq. 13 at the reference pose and initial camera: "
        f"{py['reference_eq13_mean']:.3g}; mean iterations {py['ours_iterations_mean']:.1f}; scipy mean "
        f"function evaluations {py['scipy_nfev_mean']:.1f}.",
        "",
        py["report"],
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", default=str(ROOT / "build" / "cpp"))
    args = parser.parse_args()
    cpp = run_google_benchmark(Path(args.build_dir) / "benchmarks" / "bench_pose_solver")
    py = python_side_by_side()
    py["strategies"] = strategies_on_shipped_clips()
    text = (table(cpp, py) + "\n\nAlternating vs joint on every shipped clip (means over 51 frames; "
            "µs = median solve):\n\n" + strategy_table(py["strategies"]))
    write_results("solver_benchmarks", {"cpp_ns": cpp, "python": py}, "Pose solver benchmarks", text,
                  indent=2)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
