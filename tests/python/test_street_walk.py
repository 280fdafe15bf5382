"""A real detector on a real video: MediaPipe on a hand-held street video (data/video/SOURCES.md).

No 3D truth exists, so the reconstruction is held to physics: a person walking, a camera
that turns smoothly, stance feet that stay put. Each frame solved alone fails all three
(the camera flips by 150 degrees between frames, the root moves at over 20 m/s, a stance
foot rises 20 cm); the whole-clip solve must not.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.detectors import load_mediapipe
from motionrecon.reconstruct import ReconstructOptions, reconstruct

ROOT = Path(__file__).resolve().parents[2] / "data"
FIRST, LAST = 156, 204  # the walk's video frames


def _inputs():
    feats = load_mediapipe(ROOT / "video" / "street_walk.mediapipe.json", 50.0, (1280, 720))
    feats = replace(feats, points=feats.points[FIRST:LAST + 1], confidences=feats.confidences[FIRST:LAST + 1])
    ref = mr.load_bvh(ROOT / "mocap" / "cmu_10_04_walk.bvh")
    i0, i1 = round(1.95 * ref.fps), round(3.2167 * ref.fps) + 1
    ref_keys = mr.load_keytimes(ROOT / "mocap" / "cmu_10_04_walk.keytimes.json", ref.skeleton)
    ref_keys = ref_keys.window(i0 * ref.frame_time, (i1 - 1) * ref.frame_time + 1e-9)
    ref = ref.slice(i0, i1)
    video_keys = mr.load_keytimes(ROOT / "video" / "street_walk_156-204.keytimes.json", ref.skeleton)
    return ref, feats, ref_keys, video_keys


@pytest.fixture(scope="module")
def walk():
    ref, feats, rk, vk = _inputs()
    return {solve: reconstruct(ref, feats, rk, vk, ReconstructOptions(solve=solve))
            for solve in ("clip", "frames")}


def test_the_whole_clip_solve_walks(walk) -> None:
    p = walk["clip"].physics
    assert p.camera_turn_deg.max() <= 15.0  # the camera's view direction between video frames
    assert p.root_speed.max() <= 3.0  # m/s at every output frame
    assert len(p.contacts) == 4
    for c in p.contacts:
        assert c["lift_m"] <= 0.03, c
        assert c["slide_m"] <= 0.02, c
    assert p.fit_rms_px < 25.0
    assert not p.flags


def test_each_frame_alone_does_not_and_the_checks_say_so(walk) -> None:
    # The same checks flag the per-frame pipeline: the checks can fail.
    p = walk["frames"].physics
    assert p.camera_turn_deg.max() > 45.0
    assert any("camera turns" in f for f in p.flags)
    assert any("root moves" in f for f in p.flags)


def test_the_report_carries_the_checks(walk, tmp_path: Path) -> None:
    from motionrecon.outputs import write_outputs

    ref, feats, _, _ = _inputs()
    write_outputs(walk["clip"], feats, tmp_path / "out", {"test": True})
    import json

    report = json.loads((tmp_path / "out" / "report.json").read_text())
    turn = walk["clip"].physics.camera_turn_deg.max()
    assert report["physics"]["camera_turn_deg"]["max"] == pytest.approx(turn)
    assert report["physics"]["flags"] == []
    assert report["clip_solve"]["iterations"] >= 1
    faults = report["clip_solve"]["faults"]
    assert faults["outliers"] and set(faults["outliers"][0]) == {"frame", "point"}  # the detector's jumps
    md = (tmp_path / "out" / "report.md").read_text()
    assert "Physical checks" in md and "nothing flagged" in md
    assert np.isfinite(report["physics"]["fit_rms_px"])


def test_the_library_picks_the_walk_and_its_keytimes() -> None:
    # No keytimes and no reference given: the shipped clips ranked against the video (the
    # walker's arms hold a sign, which no clip does), the walk first; the carried keytimes
    # near the hand-marked ones; the reconstruction passes the physical checks.
    from motionrecon.library import MotionLibrary

    _, feats, _, truth = _inputs()
    ranked = MotionLibrary.from_directory(ROOT / "mocap").rank(feats)
    best = ranked[0]
    assert best.clip.name == "cmu_10_04_walk"
    near = 0
    for name, g in best.alignment.keytimes.groups.items():
        marked = truth.groups[name]
        for t, e in zip(g.times, g.events):
            gap = min((abs(t - tm) for tm, em in zip(marked.times, marked.events) if em == e), default=np.inf)
            near += gap * feats.fps <= 3.0
    assert near >= 2  # of the 5 marked events (docs/align.md: the ends are where it misses)
    part, part_keys, _ = best.alignment.reference_part(best.clip.motion)
    r = reconstruct(part, feats, part_keys, best.alignment.keytimes,
                    ReconstructOptions(check_coverage=False, warp_ends="scale"))
    assert not r.physics.flags, r.physics.flags


def test_the_command_line_from_the_whole_video(tmp_path: Path, capsys) -> None:
    # The workflow: import the whole detection, reconstruct its walk (3.12-4.08 s) with
    # the library choosing the clip, its part and the keytimes; then the same with hand-marked
    # keytimes given in the whole video's time.
    import json

    from motionrecon.cli import main

    src = ROOT / "video" / "street_walk.mediapipe.json"
    feats = tmp_path / "all.json"
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--out", str(feats)]) == 0
    out = tmp_path / "auto"
    assert main(["reconstruct", "--quiet", "--library", str(ROOT / "mocap"), "--features", str(feats),
                 "--start", "3.12", "--end", "4.08", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["inputs"]["reference_choice"]["clip"] == "cmu_10_04_walk"
    # (The walk fits 4 % better than a kick: report.md says the choice is close.)
    assert "A close choice" in (out / "report.md").read_text()
    assert report["inputs"]["features_window_s"] == pytest.approx([3.12, 4.08])
    assert report["video"]["frames"] == LAST - FIRST + 1
    assert report["physics"]["flags"] == []
    marked = mr.load_keytimes(ROOT / "video" / "street_walk_156-204.keytimes.json")
    shifted = mr.Keytimes({n: mr.KeytimeGroup(g.joints, tuple(t + 3.12 for t in g.times), g.events)
                           for n, g in marked.groups.items()})
    mr.save_keytimes(shifted, tmp_path / "k.json")
    assert main(["reconstruct", "--quiet", "--reference", str(ROOT / "mocap" / "cmu_10_04_walk.bvh"),
                 "--reference-range", "1.95:3.2167", "--features", str(feats), "--keytimes",
                 str(tmp_path / "k.json"), "--start", "3.12", "--end", "4.08", "--out",
                 str(tmp_path / "hand")]) == 0
    assert json.loads((tmp_path / "hand" / "report.json").read_text())["physics"]["flags"] == []
    # The keytimes as marked (the part's own time, from 0) with --start/--end: every event falls
    # before the part, and the error says keytimes are in the features file's time.
    capsys.readouterr()
    assert main(["reconstruct", "--quiet", "--reference", str(ROOT / "mocap" / "cmu_10_04_walk.bvh"),
                 "--reference-range", "1.95:3.2167", "--features", str(feats), "--keytimes",
                 str(ROOT / "video" / "street_walk_156-204.keytimes.json"), "--start", "3.12", "--end",
                 "4.08", "--out", str(tmp_path / "unshifted")]) == 1
    err = capsys.readouterr().err
    assert "all lie outside the part of the features --start/--end keep (3.120-4.080 s)" in err, err
    assert "shift them by 3.120 s" in err and not (tmp_path / "unshifted").exists()
    # A part that keeps one foot's events but none of the other's: no shift to suggest.
    assert main(["reconstruct", "--quiet", "--reference", str(ROOT / "mocap" / "cmu_10_04_walk.bvh"),
                 "--reference-range", "1.95:3.2167", "--features", str(feats), "--keytimes",
                 str(tmp_path / "k.json"), "--start", "3.12", "--end", "3.2", "--out",
                 str(tmp_path / "short")]) == 1
    err = capsys.readouterr().err
    assert "holds no event of" in err and "keep a longer part" in err and "shift" not in err, err
    # The whole walk as the reference with the part's keytimes: the events differ, and the error
    # names the fixes (a range, or no keytimes).
    part, marked_file = tmp_path / "part.json", ROOT / "video" / "street_walk_156-204.keytimes.json"
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--start", "3.12", "--end", "4.08", "--out", str(part)]) == 0
    capsys.readouterr()
    assert main(["reconstruct", "--quiet", "--reference", str(ROOT / "mocap" / "cmu_10_04_walk.bvh"),
                 "--features", str(part), "--keytimes", str(marked_file), "--out",
                 str(tmp_path / "whole")]) == 1
    err = capsys.readouterr().err
    assert "give --reference-range A:B" in err and "leave out --keytimes" in err, err


def test_an_image_size_given_the_wrong_way_round_is_flagged(walk) -> None:
    # 720x1280 for the 1280x720 video: MediaPipe's fractions squash the person, the solve bends
    # the body to fit, and only the features' aspect against the reference's own camera fits
    # tells (0.25 against 0.79 with the right size).
    ref, feats, rk, vk = _inputs()
    right = walk["clip"].physics.feature_aspect
    assert 0.7 < right < 1.1 and not any("as wide" in f for f in walk["clip"].physics.flags)
    swapped = load_mediapipe(ROOT / "video" / "street_walk.mediapipe.json", 50.0, (720, 1280))
    swapped = replace(swapped, points=swapped.points[FIRST:LAST + 1],
                      confidences=swapped.confidences[FIRST:LAST + 1])
    p = reconstruct(ref, swapped, rk, vk, ReconstructOptions()).physics
    assert p.feature_aspect < 0.4
    assert any("WIDTHxHEIGHT the video's, not the other way round" in f for f in p.flags), p.flags



def test_mirrored_keytimes_get_the_mirror_hint_and_not_a_range(tmp_path: Path, capsys) -> None:
    # The part's keytimes with the feet exchanged: the reference's events match them mirrored, so
    # the error says to mirror it, not to pick another range.
    from motionrecon.cli import main
    from motionrecon.mirror import mirror_keytimes

    src = ROOT / "video" / "street_walk.mediapipe.json"
    part = tmp_path / "part.json"
    assert main(["import", "--format", "mediapipe", str(src), "--fps", "50", "--image-size", "1280x720",
                 "--start", "3.12", "--end", "4.08", "--out", str(part)]) == 0
    from motionrecon.keytimes import clip_part

    # The walk's 1.5-2.45 s: the left foot's off, the right foot's strike; mirrored, the other way.
    ref = mr.load_bvh(ROOT / "mocap" / "cmu_10_04_walk.bvh")
    keys = mr.load_keytimes(ROOT / "mocap" / "cmu_10_04_walk.keytimes.json", ref.skeleton)
    first = clip_part(ref, keys, 1.5, 2.45)
    mr.save_keytimes(mirror_keytimes(first.keytimes), tmp_path / "mirrored.json")
    mr.save_bvh(first.motion, tmp_path / "first.bvh")
    mr.save_keytimes(first.keytimes, tmp_path / "first.keytimes.json")
    capsys.readouterr()
    assert main(["reconstruct", "--quiet", "--reference", str(tmp_path / "first.bvh"), "--features",
                 str(part), "--keytimes", str(tmp_path / "mirrored.json"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "--mirror-reference" in err and "give --reference-range" not in err, err
