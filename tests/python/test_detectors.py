"""Importers of 2D detector outputs, on small files written by hand from the formats' specifications."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.detectors import BODY_25, COCO_17, MEDIAPIPE_33, load_coco, load_mediapipe, load_openpose

W, H = 1000, 500  # s = 500 px per normalised unit


def norm(x: float, y: float) -> tuple[float, float]:
    return ((x - W / 2) / 500.0, (H / 2 - y) / 500.0)


def body25(offset: float, conf: float = 0.9) -> list[float]:
    return [v for i in range(25) for v in (100.0 + 10 * i + offset, 50.0 + 5 * i, conf)]


def test_openpose_folder(tmp_path: Path) -> None:
    for f in range(3):
        people = [{"person_id": [-1], "pose_keypoints_2d": body25(f)}]
        if f == 1:  # a second, less confident person
            people.append({"person_id": [-1], "pose_keypoints_2d": body25(300, conf=0.2)})
        if f == 2:  # the left knee not detected
            kp = body25(f)
            kp[3 * BODY_25.index("LKnee") + 2] = 0.0
            people = [{"person_id": [-1], "pose_keypoints_2d": kp}]
        (tmp_path / f"clip_{f:012d}_keypoints.json").write_text(json.dumps({"version": 1.3,
                                                                            "people": people}))
    feats = load_openpose(tmp_path, fps=25, image_size=(W, H))
    assert feats.num_frames == 3 and feats.fps == 25
    # The pelvis, neck and head are virtual points, not the mocap root, Neck and Head joints.
    assert not {"Hips", "Neck", "Head"} & set(feats.point_names)
    mid = feats.point_names.index("MidHip")
    k = BODY_25.index("MidHip")
    assert feats.points[0, mid] == pytest.approx(norm(100 + 10 * k, 50 + 5 * k))
    ears = feats.point_names.index("MidEars")
    le, re = BODY_25.index("LEar"), BODY_25.index("REar")
    assert feats.points[0, ears] == pytest.approx(norm(100 + 5 * (le + re), 50 + 2.5 * (le + re)))
    i = feats.point_names.index("LeftUpLeg")
    hip = BODY_25.index("LHip")
    assert feats.points[0, i] == pytest.approx(norm(100 + 10 * hip, 50 + 5 * hip))
    toe = feats.point_names.index("RightToeBase_End")  # the big toe is the toe's tip
    rt = BODY_25.index("RBigToe")
    assert feats.points[0, toe] == pytest.approx(norm(100 + 10 * rt, 50 + 5 * rt))
    assert feats.points[1, i] == pytest.approx(norm(101 + 10 * hip, 50 + 5 * hip))  # the confident person
    knee = feats.point_names.index("LeftLeg")
    assert feats.confidences[2, knee] == 0.0 and np.isnan(feats.points[2, knee]).all()
    assert any("several people" in n for n in feats.notes)
    skeleton = mr.load_bvh(Path(__file__).resolve().parents[2] / "data" / "mocap"
                           / "cmu_10_04_walk.bvh").skeleton
    from motionrecon.detectors import VIRTUAL_POINTS

    for n in feats.point_names:
        if n not in VIRTUAL_POINTS:
            skeleton.point_index(n)


def test_openpose_person_id_and_errors(tmp_path: Path) -> None:
    for f in range(2):
        people = [{"person_id": [7], "pose_keypoints_2d": body25(0)},
                  {"person_id": [3], "pose_keypoints_2d": body25(50)}]
        (tmp_path / f"v_{f:012d}_keypoints.json").write_text(json.dumps({"people": people}))
    feats = load_openpose(tmp_path, fps=30, image_size=(W, H), person=3)
    i = feats.point_names.index("LeftUpLeg")
    k = BODY_25.index("LHip")
    assert feats.points[0, i] == pytest.approx(norm(150 + 10 * k, 50 + 5 * k))
    with pytest.raises(mr.InvalidArgumentError, match="no frame has person 9"):
        load_openpose(tmp_path, fps=30, image_size=(W, H), person=9)
    people = [{"pose_keypoints_2d": [1, 2, 3]}]
    (tmp_path / f"v_{5:012d}_keypoints.json").write_text(json.dumps({"people": people}))
    with pytest.raises(mr.FileFormatError, match="75 finite numbers"):
        load_openpose(tmp_path, fps=30, image_size=(W, H))
    with pytest.raises(mr.FileFormatError, match="no \\*_keypoints.json"):
        load_openpose(tmp_path / "nothing", fps=30, image_size=(W, H))


def coco_kp(offset: float, vis: float = 2.0) -> list[float]:
    return [v for i in range(17) for v in (200.0 + 8 * i + offset, 100.0 + 4 * i, vis)]


def test_coco_results(tmp_path: Path) -> None:
    results = [{"image_id": 2, "category_id": 1, "keypoints": coco_kp(2), "score": 0.9, "track_id": 1},
               {"image_id": 1, "category_id": 1, "keypoints": coco_kp(1), "score": 0.9, "track_id": 1},
               {"image_id": 1, "category_id": 1, "keypoints": coco_kp(90, vis=0.3), "score": 0.4,
                "track_id": 2}]
    p = tmp_path / "results.json"
    p.write_text(json.dumps(results))
    feats = load_coco(p, fps=30, image_size=(W, H))
    assert feats.num_frames == 2
    assert len(feats.point_names) == 15  # the limbs' joints and three mid-points
    mid = feats.point_names.index("MidHip")
    lh, rh = COCO_17.index("left_hip"), COCO_17.index("right_hip")
    assert feats.points[0, mid] == pytest.approx(norm(201 + 4 * (lh + rh), 100 + 2 * (lh + rh)))
    knee = feats.point_names.index("RightLeg")
    rk = COCO_17.index("right_knee")
    assert feats.points[0, knee] == pytest.approx(norm(201 + 8 * rk, 100 + 4 * rk))  # image 1 first
    two = load_coco(p, fps=30, image_size=(W, H), person=2)
    assert two.confidences[1].max() == 0.0  # track 2 is not in image 2
    assert any("without the person" in n for n in two.notes)
    p.write_text(json.dumps([{"image_id": 1, "keypoints": [1, 2]}]))
    with pytest.raises(mr.FileFormatError, match="51 finite numbers"):
        load_coco(p, fps=30, image_size=(W, H))


def test_mediapipe_landmarks(tmp_path: Path) -> None:
    frame = [{"x": 0.2 + 0.01 * i, "y": 0.3 + 0.005 * i, "z": 0.0, "visibility": 0.8} for i in range(33)]
    p = tmp_path / "mp.json"
    p.write_text(json.dumps({"frames": [frame, None, frame]}))
    feats = load_mediapipe(p, fps=60, image_size=(W, H))
    toe = feats.point_names.index("LeftToeBase_End")
    k = MEDIAPIPE_33.index("left_foot_index")
    assert feats.points[0, toe] == pytest.approx(norm((0.2 + 0.01 * k) * W, (0.3 + 0.005 * k) * H))
    assert feats.confidences[1].max() == 0.0 and feats.confidences[0, toe] == pytest.approx(0.8)
    p.write_text(json.dumps([frame[:10], frame]))
    with pytest.raises(mr.FileFormatError, match="33 landmarks"):
        load_mediapipe(p, fps=60, image_size=(W, H))
    with pytest.raises(mr.InvalidArgumentError, match="fps"):
        p.write_text(json.dumps([frame, frame]))
        load_mediapipe(p, fps=0, image_size=(W, H))


def test_import_command_writes_features_reconstruct_reads(tmp_path: Path, capsys) -> None:
    from motionrecon.cli import main
    from motionrecon.features import load_features

    folder = tmp_path / "op"
    folder.mkdir()
    for f in range(2):
        people = [{"pose_keypoints_2d": body25(f)}, {"pose_keypoints_2d": body25(9, conf=0.1)}]
        (folder / f"x_{f:012d}_keypoints.json").write_text(json.dumps({"people": people}))
    out = tmp_path / "features.json"
    assert main(["import", "--format", "openpose", str(folder), "--fps", "30", "--image-size", f"{W}x{H}",
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "several people" in captured.err and "2 frames" in captured.out
    skeleton = mr.load_bvh(Path(__file__).resolve().parents[2] / "data" / "mocap"
                           / "cmu_10_04_walk.bvh").skeleton
    f = load_features(out, skeleton)
    assert f.num_frames == 2 and "LeftUpLeg" in f.point_names
    assert main(["import", "--format", "coco", str(tmp_path / "none.json"), "--fps", "30", "--image-size",
                 "10x10", "--out", str(tmp_path / "g.json")]) == 1
    assert "cannot read" in capsys.readouterr().err and not (tmp_path / "g.json").exists()


def test_virtual_points_join_the_skeleton_for_the_solve() -> None:
    from motionrecon.detectors import virtual_point_positions, with_virtual_points

    clip = mr.load_bvh(Path(__file__).resolve().parents[2] / "data" / "mocap"
                       / "cmu_10_01_soccer_kick.bvh").slice(500, 560)
    s2 = with_virtual_points(clip.skeleton, clip, ["MidHip", "MidShoulder", "MidEars"])
    assert s2.num_joints == clip.skeleton.num_joints and s2.dof_map.num_dofs == clip.skeleton.dof_map.num_dofs
    aug = mr.Motion(s2, clip.frame_time, clip.root_positions, clip.rotations)
    p, q = mr.kinematics.forward_kinematics(aug), mr.kinematics.forward_kinematics(clip)
    for n in ("MidHip", "MidShoulder", "MidEars"):
        assert np.abs(p[:, s2.point_index(n)] - virtual_point_positions(clip.skeleton, q, n)).max() < 1e-9
    with pytest.raises(mr.InvalidArgumentError, match="virtual point"):
        with_virtual_points(clip.skeleton, clip, ["Pelvis"])


def test_a_users_detector_map(tmp_path: Path) -> None:
    from motionrecon.detectors import load_detector_map

    results = [{"image_id": i, "keypoints": coco_kp(i), "score": 0.9} for i in range(2)]
    (tmp_path / "r.json").write_text(json.dumps(results))
    (tmp_path / "map.json").write_text(json.dumps({"map": {"LeftLeg": "left_knee",
                                                           "MidHip": ["left_hip", "right_hip"]}}))
    feats = load_coco(tmp_path / "r.json", fps=30, image_size=(W, H),
                      mapping=load_detector_map(tmp_path / "map.json"))
    assert feats.point_names == ("LeftLeg", "MidHip")
    (tmp_path / "bad.json").write_text(json.dumps({"LeftLeg": "left_kneecap"}))
    with pytest.raises(mr.InvalidArgumentError, match="left_kneecap"):
        load_coco(tmp_path / "r.json", fps=30, image_size=(W, H),
                  mapping=load_detector_map(tmp_path / "bad.json"))
    (tmp_path / "bad2.json").write_text(json.dumps({"LeftLeg": 3}))
    with pytest.raises(mr.FileFormatError, match="keypoint name"):
        load_detector_map(tmp_path / "bad2.json")


def test_imported_detections_reconstruct_end_to_end(tmp_path: Path) -> None:
    """A detector-style video (BODY_25 keypoints projected from CMU 10_02) written as OpenPose
    files, imported, and reconstructed by the command line."""
    from motionrecon.cli import main
    from motionrecon.features import TrackingCamera, synthesize_features

    data = Path(__file__).resolve().parents[2] / "data" / "mocap"
    actor = mr.load_bvh(data / "cmu_10_02_soccer_kick.bvh")
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0), fps=30.0, noise_px=1.0, start=2.25,
                                end=3.45, style="body25")
    px = feats.to_pixels(feats.points)
    from motionrecon.keypoints import OPENPOSE_TO_CMU

    folder = tmp_path / "op"
    folder.mkdir()
    for f in range(feats.num_frames):
        kp = np.zeros((25, 3))
        for k, (_point, source) in enumerate(OPENPOSE_TO_CMU.items()):
            names = source if isinstance(source, tuple) else (source,)
            for n in names:  # a mid-point's two ears both at the mid-point
                kp[BODY_25.index(n)] = [px[f, k, 0], px[f, k, 1], 0.9]
        people = [{"pose_keypoints_2d": kp.ravel().tolist()}]
        (folder / f"v_{f:012d}_keypoints.json").write_text(json.dumps({"people": people}))
    keys = mr.load_keytimes(data / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 2.25 + feats.duration)
    (tmp_path / "keys.json").write_text(json.dumps(keys.to_dict()))
    assert main(["import", "--format", "openpose", str(folder), "--fps", "30", "--image-size", "1920x1080",
                 "--out", str(tmp_path / "f.json")]) == 0
    out = tmp_path / "rec"
    assert main(["reconstruct", "--quiet", "--reference", str(data / "cmu_10_01_soccer_kick.bvh"),
                 "--reference-range", "4.2:5.7", "--features", str(tmp_path / "f.json"), "--keytimes",
                 str(tmp_path / "keys.json"), "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    rows = {r["row"]: r["mean"] for r in report["table2"]}
    assert rows["reconstructed"] * 10 < rows["timewarped"]
    assert main(["overlay", "--quiet", "--result", str(out), "--out", str(tmp_path / "o.avi")]) == 0


def test_coco_frame_ids_keep_the_timing_and_bad_values_are_errors(tmp_path: Path) -> None:
    p = tmp_path / "r.json"
    p.write_text(json.dumps([{"image_id": i, "keypoints": coco_kp(i)} for i in (0, 1, 4)]))
    feats = load_coco(p, fps=30, image_size=(W, H))
    assert feats.num_frames == 5 and feats.confidences[2].max() == 0.0  # ids 2 and 3: no detection
    assert any("no detection" in n for n in feats.notes)
    p.write_text(json.dumps([{"image_id": f"frame_{i}.jpg", "keypoints": coco_kp(i)} for i in (10, 2, 1)]))
    named = load_coco(p, fps=30, image_size=(W, H))
    knee = named.point_names.index("LeftLeg")
    k = COCO_17.index("left_knee")
    assert [round(named.to_pixels(named.points[f, knee])[0]) for f in range(3)] == [201 + 8 * k, 202 + 8 * k,
                                                                                    210 + 8 * k]
    for bad, says in (([1, 2], "image_id"), (1, "an integer of 401 digits")):
        entry = {"image_id": bad, "keypoints": coco_kp(0)} if says == "image_id" else \
            {"image_id": 1, "keypoints": [10 ** 400] + coco_kp(0)[1:]}
        p.write_text(json.dumps([entry, {"image_id": 2, "keypoints": coco_kp(0)}]))
        with pytest.raises(mr.FileFormatError, match=says):
            load_coco(p, fps=30, image_size=(W, H))
    p.write_text(json.dumps([{"image_id": i, "keypoints": [0.5] * 51} for i in range(2)]))
    with pytest.raises(mr.FileFormatError, match="look normalised"):
        load_coco(p, fps=30, image_size=(W, H))


def test_virtual_points_need_their_joints_and_import_needs_a_file_name(tmp_path: Path, capsys) -> None:
    from motionrecon.cli import main
    from motionrecon.features import load_features

    other = mr.load_bvh(Path(__file__).resolve().parents[1] / "fixtures" / "two_joints.bvh",
                        scale=1.0).skeleton
    p = tmp_path / "f.json"
    p.write_text(json.dumps({"fps": 30, "image_size": [100, 100], "joints": ["MidHip"],
                             "frames": [[[1, 2]], [[1, 2]]]}))
    with pytest.raises(mr.InvalidArgumentError, match="virtual point 'MidHip'"):
        load_features(p, other)
    assert main(["import", "--format", "coco", str(p), "--fps", "30", "--image-size", "10x10",
                 "--out", str(tmp_path) + "/"]) == 1
    assert "not a folder" in capsys.readouterr().err


def test_import_keeps_a_part_of_the_video(tmp_path: Path, capsys) -> None:
    # The street video's MediaPipe landmarks from 3.12 s (frame 156) to 4.08 s (frame 204).
    from motionrecon.cli import main
    from motionrecon.detectors import load_mediapipe
    from motionrecon.features import load_features

    src = Path(__file__).resolve().parents[2] / "data" / "video" / "street_walk.mediapipe.json"
    out = tmp_path / "walk.json"
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--start", "3.12", "--end", "4.08", "--out", str(out)]) == 0
    assert "frames 156-204" in capsys.readouterr().err
    skeleton = mr.load_bvh(Path(__file__).resolve().parents[2] / "data" / "mocap"
                           / "cmu_10_04_walk.bvh").skeleton
    part, whole = load_features(out, skeleton), load_mediapipe(src, 50.0, (1280, 720))
    assert part.num_frames == 49
    present = part.confidences > 0
    assert np.allclose(part.points[present], whole.points[156:205][present], atol=1e-6)
    for start, end, message in [(9.0, None, "after the video's last frame"),
                                (2.0, 1.0, "must not come before"), (-1.0, None, ">= 0")]:
        with pytest.raises(mr.InvalidArgumentError, match=message):
            whole.window(start, end)
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--start", "99", "--out", str(tmp_path / "none.json")]) == 1
    assert "--start/--end of" in capsys.readouterr().err and not (tmp_path / "none.json").exists()


def test_import_refuses_to_overwrite_its_input_and_a_size_of_zero(tmp_path: Path, capsys) -> None:
    # --out the detector file itself would replace the landmarks by the features read from them.
    import shutil

    from motionrecon.cli import main

    src = tmp_path / "landmarks.json"
    shutil.copy(Path(__file__).resolve().parents[2] / "data" / "video" / "street_walk.mediapipe.json", src)
    before = src.read_bytes()
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--out", str(src)]) == 1
    assert "that is the input" in capsys.readouterr().err and src.read_bytes() == before
    for size in ("0x720", "1280x-720"):
        assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", size,
                     "--out", str(tmp_path / "f.json")]) == 1
        err = capsys.readouterr().err
        assert f"--image-size {size!r}" in err and "> 0" in err and "Warning" not in err, err
        assert not (tmp_path / "f.json").exists()


def test_a_detector_file_given_as_features_says_how_to_import_it(tmp_path: Path) -> None:
    from motionrecon.features import load_features

    src = Path(__file__).resolve().parents[2] / "data" / "video" / "street_walk.mediapipe.json"
    with pytest.raises(mr.FileFormatError, match="motionrecon import --format mediapipe"):
        load_features(src)
    frame = tmp_path / "frame_000000000000_keypoints.json"
    frame.write_text(json.dumps({"version": 1.3, "people": []}))
    with pytest.raises(mr.FileFormatError, match="motionrecon import --format openpose FOLDER"):
        load_features(frame)


def test_a_features_file_with_extra_keys_is_still_one_and_import_names_a_missing_input(tmp_path: Path,
                                                                                        capsys) -> None:
    # A "people" key beside "frames" is an extra key of a features file, not OpenPose's frame; a
    # missing detector file is said to be missing even where --out exists.
    from motionrecon.cli import main
    from motionrecon.features import load_features

    p = tmp_path / "f.json"
    p.write_text(json.dumps({"fps": 30, "image_size": [100, 100], "joints": ["Hips"], "people": [],
                             "frames": [[[1, 2]], [[1, 2]]]}))
    assert load_features(p).num_frames == 2
    assert main(["import", "--format", "mediapipe", str(tmp_path / "none.json"), "--fps", "50",
                 "--image-size", "1280x720", "--out", str(p)]) == 1
    err = capsys.readouterr().err
    assert "none.json" in err and "Errno" not in err, err
