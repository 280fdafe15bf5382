"""Feature files and synthetic features (docs/conventions.md: normalised image coordinates)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.features import (
    CMU_FEATURE_POINTS,
    TrackingCamera,
    load_features,
    save_features,
    synthesize_features,
)

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def kick() -> mr.Motion:
    return mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")


def test_pixels_are_normalised_as_designed(tmp_path: Path) -> None:
    p = tmp_path / "f.json"
    p.write_text(json.dumps({"fps": 25, "image_size": [1920, 1080], "joints": ["Hips", "Head"],
                             "frames": [[[960, 540, 1.0], [1920, 0, 0.5]], [None, [0, 1080]]]}))
    f = load_features(p)
    assert f.points[0, 0] == pytest.approx([0.0, 0.0])
    assert f.points[0, 1] == pytest.approx([1.0, 540 / 960])  # the long side spans [-1, 1], v up
    assert f.points[1, 1] == pytest.approx([-1.0, -540 / 960])
    assert np.isnan(f.points[1, 0]).all() and f.confidences[1, 0] == 0.0
    assert f.confidences[0, 1] == 0.5 and f.confidences[1, 1] == 1.0
    assert f.duration == pytest.approx(1 / 25)


def test_synthetic_features_project_the_clip_through_the_camera(kick: mr.Motion) -> None:
    cam = TrackingCamera(azimuth=30.0, elevation=5.0, distance=5.0, focal_length=2.0)
    f = synthesize_features(kick, cam, fps=30.0, start=1.0, end=2.0)
    assert f.num_frames == 31 and f.fps == 30.0
    # Independent check of frame 10 (t = 1 + 10/30 s): a pinhole camera placed at the root
    # plus distance along the view direction, looking at the root.
    t = 1.0 + 10 / 30.0
    root, rot = kick.sample(np.array([t]))
    world = mr.kinematics.forward_kinematics(kick.skeleton, root[0], rot[0])
    idx = [kick.skeleton.point_index(n) for n in CMU_FEATURE_POINTS]
    az, el = math.radians(30.0), math.radians(5.0)
    back = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    eye = root[0] + 5.0 * back
    right = np.cross([0, 1, 0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    rel = world[idx] - eye
    depth = -(rel @ back)
    expect = 2.0 * np.stack([rel @ right, rel @ up], axis=1) / depth[:, None]
    assert np.abs(f.points[10] - expect).max() < 2e-3 / 960 * 2  # pixel rounding only
    assert f.points[10, 0] == pytest.approx([0.0, 0.0], abs=1e-3)  # the root at the centre


def test_noise_occlusion_and_seed(kick: mr.Motion) -> None:
    clean = synthesize_features(kick, fps=24.0, end=2.0)
    noisy = synthesize_features(kick, fps=24.0, end=2.0, noise_px=2.0, occlusion=0.2, seed=3)
    again = synthesize_features(kick, fps=24.0, end=2.0, noise_px=2.0, occlusion=0.2, seed=3)
    assert np.array_equal(np.isnan(noisy.points), np.isnan(again.points))
    assert np.allclose(np.nan_to_num(noisy.points), np.nan_to_num(again.points))
    dropped = noisy.confidences == 0.0
    assert 0.1 < dropped.mean() < 0.3
    diff = (noisy.points - clean.points)[~dropped] * 960
    assert 1.6 < diff.std() < 2.4  # pixels


def test_save_and_load_round_trip(tmp_path: Path, kick: mr.Motion) -> None:
    f = synthesize_features(kick, fps=30.0, end=1.0, noise_px=1.0, occlusion=0.1, seed=1)
    save_features(f, tmp_path / "f.json")
    g = load_features(tmp_path / "f.json", kick.skeleton)
    assert g.fps == f.fps and g.image_size == f.image_size and g.names == f.names
    assert np.array_equal(g.confidences, f.confidences)
    assert np.allclose(np.nan_to_num(g.points), np.nan_to_num(f.points), atol=1e-12)


@pytest.mark.parametrize("data, message", [
    ({"fps": 0, "image_size": [10, 10], "joints": ["Hips"], "frames": [[None], [None]]}, "fps must be"),
    ({"fps": 30, "image_size": [10], "joints": ["Hips"], "frames": [[None], [None]]}, "image_size"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips", "Hips"], "frames": [[None, None]] * 2},
     "more than once"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips"], "frames": [[None, None], [None]]},
     r"frames\[0\] must list 1"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips"], "frames": [[[1, 2, -1]], [None]]},
     "confidence -1"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips"], "frames": [[None], [None]]}, "no frame has any"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips"], "frames": [[[1, 2]]]}, "at least 2 frames"),
    ({"fps": 30, "image_size": [10, 10], "joints": ["Hips"]}, r"lacks \['frames'\]; a features file has"),
    ({"fps": 30, "joints": ["Hips"], "frames": [[[1, 2]], [[1, 2]]]}, r'"image_size": \[1920, 1080\]'),
])
def test_malformed_files_name_the_file_and_the_place(tmp_path: Path, data: dict, message: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    with pytest.raises(mr.FileFormatError, match=message) as e:
        load_features(p)
    assert str(p) in str(e.value)


def test_unknown_joint_names_ask_for_a_joint_map(tmp_path: Path, kick: mr.Motion) -> None:
    p = tmp_path / "f.json"
    p.write_text(json.dumps({"fps": 30, "image_size": [100, 100], "joints": ["nose"],
                             "frames": [[[1, 2]], [[1, 2]]]}))
    with pytest.raises(mr.InvalidArgumentError, match="joint map") as e:
        load_features(p, kick.skeleton)
    assert "did you mean" not in str(e.value)
    # A misspelt point is named with its place, and the close name is suggested.
    typo = tmp_path / "typo.json"
    typo.write_text(json.dumps({"fps": 30, "image_size": [100, 100], "joints": ["Hips", "LeftFot"],
                                "frames": [[[1, 2], [3, 4]], [[1, 2], [3, 4]]]}))
    with pytest.raises(mr.InvalidArgumentError, match=r"joints\[1\] 'LeftFot' .*did you mean 'LeftFoot'\?"):
        load_features(typo, kick.skeleton)
    f = load_features(p, kick.skeleton, joint_map={"nose": "Head"})
    assert f.point_names == ("Head",)
    with pytest.raises(mr.FileFormatError, match="not valid JSON"):
        (tmp_path / "g.json").write_text("{")
        load_features(tmp_path / "g.json")


def test_the_shipped_cmu_joint_map_names_generic_joints(tmp_path: Path, kick: mr.Motion) -> None:
    from motionrecon.features import load_joint_map

    cmu = load_joint_map("cmu")
    assert cmu["left_knee"] == "LeftLeg" and cmu["head_top"] == "Head_End"
    for point in cmu.values():
        kick.skeleton.point_index(point)  # every target exists
    p = tmp_path / "f.json"
    p.write_text(json.dumps({"fps": 30, "image_size": [100, 100], "joints": ["pelvis", "left_knee", "Head"],
                             "frames": [[[1, 2], [3, 4], [5, 6]]] * 2}))
    f = load_features(p, kick.skeleton, cmu)
    assert f.point_names == ("Hips", "LeftLeg", "Head")
    (tmp_path / "m.json").write_text('{"pelvis": 3}')
    with pytest.raises(mr.FileFormatError, match="a joint map is a JSON object"):
        load_joint_map(tmp_path / "m.json")
