"""The whole command line on a clip of each shipped skeleton profile's layout, and its accuracy.

For each profile (CMU, Mixamo, Bandai-Namco, LAFAN1), a clip in that layout made from the CMU
walk (tests/python/rig_layouts.py: the walk's bones under the layout's names, in its unit and
channels; LAFAN1's with its files' rest pose, every bone along x) goes through keytimes --motion
-> synth -> reconstruct -> overlay, the way a user of that rig runs them, the profile chosen
from the joint names. The clip is its own reference (the video is its part 1-2 s, the reference
the same part), so the numbers measure what a profile carries (names, DOF map, masses, feet),
not the method's accuracy on a new performance: every layout should give the CMU row's, but for
LAFAN1's ball knees and elbows (its rest pose gives no hinge axis). One more row runs the Mixamo
clip without its profile (every joint with rotation channels a ball, as a rig no profile fits
gets), to show what the DOF map buys. MPJPE / PA-MPJPE over the 17 feature points, mm.

Run: .venv/bin/python benchmarks/profiles_benchmark.py  (about a minute)
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import motionrecon as mr  # noqa: E402
from bench_results import write_results  # noqa: E402
from motionrecon.evaluate import evaluate  # noqa: E402
from motionrecon.profiles import shipped_profiles  # noqa: E402
from rig_layouts import run_pipeline  # noqa: E402

NOISE_PX = (2.0, 5.0)


def without_profile(folder: Path, profile) -> dict:
    """The Mixamo clip reconstructed from the same video with the reader's DOF map (no profile)."""
    clip = folder / f"{profile.name}.bvh"
    video = folder / "video"
    motion = mr.load_bvh(clip)
    side_car = mr.load_keytimes(clip.with_suffix(".keytimes.json"), motion.skeleton)
    part = mr.keytimes.clip_part(motion, side_car, 1.0, 2.0)
    feats = mr.load_features(video / "features.json", motion.skeleton)
    keys = mr.load_keytimes(video / "keytimes.json", motion.skeleton)
    r = mr.reconstruct(part.motion, feats, part.keytimes, keys,
                       mr.ReconstructOptions(feet=profile.feet, focal_length=2.0))
    e = evaluate(r.motion, motion, 1.0, list(feats.point_names), keys, feet=profile.feet)
    return {"mpjpe_mm": e.mpjpe_features_mm, "pa_mpjpe_mm": e.pa_mpjpe_features_mm,
            "dofs": motion.skeleton.dof_map.num_dofs}


def main() -> None:
    walk = mr.load_bvh(ROOT / "data" / "mocap" / "cmu_10_04_walk.bvh")
    rows = []
    for name, profile in shipped_profiles().items():
        for noise in NOISE_PX:
            with tempfile.TemporaryDirectory() as d:
                t = time.perf_counter()
                r = run_pipeline(walk, profile, d, noise_px=noise)
                seconds = time.perf_counter() - t
                row = {"profile": name, "noise_px": noise, "status": r["status"], "dofs": r["dofs"],
                       "mpjpe_mm": r["mpjpe_mm"], "pa_mpjpe_mm": r["pa_mpjpe_mm"], "seconds": seconds}
                if name == "mixamo":
                    row["without_profile"] = without_profile(Path(d), profile)
                rows.append(row)
    lines = ["| layout | noise (px at 1080p) | DOF | all four commands exit 0 | MPJPE | PA-MPJPE | seconds |",
             "|---|---:|---:|---|---:|---:|---:|"]
    for r in rows:
        ok = "yes" if all(v == 0 for v in r["status"].values()) else f"no: {r['status']}"
        lines.append(f"| {r['profile']} | {r['noise_px']:g} | {r['dofs']} | {ok} | {r['mpjpe_mm']:.1f} | "
                     f"{r['pa_mpjpe_mm']:.1f} | {r['seconds']:.1f} |")
        if "without_profile" in r:
            w = r["without_profile"]
            lines.append(f"| mixamo, no profile (Python API) | {r['noise_px']:g} | {w['dofs']} | — | "
                         f"{w['mpjpe_mm']:.1f} | {w['pa_mpjpe_mm']:.1f} | |")
    body = (__doc__.split("Run:")[0].strip() + "\n\n" + "\n".join(lines) +
            "\n\nseconds: the four commands in one process (reading, solving, writing, the overlay video).")
    write_results("profiles", {"rows": rows}, "Skeleton profiles: the command line on each layout", body)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
