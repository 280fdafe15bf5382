"""What ``motionrecon reconstruct`` writes: motion.bvh, cameras.json, report.json, report.md,
errors.png and overlay.png (docs/cli.md describes each file).

The result is built in a staging folder beside the output folder and switched in whole
(``_swap``), so a failure or a kill leaves the previous result or the new one, never a mix.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from . import _core
from ._swap import check_target, result_folder
from .bvh import save_bvh
from .errors import MotionreconError
from .features import Features
from .reconstruct import PRIOR_TAU, PROPORTION_EVIDENCE, STEADY_EVIDENCE, Reconstruction

__all__ = ["DERIVED_FILES", "OUTPUT_FILES", "check_output_dir", "write_outputs"]

OUTPUT_FILES = ("motion.bvh", "cameras.json", "report.json", "report.md", "errors.png", "overlay.png")
#: The figures among them (``figures=False`` / ``--no-figures`` leaves them out).
FIGURE_FILES = ("errors.png", "overlay.png")
#: What ``overlay`` and ``view`` write into a result folder by default, and the mark
#: ``motionrecon batch`` leaves (batch.MARK_FILE): made from that result, they do not survive
#: a new one (a batch writes its mark anew with its own result).
DERIVED_FILES = ("overlay.mp4", "view.gif", "batch.json")

def _cameras_json(result: Reconstruction, features: Features) -> dict:
    frames = []
    for k in range(features.num_frames):
        c = result.cameras[k]
        frames.append({"time": round(k / features.fps, 9), "rotation": [float(v) for v in c[:3]],
                       "gamma": float(c[3]), "root_image": [float(c[4]), float(c[5])]})
    f = result.focal_length
    return {"convention": "motionrecon reduced camera (docs/conventions.md): R = exp(rotation) maps world to "
                          "camera (x right, y up, looking along -z); u = root_image + (R p)_xy / (gamma - (R "
                          "p)_z / focal_length) for a root-relative point p; normalised image units",
            "focal_length": None if math.isinf(f) else f, "weak_perspective": math.isinf(f), "frames": frames}


def _held(warp) -> dict:
    start, end = warp.held()
    return {"held_start_s": start, "held_end_s": end}


def _report(result: Reconstruction, features: Features, inputs: Mapping[str, object]) -> dict:
    return {
        "inputs": dict(inputs),
        "video": {"frames": features.num_frames, "fps": features.fps, "duration_s": features.duration,
                  "image_size": list(features.image_size)},
        "output": {"frames": result.motion.num_frames, "fps": result.motion.fps,
                   "dofs": result.motion.skeleton.dof_map.num_dofs},
        "focal_length": None if math.isinf(result.focal_length) else result.focal_length,
        "table2": result.table(),
        # Video seconds where eq. 1's warp, and the refined warp the prior pulled toward, hold
        # the reference's first or last pose (Reconstruction.held_note).
        "timewarp": {**_held(result.timewarp),
                     "refined": None if result.retimed is None else _held(result.retimed)},
        "errors": {name: [float(v) if np.isfinite(v) else None for v in e]
                   for name, e in result.errors.items()},
        "timings_s": result.timings,
        "root": {"flights": [list(f) for f in result.root_info.get("flights", [])],
                 "feet": result.root_info.get("feet", {})},
        "solver": result.solution.report,
        "clip_solve": None if result.clip is None else {
            "iterations": result.clip.iterations, "converged": result.clip.converged,
            "initial_cost": result.clip.initial_cost, "final_cost": result.clip.final_cost,
            "branch_changes": (result.branches or {}).get("changed", 0),
            "feature_sigma": (result.branches or {}).get("feature_sigma"),
            "focal_restart": (result.branches or {}).get("focal_restart"),
            "faults": None if result.faults is None else result.faults.as_dict(),
            "retime_max_shift_s": {name: float(np.abs(v).max())
                                   for name, v in result.retime_shifts().items()},
            "proportions": result.proportions,
            "proportion_evidence": (result.branches or {}).get("proportion_evidence"),
            "prior_evidence": _prior_evidence(result.branches),
            "steady_camera": (result.branches or {}).get("steady_camera"),
            "prior_timing": (result.branches or {}).get("prior_timing"),
            "report": result.clip.report},
        "physics": None if result.physics is None else result.physics.as_dict(),
    }


def _camera_line(steady: dict) -> str:
    """report.md's line on how the camera was allowed to turn (ReconstructOptions.camera)."""
    rates = [f"{what} rate sigma {sigma:g} rad/s" for what, sigma in
             (("heading", steady.get("heading_rate_sigma")), ("tilt", steady.get("tilt_rate_sigma")))
             if sigma is not None]
    if len(rates) == 2:
        held = f"held steady ({', '.join(rates)})"
    elif rates:  # (camera="auto" letting it pan holds its tilt where the features are clean)
        free = "tilt" if steady.get("heading_rate_sigma") is not None else "pan"
        held = f"free to {free}, its {rates[0]}"
    else:
        held = "free to pan and tilt"
    if steady["evidence"] is None:
        return f"The camera: {held}, as the options asked."
    verdict = "below" if steady["steady"] else "not below"
    decides = "the image" if steady["steady"] else "the reference"
    return (f"The camera: {held}. Holding it steady changed the first whole-clip objective by "
            f"{steady['per_frame_pair']:+.2f} feature sigma^2 per pair of video frames, {verdict} "
            f"{STEADY_EVIDENCE:g}: {decides} decides how the body turns.")


