"""The command-line tool and the package surface."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import motionrecon as mr
from conftest import MOCAP


def test_info_prints_skeleton_and_fk(capsys) -> None:
    from motionrecon import cli

    assert cli.main(["info", str(MOCAP / "cmu_10_04_walk.bvh"), "--frame", "100"]) == 0
    out = capsys.readouterr().out
    assert "31 joints, 7 End Sites, 38 points" in out
    assert "40 DOF in all" in out
    assert "forward kinematics at frame 100" in out
    assert "Head_End" in out and "centre of mass" in out


def test_info_prints_a_deep_hierarchy(tmp_path: Path, capsys) -> None:
    from motionrecon import cli

    # A 16-joint chain (finger chains of game rigs run 13+ deep).
    depth = 16
    lines = ["HIERARCHY", "ROOT J0", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for j in range(1, depth):
        lines += [f"JOINT J{j}", "{", "  OFFSET 0 10 0", "  CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "  OFFSET 0 10 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.0333333", " ".join(["0"] * (6 + 3 * (depth - 1)))]
    deep = tmp_path / "deep.bvh"
    deep.write_text("\n".join(lines) + "\n")
    assert cli.main(["info", str(deep)]) == 0
    out = capsys.readouterr().out
    assert f"{depth} joints" in out and "J15" in out


def test_info_reports_errors_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    proc = subprocess.run([sys.executable, "-m", "motionrecon", "info", str(bad)], capture_output=True,
                          text=True)
    assert proc.returncode == 1
    assert f"{bad}:4:" in proc.stderr or f"{bad}:3:" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_public_names_exist_and_stubs_ship() -> None:
    for name in mr.__all__:
        assert hasattr(mr, name), name
    # One name per function: the specialist ones live in their submodule only.
    for module, name in (("rotation", "quat_exp"), ("kinematics", "forward_kinematics"),
                         ("displacement", "MultilevelBSpline"), ("solver", "solve_frames"),
                         ("timewarp", "build_timewarp"), ("dof_maps", "DofMap")):
        assert callable(getattr(getattr(mr, module), name)), (module, name)
        assert name not in mr.__all__ and not hasattr(mr, name), name
    for name in mr.__all__:  # a submodule's names are in its own __all__
        value = getattr(mr, name)
        if isinstance(value, type(mr)):
            assert all(hasattr(value, n) for n in getattr(value, "__all__", [])), name
    pkg = Path(mr.__file__).parent
    assert (pkg / "py.typed").exists()
    assert (pkg / "_core.pyi").exists()


def test_a_z_up_file_stands_up_and_info_says_so(tmp_path: Path, capsys) -> None:
    from motionrecon import cli

    # A person 170 cm tall along z (Z-up, as some exporters write), arms along x.
    text = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 95
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 0 50
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0 0 25
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0
      }
    }
    JOINT LeftArm
    {
      OFFSET 20 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 55 0 0
      }
    }
  }
  JOINT LeftLeg
  {
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0 -95
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.0333333
0 0 95 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
"""
    path = tmp_path / "z_up.bvh"
    path.write_text(text)
    m = mr.load_bvh(path)
    assert m.skeleton.file_z_up and m.skeleton.file_unit == 0.01  # 170 file units tall: cm
    p = mr.kinematics.forward_kinematics(m)[0]  # (points, 3), metres, Y up
    assert abs((p[:, 1].max() - p[:, 1].min()) - 1.70) < 1e-9
    assert abs(p[:, 2]).max() < 1e-9  # nothing left standing along z
    assert cli.main(["info", str(path)]) == 0
    assert "up axis   Z in the file" in capsys.readouterr().out
    # Saved, it is Z-up again.
    out = tmp_path / "again.bvh"
    mr.save_bvh(m, out)
    assert "OFFSET 0.000000 0.000000 50.000000" in out.read_text()


def test_no_public_header_includes_ceres() -> None:
    # Ceres is the core's implementation: a C++ application that links the core includes only
    # motionrecon's own headers, GLM and the standard library.
    include = Path(__file__).resolve().parents[2] / "cpp" / "include" / "motionrecon"
    headers = sorted(include.glob("*.h"))
    assert headers
    for h in headers:
        for line in h.read_text().splitlines():
            assert not (line.startswith("#include") and ("ceres" in line or "Eigen" in line)), (h.name, line)
