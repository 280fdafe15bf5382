"""Videos of a reconstruction: the 2D overlay on the video's frames and a 3D stick-figure view.

Both read a ``motionrecon reconstruct`` output folder (motion.bvh, cameras.json, report.json,
whose inputs name the features file). docs/cli.md describes the commands.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import _core
from ._io import read_json
from .errors import FileFormatError, InvalidArgumentError
from .features import Features, load_features
from .profiles import choose_profile, load_profile, load_rig

__all__ = ["BONES", "bone_points", "draw_skeleton", "overlay_video", "stick_video"]

#: Bones drawn between CMU points (both ends must be present to draw one).
BONES = [("Hips", "LeftUpLeg"), ("LeftUpLeg", "LeftLeg"), ("LeftLeg", "LeftFoot"),
         ("LeftFoot", "LeftToeBase"), ("Hips", "RightUpLeg"), ("RightUpLeg", "RightLeg"),
         ("RightLeg", "RightFoot"), ("RightFoot", "RightToeBase"), ("Hips", "LowerBack"),
         ("LowerBack", "Neck"), ("Neck", "Head"), ("Neck", "LeftArm"), ("LeftArm", "LeftForeArm"),
         ("LeftForeArm", "LeftHand"), ("Neck", "RightArm"), ("RightArm", "RightForeArm"),
         ("RightForeArm", "RightHand")]


def _load_result(result_dir: str | os.PathLike, with_features: bool = True) -> tuple[_core.Motion, list,
                                                                                     float, Features | None]:
    """motion.bvh, the checked cameras (one dict per video frame), the focal length, and the
    features (the file report.json names, or RESULT/features.json when that path is gone)."""
    d = Path(result_dir)
    if d.is_file():
        raise InvalidArgumentError(f"{d}: a file; give the folder 'motionrecon reconstruct' wrote it in "
                                   f"({d.parent}), which holds its cameras and report too")
    for name in ("motion.bvh", "cameras.json", "report.json"):
        if not (d / name).is_file():
            raise InvalidArgumentError(f"{d}: no {name}; give a folder written by 'motionrecon reconstruct'")
    bad = lambda what: FileFormatError(  # noqa: E731
        f"{d}/{what}; rerun 'motionrecon reconstruct' for this folder", path=str(d / what.split(":")[0]))
    cameras = read_json(str(d / "cameras.json"), "result's cameras.json")
    report = read_json(str(d / "report.json"), "result's report.json")
    inputs = report.get("inputs") if isinstance(report, dict) else None
    # The skeleton profile the reconstruction used (a file, or a shipped one by name).
    profile = None
    named = inputs.get("profile") if isinstance(inputs, dict) else None
    if isinstance(named, str):
        try:
            profile = load_profile(named)
        except (InvalidArgumentError, FileFormatError):
            profile = None  # (moved or edited since: the shipped ones the names fit)
    try:
        motion, profile = load_rig(d / "motion.bvh", profile=profile)  # (in the profile's unit if need be)
    except InvalidArgumentError:
        motion, profile = load_rig(d / "motion.bvh")
    frames = cameras.get("frames") if isinstance(cameras, dict) else None
    if not isinstance(frames, list) or not frames:
        raise bad("cameras.json: no 'frames' list")
    for k, c in enumerate(frames):
        try:
            ok = (len(c["rotation"]) == 3 and len(c["root_image"]) == 2 and float(c["gamma"]) > 0 and
                  all(np.isfinite([*map(float, c["rotation"]), *map(float, c["root_image"]),
                                   float(c["gamma"])])))
        except (TypeError, KeyError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise bad(f"cameras.json: frames[{k}] needs a rotation (3), a gamma > 0 and a root_image (2)")
    focal = cameras.get("focal_length")
    if focal is not None and not (isinstance(focal, (int, float)) and focal > 0):
        raise bad("cameras.json: focal_length must be a number > 0 or null")
    focal = math.inf if focal is None else float(focal)
    if not with_features:
        return motion, frames, focal, None, profile
    feats_path = inputs.get("features") if isinstance(inputs, dict) else None
    candidates = [Path(feats_path)] if isinstance(feats_path, str) else []
    if isinstance(feats_path, str) and not Path(feats_path).is_absolute():
        candidates.append(d.parent / feats_path)
    candidates.append(d / "features.json")
    found = next((c for c in candidates if c.is_file()), None)
    if found is None:
        raise InvalidArgumentError(f"{d}/report.json names the features file {feats_path!r}, which is not "
                                   f"there (nor is {d / 'features.json'}); copy the features next to the "
                                   "result")
    # (Features named for the CMU skeleton on a rig: drawn by their own names, not checked.)
    feats = load_features(found, motion.skeleton if profile is None or profile.identity else None)
    window = inputs.get("features_window_s") if isinstance(inputs, dict) else None
    if isinstance(window, list) and len(window) == 2 and all(isinstance(v, (int, float)) for v in window):
        # reconstruct --start/--end used a part of the file: the same part here.
        a, b = float(window[0]), float(window[1])
        if a > 0.0 or b < feats.duration - 0.5 / feats.fps:
            feats = feats.window(a, b)
    return motion, frames, focal, feats, profile


def _temporary(out: Path) -> Path:
    """A temporary name next to ``out`` (the video is renamed into place when complete)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return out.with_name(f".{out.stem}.partial{out.suffix}")


