"""The written BVH opens in a real consumer: Blender's BVH importer (headless), checked against our FK."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"

# Debian's Blender 3.4 BVH importer opens files with mode "rU", which Python 3.11 rejects:
# the script drops the "U" for this test only (never on a user's machine).
SCRIPT = r"""
import builtins, json, sys
_open = builtins.open
def _open_no_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)
builtins.open = _open_no_u
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
path, frame = sys.argv[sys.argv.index("--") + 1], int(sys.argv[sys.argv.index("--") + 2])
bpy.ops.import_anim.bvh(filepath=path, axis_forward="Y", axis_up="Z", global_scale=1.0, frame_start=1,
                        use_fps_scale=False, update_scene_fps=True, update_scene_duration=True,
                        rotate_mode="NATIVE")
obj = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"][0]
scene = bpy.context.scene
scene.frame_set(frame)
heads = {pb.name: list(obj.matrix_world @ pb.head) for pb in obj.pose.bones}
tails = {pb.name: list(obj.matrix_world @ pb.tail) for pb in obj.pose.bones}
first, last = obj.animation_data.action.frame_range
print("MOTIONRECON" + json.dumps({"bones": len(obj.data.bones), "frame_start": first,
      "frame_end": last, "fps": scene.render.fps / scene.render.fps_base, "heads": heads, "tails": tails}))
"""


@pytest.mark.skipif(shutil.which("blender") is None, reason="Blender is installed by `scripts/setup.sh test`")
def test_blender_imports_our_bvh_with_the_same_skeleton_timing_and_positions(tmp_path: Path) -> None:
    clip = mr.load_bvh(DATA / "cmu_10_05_soccer_kick.bvh").slice(100, 160)
    path = tmp_path / "kick.bvh"
    mr.save_bvh(clip, path, unit="m")
    frame = 31  # Blender frame 31 = our frame 30
    run = subprocess.run(["blender", "-b", "--factory-startup", "--python-expr", SCRIPT, "--", str(path),
                          str(frame)],
                         capture_output=True, text=True, timeout=300)
    line = next((ln for ln in run.stdout.splitlines() if ln.startswith("MOTIONRECON")), None)
    assert line is not None, run.stdout[-2000:] + run.stderr[-2000:]
    out = json.loads(line[len("MOTIONRECON"):])
    s = clip.skeleton
    assert out["bones"] == s.num_joints
    assert (out["frame_start"], out["frame_end"]) == (1, clip.num_frames)
    assert out["fps"] == pytest.approx(clip.fps, rel=1e-3)
    pos = mr.kinematics.forward_kinematics(clip)[frame - 1]
    for name in ("Hips", "LeftLeg", "RightFoot", "Head", "LeftHand"):
        assert np.allclose(out["heads"][name], pos[s.point_index(name)], atol=1e-4), name
    # A bone ending at an End Site: its tail is the End Site.
    assert np.allclose(out["tails"]["LeftToeBase"], pos[s.point_index("LeftToeBase_End")], atol=1e-4)
