"""The actor's proportions as unknowns of the whole-clip solve (motionrecon.proportions)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core
from motionrecon.errors import InvalidArgumentError
from motionrecon.features import TrackingCamera, synthesize_features
from motionrecon.keytimes import load_keytimes
from motionrecon.proportions import CMU_GROUPS, offset_groups, scaled_skeleton
from motionrecon.reconstruct import ReconstructOptions, reconstruct

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


def test_groups_cover_the_cmu_segments_and_nothing_else(kick: mr.Motion) -> None:
    s = kick.skeleton
    groups, names = offset_groups(s)
    assert names == list(CMU_GROUPS)
    assert len(groups) == s.num_points
    for g, name in enumerate(names):
        assert sorted(p for p, k in zip(s.point_names, groups) if k == g) == sorted(CMU_GROUPS[name])
    assert groups[s.point_index("LeftFingerBase")] == -1 and groups[s.point_index("Hips")] == -1
    other = _core.Skeleton(["pelvis", "knee"], [-1, 0], np.array([[0.0, 0.0, 0.0], [0.0, -0.4, 0.0]]))
    assert offset_groups(other) == ([], [])


def test_scaled_skeleton_scales_each_group_by_its_factor(kick: mr.Motion) -> None:
    s = kick.skeleton
    groups, names = offset_groups(s)
    logs = np.zeros(len(names))
    assert scaled_skeleton(s, groups, logs) is s
    logs[names.index("shins")] = np.log(0.9)
    logs[names.index("feet")] = np.log(1.2)
    t = scaled_skeleton(s, groups, logs)
    shin = s.point_index("LeftFoot")
    assert np.allclose(t.offsets[shin], 0.9 * s.offsets[shin])
    toe_end = s.end_site_names.index("RightToeBase_End")
    assert np.allclose(t.end_site_offsets[toe_end], 1.2 * s.end_site_offsets[toe_end])
    thigh = s.point_index("LeftLeg")
    assert np.allclose(t.offsets[thigh], s.offsets[thigh])


def kick_inputs(shins: float, forearms: float):
    """10_01's kick as reference; the video shows 10_02's kick performed by an actor whose shins
    and forearms are these factors of the reference skeleton's (30 Hz, 1.5 px)."""
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    truth = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    groups, names = offset_groups(truth.skeleton)
    logs = np.zeros(len(names))
    logs[names.index("shins")], logs[names.index("forearms")] = np.log(shins), np.log(forearms)
    actor = scaled_skeleton(truth.skeleton, groups, logs)
    truth = mr.Motion(actor, truth.frame_time, truth.root_positions, truth.rotations)
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    camera = TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0, focal_length=2.0)
    feats = synthesize_features(truth, camera, fps=30.0, noise_px=1.5, occlusion=0.0, seed=3, start=2.25,
                                end=3.45)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    return reference, feats, rk, vk


@pytest.fixture(scope="module")
def other_actor():
    return kick_inputs(0.92, 1.08)


def test_the_solve_finds_shorter_shins_and_the_output_carries_them(other_actor) -> None:
    reference, feats, rk, vk = other_actor
    r = reconstruct(reference, feats, rk, vk)
    assert r.proportions is not None and set(r.proportions) == set(CMU_GROUPS)
    assert r.proportions["shins"] < 0.98
    assert r.proportions["forearms"] > 1.02
    for name, v in r.proportions.items():
        assert 0.85 < v < 1.15, name
    # The output motion is on the skeleton found: its shins are the reference's times the scale.
    s, t = reference.skeleton, r.motion.skeleton
    shin = s.point_index("RightFoot")
    expected = r.proportions["shins"] * np.linalg.norm(s.offsets[shin])
    assert np.linalg.norm(t.offsets[shin]) == pytest.approx(expected)
    held = reconstruct(reference, feats, rk, vk, ReconstructOptions(proportions="reference"))
    assert held.proportions is None
    assert np.allclose(held.motion.skeleton.offsets, s.offsets)


@pytest.mark.parametrize("change, message", [
    ({"proportions": "free"}, "ReconstructOptions.proportions"),
    ({"proportion_sigma": 0.0}, "ReconstructOptions.proportion_sigma"),
    ({"proportion_sigma": 0.5}, "ReconstructOptions.proportion_sigma")])
def test_bad_options_are_named(other_actor, change: dict, message: str) -> None:
    reference, feats, rk, vk = other_actor
    with pytest.raises(InvalidArgumentError, match=message):
        reconstruct(reference, feats, rk, vk, ReconstructOptions(**change))


def test_the_reference_subject_keeps_the_reference_proportions() -> None:
    """The same person as the reference: freeing the lengths lowers the objective by less than
    the evidence asked for, so the reference's are held (and the evidence is reported)."""
    import sys

    reconstruct_module = sys.modules["motionrecon.reconstruct"]
    r = reconstruct(*kick_inputs(1.0, 1.0))
    evidence = r.branches["proportion_evidence"]
    assert 0.0 <= evidence < reconstruct_module.PROPORTION_EVIDENCE
    assert r.proportions is None
    r = reconstruct(*kick_inputs(0.92, 1.08))
    assert r.branches["proportion_evidence"] >= reconstruct_module.PROPORTION_EVIDENCE


