"""2D joint features of a video: the features JSON file (docs/cli.md), normalisation, and synthetic features.

A features file::

    {"fps": 30, "image_size": [1920, 1080], "joints": ["Hips", "LeftUpLeg", ...],
     "frames": [[[x, y, confidence] or null per joint] per frame]}

holds pixel positions (x right, y down, origin at the top-left corner). On load they become
the paper's normalised coordinates (docs/conventions.md): ``u = (x - W/2) / s``, ``v = (H/2 - y) / s``,
``s = max(W, H) / 2``. ``null`` (or confidence 0) marks a missing feature. The joint names
are mapped to skeleton points (joints or End Sites) by a joint map; by default a name maps
to the skeleton point of the same name.

:func:`synthesize_features` makes such features from a motion-capture clip seen by a
camera that tracks the root: the inputs with known truth for the demo, tests and
evaluation.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Union

import numpy as np

from . import _core
from ._io import (
    MAX_CONFIDENCE,
    MAX_FEATURE_POINTS,
    MAX_FPS,
    MAX_OUTSIDE_SIZES,
    MIN_FPS,
    atomic_write_text,
    is_json_number,
    name_problem,
    package_data,
    parse_json,
    read_json,
    safe_text,
)
from .errors import FileFormatError, InvalidArgumentError
from .keypoints import VIRTUAL_POINTS, detector_style_points, virtual_point, virtual_point_positions

__all__ = ["CMU_FEATURE_POINTS", "DetectorNoise", "Features", "TrackingCamera", "load_features",
           "load_joint_map", "save_features", "synthesize_features"]

PathLike = Union[str, "os.PathLike[str]"]

#: The 17 CMU skeleton points a 2D detector or an annotator typically marks.
CMU_FEATURE_POINTS: tuple[str, ...] = (
    "Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
    "RightToeBase", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
    "RightHand")


@dataclass(frozen=True)
class Features:
    """2D features of a video in normalised image coordinates.

    points: (F, P, 2) normalised coordinates, NaN where missing.
    confidences: (F, P) weights >= 0, 0 where missing.
    names: the P names as in the file; ``point_names`` the skeleton points they map to.
    """

    fps: float
    image_size: tuple[int, int]
    names: tuple[str, ...]
    point_names: tuple[str, ...]
    points: np.ndarray
    confidences: np.ndarray
    source: str | None = None
    notes: tuple = ()  # what an importer chose (e.g. which person), for the user

    @property
    def num_frames(self) -> int:
        return int(self.points.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last frame, s (frame k is at k / fps)."""
        return (self.num_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def window(self, start: float = 0.0, end: float | None = None) -> Features:
        """The frames from ``start`` to ``end`` seconds (inclusive, to the nearest frame; ``end``
        None: the last), as features of their own whose first frame is at 0 s."""
        if not (math.isfinite(start) and start >= 0.0):
            raise InvalidArgumentError(f"features window: start {start} s must be a time >= 0 s")
        i0 = int(round(start * self.fps))
        if i0 > self.num_frames - 1:
            raise InvalidArgumentError(
                f"features window: start {start} s is after the video's last frame ({self.duration:.3f} s, "
                f"{self.num_frames} frames at {self.fps:g} fps)")
        last = self.duration if end is None else end
        if not math.isfinite(last) or last < start:
            raise InvalidArgumentError(f"features window: end {end} s must not come before start {start} s")
        i1 = min(self.num_frames - 1, int(round(last * self.fps)))
        if i1 - i0 < 1:
            raise InvalidArgumentError(f"features window {start}-{last} s: fewer than 2 frames at "
                                       f"{self.fps:g} fps")
        note = f"frames {i0}-{i1} of the original ({i0 / self.fps:.3f}-{i1 / self.fps:.3f} s)"
        return replace(self, points=self.points[i0:i1 + 1].copy(),
                       confidences=self.confidences[i0:i1 + 1].copy(), notes=tuple(self.notes) + (note,))

    @property
    def scale(self) -> float:
        """Pixels per normalised unit, max(W, H) / 2."""
        return max(self.image_size) / 2.0

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """Normalised (..., 2) -> pixels (x right, y down)."""
        w, h = self.image_size
        p = np.asarray(points, dtype=float)
        return np.stack([w / 2.0 + self.scale * p[..., 0], h / 2.0 - self.scale * p[..., 1]], axis=-1)

    def to_dict(self) -> dict:
        px = self.to_pixels(self.points)
        frames = []
        for f in range(self.num_frames):
            row = []
            for i in range(len(self.names)):
                if self.confidences[f, i] > 0.0 and np.all(np.isfinite(self.points[f, i])):
                    row.append([round(float(px[f, i, 0]), 3), round(float(px[f, i, 1]), 3),
                                round(float(self.confidences[f, i]), 4)])
                else:
                    row.append(None)
            frames.append(row)
        return {"fps": self.fps, "image_size": list(self.image_size), "joints": list(self.names),
                "frames": frames}


def _is_number(v: object) -> bool:
    """A JSON number (int or float, not a bool); JSON's own types first, the fast way."""
    t = type(v)
    return t is float or t is int or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _parse(data: object, where: str, skeleton: _core.Skeleton | None,
           joint_map: Mapping[str, str] | None, profile=None) -> Features:
    def fail(message: str) -> FileFormatError:
        return FileFormatError(f"{where}: {message}", path=where)

    # A detector's own output given where the features go: say how to import it.
    detector = ""
    if isinstance(data, list):
        detector = ("a list, as a detector's output is (MediaPipe's, COCO's): `motionrecon import "
                    "--format mediapipe|coco FILE --fps F --image-size WxH --out features.json` makes the "
                    "features file")
    elif isinstance(data, dict) and "people" in data and "frames" not in data:
        detector = ("one frame of OpenPose's output: `motionrecon import --format openpose FOLDER --fps F "
                    "--image-size WxH --out features.json` makes the features file from the folder of them")
    if detector:
        raise fail(f'expected an object {{"fps", "image_size", "joints", "frames"}}, got {detector}')
    if not isinstance(data, dict):
        raise fail('expected an object {"fps", "image_size", "joints", "frames"}')
    missing = {"fps", "image_size", "joints", "frames"} - set(data)
    if missing:
        example = {"fps": '"fps": 30', "image_size": '"image_size": [1920, 1080]',
                   "joints": '"joints": ["Hips", "LeftUpLeg", ...]',
                   "frames": '"frames": [[[x, y] or null per joint], ...] (pixels)'}
        raise fail(f"lacks {sorted(missing)}; a features file has, e.g., "
                   + ", ".join(example[k] for k in sorted(missing)))
    fps = data["fps"]
    if not is_json_number(fps) or not MIN_FPS <= float(fps) <= MAX_FPS:
        raise fail(f"fps must be a number of frames per second in [{MIN_FPS:g}, {MAX_FPS:g}], got "
                   f"{str(fps)[:40]}")
    size = data["image_size"]
    if (not isinstance(size, list) or len(size) != 2 or
            not all(isinstance(v, int) and not isinstance(v, bool) and 0 < v <= 1_000_000 for v in size)):
        raise fail(f"image_size must be [width, height] in whole pixels, 1 to 1000000, got {str(size)[:40]}")
    names = data["joints"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise fail("joints must be a non-empty list of joint names")
    if len(names) > MAX_FEATURE_POINTS:
        raise fail(f"{len(names)} joints; at most {MAX_FEATURE_POINTS} (a detector has a few dozen "
                   "keypoints)")
    for k, n in enumerate(names):
        problem = name_problem(n)
        if problem:
            raise fail(f"joints[{k}] ({safe_text(n)!r}): {problem}")
    counts = Counter(names)
    if len(counts) != len(names):
        dup = sorted(n for n, c in counts.items() if c > 1)
        raise fail(f"joints lists {dup[:10]} more than once")
    frames = data["frames"]
    if not isinstance(frames, list) or len(frames) < 2:
        raise fail("frames must be a list of at least 2 frames (one list of joints per frame)")
    p = len(names)
    pts = np.full((len(frames), p, 2), np.nan)
    conf = np.zeros((len(frames), p))
    half_w, half_h, far = size[0] / 2, size[1] / 2, MAX_OUTSIDE_SIZES * max(size)
    where_f, where_i, xs, ys, cs = [], [], [], [], []
    for f, row in enumerate(frames):
        if not isinstance(row, list) or len(row) != p:
            raise fail(f"frames[{f}] must list {p} entries (one per joint, null when missing)")
        for i, e in enumerate(row):
            if e is None:
                continue
            n = len(e) if isinstance(e, list) else 0
            if n not in (2, 3) or not all(_is_number(v) for v in e):
                raise fail(f"frames[{f}][{i}] ({names[i]}) must be [x, y, confidence], [x, y] or null")
            try:
                x, y, c = float(e[0]), float(e[1]), float(e[2]) if n == 3 else 1.0
            except OverflowError:  # an integer too large for a float
                x = y = c = math.inf
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(c)):
                raise fail(f"frames[{f}][{i}] ({names[i]}) has a non-finite value; use null for a missing "
                           "feature")
            if not 0.0 <= c <= MAX_CONFIDENCE:
                raise fail(f"frames[{f}][{i}] ({names[i]}) has confidence {c:g}; confidences are in [0, "
                           f"{MAX_CONFIDENCE:g}] (weights, usually 0 to 1)")
            if max(abs(x - half_w), abs(y - half_h)) > far:
                raise fail(f"frames[{f}][{i}] ({names[i]}) lies at ({x:g}, {y:g}) px, "
                           f"more than {MAX_OUTSIDE_SIZES:g} image sizes outside the {size[0]}x{size[1]} "
                           "image; check the file")
            if c == 0.0:
                continue
            where_f.append(f)
            where_i.append(i)
            xs.append(x)
            ys.append(y)
            cs.append(c)
    # (One assignment for every feature: numpy's per-item stores were half of this loop.)
    pts[where_f, where_i, 0] = xs
    pts[where_f, where_i, 1] = ys
    conf[where_f, where_i] = cs
    w, h = size
    s = max(w, h) / 2.0
    norm = np.stack([(pts[..., 0] - w / 2.0) / s, (h / 2.0 - pts[..., 1]) / s], axis=-1)
    mapping = dict(joint_map or {})
    point_names = tuple(mapping.get(n, n) for n in names)
    first: dict[str, int] = {}
    for k, target in enumerate(point_names):
        j = first.setdefault(target, k)
        if j != k:
            raise fail(f"joints {names[j]!r} and {names[k]!r} both map to the point {target!r}; a point "
                       "takes one feature")
    if skeleton is not None:
        skeleton_points = set(skeleton.point_names)
        for k, (n, target) in enumerate(zip(names, point_names)):
            if target in VIRTUAL_POINTS and target not in skeleton_points:
                # Defined on the skeleton and added for the solve (keypoints.with_virtual_points).
                parent, recipe = virtual_point(skeleton, target, profile)
                missing = [p for p in (parent, recipe[1], recipe[2]) if p not in skeleton_points]
                if missing:
                    raise InvalidArgumentError(
                        f"{where}: joint {n!r} is the virtual point {target!r}, defined on {missing} which "
                        "this skeleton lacks; map it to one of the skeleton's points with a joint map")
                continue
            if target not in skeleton_points:
                import difflib

                close = difflib.get_close_matches(target, skeleton.point_names, n=1, cutoff=0.8)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise InvalidArgumentError(
                    f"{where}: joints[{k}] {n!r} maps to {target!r}, which is not a joint or End Site of "
                    f"the skeleton; {hint}give a joint map: --joint-map cmu for generic names such as "
                    "left_knee, or your own JSON {feature name: skeleton point}")
    if not np.any(conf > 0.0):
        raise fail("no frame has any feature")
    return Features(float(fps), (int(w), int(h)), tuple(names), point_names, norm, conf, where)


def load_joint_map(name_or_path: str | os.PathLike) -> dict[str, str]:
    """A joint map {feature name: skeleton point}: ``"cmu"`` (shipped, generic names such as
    ``left_knee`` -> CMU points; data/joint_maps/cmu.json) or a JSON file holding such an
    object, bare or under ``"map"``."""
    if os.fspath(name_or_path) == "cmu":
        text = (package_data() / "joint_maps" / "cmu.json").read_text()
        where = "the shipped CMU joint map"
    else:
        where = os.fspath(name_or_path)
        try:
            with open(where, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise FileFormatError(f"{where}: cannot read the joint map ({e.strerror})", path=where) from None
        except UnicodeDecodeError:
            raise FileFormatError(f"{where}: not UTF-8 text; a joint map is JSON", path=where) from None
    data = parse_json(text, where, "joint map")
    if isinstance(data, dict) and isinstance(data.get("map"), dict):
        data = data["map"]
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                             for k, v in data.items()):
        raise FileFormatError(f"{where}: a joint map is a JSON object {{feature name: skeleton point}}",
                              path=where)
    return dict(data)


def load_features(path: PathLike, skeleton: _core.Skeleton | None = None,
                  joint_map: Mapping[str, str] | None = None, profile=None) -> Features:
    """Read a features JSON file (pixels) into normalised coordinates.

    Args:
        path: the file.
        skeleton: when given, every joint name (after ``joint_map``) must be one of its points
            (or a virtual point, keypoints.VIRTUAL_POINTS, defined on them).
        joint_map: feature name -> skeleton point name, for names that differ.
        profile: the skeleton's profile (motionrecon.profiles), for its names of the points the
            virtual points are defined on (default: the shipped one the skeleton fits).
    """
    p = os.fspath(path)
    return _parse(read_json(p, "features file"), p, skeleton, joint_map, profile)


def save_features(features: Features, path: PathLike) -> None:
    """Write features as JSON (pixels, 3 decimals), replacing ``path`` atomically."""
    atomic_write_text(os.fspath(path), json.dumps(features.to_dict(), separators=(",", ":")) + "\n")


@dataclass(frozen=True)
class TrackingCamera:
    """A camera that keeps the root at the image centre (the paper's assumption, section 5.1).

    azimuth: degrees around the vertical, where the camera stands as seen from the root:
        0 = on the world's +Z side, 90 = on the +X side.
    elevation: degrees above the horizontal (the camera looks down at the root).
    distance: metres from the root.
    focal_length: normalised units (the longer image side spans 2); ``math.inf`` = weak
        perspective. 2.0 is a ~53 degree field of view across the long side.
    pan: degrees per second the azimuth turns (a camera that circles the actor).
    """

    azimuth: float = 90.0
    elevation: float = 10.0
    distance: float = 6.0
    focal_length: float = 2.0
    pan: float = 0.0

    def rotation(self, t: float) -> np.ndarray:
        """3x3 world -> camera rotation at time t (camera x right, y up, looking along -z)."""
        az = math.radians(self.azimuth + self.pan * t)
        el = math.radians(self.elevation)
        back = np.array([math.sin(az) * math.cos(el), math.sin(el),
                         math.cos(az) * math.cos(el)])  # root -> camera
        right = np.cross([0.0, 1.0, 0.0], back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        return np.stack([right, up, back])

    def project(self, points: np.ndarray, root: np.ndarray, t: float) -> np.ndarray:
        """Normalised image positions of world points (N, 3) with the root at the centre."""
        # The core's camera model (camera.h): rotation vector r, gamma = distance / focal
        # length, the root at the image centre.
        r = _core.quat_log(_core.quat_from_matrix(self.rotation(t)))
        try:
            return _core.project(np.asarray(points, dtype=float) - root, r, self.distance / self.focal_length,
                                 np.zeros(2), self.focal_length)
        except InvalidArgumentError:
            raise InvalidArgumentError("the camera is too close: a point is behind it; increase "
                                       "distance") from None


@dataclass(frozen=True)
class DetectorNoise:
    """Errors like a real 2D detector's, on top of (or instead of) white pixel noise.

    sigma_px: pixels per coordinate of a temporally correlated error (AR(1): e_k = rho e_(k-1)
        + sqrt(1 - rho^2) n_k, stationary with standard deviation sigma_px).
    rho: its correlation from one video frame to the next.
    offset_px: standard deviation of a constant per-point offset (a detector's keypoint is not
        at the mocap joint's centre, and the same for every frame).
    swap_fraction: the fraction of frames whose left and right leg points trade places (a
        detector's left/right confusion; in runs of 1-3 frames).
    outlier_fraction: the fraction of frames where one point jumps far (outlier_px, 150-300 px
        by default: to another person or a background clutter).
    """

    sigma_px: float = 7.0
    rho: float = 0.7
    offset_px: float = 4.0
    swap_fraction: float = 0.03
    outlier_fraction: float = 0.02
    outlier_px: tuple[float, float] = (150.0, 300.0)

    def __post_init__(self) -> None:
        def bad(name: str, what: str) -> InvalidArgumentError:
            return InvalidArgumentError(f"DetectorNoise.{name}: {what}, got {getattr(self, name)!r}")

        for name in ("sigma_px", "offset_px"):
            if not (getattr(self, name) >= 0.0 and math.isfinite(getattr(self, name))):
                raise bad(name, "must be a finite number of pixels >= 0")
        if not (-1.0 < self.rho < 1.0):
            raise bad("rho", "must be a correlation in (-1, 1)")
        for name in ("swap_fraction", "outlier_fraction"):
            if not (0.0 <= getattr(self, name) <= 1.0):
                raise bad(name, "must be a fraction in [0, 1]")
        lo, hi = self.outlier_px
        if not (0.0 <= lo <= hi and math.isfinite(hi)):
            raise bad("outlier_px", "must be (low, high) pixels with 0 <= low <= high")


#: Points whose left and right features a leg swap exchanges.
_LEG_PAIRS = (("LeftUpLeg", "RightUpLeg"), ("LeftLeg", "RightLeg"), ("LeftFoot", "RightFoot"),
              ("LeftToeBase", "RightToeBase"), ("LeftToeBase_End", "RightToeBase_End"))


def _detector_errors(n: int, points: Sequence[str], detector: DetectorNoise, scale: float,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """(n, P, 2) additive errors (normalised units), the swapped frames' mask and outlier frames."""
    p = len(points)
    e = np.empty((n, p, 2))
    e[0] = rng.normal(size=(p, 2))
    for k in range(1, n):
        e[k] = detector.rho * e[k - 1] + math.sqrt(1.0 - detector.rho ** 2) * rng.normal(size=(p, 2))
    e *= detector.sigma_px / scale
    e += rng.normal(scale=detector.offset_px / scale, size=(1, p, 2))
    swapped = np.zeros(n, dtype=bool)
    target = int(round(detector.swap_fraction * n))
    while swapped.sum() < target:
        start = int(rng.integers(0, n))
        swapped[start:start + int(rng.integers(1, 4))] = True
    outliers = sorted(rng.choice(n, size=int(round(detector.outlier_fraction * n)), replace=False).tolist())
    return e, swapped, outliers


def synthesize_features(motion: _core.Motion, camera: TrackingCamera = TrackingCamera(), fps: float = 30.0,
                        noise_px: float = 0.0, occlusion: float = 0.0, seed: int = 0,
                        image_size: tuple[int, int] = (1920, 1080),
                        points: Sequence[str] = CMU_FEATURE_POINTS, start: float = 0.0,
                        end: float | None = None, style: str = "cmu",
                        detector: DetectorNoise | None = None) -> Features:
    """Project a motion-capture clip into a synthetic video's features.

    The video's frame k is the motion at ``start + k / fps`` (seconds), up to ``end``
    (default: the clip's end); the features are ``points`` seen by ``camera``, with
    Gaussian noise of ``noise_px`` pixels per coordinate and each feature dropped with
    probability ``occlusion`` (independently per frame and point, the root too: the solver
    then estimates its image; a frame left with fewer than two points besides the root keeps
    all of them). Deterministic for a ``seed``. The clip's own keytimes in the same window
    are ``Keytimes.window(start, end)`` of its side-car. ``style`` "coco", "body25" or
    "mediapipe" gives the points such a detector's importer fills instead of ``points``
    (keypoints.DETECTOR_STYLES). ``detector`` adds a real detector's kinds of error
    (:class:`DetectorNoise`: correlated noise, per-point offsets, left/right leg swaps,
    outliers); its swapped and outlier frames are listed in the result's ``notes``.
    """
    end = motion.duration if end is None else end
    if not (fps > 0 and math.isfinite(fps)):
        raise InvalidArgumentError(f"fps must be > 0, got {fps}")
    if not start < end:
        raise InvalidArgumentError(f"the video window [{start}, {end}] s: its start must come before its end")
    if not (0.0 <= start and end <= motion.duration + 1e-9):
        raise InvalidArgumentError(
            f"the video window [{start}, {end}] s must lie inside the clip [0, {motion.duration:.6g}] s")
    if not (0.0 <= occlusion < 1.0):
        raise InvalidArgumentError(f"occlusion must be in [0, 1), got {occlusion}")
    if not (noise_px >= 0.0):
        raise InvalidArgumentError(f"noise_px must be >= 0, got {noise_px}")
    if len(image_size) != 2 or not all(int(v) == v and v > 0 for v in image_size):
        raise InvalidArgumentError("image_size must be (width, height) in whole pixels > 0, got "
                                   f"{image_size}")
    n = int(math.floor((end - start) * fps + 1e-9)) + 1
    if n < 2:
        raise InvalidArgumentError("the video window holds fewer than 2 frames")
    times = start + np.arange(n) / fps
    roots, rotations = motion.sample(np.minimum(times, motion.duration))
    s = motion.skeleton
    kin = _core.Kinematics(s)
    if style != "cmu":
        # The points a 2D detector's importer fills (keypoints.DETECTOR_STYLES); ``points``
        # is ignored.
        points = detector_style_points(style)
    points = tuple(points)
    idx = [s.point_index(p) if p not in VIRTUAL_POINTS or p in s.point_names else -1 for p in points]
    root_slot = points.index(s.joint_names[0]) if s.joint_names[0] in points else -1
    rng = np.random.default_rng(seed)
    scale = max(image_size) / 2.0
    uv = np.empty((n, len(points), 2))
    every = kin.forward(roots, rotations)  # (n, P, 3), one batched call
    world = np.stack([every[:, i] if i >= 0 else virtual_point_positions(s, every, p)
                      for i, p in zip(idx, points)],
                     axis=1)
    for k in range(n):
        uv[k] = camera.project(world[k], roots[k], times[k] - start)
    uv += rng.normal(scale=noise_px / scale, size=uv.shape)
    notes: tuple = ()
    if detector is not None:
        err, swapped, outliers = _detector_errors(n, points, detector, scale,
                                                  np.random.default_rng(seed + 7919))
        uv += err
        pairs = [(points.index(a), points.index(b)) for a, b in _LEG_PAIRS if a in points and b in points]
        for k in np.nonzero(swapped)[0]:
            for a, b in pairs:
                uv[k, [a, b]] = uv[k, [b, a]]
        out_rng = np.random.default_rng(seed + 104729)
        for k in outliers:
            i = int(out_rng.integers(0, len(points)))
            angle = out_rng.uniform(0.0, 2.0 * math.pi)
            dist = out_rng.uniform(*detector.outlier_px) / scale
            uv[k, i] += dist * np.array([math.cos(angle), math.sin(angle)])
        notes = (f"left/right leg swaps at frames {np.nonzero(swapped)[0].tolist()}",
                 f"outliers at frames {outliers}")
    drop = rng.random((n, len(points))) < occlusion
    for k in range(n):
        keep = [i for i in range(len(points)) if not drop[k, i] and i != root_slot]
        if len(keep) < 2:
            drop[k] = False
    conf = np.where(drop, 0.0, 1.0)
    uv[drop] = np.nan
    # Round-trip through pixels at the file's precision (3 decimals) so that saved and
    # in-memory features are the same.
    w, h = image_size
    px = np.round(np.stack([w / 2.0 + scale * uv[..., 0], h / 2.0 - scale * uv[..., 1]], axis=-1), 3)
    uv = np.stack([(px[..., 0] - w / 2.0) / scale, (h / 2.0 - px[..., 1]) / scale], axis=-1)
    return Features(float(fps), (int(w), int(h)), tuple(points), tuple(points), uv, conf, None, notes)