def _writer(path: Path, fps: float, size: tuple[int, int], named: Path):
    """An OpenCV writer of ``path`` (the temporary file); errors name ``named``, the user's."""
    import cv2

    suffix = path.suffix.lower()
    fourcc = {".mp4": "mp4v", ".avi": "MJPG"}.get(suffix)
    if fourcc is None:
        raise InvalidArgumentError(f"{named}: a video is written as .mp4 or .avi: name it so")
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), float(fps), size)
    if not w.isOpened():
        raise InvalidArgumentError(f"{named}: OpenCV cannot write this video format here; try .avi")
    return w


def bone_points(skeleton: _core.Skeleton, xy: np.ndarray, profile=None) -> dict[str, np.ndarray]:
    """The points (P, 2) of a skeleton by the CMU names BONES uses: the skeleton's own names,
    or, for another rig, through its skeleton profile (motionrecon.profiles; callers resolve it
    once, e.g. profiles.choose_profile, not per frame)."""
    named = dict(zip(skeleton.point_names, xy))
    if profile is None or profile.identity:
        return named
    return {cmu: named[rig] for cmu, rig in profile.names.items() if rig in named}


def draw_skeleton(img, pts: dict[str, np.ndarray], color, thickness: int = 2) -> None:
    """The BONES between the points ``pts`` (CMU names; bone_points gives them for any rig)."""
    import cv2

    for a, b in BONES:
        if a in pts and b in pts and np.all(np.isfinite(pts[a])) and np.all(np.isfinite(pts[b])):
            cv2.line(img, tuple(int(v) for v in pts[a]), tuple(int(v) for v in pts[b]), color, thickness,
                     cv2.LINE_AA)