def test_a_long_clip_decides_on_every_stride_th_frame(other_actor, monkeypatch) -> None:
    """Above PROPORTION_FRAMES video frames the lengths are decided on a strided subset, then
    every frame is solved with them held: the same shorter shins, the output on them."""
    import sys

    reconstruct_module = sys.modules["motionrecon.reconstruct"]
    reference, feats, rk, vk = other_actor
    whole = reconstruct(reference, feats, rk, vk)
    # (Every 2nd frame: 19 of 37. Every 3rd, 13 frames, shows the shins with an evidence near
    # PROPORTION_EVIDENCE: 40 without the reference's timing in the prior, 28 with it.)
    monkeypatch.setattr(reconstruct_module, "PROPORTION_FRAMES", feats.num_frames - 1)
    iterations, pair = [], reconstruct_module._free_and_held

    def counted_pair(run, options, num_threads):
        iterations.append(options.max_iterations)
        return pair(run, options, num_threads)

    monkeypatch.setattr(reconstruct_module, "_free_and_held", counted_pair)
    r = reconstruct(reference, feats, rk, vk)
    # The subset's pair runs to the last millimetre, its choice then held in every solve (the
    # camera's pair, on the middle frames, is rough).
    rough = reconstruct_module.FIRST_PASS_ITERATIONS[0]
    assert iterations[0] == rough and iterations[1] > rough
    assert r.proportions is not None and r.proportions["shins"] < 0.98
    assert r.proportions["shins"] != whole.proportions["shins"]  # (another solve found them)
    assert r.proportions["shins"] == pytest.approx(whole.proportions["shins"], abs=0.02)
    assert r.clip.theta.shape == whole.clip.theta.shape
    shin = reference.skeleton.point_index("LeftFoot")
    expected = r.proportions["shins"] * np.linalg.norm(reference.skeleton.offsets[shin])
    assert np.linalg.norm(r.motion.skeleton.offsets[shin]) == pytest.approx(expected)


def test_virtual_points_scale_with_their_segments(kick: mr.Motion) -> None:
    from motionrecon.keypoints import with_virtual_points
    from motionrecon.proportions import VIRTUAL_GROUPS

    s = with_virtual_points(kick.skeleton, kick.slice(0, 60), list(VIRTUAL_GROUPS))
    groups, names = offset_groups(s)
    for point, group in VIRTUAL_GROUPS.items():
        assert groups[s.point_index(point)] == names.index(group), point


def test_every_path_decides_on_evidence_and_a_reference_root_holds_them(other_actor) -> None:
    """The lengths' free/held pair runs whatever the options (here no noise measure, no
    fault search, no timewarp refinement: the first solve is the last); with root="reference"
    (the reference's hip height) or an actor skeleton given the proportions are held."""
    from motionrecon.retime import RetimeOptions

    reference, feats, rk, vk = other_actor
    plain = ReconstructOptions(adapt_to_noise=False, repair_faults=False, retime=RetimeOptions(rounds=0))
    r = reconstruct(reference, feats, rk, vk, plain)
    assert "proportion_evidence" in r.branches and r.proportions is not None
    r = reconstruct(reference, feats, rk, vk, ReconstructOptions(root="reference"))
    assert r.proportions is None and "proportion_evidence" not in r.branches
    # An actor skeleton given is the actor's: held as given.
    r = reconstruct(reference, feats, rk, vk, ReconstructOptions(actor=reference.skeleton.scaled(1.02)))
    assert r.proportions is None and "proportion_evidence" not in r.branches
    assert np.allclose(r.motion.skeleton.offsets, 1.02 * reference.skeleton.offsets)


def test_the_lengths_are_decided_once_by_the_first_solve_after_a_refinement(other_actor, monkeypatch) -> None:
    """With the timewarp refined (the default two rounds) the free/held pair is the rough solve
    between the refinements; the final solve then runs once, with the lengths it kept free."""
    import sys

    reconstruct_module = sys.modules["motionrecon.reconstruct"]
    reference, feats, rk, vk = other_actor
    pairs, solves, refinements = [], [], []
    pair, solve = reconstruct_module._free_and_held, reconstruct_module.solve_clip
    refine = reconstruct_module.refine_timewarp

    def counted_pair(run, options, num_threads):
        pairs.append((options.max_iterations, len(solves), len(refinements)))
        return pair(run, options, num_threads)

    def counted_refine(*args, **kwargs):
        refinements.append(1)
        return refine(*args, **kwargs)

    def counted_solve(*args, **kwargs):
        solves.append(len(args[12]) if len(args) > 12 else 0)  # the offset groups it estimates
        return solve(*args, **kwargs)

    monkeypatch.setattr(reconstruct_module, "_free_and_held", counted_pair)
    monkeypatch.setattr(reconstruct_module, "solve_clip", counted_solve)
    monkeypatch.setattr(reconstruct_module, "refine_timewarp", counted_refine)
    r = reconstruct(reference, feats, rk, vk)
    assert r.proportions is not None and r.retimed is not None
    # The camera's pair (the first solve), then the lengths' pair, both rough.
    rough = reconstruct_module.FIRST_PASS_ITERATIONS[0]
    assert [iterations for iterations, _, _ in pairs] == [rough, rough]
    # The camera's pair before any refinement, the lengths' after the first of the two.
    assert [done for _, _, done in pairs] == [0, 1] and len(refinements) == 2
    after = solves[pairs[1][1] + 2:]
    assert len(after) == 1 and after[0] > 0
