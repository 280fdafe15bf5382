"""Finding the video's part of a reference clip and its keytimes (motionrecon.align) and
ranking a motion library's clips (motionrecon.library)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.accuracy import HARD, Condition, pairing_inputs
from motionrecon.align import align_reference, warp_path
from motionrecon.library import INDEX_NAME, MotionLibrary

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


def _event_errors(estimated: mr.Keytimes, truth: mr.Keytimes, fps: float) -> np.ndarray:
    """Per true event, video frames to the nearest estimated event of the same group and kind."""
    out = []
    for name, g in truth.groups.items():
        est = estimated.groups.get(name)
        for t, e in zip(g.times, g.events):
            cand = [te for te, ee in zip(est.times, est.events) if ee == e] if est is not None else []
            out.append(min(abs(te - t) for te in cand) * fps if cand else np.inf)
    return np.array(out)


def _clip(name: str):
    m = mr.load_bvh(DATA / f"{name}.bvh")
    return m, mr.load_keytimes(DATA / f"{name}.keytimes.json", m.skeleton)


def test_warp_path_follows_the_cheap_diagonal() -> None:
    # A cost that is low along j = k + 5 for the first half, then j = 2k - 15 (twice as fast).
    f, m = 30, 60
    path = np.array([k + 5 if k < 20 else 2 * k - 15 for k in range(f)])
    cost = np.ones((f, m))
    cost[np.arange(f), path] = 0.0
    j, score = warp_path(cost, slope_penalty=0.1)
    assert np.array_equal(j, path)
    assert score == 0.0
    with pytest.raises(mr.InvalidArgumentError, match="nothing to align"):
        warp_path(np.ones((0, 4)))


def test_a_kick_finds_its_part_of_another_kick_and_its_keytimes() -> None:
    # The harder protocol's video of CMU 10_02's kick against the whole of CMU 10_01.
    x = pairing_inputs(DATA, "cmu_10_01_soccer_kick", "cmu_10_02_soccer_kick", "impact", 0, 0, HARD)
    ref, keys = _clip("cmu_10_01_soccer_kick")
    a = align_reference(ref, keys, x.features)
    w0, w1 = x.windows["reference"]
    assert max(a.start, w0) < min(a.end, w1)  # overlaps the part the suite pairs it with
    err = _event_errors(a.keytimes, x.video_keytimes, x.features.fps)
    assert np.mean(err <= 2.0) >= 0.75, err
    # The reference's own keytimes of that part, in its time, with the same events.
    mr.keytimes.check_keytime_pair(a.reference_keytimes, a.keytimes)
    assert np.all(np.diff(a.reference_times) >= 0.0) and a.score > 0.0


def test_a_hop_found_in_the_rest_of_its_own_take() -> None:
    # Leave-one-out: the video's own hops of CMU 01_01 are excluded; other hops are found and
    # every take-off, landing, strike and off lands within 2 video frames of the truth's.
    x = pairing_inputs(DATA, "cmu_01_01_forward_jumps", "cmu_01_01_forward_jumps", "takeoff", 0, 2,
                       Condition())
    ref, keys = _clip("cmu_01_01_forward_jumps")
    t0, t1 = x.windows["target"]
    a = align_reference(ref, keys, x.features, exclude=(t0 - 0.1, t1 + 0.1))
    assert a.end < t0 - 0.1 or a.start > t1 + 0.1
    err = _event_errors(a.keytimes, x.video_keytimes, x.features.fps)
    assert len(err) >= 10 and np.all(err <= 2.0), err


def test_bad_alignments_are_named() -> None:
    x = pairing_inputs(DATA, "cmu_10_04_walk", "cmu_10_04_walk", "strike", 0, 2, Condition())
    ref, keys = _clip("cmu_10_04_walk")
    with pytest.raises(mr.InvalidArgumentError, match="max_fps"):
        align_reference(ref, keys, x.features, max_fps=0.0)
    with pytest.raises(mr.InvalidArgumentError, match="excluded"):
        align_reference(ref, keys, x.features, exclude=(-1.0, ref.duration + 1.0))
    short = ref.slice(0, 20)
    with pytest.raises(mr.InvalidArgumentError, match="twice as long"):
        align_reference(short, keys.window(0.0, short.duration), x.features)


def test_the_library_ranks_the_walk_first_for_a_walk(tmp_path: Path) -> None:
    # A library of a kick, the walk and the jumps (without side-cars for the kick: detected);
    # a walk video from the walk's own take, its step excluded.
    for name in ("cmu_10_01_soccer_kick", "cmu_10_04_walk", "cmu_01_01_forward_jumps"):
        shutil.copy(DATA / f"{name}.bvh", tmp_path)
        if name != "cmu_10_01_soccer_kick":
            shutil.copy(DATA / f"{name}.keytimes.json", tmp_path)
    lib = MotionLibrary.from_directory(tmp_path)
    assert [c.name for c in lib.clips] == ["cmu_01_01_forward_jumps", "cmu_10_01_soccer_kick",
                                           "cmu_10_04_walk"]
    assert lib.clip("cmu_10_01_soccer_kick").detected and not lib.clip("cmu_10_04_walk").detected
    # (The walk's steps 3 -> 5: the take has another step like it once the video's is excluded;
    # for step 2 it has no complete one, see the next test.)
    x = pairing_inputs(DATA, "cmu_10_04_walk", "cmu_10_04_walk", "strike", 3, 5, Condition())
    t0, t1 = x.windows["target"]
    ranked = lib.rank(x.features, exclude={"cmu_10_04_walk": (t0 - 0.1, t1 + 0.1)})
    assert ranked[0].clip.name == "cmu_10_04_walk"
    assert ranked[0].score < 0.7 * ranked[1].score
    index = lib.index(tmp_path)
    assert (tmp_path / "cmu_10_01_soccer_kick.keytimes.json").exists()
    assert json.loads((tmp_path / INDEX_NAME).read_text()) == index
    assert [e["keytimes_detected"] for e in index["clips"]] == [False, True, False]
    # Each clip's cycle, where it repeats (what the alignment loops for a longer video).
    cycles = {e["name"]: e["cycle_s"] for e in index["clips"]}
    assert cycles["cmu_10_01_soccer_kick"] is None
    assert 1.0 < cycles["cmu_10_04_walk"][1] - cycles["cmu_10_04_walk"][0] < 1.25


def test_an_empty_or_missing_library_is_named(tmp_path: Path) -> None:
    with pytest.raises(mr.InvalidArgumentError, match="no .bvh files"):
        MotionLibrary.from_directory(tmp_path)
    with pytest.raises(mr.InvalidArgumentError, match="not a folder"):
        MotionLibrary.from_directory(tmp_path / "nothing")


def test_a_reference_part_has_two_frames_at_least() -> None:
    from motionrecon.align import Alignment

    ref, keys = _clip("cmu_10_04_walk")
    empty = mr.Keytimes({})
    at_end = Alignment(np.full(5, ref.duration), ref.duration, ref.duration, 1.0, empty, empty)
    part, _, first = at_end.reference_part(ref)
    assert part.num_frames == 2 and first == pytest.approx((ref.num_frames - 2) * ref.frame_time)


def test_carried_keytimes_skip_the_coverage_rule_marked_ones_meet() -> None:
    # The walk's step 2 with its own take excluded and the clip not looped (motionrecon.cycle):
    # what is left of the take has no step that starts like it, and the best path covers the
    # video's start at a fifth of the rest's speed. Marked by hand, such keytimes would be
    # refused (they mark only part of the clips); carried over, they are the alignment's own,
    # and reconstruct with check_coverage=False.
    x = pairing_inputs(DATA, "cmu_10_04_walk", "cmu_10_04_walk", "strike", 0, 2, Condition())
    ref, keys = _clip("cmu_10_04_walk")
    t0, t1 = x.windows["target"]
    a = align_reference(ref, keys, x.features, exclude=(t0 - 0.1, t1 + 0.1), cyclic=False)
    part, part_keys, _ = a.reference_part(ref)
    with pytest.raises(mr.InvalidArgumentError, match="cover only part"):
        mr.reconstruct(part, x.features, part_keys, a.keytimes)
    r = mr.reconstruct(part, x.features, part_keys, a.keytimes,
                       mr.ReconstructOptions(check_coverage=False, warp_ends="scale"))
    assert r.motion.num_frames > 1
