"""The accuracy protocols (docs/evaluation.md): reconstruct real motion capture from synthetic
views of it and measure against the truth.

A *pairing* is a reference clip and a target clip of the same action, each cut to a window
around an anchor event (a kick's impact, a jump's take-off) with the same keytimes on both
sides (:func:`matching_windows`). A *condition* is how the target is filmed (view, noise,
occlusion, video rate, focal length known or not). :func:`run_pairing` reconstructs the
target from the reference and evaluates the reconstruction and the baselines.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from . import _core
from .errors import InvalidArgumentError
from .evaluate import eq13_summary, evaluate, truth_contact_intervals
from .features import DetectorNoise, TrackingCamera, synthesize_features
from .keytimes import Keytimes, load_keytimes
from .reconstruct import ReconstructOptions, reconstruct

__all__ = ["Condition", "HARD", "PairingInputs", "VIEWS", "matching_windows", "pairing_inputs", "run_pairing"]

#: Camera views of the protocol: azimuth (degrees around the actor: 90 = the actor's side in
#: the CMU clips), elevation (degrees) and distance (m).
VIEWS = {"side": (90.0, 8.0, 6.0), "front": (0.0, 8.0, 6.0), "45": (45.0, 8.0, 6.0),
         "broadcast": (60.0, 30.0, 15.0), "60 pitched": (60.0, 15.0, 6.0)}


@dataclass(frozen=True)
class Condition:
    """How the target is filmed. The default is the protocol's default."""

    view: str = "side"
    noise_px: float = 2.0
    occlusion: float = 0.1
    fps: float = 30.0
    focal_known: bool = False
    focal_length: float = 2.0  # the true one (normalised units)
    image_size: tuple = (1920, 1080)
    seed: int = 1
    # Features at the skeleton's points ("cmu"), or where a "coco" / "body25" / "mediapipe" detector
    # sees them.
    style: str = "cmu"
    detector: DetectorNoise | None = None  # a real detector's kinds of error on top of noise_px
    # The target performed by another person: its rotations on the other shipped subject's
    # skeleton (OTHER_SUBJECT), its root path scaled by their hip heights.
    other_subject: bool = False
    pan: float = 0.0  # degrees per second the camera turns about the vertical (TrackingCamera.pan)

    def camera(self) -> TrackingCamera:
        az, el, dist = VIEWS[self.view]
        return TrackingCamera(azimuth=az, elevation=el, distance=dist, focal_length=self.focal_length,
                              pan=self.pan)


#: The harder protocol's condition (the headline): a tracking camera 60 degrees from the front and
#: 15 degrees down, 25 Hz, a detector's errors (7 px correlated noise at 1080p, 4 px per-point
#: offsets, 3% of frames with the legs swapped, 2% with an outlier), 10% missing, focal unknown.
HARD = Condition(view="60 pitched", noise_px=0.0, fps=25.0, detector=DetectorNoise())

_CLUSTER = 0.05  # s: events closer than this count as simultaneous


def _clusters(keys: Keytimes) -> list[tuple[float, float, tuple]]:
    events = sorted((t, name, e) for name, g in keys.groups.items() for t, e in zip(g.times, g.events))
    out: list[list] = []
    for t, name, e in events:
        if out and t - out[-1][1] <= _CLUSTER:
            out[-1][1] = t
            out[-1][2].append((name, e))
        else:
            out.append([t, t, [(name, e)]])
    return [(a, b, tuple(sorted(c))) for a, b, c in out]


