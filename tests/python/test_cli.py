"""The command-line tool: demo, synth, reconstruct, info, and what bad input gets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.cli import main
from motionrecon.outputs import OUTPUT_FILES
from motionrecon.proportions import offset_groups, scaled_skeleton

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
REF = str(DATA / "cmu_10_01_soccer_kick.bvh")
ACTOR = str(DATA / "cmu_10_02_soccer_kick.bvh")


@pytest.fixture(scope="module")
def video(kick_video) -> Path:
    return kick_video


def test_demo_writes_every_output_and_prints_the_table(tmp_path: Path, capsys) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    for name in OUTPUT_FILES:
        assert (out / name).stat().st_size > 0, name
        assert str(out / name) in printed
    assert "| reconstructed |" in printed and "| timewarped |" in printed
    report = json.loads((out / "report.json").read_text())
    rows = {r["row"]: r["mean"] for r in report["table2"]}
    assert rows["reconstructed"] * 10 < rows["timewarped"]
    motion = mr.load_bvh(out / "motion.bvh")
    assert motion.fps == pytest.approx(120.0, rel=1e-4)
    # The reference's hierarchy, names, channel orders, End Sites and unit.
    ref = mr.load_bvh(REF).skeleton
    s = motion.skeleton
    assert s.joint_names == ref.joint_names and s.channels == ref.channels
    assert s.end_site_names == ref.end_site_names and s.file_unit == ref.file_unit
    # Its offsets: the reference's at the actor's proportions, as the report gives them (none:
    # held, the reference's).
    props = report["clip_solve"]["proportions"]
    evidence = report["clip_solve"]["proportion_evidence"]
    said = "held (freeing them lowered" if props is None else f"(evidence {evidence:.1f} >="
    assert said in (out / "report.md").read_text()
    groups, names = offset_groups(ref)
    actor = scaled_skeleton(ref, groups, np.log([props[n] for n in names]) if props else np.zeros(len(names)))
    assert np.allclose(s.offsets, actor.offsets, atol=1e-6)
    assert np.allclose(s.end_site_offsets, actor.end_site_offsets, atol=1e-6)
    assert motion.frame_time == mr.load_bvh(REF).frame_time
    cams = json.loads((out / "cameras.json").read_text())
    assert len(cams["frames"]) == report["video"]["frames"]


def test_synth_then_reconstruct_a_part_of_the_reference(video: Path, tmp_path: Path) -> None:
    out = tmp_path / "rec"
    code = main(["reconstruct", "--reference", REF, "--reference-range", "4.2:5.7", "--features",
                 str(video / "features.json"), "--keytimes", str(video / "keytimes.json"), "--out", str(out),
                 "--knot-spacing", "4", "--focal", "2", "--threads", "1", "--quiet"])
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    assert report["focal_length"] == 2.0
    assert report["inputs"]["knot_spacing"] == 4.0


def test_a_reference_range_too_short_for_the_video_is_said(video: Path, tmp_path: Path, capsys) -> None:
    # 4.39-5.52 s holds the kick's events but little before the first and after the last: at their
    # pace the range runs out before the video does, and the held poses are named (those of the
    # warp the prior pulled toward: the refined one).
    base = ["reconstruct", "--reference", REF, "--features", str(video / "features.json"), "--keytimes",
            str(video / "keytimes.json"), "--focal", "2", "--quiet", "--no-figures"]
    assert main(base + ["--reference-range", "4.39:5.52", "--out", str(tmp_path / "short")]) == 0
    said = capsys.readouterr().err
    held = json.loads((tmp_path / "short" / "report.json").read_text())["timewarp"]
    assert held["held_start_s"] > 0.05 and held["held_end_s"] > 0.05  # eq. 1's warp
    refined = held["refined"]
    frame = 1 / 30
    assert refined["held_end_s"] >= frame  # (the refinement moved the start off its hold)
    ends = [(what, refined[f"held_{key}_s"]) for what, key in (("first", "start"), ("last", "end"))
            if refined[f"held_{key}_s"] >= frame]
    spans = " and ".join(f"the video's {w} {v:.3f} s" for w, v in ends)
    note = f"note: The reference has no motion for {spans}"
    assert note in said
    fix = " and ".join({"first": "starts earlier", "last": "ends later"}[w] for w, _ in ends)
    assert f"A reference range that {fix} (--reference-range" in said
    assert said.split("note: ")[1].strip() in (tmp_path / "short" / "report.md").read_text()
    assert main(base + ["--reference-range", "4.2:5.7", "--out", str(tmp_path / "long")]) == 0
    assert "note:" not in capsys.readouterr().err
    held = json.loads((tmp_path / "long" / "report.json").read_text())["timewarp"]
    assert held["held_start_s"] == 0.0 and held["held_end_s"] == 0.0
    assert "no motion for" not in (tmp_path / "long" / "report.md").read_text()


@pytest.mark.parametrize("change, message", [
    ({"--features": "missing.json"}, "cannot read the features file"),
    ({"--keytimes": "bad_keys.json"}, "same events"),
    ({"--reference-range": "4.2"}, "START:END"),
    ({"--reference-range": "4.2:99"}, "lasts only"),
    ({"--focal": "-1"}, "must be > 0"),
    ({"--knot-spacing": "0"}, "knot_spacing"),
])
def test_bad_input_gets_one_line_and_no_output(video: Path, tmp_path: Path, capsys, change: dict,
                                               message: str) -> None:
    keys = json.loads((video / "keytimes.json").read_text())
    keys["groups"]["left_foot"]["events"] = keys["groups"]["left_foot"]["events"][::-1]
    keys["groups"]["left_foot"]["times"] = keys["groups"]["left_foot"]["times"]
    (tmp_path / "bad_keys.json").write_text(json.dumps(keys))
    args = {"--reference": REF, "--reference-range": "4.2:5.7", "--features": str(video / "features.json"),
            "--keytimes": str(video / "keytimes.json"), "--out": str(tmp_path / "out")}
    for k, v in change.items():
        args[k] = v if not v.endswith(".json") else str(tmp_path / v)
    argv = ["reconstruct", "--quiet"] + [x for kv in args.items() for x in kv]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("motionrecon: error:") and message in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_help_explains_the_commands(capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["reconstruct", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--reference", "--features", "--keytimes", "--out", "--reference-range", "--actor-scale",
                 "--knot-spacing", "--focal", "--threads"):
        assert flag in text


def test_an_unknown_option_is_said_by_its_command(capsys) -> None:
    # The main parser built with only the command asked for would show "motionrecon [-h]
    # [--version] {keytimes} ..."; the command's own usage and name say it, nested ones too.
    for argv, prog in ((["keytimes", "--features", "f.json", "--out", "k.json", "--quiet"],
                        "motionrecon keytimes"),
                       (["library", "index", "lib", "--bogus"], "motionrecon library index"),
                       (["profile", "check", "x.bvh", "--bogus"], "motionrecon profile check")):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert f"usage: {prog} " in err and f"{prog}: error: unrecognized arguments: {argv[-1]}" in err, err


def test_only_the_command_asked_for_is_built_and_it_is_the_same(capsys, monkeypatch) -> None:
    # main() builds the parser of the command in argv only (and for --help, a listing of the
    # commands without their options); each help (every option, default and text) must be what
    # the build of every parser gives, and --help lists every command.
    import motionrecon.cli as cli

    def help_of(argv: list[str]) -> str:
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 0
        return capsys.readouterr().out

    listed = help_of(["--help"])
    for command in cli.COMMANDS:
        assert command in listed
    lazy = {c: help_of([c, "--help"]) for c in cli.COMMANDS}
    monkeypatch.setattr(cli, "FULL_PARSERS", True)
    assert help_of(["--help"]) == listed  # the listing is the same with every parser built
    monkeypatch.setattr(cli, "COMMANDS", ())  # no command is known: every parser is built
    for command, text in lazy.items():
        assert help_of([command, "--help"]) == text, command
    assert help_of(["library", "rank", "--help"]).count("--features") >= 1
    # COMMANDS names every command --help lists.
    assert set(lazy) == {line.split()[0] for line in listed.split("{", 1)[1].split("}", 1)[0].split(",")}


def _rec_args(video: Path, out: Path, *extra: str) -> list[str]:
    return ["reconstruct", "--quiet", "--reference", REF, "--reference-range", "4.2:5.7", "--features",
            str(video / "features.json"), "--keytimes", str(video / "keytimes.json"), "--out", str(out),
            *extra]


def test_an_output_folder_that_cannot_take_the_files_is_refused_first(video: Path, tmp_path: Path,
                                                                      capsys) -> None:
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(_rec_args(video, f)) == 1
    assert "is not a folder" in capsys.readouterr().err and f.read_text() == "x"
    out = tmp_path / "out"
    (out / "cameras.json").mkdir(parents=True)
    (out / "motion.bvh").write_text("old")
    assert main(_rec_args(video, out)) == 1
    assert "not a regular file" in capsys.readouterr().err
    assert (out / "motion.bvh").read_text() == "old"


def test_reference_ranges_round_to_frames_and_reach_the_clips_end(video: Path, tmp_path: Path) -> None:
    assert main(["reconstruct", "--quiet", "--reference", REF, "--reference-range", "4.2049:5.6003",
                 "--features", str(video / "features.json"), "--keytimes", str(video / "keytimes.json"),
                 "--out", str(tmp_path / "a"), "--focal", "2"]) == 0
    ref = mr.load_bvh(REF)
    text = f"6.0:{ref.duration:.3f}"  # the printed duration, rounded up past the last frame
    code = main(["synth", "--motion", REF, "--start", "6.0", "--out", str(tmp_path / "v")])
    assert code == 0
    assert main(["reconstruct", "--quiet", "--reference", REF, "--reference-range", text, "--features",
                 str(tmp_path / "v" / "features.json"), "--keytimes", str(tmp_path / "v" / "keytimes.json"),
                 "--out", str(tmp_path / "b"), "--focal", "2", "--root", "reference"]) == 0


def test_demo_with_bad_options_writes_nothing(tmp_path: Path, capsys) -> None:
    assert main(["demo", "--out", str(tmp_path / "d"), "--knot-spacing", "0", "--quiet"]) == 1
    assert "knot_spacing" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_synth_refuses_what_it_cannot_make(tmp_path: Path, capsys) -> None:
    assert main(["synth", "--motion", ACTOR, "--out", str(tmp_path / "s"), "--image-size", "0x0"]) == 1
    assert main(["synth", "--motion", ACTOR, "--out", str(tmp_path / "s"), "--focal", "auto"]) == 1
    err = capsys.readouterr().err
    assert "must be > 0" in err and "needs the camera's focal length" in err
    # One line says what was written.
    assert main(["synth", "--motion", ACTOR, "--out", str(tmp_path / "ok"), "--start", "2.25", "--end",
                 "3.45"]) == 0
    printed = capsys.readouterr().out
    assert printed.count("wrote") == 1 and str(tmp_path / "ok" / "keytimes.json") in printed
    # Each bad option is named, and nothing is written.
    for extra, message in ((["--start", "3", "--end", "2"], "--start 3 / --end 2: the start must come"),
                           (["--occlusion", "1.5"], "--occlusion 1.5: "),
                           (["--noise-px", "-1"], "--noise-px -1: ")):
        assert main(["synth", "--motion", ACTOR, "--out", str(tmp_path / "s")] + extra) == 1
        assert message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_overlay_and_view_videos(tmp_path: Path, capsys) -> None:
    import cv2

    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    assert main(["overlay", "--result", str(out), "--out", str(tmp_path / "o.avi")]) == 0
    cap = cv2.VideoCapture(str(tmp_path / "o.avi"))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, img = cap.read()
    cap.release()
    report = json.loads((out / "report.json").read_text())
    assert ok and frames == report["video"]["frames"] and img.shape[:2] == (1080, 1920)
    assert main(["view", str(out), "--truth", ACTOR, "--truth-start", "2.25", "--out",
                 str(tmp_path / "v.gif")]) == 0
    from PIL import Image

    with Image.open(tmp_path / "v.gif") as gif:
        assert gif.n_frames > 10 and gif.size == (960, 480)
        whole = gif.n_frames
    assert main(["view", str(out), "--quiet", "--start", "0.4", "--end", "0.8", "--out",
                 str(tmp_path / "p.gif")]) == 0
    with Image.open(tmp_path / "p.gif") as gif:
        assert 0 < gif.n_frames < whole / 2
    assert main(["view", str(out), "--quiet", "--start", "9", "--out", str(tmp_path / "q.gif")]) == 1
    err = capsys.readouterr().err
    assert "--start 9: choose a part" in err and "None" not in err and not (tmp_path / "q.gif").exists()
    assert main(["overlay", "--result", str(tmp_path / "nothing")]) == 1
    assert "no motion.bvh" in capsys.readouterr().err
    # The result's motion.bvh given for its folder; a video that is not there.
    assert main(["view", str(out / "motion.bvh"), "--quiet", "--out", str(tmp_path / "r.gif")]) == 1
    assert f"a file; give the folder 'motionrecon reconstruct' wrote it in ({out})" in capsys.readouterr().err
    assert main(["overlay", "--quiet", "--result", str(out), "--video", str(tmp_path / "none.mp4"), "--out",
                 str(tmp_path / "n.mp4")]) == 1
    assert "none.mp4: no such video file (--video)" in capsys.readouterr().err
    assert not (tmp_path / "r.gif").exists() and not (tmp_path / "n.mp4").exists()


def test_overlay_refuses_a_broken_result_and_writes_nothing(tmp_path: Path, capsys) -> None:
    import shutil

    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    moved = tmp_path / "moved"
    shutil.copytree(out, moved)  # report.json still names demo/features.json; moved/ has its own copy
    shutil.rmtree(out)
    assert main(["overlay", "--quiet", "--result", str(moved), "--out", str(tmp_path / "ok.avi")]) == 0
    # The error names the user's file, not the temporary one beside it.
    assert main(["overlay", "--quiet", "--result", str(moved), "--out", str(tmp_path / "x.gif")]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 'x.gif'}: a video is written as .mp4 or .avi" in err and "partial" not in err
    assert not any(p.name.startswith(".") or p.name == "x.gif" for p in tmp_path.iterdir())
    cams = json.loads((moved / "cameras.json").read_text())
    cams["frames"][3]["gamma"] = -1.0
    (moved / "cameras.json").write_text(json.dumps(cams))
    assert main(["overlay", "--quiet", "--result", str(moved), "--out", str(tmp_path / "o.avi")]) == 1
    assert "frames[3]" in capsys.readouterr().err
    assert not (tmp_path / "o.avi").exists() and not any(p.name.startswith(".") for p in tmp_path.iterdir())
    assert main(["view", str(moved), "--out", str(tmp_path / "v.png")]) == 1
    assert ".gif, .mp4 or .avi" in capsys.readouterr().err


@pytest.fixture(scope="module")
def small_library(tmp_path_factory) -> Path:
    """Two clips: the kick of the reference (side-car) and the walk (no side-car: detected)."""
    import shutil

    lib = tmp_path_factory.mktemp("library")
    shutil.copy(REF, lib)
    shutil.copy(DATA / "cmu_10_01_soccer_kick.keytimes.json", lib)
    shutil.copy(DATA / "cmu_10_04_walk.bvh", lib)
    return lib


def test_keytimes_are_carried_over_from_a_reference(video: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "k.json"
    assert main(["keytimes", "--reference", REF, "--features", str(video / "features.json"), "--out",
                 str(out), "--plot", str(tmp_path / "k.png")]) == 0
    assert (tmp_path / "k.png").stat().st_size > 10_000
    est = mr.load_keytimes(out)
    truth = mr.load_keytimes(video / "keytimes.json")
    gaps = {}
    for name, g in truth.groups.items():
        true = dict(zip(g.events, g.times))
        for t, e in zip(est.groups[name].times, est.groups[name].events):
            gaps[(name, e)] = abs(t - true[e]) * 30.0  # video frames
    assert len(gaps) == sum(len(g.events) for g in truth.groups.values())  # every event carried
    # Within 2 frames, but the kicking foot's strike after the impact, where the two
    # performances differ most: 3 frames.
    late = gaps.pop(("right_foot", "strike"))
    assert max(gaps.values()) <= 2.0 and late <= 4.0, (gaps, late)
    assert "carried over" in capsys.readouterr().out
    for bad, message in (("k2", ".png, .pdf or .svg"), ("none/k.png", "does not exist")):
        assert main(["keytimes", "--reference", REF, "--features", str(video / "features.json"), "--out",
                     str(tmp_path / "k2.json"), "--plot", str(tmp_path / bad)]) == 1
        assert message in capsys.readouterr().err and not (tmp_path / "k2.json").exists()


def test_reconstruct_from_a_library_without_keytimes(video: Path, small_library: Path, tmp_path: Path,
                                                     capsys, monkeypatch) -> None:
    import sys

    module = sys.modules["motionrecon.reconstruct"]
    seen = []

    def spy(*args, **kwargs):
        seen.append(args[4])
        return real(*args, **kwargs)

    real = module.reconstruct
    monkeypatch.setattr(module, "reconstruct", spy)
    assert main(["library", "index", str(small_library)]) == 0
    assert (small_library / "cmu_10_04_walk.keytimes.json").exists()
    printed = capsys.readouterr().out
    assert "detected" in printed
    # The walk repeats (its gait cycle); the kick does not.
    walk_line = next(line for line in printed.splitlines() if "cmu_10_04_walk:" in line)
    kick_line = next(line for line in printed.splitlines() if "cmu_10_01_soccer_kick:" in line)
    assert "repeats every 1." in walk_line and "repeats" not in kick_line, printed
    assert main(["library", "rank", "--library", str(small_library), "--features",
                 str(video / "features.json"), "--out", str(tmp_path / "rank.json")]) == 0
    ranking = json.loads((tmp_path / "rank.json").read_text())["ranking"]
    assert ranking[0]["clip"] == "cmu_10_01_soccer_kick" and ranking[0]["score"] < ranking[1]["score"]
    out = tmp_path / "rec"
    assert main(["reconstruct", "--quiet", "--library", str(small_library), "--features",
                 str(video / "features.json"), "--out", str(out), "--threads", "1"]) == 0
    report = json.loads((out / "report.json").read_text())
    choice = report["inputs"]["reference_choice"]
    assert choice["clip"] == "cmu_10_01_soccer_kick" and choice["keytimes"] == "estimated"
    a, b = choice["window_s"]
    assert a < 5.2 and b > 4.6  # the kick (4.2-5.7 s is the hand-chosen part)
    assert [r["clip"] for r in choice["ranking"]] == ["cmu_10_01_soccer_kick", "cmu_10_04_walk"]
    md = (out / "report.md").read_text()
    assert f"Reference: {small_library / 'cmu_10_01_soccer_kick.bvh'} {a:.3f}-" in md
    assert "Chosen from the library: cmu_10_01_soccer_kick" in md and "A close choice" not in md
    assert (out / "motion.bvh").exists() and report["table2"]
    # The carried keytimes: no coverage rule, and the matched part's ends are the video's.
    assert len(seen) == 1 and not seen[0].check_coverage and seen[0].warp_ends == "scale"


def test_a_library_walk_shorter_than_the_video_is_looped(tmp_path: Path, capsys) -> None:
    # Six steps of the walk against a library clip of its last four (motionrecon.cycle): the
    # clip is aligned with copies of its gait cycle, which the report and the message say.
    walk = mr.load_bvh(DATA / "cmu_10_04_walk.bvh")
    keys = mr.load_keytimes(DATA / "cmu_10_04_walk.keytimes.json", walk.skeleton)
    lib = tmp_path / "lib"
    lib.mkdir()
    i0 = round(2.0 * walk.fps)
    mr.save_bvh(walk.slice(i0, walk.num_frames), lib / "walk_end.bvh")
    mr.save_keytimes(keys.window(i0 * walk.frame_time, walk.duration),
                     lib / "walk_end.keytimes.json")
    assert main(["synth", "--motion", str(DATA / "cmu_10_04_walk.bvh"), "--start", "0.9", "--end", "4.4",
                 "--out", str(tmp_path / "v")]) == 0
    out = tmp_path / "rec"
    capsys.readouterr()
    assert main(["reconstruct", "--library", str(lib), "--features", str(tmp_path / "v" / "features.json"),
                 "--out", str(out), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    assert "cycle repeated" in printed, printed
    report = json.loads((out / "report.json").read_text())
    looped = report["inputs"]["reference_choice"]["looped"]
    assert looped["copies"] >= 1 and 1.0 < looped["period_s"] < 1.25
    assert report["inputs"]["reference_choice"]["window_s"][1] > walk.duration - 2.0  # into the copies
    assert report["physics"]["flags"] == []
    assert "The reference repeats" in (out / "report.md").read_text()
    # The same clip with the video's hand-marked keytimes (six steps against its four): looped
    # until a part of it has the video's events, with a note that says so.
    hand = tmp_path / "hand"
    assert main(["reconstruct", "--reference", str(lib / "walk_end.bvh"), "--features",
                 str(tmp_path / "v" / "features.json"), "--keytimes", str(tmp_path / "v" / "keytimes.json"),
                 "--out", str(hand), "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "note: the video's keytimes mark more events than the reference's" in err, err
    report = json.loads((hand / "report.json").read_text())
    assert report["inputs"]["reference_looped"]["copies"] >= 1
    assert report["inputs"]["reference_range"] == report["inputs"]["reference_looped"]["part_s"]
    assert report["physics"]["flags"] == [] and "The reference repeats" in (hand / "report.md").read_text()
    # With --reference-range the seconds are the reference file's: the range's part looped.
    ranged = tmp_path / "ranged"
    assert main(["reconstruct", "--reference", str(DATA / "cmu_10_04_walk.bvh"), "--reference-range",
                 "2.0:4.57", "--features", str(tmp_path / "v" / "features.json"), "--keytimes",
                 str(tmp_path / "v" / "keytimes.json"), "--out", str(ranged), "--no-figures", "--quiet"]) == 0
    looped = json.loads((ranged / "report.json").read_text())["inputs"]["reference_looped"]
    assert looped["cycle_s"][0] >= 2.0 and looped["part_s"][0] >= 2.0
    assert json.loads((ranged / "report.json").read_text())["inputs"]["reference_range"] == looped["part_s"]
    # The same range without the video's keytimes: aligned, looped, and reported in the file's
    # seconds too (not the range's); the part was found, not chosen from a library.
    found = tmp_path / "found"
    assert main(["reconstruct", "--reference", str(DATA / "cmu_10_04_walk.bvh"), "--reference-range",
                 "2.0:4.57", "--features", str(tmp_path / "v" / "features.json"), "--out", str(found),
                 "--no-figures", "--quiet"]) == 0
    inputs = json.loads((found / "report.json").read_text())["inputs"]
    cycle = inputs["reference_choice"]["looped"]["cycle_s"]
    assert 2.0 <= cycle[0] < cycle[1] <= 4.57, cycle
    assert inputs["reference_choice"]["window_s"][0] >= 2.0
    assert inputs["reference_range"][0] == pytest.approx(inputs["reference_choice"]["window_s"][0], abs=0.01)
    md = (found / "report.md").read_text()
    assert "of the clip looped (below)" in md and "Part found by aligning the clip" in md, md
    assert "Chosen from the library" not in md
    assert f"{cycle[0]:.2f}-{cycle[1]:.2f} s cycle" in md, md
    # Fewer events on the video's side is no reason to loop: the pairing error stands.
    few = mr.load_keytimes(tmp_path / "v" / "keytimes.json").window(0.0, 1.5)
    mr.save_keytimes(few, tmp_path / "few.json")
    capsys.readouterr()
    assert main(["reconstruct", "--reference", str(lib / "walk_end.bvh"), "--features",
                 str(tmp_path / "v" / "features.json"), "--keytimes", str(tmp_path / "few.json"), "--out",
                 str(tmp_path / "few"), "--no-figures", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "same events in the same order" in err and "note:" not in err, err


@pytest.mark.parametrize("argv, message", [
    (["--reference", REF, "--library", "LIB"], "not both"),
    ([], "give --reference"),
    (["--library", "LIB", "--reference-range", "1:2"], "--reference-range"),
])
def test_reference_or_library_is_checked(video: Path, small_library: Path, tmp_path: Path, capsys, argv: list,
                                         message: str) -> None:
    argv = [str(small_library) if a == "LIB" else a for a in argv]
    assert main(["reconstruct", "--quiet", "--features", str(video / "features.json"), "--out",
                 str(tmp_path / "o")] + argv) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_overlay_needs_start_on_a_longer_video(tmp_path: Path, capsys) -> None:
    import cv2

    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    frames = json.loads((out / "report.json").read_text())["video"]["frames"]
    video = tmp_path / "long.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (480, 270))
    for k in range(frames + 25):
        writer.write(np.full((270, 480, 3), k % 255, np.uint8))
    writer.release()
    o = tmp_path / "o.avi"
    assert main(["overlay", "--quiet", "--result", str(out), "--video", str(video), "--out", str(o)]) == 1
    assert "give --start" in capsys.readouterr().err and not o.exists()
    assert main(["overlay", "--quiet", "--result", str(out), "--video", str(video), "--start", "2.0",
                 "--out", str(o)]) == 1
    assert "from frame 60" in capsys.readouterr().err and not o.exists()
    assert main(["overlay", "--quiet", "--result", str(out), "--video", str(video), "--start", "0.5",
                 "--out", str(o)]) == 0
    cap = cv2.VideoCapture(str(o))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == frames
    cap.release()
    assert main(["overlay", "--quiet", "--result", str(out), "--start", "0.5", "--out", str(o)]) == 1
    assert "give the video too" in capsys.readouterr().err


def test_overlay_after_reconstruct_start_uses_the_same_part(tmp_path: Path, capsys) -> None:
    # reconstruct --start/--end on a longer features file: the overlay must draw that part's
    # features, not the file's first frames.
    from motionrecon.render import _load_result

    long = tmp_path / "long"
    assert main(["synth", "--motion", ACTOR, "--start", "1.5", "--end", "4.0", "--out", str(long), "--seed",
                 "3"]) == 0
    out = tmp_path / "rec"
    assert main(["reconstruct", "--quiet", "--reference", REF, "--reference-range", "4.2:5.7", "--features",
                 str(long / "features.json"), "--keytimes", str(long / "keytimes.json"), "--start", "0.75",
                 "--end", "1.95", "--out", str(out), "--threads", "1"]) == 0
    report = json.loads((out / "report.json").read_text())
    feats = _load_result(out)[3]
    whole = mr.load_features(long / "features.json", mr.load_bvh(REF).skeleton)
    assert feats.num_frames == report["video"]["frames"] == 37
    assert np.array_equal(feats.confidences, whole.confidences[22:59])
    assert main(["overlay", "--quiet", "--result", str(out), "--video", str(tmp_path / "none.avi"), "--start",
                 "nan"]) == 1
    assert "--start nan" in capsys.readouterr().err


def test_library_with_keytimes_is_refused(video: Path, small_library: Path, tmp_path: Path, capsys) -> None:
    assert main(["reconstruct", "--quiet", "--library", str(small_library), "--features",
                 str(video / "features.json"), "--keytimes", str(video / "keytimes.json"), "--out",
                 str(tmp_path / "o")]) == 1
    assert "--keytimes with --library" in capsys.readouterr().err and not (tmp_path / "o").exists()
    assert main(["library", "rank", "--library", str(small_library), "--features",
                 str(video / "features.json"), "--top", "0"]) == 1
    assert "--top 0" in capsys.readouterr().err


def test_version_broken_pipe_and_errors_before_output(tmp_path, capsys):

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"motionrecon {mr.__version__}"
    # `motionrecon info ... | head -1`: the reader goes away; no message, the shell's SIGPIPE status.
    # (The reader is gone before the first write, so the outcome does not depend on timing.)
    import os

    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        p = subprocess.run([sys.executable, "-m", "motionrecon", "info", REF], stdout=write_end,
                           stderr=subprocess.PIPE, text=True)
    finally:
        os.close(write_end)
    assert p.returncode == 141 and p.stderr == ""
    assert main(["info", REF, "--frame", "100000"]) == 1
    out = capsys.readouterr()
    assert out.out == "" and "--frame 100000 is outside" in out.err  # nothing printed before the error
    assert main(["info", str(tmp_path / "none.bvh")]) == 1
    assert f"{tmp_path / 'none.bvh'}: cannot open the file" in capsys.readouterr().err  # no ':0:'


def test_demo_names_every_file_it_wrote_and_the_report_says_which_solve_is_which(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet", "--focal", "2"]) == 0
    printed = capsys.readouterr().out
    for name in ("features.json", "keytimes.json", "motion.bvh", "report.md"):
        assert str(out / name) in printed
    report = (out / "report.md").read_text()
    assert "Per-frame solve (each frame alone, before the whole-clip solve and the smoothing" in report
    assert "where the whole-clip solve started from" not in report  # (the focal length was given)
    # With the focal length estimated, the per-frame solve's is the whole-clip solve's start: said so.
    assert main(["demo", "--out", str(tmp_path / "auto"), "--quiet", "--no-figures"]) == 0
    auto = (tmp_path / "auto" / "report.md").read_text()
    assert "its focal length is where the whole-clip solve started from" in auto


def test_the_command_line_starts_without_numpy_or_the_core():
    # (nor tempfile, which only the commands that write a result folder need, nor typing, pathlib,
    # json or shutil, a few ms each: the help's width comes without shutil)

    code = ("import sys, motionrecon, motionrecon.__main__, motionrecon.cli; from motionrecon.cli import main"
            "\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\nprint(sorted(m for m in ('numpy', "
            "'motionrecon._core', 'matplotlib', 'cv2', 'tempfile', 'typing', 'pathlib', 'json', 'shutil') "
            "if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.parametrize("columns", ["60", "100"])
def test_the_help_is_laid_out_as_argparse_lays_it_out(columns, monkeypatch, capsys) -> None:
    # The command's help formatter only finds the width its own way (no shutil): the same text as
    # argparse's own formatter at the same $COLUMNS, for the command list and a command's options.
    import argparse

    import motionrecon.cli as cli

    monkeypatch.setenv("COLUMNS", columns)

    def text(argv: list[str]) -> str:
        with pytest.raises(SystemExit):
            main(argv)
        return capsys.readouterr().out

    ours = [text(["--help"]), text(["reconstruct", "--help"])]
    monkeypatch.setattr(cli, "_Help", argparse.HelpFormatter)
    assert ours == [text(["--help"]), text(["reconstruct", "--help"])]
    monkeypatch.undo()
    monkeypatch.setenv("COLUMNS", "200")  # (and the width is the one asked for)
    assert text(["reconstruct", "--help"]) != ours[1]


@pytest.mark.parametrize("given", [None, "3"])
def test_the_command_runs_blas_on_one_thread_unless_told(given) -> None:
    # (numpy's OpenBLAS reads the variable when numpy is imported: the command sets it first.)
    code = ("import os, sys\nfrom motionrecon.__main__ import run\nsys.argv = ['motionrecon', '--version']\n"
            "try:\n    run()\nexcept SystemExit:\n    pass\nprint(os.environ.get('OPENBLAS_NUM_THREADS'))")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given:
        env["OPENBLAS_NUM_THREADS"] = given
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == (given or "1")


def test_info_prints_skeleton_and_fk(capsys) -> None:
    assert main(["info", str(DATA / "cmu_10_04_walk.bvh"), "--frame", "100"]) == 0
    out = capsys.readouterr().out
    assert "31 joints, 7 End Sites, 38 points" in out
    assert "40 DOF in all" in out
    assert "forward kinematics at frame 100" in out
    assert "Head_End" in out and "centre of mass" in out


def test_info_prints_a_deep_hierarchy(tmp_path: Path, capsys) -> None:
    # A 16-joint chain (finger chains of game rigs run 13+ deep).
    depth = 16
    lines = ["HIERARCHY", "ROOT J0", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for j in range(1, depth):
        lines += [f"JOINT J{j}", "{", "  OFFSET 0 10 0", "  CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "  OFFSET 0 10 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.0333333", " ".join(["0"] * (6 + 3 * (depth - 1)))]
    deep = tmp_path / "deep.bvh"
    deep.write_text("\n".join(lines) + "\n")
    assert main(["info", str(deep)]) == 0
    out = capsys.readouterr().out
    assert f"{depth} joints" in out and "J15" in out


def test_info_reports_errors_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    proc = subprocess.run([sys.executable, "-m", "motionrecon", "info", str(bad)], capture_output=True,
                          text=True)
    assert proc.returncode == 1
    assert f"{bad}:4:" in proc.stderr or f"{bad}:3:" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_process_exits_with_everything_printed(tmp_path: Path, capsys) -> None:
    # The command skips the interpreter's teardown (os._exit): what it printed to a file (fully
    # buffered, unlike a terminal, when PYTHONUNBUFFERED is not set) must all be there first, and the
    # exit status must be main()'s.
    assert main(["info", REF, "--frame", "3"]) == 0
    expected = capsys.readouterr().out
    out = tmp_path / "info.txt"
    buffered = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}

    def run(args: list[str], stdout) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "motionrecon", *args], stdout=stdout,
                              stderr=subprocess.PIPE, text=True, env=buffered)

    with open(out, "w") as f:
        proc = run(["info", REF, "--frame", "3"], f)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert out.read_text() == expected and len(expected) > 1000
    with open(out, "w") as f:
        proc = run(["info", REF, "--frame", "100000"], f)
    assert proc.returncode == 1 and "--frame 100000 is outside" in proc.stderr
    # A short output stays in the buffer until the exit's own flush: a reader gone by then gives
    # the shell's SIGPIPE status, a full disk Python's 120, each without a traceback.
    check = ["profile", "check", REF]
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = run(check, write_end)
    finally:
        os.close(write_end)
    assert proc.returncode == 141 and "Traceback" not in proc.stderr
    if os.path.exists("/dev/full"):
        with open("/dev/full", "w") as f:
            proc = run(check, f)
        assert proc.returncode == 120 and "Traceback" not in proc.stderr


def test_a_z_up_file_stands_up_and_info_says_so(tmp_path: Path, capsys) -> None:
    # A person 170 cm tall along z (Z-up, as some exporters write), arms along x.
    text = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 95
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 0 50
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0 0 25
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0
      }
    }
    JOINT LeftArm
    {
      OFFSET 20 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 55 0 0
      }
    }
  }
  JOINT LeftLeg
  {
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0 -95
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.0333333
0 0 95 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
"""
    path = tmp_path / "z_up.bvh"
    path.write_text(text)
    m = mr.load_bvh(path)
    assert m.skeleton.file_z_up and m.skeleton.file_unit == 0.01  # 170 file units tall: cm
    p = mr.kinematics.forward_kinematics(m)[0]  # (points, 3), metres, Y up
    assert abs((p[:, 1].max() - p[:, 1].min()) - 1.70) < 1e-9
    assert abs(p[:, 2]).max() < 1e-9  # nothing left standing along z
    assert main(["info", str(path)]) == 0
    assert "up axis   Z in the file" in capsys.readouterr().out
    # Saved, it is Z-up again.
    out = tmp_path / "again.bvh"
    mr.save_bvh(m, out)
    assert "OFFSET 0.000000 0.000000 50.000000" in out.read_text()


@pytest.mark.parametrize("argv, expected", [([], "estimate"), (["--proportions", "reference"], "reference")])
def test_proportions_option_reaches_the_reconstruction(argv: list, expected: str) -> None:
    import argparse

    from motionrecon.cli import _add_reconstruct_options, _options

    parser = argparse.ArgumentParser()
    _add_reconstruct_options(parser)
    assert _options(parser.parse_args(argv)).proportions == expected
    with pytest.raises(SystemExit):
        parser.parse_args(["--proportions", "free"])
