"""Small clips in the layouts of other motion libraries, made from a CMU clip.

Each is the CMU clip's motion, unchanged, on its bones under the names a shipped skeleton
profile gives (Mixamo's mixamorig:..., Bandai-Namco's UpperLeg_L, LAFAN1's LeftToe, ...), in the
layout's unit and channels: centimetres, and for Bandai-Namco and LAFAN1 position channels on
every joint that repeat its OFFSET, as those datasets write them; LAFAN1's with its rest pose's
bones along x. A CMU joint the profile does
not name keeps its name with the layout's prefix (Mixamo's, or x_ for a bone the layout lacks);
a point the profile names as a joint where CMU has an End Site (Mixamo's HeadTop_End,
LeftToe_End) becomes a joint without channels. These are not files from those datasets: their
names, units and channel layouts are.
"""

from __future__ import annotations

import json

import numpy as np

import motionrecon as mr
from motionrecon import _core
from motionrecon.profiles import SkeletonProfile

# Per layout: the prefix of a bone the profile does not name, and whether it is in centimetres.
LAYOUTS = {"mixamo": ("mixamorig:", True), "bandai_namco": ("x_", True), "lafan1": ("x_", True),
           "cmu": ("", False)}


def _rig_names(skeleton: mr.Skeleton, profile: SkeletonProfile, prefix: str) -> dict[str, str]:
    """CMU point -> the layout's name: the profile's (the first CMU name to claim a rig name
    gets it), else the layout's prefix and the CMU name."""
    out: dict[str, str] = {}
    claimed = set()
    for cmu, rig in profile.names.items():
        if rig and rig not in claimed and cmu in skeleton.point_names:
            out[cmu] = rig
            claimed.add(rig)
    for p in skeleton.point_names:
        if p not in out:
            name = prefix + p
            while name in claimed:
                name += "_"
            out[p] = name
            claimed.add(name)
    return out


def layout_motion(motion: mr.Motion, profile: SkeletonProfile) -> mr.Motion:
    """``motion`` (CMU skeleton) with its points renamed as ``profile`` names them."""
    prefix, _ = LAYOUTS[profile.name]
    s = motion.skeleton
    rig = _rig_names(s, profile, prefix)
    names = [rig[n] for n in s.joint_names]
    parents = list(s.parents)
    offsets = list(s.offsets)
    channels = [list(c) for c in s.channels]
    e_names, e_parents, e_offsets = [], [], []
    extra = 0
    for name, parent, offset in zip(s.end_site_names, s.end_site_parents, s.end_site_offsets):
        natural = names[parent] + "_End"
        if rig[name] == natural:
            e_names.append(natural)
            e_parents.append(parent)
            e_offsets.append(offset)
            continue
        # The layout has a joint there (and an End Site a little further along the bone).
        names.append(rig[name])
        parents.append(int(parent))
        offsets.append(offset)
        channels.append([])
        e_names.append(rig[name] + "_End")
        e_parents.append(len(names) - 1)
        e_offsets.append(0.1 * np.asarray(offset))
        extra += 1
    skeleton = mr.Skeleton(names, parents, np.array(offsets), channels, e_names, e_parents,
                           np.array(e_offsets))
    rotations = motion.rotations
    if extra:
        identity = np.zeros((motion.num_frames, extra, 4))
        identity[..., 0] = 1.0
        rotations = np.concatenate([rotations, identity], axis=1)
    return mr.Motion(skeleton, motion.frame_time, motion.root_positions, rotations)


def _bones_along_x(motion: mr.Motion) -> mr.Motion:
    """The same motion on a skeleton whose rest pose has every joint's first bone along its +x
    (as LAFAN1's files have it: no standing rest pose): each joint's frame turned by a constant
    B_j, its offsets by its parent's B^-1 and its rotations to B_parent^-1 q_j B_j, so that every
    point moves as before."""
    from motionrecon.rotation import quat_exp, quat_multiply

    s = motion.skeleton
    offsets, parents = np.asarray(s.offsets), list(s.parents)
    turn = []
    for j in range(s.num_joints):
        kids = [c for c in range(s.num_joints) if parents[c] == j] or \
            [s.num_joints + e for e, p in enumerate(s.end_site_parents) if p == j]
        d = (offsets[kids[0]] if kids[0] < s.num_joints else s.end_site_offsets[kids[0] - s.num_joints]) \
            if kids else np.array([1.0, 0.0, 0.0])
        d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else np.array([1.0, 0.0, 0.0])
        axis = np.cross([1.0, 0.0, 0.0], d)
        angle = np.arctan2(np.linalg.norm(axis), d[0])
        turn.append(quat_exp(axis / max(np.linalg.norm(axis), 1e-12) * angle))
    turn = np.array(turn)
    inverse = turn * np.array([1.0, -1.0, -1.0, -1.0])
    back = np.array([[1.0, 0.0, 0.0, 0.0]] + [inverse[p] for p in parents[1:]])  # B_parent^-1 per joint
    new_offsets = mr.rotation.quat_rotate(back, offsets)
    new_ends = mr.rotation.quat_rotate(inverse[list(s.end_site_parents)], s.end_site_offsets) \
        if s.num_end_sites else np.zeros((0, 3))
    skeleton = mr.Skeleton(s.joint_names, parents, new_offsets, s.channels, s.end_site_names,
                           list(s.end_site_parents), new_ends)
    f = motion.num_frames
    per_frame = lambda q: np.broadcast_to(q, (f,) + q.shape).copy()  # noqa: E731
    rotations = quat_multiply(quat_multiply(per_frame(back), motion.rotations), per_frame(turn))
    return mr.Motion(skeleton, motion.frame_time, motion.root_positions, rotations)


