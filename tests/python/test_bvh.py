"""BVH reading and writing from Python: round trips, units, and errors (never an abort)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from conftest import CLIPS, FIXTURES, MOCAP, raw_rows


def test_all_shipped_clips_are_present() -> None:
    assert len(CLIPS) == 5


@pytest.mark.parametrize("clip", CLIPS)
def test_round_trip_reproduces_every_channel(clip: str, tmp_path: Path) -> None:
    motion = mr.load_bvh(MOCAP / clip)
    out = tmp_path / clip
    mr.save_bvh(motion, out)
    a = np.array(raw_rows(MOCAP / clip))
    b = np.array(raw_rows(out))
    assert a.shape == b.shape
    assert np.abs(a - b).max() < 2e-6  # the clips print 4 decimals, we print 6
    back = mr.load_bvh(out)
    assert back.frame_time == motion.frame_time
    np.testing.assert_allclose(back.skeleton.offsets, motion.skeleton.offsets, atol=1e-8)
    np.testing.assert_allclose(back.skeleton.end_site_offsets, motion.skeleton.end_site_offsets, atol=1e-8)
    assert back.skeleton.joint_names == motion.skeleton.joint_names
    assert back.skeleton.channels == motion.skeleton.channels


def test_cmu_units_frame_time_and_layout(kick: mr.Motion) -> None:
    s = kick.skeleton
    assert s.num_joints == 31 and s.num_end_sites == 7
    assert s.file_unit == mr.bvh.CMU_UNIT_METRES
    assert kick.frame_time == 0.0083333
    assert s.channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"]
    # Root position: channel value times the CMU unit.
    first = raw_rows(MOCAP / "cmu_10_01_soccer_kick.bvh")[1]
    np.testing.assert_allclose(kick.root_positions[1], np.array(first[:3]) * 0.056444, atol=1e-12)
    assert "Head_End" in s.point_names


def test_explicit_scale(tmp_path: Path) -> None:
    m = mr.load_bvh(FIXTURES / "two_joints.bvh", scale=0.01)
    np.testing.assert_allclose(m.skeleton.offsets[1], [0.01, 0.0, 0.0])
    with pytest.raises(ValueError):
        mr.load_bvh(FIXTURES / "two_joints.bvh", scale=-2.0)
    with pytest.raises(ValueError):
        mr.load_bvh(FIXTURES / "two_joints.bvh", scale="metres")  # type: ignore[arg-type]


BAD = {
    "truncated": (lambda t: t[: t.rfind("1 2 3")], 19, "truncated"),
    "short row": (lambda t: t.replace("90 90 0 0", "90 90 0"), 20, "has 8 values"),
    "unknown channel": (lambda t: t.replace("Xrotation Yrotation", "Xrotation Qrotation"), 5,
                        "unknown channel"),
    "nan": (lambda t: t.replace("90 90 0 0", "90 NaN 0 0"), 20, "not a finite number"),
    "missing MOTION": (lambda t: t[: t.find("MOTION")], 16, "no MOTION"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_file_raises_with_file_and_line(case: str, tmp_path: Path) -> None:
    edit, line, says = BAD[case]
    path = tmp_path / "broken.bvh"
    path.write_text(edit((FIXTURES / "two_joints.bvh").read_text()))
    with pytest.raises(mr.FileFormatError, match=says) as info:
        mr.load_bvh(path)
    assert info.value.path == str(path)
    assert info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert isinstance(info.value, ValueError)


def test_an_offset_typo_in_a_cmu_clip_is_named(tmp_path: Path) -> None:
    # A hip OFFSET written 100 times too long reads as a 7.6 m bone: refused, with its line.
    text = (MOCAP / "cmu_10_04_walk.bvh").read_text()
    lines = text.splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines)
             if line.strip().startswith("OFFSET") and i > 3 and float(line.split()[1]) != 0.0)
    x = float(lines[k].split()[1])  # (LeftUpLeg's 1.35324)
    lines[k] = lines[k].replace(lines[k].split()[1], f"{x * 100:g}", 1)
    path = tmp_path / "typo.bvh"
    path.write_text("".join(lines))
    with pytest.raises(mr.FileFormatError, match="m long .* longer than a person is tall") as info:
        mr.load_bvh(path)
    assert info.value.line == k + 1 and str(info.value).startswith(f"{path}:{k + 1}: ")
    mr.load_bvh(MOCAP / "cmu_10_04_walk.bvh")  # (the clip itself reads)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(mr.FileFormatError, match="cannot open"):
        mr.load_bvh(tmp_path / "nope.bvh")


def test_failed_write_leaves_no_file(tmp_path: Path, walk: mr.Motion) -> None:
    with pytest.raises(mr.FileFormatError):
        mr.save_bvh(walk, tmp_path / "no" / "such" / "folder.bvh")
    # An existing file is replaced whole or not at all.
    target = tmp_path / "keep.bvh"
    target.write_text("old")
    with pytest.raises(ValueError):
        mr.save_bvh(walk, target, euler="sideways")  # type: ignore[arg-type]
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_euler_rules(tmp_path: Path) -> None:
    jumps = mr.load_bvh(MOCAP / "cmu_01_01_forward_jumps.bvh")
    mr.save_bvh(jumps, tmp_path / "p.bvh", euler="principal", decimals=4)
    rows = np.array(raw_rows(tmp_path / "p.bvh"))
    assert np.abs(rows[:, 3:6]).max() <= 180.0 + 1e-4
    assert np.abs(rows[:, 4]).max() <= 90.0 + 1e-4
    back = mr.load_bvh(tmp_path / "p.bvh")
    assert mr.rotation.quat_angle(back.rotations, jumps.rotations).max() < 1e-5


def test_written_unit_is_the_callers_choice(tmp_path) -> None:
    from pathlib import Path

    import numpy as np

    clip = mr.load_bvh(Path(__file__).resolve().parents[2] / "data" / "mocap" / "cmu_10_04_walk.bvh")
    short = clip.slice(0, 5)
    for unit, scale in (("m", 1.0), ("cm", 0.01), (0.1, 0.1)):
        path = tmp_path / f"walk_{unit}.bvh"
        mr.save_bvh(short, path, unit=unit)
        again = mr.load_bvh(path, scale=scale)
        assert np.allclose(again.root_positions, short.root_positions, atol=1e-5)
        assert np.allclose(again.skeleton.offsets, short.skeleton.offsets, atol=1e-6)
        assert again.frame_time == short.frame_time
    text = (tmp_path / "walk_cm.bvh").read_text()
    hips_offset = text.split("OFFSET", 1)[1].split("\n")[0]
    assert abs(float(hips_offset.split()[1]) - short.skeleton.offsets[0][1] * 100) < 1e-3
    with pytest.raises(ValueError, match="unit"):
        mr.save_bvh(short, tmp_path / "x.bvh", unit="furlong")


@pytest.mark.parametrize("unit, metres", [("file", None), ("m", 1.0), ("cm", 0.01), ("mm", 0.001),
                                          ("inch", 0.0254)])
def test_every_unit_written_reads_back_in_its_unit(unit, metres, tmp_path):
    """A CMU skeleton written in cm (or m, mm, inches) is read in that unit, not in CMU's
    (the unit is the one in which the rest pose is a person's height)."""
    for clip in ("cmu_10_04_walk", "cmu_01_01_forward_jumps"):
        m = mr.load_bvh(MOCAP / f"{clip}.bvh")
        p = tmp_path / f"{clip}_{unit}.bvh"
        mr.save_bvh(m, p, unit=unit)
        back = mr.load_bvh(p)
        assert back.skeleton.file_unit == pytest.approx(metres or m.skeleton.file_unit)
        np.testing.assert_allclose(back.root_positions, m.root_positions, atol=1e-5)
        np.testing.assert_allclose(mr.kinematics.Kinematics(back.skeleton).forward(back.root_positions[:3],
                                                                                   back.rotations[:3]),
                                   mr.kinematics.Kinematics(m.skeleton).forward(m.root_positions[:3],
                                                                                m.rotations[:3]),
                                   atol=1e-5)