def _prior_evidence(branches: dict | None) -> dict | None:
    e = (branches or {}).get("prior_evidence")
    if e is None:
        return None
    # (tau is inf when the features determine no correction: JSON has no inf.)
    return {"tau": e["tau"] if math.isfinite(e["tau"]) else None, "gamma": e["gamma"],
            "prior_sigma": e["prior_sigma"]}


#: The library's two best clips within this of each other (relative score) make a close choice.
CLOSE_CHOICE = 0.10


def close_choice(choice: Mapping | None) -> str:
    """'' or, where the library's best clip and its best of another kind of motion (a clip whose
    kinds of event differ: a kick's impact, a jump's take-offs; not the best clip's mirror image
    or another kick) fit the video nearly alike, what to check."""
    ranking = [r for r in (choice or {}).get("ranking") or [] if r.get("score") is not None]
    if len(ranking) < 2 or not ranking[0]["score"] > 0:
        return ""
    best = ranking[0]
    other = next((r for r in ranking[1:] if r.get("events") != best.get("events")), None)
    if other is None:
        return ""
    margin = other["score"] / best["score"] - 1.0
    if margin >= CLOSE_CHOICE:
        return ""
    return (f"the library's best clip and its best of another kind of motion fit the video nearly alike "
            f"({best['clip']} {best['score']:.3g}, {other['clip']} {other['score']:.3g}: {margin:.0%} "
            "apart); check the choice, or give --reference")


def _looped(inputs: Mapping) -> dict | None:
    """What was looped of the reference (report.json's inputs): hand keytimes' reference_looped,
    else the alignment's reference_choice.looped; None where nothing was."""
    choice = inputs.get("reference_choice")
    return inputs.get("reference_looped") or (choice.get("looped") if isinstance(choice, dict) else None)


def _reference_lines(inputs: object) -> list[str]:
    """report.md's lines on the reference: its file and part, and how the library chose it."""
    if not isinstance(inputs, dict) or not inputs.get("reference"):
        return []
    part = inputs.get("reference_range") or [None, None]
    where = f" {part[0]:.3f}-{part[1]:.3f} s" if None not in part else ""
    mirrored = " (its mirror image)" if inputs.get("reference_mirrored") else ""
    choice = inputs.get("reference_choice")
    of_loop = " of the clip looped (below)" if _looped(inputs) and where else ""
    lines = [f"Reference: {inputs['reference']}{where}{of_loop}{mirrored}"]
    if isinstance(choice, dict):
        score = f"alignment score {choice.get('score', float('nan')):.3g}"
        window = choice.get("window_s")
        if window and None not in window:
            # (The alignment's span, which the command prints; the part above is in whole frames.)
            score = f"the video matched to its {window[0]:.3f}-{window[1]:.3f} s, {score}"
        if "ranking" not in choice:
            # (--reference without --keytimes: the clip given, its part found by the alignment.)
            lines.append(f"Part found by aligning the clip to the video: {score}; keytimes carried over.")
            return lines
        ranking = [r for r in choice.get("ranking") or [] if r.get("score") is not None]
        nxt = f"; the next best {ranking[1]['clip']} {ranking[1]['score']:.3g}" if len(ranking) > 1 else ""
        lines.append(f"Chosen from the library: {choice.get('clip')}, {score}{nxt}.")
        close = close_choice(choice)
        if close:
            lines.append(f"A close choice: {close}.")
    return lines


