"""Skeleton, DOF map (in code and JSON), Motion from Python."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from conftest import FIXTURES, ROOT


def test_cmu_skeleton_properties(kick: mr.Motion) -> None:
    s = kick.skeleton
    assert s.is_cmu
    assert s.joint_names[:3] == ["Hips", "LHipJoint", "LeftUpLeg"]
    assert s.parents[0] == -1 and s.parents[2] == 1
    assert s.offsets.shape == (31, 3)
    assert len(s.point_names) == 38
    assert s.dof_map.num_dofs == 40
    assert sum(m.fraction for m in s.segment_masses) == pytest.approx(1.0)
    np.testing.assert_allclose(s.offsets[3], np.array([2.44396, -6.71474, 0.0]) * mr.bvh.CMU_UNIT_METRES)


def test_shipped_dof_map_file_is_the_builtin_map(kick: mr.Motion) -> None:
    s = kick.skeleton
    loaded = mr.load_dof_map(ROOT / "data" / "dof_maps" / "cmu_40dof.json", s)
    builtin = s.dof_map
    assert loaded.num_dofs == builtin.num_dofs == 40
    np.testing.assert_array_equal(loaded.joint_dofs, builtin.joint_dofs)
    for j in range(s.num_joints):
        np.testing.assert_allclose(loaded.axes(j), builtin.axes(j), atol=1e-15)


def test_declare_another_dof_map(kick: mr.Motion, tmp_path: Path) -> None:
    s = kick.skeleton
    spec = {"root_translation": False, "joints": {"Hips": "ball", "LeftLeg": [[1, 0, 0]],
                                                  "Neck": [[1, 0, 0], [0, 0, 1]]}}
    dm = mr.dof_maps.dof_map_from_dict(s, spec)
    assert dm.num_dofs == 6 and not dm.root_translation
    s2 = s.with_dof_map(dm)
    assert s2.dof_map.num_dofs == 6 and s.dof_map.num_dofs == 40  # s is unchanged
    _, jac = mr.kinematics.dof_jacobian(s2, kick.root_positions[1], kick.rotations[1])
    assert jac.shape == (38, 3, 6)
    mr.save_dof_map(tmp_path / "map.json", s2)
    again = mr.load_dof_map(tmp_path / "map.json", s)
    np.testing.assert_array_equal(again.joint_dofs, dm.joint_dofs)
    # In code, without JSON:
    axes = [None] * s.num_joints
    axes[s.joint_index("RightLeg")] = np.array([[0.0, 1.0, 0.0]])
    assert mr.dof_maps.DofMap(True, axes).num_dofs == 4


@pytest.mark.parametrize(
    "spec, says",
    [
        ({"joints": {"Nose": "ball"}}, "unknown joint 'Nose'"),
        ({"joints": {"Hips": [[1, 0]]}}, "list of 1 to 3 axes"),
        ({"joints": {"Hips": [[0, 0, 0]]}}, "zero or non-finite axis"),
        ({"joints": {"Hips": [[1, 0, 0], [2, 0, 0]]}}, "parallel"),
        ({"joints": {}}, "'joints'"),
        ({"joints": {"Hips": "ball"}, "extra": 1}, "unknown keys"),
        ({"format": "other/2", "joints": {"Hips": "ball"}}, "unknown format"),
    ],
)
def test_bad_dof_map(kick: mr.Motion, spec: dict, says: str) -> None:
    with pytest.raises(mr.FileFormatError, match=says):
        mr.dof_maps.dof_map_from_dict(kick.skeleton, spec, "map.json")


def test_bad_dof_map_file(kick: mr.Motion, tmp_path: Path) -> None:
    p = tmp_path / "bad.json"
    p.write_text('{"joints": {"Hips": "ball",}}')
    with pytest.raises(mr.FileFormatError, match=r"bad.json:1:28: not valid JSON") as info:
        mr.load_dof_map(p, kick.skeleton)
    assert info.value.line == 1


def test_build_skeleton_in_code() -> None:
    s = mr.Skeleton(
        ["root", "arm"], [-1, 0], [[0, 0, 0], [1, 0, 0]],
        end_site_names=["tip"], end_site_parents=[1], end_site_offsets=[[0, 2, 0]],
    )
    assert s.num_points == 3 and s.point_names == ["root", "arm", "tip"]
    assert s.dof_map.num_dofs == 9
    assert s.channels[1] == ["Zrotation", "Yrotation", "Xrotation"]
    np.testing.assert_allclose(s.rest_positions()[2], [1, 2, 0])
    with pytest.raises(ValueError, match="parent"):
        mr.Skeleton(["a", "b"], [-1, 1], np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        mr.Skeleton(["a", "b"], [-1, 0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unknown channel"):
        mr.Skeleton(["a"], [-1], np.zeros((1, 3)), channels=[["Wrotation"]])


def test_scaled_and_actor_proportions(kick: mr.Motion, walk: mr.Motion) -> None:
    s = kick.skeleton
    big = s.scaled(1.1)
    np.testing.assert_allclose(big.offsets, 1.1 * s.offsets)
    actor = s.with_offsets(walk.skeleton.offsets, walk.skeleton.end_site_offsets)
    np.testing.assert_allclose(actor.offsets, walk.skeleton.offsets)
    m2 = kick.with_skeleton(actor)
    assert m2.skeleton.same_topology(s)
    fixture = mr.load_bvh(FIXTURES / "two_joints.bvh")
    with pytest.raises(ValueError):
        kick.with_skeleton(fixture.skeleton)


def test_motion_construction_slicing_and_sampling(kick: mr.Motion) -> None:
    s = kick.skeleton
    m = mr.Motion(s, 1 / 60, kick.root_positions[1:61], kick.rotations[1:61])
    assert m.num_frames == 60 and m.fps == pytest.approx(60.0)
    part = kick.slice(10, 20)
    np.testing.assert_array_equal(part.rotations, kick.rotations[10:20])
    roots, rots = kick.sample(np.array([10.5 * kick.frame_time]))
    np.testing.assert_allclose(roots[0], 0.5 * (kick.root_positions[10] + kick.root_positions[11]),
                               atol=1e-12)
    assert rots.shape == (1, 31, 4)
    low = kick.resample(24.0)
    assert low.fps == pytest.approx(24.0)
    assert low.num_frames == int(np.floor(kick.duration * 24 + 1e-9)) + 1
    with pytest.raises(ValueError, match="outside the clip"):
        kick.sample([kick.duration + 1.0])
    with pytest.raises(ValueError, match="norm"):
        mr.Motion(s, 0.01, np.zeros((1, 3)), np.zeros((1, 31, 4)))
    with pytest.raises(ValueError, match=r"\(2, 31, 4\)"):
        mr.Motion(s, 0.01, np.zeros((2, 3)), kick.rotations[:3])
    with pytest.raises(ValueError, match="frame_time"):
        mr.Motion(s, 0.0, kick.root_positions[:2], kick.rotations[:2])


def test_rotations_are_copies(kick: mr.Motion) -> None:
    r = kick.rotations
    r[:] = 0.0
    assert np.all(np.linalg.norm(kick.rotations, axis=-1) > 0.99)


def test_shipped_dof_map_json_is_valid_json() -> None:
    spec = json.loads((ROOT / "data" / "dof_maps" / "cmu_40dof.json").read_text())
    assert spec["format"] == "motionrecon.dof_map/1"
