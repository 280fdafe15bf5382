"""Forward kinematics + Jacobian: motionrecon next to Pinocchio, from C++ and from Python.

Run by ``make bench``. In one run it
  1. runs our Google Benchmark binary (bench_forward_kinematics),
  2. builds and runs the C++ side-by-side binary (benchmarks/peers/pinocchio), which
     first checks that both libraries agree on the points, the joint Jacobians (tangent
     and exact d/dtheta) and the point Jacobians; its benchmarks run with Google
     Benchmark's random interleaving, and each of ours is paired with its Pinocchio
     counterpart by repetition index,
  3. times the same calls from Python (motionrecon._core vs the `pin` module), after the
     same checks, in blocks that alternate which library goes first (ABBA),
and writes benchmarks/results/fk_benchmarks.json (with the machine context and the
command) and fk_benchmarks.md, and prints the table. Ratios are Pinocchio time / ours
(> 1: we are faster), one per pair, summarised as min / median / max.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))

from bench_results import write_results  # noqa: E402  (re-exported for the other scripts)


def run_google_benchmark(binary: Path, env: dict | None = None, repetitions: int = 5,
                         min_time: float = 0.2) -> dict[str, float]:
    """{benchmark name: median ns per call} over ``repetitions`` repetitions."""
    out = subprocess.run(
        [str(binary), "--benchmark_format=json", f"--benchmark_repetitions={repetitions}",
         f"--benchmark_min_time={min_time}"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout
    rows = json.loads(out)["benchmarks"]
    result = {}
    for r in rows:
        if r.get("aggregate_name") == "median":
            scale = {"ns": 1.0, "us": 1e3, "ms": 1e6}[r["time_unit"]]
            result[r["run_name"]] = r["real_time"] * scale
    return result


def run_interleaved(binary: Path, env: dict, repetitions: int,
                    min_time: float) -> dict[str, dict[str, list[float]]]:
    """Every benchmark of ``binary``, its repetitions randomly interleaved with the others':
    {name: {"cpu_ns": [...], "real_ns": [...]}}, both lists indexed by repetition_index."""
    out = subprocess.run(
        [str(binary), "--benchmark_format=json", f"--benchmark_repetitions={repetitions}",
         f"--benchmark_min_time={min_time}", "--benchmark_enable_random_interleaving=true"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout
    runs: dict[str, dict[str, list[float]]] = {}
    for r in json.loads(out)["benchmarks"]:
        if r.get("run_type") != "iteration":
            continue
        scale = {"ns": 1.0, "us": 1e3, "ms": 1e6}[r["time_unit"]]
        entry = runs.setdefault(r["run_name"],
                                {"cpu_ns": [np.nan] * repetitions, "real_ns": [np.nan] * repetitions})
        entry["cpu_ns"][r["repetition_index"]] = r["cpu_time"] * scale
        entry["real_ns"][r["repetition_index"]] = r["real_time"] * scale
    for name, entry in runs.items():
        if any(np.isnan(entry["cpu_ns"])):
            raise RuntimeError(f"{binary.name}: {name} is missing repetitions")
    return runs


def build_peer(build_dir: Path) -> Path:
    prefix = ROOT / "build" / "bench-prefix"
    subprocess.run(["cmake", "--install", str(build_dir), "--prefix", str(prefix)], check=True,
                   capture_output=True)
    peer_build = ROOT / "build" / "bench-peers"
    subprocess.run(
        ["cmake", "-S", str(ROOT / "benchmarks" / "peers" / "pinocchio"), "-B", str(peer_build), "-G",
         "Ninja", "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={prefix};{cmeel_prefix()}",
         f"-DMOTIONRECON_DATA_DIR={ROOT / 'data'}"],
        check=True, capture_output=True,
    )
    subprocess.run(["cmake", "--build", str(peer_build)], check=True, capture_output=True)
    return peer_build / "bench_fk_vs_pinocchio"


def cmeel_prefix() -> str:
    import site

    for d in site.getsitepackages():
        p = Path(d) / "cmeel.prefix"
        if p.is_dir():
            return str(p)
    raise RuntimeError("pip package `pin` (cmeel.prefix) not found; run scripts/setup.sh bench")


def summary(ratios: list[float]) -> dict[str, float]:
    return {"min": float(np.min(ratios)), "median": float(np.median(ratios)), "max": float(np.max(ratios))}


def pair(ours: list[float], theirs: list[float]) -> dict:
    """One ratio theirs / ours per pair, with the median times."""
    ratios = [t / o for o, t in zip(ours, theirs)]
    return {"ours_ns": ours, "pinocchio_ns": theirs, "ratios": ratios, "ratio": summary(ratios),
            "ours_median_ns": float(np.median(ours)), "pinocchio_median_ns": float(np.median(theirs))}


def ns_per_call(fn, number: int) -> float:
    """CPU time of ``number`` calls, ns per call."""
    return timeit.Timer(fn, timer=time.process_time).timeit(number) / number * 1e9


def abba(ours, theirs, blocks: int, block_seconds: float) -> dict:
    """``blocks`` timed blocks of each, block b running ours first when b is even and
    Pinocchio first when b is odd; a ratio per block."""
    for fn in (ours, theirs):  # warm up, and size the blocks on the slower of the two
        fn()
    slower = max(ns_per_call(ours, 20), ns_per_call(theirs, 20))
    number = max(10, int(block_seconds * 1e9 / slower))
    t_ours, t_theirs = [], []
    for b in range(blocks):
        if b % 2 == 0:
            t_ours.append(ns_per_call(ours, number))
            t_theirs.append(ns_per_call(theirs, number))
        else:
            t_theirs.append(ns_per_call(theirs, number))
            t_ours.append(ns_per_call(ours, number))
    return {**pair(t_ours, t_theirs), "calls_per_block": number}


def check_close(what: str, a: np.ndarray, b: np.ndarray, tolerance: float) -> None:
    worst = float(np.abs(np.asarray(a) - np.asarray(b)).max())
    if not worst < tolerance:
        raise SystemExit(f"the two libraries disagree on {what}: max difference {worst:g} > {tolerance:g}")


def python_side_by_side(blocks: int, block_seconds: float) -> dict[str, dict]:
    import pinocchio as pin

    import motionrecon as mr
    from pinocchio_model import PinocchioSkeleton

    motion = mr.load_bvh(ROOT / "data" / "mocap" / "cmu_10_01_soccer_kick.bvh")
    s = motion.skeleton
    frame = 200
    root, rots = motion.root_positions[frame], motion.rotations[frame]
    theta = 0.3 * np.sin(1.7 * np.arange(s.dof_map.num_dofs) + 0.4)
    # The base pose in the model (rows from base + theta) and a free-flyer model (rows from the pose).
    ps, posed = PinocchioSkeleton(s, root, rots), PinocchioSkeleton(s, root, rots, free_flyer=True)
    model, data, q0 = ps.model, ps.data, ps.neutral
    q = pin.integrate(model, q0, theta)
    q_posed = posed.configuration(theta)
    k = mr.kinematics.Kinematics(s)
    pose_root, pose_rots = k.apply_dofs(root, rots, theta)
    names17 = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
               "RightFoot", "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm",
               "RightForeArm", "RightHand"]
    idx17 = [s.point_index(n) for n in names17]
    frames17 = [ps.frame_ids[i] for i in idx17]
    lwa, arg1 = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, pin.ArgumentPosition.ARG1

    # Pinocchio's counterparts of our calls. The exact d/dtheta is J(q0 (+) theta) times
    # dIntegrate/dv; dIntegrateTransport multiplies from the left, so it is given J^T and
    # -theta (Jexp3(-v) = Jexp3(v)^T; the identity for the translation and revolute joints).
    def pin_fk_pose():
        pin.forwardKinematics(posed.model, posed.data, q_posed)
        pin.updateFramePlacements(posed.model, posed.data)

    def pin_fk_dofs():
        pin.forwardKinematics(model, data, pin.integrate(model, q0, theta))
        pin.updateFramePlacements(model, data)

    def pin_tangent():
        return pin.computeJointJacobians(posed.model, posed.data, q_posed)

    def pin_exact():
        j = pin.computeJointJacobians(model, data, pin.integrate(model, q0, theta))
        return pin.dIntegrateTransport(model, q0, -theta, j.T, arg1).T

    def pin_points_kernel():
        exact = pin_exact()
        pin.updateFramePlacements(model, data)
        return exact

    def pin_points(frames):
        def f():
            data.J[:] = pin_exact()  # getFrameJacobian reads data.J (and places the frame itself)
            return [pin.getFrameJacobian(model, data, fid, lwa) for fid in frames]
        return f

    # The checks before timing: the same points, joint axes and point Jacobians.
    points = k.forward(pose_root, pose_rots)
    check_close("the 38 point positions (m)", points, ps.point_positions(q), 1e-12)
    check_close("the 38 point positions, free flyer (m)", points, posed.point_positions(q_posed), 1e-12)
    check_close("the hand-built configuration", q, ps.configuration(theta), 1e-12)
    dof_joint_is_root_translation = np.arange(s.dof_map.num_dofs) < 3

    def axes_of(jac):
        return np.where(dof_joint_is_root_translation[:, None], jac[:3].T, jac[3:].T)

    tangent_axes = k.dof_axes(pose_root, pose_rots)
    tangent = pin.computeJointJacobians(model, data, q).copy()
    check_close("the tangent-space joint Jacobian", axes_of(tangent), tangent_axes, 1e-9)
    # A free flyer's translation is along its own axes: its rotation columns only.
    check_close("the tangent-space joint Jacobian, free flyer", pin_tangent()[3:, 3:].T, tangent_axes[3:],
                1e-9)
    exact = pin_exact()
    check_close("dIntegrateTransport vs J * dIntegrate", exact,
                tangent @ pin.dIntegrate(model, q0, theta, arg1), 1e-12)
    check_close("the exact joint Jacobian d/dtheta", axes_of(exact), k.dof_axes(root, rots, theta), 1e-9)
    theirs = np.array([j[:3] for j in pin_points(ps.frame_ids)()])
    check_close("the exact point Jacobians", theirs, k.jacobian(root, rots, theta)[1], 1e-9)

    rows = {
        "fk_pose": (lambda: k.forward(pose_root, pose_rots), pin_fk_pose),
        "fk_dofs": (lambda: k.forward(*k.apply_dofs(root, rots, theta)), pin_fk_dofs),
        "joint_jacobian_tangent": (lambda: k.dof_axes(pose_root, pose_rots), pin_tangent),
        "joint_jacobian_exact": (lambda: k.dof_axes(root, rots, theta), pin_exact),
        "point_jacobian_38": (lambda: k.jacobian(root, rots, theta), pin_points_kernel),
        "point_jacobian_17": (lambda: k.jacobian(root, rots, theta, idx17), pin_points_kernel),
        "point_jacobian_38_per_point": (lambda: k.jacobian(root, rots, theta), pin_points(ps.frame_ids)),
        "point_jacobian_17_per_point": (lambda: k.jacobian(root, rots, theta, idx17), pin_points(frames17)),
    }
    return {key: abba(ours, theirs, blocks, block_seconds) for key, (ours, theirs) in rows.items()}


# (key, label, C++ ours, C++ Pinocchio, what the row compares)
ROWS = [
    ("fk_pose", "FK, one pose (38 points)", "BM_Ours_FkPose", "BM_Pinocchio_FkPose",
     "ours: ForwardKinematics from the pose's local rotations; Pinocchio (free-flyer model): "
     "forwardKinematics + updateFramePlacements from the pose's configuration"),
    ("fk_dofs", "FK from base pose + DOF vector", "BM_Ours_FkDofs", "BM_Pinocchio_FkDofs",
     "ours: PoseWithDofs (one exp per DOF joint, then FK); Pinocchio: q = integrate(q0, theta), then "
     "forwardKinematics + updateFramePlacements. Python: ours apply_dofs + forward (2 calls), Pinocchio 3 "
     "calls"),
    ("joint_jacobian_tangent", "FK + joint Jacobian, tangent space", "BM_Ours_JointJacobianTangent",
     "BM_Pinocchio_JointJacobianTangent",
     "the world axis of every DOF at the evaluated pose; ours: ForwardKinematics + DofAxes(theta = nullptr); "
     "Pinocchio (free-flyer model): computeJointJacobians from the pose's configuration"),
    ("joint_jacobian_exact", "FK + joint Jacobian, exact d/dtheta", "BM_Ours_JointJacobianExact",
     "BM_Pinocchio_JointJacobianExact",
     "the derivative with respect to the solver's parameters theta; ours: PoseWithDofs + DofAxes(theta) "
     "(right Jacobian Jr of every increment); Pinocchio: integrate(q0, theta), computeJointJacobians, then "
     "dIntegrateTransport (the product with dIntegrate/dv)"),
    ("point_jacobian_38", "FK + point Jacobian d/dtheta, 38 points", "BM_Ours_PointJacobianExact/0",
     "BM_Pinocchio_PointJacobianExact/0",
     "ours: PointJacobian (positions and a dense 3 x 40 Jacobian per point); Pinocchio C++: the exact joint "
     "Jacobian as above + getFrameJacobian (6 x 40, LOCAL_WORLD_ALIGNED; it also places the frame) per "
     "point. Python, kernel to kernel: Pinocchio's exact joint Jacobian + updateFramePlacements (4 calls and "
     "a negation; no point Jacobian is read out)"),
    ("point_jacobian_17", "FK + point Jacobian d/dtheta, 17 points", "BM_Ours_PointJacobianExact/1",
     "BM_Pinocchio_PointJacobianExact/1",
     "the 17 joints a 2D detector gives; Python: the same Pinocchio kernel as for 38 points"),
    ("point_jacobian_38_per_point", "Python only: 38 points, Pinocchio + getFrameJacobian per point", None,
     None, "Pinocchio's exact joint Jacobian written back to data.J, then 38 getFrameJacobian calls"),
    ("point_jacobian_17_per_point", "Python only: 17 points, Pinocchio + getFrameJacobian per point", None,
     None, "as above with 17 getFrameJacobian calls"),
]


# The settings for the record (a quiet machine); shorter ones only check that the script runs.
DEFAULTS = {"repetitions": 15, "min_time": 0.2, "blocks": 15, "block_seconds": 0.05}


def ratio_text(r: dict) -> str:
    return f"{r['median']:.2f} ({r['min']:.2f}–{r['max']:.2f})"


def table(cpp: dict[str, dict], py: dict[str, dict], own: dict[str, float], settings: dict) -> str:
    lines = [
        "| kernel (CMU skeleton, 40 DOF) | C++ ours (ns) | C++ Pinocchio (ns) | C++ ratio | Python ours (ns) "
        "| Python Pinocchio (ns) | Python ratio |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for key, label, *_ in ROWS:
        c, p = cpp.get(key), py[key]
        cpp_cells = (f"{c['ours_median_ns']:.0f} | {c['pinocchio_median_ns']:.0f} | {ratio_text(c['ratio'])}"
                     if c else "— | — | —")
        lines.append(f"| {label} | {cpp_cells} | {p['ours_median_ns']:.0f} | {p['pinocchio_median_ns']:.0f} "
                     f"| {ratio_text(p['ratio'])} |")
    lines += [
        "",
        "Ratio = Pinocchio time / motionrecon time (> 1: motionrecon is faster), one per pair: median "
        f"(min–max). C++: {settings['repetitions']} repetitions of {settings['min_time']} s each, randomly "
        "interleaved by Google Benchmark, ours and Pinocchio's paired by repetition index; CPU time per "
        f"call, the times given are the medians. Python: {settings['blocks']} blocks of about "
        f"{settings['block_seconds']} s per library in one process, alternating which goes first (ABBA), one "
        "ratio per block; CPU time per call.",
        "",
        "| our kernel (bench_forward_kinematics) | median |",
        "|---|---:|",
    ]
    for name, ns in own.items():
        lines.append(f"| {name} | {ns / 1e3:.1f} us |" if ns > 1e4 else f"| {name} | {ns:.0f} ns |")
    lines.append("")
    for _, label, *_, note in ROWS:
        lines.append(f"- {label}: {note}")
    lines += ["", f"Command: `{settings['command']}`"]
    if any(settings[k] < v for k, v in DEFAULTS.items()):
        lines += ["", "**Shorter settings than the defaults: a smoke run, not numbers for the record.**"]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", default=str(ROOT / "build" / "cpp"),
                        help="the CMake build of the C++ core")
    parser.add_argument("--repetitions", type=int, default=DEFAULTS["repetitions"],
                        help="C++: repetitions of every benchmark")
    parser.add_argument("--min-time", type=float, default=DEFAULTS["min_time"],
                        help="C++: seconds per repetition")
    parser.add_argument("--blocks", type=int, default=DEFAULTS["blocks"],
                        help="Python: timed blocks per library and row")
    parser.add_argument("--block-seconds", type=float, default=DEFAULTS["block_seconds"],
                        help="Python: seconds per block")
    args = parser.parse_args()
    settings = {"repetitions": args.repetitions, "min_time": args.min_time, "blocks": args.blocks,
                "block_seconds": args.block_seconds,
                "command": shlex.join([os.path.relpath(sys.executable, ROOT), *sys.argv])}
    build_dir = Path(args.build_dir)
    own = run_google_benchmark(build_dir / "benchmarks" / "bench_forward_kinematics",
                               repetitions=min(5, args.repetitions), min_time=args.min_time)
    peer = build_peer(build_dir)
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = str(Path(cmeel_prefix()) / "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    runs = run_interleaved(peer, env, args.repetitions, args.min_time)
    cpp = {key: pair(runs[o]["cpu_ns"], runs[p]["cpu_ns"]) for key, _, o, p, _ in ROWS if o}
    for key, _, o, p, _ in ROWS:
        if o:
            cpp[key]["real_ratio"] = summary([b / a for a, b in zip(runs[o]["real_ns"], runs[p]["real_ns"])])
    py = python_side_by_side(args.blocks, args.block_seconds)
    text = table(cpp, py, own, settings)
    write_results("fk_benchmarks", {"settings": settings, "cpp_paired_cpu_ns": cpp, "cpp_runs": runs,
                                    "python_paired_cpu_ns": py, "cpp_own_kernels_ns": own},
                  "FK + Jacobian benchmarks", text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
