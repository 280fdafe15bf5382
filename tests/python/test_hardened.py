"""Regression tests from the reproducers of an independent fuzzer (issue 13): every loader
answers bad input with a MotionreconError naming the file, in time and memory that stay small."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import motionrecon as mr
from motionrecon.detectors import load_coco, load_detector_map, load_mediapipe, load_openpose
from motionrecon.features import load_joint_map

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


def _openpose(path: Path):
    folder = path.parent / (path.stem + "_openpose")
    folder.mkdir()
    (folder / "f_000000000000_keypoints.json").write_text(path.read_text())
    (folder / "f_000000000001_keypoints.json").write_text(path.read_text())
    return load_openpose(folder, 30, (640, 480))


JSON_LOADERS = {
    "features": lambda p: mr.load_features(p),
    "keytimes": lambda p: mr.load_keytimes(p),
    "openpose": _openpose,
    "coco": lambda p: load_coco(p, 30, (640, 480)),
    "mediapipe": lambda p: load_mediapipe(p, 30, (640, 480)),
    "detector map": lambda p: load_detector_map(p),
    "joint map": lambda p: load_joint_map(p),
    "dof map": lambda p: mr.load_dof_map(p, mr.load_bvh(DATA / "cmu_10_04_walk.bvh").skeleton),
}
BAD_JSON = {
    "nested 100000 deep": ("[" * 100000 + "]" * 100000, "nested more than 64 deep"),
    "a 5000-digit integer": ("[" + "7" * 5000 + "]", "an integer of 5000 digits"),
    "NaN": ('{"fps": NaN}', "NaN is not a number JSON allows"),
    "-Infinity": ("[-Infinity]", "-Infinity is not a number JSON allows"),
}


@pytest.mark.parametrize("loader", JSON_LOADERS)
@pytest.mark.parametrize("case", BAD_JSON)
def test_json_loaders_refuse_deep_nesting_huge_integers_and_non_finite_constants(loader, case, tmp_path):
    text, says = BAD_JSON[case]
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(mr.MotionreconError, match=says) as e:
        JSON_LOADERS[loader](p)
    assert ("_keypoints.json" if loader == "openpose" else "bad.json") in str(e.value)  # the file is named


def test_brackets_inside_strings_do_not_count_as_nesting(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"groups": {"l[[[[": {"joints": ["LeftFoot"], "times": [0.5], "events": ["off"]}},
                             "comment": "[" * 1000 + '\\"'}))
    assert "l[[[[" in mr.load_keytimes(p).groups