def _report_md(report: dict, result: Reconstruction) -> str:
    lines = ["# Reconstruction report", "",
             f"Video: {report['video']['frames']} frames at {report['video']['fps']:g} fps "
             f"({report['video']['duration_s']:.3f} s); output {report['output']['frames']} frames at "
             f"{report['output']['fps']:.6g} fps.",
             "Focal length: " + ("weak perspective" if report["focal_length"] is None
                                 else f"{report['focal_length']:.4g} (normalised units)"),
             *_reference_lines(report.get("inputs")),
             "", "Eq. 13 error e(t) per video frame (normalised image units squared), as the paper's Table "
                 "2:", "",
             result.report(), ""]
    held = result.held_note()
    if held:
        lines += [held, ""]
    inputs = report.get("inputs") if isinstance(report.get("inputs"), dict) else {}
    looped = _looped(inputs)
    if looped:
        from .align import loop_words

        s0, s1 = looped.get("part_s") or (inputs.get("reference_choice") or {}).get("window_s")
        lines += [f"The reference repeats: the reference is the part {s0:.3f}-{s1:.3f} s "
                  f"{loop_words(looped)} (a period of {looped['period_s']:.2f} s), for the video's "
                  "motion.", ""]
    feet = report["root"]["feet"]
    if feet:
        lines.append("Stance feet (contact point during each contact): " + "; ".join(
            f"{name} slides at most {v['max_slide_m'] * 1000:.1f} mm, at most {v['max_below_m'] * 1000:.1f} "
            "mm below its ground height" for name, v in feet.items()))
    if report["root"]["flights"]:
        lines.append("Flights (ballistic centre of gravity): " + ", ".join(
            f"{a:.3f}-{b:.3f} s" for a, b in report["root"]["flights"]))
    phys = report.get("physics")
    if phys:
        faults = (report.get("clip_solve") or {}).get("faults")
        if faults:
            lines += ["", "Detector faults mended: legs swapped back in video frames "
                          f"{faults['swapped_frames'] or 'none'}; {len(faults['outliers'])} outlier features "
                          "dropped."]
        shifts = (report.get("clip_solve") or {}).get("retime_max_shift_s")
        if shifts:
            lines += ["", "Timewarp refined by the whole-clip solve (largest shift of the reference per "
                          "keytime group): " + ", ".join(f"{name or 'joints of no group'} {v * 1000:.0f} ms"
                                                 for name, v in shifts.items()) + "."]
        props = (report.get("clip_solve") or {}).get("proportions")
        evidence = (report.get("clip_solve") or {}).get("proportion_evidence")
        if props:
            lines += ["", "The actor's proportions (segment length / the reference skeleton's; "
                          "motion.bvh's skeleton): "
                          + ", ".join(f"{name} {v:.3f}" for name, v in props.items())
                          + f" (evidence {evidence:.1f} >= {PROPORTION_EVIDENCE:g})."]
        elif evidence is not None:
            lines += ["", "The actor's proportions: the reference skeleton's, held (freeing them lowered the "
                          f"whole-clip objective by {evidence:.1f}, less than the {PROPORTION_EVIDENCE:g} "
                          "asked for)."]
        prior = (report.get("clip_solve") or {}).get("prior_evidence")
        if prior and prior["tau"] is not None and prior["tau"] < PRIOR_TAU:
            lines += ["", f"The reference is close to the video's motion (the clip's corrections spread "
                          f"{prior['tau']:.3f} rad per DOF, below the usual {PRIOR_TAU:g}): the prior was "
                          f"tightened to {prior['prior_sigma']:.3f} rad."]
        steady = (report.get("clip_solve") or {}).get("steady_camera")
        if steady is not None:
            lines += ["", _camera_line(steady)]
        lines += ["", "Physical checks: " + result.physics.summary() + ".",
                  "Implausible: " + ("; ".join(phys["flags"]) if phys["flags"] else "nothing flagged") + "."]
    started = result.clip is not None and result.solution.focal_length != result.focal_length
    lines += ["", "Time per stage: "
                  + ", ".join(f"{k} {v * 1000:.1f} ms" for k, v in report["timings_s"].items()),
              "", "Per-frame solve (each frame alone, before the whole-clip solve and the smoothing; the "
                  "table's 'reconstructed' row is after both, hence another maximum"
                  + ("; its focal length is where the whole-clip solve started from, the result's is the one "
                     "at the top" if started else "") + "): "
                  f"{report['solver']}", ""]
    return "\n".join(lines)


