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


def _features_doc(names=("a", "b"), fps=30, frame=None):
    frame = frame if frame is not None else [[100, 100, 1.0]] * len(names)
    return {"fps": fps, "image_size": [640, 480], "joints": list(names), "frames": [frame, frame]}


@pytest.mark.parametrize("doc, says", [
    (_features_doc(names=[f"j{i}" for i in range(100_000)]), "100000 joints; at most 1000"),
    (_features_doc(names=[f"j{i}" for i in range(999)] + ["j5"]), r"joints lists \['j5'\] more than once"),
    (_features_doc(names=["a\u0000b", "c"]), "control characters"),
    (_features_doc(names=["\ud800", "c"]), "lone surrogate"),
    (_features_doc(fps=1e-300), r"fps must be a number of frames per second in \[0.1, 10000\]"),
    (_features_doc(frame=[[1e300, 100, 1.0], [100, 100, 1.0]]), "more than 10 image sizes outside"),
    (_features_doc(frame=[[100, 100, 1e300], [100, 100, 1.0]]), r"confidences are in \[0, 100\]"),
    (_features_doc(frame=[[True, 100, 1.0], [100, 100, 1.0]]), r"must be \[x, y, confidence\]"),
    (_features_doc(frame=[["100", 100, 1.0], [100, 100, 1.0]]), r"must be \[x, y, confidence\]"),
])
def test_features_files_outside_the_limits_are_errors(doc, says, tmp_path):
    p = tmp_path / "f.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(mr.FileFormatError, match=says):
        mr.load_features(p)


def _coco(ids):
    kp = [v for i in range(17) for v in (100.0 + 5 * i, 200.0 + 3 * i, 0.9)]
    return [{"image_id": i, "keypoints": kp} for i in ids]


@pytest.mark.parametrize("ids, says", [
    ([0, 10 ** 8], "run from 0 to 100000000, 100000001 frames; at most 1000000"),
    ([0, 10 ** 19], "at most 1000000"),
])
def test_coco_ids_far_apart_are_an_error_not_an_allocation(ids, says, tmp_path):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(_coco(ids)))
    with pytest.raises(mr.FileFormatError, match=says):
        load_coco(p, 30, (640, 480))


def test_coco_string_ids_with_other_digits_sort_without_a_bare_error(tmp_path):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(_coco(["frame1\u00b2", "frame10", "frame2"])))
    feats = load_coco(p, 30, (640, 480))
    assert feats.num_frames == 3


@pytest.mark.parametrize("x, says", [(-1e308, "not finite or more than 10 image sizes out"),
                                     ("0.5", "finite numbers x, y"), (True, "finite numbers x, y")])
def test_mediapipe_values_are_checked_after_the_scaling(x, says, tmp_path):
    frame = [{"x": 0.5, "y": 0.5, "visibility": 0.9} for _ in range(33)]
    bad = [dict(p) for p in frame]
    bad[3]["x"] = x
    p = tmp_path / "m.json"
    p.write_text(json.dumps([bad, frame]))
    with pytest.raises(mr.FileFormatError, match=says):
        load_mediapipe(p, 30, (640, 480))


BVH = ("HIERARCHY\nROOT {root}\n{{\n OFFSET 0 {offset} 0\n CHANNELS 3 Xposition Yposition Zposition\n End "
       "Site\n {{\n  OFFSET 0 1 0\n }}\n}}\nMOTION\nFrames: 2\nFrame Time: 0.1\n{x} 0 0\n0 0 0\n")


@pytest.mark.parametrize("root, offset, x, says", [
    (b"A\xff", "0", "0", "must be UTF-8 text"),
    (b"A\x00B", "0", "0", "control characters"),
    (b"A", "1e308", "0", "at most 1e7 file units"),
    (b"A", "0", "1e307", "of at most 1e7"),
])
def test_bvh_names_and_values_are_checked_in_the_core(root, offset, x, says, tmp_path):
    p = tmp_path / "m.bvh"
    p.write_bytes(BVH.replace("{root}", "@").format(offset=offset, x=x).encode().replace(b"@", root))
    with pytest.raises(mr.FileFormatError, match=says) as e:
        mr.load_bvh(p)
    str(e.value).encode("ascii")  # the message quotes the name safely


def test_keytime_names_must_be_text(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"groups": {"l\u0007": {"joints": ["LeftFoot"], "times": [0.5],
                                                    "events": ["off"]}}}))
    with pytest.raises(mr.FileFormatError, match="control characters"):
        mr.load_keytimes(p)


def test_a_number_beyond_a_double_is_an_error_not_infinity(tmp_path):
    p = tmp_path / "k.json"
    p.write_text('{"groups": {"l": {"joints": ["LeftFoot"], "times": [1e999], "events": ["off"]}}}')
    with pytest.raises(mr.FileFormatError, match="beyond a double's range"):
        mr.load_keytimes(p)


def test_direction_overrides_are_not_names(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"groups": {"l\u202e": {"joints": ["LeftFoot"], "times": [0.5],
                                                    "events": ["off"]}}}))
    with pytest.raises(mr.FileFormatError, match="direction overrides"):
        mr.load_keytimes(p)
