"""A result folder appears whole or not at all (motionrecon._swap): the previous result stays
until the new one is complete, signals and kills at random moments leave one of the two whole,
and nothing temporary is left beside it."""

from __future__ import annotations

import errno
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import motionrecon as mr
from motionrecon import outputs
from motionrecon._swap import clean_stale, staging_name
from motionrecon.cli import main
from motionrecon.outputs import OUTPUT_FILES

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
REF = str(DATA / "cmu_10_01_soccer_kick.bvh")


@pytest.fixture(scope="module")
def video(kick_video) -> Path:
    return kick_video


def _args(video: Path, out: Path, *extra: str) -> list[str]:
    return ["reconstruct", "--quiet", "--reference", REF, "--reference-range", "4.2:5.7", "--features",
            str(video / "features.json"), "--keytimes", str(video / "keytimes.json"), "--out", str(out),
            "--focal", "2", *extra]


def _stray(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".motionrecon-"))


def _whole(out: Path) -> str:
    """'old' or 'new' when ``out`` is one whole result (``_old_result``'s or a real one)."""
    names = {p.name for p in out.iterdir()} - {"notes.txt"}
    if (out / "motion.bvh").read_text() == "old":
        assert names == set(OUTPUT_FILES) | {"overlay.mp4"}, names
        assert all((out / n).read_text() == "old" for n in OUTPUT_FILES)
        return "old"
    assert names == set(OUTPUT_FILES), names
    mr.load_bvh(out / "motion.bvh")
    json.loads((out / "report.json").read_text())
    return "new"


def _old_result(out: Path) -> None:
    out.mkdir(parents=True)
    for n in OUTPUT_FILES:
        (out / n).write_text("old")
    (out / "notes.txt").write_text("mine")  # the user's own file
    (out / "overlay.mp4").write_text("made from the old result")


def test_a_new_result_replaces_the_old_whole_and_keeps_the_users_files(video, tmp_path):
    out = tmp_path / "out"
    _old_result(out)
    assert main(_args(video, out)) == 0
    assert _whole(out) == "new"
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "overlay.mp4").exists()  # derived from the old result: gone with it
    assert _stray(tmp_path) == []


