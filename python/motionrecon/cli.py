"""The ``motionrecon`` command-line tool.

``motionrecon info CLIP.bvh`` loads a clip and prints its skeleton, DOF map and
a few forward-kinematics numbers (the set-up's demo until the reconstruction
pipeline exists).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .bvh import load_bvh
from .errors import MotionreconError
from .kinematics import centre_of_mass, forward_kinematics


def _info(args: argparse.Namespace) -> int:
    motion = load_bvh(args.clip, scale="auto" if args.scale is None else args.scale)
    s = motion.skeleton
    out = sys.stdout
    out.write(f"clip      {args.clip}\n")
    out.write(
        f"frames    {motion.num_frames} at {motion.fps:.4f} fps "
        f"(frame time {motion.frame_time:.7g} s), duration {motion.duration:.3f} s\n"
    )
    out.write(f"unit      {s.file_unit:g} m per file unit{' (CMU skeleton)' if s.is_cmu else ''}\n")
    out.write(f"skeleton  {s.num_joints} joints, {s.num_end_sites} End Sites, {s.num_points} points\n")
    dm = s.dof_map
    dofs = dm.joint_dofs
    depth = [0] * s.num_joints
    for j, p in enumerate(s.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    for j, name in enumerate(s.joint_names):
        length = float(np.linalg.norm(s.offsets[j]))
        dof = f"{dofs[j]} DOF" if dofs[j] else ""
        if j == 0 and dm.root_translation:
            dof = f"{dofs[j]} + 3 translation DOF"
        out.write(f"  {'  ' * depth[j]}{name:<{24 - 2 * depth[j]}} offset {length:6.3f} m  {dof}\n")
    out.write(f"DOF map   {dm.num_dofs} DOF in all\n")

    frame = args.frame if args.frame is not None else min(1, motion.num_frames - 1)
    if not 0 <= frame < motion.num_frames:
        raise MotionreconError(f"--frame {frame} is outside 0..{motion.num_frames - 1}")
    positions = forward_kinematics(motion)
    names = s.point_names
    p = positions[frame]
    out.write(f"forward kinematics at frame {frame} (t = {frame * motion.frame_time:.4f} s), metres, Y up\n")
    for e in range(s.num_end_sites):
        i = s.num_joints + e
        out.write(f"  {names[i]:<22} {p[i, 0]:8.4f} {p[i, 1]:8.4f} {p[i, 2]:8.4f}\n")
    height = p[:, 1].max() - p[:, 1].min()
    out.write(f"  extent in y (lowest to highest point): {height:.3f} m\n")
    if s.segment_masses:
        com = centre_of_mass(motion.slice(frame, frame + 1))[0]
        out.write(f"  centre of mass: {com[0]:.4f} {com[1]:.4f} {com[2]:.4f}\n")
    travel = np.linalg.norm(positions[-1, 0, [0, 2]] - positions[0, 0, [0, 2]])
    out.write(f"root travel over the clip (ground plane): {travel:.3f} m\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="motionrecon", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a BVH clip's skeleton and forward-kinematics numbers")
    info.add_argument("clip", help="a BVH file")
    info.add_argument("--frame", type=int, default=None, help="frame for the FK numbers (default 1)")
    info.add_argument("--scale", type=float, default=None, help="metres per file unit (default: infer)")
    args = parser.parse_args(argv)
    try:
        return _info(args)
    except MotionreconError as e:
        print(f"motionrecon: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
