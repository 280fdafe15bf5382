"""The ``motionrecon`` command-line tool.

    motionrecon demo                      reconstruct a shipped kick from another kick's features
    motionrecon detect VIDEO --out F.json MediaPipe Pose on a video (the detect extra)
    motionrecon reconstruct --library DIR --features F.json --out DIR [--bvh-unit cm]
    motionrecon reconstruct --reference R.bvh --features F.json --keytimes K.json --out DIR
    motionrecon batch JOBS.csv --out DIR  many reconstructions on Dask (the batch extra; docs/batch.md)
    motionrecon overlay --result DIR --video V.mp4    the result drawn on the video
    motionrecon view DIR                  a 3D stick figure of the result
    motionrecon keytimes --features F.json --library DIR --out K.json    the video's keytimes, for review
    motionrecon library index DIR | rank --library DIR --features F.json
    motionrecon synth --motion B.bvh --out DIR   features + keytimes of a synthetic video of a clip
    motionrecon import --format openpose DIR --fps 30 --image-size 1920x1080 --out F.json
    motionrecon info CLIP.bvh             a clip's skeleton, DOF map and forward-kinematics numbers
    motionrecon profile init CLIP.bvh --out P.json | check CLIP.bvh   a rig's skeleton profile

Every command checks its inputs before it writes anything; on bad input it prints one line
naming the file, the place and the fix, and exits with status 1 (docs/cli.md). SIGINT and
SIGTERM end it with 130 and 143 after removing its temporary files; anything else that goes
wrong is one line saying it is an internal error and where its traceback was saved (70).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
import time

from .errors import MotionreconError

PROFILE_HELP = ("a skeleton profile: a shipped one (cmu, mixamo, bandai_namco, lafan1) or a profile file "
                "(docs/skeletons.md); default: the shipped one the joint names fit")

# numpy, the C++ core and the drawing libraries are imported by the commands that need them:
# `motionrecon --help` and argument errors come back at Python's start-up speed.

def _info(args: argparse.Namespace) -> int:
    import numpy as np

    from .kinematics import centre_of_mass, forward_kinematics
    from .profiles import load_rig

    # (With the shipped profile its names fit: the DOF and masses the commands use.)
    motion, profile = load_rig(args.clip, "auto" if args.scale is None else args.scale)
    frame = args.frame if args.frame is not None else min(1, motion.num_frames - 1)
    if not 0 <= frame < motion.num_frames:  # before anything is printed
        raise MotionreconError(f"--frame {frame} is outside 0..{motion.num_frames - 1}")
    s = motion.skeleton
    out = sys.stdout
    out.write(f"clip      {args.clip}\n")
    out.write(
        f"frames    {motion.num_frames} at {motion.fps:.4f} fps "
        f"(frame time {motion.frame_time:.7g} s), duration {motion.duration:.3f} s\n"
    )
    out.write(f"unit      {s.file_unit:g} m per file unit{' (CMU skeleton)' if s.is_cmu else ''}\n")
    if s.file_z_up:
        out.write("up axis   Z in the file (its rest pose stands along z): turned Y-up on reading, "
                  "written back Z-up\n")
    out.write(f"skeleton  {s.num_joints} joints, {s.num_end_sites} End Sites, {s.num_points} points\n")
    if profile is not None:
        out.write(f"profile   {profile.name} (the shipped skeleton profile its joint names fit)\n")
    else:
        out.write("profile   none of the shipped ones fits: 'motionrecon profile init' writes one "
                  "(docs/skeletons.md)\n")
    dm = s.dof_map
    dofs = dm.joint_dofs
    depth = [0] * s.num_joints
    for j, p in enumerate(s.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    for j, name in enumerate(s.joint_names):
        length = float(np.linalg.norm(s.offsets[j]))
        dof = f"{dofs[j]} DOF" if dofs[j] else ""
        if j == 0 and dm.root_translation:
            dof = f"{dofs[j]} + 3 translation DOF"
        # (Names indent by depth; a deep chain's names only shift the columns right.)
        out.write(f"  {'  ' * depth[j]}{name:<{max(24 - 2 * depth[j], 1)}} offset {length:6.3f} m  {dof}\n")
    out.write(f"DOF map   {dm.num_dofs} DOF in all\n")

    positions = forward_kinematics(motion)
    names = s.point_names
    p = positions[frame]
    out.write(f"forward kinematics at frame {frame} (t = {frame * motion.frame_time:.4f} s), metres, Y up\n")
    for e in range(s.num_end_sites):
        i = s.num_joints + e
        out.write(f"  {names[i]:<22} {p[i, 0]:8.4f} {p[i, 1]:8.4f} {p[i, 2]:8.4f}\n")
    height = p[:, 1].max() - p[:, 1].min()
    out.write(f"  extent in y (lowest to highest point): {height:.3f} m\n")
    if s.segment_masses:
        com = centre_of_mass(motion.slice(frame, frame + 1))[0]
        out.write(f"  centre of mass: {com[0]:.4f} {com[1]:.4f} {com[2]:.4f}\n")
    travel = np.linalg.norm(positions[-1, 0, [0, 2]] - positions[0, 0, [0, 2]])
    out.write(f"root travel over the clip (ground plane): {travel:.3f} m\n")
    return 0



def _parse_range(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise MotionreconError(f"--reference-range {text!r}: expected START:END in seconds, e.g. "
                               "4.2:5.7") from None
    if not (0.0 <= a < b):
        raise MotionreconError(f"--reference-range {text!r}: need 0 <= START < END")
    return a, b


def _parse_focal(text: str) -> float | None:
    if text == "auto":
        return None
    if text in ("inf", "weak"):
        return math.inf
    try:
        f = float(text)
    except ValueError:
        raise MotionreconError(f"--focal {text!r}: expected a number > 0 (normalised units), 'inf' or "
                               "'auto'") from None
    if not f > 0:
        raise MotionreconError(f"--focal {text!r}: must be > 0")
    return f


class _Progress:
    """Stage lines on stderr (a bar on a terminal); silent with --quiet."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.total, self.done, self.quiet = total, 0, quiet
        self.tty = sys.stderr.isatty()
        self.start = time.perf_counter()

    def step(self, what: str) -> None:
        self.done += 1
        if self.quiet:
            return
        bar = "#" * (20 * self.done // self.total)
        line = f"[{bar:<20}] {self.done}/{self.total} {what} ({time.perf_counter() - self.start:.2f} s)"
        if self.tty:
            sys.stderr.write("\r" + line.ljust(72) + ("\n" if self.done == self.total else ""))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


def _options(args: argparse.Namespace):
    """The ReconstructOptions of the command line, checked (before anything is read or written)."""
    from .bvh import load_bvh
    from .reconstruct import ReconstructOptions

    actor = load_bvh(args.actor).skeleton if args.actor else None
    extra = {}
    if getattr(args, "feet", None):
        from .keytimes import load_feet

        extra["feet"] = load_feet(args.feet)
    options = ReconstructOptions(knot_spacing=args.knot_spacing, focal_length=_parse_focal(args.focal),
                                 num_threads=args.threads, prior_weight=args.prior_weight, loss=args.loss,
                                 output_fps=args.output_fps, actor_scale=args.actor_scale, actor=actor,
                                 root=args.root, proportions=getattr(args, "proportions", "estimate"),
                                 camera=getattr(args, "camera", "auto"), **extra)
    options.validate()
    return options


def _choice(name: str, path: str, alignment, ranked=None, mirrored: bool = False) -> dict:
    """What the automatic choice of the reference part and the keytimes picked, for the report."""
    out = {"clip": name, "file": os.path.abspath(path), "window_s": [alignment.start, alignment.end],
           "score": alignment.score, "keytimes": "estimated", "dropped_groups": list(alignment.dropped),
           "mirrored": mirrored, "looped": alignment.loop_info()}
    if ranked is not None:
        out["ranking"] = [{"clip": r.clip.name, "mirrored": r.clip.mirrored,
                           "events": sorted({e for g in r.clip.keytimes.groups.values() for e in g.events}),
                           "score": None if r.alignment is None else r.score,
                           "window_s": None if r.alignment is None else [r.alignment.start, r.alignment.end],
                           "reason": r.reason or None} for r in ranked]
    return out


def _loop_for_events(reference, ref_keys, video_keys, duration: float):
    """(reference, its keytimes, None) as they are where the keytimes pair; where they do not,
    a group of the video's has more events than the reference's and the reference repeats, its
    looped part with the video's events (motionrecon.cycle.loop_to_events) and what was looped.
    Otherwise as they are: reconstruct's check then says what differs (and hints at a mirror)."""
    from .errors import InvalidArgumentError
    from .keytimes import check_keytime_pair, more_events

    try:
        check_keytime_pair(ref_keys, video_keys)
        return reference, ref_keys, None
    except InvalidArgumentError:
        pass
    if not more_events(ref_keys, video_keys):
        return reference, ref_keys, None
    from .cycle import loop_to_events

    fitted = loop_to_events(reference, ref_keys, video_keys, duration)
    return (reference, ref_keys, None) if fitted is None else fitted


def _side_car(reference_path: str, given: str | None) -> str:
    """The reference's keytime file: ``given`` (--reference-keytimes) or its side-car."""
    from pathlib import Path

    if given:
        return given
    side_car = str(Path(reference_path).with_suffix(".keytimes.json"))
    if not os.path.exists(side_car):
        raise MotionreconError(f"{reference_path}: no keytime side-car {side_car}; give --reference-keytimes")
    return side_car


def _cut(features, args: argparse.Namespace):
    """The features' --start/--end part (seconds into the features file) and its start time."""
    start, end = getattr(args, "start", None), getattr(args, "end", None)
    if start is None and end is None:
        return features, 0.0
    try:
        part = features.window(start or 0.0, end)
    except MotionreconError as e:
        raise MotionreconError(f"--start/--end of {features.source or 'the features'}: {e}") from None
    return part, round((start or 0.0) * features.fps) / features.fps


def _library_features(library, path: str, joint_map):
    """The features file, its points checked against the first clip whose skeleton has them
    (a clip without them is ranked last with the reason)."""
    from .features import load_features

    first_error = None
    for clip in library.clips:
        try:
            return load_features(path, clip.motion.skeleton, joint_map, clip.profile)
        except MotionreconError as e:
            first_error = first_error or e
    raise first_error


def check_sources(reference_path: str | None, keytimes_path: str | None, args: argparse.Namespace) -> None:
    """The checks of reconstruct's inputs that need no file: one of --reference and --library,
    and what each of them excludes."""
    library_path = getattr(args, "library", None)
    if library_path and reference_path:
        raise MotionreconError("give --reference (one clip) or --library (a folder of clips), not both")
    if not library_path and not reference_path:
        raise MotionreconError("give --reference (a BVH clip) or --library (a folder of BVH clips with "
                               "keytimes)")
    if library_path and args.reference_range:
        raise MotionreconError("--reference-range chooses a part of --reference; with --library the part is "
                               "found")
    if library_path and keytimes_path:
        raise MotionreconError("--keytimes with --library: the library chooses the clip, its part and the "
                               "keytimes together; to use your own keytimes give --reference (and "
                               "--reference-range), or leave --keytimes out")
    if library_path and getattr(args, "mirror_reference", False):
        raise MotionreconError("--mirror-reference mirrors --reference; with --library give --mirrored (the "
                               "mirror image of every clip is ranked beside it)")
    if not library_path and getattr(args, "mirrored", False):
        raise MotionreconError("--mirrored ranks the mirror image of every --library clip; with --reference "
                               "give --mirror-reference")


def reconstruct_folder(reference_path: str | None, features_path: str, keytimes_path: str | None, out: str,
                       args: argparse.Namespace, progress: _Progress | None = None,
                       extra: dict[str, str] | None = None, shown: dict[str, str] | None = None,
                       notes: list[str] | None = None):
    """What ``motionrecon reconstruct`` does, without printing: check the inputs, reconstruct and
    switch the result folder ``out`` in. ``args``: the reconstruct command's options (a
    Namespace as its parser makes); ``progress``: the stage lines (None: silent); ``extra``:
    more files of the result (name -> text, written in the same switch); ``shown``: input
    paths to record in report.json instead of the ones read (real path -> path to show, a
    folder's entries included); ``notes``: a list that gets what the command says on stderr
    besides the result's own notes (a reference looped for the video's keytimes). Returns (the
    Reconstruction, the paths written, the automatic choice of the reference or None)."""
    from pathlib import Path

    from .errors import InvalidArgumentError
    from .features import load_features, load_joint_map
    from .keytimes import clip_part
    from .outputs import check_output_dir, write_outputs
    from .profiles import load_rig_keytimes
    from .reconstruct import check_feet, reconstruct

    library_path = getattr(args, "library", None)
    check_sources(reference_path, keytimes_path, args)
    progress = progress or _Progress(4, True)
    check_output_dir(out, _output_names(extra))
    options = _options(args)
    joint_map = load_joint_map(args.joint_map) if args.joint_map else None
    choice = profile = looped = None
    scale = "auto" if args.scale is None else args.scale
    if library_path:
        from .library import MotionLibrary

        library = MotionLibrary.from_directory(library_path, scale=scale, profile=_given_profile(args))
        if getattr(args, "mirrored", False):
            library = _with_mirrors(library)
        features, cut = _cut(_library_features(library, features_path, joint_map), args)
        ranked = library.rank(features, num_threads=options.num_threads)
        best = ranked[0]
        if best.alignment is None:
            raise MotionreconError(f"{library_path}: no clip fits the video: " + "; ".join(
                f"{r.clip.name}: {r.reason}" for r in ranked))
        reference, ref_keys, a = best.alignment.reference_part(best.clip.motion)
        reference_path = best.clip.path
        profile = best.clip.profile  # (given, or the one its names fit)
        side_car = ("detected (no side-car; 'motionrecon library index' writes it)" if best.clip.detected
                    else os.path.abspath(Path(best.clip.path).with_suffix(".keytimes.json")))
        b = a + reference.duration
        video_keys = best.alignment.keytimes
        choice = _choice(best.clip.name, best.clip.path, best.alignment, ranked, best.clip.mirrored)
        from .outputs import close_choice

        close = close_choice(choice)
        if notes is not None and close:
            notes.append(close)
    else:
        reference, profile = _load_rig(args, reference_path, quiet=getattr(args, "quiet", False))
        joint_map = _rig_joint_map(features_path, reference, profile, joint_map)
        side_car = os.path.abspath(_side_car(reference_path, args.reference_keytimes))
        ref_keys = load_rig_keytimes(side_car, reference.skeleton, profile)
        a, b = 0.0, reference.duration
        if args.reference_range:
            try:
                part = clip_part(reference, ref_keys, *_parse_range(args.reference_range))
            except InvalidArgumentError as e:
                raise MotionreconError(f"--reference-range {args.reference_range}: {reference_path}: "
                                       f"{e}") from None
            reference, ref_keys, a, b = part.motion, part.keytimes, part.start, part.end
        if getattr(args, "mirror_reference", False):
            from .mirror import mirror_keytimes, mirror_motion

            try:
                reference, ref_keys = mirror_motion(reference), mirror_keytimes(ref_keys)
            except InvalidArgumentError as e:
                raise MotionreconError(f"--mirror-reference: {reference_path}: {e}") from None
        ref_keys.validate(reference.skeleton, reference.duration)
        features, cut = _cut(load_features(features_path, reference.skeleton, joint_map, profile), args)
        if keytimes_path is None:
            # No video keytimes: the video's part of the reference and its keytimes, found.
            from .align import align_reference

            alignment = align_reference(reference, ref_keys, features, num_threads=options.num_threads,
                                        profile=profile)
            reference, ref_keys, first = alignment.reference_part(reference)
            video_keys = alignment.keytimes
            choice = _choice(Path(reference_path).stem, reference_path, alignment,
                             mirrored=bool(getattr(args, "mirror_reference", False)))
            # In the reference file's seconds, as with the library (a: where --reference-range
            # starts; a looped part's continue past the cycle's end).
            choice["window_s"] = [a + t for t in choice["window_s"]]
            if choice["looped"]:
                cycle = [a + t for t in choice["looped"]["cycle_s"]]
                choice["looped"] = {**choice["looped"], "cycle_s": cycle}
            a, b = a + first, a + first + reference.duration
    if profile is not None and not profile.identity:
        from dataclasses import replace

        options = replace(options, profile=profile)  # its names for the virtual points
        if not getattr(args, "feet", None):
            options = replace(options, feet=profile.feet)  # the rig's feet
    if keytimes_path is not None:
        video_keys = load_rig_keytimes(keytimes_path, reference.skeleton, profile)
        if cut or getattr(args, "end", None) is not None:
            # The keytimes are seconds into the features file, as the features: cut them the same.
            whole = video_keys
            video_keys = video_keys.window(cut, cut + features.duration + 1e-9)
            lost = [n for n, g in whole.groups.items() if g.times and not video_keys.groups[n].times]
            if lost:
                times = [t for g in whole.groups.values() for t in g.times]
                span = f"{cut:.3f}-{cut + features.duration:.3f} s"
                if any(g.times for g in video_keys.groups.values()) or not cut > 0:
                    raise MotionreconError(
                        f"--keytimes {keytimes_path}: the part of the features --start/--end keep ({span}) "
                        f"holds no event of {lost}; keep a longer part, or give keytimes without those "
                        "groups")
                raise MotionreconError(
                    f"--keytimes {keytimes_path}: its events ({min(times):.3f}-{max(times):.3f} s) all lie "
                    f"outside the part of the features --start/--end keep ({span}); keytimes are seconds "
                    f"into the features file, as --start and --end are: shift them by {cut:.3f} s, or leave "
                    "out --start/--end if they were marked on the part")
        video_keys.validate(reference.skeleton, features.duration)
        reference, ref_keys, looped = _loop_for_events(reference, ref_keys, video_keys, features.duration)
        if looped is not None:
            # In the reference file's seconds (a: where --reference-range starts), the part's of
            # the file looped.
            looped = {**looped, "cycle_s": [a + t for t in looped["cycle_s"]],
                      "part_s": [a + t for t in looped["part_s"]]}
            a, b = looped["part_s"]
            from .align import loop_words

            if notes is not None:
                part = f"{looped['part_s'][0]:.3f}-{looped['part_s'][1]:.3f} s"
                notes.append(f"the video's keytimes mark more events than the reference's: the reference is "
                             f"the part {part} {loop_words(looped)} ({reference_path}), which has the "
                             "video's events (report.json: inputs.reference_looped)")
    if options.root == "contacts":
        try:
            check_feet(reference.skeleton, options.feet, video_keys)
        except InvalidArgumentError as e:
            raise MotionreconError(f"{reference_path}: {e}") from None
    progress.step("inputs checked")
    if choice is not None:
        # Carried keytimes follow the alignment's path to both ends: the rule against keytimes
        # that mark only part of the clips is for keytimes marked by hand, and the matched
        # part's ends are the video's (the timewarp's ends scaled, not at the marked pace).
        from dataclasses import replace

        options = replace(options, check_coverage=False, warp_ends="scale")
    try:
        result = reconstruct(reference, features, ref_keys, video_keys, options)
    except InvalidArgumentError as e:
        from .keytimes import paired_groups

        ours, theirs = paired_groups(ref_keys, video_keys)
        fewer = all(n in ours.groups and len(g.events) <= len(ours.groups[n].events)
                    for n, g in theirs.groups.items())
        if (keytimes_path is None or choice is not None or args.reference_range or looped is not None
                or "both sides must list the same events" not in str(e)
                or "left and right exchanged" in str(e) or not fewer):
            raise
        raise MotionreconError(f"{e}; give --reference-range A:B, a part of {reference_path} with the "
                               "video's events, or leave out --keytimes to have the part and the keytimes "
                               "found by aligning the reference to the features") from None
    progress.step("reconstructed")
    absolute = os.path.abspath
    inputs = {"reference": absolute(reference_path), "reference_range": [a, b],
              "reference_keytimes": side_car,
              "features": absolute(features_path),
              "keytimes": absolute(keytimes_path) if keytimes_path else "estimated from the features",
              "features_window_s": [cut, cut + features.duration],
              "knot_spacing": args.knot_spacing, "focal": args.focal, "actor": args.actor,
              "actor_scale": args.actor_scale, "proportions": getattr(args, "proportions", "estimate"),
              "camera": getattr(args, "camera", "auto"),
              "reference_mirrored": bool(getattr(args, "mirror_reference", False)
                                         or (choice is not None and choice.get("mirrored", False)))}
    if profile is not None and not profile.identity:  # (overlay and view draw the rig through it)
        inputs["profile"] = os.path.abspath(profile.source) if profile.source else profile.name
    if looped is not None:
        inputs["reference_looped"] = looped
    if choice is not None:
        inputs["reference_choice"] = choice
        inputs["video_keytimes"] = video_keys.to_dict()
    if shown:
        inputs = _shown(inputs, shown)
    paths = write_outputs(result, features, out, inputs, bvh_unit=args.bvh_unit, extra=extra,
                          figures=not args.no_figures)
    progress.step("outputs written")
    progress.step("done")
    return result, paths, (_shown(choice, shown) if shown and choice else choice)


def _output_names(extra: dict[str, str] | None) -> tuple[str, ...]:
    from .outputs import OUTPUT_FILES

    return OUTPUT_FILES + tuple(extra or ())


def _shown(value, shown: dict[str, str]):
    """``value`` (report.json's inputs) with every path under a key of ``shown`` replaced."""
    if isinstance(value, dict):
        return {k: _shown(v, shown) for k, v in value.items()}
    if isinstance(value, list):
        return [_shown(v, shown) for v in value]
    if isinstance(value, str):
        for real, show in shown.items():
            if value == real:
                return show
            if value.startswith(real + os.sep):
                return show + value[len(real):]
    return value


def _run_reconstruct(reference_path: str | None, features_path: str, keytimes_path: str | None, out: str,
                     args: argparse.Namespace) -> int:
    notes: list[str] = []
    result, paths, choice = reconstruct_folder(reference_path, features_path, keytimes_path, out, args,
                                               _Progress(4, args.quiet), notes=notes)
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    if choice is not None:
        from .align import loop_words

        loop = loop_words(choice.get("looped"))
        print(f"reference: {choice['clip']} {choice['window_s'][0]:.3f}-{choice['window_s'][1]:.3f} s"
              f"{' ' + loop if loop else ''} "
              f"(alignment score {choice['score']:.3g}); video keytimes {choice['keytimes']}")
    print(result.report())
    held = result.held_note()
    for note in notes + ([held] if held else []):
        print(f"note: {note}", file=sys.stderr)
    return 0


def _library(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .features import load_joint_map
    from .library import MotionLibrary

    folder = args.dir if args.library_command == "index" else args.library
    library = MotionLibrary.from_directory(folder, scale="auto" if args.scale is None else args.scale,
                                           profile=_given_profile(args))
    if getattr(args, "mirrored", False):
        library = _with_mirrors(library)
    if args.library_command == "index":
        index = library.index(folder)
        print(f"wrote {Path(folder) / 'library.json'}: {len(index['clips'])} clips")
        for e in index["clips"]:
            events = sum(len(v) for v in e["events"].values())
            made = " (keytimes detected and written)" if e["keytimes_detected"] else ""
            cycle = e.get("cycle_s")
            span = 0.0 if cycle is None else cycle[1] - cycle[0]
            repeats = ("" if cycle is None else f"; a step every {span:.2f} s, mirrored in turn"
                       if e.get("cycle_mirrored") else f"; repeats every {span:.2f} s")
            print(f"  {e['name']}: {e['duration_s']:.2f} s at {e['fps']:.0f} fps, {events} events{made}"
                  f"{repeats}")
        return 0
    if args.top < 1:
        raise MotionreconError(f"--top {args.top}: list at least 1 clip")
    joint_map = load_joint_map(args.joint_map) if args.joint_map else None
    features = _library_features(library, args.features, joint_map)
    ranked = library.rank(features, num_threads=args.threads)
    print(f"{len(ranked)} clips against {args.features} ({features.num_frames} frames, "
          f"{features.duration:.2f} s); score = mean eq. 13 per feature along the alignment (lower is "
          "better)")
    for i, r in enumerate(ranked[:args.top], 1):
        if r.alignment is None:
            print(f"{i:3d}. {r.clip.name}: not aligned: {r.reason}")
            continue
        events = sum(len(g.times) for g in r.alignment.keytimes.groups.values())
        loop = r.alignment.loop_note()
        print(f"{i:3d}. {r.clip.name}: score {r.score:.3g}, part "
              f"{r.alignment.start:.3f}-{r.alignment.end:.3f} s{' ' + loop if loop else ''}, {events} events "
              "carried over")
    if args.out:
        import json

        from ._io import atomic_write_text

        rows = [{"clip": r.clip.name, "file": r.clip.path, "mirrored": r.clip.mirrored,
                 "score": None if r.alignment is None else r.score,
                 "window_s": None if r.alignment is None else [r.alignment.start, r.alignment.end],
                 "looped": None if r.alignment is None else r.alignment.loop_info(),
                 "keytimes": None if r.alignment is None else r.alignment.keytimes.to_dict(),
                 "reason": r.reason or None} for r in ranked]
        atomic_write_text(args.out, json.dumps({"features": os.path.abspath(args.features), "ranking": rows},
                                               indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


def _keytimes(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .align import align_reference
    from .features import load_features, load_joint_map
    from .keytimes import save_keytimes
    from .profiles import load_rig_keytimes

    if args.motion:
        if args.mirrored:
            raise MotionreconError("--mirrored is for --library; --motion detects the clip's own keytimes")
        return _clip_keytimes(args)
    if args.features is None:
        raise MotionreconError("give --features (the video's features) to carry a clip's keytimes over, or "
                               "--motion CLIP.bvh to detect a clip's own")
    if bool(args.library) == bool(args.reference):
        raise MotionreconError("give --reference (a BVH clip) or --library (a folder of clips), one of them")
    if args.mirrored and not args.library:
        raise MotionreconError("--mirrored ranks the mirror image of every --library clip; it does nothing "
                               "with --reference")
    if args.plot is not None:
        plot = Path(args.plot)
        if plot.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise MotionreconError(f"--plot {args.plot}: give a .png, .pdf or .svg file name")
        if not plot.parent.is_dir():
            raise MotionreconError(f"--plot {args.plot}: the folder {plot.parent} does not exist")
    joint_map = load_joint_map(args.joint_map) if args.joint_map else None
    scale = "auto" if args.scale is None else args.scale
    if args.library:
        from .library import MotionLibrary

        library = MotionLibrary.from_directory(args.library, scale=scale, profile=_given_profile(args))
        if args.mirrored:
            library = _with_mirrors(library)
        features = _library_features(library, args.features, joint_map)
        best = library.rank(features, num_threads=args.threads)[0]
        if best.alignment is None:
            raise MotionreconError(f"{args.library}: no clip fits the video ({best.clip.name}: "
                                   f"{best.reason})")
        name, alignment = best.clip.name, best.alignment
    else:
        reference, profile = _load_rig(args, args.reference)
        side_car = _side_car(args.reference, args.reference_keytimes)
        keys = load_rig_keytimes(side_car, reference.skeleton, profile, reference.duration)
        features = load_features(args.features, reference.skeleton,
                                 _rig_joint_map(args.features, reference, profile, joint_map), profile)
        alignment = align_reference(reference, keys, features, num_threads=args.threads, profile=profile)
        name = Path(args.reference).stem
    save_keytimes(alignment.keytimes, args.out)
    if args.plot:
        from .render import plot_alignment

        loop = alignment.loop_note()
        title = f"{name}: part {alignment.start:.3f}-{alignment.end:.3f} s, score {alignment.score:.3g}"
        plot_alignment(alignment, features, args.plot, title + (f"\n({loop})" if loop else ""))
        print(f"wrote {args.plot}")
    loop = alignment.loop_note()
    print(f"wrote {args.out}: the events of {name} {alignment.start:.3f}-{alignment.end:.3f} s"
          f"{' ' + loop if loop else ''} carried over (alignment score {alignment.score:.3g}); review them "
          "before use")
    for g, grp in alignment.keytimes.groups.items():
        print(f"  {g}: " + (", ".join(f"{e} {t:.3f} s" for t, e in zip(grp.times, grp.events))
                            or "no events"))
    for d in alignment.dropped:
        print(f"  left out: {d}")
    return 0


def _reconstruct(args: argparse.Namespace) -> int:
    return _run_reconstruct(args.reference, args.features, args.keytimes, args.out, args)


def _batch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .batch import SUMMARY_FILES, run

    results = run(args.manifest, args.out, scheduler=args.scheduler, workers=args.workers,
                  threads_per_worker=args.threads_per_worker, force=args.force, ship_inputs=args.ship_inputs,
                  retries=args.retries, quiet=args.quiet)
    counts = {s: sum(r.status == s for r in results) for s in ("done", "skipped", "failed")}
    print(f"{len(results)} jobs: {counts['done']} done, {counts['skipped']} skipped (finished before), "
          f"{counts['failed']} failed; wrote {', '.join(str(Path(args.out) / n) for n in SUMMARY_FILES)}")
    for r in results:
        if not r.ok:
            print(f"  failed: {r.name}: {r.error}")
    return 0 if all(r.ok for r in results) else 1


def _load_rig(args: argparse.Namespace, path: str, quiet: bool = False):
    """A clip and its skeleton profile: --profile's (checked against it), else the shipped one
    its joint names fit (None when none does); the clip read in the profile's unit and up axis
    and given its DOF map and masses. A profile other than CMU's is said on stdout."""
    from .profiles import load_rig

    scale = "auto" if getattr(args, "scale", None) is None else args.scale
    given = getattr(args, "profile", None)
    motion, profile = load_rig(path, scale, _given_profile(args))
    if profile is None:
        return motion, None
    if not quiet and (given or not profile.identity):
        how = "given" if given else "chosen from the joint names"
        print(f"skeleton profile: {profile.name} ({how}) for {path}")
    return motion, profile


def _given_profile(args: argparse.Namespace):
    """--profile's skeleton profile (None when not given)."""
    from .errors import InvalidArgumentError
    from .profiles import load_profile

    given = getattr(args, "profile", None)
    if not given:
        return None
    try:
        return load_profile(given)
    except InvalidArgumentError as e:
        raise MotionreconError(f"--profile {given}: {e}") from None


def _rig_joint_map(features_path, reference, profile, joint_map):
    """The joint map for a features file against a profiled rig: a file named for the CMU
    skeleton (import, detect) or by a detector map goes onto the rig's points; a file in the
    rig's own names keeps them."""
    from .features import load_features, load_joint_map
    from .keypoints import VIRTUAL_POINTS

    if profile is None or profile.identity:
        return joint_map
    if set(load_features(features_path).names) <= set(reference.skeleton.point_names) | set(VIRTUAL_POINTS):
        return joint_map
    return {**{k: v for k, v in profile.names.items() if v},
            **profile.translate(joint_map or load_joint_map("cmu"))}


def _profile(args: argparse.Namespace) -> int:
    """profile init: a starting profile for a rig; profile check: what a profile gives a clip."""
    from pathlib import Path

    from .bvh import load_bvh
    from .profiles import init_profile

    if args.action == "init":
        try:
            motion = load_bvh(args.clip, scale="auto" if args.scale is None else args.scale)
        except MotionreconError:
            if args.scale is not None:
                raise
            # (The names are what init reads: a rest pose whose height says no unit, as
            # LAFAN1's, is read in file units; the profile's "unit" is then for the user.)
            motion = load_bvh(args.clip, scale=1.0, up_axis="y")
            print(f"note: {args.clip}: its unit could not be inferred from its rest pose; set \"unit\" and "
                  "\"up_axis\" in the profile")
        name = args.name or Path(args.clip).stem
        profile = init_profile(motion.skeleton, name)
        out = Path(args.out)
        if out.is_dir() or not out.parent.is_dir():
            raise MotionreconError(f"--out {args.out}: give a file name in an existing folder (e.g. "
                                   f"{name}.profile.json)")
        profile.save(out)
        placed = sum(1 for v in profile.names.values() if v)
        print(f"wrote {out}: {placed} CMU points named for {name}")
        if profile.todo:
            print(f"  not placed (name the rig's point for each in \"names\", then remove \"todo\"): "
                  f"{', '.join(profile.todo)}")
        print("  check every name, and the hinges in \"dof\", then: motionrecon profile check "
              f"{args.clip} --profile {out}")
        return 0
    motion, profile = _load_rig(args, args.clip, quiet=True)
    if profile is None:
        from .profiles import shipped_profiles

        shipped = ", ".join(shipped_profiles())
        raise MotionreconError(f"{args.clip}: none of the shipped profiles ({shipped}) fits its joint names; "
                               f"write one: motionrecon profile init {args.clip} --out my_rig.profile.json")
    s = motion.skeleton
    how = "given" if args.profile else "chosen from the joint names"
    print(f"profile   {profile.name} ({how}) fits {args.clip}")
    print(f"points    {', '.join(profile.feature_points)}")
    for foot, spec in profile.feet.items():
        print(f"{foot:<9} contact {', '.join(spec['points'])}; leg {', '.join(spec['joints'])}")
    print(f"DOF       {s.dof_map.num_dofs} (of {s.num_joints} joints)")
    masses = f"de Leva, {len(s.segment_masses)} segments" if s.segment_masses else "none (no flights)"
    print(f"masses    {masses}")
    return 0


def _feet(args: argparse.Namespace, motion, profile=None):
    """--feet's feet, checked against the clip's skeleton; else the profile's; else the CMU
    skeleton's."""
    from .keytimes import CMU_FEET, load_feet, missing_foot_name

    if args.feet:
        return load_feet(args.feet, motion.skeleton)
    if profile is not None:
        return profile.feet
    missing = missing_foot_name(motion.skeleton, CMU_FEET)
    if missing:
        foot, kind, name = missing
        raise MotionreconError(f"{args.motion}: the default feet are the CMU skeleton's and this clip has "
                               f"no {kind} {name!r} ({foot}); give --profile FILE for its rig, or --feet "
                               "FILE with its feet (docs/skeletons.md)")
    return CMU_FEET


def _clip_keytimes(args: argparse.Namespace) -> int:
    """keytimes --motion: a clip's own keytimes, detected from its foot contacts."""
    from .keytimes import detect_keytimes, save_keytimes

    for name in ("features", "reference", "library", "plot"):
        if getattr(args, name, None):
            raise MotionreconError(f"--motion detects a clip's own keytimes; --{name} is for carrying them "
                                   "over to a video")
    motion, profile = _load_rig(args, args.motion)
    keys = detect_keytimes(motion, _feet(args, motion, profile), flights=True)
    save_keytimes(keys, args.out)
    counts = ", ".join(f"{name} {len(g.times)}" for name, g in keys.groups.items())
    print(f"wrote {args.out} ({counts} events)")
    return 0


def _synth(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .features import TrackingCamera, save_features, synthesize_features
    from .keytimes import detect_keytimes, load_keytimes, save_keytimes

    motion, profile = _load_rig(args, args.motion)
    end = motion.duration if args.end is None else args.end
    if not args.start < end:
        raise MotionreconError(f"--start {args.start:g} / --end {end:g}: the start must come before the end")
    if not 0.0 <= args.occlusion < 1.0:
        raise MotionreconError(f"--occlusion {args.occlusion:g}: the share of points hidden, in [0, 1)")
    if not args.noise_px >= 0.0:
        raise MotionreconError(f"--noise-px {args.noise_px:g}: must be >= 0 pixels")
    points = {}
    if args.points is None and profile is not None:
        points["points"] = list(profile.feature_points)
    if args.points is not None:
        points["points"] = [n.strip() for n in args.points.split(",") if n.strip()]
        if len(points["points"]) < 2 or len(set(points["points"])) != len(points["points"]):
            raise MotionreconError(f"--points {args.points!r}: give two or more distinct point names, "
                                   "comma-separated")
        for n in points["points"]:
            if n not in motion.skeleton.point_names:
                raise MotionreconError(f"--points: {n!r} is not a point of {args.motion} (its points: "
                                       f"{', '.join(motion.skeleton.point_names[:10])}, ...)")
    feet = _feet(args, motion, profile)
    try:
        w, h = (int(v) for v in args.image_size.lower().split("x"))
    except ValueError:
        raise MotionreconError(f"--image-size {args.image_size!r}: expected WIDTHxHEIGHT, e.g. "
                               "1920x1080") from None
    focal = _parse_focal(args.focal)
    if focal is None:
        raise MotionreconError("--focal auto: synth needs the camera's focal length (a number > 0 or 'inf')")
    if w <= 0 or h <= 0:
        raise MotionreconError(f"--image-size {args.image_size}: width and height must be > 0 pixels")
    camera = TrackingCamera(azimuth=args.azimuth, elevation=args.elevation, distance=args.distance,
                            focal_length=focal, pan=args.pan)
    features = synthesize_features(motion, camera, fps=args.fps, noise_px=args.noise_px,
                                   occlusion=args.occlusion, seed=args.seed, image_size=(w, h),
                                   start=args.start, end=end, **points)
    side_car = Path(args.motion).with_suffix(".keytimes.json")
    keys = load_keytimes(side_car) if side_car.exists() else detect_keytimes(motion, feet)
    keys = keys.window(args.start, args.start + features.duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    save_features(features, out / "features.json")
    save_keytimes(keys, out / "keytimes.json")
    print(f"wrote {out / 'features.json'} (the synthetic video's features: {features.num_frames} frames at "
          f"{features.fps:g} fps) and {out / 'keytimes.json'} (its keytimes)")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ._io import package_data
    from .bvh import load_bvh
    from .features import TrackingCamera, save_features, synthesize_features
    from .keytimes import load_keytimes, save_keytimes
    from .outputs import OUTPUT_FILES, check_output_dir

    check_output_dir(args.out, OUTPUT_FILES + ("features.json", "keytimes.json"))
    _options(args)  # bad options stop the demo before it writes its inputs
    data = package_data()
    reference = str(data / "cmu_10_01_soccer_kick.bvh")
    actor_path = str(data / "cmu_10_02_soccer_kick.bvh")
    out = Path(args.out)
    print("motionrecon demo: the reference is CMU 10_01 (a soccer kick, 4.2-5.7 s); the video is a synthetic")
    print("30 Hz, 1920x1080 view of another kick, CMU 10_02 (2.25-3.45 s), with 2 px noise, 10% of the")
    print("features missing and an unknown focal length.")
    actor = load_bvh(actor_path)
    features = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0,
                                                         focal_length=2.0),
                                   fps=30.0, noise_px=2.0, occlusion=0.1, seed=1, start=2.25, end=3.45)
    keys = load_keytimes(str(data / "cmu_10_02_soccer_kick.keytimes.json")).window(2.25, 3.45)
    out.mkdir(parents=True, exist_ok=True)
    save_features(features, out / "features.json")
    save_keytimes(keys, out / "keytimes.json")
    print(f"wrote {out / 'features.json'}, {out / 'keytimes.json'} (the synthetic video's features and "
          "keytimes)")
    args.reference_range, args.reference_keytimes, args.joint_map, args.scale = "4.2:5.7", None, None, None
    return _run_reconstruct(reference, str(out / "features.json"), str(out / "keytimes.json"), str(out), args)


def _features_out(arg: str, source: str | None = None):  # -> pathlib.Path
    """--out of the commands that write a features JSON: a file, not a folder, and not the
    command's own input ``source`` (it would be overwritten by what is read from it)."""
    from pathlib import Path

    out = Path(arg)
    if arg.endswith(("/", os.sep)) or (out.exists() and not out.is_file()):
        raise MotionreconError(f"--out {arg}: give a file name for the features JSON, not a folder")
    if source is not None and out.exists() and os.path.exists(source) and os.path.samefile(out, source):
        raise MotionreconError(f"--out {arg}: that is the input {source}; give another file name for the "
                               "features JSON (the input would be overwritten)")
    return out


def _import(args: argparse.Namespace) -> int:
    from .detectors import load_coco, load_detector_map, load_mediapipe, load_openpose
    from .features import save_features

    try:
        w, h = (int(v) for v in args.image_size.lower().split("x"))
    except ValueError:
        raise MotionreconError(f"--image-size {args.image_size!r}: expected WIDTHxHEIGHT, e.g. "
                               "1920x1080") from None
    if w <= 0 or h <= 0:
        raise MotionreconError(f"--image-size {args.image_size!r}: the width and the height must be whole "
                               "numbers of pixels > 0, e.g. 1920x1080")
    out = _features_out(args.out, args.input)
    mapping = load_detector_map(args.map) if args.map else None
    if args.format == "openpose":
        feats = load_openpose(args.input, args.fps, (w, h), args.person, mapping)
    elif args.format == "coco":
        feats = load_coco(args.input, args.fps, (w, h), args.person, mapping)
    else:
        if args.person is not None:
            raise MotionreconError("--person: MediaPipe Pose tracks one person; leave it out")
        feats = load_mediapipe(args.input, args.fps, (w, h), mapping)
    if args.start is not None or args.end is not None:
        feats, _ = _cut(feats, args)
    named = "CMU"
    if args.profile:
        from dataclasses import replace

        profile = _given_profile(args)
        # The rig's names for the CMU points (a virtual point keeps its name: the solve finds
        # it on the rig through the profile).
        rig = tuple(profile.point(n) or n for n in feats.point_names)
        feats = replace(feats, names=rig, point_names=rig)
        named = f"{profile.name}'s"
    out.parent.mkdir(parents=True, exist_ok=True)
    save_features(feats, out)
    for note in feats.notes:
        print(f"note: {note}", file=sys.stderr)
    present = float((feats.confidences > 0).mean())
    print(f"wrote {out}: {feats.num_frames} frames at {feats.fps:g} fps, {len(feats.point_names)} {named} "
          f"points ({present:.0%} present)")
    return 0


def _frame_progress(done: int, total: int) -> None:
    """A frame counter on stderr: a bar redrawn every 5% on a terminal, a line every 25% otherwise."""
    tty = sys.stderr.isatty()
    parts = 20 if tty else 4
    if total <= 0 or (done != total and (done * parts) // total == ((done - 1) * parts) // total):
        return
    bar = "#" * (20 * done // total)
    end = "\n" if done == total or not sys.stderr.isatty() else ""
    sys.stderr.write(("\r" if sys.stderr.isatty() else "") + f"[{bar:<20}] frame {done}/{total}" + end)
    sys.stderr.flush()


def _detect(args: argparse.Namespace) -> int:
    import numpy as np

    from .detect import detect_video
    from .detectors import load_detector_map
    from .features import save_features

    out = _features_out(args.out, args.video)
    person = None
    if args.person is not None:
        try:
            person = [float(v) for v in args.person.split(",")]
        except ValueError:
            person = None
        if person is None or len(person) != 4:
            raise MotionreconError(f"--person {args.person!r}: expected X0,Y0,X1,Y1, a box in pixels of the "
                                   "first frame, e.g. 600,200,900,1000")
    mapping = load_detector_map(args.map) if args.map else None
    feats = detect_video(args.video, start=args.start, end=args.end, person=person, fps=args.fps,
                         mapping=mapping, progress=None if args.quiet else _frame_progress)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_features(feats, out)
    for note in feats.notes:
        print(f"note: {note}", file=sys.stderr)
    found = float(np.mean(np.any(feats.confidences > 0, axis=1)))
    print(f"wrote {out}: {feats.num_frames} frames at {feats.fps:g} fps, "
          f"{feats.image_size[0]}x{feats.image_size[1]}, person found in {found:.0%} of the frames")
    return 0


def _overlay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .render import overlay_video

    out = Path(args.out) if args.out else Path(args.result) / "overlay.mp4"
    if args.start is not None and args.video is None:
        raise MotionreconError("--start says where the result begins in --video; give the video too")
    n = overlay_video(args.result, out, args.video, progress=None if args.quiet else _frame_progress,
                      start=args.start)
    print(f"wrote {out} ({n} frames)")
    return 0


def _view(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .bvh import load_bvh
    from .render import stick_video

    others = []
    if args.reference:
        ref = load_bvh(args.reference)
        others.append(("reference", ref, args.reference_start))
    if args.truth:
        others.append(("truth", load_bvh(args.truth), args.truth_start))
    out = Path(args.out) if args.out else Path(args.result) / "view.gif"
    n = stick_video(args.result, out, args.azimuth, args.elevation, others,
                    progress=None if args.quiet else _frame_progress, start=args.start or 0.0, end=args.end)
    print(f"wrote {out} ({n} frames)")
    return 0


def _with_mirrors(library):
    """The library and its clips' mirror images (--mirrored), saying which have none."""
    out = library.with_mirrors()
    for name, why in out.without_mirror:
        print(f"note: {name}: no mirror image ({why})", file=sys.stderr)
    return out


MIRRORED_HELP = ("with --library: also the mirror image of every clip (left and right exchanged: a "
                 "right-footed kick for a left-footed one), named 'NAME (mirrored)' (docs/align.md)")


def _add_alignment_options(p: argparse.ArgumentParser) -> None:
    """The options of the commands that align clips to a video (library rank, keytimes)."""
    p.add_argument("--joint-map", default=None, help="as for reconstruct")
    p.add_argument("--threads", type=int, default=0, help="solver threads (default 0: all cores)")
    p.add_argument("--scale", type=float, default=None, help="metres per BVH unit (default: inferred)")
    p.add_argument("--mirrored", action="store_true", help=MIRRORED_HELP)


def _add_reconstruct_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--knot-spacing", type=float, default=1.0,
                   help="finest knot spacing of the smoothing, in video frames (1 follows the features, 4 "
                        "smooths)")
    p.add_argument("--focal", default="auto",
                   help="focal length in normalised units (the longer image side spans 2), 'inf' for weak "
                        "perspective, or 'auto' to estimate it (default)")
    p.add_argument("--threads", type=int, default=0, help="solver threads (default 0: all cores)")
    p.add_argument("--prior-weight", type=float, default=1e-3, help="omega of eq. 5 (default 1e-3)")
    p.add_argument("--loss", default="none", choices=["none", "huber", "cauchy"],
                   help="robust loss of the features")
    p.add_argument("--output-fps", type=float, default=None,
                   help="frame rate of motion.bvh (default: the reference's)")
    p.add_argument("--actor-scale", type=float, default=1.0,
                   help="the actor's size relative to the reference")
    p.add_argument("--actor", default=None, help="a BVH whose skeleton has the actor's proportions")
    p.add_argument("--proportions", default="estimate", choices=["estimate", "reference"],
                   help="the actor's segment lengths: estimated by the whole-clip solve (default) or held at "
                        "the reference's (or --actor's)")
    p.add_argument("--camera", default="auto", choices=["auto", "steady", "pans"],
                   help="how the camera may turn: 'steady' neither pans nor tilts (a tripod, or a camera "
                        "that follows without turning), 'pans' may; 'auto' (default) decides from the clip")
    p.add_argument("--root", default="contacts", choices=["contacts", "reference"],
                   help="root path: from contacts and flights (default) or the timewarped reference's")
    p.add_argument("--feet", default=None,
                   help="a feet file (JSON) for a rig other than CMU's: each foot's contact points and leg "
                        "joints (docs/skeletons.md; default: the skeleton profile's)")
    p.add_argument("--profile", default=None,
                   help=PROFILE_HELP)
    p.add_argument("--bvh-unit", default="file", choices=["file", "m", "cm", "mm", "inch"],
                   help="unit of motion.bvh: the reference file's (default), metres, centimetres, "
                        "millimetres or inches")
    p.add_argument("--no-figures", action="store_true",
                   help="leave out errors.png and overlay.png (the rest of the result is the same)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def add_reconstruct_arguments(p: argparse.ArgumentParser) -> None:
    """Every argument of ``motionrecon reconstruct`` (its parser, and the batch manifest's rows)."""
    p.add_argument("--reference", default=None, help="the reference clip (BVH)")
    p.add_argument("--library", default=None,
                   help="instead of --reference: a folder of BVH clips with keytimes; the clip and the "
                        "part of it that fit the video best are chosen (docs/align.md)")
    p.add_argument("--features", required=True,
                   help="the video's 2D features (JSON, pixels; see docs/cli.md)")
    p.add_argument("--keytimes", default=None,
                   help="the video's keytimes (JSON, seconds into the video; default: carried over from "
                        "the reference by aligning it to the features)")
    p.add_argument("--out", required=True, help="output folder (created if needed)")
    p.add_argument("--start", type=float, default=None,
                   help="use the features (and --keytimes) from this time, s into the features file")
    p.add_argument("--end", type=float, default=None, help="... up to this time (s, inclusive)")
    p.add_argument("--reference-keytimes", default=None,
                   help="the reference's keytimes (default: the side-car REFERENCE.keytimes.json)")
    p.add_argument("--reference-range", default=None,
                   help="START:END seconds: use this part of the reference (its keytimes are shifted to "
                        "match)")
    p.add_argument("--mirror-reference", action="store_true",
                   help="use the reference's mirror image (left and right exchanged, its keytimes too): "
                        "a right-footed kick for a video of a left-footed one")
    p.add_argument("--mirrored", action="store_true", help=MIRRORED_HELP)
    p.add_argument("--scale", type=float, default=None,
                   help="metres per unit of the reference BVH (default: inferred; CMU files are "
                        "recognised)")
    p.add_argument("--joint-map", default=None,
                   help="'cmu' (the shipped map of generic names such as left_knee) or a JSON file "
                        "{feature name: skeleton point}, for feature names that are not skeleton points")
    _add_reconstruct_options(p)


#: The commands of main(), in the order --help lists them.
COMMANDS = ("demo", "reconstruct", "batch", "library", "keytimes", "synth", "import", "detect", "overlay",
            "view", "info", "profile")


#: Build every command's options even when no command is asked for (for tests: their help).
FULL_PARSERS = False


class _Unused:
    """Stands in for the options of a command not asked for: takes every call, does nothing."""

    def __getattr__(self, name: str):
        return lambda *args, **kwargs: self


def _columns() -> int:
    """The terminal's width as shutil.get_terminal_size gives it ($COLUMNS, then the terminal
    of stdout, then 80), without importing shutil (and with it bz2 and lzma: ~3 ms of --help)."""
    try:
        columns = int(os.environ.get("COLUMNS", ""))
        if columns > 0:
            return columns
    except ValueError:
        pass
    try:
        return os.get_terminal_size(sys.__stdout__.fileno()).columns or 80
    except (AttributeError, ValueError, OSError):
        return 80


class _Help(argparse.HelpFormatter):
    """argparse's help layout, the width found by _columns."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None) -> None:
        width = _columns() - 2 if width is None else width  # (argparse's own: the width less 2)
        super().__init__(prog, indent_increment, max_help_position, width)


class _OnlyCommand:
    """The subparsers of main(): ``wanted``'s parser with its options; without a command
    (``--help``, ``--version``, a typo) every command is listed, with no options of its own."""

    def __init__(self, sub, wanted: str | None) -> None:
        self._sub, self._wanted = sub, wanted

    def add_parser(self, name: str, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        if name == self._wanted or (self._wanted is None and FULL_PARSERS):
            return self._sub.add_parser(name, **kwargs)
        if self._wanted is None:
            self._sub.add_parser(name, **kwargs)  # listed by --help and in a typo's error
        return _Unused()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="motionrecon", formatter_class=_Help,
        description="Reconstruct a person's 3D motion from one uncalibrated video's 2D joint features and a "
                    "similar motion-capture clip (Park, Choi & Shin 2002).",
        epilog="Start with 'motionrecon demo'. Files and conventions: docs/cli.md and docs/conventions.md.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"motionrecon {__version__}")
    given = sys.argv[1:] if argv is None else argv
    # Only the command asked for gets its options (building all twelve commands' parsers is
    # 5-10 ms of a process that reconstructs in ~60); without one (--help, --version, a typo)
    # every command is listed.
    sub = _OnlyCommand(parser.add_subparsers(dest="command", required=True),
                       given[0] if given and given[0] in COMMANDS else None)

    demo = sub.add_parser("demo", help="reconstruct a shipped kick from another kick's synthetic features",
                          description="Reconstructs CMU 10_01's kick from a synthetic video of CMU 10_02's "
                                      "kick and prints where the outputs are and the fit (the paper's Table "
                                      "2 rows). Example: motionrecon demo --out demo/")
    demo.add_argument("--out", default="motionrecon-demo", help="output folder (default ./motionrecon-demo)")
    _add_reconstruct_options(demo)

    rec = sub.add_parser("reconstruct",
                         help="reference BVH + 2D features + keytimes -> motion.bvh and a report",
                         description="Writes DIR/motion.bvh (the reconstructed motion at the reference's "
                                     "rate), DIR/cameras.json, DIR/report.json, DIR/report.md, "
                                     "DIR/errors.png and DIR/overlay.png. Nothing is written when an input "
                                     "is bad. Example: motionrecon reconstruct --reference kick.bvh "
                                     "--reference-range 4.2:5.7 --features features.json --keytimes "
                                     "keytimes.json --out result/")
    add_reconstruct_arguments(rec)

    bat = sub.add_parser("batch", help="many reconstructions from a manifest, on Dask (pip install "
                                       "'motionrecon[batch]')",
                         description="Runs every job of a manifest (JSON or CSV: features, keytimes, "
                                     "reference or library, options, name; docs/batch.md) on a Dask "
                                     "cluster: each writes OUT/NAME/ as 'reconstruct' does; "
                                     "OUT/batch_summary.{csv,json,md} list them. A rerun skips the jobs "
                                     "already done. Exit status 0 when every job succeeded, 1 otherwise. "
                                     "Example: motionrecon batch jobs.csv --out results/ --workers 2")
    bat.add_argument("manifest", help="the jobs: a .json or .csv file (docs/batch.md)")
    bat.add_argument("--out", required=True, help="the folder of the result folders (created if needed)")
    bat.add_argument("--scheduler", default=None,
                     help="a running Dask scheduler's address (e.g. tcp://10.0.0.5:8786); default: a local "
                          "cluster of processes")
    bat.add_argument("--workers", type=int, default=None,
                     help="worker processes of the local cluster (default: one per core)")
    bat.add_argument("--threads-per-worker", type=int, default=1,
                     help="threads of each local worker, and the solver threads of each job (default 1)")
    bat.add_argument("--retries", type=int, default=2,
                     help="how often a job whose worker was lost runs again (default 2; the local "
                          "cluster only: an existing scheduler keeps its own setting)")
    bat.add_argument("--force", action="store_true", help="redo the jobs whose result is already there")
    bat.add_argument("--ship-inputs", action="store_true",
                     help="send the input files to the workers and the results back (workers that do not "
                          "share this machine's filesystem)")
    bat.add_argument("--quiet", action="store_true", help="no progress")

    lib = sub.add_parser("library", help="a folder of BVH clips: index it, rank its clips against a video",
                         description="A motion library is a folder of BVH clips with side-car keytimes "
                                     "(NAME.keytimes.json). 'index' writes the missing side-cars (from the "
                                     "contact detector) and DIR/library.json; 'rank' aligns every clip to a "
                                     "video's features and lists them best first (docs/align.md). Example: "
                                     "motionrecon library rank --library data/mocap --features features.json")
    lsub = lib.add_subparsers(dest="library_command", required=True)
    lidx = lsub.add_parser("index", help="write missing keytime side-cars and DIR/library.json")
    lidx.add_argument("dir", help="the library folder")
    lidx.add_argument("--scale", type=float, default=None, help="metres per BVH unit (default: inferred)")
    lidx.add_argument("--profile", default=None, help=PROFILE_HELP + ", per clip")
    lrank = lsub.add_parser("rank", help="align every clip to the video's features, best first")
    lrank.add_argument("--library", required=True, help="the library folder")
    lrank.add_argument("--features", required=True, help="the video's 2D features (JSON)")
    lrank.add_argument("--profile", default=None, help=PROFILE_HELP + ", per clip")
    lrank.add_argument("--top", type=int, default=10, help="how many clips to list (default 10)")
    lrank.add_argument("--out", default=None, help="also write the ranking (JSON)")
    _add_alignment_options(lrank)

    kt = sub.add_parser("keytimes",
                        help="the video's keytimes, carried over from a reference clip or a library",
                        description="Aligns the reference (or every clip of a library, taking the best) to "
                                    "the video's features and writes the reference's events, carried over to "
                                    "the video, as a keytime file to review (docs/align.md). Example: "
                                    "motionrecon keytimes --library data/mocap --features features.json "
                                    "--out keytimes.json")
    kt.add_argument("--features", default=None, help="the video's 2D features (JSON)")
    kt.add_argument("--motion", default=None,
                    help="instead: a motion-capture clip (BVH) whose own keytimes (foot strikes and offs, "
                         "take-offs and landings) to detect from its foot contacts, as its side-car")
    kt.add_argument("--feet", default=None,
                    help="with --motion: a feet file (JSON) for a rig other than CMU's (docs/skeletons.md)")
    kt.add_argument("--profile", default=None, help="with --motion or --library: " + PROFILE_HELP)
    kt.add_argument("--reference", default=None, help="the reference clip (BVH)")
    kt.add_argument("--reference-keytimes", default=None, help="its keytimes (default: its side-car)")
    kt.add_argument("--library", default=None, help="instead of --reference: a folder of clips")
    kt.add_argument("--out", required=True, help="the keytime file to write")
    kt.add_argument("--plot", default=None,
                    help="also draw the alignment and the feet's image heights with the events (PNG) to "
                         "review them")
    _add_alignment_options(kt)

    syn = sub.add_parser("synth", help="features and keytimes of a synthetic video of a BVH clip",
                         description="Projects a clip through a camera that tracks its root, at a video "
                                     "rate, with pixel noise and missing features: DIR/features.json and "
                                     "DIR/keytimes.json (the clip's own keytimes in the window, from its "
                                     "side-car or the detector). Example: motionrecon synth --motion "
                                     "kick.bvh --start 2.25 --end 3.45 --out video/")
    syn.add_argument("--motion", required=True, help="the clip (BVH)")
    syn.add_argument("--out", required=True, help="output folder")
    syn.add_argument("--start", type=float, default=0.0, help="window start in the clip, s")
    syn.add_argument("--end", type=float, default=None, help="window end in the clip, s (default: its end)")
    syn.add_argument("--fps", type=float, default=30.0, help="video rate (default 30)")
    syn.add_argument("--noise-px", type=float, default=2.0,
                     help="Gaussian pixel noise per coordinate (default 2)")
    syn.add_argument("--occlusion", type=float, default=0.1,
                     help="fraction of features dropped (default 0.1)")
    syn.add_argument("--seed", type=int, default=0,
                     help="random seed of the noise and the missing features (default 0)")
    syn.add_argument("--image-size", default="1920x1080",
                     help="the video's WIDTHxHEIGHT in pixels (default 1920x1080)")
    syn.add_argument("--azimuth", type=float, default=60.0,
                     help="camera position around the actor, degrees (default 60)")
    syn.add_argument("--elevation", type=float, default=8.0, help="camera elevation, degrees (default 8)")
    syn.add_argument("--distance", type=float, default=6.0, help="camera distance, metres (default 6)")
    syn.add_argument("--focal", default="2", help="focal length, normalised units, or 'inf' (default 2)")
    syn.add_argument("--pan", type=float, default=0.0, help="degrees per second the camera circles the actor")
    syn.add_argument("--points", default=None,
                     help="the feature points, comma-separated (default: the skeleton profile's 17)")
    syn.add_argument("--profile", default=None, help=PROFILE_HELP)
    syn.add_argument("--feet", default=None,
                     help="a feet file (JSON) for a rig other than CMU's, to detect the keytimes when the "
                          "clip has no side-car (docs/skeletons.md)")
    syn.add_argument("--scale", type=float, default=None, help="metres per BVH unit (default: inferred)")

    imp = sub.add_parser("import", help="a 2D detector's output -> the features JSON (CMU point names)",
                         description="Reads OpenPose BODY_25 (a folder of *_keypoints.json), COCO-17 "
                                     "keypoint results (one JSON list) or MediaPipe Pose landmarks (one JSON "
                                     "list of frames) and writes the features JSON that 'reconstruct' reads, "
                                     "with the points named by the CMU skeleton (docs/detectors.md). "
                                     "Example: motionrecon import --format openpose openpose_json/ --fps 30 "
                                     "--image-size 1920x1080 --out features.json")
    imp.add_argument("input",
                     help="the detector's output: a folder (openpose) or a JSON file (coco, mediapipe)")
    imp.add_argument("--format", required=True, choices=["openpose", "coco", "mediapipe"])
    imp.add_argument("--fps", type=float, required=True, help="the video's frame rate")
    imp.add_argument("--image-size", required=True, help="the video's WIDTHxHEIGHT in pixels")
    imp.add_argument("--person", type=int, default=None,
                     help="person_id (openpose) or track_id (coco) to follow; default: the most confident "
                          "person")
    imp.add_argument("--map", default=None,
                     help="your own detector map: JSON {skeleton or virtual point: keypoint or [a, b]} "
                          "(default: the shipped CMU map, docs/detectors.md)")
    imp.add_argument("--out", required=True, help="the features JSON to write")
    imp.add_argument("--profile", default=None,
                     help="name the points as this skeleton profile's rig does (default: the CMU skeleton's; "
                          "docs/skeletons.md)")
    imp.add_argument("--start", type=float, default=None,
                     help="keep the video from this time (s, to the nearest frame); the features then start "
                          "at 0 s")
    imp.add_argument("--end", type=float, default=None, help="keep the video up to this time (s, inclusive)")

    det = sub.add_parser("detect", help="a video -> the features JSON, by MediaPipe Pose (pip install "
                                        "'motionrecon[detect]')",
                         description="Runs MediaPipe Pose on every frame of a video and writes the features "
                                     "JSON that 'reconstruct' reads (CMU point names; the frame rate and the "
                                     "image size are the video's). One person is followed: the one MediaPipe "
                                     "finds first, or the one inside --person. Example: motionrecon detect "
                                     "clip.mp4 --out features.json")
    det.add_argument("video", help="the video file (anything OpenCV reads)")
    det.add_argument("--out", required=True, help="the features JSON to write")
    det.add_argument("--start", type=float, default=None,
                     help="detect from this time (s, to the nearest frame); the features then start at 0 s")
    det.add_argument("--end", type=float, default=None, help="detect up to this time (s, inclusive)")
    det.add_argument("--person", default=None,
                     help="X0,Y0,X1,Y1: a box (pixels) around the person to follow in the first frame "
                          "detected")
    det.add_argument("--fps", type=float, default=None,
                     help="the frame rate, when the video file does not say it")
    det.add_argument("--map", default=None, help="your own detector map, as for import")
    det.add_argument("--quiet", action="store_true", help="no progress")

    ov = sub.add_parser("overlay", help="draw the features and the projected reconstruction on the video",
                        description="Draws the 2D features (red) and the reconstruction projected with its "
                                    "camera (blue) on every frame of the video, or on a blank canvas of the "
                                    "image size, and writes a video. Example: motionrecon overlay --result "
                                    "out/ --video clip.mp4")
    ov.add_argument("--result", required=True, help="a folder written by 'motionrecon reconstruct'")
    ov.add_argument("--video", default=None,
                    help="the video the features came from (default: a blank canvas)")
    ov.add_argument("--out", default=None,
                    help="the video to write, .mp4 or .avi (default RESULT/overlay.mp4)")
    ov.add_argument("--start", type=float, default=None,
                    help="seconds into --video where the result begins (when the video is longer than it)")
    ov.add_argument("--quiet", action="store_true", help="no progress")

    vw = sub.add_parser("view", help="a 3D stick-figure animation of a reconstruction",
                        description="Writes the reconstruction as a stick figure seen from a chosen view "
                                    "(orthographic, following the root), optionally beside the reference and "
                                    "the truth. Example: motionrecon view out/ --azimuth 0 --out "
                                    "out/front.gif")
    vw.add_argument("result", help="a folder written by 'motionrecon reconstruct'")
    vw.add_argument("--azimuth", type=float, default=0.0, help="view direction around the vertical, degrees")
    vw.add_argument("--elevation", type=float, default=15.0, help="view elevation, degrees")
    vw.add_argument("--reference", default=None, help="also show this BVH (e.g. the reference)")
    vw.add_argument("--reference-start", type=float, default=0.0, help="its time at the video's start, s")
    vw.add_argument("--truth", default=None, help="also show this BVH (e.g. the truth of a synthetic video)")
    vw.add_argument("--truth-start", type=float, default=0.0, help="its time at the video's start, s")
    vw.add_argument("--out", default=None, help=".gif, .mp4 or .avi (default RESULT/view.gif)")
    vw.add_argument("--start", type=float, default=None, help="show the result from this time (s into it)")
    vw.add_argument("--end", type=float, default=None, help="... up to this time (s)")
    vw.add_argument("--quiet", action="store_true", help="no progress")

    info = sub.add_parser("info", help="print a BVH clip's skeleton and forward-kinematics numbers",
                          description="Example: motionrecon info kick.bvh --frame 10")
    info.add_argument("clip", help="a BVH file")
    info.add_argument("--frame", type=int, default=None, help="frame for the FK numbers (default 1)")
    info.add_argument("--scale", type=float, default=None, help="metres per file unit (default: infer)")

    prof = sub.add_parser("profile", help="write or check a skeleton profile for a rig (docs/skeletons.md)",
                          description="Examples: motionrecon profile init rig.bvh --out rig.profile.json; "
                                      "motionrecon profile check rig.bvh --profile rig.profile.json")
    prof_sub = prof.add_subparsers(dest="action", required=True, metavar="ACTION")
    pinit = prof_sub.add_parser("init", help="a starting profile guessed from a clip's joint names")
    pinit.add_argument("clip", help="a BVH clip of the rig")
    pinit.add_argument("--out", required=True, help="the profile file to write (JSON)")
    pinit.add_argument("--name", default=None, help="the profile's name (default: the clip's file name)")
    pinit.add_argument("--scale", type=float, default=None, help="metres per file unit (default: infer)")
    pcheck = prof_sub.add_parser("check", help="which profile fits a clip, and what it gives")
    pcheck.add_argument("clip", help="a BVH clip")
    pcheck.add_argument("--profile", default=None, help="the profile to check (default: the shipped ones)")
    pcheck.add_argument("--scale", type=float, default=None, help="metres per file unit (default: infer)")
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # (Said by the command's own parser, with its usage: the main parser's would list only
        # the command built, "motionrecon [-h] [--version] {keytimes} ...".)
        command = sub._sub.choices.get(args.command, parser)
        for action in getattr(command, "_actions", []):
            chosen = getattr(args, action.dest, None)
            if isinstance(action, argparse._SubParsersAction) and chosen in action.choices:
                command = action.choices[chosen]
        command.error(f"unrecognized arguments: {' '.join(unknown)}")
    handlers = {"demo": _demo, "reconstruct": _reconstruct, "batch": _batch, "synth": _synth,
                "import": _import, "overlay": _overlay, "view": _view, "info": _info, "library": _library,
                "keytimes": _keytimes, "detect": _detect, "profile": _profile}
    _signalled.clear()
    _active.append(True)
    previous = _terminate_as_exception()
    try:
        return handlers[args.command](args)
    except BrokenPipeError:  # the reader went away (motionrecon info ... | head): stop quietly
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except (MotionreconError, OSError) as e:
        if _signalled:  # the signal's exception turned into this one on its way up
            return _interrupted()
        print(f"motionrecon: error: {_one_line(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("motionrecon: interrupted; nothing half-written was left", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print("motionrecon: terminated; nothing half-written was left", file=sys.stderr)
        return EXIT_TERMINATED
    except MemoryError:
        print("motionrecon: error: out of memory; give a shorter clip or video (--start/--end)",
              file=sys.stderr)
        return 1
    except Exception as e:  # a bug of ours: one line on the terminal, the traceback in a file
        if _signalled:  # the signal's exception turned into another one on its way up
            return _interrupted()
        print(f"motionrecon: internal error ({type(e).__name__}: {_one_line(e)}); the traceback is in "
              f"{_save_traceback()} — please report it", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        _active.clear()
        if previous is not None:
            # Called from Python the caller's handlers come back. Called as a program (argv
            # None), everything is cleaned up by now: a signal while the interpreter shuts down
            # ends it at once with its status.
            for sig, handler in previous.items():
                signal.signal(sig, handler if argv is not None else _exit_at_once)


def _exit_at_once(signum, frame):
    os._exit(EXIT_INTERRUPTED if signum == signal.SIGINT else EXIT_TERMINATED)


#: Exit statuses besides 0 (done) and 1 (bad input, named on stderr): the shell's 128 + signal
#: for SIGINT, SIGTERM and a closed output pipe (SIGPIPE), and sysexits' EX_SOFTWARE for an
#: internal error.
EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_INTERNAL, EXIT_BROKEN_PIPE = 130, 143, 70, 141


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt so that every ``finally``
    (the temporary files and folders) runs before the process ends."""


#: The signal that ended the run, if any: an exception an import turns a signal's into (an
#: extension's import reports any error as ImportError) still ends as that signal.
_signalled: list[int] = []
_active: list[bool] = []  # a command is running (its deferred signals still matter)
_deferred: list[int] = []  # a signal waiting for the end of an import or of a folder switch


def _interrupted() -> int:
    sig = _signalled[0]
    print(f"motionrecon: {'interrupted' if sig == signal.SIGINT else 'terminated'}; nothing half-written was "
          "left",
          file=sys.stderr)
    return EXIT_INTERRUPTED if sig == signal.SIGINT else EXIT_TERMINATED


def _resend(signum: int) -> None:
    _deferred.clear()
    if _active:  # main() still running: the signal again, now outside the import or the switch
        os.kill(os.getpid(), signum)


def _in_import(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _on_signal(signum, frame):
    """SIGINT raises KeyboardInterrupt, SIGTERM :class:`Terminated` — but not inside an import
    (a half-imported extension prints its own traceback) nor while a result folder is switched
    in (``_swap.holding``): there the signal comes again 20 ms later. (_swap is not imported
    here: a result folder is switched in only once it is; while it is being imported it has no
    ``holding`` yet, and the signal is inside an import.)"""
    holding = getattr(sys.modules.get(f"{__package__}._swap"), "holding", None)
    if _in_import(frame) or (holding is not None and holding()):
        if not _deferred:  # one waiting signal at a time
            _deferred.append(signum)
            again = threading.Timer(0.02, _resend, (signum,))
            again.daemon = True
            again.start()
        return
    _signalled.append(signum)
    raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated()


def _terminate_as_exception():
    """Install :func:`_on_signal` for SIGINT and SIGTERM; returns the previous handlers (None
    when signals cannot be set here, e.g. outside the main thread)."""
    try:
        previous = {}
        for s in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(s) is not signal.SIG_IGN:  # an ignored signal (a background job's) stays so
                previous[s] = signal.signal(s, _on_signal)
        return previous
    except ValueError:
        return None


def _one_line(e: BaseException) -> str:
    """The error's first line, fit for any terminal (a name from a file may hold anything)."""
    from ._io import safe_text

    text = str(e)
    return safe_text(text.splitlines()[0], 1000) if text else type(e).__name__


def _save_traceback() -> str:
    import tempfile
    import traceback

    try:
        fd, path = tempfile.mkstemp(prefix="motionrecon-internal-error-", suffix=".txt")
        with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace") as f:
            f.write(f"motionrecon {' '.join(sys.argv[1:])}\n\n")
            traceback.print_exc(file=f)
        return path
    except Exception:
        return "(not saved: the temporary folder is not writable)"


if __name__ == "__main__":
    raise SystemExit(main())
