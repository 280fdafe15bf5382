"""Importers for 2D pose detectors' outputs: OpenPose BODY_25, COCO-17 and MediaPipe Pose.

Each reads the detector's own files and returns :class:`~motionrecon.features.Features`
whose points are named by the CMU skeleton (docs/detectors.md lists every mapping): the limb
joints, the toe tips, and the virtual points MidHip, MidShoulder and MidEars (mid-points of
two detector keypoints, with the smaller confidence), which reconstruct() adds to the
skeleton for the solve. Zero-confidence points are missing. When a frame holds several people,
``person`` picks a track / person id; without one, the person with the highest mean
confidence is taken in every frame and ``Features.notes`` says so.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Sequence

import numpy as np

from ._io import MAX_CONFIDENCE, MAX_FPS, MAX_OUTSIDE_SIZES, MIN_FPS, is_json_number, read_json
from .errors import FileFormatError, InvalidArgumentError
from .features import Features

# The keypoint layouts and virtual points live in keypoints.py; they are re-exported here,
# where the importers that use them are.
from .keypoints import (
    BODY_25,
    COCO_17,
    COCO_TO_CMU,
    DETECTOR_STYLES,
    MEDIAPIPE_33,
    MEDIAPIPE_TO_CMU,
    OPENPOSE_TO_CMU,
    VIRTUAL_POINTS,
    detector_style_points,
    virtual_point_positions,
    with_virtual_points,
)

__all__ = ["BODY_25", "COCO_17", "DETECTOR_STYLES", "MEDIAPIPE_33", "VIRTUAL_POINTS", "detector_style_points",
           "load_coco", "load_detector_map", "load_mediapipe", "load_openpose", "mediapipe_features",
           "virtual_point_positions", "with_virtual_points"]


def load_detector_map(path: str | os.PathLike) -> dict:
    """A detector map from a small JSON file: ``{"skeleton or virtual point": "detector keypoint"
    or ["keypoint a", "keypoint b"] (their mid-point), ...}``, bare or under ``"map"``."""
    where = os.fspath(path)
    data = read_json(where, "detector map")
    if isinstance(data, dict) and isinstance(data.get("map"), dict):
        data = data["map"]
    if not isinstance(data, dict) or not data:
        raise FileFormatError(f"{where}: a detector map is a JSON object {{point: keypoint or [a, b]}}",
                              path=where)
    out = {}
    for k, v in data.items():
        if isinstance(v, str):
            out[k] = v
        elif isinstance(v, list) and len(v) == 2 and all(isinstance(x, str) for x in v):
            out[k] = (v[0], v[1])
        else:
            raise FileFormatError(f"{where}: {k!r} must map to a keypoint name or a list of two", path=where)
    return out


def _checked(mapping: dict | None, names: Sequence[str], where: str) -> dict | None:
    """A user's map, with every keypoint it names checked against the format's keypoints."""
    if mapping is None:
        return None
    for point, source in mapping.items():
        for key in source if isinstance(source, tuple) else (source,):
            if key not in names:
                raise InvalidArgumentError(f"{where}: the detector map sends {point!r} to {key!r}, which is "
                                           f"not a keypoint of this format ({', '.join(names)})")
    return dict(mapping)


def _map(points: np.ndarray, conf: np.ndarray, names: Sequence[str], mapping: dict) -> tuple:
    """Detector points (F, D, 2) and confidences (F, D) -> CMU points (F, P, 2), (F, P)."""
    index = {n: i for i, n in enumerate(names)}
    out_p = np.full((points.shape[0], len(mapping), 2), np.nan)
    out_c = np.zeros((points.shape[0], len(mapping)))
    for k, source in enumerate(mapping.values()):
        if isinstance(source, tuple):  # a mid-point: the mean, with the smaller confidence
            a, b = index[source[0]], index[source[1]]
            out_c[:, k] = np.minimum(conf[:, a], conf[:, b])
            out_p[:, k] = 0.5 * (points[:, a] + points[:, b])
        else:
            out_c[:, k] = conf[:, index[source]]
            out_p[:, k] = points[:, index[source]]
    out_p[out_c <= 0] = np.nan
    out_c[out_c <= 0] = 0.0
    return out_p, out_c


def _features(px: np.ndarray, conf: np.ndarray, names: Sequence[str], mapping: dict, fps: float,
              image_size: Sequence[int], source: str, notes: list[str]) -> Features:
    if not (MIN_FPS <= fps <= MAX_FPS):
        raise InvalidArgumentError(f"{source}: fps must be in [{MIN_FPS:g}, {MAX_FPS:g}] (the detector's "
                                   "files do not say; give --fps)")
    w, h = (int(v) for v in image_size)
    if not (0 < w <= 1_000_000 and 0 < h <= 1_000_000):
        raise InvalidArgumentError(f"{source}: image_size must be (width, height), 1 to 1000000 pixels")
    if px.shape[0] < 2:
        raise FileFormatError(f"{source}: fewer than 2 frames", path=source)
    problem = pixel_problem(px, conf, (w, h))
    if problem:
        f, i, what = problem
        raise FileFormatError(f"{source}: frame {f}, keypoint {i} ({names[i]}): {what}", path=source)
    p, c = _map(px, conf, names, mapping)
    if not np.any(c > 0):
        raise FileFormatError(f"{source}: no frame has any usable keypoint", path=source)
    seen = p[c > 0]
    if np.all(np.abs(seen) <= 1.0):
        raise FileFormatError(f"{source}: every keypoint lies within 1 pixel of the corner: they look "
                              "normalised (e.g. OpenPose's --keypoint_scale); write pixels", path=source)
    outside = np.mean((seen[:, 0] < -0.5 * w) | (seen[:, 0] > 1.5 * w)
                      | (seen[:, 1] < -0.5 * h) | (seen[:, 1] > 1.5 * h))
    if outside > 0.5:
        raise FileFormatError(f"{source}: {outside:.0%} of the keypoints lie far outside a {w}x{h} image; "
                              "check --image-size", path=source)
    s = max(w, h) / 2.0
    norm = np.stack([(p[..., 0] - w / 2.0) / s, (h / 2.0 - p[..., 1]) / s], axis=-1)
    cmu = tuple(mapping)
    return Features(float(fps), (w, h), cmu, cmu, norm, c, source, tuple(notes))


#: Most frames a detector's file may span (e.g. COCO's integer image ids): 5.5 h at 50 Hz.
MAX_DETECTOR_FRAMES = 1_000_000


def pixel_problem(px: np.ndarray, conf: np.ndarray, image_size: Sequence[int]) -> tuple[int, int, str] | None:
    """(frame, point, what) of the first present keypoint that is not finite, lies more than
    MAX_OUTSIDE_SIZES image sizes out, or has a confidence that is not finite or above
    MAX_CONFIDENCE; None when all are fine. ``px`` (F, P, 2) pixels, ``conf`` (F, P)."""
    w, h = image_size
    limit = MAX_OUTSIDE_SIZES * max(w, h)
    bad_conf = ~np.isfinite(conf) | (conf > MAX_CONFIDENCE) | (conf < 0)
    present = np.where(np.isfinite(conf), conf, 1.0) > 0
    with np.errstate(invalid="ignore"):
        bad_px = present & (~np.all(np.isfinite(px), axis=-1)
                            | np.any(np.abs(px - [w / 2, h / 2]) > limit, axis=-1))
    for bad, what in ((bad_conf, f"confidence not in [0, {MAX_CONFIDENCE:g}]"),
                      (bad_px, f"a position not finite or more than {MAX_OUTSIDE_SIZES:g} image sizes out")):
        if np.any(bad):
            f, i = (int(v) for v in np.argwhere(bad)[0])
            return f, i, what
    return None


def _pick(people: list[tuple[object, np.ndarray]], person: object, counts: dict) -> np.ndarray | None:
    """One person's (D, 3) array from the frame's people [(id, array)]."""
    if not people:
        return None
    if person is not None:
        for pid, arr in people:
            if pid is not None and str(pid) == str(person):
                return arr
        return None
    if len(people) > 1:
        counts["multi"] = counts.get("multi", 0) + 1
    return max(people, key=lambda p: float(np.mean(p[1][:, 2])))[1]


def _keypoints(values: object, count: int, where: str) -> np.ndarray:
    if not isinstance(values, list) or len(values) != 3 * count or not all(is_json_number(v) for v in values):
        raise FileFormatError(f"{where}: expected {3 * count} finite numbers (x, y, confidence for {count} "
                              "keypoints)",
                              path=where.split(":")[0])
    arr = np.asarray(values, dtype=float).reshape(count, 3)
    if not np.all(np.isfinite(arr)):
        raise FileFormatError(f"{where}: a keypoint is not finite", path=where.split(":")[0])
    return arr


def _finish(frames: list[np.ndarray | None], count: int, counts: dict, person: object, where: str,
            notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    arr = np.zeros((len(frames), count, 3))
    for f, a in enumerate(frames):
        if a is not None:
            arr[f] = a
    if counts.get("multi"):
        notes.append(f"{where}: {counts['multi']} frame(s) show several people; took the most confident in "
                     "each (choose one with person=/--person)")
    if person is not None and all(a is None for a in frames):
        raise InvalidArgumentError(f"{where}: no frame has person {person!r}")
    missing = sum(a is None for a in frames)
    if missing:
        notes.append(f"{where}: {missing} frame(s) without the person: their features are missing")
    return arr[..., :2], arr[..., 2]


def load_openpose(folder: str | os.PathLike, fps: float, image_size: Sequence[int], person: int | None = None,
                  mapping: dict | None = None) -> Features:
    """OpenPose's per-frame JSON files (``*_keypoints.json`` in ``folder``, in name order), BODY_25.

    ``person`` is a ``person_id`` (OpenPose's tracking id) to follow.
    """
    where = os.fspath(folder)
    files = sorted(glob.glob(os.path.join(where, "*_keypoints.json")))
    if not files:
        raise FileFormatError(f"{where}: no *_keypoints.json files (OpenPose's --write_json output)",
                              path=where)
    frames, notes, counts = [], [], {}
    for path in files:
        data = read_json(path, "detector output")
        if not isinstance(data, dict) or not isinstance(data.get("people"), list):
            raise FileFormatError(f"{path}: expected an OpenPose object with a 'people' list", path=path)
        people = []
        for k, p in enumerate(data["people"]):
            if not isinstance(p, dict) or "pose_keypoints_2d" not in p:
                raise FileFormatError(f"{path}: people[{k}] has no pose_keypoints_2d", path=path)
            pid = p.get("person_id", [-1])
            pid = pid[0] if isinstance(pid, list) and pid else pid
            people.append((pid, _keypoints(p["pose_keypoints_2d"], 25,
                                           f"{path}: people[{k}].pose_keypoints_2d")))
        frames.append(_pick(people, person, counts))
    px, conf = _finish(frames, 25, counts, person, where, notes)
    return _features(px, conf, BODY_25, _checked(mapping, BODY_25, where) or OPENPOSE_TO_CMU, fps, image_size,
                     where, notes)


def load_coco(path: str | os.PathLike, fps: float, image_size: Sequence[int], person: int | None = None,
              mapping: dict | None = None) -> Features:
    """COCO keypoint results (a JSON list of ``{"image_id", "keypoints": [x, y, v] * 17, "score",
    optional "track_id"}``, as MMPose, rtmlib and Detectron2 write them); frames are the sorted
    image ids. ``person`` is a ``track_id`` to follow. The visibility / score of each keypoint
    is its confidence."""
    where = os.fspath(path)
    data = read_json(where, "detector output")
    if isinstance(data, dict) and isinstance(data.get("annotations"), list):
        data = data["annotations"]
    if not isinstance(data, list) or not data:
        raise FileFormatError(f"{where}: expected a non-empty list of COCO keypoint results", path=where)
    by_image: dict[int, list] = {}
    for k, r in enumerate(data):
        if not isinstance(r, dict) or "image_id" not in r or "keypoints" not in r:
            raise FileFormatError(f"{where}: entry {k} needs image_id and keypoints", path=where)
        image = r["image_id"]
        if isinstance(image, bool) or not isinstance(image, (int, str)):
            raise FileFormatError(f"{where}: entry {k}.image_id must be an integer (the frame) or a string",
                                  path=where)
        arr = _keypoints(r["keypoints"], 17, f"{where}: entry {k}.keypoints")
        by_image.setdefault(image, []).append((r.get("track_id"), arr))
    notes: list[str] = []
    if all(isinstance(i, int) for i in by_image):
        # Integer ids are frame numbers: an image without any detection is a frame without features.
        span = max(by_image) - min(by_image) + 1
        if span > MAX_DETECTOR_FRAMES:
            raise FileFormatError(f"{where}: the image ids run from {min(by_image)} to {max(by_image)}, "
                                  f"{span} frames; at most {MAX_DETECTOR_FRAMES} (number the frames of the "
                                  "video from 0)", path=where)
        ids = list(range(min(by_image), max(by_image) + 1))
        gaps = len(ids) - len(by_image)
        if gaps:
            notes.append(f"{where}: {gaps} image id(s) between {ids[0]} and {ids[-1]} have no detection: "
                         "those frames have no features")
    elif all(isinstance(i, str) for i in by_image):
        # File names: in natural order (frame_2 before frame_10); a missing image cannot be seen.
        ids = sorted(by_image, key=lambda t: [(0, int(c), "") if c.isascii() and c.isdigit() else (1, 0, c)
                                              for c in re.split(r"([0-9]+)", t) if c])
        notes.append(f"{where}: image ids are names; frames follow their natural order, and images without "
                     "detections are not in the file (use integer frame ids to keep the timing)")
    else:
        raise FileFormatError(f"{where}: image ids must all be integers or all be strings", path=where)
    counts: dict = {}
    frames = [_pick(by_image.get(i, []), person, counts) for i in ids]
    px, conf = _finish(frames, 17, counts, person, where, notes)
    return _features(px, conf, COCO_17, _checked(mapping, COCO_17, where) or COCO_TO_CMU, fps, image_size,
                     where, notes)


def load_mediapipe(path: str | os.PathLike, fps: float, image_size: Sequence[int],
                   mapping: dict | None = None) -> Features:
    """MediaPipe Pose landmarks: a JSON list (or ``{"frames": [...]}``) with one entry per frame,
    each null (no person) or a list of 33 ``{"x", "y", "z", "visibility"}`` with x and y
    normalised to the image's width and height (MediaPipe's NormalizedLandmark). The
    visibility is the confidence."""
    where = os.fspath(path)
    data = read_json(where, "detector output")
    if isinstance(data, dict):
        data = data.get("frames")
    if not isinstance(data, list):
        raise FileFormatError(f"{where}: expected a list of frames of 33 landmarks", path=where)
    w, h = (float(v) for v in image_size)
    frames: list[np.ndarray | None] = []
    for f, lm in enumerate(data):
        if lm is None:
            frames.append(None)
            continue
        if not isinstance(lm, list) or len(lm) != 33:
            raise FileFormatError(f"{where}: frame {f} must hold 33 landmarks or null", path=where)
        arr = np.zeros((33, 3))
        for i, p in enumerate(lm):
            values = (p.get("x"), p.get("y"), p.get("visibility", 1.0)) if isinstance(p, dict) else ()
            if len(values) != 3 or not all(is_json_number(v) for v in values):
                raise FileFormatError(f"{where}: frame {f} landmark {i} ({MEDIAPIPE_33[i]}) needs finite "
                                      "numbers x, y (and visibility)", path=where)
            x, y, v = (float(v) for v in values)
            arr[i] = x * w, y * h, v  # (pixel_problem checks them after the scaling)
        frames.append(arr)
    xy = np.array([a[:, :2] / (w, h) for a in frames if a is not None])
    if xy.size and np.median(np.abs(xy)) > 2.0:
        raise FileFormatError(f"{where}: landmarks look like pixels (median {np.median(np.abs(xy)):.0f}); "
                              "MediaPipe's x and y are normalised to the image's width and height "
                              "(0..1)", path=where)
    return mediapipe_features(frames, fps, image_size, where, mapping)


def mediapipe_features(frames: Sequence[np.ndarray | None], fps: float, image_size: Sequence[int],
                       source: str, mapping: dict | None = None, notes: Sequence[str] = ()) -> Features:
    """Features from MediaPipe Pose's 33 landmarks per frame: each frame None (no person) or a
    (33, 3) array of pixel x, y (from the top-left corner) and the visibility (the confidence)."""
    notes = list(notes)
    px, conf = _finish(list(frames), 33, {}, None, source, notes)
    return _features(px, conf, MEDIAPIPE_33, _checked(mapping, MEDIAPIPE_33, source) or MEDIAPIPE_TO_CMU, fps,
                     image_size, source, notes)
