"""Drawings of a result (python/motionrecon/render.py): where things land in the frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from motionrecon.cli import main  # noqa: E402
from motionrecon.features import load_features  # noqa: E402
from motionrecon.render import overlay_video, stick_video  # noqa: E402

BLUE = np.array([200, 90, 30])  # BGR: the reconstruction's bones
RED = np.array([30, 30, 220])  # the features' dots


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("render") / "demo"
    assert main(["demo", "--out", str(out), "--no-figures", "--quiet"]) == 0
    return out


def _frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img.astype(int))
    cap.release()
    return frames


def _near(img: np.ndarray, colour: np.ndarray, tolerance: int = 60) -> np.ndarray:
    return np.all(np.abs(img - colour) < tolerance, axis=2)


def test_the_overlay_draws_the_skeleton_through_the_features(demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "overlay.avi"
    written = overlay_video(demo, out)
    feats = load_features(demo / "features.json")
    frames = _frames(out)
    assert written == len(frames) == feats.num_frames
    assert frames[0].shape[:2] == (feats.image_size[1], feats.image_size[0])
    assert not (tmp_path / ".overlay.partial.avi").exists()
    close = total = 0
    for k in (0, feats.num_frames // 2, feats.num_frames - 1):
        img = frames[k]
        blue = np.argwhere(_near(img, BLUE))  # (row, col) of the drawn bones
        red = _near(img, RED)
        assert len(blue) > 500  # a whole skeleton, not a speck
        px = feats.to_pixels(feats.points[k])
        for i in np.nonzero(feats.confidences[k] > 0)[0]:
            col, row = px[i]
            assert red[int(row), int(col)], f"frame {k}: no feature dot at point {feats.point_names[i]}"
            # The reconstruction fits the features to a few pixels: a bone passes near each dot.
            d = np.min(np.hypot(blue[:, 0] - row, blue[:, 1] - col))
            close += d <= 12.0
            total += 1
    assert close >= 0.9 * total, f"{close} of {total} features have a bone within 12 px"


def test_the_3d_view_keeps_the_figure_standing_on_its_ground_line(demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "view.avi"
    size = 320
    written = stick_video(demo, out, size=size)
    frames = _frames(out)
    assert written == len(frames) > 0
    for img in frames[:: max(1, len(frames) // 4)]:
        rows = np.nonzero(np.any(_near(img, BLUE), axis=1))[0]
        assert len(rows) > 0
        # The drawn points (toes to the head joint) span 1.2-1.3 m in this kick, at size / 2.6
        # pixels per metre seen from 15 degrees up: 0.44-0.48 size; the feet on the ground line
        # at 0.85 size (the kick's raised foot leaves the other one down).
        assert 0.38 * size < rows.max() - rows.min() < 0.55 * size
        assert abs(rows.max() - 0.85 * size) < 0.06 * size
    with pytest.raises(Exception, match="--start"):
        stick_video(demo, tmp_path / "bad.avi", start=99.0)
