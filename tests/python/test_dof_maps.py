"""DOF maps declared in JSON (python/motionrecon/dof_maps.py, data/dof_maps/)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"


@pytest.fixture(scope="module")
def skeleton():
    return mr.load_bvh(DATA / "mocap" / "cmu_10_04_walk.bvh").skeleton


def _same_map(a, b, num_joints: int) -> None:
    assert a.root_translation == b.root_translation
    assert a.num_dofs == b.num_dofs
    for j in range(num_joints):
        np.testing.assert_allclose(a.axes(j), b.axes(j), atol=1e-15)


def test_the_shipped_file_is_the_built_in_cmu_map(skeleton) -> None:
    shipped = mr.load_dof_map(DATA / "dof_maps" / "cmu_40dof.json", skeleton)
    assert shipped.num_dofs == 40
    _same_map(shipped, skeleton.dof_map, skeleton.num_joints)


def test_a_map_round_trips_through_its_file(skeleton, tmp_path: Path) -> None:
    knee = [[1.0, 0.0, 0.0]]
    dm = mr.dof_maps.dof_map_from_dict(skeleton, {"root_translation": False,
                                                  "joints": {"Hips": "ball", "LeftLeg": knee,
                                                    "RightUpLeg": [[0, 1, 0], [0, 0, 1]]}})
    assert not dm.root_translation
    assert dm.num_dofs == 3 + 1 + 2
    assert dm.joint_dofs[skeleton.joint_index("Head")] == 0  # not listed: no DOF
    path = tmp_path / "map.json"
    mr.save_dof_map(path, skeleton, dm)
    assert [p.name for p in tmp_path.iterdir()] == ["map.json"]  # no temporary file left
    assert json.loads(path.read_text())["joints"]["Hips"] == "ball"
    _same_map(mr.load_dof_map(path, skeleton), dm, skeleton.num_joints)
    # And the dict form without a file.
    _same_map(mr.dof_maps.dof_map_from_dict(skeleton, mr.dof_maps.dof_map_to_dict(skeleton, dm)), dm,
              skeleton.num_joints)


@pytest.mark.parametrize("spec, message", [
    ([], "JSON object"),
    ({"format": "other/2", "joints": {"Hips": "ball"}}, "unknown format"),
    ({"joints": {"Hips": "ball"}, "extra": 1}, "unknown keys"),
    ({"root_translation": "yes", "joints": {"Hips": "ball"}}, "root_translation"),
    ({"joints": {}}, "'joints'"),
    ({"joints": {"Hip": "ball"}}, "unknown joint 'Hip'"),
    ({"joints": {"Hips": [[1, 0]]}}, "1 to 3 axes"),
    ({"joints": {"Hips": [[1, 0, 0]] * 4}}, "1 to 3 axes"),
    ({"joints": {"Hips": "hinge"}}, "1 to 3 axes"),
    ({"joints": {"LeftLeg": [[1, 0, 0], [2, 0, 0]]}}, "joint 'LeftLeg' has two parallel axes"),
    ({"joints": {"LeftLeg": [[0, 0, 0]]}}, "joint 'LeftLeg' has a zero"),
])
def test_bad_declarations_name_the_source_and_the_problem(skeleton, spec, message: str) -> None:
    with pytest.raises(mr.FileFormatError, match=message) as info:
        mr.dof_maps.dof_map_from_dict(skeleton, spec, "maps/bad.json")
    assert str(info.value).startswith("maps/bad.json: ")
    assert info.value.path == "maps/bad.json"


def test_a_bad_file_is_named(skeleton, tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"joints": {"Hips": "ball",')
    with pytest.raises(mr.FileFormatError, match="broken.json"):
        mr.load_dof_map(path, skeleton)
    with pytest.raises(mr.FileFormatError, match="missing.json"):
        mr.load_dof_map(tmp_path / "missing.json", skeleton)
