"""Physical plausibility of a reconstruction, where no 3D truth exists.

A 2D fit can be perfect while the 3D motion is impossible: a camera that flips between
video frames, a root that moves at 20 m/s, a stance foot that rises or drifts. These checks
measure exactly those, from the reconstruction alone (docs/reconstruct.md, "Saying when it
is wrong", gives the formulas and the thresholds):

* ``camera_turn_deg``: per pair of neighbouring video frames, the angle between the two
  cameras' viewing directions in the world (R^T (0, 0, -1) with R = exp(r)).
* ``root_speed``: the root's speed (m/s) at the output rate, from central differences over
  one video frame time or 1/30 s, whichever is longer (so that it measures motion, not the
  jitter of a high output or video rate). Flagged above ``PhysicsLimits.root_speed`` or, where
  the reference (timewarped) moves faster, above ``root_speed_factor`` times its own fastest:
  the reference is the kind of motion the video shows (a kicker's run-up reaches 3.4 m/s).
* per foot contact: the contact point (the foot point lowest on average during the
  contact) and how far it moves up and down (``lift``: max - min height) and sideways
  (``slide``: the norm of its horizontal extent) between the contact's first and last frame.
* ``feature_aspect`` (:func:`feature_aspect`): how wide the features are for their height
  against the timewarped reference seen by its camera-only fits (Table 2's timewarped row), the
  median over the video's frames. About 1 where the image size is right (0.86-1.03 on the
  synthetic suites, 0.79 on MediaPipe's street video). A detector that gives fractions of the
  image (MediaPipe) and a width and a height given the wrong way round squash the person by the
  frame's aspect ratio squared, which the solve otherwise absorbs with no other flag; the camera
  fit absorbs part of it too, so what is measured is less: 0.25 for the 16:9 street video
  swapped, 1.4-1.6 for a portrait 9:16 one, 0.66-0.71 and 1.2-1.3 for 4:3 and 3:4 (the last two
  mostly not flagged: closer to what a real detector's own points give).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .root import in_intervals

__all__ = ["PhysicsLimits", "PhysicsReport", "check_physics", "camera_view_directions", "feature_aspect"]


@dataclass(frozen=True)
class PhysicsLimits:
    """Where a check flags the result as physically implausible (defaults: a person and a
    hand-held or tracking camera)."""

    camera_turn_deg: float = 15.0  # per video frame
    root_speed: float = 3.0  # m/s (a walk stays under 2, a run reaches ~8)
    # The limit grows to this times the reference's own fastest where that is faster.
    root_speed_factor: float = 1.5
    contact_lift: float = 0.03  # m over a contact
    contact_slide: float = 0.02  # m over a contact
    fit_rms_px: float = 25.0  # 2D fit, pixels RMS over the present features
    # feature_aspect outside this range: the image size is likely wrong (module doc).
    feature_aspect: tuple[float, float] = (0.6, 1.3)


@dataclass
class PhysicsReport:
    fit_rms_px: float
    camera_turn_deg: np.ndarray  # (F_video - 1,)
    root_speed: np.ndarray  # (F_out,)
    contacts: list[dict] = field(default_factory=list)  # foot, start, end, point, lift_m, slide_m
    flags: list[str] = field(default_factory=list)
    root_speed_limit: float = PhysicsLimits.root_speed  # m/s, the one the flag used
    # Where the limit is root_speed_factor x the reference's fastest (above the plain limit).
    root_speed_from_reference: bool = False
    feature_aspect: float | None = None  # (module doc; None: too few frames to tell)

    def as_dict(self) -> dict:
        turn = self.camera_turn_deg
        speed = self.root_speed
        return {
            "fit_rms_px": self.fit_rms_px,
            "camera_turn_deg": {"max": float(turn.max()) if turn.size else 0.0,
                                "mean": float(turn.mean()) if turn.size else 0.0,
                                "per_frame": [round(float(v), 4) for v in turn]},
            "root_speed_m_s": {"max": float(speed.max()) if speed.size else 0.0,
                               "mean": float(speed.mean()) if speed.size else 0.0,
                               "limit": self.root_speed_limit},
            "contacts": self.contacts,
            "feature_aspect": self.feature_aspect,
            "flags": list(self.flags),
        }

    def summary(self) -> str:
        turn = float(self.camera_turn_deg.max()) if self.camera_turn_deg.size else 0.0
        speed = float(self.root_speed.max()) if self.root_speed.size else 0.0
        lift = max((c["lift_m"] for c in self.contacts), default=0.0)
        slide = max((c["slide_m"] for c in self.contacts), default=0.0)
        # (The speed limit, where the reference's own speed raised it above the default.)
        limit = (f" (limit {self.root_speed_limit:.2f}, from the reference's own fastest)"
                 if self.root_speed_from_reference else "")
        aspect = ("" if self.feature_aspect is None else
                  f"; the features {self.feature_aspect:.2f} times as wide for their height as the "
                  "reference's poses fit them")
        return (f"2D fit {self.fit_rms_px:.1f} px RMS; camera turns at most {turn:.1f} deg per video frame; "
                f"root speed at most {speed:.2f} m/s{limit}; stance contact points move at most "
                f"{lift * 100:.1f} cm vertically and {slide * 100:.1f} cm sideways{aspect}")


def feature_aspect(features: np.ndarray, confidences: np.ndarray, predicted: np.ndarray) -> float | None:
    """The median over frames of sx / sy, the least-squares scales in x and in y that map the
    ``predicted`` image points (F, P, 2; NaN where none) onto the ``features`` (F, P, 2), both
    about their means over the frame's present points; None with fewer than 5 frames of 6
    present points or more."""
    u, p = np.asarray(features, dtype=float), np.asarray(predicted, dtype=float)
    ok = ((np.asarray(confidences) > 0) & np.all(np.isfinite(p), axis=2) & np.all(np.isfinite(u), axis=2))
    w = ok[..., None].astype(float)
    count = ok.sum(axis=1)
    n = np.maximum(count, 1)[:, None, None]
    u0, p0 = np.where(ok[..., None], u, 0.0), np.where(ok[..., None], p, 0.0)
    du = (u0 - u0.sum(axis=1, keepdims=True) / n) * w
    dp = (p0 - p0.sum(axis=1, keepdims=True) / n) * w
    pp, up = np.sum(dp * dp, axis=1), np.sum(du * dp, axis=1)  # (F, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy = up[:, 0] / pp[:, 0], up[:, 1] / pp[:, 1]
    good = (count >= 6) & (pp[:, 0] > 0) & (pp[:, 1] > 0) & (sy > 0)
    return float(np.median(sx[good] / sy[good])) if good.sum() >= 5 else None


def camera_view_directions(rotation_vectors: np.ndarray) -> np.ndarray:
    """(F, 3) world viewing direction R^T (0, 0, -1) of each camera r (F, 3): the direction
    (0, 0, -1) rotated by exp(-r)."""
    q = _core.quat_exp(-np.asarray(rotation_vectors, dtype=float))
    w, v = q[:, :1], q[:, 1:]
    e = np.array([0.0, 0.0, -1.0])
    t = 2.0 * np.cross(v, e)
    return e + w * t + np.cross(v, t)


def check_physics(motion: _core.Motion, cameras: np.ndarray, video_fps: float,
                  contacts: Mapping[str, Sequence[tuple[float, float]]], feet: Mapping[str, Sequence[str]],
                  fit_rms_px: float = float("nan"), limits: PhysicsLimits = PhysicsLimits(),
                  contact_points: Mapping[tuple[str, int], str] | None = None,
                  reference_roots: np.ndarray | None = None, aspect: float | None = None) -> PhysicsReport:
    """The checks above for ``motion`` (output rate, frame n at n * frame_time video seconds),
    ``cameras`` (F_video, >= 3: rotation vectors first) and the contact intervals (video
    seconds) of the feet, whose candidate contact points ``feet`` names. ``contact_points``
    may name the point of (foot, interval index) that the reconstruction planted; other
    contacts use the foot point lowest on average during the contact. ``reference_roots``:
    the timewarped reference's root path at the same frames, whose speed raises the root's
    limit (module doc). ``aspect``: :func:`feature_aspect` of the video, flagged outside
    ``limits.feature_aspect``."""
    s = motion.skeleton
    dirs = camera_view_directions(np.asarray(cameras)[:, :3])
    cosines = np.clip(np.sum(dirs[1:] * dirs[:-1], axis=1), -1.0, 1.0)
    turn = np.degrees(np.arccos(cosines))

    n = motion.num_frames
    step = max(1, int(round(motion.fps / min(video_fps, 30.0))))

    def speeds(roots: np.ndarray) -> np.ndarray:
        if len(roots) < 2:
            return np.zeros(len(roots))
        idx = np.arange(len(roots))
        lo, hi = np.maximum(idx - step, 0), np.minimum(idx + step, len(roots) - 1)
        return np.linalg.norm(roots[hi] - roots[lo], axis=1) / ((hi - lo) * motion.frame_time)

    roots = motion.root_positions
    speed = speeds(roots)
    speed_limit, from_reference = limits.root_speed, False
    if reference_roots is not None and len(reference_roots) > 1:
        fastest = float(speeds(np.asarray(reference_roots)).max())
        from_reference = limits.root_speed_factor * fastest > speed_limit
        speed_limit = max(speed_limit, limits.root_speed_factor * fastest)

    times = np.arange(n) * motion.frame_time
    pos = _core.Kinematics(s).forward(roots, motion.rotations)
    report_contacts = []
    for foot, intervals in contacts.items():
        if foot not in feet:
            continue
        idx_pts = [s.point_index(p) for p in feet[foot]]
        for i, (a, b) in enumerate(intervals):
            frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
            if len(frames) < 2:
                continue
            heights = pos[np.ix_(frames, idx_pts)][:, :, 1].mean(axis=0)
            point = idx_pts[int(np.argmin(heights))]
            if contact_points and (foot, i) in contact_points:
                point = s.point_index(contact_points[(foot, i)])
            p = pos[frames, point]
            lift = float(p[:, 1].max() - p[:, 1].min())
            slide = float(np.linalg.norm(p[:, [0, 2]].max(0) - p[:, [0, 2]].min(0)))
            report_contacts.append({"foot": foot, "start_s": float(a), "end_s": float(b),
                                    "point": s.point_names[point], "lift_m": lift, "slide_m": slide})

    flags = []
    if turn.size and turn.max() > limits.camera_turn_deg:
        k = int(np.argmax(turn))
        flags.append(f"the camera turns {turn.max():.0f} deg between video frames {k} and {k + 1} "
                     f"(limit {limits.camera_turn_deg:g})")
    if speed.size and speed.max() > speed_limit:
        flags.append(f"the root moves at {speed.max():.1f} m/s at {times[int(np.argmax(speed))]:.3f} s "
                     f"(limit {speed_limit:.3g})")
    for c in report_contacts:
        if c["lift_m"] > limits.contact_lift:
            flags.append(f"{c['foot']}'s contact {c['start_s']:.2f}-{c['end_s']:.2f} s: {c['point']} moves "
                         f"{c['lift_m'] * 100:.1f} cm vertically (limit {limits.contact_lift * 100:g})")
        if c["slide_m"] > limits.contact_slide:
            flags.append(f"{c['foot']}'s contact {c['start_s']:.2f}-{c['end_s']:.2f} s: {c['point']} slides "
                         f"{c['slide_m'] * 100:.1f} cm (limit {limits.contact_slide * 100:g})")
    if np.isfinite(fit_rms_px) and fit_rms_px > limits.fit_rms_px:
        flags.append(f"the 2D fit is {fit_rms_px:.1f} px RMS (limit {limits.fit_rms_px:g})")
    low, high = limits.feature_aspect
    if aspect is not None and not low <= aspect <= high:
        flags.append(f"the features are {aspect:.2f} times as wide for their height as the reference's poses "
                     f"fit them (about 1 where the image size is right; limits {low:g}-{high:g}): is the "
                     "image size WIDTHxHEIGHT the video's, not the other way round?")
    return PhysicsReport(float(fit_rms_px), turn, speed, report_contacts, flags, speed_limit, from_reference,
                         aspect)
