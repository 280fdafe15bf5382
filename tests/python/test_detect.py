"""motionrecon detect: MediaPipe Pose on a video (the optional extra motionrecon[detect]).

The videos are made here: people drawn as filled limbs (trousers, a shirt, a head) posed by a
shipped CMU walk and seen by a tracking camera, so that where each joint is in every frame is
known. The tests that run MediaPipe are skipped, with the reason, when the extra is missing
(``make test`` installs it).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.detect import _pose_module, detect_video
from motionrecon.errors import InvalidArgumentError, MotionreconError
from motionrecon.features import TrackingCamera, synthesize_features

cv2 = pytest.importorskip("cv2")

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
W, H, FPS = 640, 480, 25.0
# CMU points MediaPipe's landmarks map to, compared with where the drawing put them.
COMPARED = ("LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg", "LeftFoot", "RightFoot")

try:
    _pose_module()
    MISSING = None
except MotionreconError as e:
    MISSING = str(e)
needs_mediapipe = pytest.mark.skipif(MISSING is not None,
                                     reason=f"the detect extra is not installed: {MISSING}")


def _person_tracks(start: float, shift_px: float) -> dict[str, np.ndarray]:
    """Pixel tracks (F, 2) of every skeleton point of the walk from ``start`` s, 41 frames."""
    walk = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    names = list(walk.skeleton.point_names)
    feats = synthesize_features(walk, TrackingCamera(azimuth=60.0, elevation=5.0, distance=4.5,
                                                     focal_length=2.0),
                                fps=FPS, start=start, end=start + 40 / FPS, image_size=(W, H), points=names)
    px = feats.to_pixels(feats.points)
    return {n: px[:, i] + [shift_px, 0.0] for i, n in enumerate(names)}


def _draw(img: np.ndarray, p: dict[str, np.ndarray], k: int, shirt: tuple[int, int, int]) -> None:
    def seg(a: str, b: str, colour, t: int) -> None:
        cv2.line(img, tuple(np.int32(p[a][k])), tuple(np.int32(p[b][k])), colour, t, cv2.LINE_AA)

    skin, trousers, shoe = (150, 180, 225), (90, 50, 40), (30, 30, 30)
    for side, shade in (("Right", 0.75), ("Left", 1.0)):  # the far side darker
        def c(col, shade=shade):
            return tuple(int(v * shade) for v in col)
        seg(side + "UpLeg", side + "Leg", c(trousers), 22)
        seg(side + "Leg", side + "Foot", c(trousers), 18)
        seg(side + "Foot", side + "ToeBase_End", c(shoe), 12)
        seg(side + "Arm", side + "ForeArm", c(shirt), 16)
        seg(side + "ForeArm", side + "Hand", c(skin), 12)
        cv2.circle(img, tuple(np.int32(p[side + "Hand"][k])), 8, c(skin), -1, cv2.LINE_AA)
    torso = np.int32([p[n][k] for n in ("LeftArm", "RightArm", "RightUpLeg", "LeftUpLeg")])
    cv2.fillConvexPoly(img, cv2.convexHull(torso), shirt, cv2.LINE_AA)
    seg("Neck", "Head", skin, 14)
    head = 0.5 * (p["Head_End"][k] + p["Head"][k])
    r = int(0.55 * np.linalg.norm(p["Head_End"][k] - p["Neck"][k]))
    cv2.circle(img, tuple(np.int32(head)), r, skin, -1, cv2.LINE_AA)


def _video(path: Path, people: list[tuple[dict, tuple[int, int, int]]]) -> Path:
    rng = np.random.default_rng(0)
    background = (rng.normal(0, 6, (H, W, 3)) + [150, 170, 160]).clip(0, 255).astype(np.uint8)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), FPS, (W, H))
    assert writer.isOpened()
    for k in range(len(people[0][0]["Hips"])):
        img = background.copy()
        for tracks, shirt in people:
            _draw(img, tracks, k, shirt)
        writer.write(img)
    writer.release()
    return path


@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    tracks = _person_tracks(1.0, 0.0)
    return _video(tmp_path_factory.mktemp("detect") / "walk.mp4", [(tracks, (60, 60, 180))]), tracks


def _errors_px(feats, tracks, first: int = 0) -> np.ndarray:
    px = feats.to_pixels(feats.points)
    out = []
    for name in COMPARED:
        i = feats.point_names.index(name)
        seen = feats.confidences[:, i] > 0
        out.append(np.linalg.norm(px[seen, i] - tracks[name][first:first + feats.num_frames][seen], axis=1))
    return np.concatenate(out)


def test_without_the_extra_the_error_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # import mediapipe raises ImportError
    video = tmp_path / "any.mp4"
    # A missing video is named first: installing the extra would not help.
    with pytest.raises(InvalidArgumentError, match="any.mp4: no such video file"):
        detect_video(video)
    video.write_bytes(b"")
    hint = r'pip install "motionrecon\[detect\]".*requirements-detect.txt'
    with pytest.raises(MotionreconError, match=hint):
        detect_video(video)


@pytest.mark.parametrize("kwargs, message", [
    ({"start": -1.0}, "--start -1"),
    ({"end": float("nan")}, "--end nan"),
    ({"start": 2.0, "end": 1.0}, "the end must come after the start"),
    ({"fps": 0.0}, "--fps 0"),
])
def test_bad_arguments_are_named_before_anything_runs(kwargs, message, tmp_path):
    with pytest.raises(InvalidArgumentError, match=message):
        detect_video(tmp_path / "any.mp4", **kwargs)


@needs_mediapipe
def test_a_missing_or_unreadable_video_is_named(tmp_path):
    with pytest.raises(InvalidArgumentError, match="no such video file"):
        detect_video(tmp_path / "none.mp4")
    bad = tmp_path / "not_a_video.mp4"
    bad.write_text("hello")
    with pytest.raises(InvalidArgumentError, match="OpenCV cannot open"):
        detect_video(bad)


@needs_mediapipe
def test_detects_the_drawn_walker_where_it_is(walker):
    video, tracks = walker
    feats = detect_video(video)
    assert feats.fps == pytest.approx(FPS) and tuple(feats.image_size) == (W, H)
    assert feats.num_frames == 41
    assert np.mean(np.any(feats.confidences > 0, axis=1)) > 0.95
    err = _errors_px(feats, tracks)
    # The drawing's joints are the mocap's joint centres, MediaPipe's its own anatomical guesses.
    assert np.median(err) < 12.0, np.median(err)
    assert np.percentile(err, 90) < 30.0


@needs_mediapipe
def test_start_and_end_pick_the_frames(walker):
    video, tracks = walker
    feats = detect_video(video, start=0.4, end=1.2)  # frames 10..30
    assert feats.num_frames == 21
    assert np.median(_errors_px(feats, tracks, first=10)) < 12.0
    assert any("--start 0.400" in n for n in feats.notes)
    with pytest.raises(InvalidArgumentError, match="past the video's last frame"):
        detect_video(video, start=10.0)


@needs_mediapipe
def test_person_box_follows_the_chosen_one_of_two(tmp_path):
    left, right = _person_tracks(1.0, -160.0), _person_tracks(1.8, 170.0)
    video = _video(tmp_path / "two.mp4", [(left, (60, 60, 180)), (right, (40, 140, 60))])
    hips = right["Hips"][0]
    box = (hips[0] - 110, 20, hips[0] + 110, H - 10)
    feats = detect_video(video, person=box)
    assert np.median(_errors_px(feats, right)) < 12.0
    assert np.median(_errors_px(feats, left)) > 150.0
    with pytest.raises(InvalidArgumentError, match="outside"):
        detect_video(video, person=(W + 10, 0, W + 50, 40))
    with pytest.raises(InvalidArgumentError, match="X0 < X1"):
        detect_video(video, person=(300, 0, 200, 40))


@needs_mediapipe
def test_detect_reconstruct_overlay_from_the_command_line(walker, tmp_path):
    video, _ = walker
    run = [sys.executable, "-m", "motionrecon"]
    feats = tmp_path / "features.json"
    p = subprocess.run(run + ["detect", str(video), "--out", str(feats), "--quiet"], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert "person found in 100% of the frames" in p.stdout
    assert "XNNPACK" not in p.stderr and "W0000" not in p.stderr  # MediaPipe's start-up noise is silenced
    assert json.loads(feats.read_text())["fps"] == pytest.approx(FPS)
    out = tmp_path / "out"
    p = subprocess.run(run + ["reconstruct", "--library", str(DATA), "--features", str(feats), "--out",
                              str(out), "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["inputs"]["reference_choice"]["clip"] == "cmu_10_04_walk"
    p = subprocess.run(run + ["overlay", "--result", str(out), "--video", str(video), "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (out / "overlay.mp4").stat().st_size > 0


def test_the_person_box_never_collapses_at_an_edge():
    from motionrecon.detect import BOX_MIN, _follow

    box = np.array([600.0, 100.0, 640.0, 400.0])
    edge = np.zeros((33, 3))
    edge[:, 0], edge[:, 1], edge[:, 2] = 640.0, np.linspace(100, 400, 33), 1.0  # every landmark on the edge
    squeezed = _follow(box, edge, (W, H))
    assert squeezed[2] - squeezed[0] >= BOX_MIN * W - 1e-9
    lost = squeezed
    for _ in range(20):  # the person gone: the box opens up
        lost = _follow(lost, None, (W, H))
    assert lost[0] == 0.0 and lost[2] == W