def overlay_video(result_dir: str | os.PathLike, out: str | os.PathLike,
                  video: str | os.PathLike | None = None, progress=None, start: float | None = None) -> int:
    """Draw the features (red dots) and the projected reconstruction (blue) on each video frame
    (or on a blank canvas of the image size) and write ``out`` (.mp4 / .avi). ``start``: seconds
    into ``video`` where the result's first frame is (needed when the video is longer than the
    result, e.g. features imported with --start). Returns frames written."""
    import cv2

    if start is not None and not (math.isfinite(start) and start >= 0.0):
        raise InvalidArgumentError(f"--start {start}: must be a time >= 0 s into the video")
    # (OpenCV also opens image sequences, frames/%04d.png, and URLs: only a plain path must exist.)
    plain = video is not None and "%" not in os.fspath(video) and "://" not in os.fspath(video)
    if plain and not os.path.isfile(video):
        raise InvalidArgumentError(f"{video}: no such video file (--video); leave it out to draw on a blank "
                                   "canvas")
    motion, cam_frames, focal, feats, profile = _load_result(result_dir)
    w, h = feats.image_size
    frames = min(feats.num_frames, len(cam_frames))
    cap = None
    if video is not None:
        cap = cv2.VideoCapture(os.fspath(video))
        if not cap.isOpened():
            raise InvalidArgumentError(f"{video}: OpenCV cannot open this video; convert it to .mp4 (H.264) "
                                       "first")
        vw, vh = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        vfps, vcount = cap.get(cv2.CAP_PROP_FPS), int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        problem = None
        if abs(vw * h - vh * w) > max(w, h):
            problem = f"is {vw}x{vh}, the features' image {w}x{h}"
        elif vfps > 0 and abs(vfps - feats.fps) > 0.01 * feats.fps:
            problem = f"runs at {vfps:g} fps, the features at {feats.fps:g}"
        first = 0 if start is None else int(round(start * feats.fps))
        if 0 < vcount < first + frames:
            problem = (f"has {vcount} frames, the result {frames}" +
                       (f" from frame {first} (--start {start:g} s)" if start is not None else ""))
        elif start is None and vcount > frames + 1:
            problem = (f"has {vcount} frames, the result {frames}: give --start, the time in the video where "
                       "the result begins (e.g. the features' import --start)")
        if problem:
            cap.release()
            raise InvalidArgumentError(f"{video}: the video {problem}; give the video the features came from")
        if first:
            cap.set(cv2.CAP_PROP_POS_FRAMES, first)
    out_path = Path(out)
    partial = _temporary(out_path)
    writer = _writer(partial, feats.fps, (w, h), out_path)
    kin = _core.Kinematics(motion.skeleton)
    names = list(feats.point_names)
    written = 0
    done = False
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
            c = cam_frames[k]
            t = min(k / feats.fps, motion.duration)
            _, rot = motion.sample(np.array([t]))
            p = kin.forward(np.zeros(3), rot[0])  # every skeleton point, root-relative
            uv = _core.project(p, np.array(c["rotation"]), float(c["gamma"]), np.array(c["root_image"]),
                               focal)
            px = feats.to_pixels(uv)
            bones = bone_points(motion.skeleton, px, profile)
            draw_skeleton(img, bones, (200, 90, 30), max(2, w // 480))
            fpx = feats.to_pixels(feats.points[k])
            for i in range(len(names)):
                if feats.confidences[k, i] > 0:
                    cv2.circle(img, tuple(int(v) for v in fpx[i]), max(3, w // 320), (30, 30, 220), -1,
                               cv2.LINE_AA)
            cv2.putText(img, f"{k / feats.fps:6.2f} s", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 2)
            writer.write(img)
            written += 1
            if progress:
                progress(written, frames)
        done = True
    finally:
        writer.release()
        if cap is not None:
            cap.release()
        if done:
            os.replace(partial, out_path)
        elif partial.exists():
            partial.unlink()
    return written


def stick_video(result_dir: str | os.PathLike, out: str | os.PathLike, azimuth: float = 0.0,
                elevation: float = 15.0, others: Sequence[tuple[str, _core.Motion, float]] = (),
                size: int = 480, progress=None, start: float = 0.0, end: float | None = None) -> int:
    """A 3D stick-figure animation of the reconstruction (blue), optionally beside other motions
    (name, motion, start time in it), seen from ``azimuth`` / ``elevation`` degrees (orthographic,
    root-relative, the ground line drawn), written to ``out`` (.mp4 / .avi / .gif); only the
    result's ``start``..``end`` seconds (default: all of it)."""
    import cv2

    out_path = Path(out)
    if out_path.suffix.lower() not in (".gif", ".mp4", ".avi"):
        raise InvalidArgumentError(f"{out_path}: a view is written as .gif, .mp4 or .avi")
    motion, _, _, _, profile = _load_result(result_dir, with_features=False)
    last = motion.duration if end is None else end
    if not (math.isfinite(start) and start >= 0.0 and math.isfinite(last) and start <= last
            <= motion.duration + 1e-9
            and start < motion.duration):
        given = f"--start {start:g}" + (f" / --end {end:g}" if end is not None else "")
        raise InvalidArgumentError(f"{given}: choose a part of the result's 0-{motion.duration:.3f} s")
    panels = [("reconstruction", motion, 0.0)] + list(others)
    az, el = math.radians(azimuth), math.radians(elevation)
    right = np.array([math.cos(az), 0.0, -math.sin(az)])
    up = np.array([-math.sin(el) * math.sin(az), math.cos(el), -math.sin(el) * math.cos(az)])
    n = motion.num_frames
    fps = motion.fps
    step = max(1, round(fps / 30.0))  # at most ~30 frames per second in the video
    frames_out = []
    kin, rigs = {}, {}
    for k, (_, m, _) in enumerate(panels):
        kin[id(m)] = _core.Kinematics(m.skeleton)
        rigs[id(m)] = profile if k == 0 else choose_profile(m.skeleton)  # (once, not per frame)
    first, stop = int(round(start * fps)), min(n, int(round(last * fps)) + 1)
    for f in range(first, stop, step):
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
            named = bone_points(m.skeleton, xy, rigs[id(m)])
            g0 = (int(k * size + 10), int(size * 0.85))
            cv2.line(canvas, g0, (int((k + 1) * size - 10), int(size * 0.85)), (160, 160, 160), 1)
            draw_skeleton(canvas, named, (200, 90, 30) if k == 0 else (90, 90, 90))
            cv2.putText(canvas, name, (k * size + 10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1,
                        cv2.LINE_AA)
        frames_out.append(canvas)
        if progress:
            progress(len(frames_out), (stop - first + step - 1) // step)
    partial = _temporary(out_path)
    try:
        if out_path.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(fr[:, :, ::-1]) for fr in frames_out]
            images[0].save(partial, format="GIF", save_all=True, append_images=images[1:],
                           duration=int(1000 * step / fps), loop=0)
        else:
            writer = _writer(partial, fps / step, (size * len(panels), size), out_path)
            try:
                for fr in frames_out:
                    writer.write(fr)
            finally:
                writer.release()
        os.replace(partial, out_path)
    finally:
        if partial.exists():
            partial.unlink()
    return len(frames_out)


def plot_alignment(alignment, features: Features, out: str | os.PathLike, title: str = "") -> None:
    """A picture to review carried keytimes by (``motionrecon keytimes --plot``): above, the
    reference time matched to each video frame (the alignment's path); below, the image height
    of each foot's features over the video, with every carried event as a vertical line
    (strikes solid, offs dashed, others dotted) in its foot's colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = features.times
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    a.plot(t, alignment.reference_times, color="k")
    a.set_ylabel("reference time (s)")
    a.set_title(title or f"alignment score {alignment.score:.3g}; part "
                         f"{alignment.start:.3f}-{alignment.end:.3f} s")
    names = list(features.point_names)
    colours = {"left": "tab:blue", "right": "tab:red"}
    for side, colour in colours.items():
        for point, style in ((f"{side.title()}Foot", "-"), (f"{side.title()}ToeBase", ":")):
            if point in names:
                i = names.index(point)
                y = np.where(features.confidences[:, i] > 0, features.points[:, i, 1], np.nan)
                b.plot(t, y, style, color=colour, label=point)
    for name, g in alignment.keytimes.groups.items():
        colour = next((c for s, c in colours.items() if s in name), "tab:green")
        for tv, e in zip(g.times, g.events):
            ls = "-" if e == "strike" else "--" if e == "off" else ":"
            for ax in (a, b):
                ax.axvline(tv, color=colour, ls=ls, lw=1)
            b.text(tv, 1.0, f" {e}", transform=b.get_xaxis_transform(), color=colour, fontsize=7, va="top",
                   rotation=90)
    b.set_xlabel("video time (s)")
    b.set_ylabel("image height (normalised)")
    b.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = Path(out)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    fig.savefig(partial, dpi=100, format=path.suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    os.replace(partial, path)