#: errors.png's colours (BGR) per row of the table (any other row is drawn green).
_ROW_COLOURS = {"original": (160, 160, 160), "timewarped": (40, 140, 240), "reconstructed": (180, 90, 20)}


def _errors_png(result: Reconstruction, features: Features, path: Path,
                size: tuple[int, int] = (800, 400)) -> None:
    """e(t) per video frame on a log axis, one line per row of the table, drawn with OpenCV
    (matplotlib's import and layout took most of a reconstruct process's time)."""
    import cv2

    w, h = size
    left, right, top, bottom = 78, 16, 36, 46
    img = np.full((h, w, 3), 255, np.uint8)
    t = np.asarray(features.times, dtype=float)
    rows = {name: np.log10(np.maximum(np.asarray(e, dtype=float), 1e-12))
            for name, e in result.errors.items()}
    values = np.concatenate([v[np.isfinite(v)] for v in rows.values()]) if rows else np.zeros(1)
    lo, hi = np.floor(values.min()), np.ceil(values.max())
    hi = hi if hi > lo else lo + 1.0
    t0, t1 = (float(t[0]), float(t[-1])) if len(t) > 1 and t[-1] > t[0] else (0.0, 1.0)

    def xy(tt, v):
        x = left + (np.asarray(tt) - t0) / (t1 - t0) * (w - left - right)
        y = top + (hi - np.asarray(v)) / (hi - lo) * (h - top - bottom)
        return np.stack([x, y], axis=-1)

    font, grey, black = cv2.FONT_HERSHEY_SIMPLEX, (225, 225, 225), (0, 0, 0)
    for d in range(int(lo), int(hi) + 1):  # decades, with their minor lines
        (x0, y0), (x1, _) = xy([t0, t1], [d, d])
        cv2.line(img, (int(x0), int(y0)), (int(x1), int(y0)), (200, 200, 200), 1)
        cv2.putText(img, f"1e{d}", (8, int(y0) + 4), font, 0.4, black, 1, cv2.LINE_AA)
        for m in range(2, 10):
            if d + np.log10(m) < hi:
                ym = int(xy([t0], [d + np.log10(m)])[0, 1])
                cv2.line(img, (left, ym), (w - right, ym), grey, 1)
    for k in range(6):  # time ticks
        tk = t0 + k * (t1 - t0) / 5
        x = int(xy([tk], [lo])[0, 0])
        cv2.line(img, (x, h - bottom), (x, h - bottom + 4), black, 1)
        cv2.putText(img, f"{tk:.2f}", (x - 14, h - bottom + 18), font, 0.4, black, 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), black, 1)
    for n, (name, v) in enumerate(rows.items()):
        colour = _ROW_COLOURS.get(name, (60, 160, 60))
        pts = xy(t[: len(v)], v)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) > 1:
            cv2.polylines(img, [np.round(pts).astype(np.int32)], False, colour, 2, cv2.LINE_AA)
        ly = top + 16 + 16 * n  # the legend, top right
        cv2.line(img, (w - right - 150, ly), (w - right - 126, ly), colour, 2, cv2.LINE_AA)
        cv2.putText(img, name, (w - right - 120, ly + 4), font, 0.42, black, 1, cv2.LINE_AA)
    cv2.putText(img, "Fit to the 2D features per video frame: e(t), eq. 13 (normalised units^2)", (left, 22),
                font, 0.5, black, 1, cv2.LINE_AA)
    cv2.putText(img, "video time (s)", (w // 2 - 50, h - 8), font, 0.45, black, 1, cv2.LINE_AA)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"could not write {path}")


def _overlay_png(result: Reconstruction, features: Features, path: Path, tiles: int = 6) -> None:
    import cv2

    from .render import draw_skeleton

    motion = result.motion
    s = motion.skeleton
    kin = _core.Kinematics(s)
    names = list(features.point_names)
    # Tiles: frames spread over the video among those with features.
    with_features = np.nonzero(np.any(features.confidences > 0, axis=1))[0]
    picks = np.unique(np.linspace(0, len(with_features) - 1, tiles).round().astype(int))
    frames = with_features[picks]
    # Every tile shows the same window of the image: the features' extent over the chosen
    # frames with a margin (the actor is a small part of a wide frame).
    feat_all = features.to_pixels(features.points[frames])
    ok = np.isfinite(feat_all).all(axis=-1)
    lo, hi = feat_all[ok].min(axis=0), feat_all[ok].max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float((hi - lo).max()) * 0.6, 20.0)
    tile_w = tile_h = 320
    scale = tile_w / (2.0 * half)
    origin = centre - half
    sheet = np.full((tile_h * math.ceil(len(frames) / 3), tile_w * 3, 3), 255, np.uint8)
    for n, k in enumerate(frames):
        t = min(k / features.fps, motion.duration)
        _, rot = motion.sample(np.array([t]))
        p = kin.forward(np.zeros(3), rot[0])  # every skeleton point, root-relative
        c = result.cameras[k]
        uv = _core.project(p, c[:3], float(c[3]), c[4:6], result.focal_length)
        recon_px = (features.to_pixels(uv) - origin) * scale
        feat_px = (features.to_pixels(features.points[k]) - origin) * scale
        tile = np.full((tile_h, tile_w, 3), 255, np.uint8)
        draw_skeleton(tile, dict(zip(s.point_names, recon_px)), (200, 90, 30))
        for i in range(len(names)):
            if features.confidences[k, i] > 0 and np.all(np.isfinite(feat_px[i])):
                cv2.circle(tile, tuple(int(v) for v in feat_px[i]), 4, (30, 30, 220), -1, cv2.LINE_AA)
        cv2.putText(tile, f"frame {k}  t={k / features.fps:.2f}s", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (0, 0, 0), 1, cv2.LINE_AA)
        cv2.rectangle(tile, (0, 0), (tile_w - 1, tile_h - 1), (180, 180, 180), 1)
        r, col = divmod(n, 3)
        sheet[r * tile_h:(r + 1) * tile_h, col * tile_w:(col + 1) * tile_w] = tile
    cv2.putText(sheet, "red: 2D features   blue: reconstruction projected", (8, sheet.shape[0] - 8),
                cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    if not cv2.imwrite(str(path), sheet):
        raise OSError(f"could not write {path}")


def check_output_dir(out_dir: str | os.PathLike, names: Sequence[str] = OUTPUT_FILES) -> None:
    """Raise (before any work) unless a result folder can be switched in at ``out_dir``
    (``_swap.check_target``): it is a folder or does not exist yet, not a mount point, holds
    files only (``names`` as regular files), and its parent is writable."""
    check_target(Path(out_dir), tuple(names))


def write_outputs(result: Reconstruction, features: Features, out_dir: str | os.PathLike,
                  inputs: Mapping[str, object], bvh_unit: str | float = "file",
                  extra: Mapping[str, str] | None = None, figures: bool = True) -> dict[str, Path]:
    """Write the six output files as the folder ``out_dir``, whole (``_swap``: built beside it,
    switched in by renames; the previous result stays until the new one is complete; files
    derived from it, DERIVED_FILES, do not survive). ``extra``: more files (name -> text) of
    the result, e.g. the demo's inputs. ``figures``: False leaves out FIGURE_FILES (an old
    result's do not survive either). Returns the paths written."""
    out = Path(out_dir)
    own = OUTPUT_FILES + tuple(extra or ())
    try:
        with result_folder(out, own, DERIVED_FILES) as t:
            save_bvh(result.motion, t / "motion.bvh", unit=bvh_unit)
            (t / "cameras.json").write_text(json.dumps(_cameras_json(result, features), indent=1) + "\n")
            report = _report(result, features, inputs)
            (t / "report.json").write_text(json.dumps(report, indent=1) + "\n")
            (t / "report.md").write_text(_report_md(report, result))
            if figures:
                _errors_png(result, features, t / "errors.png")
                _overlay_png(result, features, t / "overlay.png")
            for name, text in (extra or {}).items():
                (t / name).write_text(text)
    except OSError as e:  # e.g. the disk full: the staging folder is gone, the previous result stays
        raise MotionreconError(f"--out {out}: could not write the result ({e.strerror or e}); any previous "
                               "result there is unchanged") from None
    return {name: out / name for name in OUTPUT_FILES if figures or name not in FIGURE_FILES}

