"""Accuracy of a reconstruction against the motion-capture truth (docs/evaluation.md).

Every metric compares the reconstructed motion with the true motion sampled at the same
times (output frame n at n / fps seconds of video time = ``truth_start + n / fps`` in the
truth clip). Positions are in metres inside; reports give millimetres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .keytimes import CMU_FEET, Keytimes
from .root import contact_intervals, flight_intervals, in_intervals

__all__ = ["Evaluation", "align_rotation", "evaluate", "similarity_align", "eq13_summary",
           "truth_contact_intervals"]


def align_rotation(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The rotation R (3x3) minimising sum |R x_i - y_i|^2 over all rows (Kabsch, no scale)."""
    h = x.reshape(-1, 3).T @ y.reshape(-1, 3)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def similarity_align(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x (N, 3) moved by the similarity transform (scale, rotation, translation) closest to y."""
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    r = align_rotation(xc, yc)
    var = float((xc ** 2).sum())
    scale = float(np.trace(r @ xc.T @ yc)) / var if var > 0 else 1.0
    return scale * xc @ r.T + my


def eq13_summary(errors: np.ndarray, confidences: np.ndarray, image_size: Sequence[int]) -> dict:
    """e(t) min / max / mean (normalised units²) and the RMS feature error in pixels."""
    e = np.asarray(errors, dtype=float)
    present = np.maximum((np.asarray(confidences) > 0).sum(axis=1), 1)
    s = max(image_size) / 2.0
    rms_px = np.sqrt(e / present) * s
    return {"min": float(e.min()), "max": float(e.max()), "mean": float(e.mean()),
            "rms_px_mean": float(rms_px.mean()), "rms_px_max": float(rms_px.max())}


@dataclass(frozen=True)
class Evaluation:
    """Metrics of one reconstruction (docs/evaluation.md gives every formula)."""

    mpjpe_mm: float              # root-relative, one rotation for the whole clip, all points used
    mpjpe_features_mm: float     # the same over the points that have features
    pa_mpjpe_mm: float           # per-frame similarity alignment, all points used
    pa_mpjpe_features_mm: float
    joint_angle_deg: float       # geodesic angle of the local rotations, mean over DOF joints and frames
    acceleration_error_mm_s2: float
    jitter_mm_s3: float          # mean |third difference| of the reconstruction's root-relative points
    jitter_truth_mm_s3: float
    foot_skating_mm: float       # mean horizontal slide per contact frame of the stance foot
    foot_skating_max_mm: float
    penetration_mm: float        # deepest foot point below the floor (y = 0), 0 if none
    flight_gravity: list = field(default_factory=list)  # fitted g (m/s²) per interior flight
    root_error_mm: float = 0.0   # root path after aligning the start position and the heading
    # Slide per output frame of the reconstruction's lowest foot point during the *truth's*
    # contacts (foot near the ground and slow in the truth), when those are given.
    foot_skating_truth_mm: float = float("nan")

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def truth_contact_intervals(truth: _core.Motion, start: float, duration: float,
                            feet: Mapping[str, Mapping[str, Sequence[str]]] = CMU_FEET) -> dict:
    """Where the truth's feet are on the ground (near the ground and slow: keytimes'
    detect_foot_contacts), as intervals of video seconds for a video that shows the truth
    from ``start`` for ``duration`` seconds."""
    from .keytimes import detect_foot_contacts

    masks = detect_foot_contacts(truth, feet)
    t = np.arange(truth.num_frames) * truth.frame_time - start
    out: dict[str, list[tuple[float, float]]] = {}
    for foot, mask in masks.items():
        runs, k = [], 0
        while k < len(mask):
            if mask[k]:
                j = k
                while j + 1 < len(mask) and mask[j + 1]:
                    j += 1
                a, b = max(t[k], 0.0), min(t[j], duration)
                if b > a:
                    runs.append((float(a), float(b)))
                k = j + 1
            else:
                k += 1
        out[foot] = runs
    return out


def _points(skeleton: _core.Skeleton, names: Sequence[str] | None) -> list[int]:
    if names is None:
        # Joints and End Sites, without the fingers (CMU's hand End Sites barely move).
        return [i for i, n in enumerate(skeleton.point_names)
                if not any(k in n for k in ("Finger", "Thumb", "HandIndex"))]
    return [skeleton.point_index(n) for n in names]


def evaluate(motion: _core.Motion, truth: _core.Motion, truth_start: float = 0.0,
             feature_points: Sequence[str] | None = None, video_keytimes: Keytimes | None = None,
             feet: Mapping[str, Mapping[str, Sequence[str]]] = CMU_FEET,
             truth_contacts: Mapping[str, Sequence[tuple[float, float]]] | None = None) -> Evaluation:
    """Compare a reconstruction with the truth it was made from.

    Args:
        motion: the reconstruction; frame n at n / fps video seconds.
        truth: the true motion (same skeleton topology); video time t is truth time
            ``truth_start + t``.
        feature_points: the points that had features (for the *_features metrics).
        video_keytimes: the video's keytimes (contacts for foot skating, flights for gravity).
        truth_contacts: foot -> contact intervals (video seconds) of the truth, for
            ``foot_skating_truth_mm`` (e.g. :func:`truth_contact_intervals`).
    """
    s = motion.skeleton
    if not s.same_topology(truth.skeleton):
        raise InvalidArgumentError("evaluate: the truth must have the reconstruction's joints in the same "
                                   "tree")
    n = motion.num_frames
    times = np.arange(n) * motion.frame_time
    t_truth = truth_start + times
    if t_truth[-1] > truth.duration + 1e-6 or truth_start < 0:
        # The reconstruction may end up to a frame after the video's last frame.
        t_truth = np.minimum(t_truth, truth.duration)
    roots_t, rots_t = truth.sample(t_truth)
    kin = _core.Kinematics(s)
    kin_t = _core.Kinematics(truth.skeleton)
    p = kin.forward(motion.root_positions, motion.rotations)
    q = kin_t.forward(roots_t, rots_t)
    rel_p = p - p[:, :1]
    rel_q = q - q[:, :1]
    all_pts = _points(s, None)
    feat_pts = _points(s, feature_points) if feature_points is not None else all_pts

    def mpjpe(idx: list[int]) -> float:
        r = align_rotation(rel_p[:, idx], rel_q[:, idx])
        return float(np.linalg.norm(rel_p[:, idx] @ r.T - rel_q[:, idx], axis=2).mean() * 1000)

    def pa_mpjpe(idx: list[int]) -> float:
        errs = [np.linalg.norm(similarity_align(p[f, idx], q[f, idx]) - q[f, idx], axis=1).mean()
                for f in range(n)]
        return float(np.mean(errs) * 1000)

    # Joint angles: local rotations of the joints that carry DOF.
    dofs = s.dof_map.joint_dofs
    joints = [j for j in range(s.num_joints) if dofs[j] > 0 and j > 0]
    ang = _core.quat_angle(motion.rotations[:, joints].reshape(-1, 4), rots_t[:, joints].reshape(-1, 4))
    # Acceleration and jitter of the root-relative points, at the output rate.
    dt = motion.frame_time
    acc_p = np.diff(rel_p[:, all_pts], n=2, axis=0) / dt ** 2
    acc_q = np.diff(rel_q[:, all_pts], n=2, axis=0) / dt ** 2
    acc_err = float(np.linalg.norm(acc_p - acc_q, axis=2).mean() * 1000) if n > 2 else 0.0

    def jit(x: np.ndarray) -> float:
        if n <= 3:
            return 0.0
        return float(np.linalg.norm(np.diff(x[:, all_pts], n=3, axis=0) / dt ** 3, axis=2).mean() * 1000)

    # Feet: slide per contact frame of the contact point (the foot point lowest on average
    # in that contact), penetration below y = 0.
    def slides_in(contacts: Mapping[str, Sequence[tuple[float, float]]]) -> list[float]:
        out: list[float] = []
        for foot, intervals in contacts.items():
            if foot not in feet:
                continue
            idx = [s.point_index(x) for x in feet[foot]["points"]]
            for a, b in intervals:
                frames = np.nonzero(in_intervals(times, [(a, b)]))[0]
                if len(frames) < 2:
                    continue
                lowest = idx[int(np.argmin(p[np.ix_(frames, idx)][:, :, 1].mean(axis=0)))]
                step = np.linalg.norm(np.diff(p[frames, lowest][:, [0, 2]], axis=0), axis=1)
                out.extend((step * 1000).tolist())
        return out

    truth_slides = slides_in(truth_contacts) if truth_contacts is not None else []
    slides: list[float] = []
    foot_idx = [s.point_index(x) for spec in feet.values() for x in spec["points"]]
    if video_keytimes is not None:
        contacts = contact_intervals(video_keytimes, float(times[-1]))
        slides = slides_in(contacts)
        # Flights need every foot marked: an unmarked foot may be on the ground.
        flights = flight_intervals(contacts, float(times[-1])) if all(f in contacts for f in feet) else []
    else:
        flights = []
    penetration = float(max(0.0, -p[:, foot_idx, 1].min()) * 1000)
    gravity = []
    if flights:
        cog = _core.centre_of_mass_motion(motion)
        for a, b in flights:
            inside = (times > a + 2 * dt) & (times < b - 2 * dt)
            if inside.sum() >= 5:
                c = np.polyfit(times[inside], cog[inside, 1], 2)
                gravity.append(float(-2.0 * c[0]))
    # Root path: start positions aligned, then the heading (a rotation about y) fitted.
    rp = motion.root_positions - motion.root_positions[0]
    rq = roots_t - roots_t[0]
    # A rotation by theta about y maps (x, z) to (c x + s z, -s x + c z); the best theta
    # maximises the sum of dot products with the truth's (X, Z).
    x, z, tx, tz = rp[:, 0], rp[:, 2], rq[:, 0], rq[:, 2]
    theta = np.arctan2(np.sum(z * tx - x * tz), np.sum(x * tx + z * tz))
    c, si = np.cos(theta), np.sin(theta)
    aligned = np.column_stack([c * x + si * z, rp[:, 1], -si * x + c * z])
    root_error = float(np.linalg.norm(aligned - rq, axis=1).mean() * 1000)
    return Evaluation(
        mpjpe_mm=mpjpe(all_pts), mpjpe_features_mm=mpjpe(feat_pts), pa_mpjpe_mm=pa_mpjpe(all_pts),
        pa_mpjpe_features_mm=pa_mpjpe(feat_pts), joint_angle_deg=float(np.degrees(ang).mean()),
        acceleration_error_mm_s2=acc_err, jitter_mm_s3=jit(rel_p), jitter_truth_mm_s3=jit(rel_q),
        foot_skating_mm=float(np.mean(slides)) if slides else 0.0,
        foot_skating_max_mm=float(np.max(slides)) if slides else 0.0, penetration_mm=penetration,
        flight_gravity=gravity, root_error_mm=root_error,
        foot_skating_truth_mm=float(np.mean(truth_slides)) if truth_slides else float("nan"))
