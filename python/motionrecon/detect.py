"""A video's 2D features from a real detector: MediaPipe Pose, the optional extra
``pip install "motionrecon[detect]"``.

The extra pins mediapipe 0.10.14: it is the last release whose wheel carries its pose model
(``pose_landmark_full.tflite``, MediaPipe's ``model_complexity=1``); later releases, and the
lite and heavy models of this one, download their model at run time, which fails on a machine
without internet. It needs numpy < 2. The legacy ``mediapipe.solutions.pose`` API runs on the
CPU (30-40 frames/s at 640x480 on 2 cores here).

MediaPipe Pose follows one person: the one its detector finds first, then tracked from frame
to frame by its own landmarks. To choose another, give a box around them in the first frame
(``person``): every frame is then shown to MediaPipe with everything outside a box that
follows the person (their landmarks' bounds, grown by half their size) painted over, so that
nobody else can take the track. Frames where MediaPipe finds nobody have no features (their
confidences are 0); the notes say how many.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from .detectors import mediapipe_features
from .errors import InvalidArgumentError, MotionreconError
from .features import Features

__all__ = ["MEDIAPIPE_VERSION", "detect_video"]

#: The mediapipe release the extra installs (the last one that ships its pose model).
MEDIAPIPE_VERSION = "0.10.14"

#: The person box grows by this fraction of the landmarks' extent on every side.
BOX_MARGIN = 0.5
#: A frame where the person is lost grows the box by this fraction of the image on every side.
BOX_GROWTH = 0.05
#: The box is at least this fraction of the image's width and height.
BOX_MIN = 0.2
#: Landmarks at least this visible bound the person box.
BOX_VISIBILITY = 0.5

INSTALL_HINT = ('pip install "motionrecon[detect]", or from a checkout of motionrecon .venv/bin/pip '
                'install -r requirements-detect.txt (MediaPipe Pose ' + MEDIAPIPE_VERSION +
                ', Python 3.9-3.12; it needs numpy < 2)')


def _pose_module():
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # protobuf's and jax's import-time notices
            import mediapipe  # the optional extra
            pose = mediapipe.solutions.pose
    except (ImportError, AttributeError) as e:  # AttributeError: mediapipe 0.10.14 under numpy 2
        raise MotionreconError(f"detect needs MediaPipe Pose, an optional extra: {INSTALL_HINT} "
                               f"({type(e).__name__}: "
                               f"{str(e).splitlines()[0] if str(e) else 'no message'})") from None
    return pose


def _check_time(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value >= 0.0):
        raise InvalidArgumentError(f"--{name} {value}: must be a time >= 0 s into the video")


def _check_box(person: Sequence[float] | None, size: tuple[int, int], where: str) -> np.ndarray | None:
    if person is None:
        return None
    box = np.asarray(person, dtype=float)
    if box.shape != (4,) or not np.all(np.isfinite(box)):
        raise InvalidArgumentError(f"--person {person}: expected four numbers X0,Y0,X1,Y1 (pixels of the "
                                   "first frame)")
    x0, y0, x1, y1 = box
    w, h = size
    if not (x0 < x1 and y0 < y1):
        raise InvalidArgumentError(f"--person {x0:g},{y0:g},{x1:g},{y1:g}: expected X0 < X1 and Y0 < Y1 (the "
                                   "box's top-left and bottom-right corners, pixels)")
    if x1 <= 0 or y1 <= 0 or x0 >= w or y0 >= h:
        raise InvalidArgumentError(f"--person {x0:g},{y0:g},{x1:g},{y1:g}: the box lies outside {where}'s "
                                   f"{w}x{h} image")
    return np.clip(box, 0.0, [w, h, w, h])


def _follow(box: np.ndarray, landmarks: np.ndarray | None, size: tuple[int, int]) -> np.ndarray:
    """The next frame's person box: the visible landmarks' bounds grown by BOX_MARGIN, or,
    when the person was lost, the box grown by BOX_GROWTH of the image's size on every side
    (so that a box squeezed against an edge opens again). Never smaller than BOX_MIN of the
    image's size."""
    w, h = size
    seen = None if landmarks is None else landmarks[landmarks[:, 2] >= BOX_VISIBILITY, :2]
    if seen is not None and len(seen) >= 4:
        lo, hi = seen.min(axis=0), seen.max(axis=0)
        pad = BOX_MARGIN * (hi - lo)
        new = np.concatenate([lo - pad, hi + pad])
    else:
        pad = BOX_GROWTH * np.array([w, h], dtype=float)
        new = np.concatenate([box[:2] - pad, box[2:] + pad])
    centre, half = 0.5 * (new[:2] + new[2:]), 0.5 * (new[2:] - new[:2])
    dims = np.array([w, h], dtype=float)
    half = np.minimum(np.maximum(half, 0.5 * BOX_MIN * dims), 0.5 * dims)
    centre = np.clip(centre, half, dims - half)  # slid inside the image, not cut at its edge
    return np.concatenate([centre - half, centre + half])


