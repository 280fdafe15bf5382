"""Videos of a reconstruction: the 2D overlay on the video's frames and a 3D stick-figure view.

Both read a ``motionrecon reconstruct`` output folder (motion.bvh, cameras.json, report.json,
whose inputs name the features file). docs/cli.md describes the commands.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from . import _core
from .bvh import load_bvh
from .errors import FileFormatError, InvalidArgumentError
from .features import Features, load_features

__all__ = ["BONES", "draw_skeleton", "overlay_video", "stick_video"]

#: Bones drawn between CMU points (both ends must be present to draw one).
BONES = [("Hips", "LeftUpLeg"), ("LeftUpLeg", "LeftLeg"), ("LeftLeg", "LeftFoot"), ("LeftFoot", "LeftToeBase"),
         ("Hips", "RightUpLeg"), ("RightUpLeg", "RightLeg"), ("RightLeg", "RightFoot"),
         ("RightFoot", "RightToeBase"), ("Hips", "LowerBack"), ("LowerBack", "Neck"), ("Neck", "Head"),
         ("Neck", "LeftArm"), ("LeftArm", "LeftForeArm"), ("LeftForeArm", "LeftHand"), ("Neck", "RightArm"),
         ("RightArm", "RightForeArm"), ("RightForeArm", "RightHand")]


def _load_result(result_dir: str | os.PathLike) -> tuple[_core.Motion, dict, Features]:
    d = Path(result_dir)
    for name in ("motion.bvh", "cameras.json", "report.json"):
        if not (d / name).is_file():
            raise InvalidArgumentError(f"{d}: no {name}; give a folder written by 'motionrecon reconstruct'")
    motion = load_bvh(d / "motion.bvh")
    try:
        cameras = json.loads((d / "cameras.json").read_text())
        report = json.loads((d / "report.json").read_text())
    except ValueError as e:
        raise FileFormatError(f"{d}: cameras.json or report.json is not valid JSON ({e})", path=str(d)) from None
    feats_path = report.get("inputs", {}).get("features")
    if not feats_path or not Path(feats_path).is_file():
        raise InvalidArgumentError(f"{d}/report.json names the features file {feats_path!r}, which is not there")
    return motion, cameras, load_features(feats_path, motion.skeleton)


def _writer(path: Path, fps: float, size: tuple[int, int]):
    import cv2

    suffix = path.suffix.lower()
    fourcc = {".mp4": "mp4v", ".avi": "MJPG"}.get(suffix)
    if fourcc is None:
        raise InvalidArgumentError(f"{path}: write .mp4 or .avi")
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), float(fps), size)
    if not w.isOpened():
        raise InvalidArgumentError(f"{path}: OpenCV cannot write this video format here; try .avi")
    return w


def draw_skeleton(img, pts: dict[str, np.ndarray], color, thickness: int = 2) -> None:
    import cv2

    for a, b in BONES:
        if a in pts and b in pts and np.all(np.isfinite(pts[a])) and np.all(np.isfinite(pts[b])):
            cv2.line(img, tuple(int(v) for v in pts[a]), tuple(int(v) for v in pts[b]), color, thickness, cv2.LINE_AA)


def overlay_video(result_dir: str | os.PathLike, out: str | os.PathLike, video: str | os.PathLike | None = None,
                  progress=None) -> int:
    """Draw the features (red dots) and the projected reconstruction (blue) on each video frame
    (or on a blank canvas of the image size) and write ``out`` (.mp4 / .avi). Returns frames written."""
    import cv2

    motion, cameras, feats = _load_result(result_dir)
    focal = cameras.get("focal_length")
    focal = math.inf if focal is None else float(focal)
    w, h = feats.image_size
    cap = None
    if video is not None:
        cap = cv2.VideoCapture(os.fspath(video))
        if not cap.isOpened():
            raise InvalidArgumentError(f"{video}: OpenCV cannot open this video")
    out_path = Path(out)
    writer = _writer(out_path, feats.fps, (w, h))
    kin = _core.Kinematics(motion.skeleton)
    names = list(feats.point_names)
    frames = min(feats.num_frames, len(cameras["frames"]))
    written = 0
    try:
        for k in range(frames):
            if cap is not None:
                ok, img = cap.read()
                if not ok:
                    break
                if img.shape[1] != w or img.shape[0] != h:
                    img = cv2.resize(img, (w, h))
            else:
                img = np.full((h, w, 3), 255, np.uint8)
            c = cameras["frames"][k]
            t = min(k / feats.fps, motion.duration)
            _, rot = motion.sample(np.array([t]))
            p = kin.forward(np.zeros(3), rot[0])  # every skeleton point, root-relative
            uv = _core.project(p, np.array(c["rotation"]), float(c["gamma"]), np.array(c["root_image"]), focal)
            px = feats.to_pixels(uv)
            draw_skeleton(img, dict(zip(motion.skeleton.point_names, px)), (200, 90, 30), max(2, w // 480))
            fpx = feats.to_pixels(feats.points[k])
            for i in range(len(names)):
                if feats.confidences[k, i] > 0:
                    cv2.circle(img, tuple(int(v) for v in fpx[i]), max(3, w // 320), (30, 30, 220), -1, cv2.LINE_AA)
            cv2.putText(img, f"{k / feats.fps:6.2f} s", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 2)
            writer.write(img)
            written += 1
            if progress:
                progress(written, frames)
    finally:
        writer.release()
        if cap is not None:
            cap.release()
    return written


def stick_video(result_dir: str | os.PathLike, out: str | os.PathLike, azimuth: float = 0.0, elevation: float = 15.0,
                others: Sequence[tuple[str, _core.Motion, float]] = (), size: int = 480, progress=None) -> int:
    """A 3D stick-figure animation of the reconstruction (blue), optionally beside other motions
    (name, motion, start time in it), seen from ``azimuth`` / ``elevation`` degrees (orthographic,
    root-relative, the ground line drawn), written to ``out`` (.mp4 / .avi / .gif)."""
    import cv2

    motion, _, _ = _load_result(result_dir)
    panels = [("reconstruction", motion, 0.0)] + list(others)
    az, el = math.radians(azimuth), math.radians(elevation)
    right = np.array([math.cos(az), 0.0, -math.sin(az)])
    up = np.array([-math.sin(el) * math.sin(az), math.cos(el), -math.sin(el) * math.cos(az)])
    n = motion.num_frames
    fps = motion.fps
    step = max(1, round(fps / 30.0))  # at most ~30 frames per second in the video
    frames_out = []
    kin = {}
    for _, m, _ in panels:
        kin[id(m)] = _core.Kinematics(m.skeleton)
    for f in range(0, n, step):
        canvas = np.full((size, size * len(panels), 3), 255, np.uint8)
        for k, (name, m, start) in enumerate(panels):
            t = min(start + f / fps, m.duration)
            root, rot = m.sample(np.array([t]))
            pts = kin[id(m)].forward(root[0], rot[0])
            centre = pts[0].copy()
            centre[1] = 0.0
            rel = pts - centre
            scale = size / 2.6
            xy = np.stack([size / 2 + scale * (rel @ right), size * 0.85 - scale * (rel @ up)], axis=1)
            xy[:, 0] += k * size
            named = {p: xy[i] for i, p in enumerate(m.skeleton.point_names)}
            g0 = (int(k * size + 10), int(size * 0.85))
            cv2.line(canvas, g0, (int((k + 1) * size - 10), int(size * 0.85)), (160, 160, 160), 1)
            draw_skeleton(canvas, named, (200, 90, 30) if k == 0 else (90, 90, 90))
            cv2.putText(canvas, name, (k * size + 10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
        frames_out.append(canvas)
        if progress:
            progress(len(frames_out), (n + step - 1) // step)
    out_path = Path(out)
    if out_path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(fr[:, :, ::-1]) for fr in frames_out]
        images[0].save(out_path, save_all=True, append_images=images[1:], duration=int(1000 * step / fps), loop=0)
    else:
        writer = _writer(out_path, fps / step, (size * len(panels), size))
        try:
            for fr in frames_out:
                writer.write(fr)
        finally:
            writer.release()
    return len(frames_out)
