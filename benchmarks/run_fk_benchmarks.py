"""Forward kinematics + Jacobian: motionrecon next to Pinocchio, from C++ and from Python.

Run by ``make bench``. In one run it
  1. runs our Google Benchmark binary (bench_forward_kinematics),
  2. builds and runs the C++ side-by-side binary (benchmarks/peers/pinocchio),
     which first checks that both libraries put all 38 points at the same place,
  3. times the same calls from Python (motionrecon._core vs the `pin` module),
and writes benchmarks/results/fk_benchmarks.json (with the machine context) and
fk_benchmarks.md, and prints the table. Ratios are Pinocchio time / ours (> 1: we are faster).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
sys.path.insert(0, str(Path(__file__).parent))


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import pinocchio

    import motionrecon

    return {
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "motionrecon": motionrecon.__version__,
        "pinocchio": pinocchio.__version__,
    }


def write_results(stem: str, data: dict, title: str, body: str, **json_options) -> None:
    """benchmarks/results/STEM.json ({"machine": machine(), **data}) and STEM.md (the title, the
    machine, then ``body``)."""
    info = machine()
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{stem}.json").write_text(json.dumps({"machine": info, **data}, **{"indent": 1, **json_options}) + "\n")
    (RESULTS / f"{stem}.md").write_text(f"# {title}\n\n{json.dumps(info)}\n\n{body}\n")


def run_google_benchmark(binary: Path, env: dict | None = None) -> dict[str, float]:
    """{benchmark name: median ns per call} over 5 repetitions."""
    out = subprocess.run(
        [str(binary), "--benchmark_format=json", "--benchmark_repetitions=5", "--benchmark_min_time=0.2"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout
    rows = json.loads(out)["benchmarks"]
    result = {}
    for r in rows:
        if r.get("aggregate_name") == "median":
            scale = {"ns": 1.0, "us": 1e3, "ms": 1e6}[r["time_unit"]]
            result[r["run_name"]] = r["real_time"] * scale
    return result


def build_peer(build_dir: Path) -> Path:
    prefix = ROOT / "build" / "bench-prefix"
    subprocess.run(["cmake", "--install", str(build_dir), "--prefix", str(prefix)], check=True, capture_output=True)
    peer_build = ROOT / "build" / "bench-peers"
    subprocess.run(
        ["cmake", "-S", str(ROOT / "benchmarks" / "peers" / "pinocchio"), "-B", str(peer_build), "-G", "Ninja",
         "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={prefix};{cmeel_prefix()}",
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


def per_call_ns(fn, number: int = 2000) -> float:
    """Best of 7 repeats (timeit's convention: the least disturbed run)."""
    times = timeit.repeat(fn, number=number, repeat=7)
    return float(np.min(times)) / number * 1e9


def python_side_by_side() -> dict[str, float]:
    import pinocchio as pin
    from pinocchio_model import PinocchioSkeleton

    import motionrecon as mr

    motion = mr.load_bvh(ROOT / "data" / "mocap" / "cmu_10_01_soccer_kick.bvh")
    s = motion.skeleton
    frame = 200
    root, rots = motion.root_positions[frame], motion.rotations[frame]
    theta = 0.3 * np.sin(1.7 * np.arange(40) + 0.4)
    ps = PinocchioSkeleton(s, rots)
    q = ps.configuration(root, theta)
    k = mr.Kinematics(s)
    ours = k.forward(*k.apply_dofs(root, rots, theta))
    theirs = ps.point_positions(q)
    assert np.abs(ours - theirs).max() < 1e-12, "the two models disagree"
    model, data = ps.model, ps.data
    names17 = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
               "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
               "RightHand"]
    idx17 = [s.point_index(n) for n in names17]
    frames17 = [ps.frame_ids[i] for i in idx17]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def pin_points(frames):
        def f():
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            return [pin.getFrameJacobian(model, data, fid, lwa) for fid in frames]
        return f

    def pin_fk():
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)

    pose_root, pose_rots = k.apply_dofs(root, rots, theta)
    return {
        "py_ours_fk": per_call_ns(lambda: k.forward(pose_root, pose_rots)),
        "py_ours_fk_dofs": per_call_ns(lambda: k.forward(*k.apply_dofs(root, rots, theta))),
        "py_ours_fk_dof_axes_tangent": per_call_ns(lambda: k.dof_axes(pose_root, pose_rots)),
        "py_pinocchio_fk": per_call_ns(pin_fk),
        "py_ours_fk_dof_axes": per_call_ns(lambda: k.dof_axes(root, rots, theta)),
        "py_pinocchio_compute_joint_jacobians": per_call_ns(lambda: pin.computeJointJacobians(model, data, q)),
        "py_ours_fk_point_jacobian_38": per_call_ns(lambda: k.jacobian(root, rots, theta)),
        "py_pinocchio_fk_point_jacobian_38": per_call_ns(pin_points(ps.frame_ids), number=500),
        "py_ours_fk_point_jacobian_17": per_call_ns(lambda: k.jacobian(root, rots, theta, idx17)),
        "py_pinocchio_fk_point_jacobian_17": per_call_ns(pin_points(frames17), number=500),
    }