def _masked(image: np.ndarray, box: np.ndarray) -> np.ndarray:
    """``image`` with everything outside ``box`` painted in the image's mean colour."""
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    out = np.empty_like(image)
    out[:] = image.reshape(-1, image.shape[2]).mean(axis=0).astype(image.dtype)
    out[y0:y1, x0:x1] = image[y0:y1, x0:x1]
    return out


#: MediaPipe's native start-up notices (TF Lite's CPU delegate, absl's log set-up, a model
#: feature it disables): written to file descriptor 2 whatever the logging settings, and
#: sometimes from its own threads after the first frame.
NATIVE_NOISE = (b"Created TensorFlow Lite XNNPACK delegate", b"All log messages before absl::InitializeLog",
                b"inference_feedback_manager.cc")


@contextlib.contextmanager
def _native_noise_filtered():
    """While inside: file descriptor 2 is a pipe whose lines, but NATIVE_NOISE's, a thread
    passes on to the real stderr; Python's own sys.stderr (the progress bar) writes to the
    real stderr directly."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no real stderr (an embedded interpreter)
        yield
        return
    read_end, write_end = os.pipe()
    os.dup2(write_end, 2)
    os.close(write_end)

    def forward() -> None:
        pending = b""
        while chunk := os.read(read_end, 65536):
            *lines, pending = (pending + chunk).split(b"\n")
            for line in lines:
                if not any(n in line for n in NATIVE_NOISE):
                    os.write(saved, line + b"\n")
        if pending and not any(n in pending for n in NATIVE_NOISE):
            os.write(saved, pending)

    thread = threading.Thread(target=forward, daemon=True)
    thread.start()
    python_stderr = sys.stderr
    sys.stderr = open(saved, "w", buffering=1, closefd=False)
    try:
        yield
    finally:
        sys.stderr.flush()
        sys.stderr = python_stderr
        os.dup2(saved, 2)  # closes the pipe's write end: the thread reads to its end
        thread.join(timeout=5.0)
        if not thread.is_alive():  # (else another copy of the write end lives on: leave the thread its files)
            os.close(read_end)
            os.close(saved)


def detect_video(video: str | os.PathLike, *, start: float | None = None, end: float | None = None,
                 person: Sequence[float] | None = None, fps: float | None = None, mapping: dict | None = None,
                 min_confidence: float = 0.5,
                 progress: Callable[[int, int], None] | None = None) -> Features:
    """Run MediaPipe Pose on ``video`` and return its features (CMU point names, as
    ``load_mediapipe``; the frame rate and the image size are the video's).

    Args:
        video: any file OpenCV reads.
        start, end: seconds into the video (to the nearest frame; ``end`` inclusive): only that
            part is detected and the features start at 0 s there (``overlay --start`` then says
            where the result begins in the video).
        person: (x0, y0, x1, y1) pixels, a box around the person to follow in the first frame
            detected (module doc). Default: the person MediaPipe finds first.
        fps: the video's frame rate when its file does not say (an error otherwise).
        mapping: your own detector map (``load_detector_map``) instead of the shipped CMU one.
        min_confidence: MediaPipe's minimum detection and tracking confidence.
        progress: called as progress(frames done, frames in all) after every frame.

    Raises:
        MotionreconError naming the video and the fix: the extra not installed, a file OpenCV
        cannot open, a part outside the video, a bad box, nobody found in any frame.
    """
    import cv2

    where = os.fspath(video)
    _check_time("start", start)
    _check_time("end", end)
    if start is not None and end is not None and end <= start:
        raise InvalidArgumentError(f"--start {start:g} / --end {end:g}: the end must come after the start")
    if fps is not None and not (math.isfinite(fps) and 0 < fps <= 10000):
        raise InvalidArgumentError(f"--fps {fps}: must be in (0, 10000] frames per second")
    if not (0.0 < min_confidence < 1.0):
        raise InvalidArgumentError(f"min_confidence {min_confidence}: must be in (0, 1)")
    if not os.path.isfile(where):
        raise InvalidArgumentError(f"{where}: no such video file")
    pose_module = _pose_module()
    cap = cv2.VideoCapture(where)
    try:
        if not cap.isOpened():
            raise InvalidArgumentError(f"{where}: OpenCV cannot open this video; convert it to .mp4 (H.264) "
                                       "first")
        rate = cap.get(cv2.CAP_PROP_FPS)
        if fps is None:
            if not (math.isfinite(rate) and rate > 0):
                raise InvalidArgumentError(f"{where}: the video does not say its frame rate; give it with "
                                           "--fps")
            fps = float(rate)
        size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        first = 0 if start is None else int(round(start * fps))
        last = count - 1 if end is None else min(count - 1, int(math.floor(end * fps + 1e-9)))
        if count <= 0:
            raise InvalidArgumentError(f"{where}: the video has no frames OpenCV can count")
        if first > last:
            raise InvalidArgumentError(f"{where}: --start {start:g} s is frame {first}, past the video's "
                                       f"last frame {count - 1} ({(count - 1) / fps:.2f} s)")
        box = _check_box(person, size, where)
        if first:
            cap.set(cv2.CAP_PROP_POS_FRAMES, first)
        total = last - first + 1
        frames: list[np.ndarray | None] = []
        with warnings.catch_warnings():
            # protobuf 4's deprecation warning on every landmark result (mediapipe 0.10.14's
            # own use of it): not the caller's to act on.
            warnings.filterwarnings("ignore", message="SymbolDatabase.GetPrototype", category=UserWarning)
            with _native_noise_filtered(), pose_module.Pose(
                    static_image_mode=False, model_complexity=1, smooth_landmarks=True,
                    min_detection_confidence=min_confidence, min_tracking_confidence=min_confidence) as pose:
                for _ in range(total):
                    ok, image = cap.read()
                    if not ok:
                        break
                    if (image.shape[1], image.shape[0]) != size:
                        size = (image.shape[1], image.shape[0])  # the container's size was wrong
                    shown = image if box is None else _masked(image, box)
                    result = pose.process(cv2.cvtColor(shown, cv2.COLOR_BGR2RGB))
                    lm = None
                    if result.pose_landmarks is not None:
                        lm = np.array([(p.x * size[0], p.y * size[1], p.visibility)
                                       for p in result.pose_landmarks.landmark])
                    frames.append(lm)
                    if box is not None:
                        box = _follow(box, lm, size)
                    if progress:
                        progress(len(frames), total)
    finally:
        cap.release()
    if len(frames) < 2:
        raise InvalidArgumentError(f"{where}: OpenCV read {len(frames)} frame(s) from frame {first}; a video "
                                   "of at least 2 frames is needed")
    if all(f is None for f in frames):
        raise InvalidArgumentError(f"{where}: MediaPipe Pose found nobody in any of its {len(frames)} frames"
                                   + (" inside the --person box" if person is not None else "") +
                                   "; check the video shows a whole person")
    notes = []
    if len(frames) < total:
        notes.append(f"{where}: OpenCV read {len(frames)} of the {total} frames the file announces")
    if first:
        notes.append(f"{where}: the features start at frame {first} ({first / fps:.3f} s) of the video; "
                     f"overlay it with --start {first / fps:.3f}")
    feats = mediapipe_features(frames, fps, size, where, mapping, notes)
    return feats