def matching_windows(ref_keys: Keytimes, vid_keys: Keytimes, ref_anchor: float, vid_anchor: float,
                     ref_duration: float, vid_duration: float, margin: float = 0.25):
    """Windows of the two clips around their anchors with the same keytimes.

    Events are grouped into moments (events within 0.05 s of each other); starting from the
    moments that hold the anchors, the windows grow backwards and forwards while both clips
    have the same moments (the same group / event pairs), then get up to ``margin`` seconds
    on each side, never reaching a moment left out. Returns ``((ref_start, ref_end),
    (vid_start, vid_end))``.
    """
    rc, vc = _clusters(ref_keys), _clusters(vid_keys)

    def index_of(cl, t):
        for i, (a, b, _) in enumerate(cl):
            if a - 1e-9 <= t <= b + 1e-9:
                return i
        raise InvalidArgumentError(f"no keytime at the anchor {t:.3f} s")

    i, j = index_of(rc, ref_anchor), index_of(vc, vid_anchor)
    if rc[i][2] != vc[j][2]:
        raise InvalidArgumentError("the anchors' moments differ between the clips")
    lo = 0
    while i - lo - 1 >= 0 and j - lo - 1 >= 0 and rc[i - lo - 1][2] == vc[j - lo - 1][2]:
        lo += 1
    hi = 0
    while i + hi + 1 < len(rc) and j + hi + 1 < len(vc) and rc[i + hi + 1][2] == vc[j + hi + 1][2]:
        hi += 1

    def window(cl, k, duration):
        first, last = cl[k - lo], cl[k + hi]
        before = cl[k - lo - 1][1] if k - lo - 1 >= 0 else -math.inf
        after = cl[k + hi + 1][0] if k + hi + 1 < len(cl) else math.inf
        start = max(0.0, first[0] - min(margin, 0.5 * (first[0] - before)))
        end = min(duration, last[1] + min(margin, 0.5 * (after - last[1])))
        return start, end

    return window(rc, i, ref_duration), window(vc, j, vid_duration)


def _anchor(keys: Keytimes, event: str, index: int = 0) -> float:
    times = sorted(t for g in keys.groups.values() for t, e in zip(g.times, g.events) if e == event)
    if not times:
        raise InvalidArgumentError(f"the clip has no '{event}' keytime")
    return times[index]


@dataclass(frozen=True)
class PairingInputs:
    """What one pairing reconstructs from and is measured against (:func:`pairing_inputs`)."""

    reference: _core.Motion  # the reference's window
    reference_keytimes: Keytimes
    features: object  # the target's synthetic video (Features)
    video_keytimes: Keytimes
    truth: _core.Motion  # the whole target clip
    truth_start: float  # video time 0 in the truth, s
    windows: dict  # {"reference": [start, end], "target": [start, end]} in seconds


#: The skeleton whose proportions an "other subject" target has: CMU subject 01's for subject 10's
#: clips, subject 10's for subject 01's (their segments differ by up to 25% (the fingers), the limbs'
#: by up to 18%, the shins by 8%).
OTHER_SUBJECT = {"cmu_01_01_forward_jumps": "cmu_10_01_soccer_kick"}


def other_subject(data: Path, name: str, motion: _core.Motion) -> _core.Motion:
    """``motion`` (the shipped clip ``name``) performed by the other shipped subject."""
    other_name = OTHER_SUBJECT.get(name, "cmu_01_01_forward_jumps")
    other = _core.read_bvh(str(data / f"{other_name}.bvh"), 0.0).skeleton
    height = lambda s: -float(s.rest_positions()[:, 1].min())  # noqa: E731  (the hips above the feet)
    scale = height(other) / height(motion.skeleton)
    return _core.Motion(other, motion.frame_time, motion.root_positions * scale, motion.rotations)