def test_a_failure_while_writing_leaves_the_previous_result(video, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    _old_result(out)

    def disk_full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(outputs, "_overlay_png", disk_full)
    assert main(_args(video, out)) == 1
    err = capsys.readouterr().err
    assert f"--out {out}: could not write the result (No space left on device)" in err
    assert _whole(out) == "old" and (out / "overlay.mp4").exists()
    assert _stray(tmp_path) == []


def test_a_symlinked_output_folder_is_switched_at_its_target(video, tmp_path):
    real = tmp_path / "real"
    _old_result(real)
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    assert main(_args(video, link)) == 0
    assert link.is_symlink() and _whole(real) == "new"
    assert _stray(tmp_path) == []


def test_unfit_folders_are_refused_before_the_work(video, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    assert main(_args(video, out)) == 1
    assert "is not a file; a result folder is replaced whole" in capsys.readouterr().err
    (out / "sub").rmdir()
    monkeypatch.setattr(os.path, "ismount", lambda p: Path(p) == out)
    assert main(_args(video, out)) == 1
    assert "is a mount point" in capsys.readouterr().err
    monkeypatch.undo()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == tmp_path else real_access(p, m))
    assert main(_args(video, out)) == 1
    err = capsys.readouterr().err
    assert f"--out {out}: the result is built beside it" in err and f"{tmp_path} is not writable" in err


def test_what_dead_runs_left_is_cleaned_and_a_moved_aside_result_put_back(tmp_path):
    dead = 2 ** 22 + 12345  # above the default pid_max: no such process
    assert not Path(f"/proc/{dead}").exists()
    (tmp_path / f".motionrecon-out.{dead}.new.abc").mkdir()
    aside = tmp_path / f".motionrecon-out.{dead}.old.def"
    aside.mkdir()
    (aside / "motion.bvh").write_text("previous")
    (tmp_path / f".motionrecon-f.json.{dead}.tmp.ghi").write_text("partial")
    mine = tmp_path / (staging_name("out", "new") + "live")
    mine.mkdir()  # a live run's (this process'): kept
    clean_stale(tmp_path)
    assert (tmp_path / "out" / "motion.bvh").read_text() == "previous"
    assert _stray(tmp_path) == [mine.name]


def _default_signals() -> None:
    # A user's Ctrl-C and kill reach the command with their default handling; a test run started
    # in the background of a non-interactive shell (`make test &`) ignores SIGINT, and so would
    # its children (the command keeps an ignored SIGINT ignored, as a program run by nohup must).
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


def _reconstruct_killed(video: Path, out: Path, sig: int, delay: float) -> int:
    proc = subprocess.Popen([sys.executable, "-m", "motionrecon", *_args(video, out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals)
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    return proc.returncode


def _run_time(video: Path, out: Path) -> float:
    """Seconds a whole reconstruct process takes here (the signals' moments are drawn within it):
    the fastest of three runs, since the first in a fresh tree (cold caches, bytecode compiled)
    can take long enough that every later, warm run ends before its drawn moment."""
    times = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "motionrecon", *_args(video, out)], check=True,
                       capture_output=True)
        times.append(time.perf_counter() - start)
    return min(times)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_at_random_moments_one_whole_result_and_nothing_left(video, tmp_path, sig, code):
    rng = random.Random(sig)
    seen = set()
    codes = []
    took = _run_time(video, tmp_path / "timed")
    for i in range(6):
        out = tmp_path / f"out{i}"
        _old_result(out)
        # A signal in the run's first moments (Python still starting, the CLI's handlers not in
        # yet) or after the result is in (the interpreter shutting down) ends it the default
        # way (-sig), with nothing half-written either; most moments fall inside the work.
        rc = _reconstruct_killed(video, out, sig, rng.uniform(0.3, 0.9) * took)
        assert rc in (0, code, -sig), rc
        codes.append(rc)
        seen.add(_whole(out))
        assert (out / "notes.txt").read_text() == "mine"
        assert _stray(tmp_path) == []
    assert code in codes, codes  # most moments fall inside the work


def test_killed_at_random_moments_the_next_run_cleans_up(video, tmp_path):
    rng = random.Random(9)
    took = _run_time(video, tmp_path / "timed")
    out = tmp_path / "out"
    _old_result(out)
    for _ in range(4):
        rc = _reconstruct_killed(video, out, signal.SIGKILL, rng.uniform(0.1, 1.0) * took)
        assert rc in (0, -signal.SIGKILL)
        clean_stale(tmp_path)  # what the next run beside it does first
        _whole(out)
        assert _stray(tmp_path) == []
    assert main(_args(video, out)) == 0
    assert _whole(out) == "new" and _stray(tmp_path) == []


def test_an_internal_error_is_one_line_and_its_traceback_a_file(video, tmp_path, monkeypatch, capsys):
    from motionrecon import cli

    def bug(*a, **k):
        raise RuntimeError("a bug of ours")

    monkeypatch.setattr(cli, "_run_reconstruct", bug)
    assert main(_args(video, tmp_path / "out")) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "internal error (RuntimeError: a bug of ours)" in err
    saved = Path(err.split("the traceback is in ")[1].split(" — ")[0])
    text = saved.read_text()
    saved.unlink()
    assert "Traceback" in text and "a bug of ours" in text and "reconstruct" in text
    assert not (tmp_path / "out").exists()


def test_outputs_are_byte_identical_for_any_thread_count(video, tmp_path):
    outs = []
    for threads in ("1", "2", "0"):
        out = tmp_path / f"t{threads}"
        assert main(_args(video, out, "--threads", threads)) == 0
        outs.append(out)
    for name in ("motion.bvh", "cameras.json"):
        first = (outs[0] / name).read_bytes()
        assert all((o / name).read_bytes() == first for o in outs[1:]), name


def test_the_folder_keeps_its_mode_and_the_current_folder_is_refused(video, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    _old_result(out)
    out.chmod(0o750)
    assert main(_args(video, out)) == 0
    assert (out.stat().st_mode & 0o777) == 0o750
    monkeypatch.chdir(out)
    assert main(_args(video, Path("."))) == 1
    assert "is the current folder or holds it" in capsys.readouterr().err
    assert _whole(out) == "new"


def test_a_file_saved_during_the_switch_is_moved_across_not_lost(tmp_path):
    from motionrecon._swap import _merge_aside

    aside, target = tmp_path / "aside", tmp_path / "target"
    aside.mkdir()
    target.mkdir()
    (aside / "motion.bvh").write_text("old result")
    (aside / "notes.txt").write_text("carried")
    (target / "notes.txt").write_text("carried")  # (the hard link)
    (aside / "draft.txt").write_text("saved meanwhile")
    _merge_aside(aside, target, ("motion.bvh",))
    assert not aside.exists()
    assert (target / "draft.txt").read_text() == "saved meanwhile" and not (target / "motion.bvh").exists()


def test_a_stray_entry_with_an_absurd_pid_is_cleaned_not_a_crash(tmp_path):
    (tmp_path / ".motionrecon-out.99999999999999999999.new.x").mkdir()
    clean_stale(tmp_path)
    assert _stray(tmp_path) == []


def test_an_ignored_sigint_stays_ignored(video, tmp_path):
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert main(_args(video, tmp_path / "out")) == 0
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_no_figures_leaves_them_out_and_an_old_results_do_not_survive(video, tmp_path):
    import cv2

    out = tmp_path / "out"
    assert main(_args(video, out)) == 0
    img = cv2.imread(str(out / "errors.png"))
    assert img is not None and img.shape[:2] == (400, 800) and img.std() > 5  # a drawn figure, not a blank
    assert main(_args(video, out, "--no-figures")) == 0
    assert not (out / "errors.png").exists() and not (out / "overlay.png").exists()
    assert (out / "motion.bvh").exists() and (out / "report.json").exists()


def test_a_parent_that_cannot_hold_a_folder_is_refused_before_the_work(video, tmp_path, capsys):
    assert main(_args(video, Path("/proc/motionrecon-nope"))) == 1
    err = capsys.readouterr().err
    assert "--out /proc/motionrecon-nope: the result is built beside it" in err and "/proc cannot hold" in err
    assert "[Errno" not in err


def test_a_signal_while_the_folder_switch_module_is_half_imported(monkeypatch):
    # The command line's handler looks the folder switch up without importing it; a signal that
    # lands while that module is being imported finds it without its functions yet (the random
    # moments above met that as an internal error, exit status 70). It is then no switch: the
    # signal is the user's interrupt.
    import types

    from motionrecon import cli

    monkeypatch.setitem(sys.modules, "motionrecon._swap", types.ModuleType("motionrecon._swap"))
    monkeypatch.setattr(cli, "_signalled", [])
    with pytest.raises(KeyboardInterrupt):
        cli._on_signal(signal.SIGINT, None)
    assert cli._signalled == [signal.SIGINT]


def test_a_close_library_choice_is_said() -> None:
    # The best clip and the best of another kind 4 % apart (the street video's walk and kick): a note that
    # says to check; 30 % apart: nothing. report.md names the reference either way.
    from motionrecon.outputs import _reference_lines, close_choice

    ranking = [{"clip": "walk", "score": 1.40e-3, "events": ["off", "strike"]},
               {"clip": "kick", "score": 1.45e-3, "events": ["impact", "off", "strike"]}]
    choice = {"clip": "walk", "score": 1.40e-3, "ranking": ranking}
    assert "walk 0.0014, kick 0.00145: 4% apart" in close_choice(choice)
    far = {**choice, "ranking": [ranking[0], {"clip": "kick", "score": 1.82e-3}]}
    assert close_choice(far) == ""
    assert close_choice({"ranking": [ranking[0]]}) == "" and close_choice(None) == ""
    # Two kicks as close: the same kind of motion, nothing to check.
    kicks = {**choice, "ranking": [{**ranking[1], "clip": "kick 1"}, {**ranking[1], "clip": "kick 2"}]}
    assert close_choice(kicks) == ""
    lines = _reference_lines({"reference": "/lib/walk.bvh", "reference_range": [0.8, 1.9],
                              "reference_choice": choice})
    assert lines[0] == "Reference: /lib/walk.bvh 0.800-1.900 s"
    assert lines[2].startswith("A close choice: the library's best clip and its best of another kind")
    # The runner-up the best clip's own mirror image (--mirrored): the kick behind it is compared.
    mirrored = {**choice, "ranking": [ranking[0], {**ranking[0], "clip": "walk (mirrored)",
                                                   "score": 1.41e-3}, ranking[1]]}
    assert "walk 0.0014, kick 0.00145: 4% apart" in close_choice(mirrored)
    # A clip given (--reference without keytimes) has no ranking: its part was found, not chosen.
    found = _reference_lines({"reference": "/clips/walk.bvh", "reference_range": [0.8, 1.9],
                              "reference_choice": {"clip": "walk", "score": 1.4e-3}})
    assert found[1].startswith("Part found by aligning the clip to the video: alignment score 0.0014")
    # The alignment's own span (what the command prints) beside the whole-frame part.
    spanned = _reference_lines({"reference": "/clips/walk.bvh", "reference_range": [0.833, 1.967],
                                "reference_choice": {"clip": "walk", "score": 1.4e-3,
                                                     "window_s": [0.84, 1.96]}})
    assert "the video matched to its 0.840-1.960 s, alignment score 0.0014" in spanned[1]
    assert not any("library" in line for line in found)
    looped = _reference_lines({"reference": "/clips/walk.bvh", "reference_range": [0.8, 5.9],
                               "reference_looped": {"cycle_s": [1.0, 2.1], "period_s": 1.1, "copies": 3}})
    assert looped[0] == "Reference: /clips/walk.bvh 0.800-5.900 s of the clip looped (below)"