ROWS = [
    ("FK, one pose (38 points)", "BM_Ours_FkPose", "BM_Pinocchio_Fk", "py_ours_fk", "py_pinocchio_fk",
     "ours: ForwardKinematics from the pose's local rotations; Pinocchio: forwardKinematics + "
     "updateFramePlacements from the same pose's configuration"),
    ("FK from base pose + DOF vector", "BM_Ours_Fk", "BM_Pinocchio_Fk", "py_ours_fk_dofs", "py_pinocchio_fk",
     "ours: PoseWithDofs (one exp per DOF joint on top of FK)"),
    ("FK + joint Jacobian, tangent space", "BM_Ours_FkDofAxesTangent", "BM_Pinocchio_ComputeJointJacobians",
     "py_ours_fk_dof_axes_tangent", "py_pinocchio_compute_joint_jacobians",
     "world axis of every DOF at the evaluated pose, what computeJointJacobians computes; "
     "ours: ForwardKinematics + DofAxes(theta = 0)"),
    ("FK + joint Jacobian, exact d/dtheta", "BM_Ours_FkDofAxes", "BM_Pinocchio_ComputeJointJacobians",
     "py_ours_fk_dof_axes", "py_pinocchio_compute_joint_jacobians",
     "ours: PoseWithDofs + DofAxes with the right Jacobian Jr of every increment (the solver's parameters)"),
    ("FK + point Jacobian, 38 points", "BM_Ours_FkPointJacobian/0", "BM_Pinocchio_FkPointJacobian/0",
     "py_ours_fk_point_jacobian_38", "py_pinocchio_fk_point_jacobian_38",
     "dense 3x40 per point; Pinocchio: computeJointJacobians + updateFramePlacements + getFrameJacobian"),
    ("FK + point Jacobian, 17 points", "BM_Ours_FkPointJacobian/1", "BM_Pinocchio_FkPointJacobian/1",
     "py_ours_fk_point_jacobian_17", "py_pinocchio_fk_point_jacobian_17", "the 17 joints a 2D detector gives"),
]


def table(cpp: dict[str, float], py: dict[str, float], own: dict[str, float]) -> str:
    lines = [
        "| kernel (CMU skeleton, 40 DOF) | C++ ours (ns) | C++ Pinocchio (ns) | C++ ratio | Python ours (ns) | Python Pinocchio (ns) | Python ratio |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, co, cp, po, pp, _ in ROWS:
        lines.append(
            f"| {label} | {cpp[co]:.0f} | {cpp[cp]:.0f} | {cpp[cp] / cpp[co]:.2f} | "
            f"{py[po]:.0f} | {py[pp]:.0f} | {py[pp] / py[po]:.2f} |"
        )
    lines.append("")
    lines.append("Ratio = Pinocchio time / motionrecon time (> 1: motionrecon is faster). C++: median of 5 Google Benchmark repetitions; Python: best of 7 timeit repeats, same process for both libraries.")
    lines.append("")
    lines.append("| our kernel (bench_forward_kinematics) | median |")
    lines.append("|---|---:|")
    for name, ns in own.items():
        lines.append(f"| {name} | {ns / 1e3:.1f} us |" if ns > 1e4 else f"| {name} | {ns:.0f} ns |")
    lines.append("")
    for label, *_, note in ROWS:
        lines.append(f"- {label}: {note}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", default=str(ROOT / "build" / "cpp"), help="the CMake build of the C++ core")
    args = parser.parse_args()
    build_dir = Path(args.build_dir)
    own = run_google_benchmark(build_dir / "benchmarks" / "bench_forward_kinematics")
    peer = build_peer(build_dir)
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = str(Path(cmeel_prefix()) / "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    cpp = run_google_benchmark(peer, env)
    py = python_side_by_side()
    text = table(cpp, py, own)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "fk_benchmarks.json").write_text(
        json.dumps({"machine": machine(), "cpp_side_by_side_ns": cpp, "python_side_by_side_ns": py,
                    "cpp_own_kernels_ns": own}, indent=2) + "\n")
    (RESULTS / "fk_benchmarks.md").write_text(f"# FK + Jacobian benchmarks\n\n{json.dumps(machine())}\n\n{text}\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