def pairing_inputs(data: Path, ref_name: str, vid_name: str, anchor_event: str, ref_index: int = 0,
                   vid_index: int = 0, condition: Condition = Condition()) -> PairingInputs:
    """The two clips cut to matching windows around their anchors, and the target filmed as
    ``condition`` says."""
    ref = _core.read_bvh(str(data / f"{ref_name}.bvh"), 0.0)
    vid = _core.read_bvh(str(data / f"{vid_name}.bvh"), 0.0)
    if condition.other_subject:
        vid = other_subject(data, vid_name, vid)
    rk = load_keytimes(data / f"{ref_name}.keytimes.json")
    vk = load_keytimes(data / f"{vid_name}.keytimes.json")
    (r0, r1), (v0, v1) = matching_windows(rk, vk, _anchor(rk, anchor_event, ref_index),
                                          _anchor(vk, anchor_event, vid_index), ref.duration, vid.duration)
    i0, i1 = round(r0 * ref.fps), min(ref.num_frames, round(r1 * ref.fps) + 1)
    feats = synthesize_features(vid, condition.camera(), fps=condition.fps, noise_px=condition.noise_px,
                                occlusion=condition.occlusion, seed=condition.seed,
                                image_size=condition.image_size, start=v0, end=v1, style=condition.style,
                                detector=condition.detector)
    return PairingInputs(ref.slice(i0, i1), rk.window(i0 * ref.frame_time, (i1 - 1) * ref.frame_time + 1e-9),
                         feats, vk.window(v0, v0 + feats.duration), vid, v0,
                         {"reference": [i0 * ref.frame_time, (i1 - 1) * ref.frame_time], "target": [v0, v1]})