def _positions_everywhere(text: str) -> str:
    """BVH text with position channels (holding the OFFSET) on every joint with rotations."""
    lines = text.split("\n")
    layout = []  # per joint in file order: (values to insert or None, channel count)
    offset = None
    out = []
    motion_at = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("OFFSET"):
            offset = stripped.split()[1:]
        if stripped.startswith("CHANNELS"):
            parts = stripped.split()
            n = int(parts[1])
            root = not layout
            if not root and n == 3:
                indent = line[:len(line) - len(line.lstrip())]
                line = f"{indent}CHANNELS 6 Xposition Yposition Zposition {' '.join(parts[2:])}"
                layout.append((offset, n))
            else:
                layout.append((None, n))
        out.append(line)
        if stripped == "MOTION":
            motion_at = i
            break
    out += lines[motion_at + 1:motion_at + 3]  # Frames, Frame Time
    for row in lines[motion_at + 3:]:
        if not row.strip():
            out.append(row)
            continue
        values = row.split()
        k = 0
        new = []
        for insert, n in layout:
            if insert is not None:
                new += insert
            new += values[k:k + n]
            k += n
        out.append(" ".join(new))
    return "\n".join(out)


def layout_bvh(motion: mr.Motion, profile: SkeletonProfile) -> str:
    """The layout's BVH text of ``motion`` (CMU skeleton; the CMU layout is its own file)."""
    if profile.name == "cmu":
        return _core.format_bvh(motion, 6, "continuous_root", 0.0)
    m = layout_motion(motion, profile)
    if profile.name == "lafan1":
        m = _bones_along_x(m)
    _, centimetres = LAYOUTS[profile.name]
    text = _core.format_bvh(m, 6, "continuous_root", 0.01 if centimetres else 0.0)
    return _positions_everywhere(text) if profile.name in ("bandai_namco", "lafan1") else text


def run_pipeline(walk: mr.Motion, profile: SkeletonProfile, folder, start: float = 1.0, end: float = 2.0,
                 noise_px: float = 2.0) -> dict:
    """The whole command line on the layout's clip, as a user of that rig would run it: the
    clip's keytimes (keytimes --motion), a synthetic video of its part start..end (synth), the
    reconstruction with that part as the reference (reconstruct) and the overlay. Returns each
    command's exit status and the result's MPJPE over the feature points against the clip."""
    from pathlib import Path

    from motionrecon.cli import main
    from motionrecon.evaluate import evaluate

    folder = Path(folder)
    clip = folder / f"{profile.name}.bvh"
    clip.write_text(layout_bvh(walk, profile))
    video, out = folder / "video", folder / "out"
    status = {
        "keytimes": main(["keytimes", "--motion", str(clip), "--out",
                          str(clip.with_suffix(".keytimes.json"))]),
        "synth": main(["synth", "--motion", str(clip), "--start", str(start), "--end", str(end), "--fps",
                       "25", "--noise-px", str(noise_px), "--out", str(video)]),
    }
    status["reconstruct"] = main(["reconstruct", "--reference", str(clip), "--features",
                                  str(video / "features.json"), "--keytimes", str(video / "keytimes.json"),
                                  "--reference-range", f"{start}:{end}", "--focal", "2", "--no-figures",
                                  "--quiet", "--out", str(out)])
    status["overlay"] = main(["overlay", "--result", str(out), "--out", str(out / "overlay.avi"), "--quiet"])
    result, _ = mr.profiles.load_rig(out / "motion.bvh")
    truth, _ = mr.profiles.load_rig(clip)  # (LAFAN1's clip has no height to infer its unit from)
    feats = mr.load_features(video / "features.json", truth.skeleton)
    keys = mr.load_keytimes(video / "keytimes.json", truth.skeleton)
    e = evaluate(result, truth, start, list(feats.point_names), keys, feet=profile.feet)
    report = json.loads((out / "report.json").read_text())
    return {"status": status, "mpjpe_mm": e.mpjpe_features_mm, "pa_mpjpe_mm": e.pa_mpjpe_features_mm,
            "joints": result.skeleton.joint_names, "dofs": report["output"]["dofs"],  # the solve's
            "frames": int(result.num_frames)}