def run_pairing(data: Path, ref_name: str, vid_name: str, anchor_event: str, ref_index: int = 0,
                vid_index: int = 0, condition: Condition = Condition(), baselines: bool = True,
                keep: bool = False, suite: str = "classic") -> dict:
    """Reconstruct ``vid_name`` (the truth) from ``ref_name`` and measure every row.

    Rows: "reference" (as is, scaled to the video's duration), "timewarped", "no prior"
    (the per-frame pipeline with omega = 1e-9, knot spacing 1), "no smoothing" (knot spacing
    0.25 video frames), "spacing 1", "spacing 4" (the default whole-clip pipeline),
    "alternating" (the per-frame pipeline with the paper's Fig. 4 solve, spacing 1). Each row has
    eq. 13 (Table 2's min / max / mean), the 3D metrics of evaluate(), and the seconds it took.
    ``suite="hard"``
    gives the rows "timewarped", "per-frame solve" (each frame's own solution, no smoothing
    or root stage), "frames pipeline" (solve="frames", spacing 1), "spacing 1" and "spacing 4"
    (the default whole-clip pipeline), "proportions held" (spacing 1 on the reference's
    proportions), foot skating against the truth's contacts and the
    physical checks (camera turn, root speed) of each pipeline. With ``keep``,
    ``"kept"`` also holds every row's motion and e(t), the truth clip and the video times
    (for plots).
    """
    import time

    inputs = pairing_inputs(data, ref_name, vid_name, anchor_event, ref_index, vid_index, condition)
    reference, ref_keys, feats, vid_keys = (inputs.reference, inputs.reference_keytimes, inputs.features,
                                            inputs.video_keytimes)
    vid, v0 = inputs.truth, inputs.truth_start
    base = ReconstructOptions(focal_length=condition.focal_length if condition.focal_known else None)
    rows: dict[str, dict] = {}
    kept: dict[str, tuple] = {}

    truth_contacts = truth_contact_intervals(vid, v0, feats.duration)

    def measure(name: str, motion: _core.Motion, errors: np.ndarray, seconds: float, result=None) -> None:
        if keep:
            kept[name] = (motion, errors)
        e = evaluate(motion, vid, v0, [n for n in feats.point_names if n in vid.skeleton.point_names],
                     vid_keys, truth_contacts=truth_contacts)
        rows[name] = {"eq13": eq13_summary(np.nan_to_num(errors, nan=0.0), feats.confidences,
                                           feats.image_size),
                      **e.as_dict(), "seconds": seconds}
        if result is not None and result.physics is not None:
            rows[name]["camera_turn_max_deg"] = float(result.physics.camera_turn_deg.max())
            rows[name]["root_speed_max_m_s"] = float(result.physics.root_speed.max())

    if suite == "hard":
        t = time.perf_counter()
        main = reconstruct(reference, feats, ref_keys, vid_keys, replace(base, knot_spacing=1.0))
        measure("spacing 1", main.motion, main.errors["reconstructed"], time.perf_counter() - t, main)
        dense = np.minimum(np.arange(main.motion.num_frames) * main.motion.frame_time, feats.duration)
        warped = main.timewarp.apply(reference, dense, main.motion.frame_time)
        measure("timewarped", warped, main.errors["timewarped"], 0.0)
        t = time.perf_counter()
        frames = reconstruct(reference, feats, ref_keys, vid_keys,
                             replace(base, knot_spacing=1.0, solve="frames"))
        measure("frames pipeline", frames.motion, frames.errors["reconstructed"], time.perf_counter() - t,
                frames)
        sol = frames.solution
        warped_video = main.timewarp.apply(reference, feats.times, 1.0 / feats.fps)
        per_frame = _core.Motion(reference.skeleton, 1.0 / feats.fps, warped_video.root_positions,
                                 sol.rotations())
        measure("per-frame solve", per_frame, sol.errors, 0.0)
        r4 = reconstruct(reference, feats, ref_keys, vid_keys, replace(base, knot_spacing=4.0))
        measure("spacing 4", r4.motion, r4.errors["reconstructed"], 0.0, r4)
        held = reconstruct(reference, feats, ref_keys, vid_keys,
                           replace(base, knot_spacing=1.0, proportions="reference"))
        measure("proportions held", held.motion, held.errors["reconstructed"], 0.0, held)
        return {"reference": ref_name, "target": vid_name, "anchor": anchor_event,
                "condition": asdict(condition), "windows": inputs.windows,
                "video_frames": feats.num_frames, "focal_estimated": main.focal_length, "rows": rows,
                "truth_contacts": truth_contacts}

    t = time.perf_counter()
    main = reconstruct(reference, feats, ref_keys, vid_keys, replace(base, knot_spacing=1.0))
    seconds1 = time.perf_counter() - t
    dense = np.minimum(np.arange(main.motion.num_frames) * main.motion.frame_time, feats.duration)
    if baselines:
        as_is_times = dense * (reference.duration / feats.duration)
        as_is_root, as_is_rot = reference.sample(as_is_times)
        as_is = _core.Motion(reference.skeleton, main.motion.frame_time, as_is_root, as_is_rot)
        measure("reference", as_is, main.errors["original"], 0.0)
        warped = main.timewarp.apply(reference, dense, main.motion.frame_time)
        measure("timewarped", warped, main.errors["timewarped"], 0.0)
    measure("spacing 1", main.motion, main.errors["reconstructed"], seconds1)
    variants = {"spacing 4": {"knot_spacing": 4.0}}
    if baselines:
        # The paper's baselines are per-frame pipelines (solve="frames"): without the prior, and
        # with Fig. 4's alternation.
        variants.update({"no prior": {"prior_weight": 1e-9, "solve": "frames"},
                         "no smoothing": {"knot_spacing": 0.25},
                         "alternating": {"strategy": "alternating", "solve": "frames"}})
    for name, change in variants.items():
        t = time.perf_counter()
        r = reconstruct(reference, feats, ref_keys, vid_keys, replace(base, **change))
        measure(name, r.motion, r.errors["reconstructed"], time.perf_counter() - t)
    noise_floor = 2.0 * (condition.noise_px / (max(condition.image_size) / 2.0)) ** 2 * float(
        (feats.confidences > 0).sum(axis=1).mean())
    out = {"reference": ref_name, "target": vid_name, "anchor": anchor_event, "condition": asdict(condition),
            "windows": inputs.windows,
            "video_frames": feats.num_frames, "focal_estimated": main.focal_length,
           "noise_floor": noise_floor,
            "rows": rows}
    if keep:
        out["kept"] = {"rows": kept, "truth": vid, "truth_start": v0, "video_times": feats.times,
                       "camera_azimuth": VIEWS[condition.view][0]}
    return out
