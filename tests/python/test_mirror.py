"""Mirror images of clips (motionrecon.mirror): a left-footed kick from a right-footed one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core
from motionrecon.cli import main
from motionrecon.evaluate import evaluate
from motionrecon.features import TrackingCamera, save_features, synthesize_features
from motionrecon.keytimes import check_keytime_pair, load_keytimes, save_keytimes
from motionrecon.library import MotionLibrary
from motionrecon.mirror import mirror_keytimes, mirror_motion, mirror_skeleton, side_partner
from motionrecon.profiles import shipped_profiles
from rig_layouts import layout_motion

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
REF = DATA / "cmu_10_01_soccer_kick.bvh"
ACTOR = DATA / "cmu_10_02_soccer_kick.bvh"


@pytest.mark.parametrize("name, partner", [
    ("LeftUpLeg", "RightUpLeg"), ("RightHandIndex1", "LeftHandIndex1"), ("LHipJoint", "RHipJoint"),
    ("mixamorig:LeftArm", "mixamorig:RightArm"), ("upper_arm.L", "upper_arm.R"), ("foot_r", "foot_l"),
    ("Hand_L", "Hand_R"), ("Hand_L_End", "Hand_R_End"), ("L_Hip", "R_Hip"), ("l_hip", "r_hip"),
    ("left_knee", "right_knee"),
    ("LowerBack", "LowerBack"), ("Spine1", "Spine1"), ("Head", "Head")])
def test_side_partners_by_name(name: str, partner: str) -> None:
    assert side_partner(name) == partner
    assert side_partner(partner) == name


def _reflects_onto_partners(clip: mr.Motion) -> None:
    mirrored = mirror_motion(clip)
    s, m = clip.skeleton, mirrored.skeleton
    p = _core.Kinematics(s).forward(clip.root_positions, clip.rotations)
    q = _core.Kinematics(m).forward(mirrored.root_positions, mirrored.rotations)
    # (partners by their joints; an End Site's is the one under its joint's partner)
    joints = [s.joint_names.index(side_partner(n)) for n in s.joint_names]
    np.testing.assert_allclose(q[:, :s.num_joints], p[:, joints] * np.array([-1.0, 1.0, 1.0]), atol=1e-9)
    ends = s.end_site_parents
    for e, j in enumerate(ends):
        (partner,) = [k for k, jj in enumerate(ends) if jj == joints[j]]
        np.testing.assert_allclose(q[:, s.num_joints + e],
                                   p[:, s.num_joints + partner] * np.array([-1, 1, 1]), atol=1e-9)


@pytest.mark.parametrize("layout", ["mixamo", "bandai_namco", "lafan1"])
def test_every_shipped_layout_mirrors(layout: str) -> None:
    # Mixamo's mixamorig:Left..., Bandai-Namco's ..._L suffixes (End Sites Hand_L_End), LAFAN1's.
    clip = layout_motion(mr.load_bvh(REF).slice(0, 60), shipped_profiles()[layout])
    _reflects_onto_partners(clip)


def test_the_mirror_reflects_every_point_onto_its_partner() -> None:
    clip = mr.load_bvh(REF)
    mirrored = mirror_motion(clip)
    s = clip.skeleton
    partner = [s.point_names.index(side_partner(n)) for n in s.point_names]
    p = _core.Kinematics(s).forward(clip.root_positions, clip.rotations)
    q = _core.Kinematics(mirrored.skeleton).forward(mirrored.root_positions, mirrored.rotations)
    np.testing.assert_allclose(q, p[:, partner] * np.array([-1.0, 1.0, 1.0]), atol=1e-12)
    assert mirrored.skeleton.joint_names == s.joint_names and mirrored.frame_time == clip.frame_time
    twice = mirror_motion(mirrored)
    np.testing.assert_allclose(twice.rotations, clip.rotations, atol=1e-15)
    np.testing.assert_allclose(twice.skeleton.offsets, s.offsets, atol=0)


def test_the_dof_map_holds_for_the_mirror() -> None:
    # A rotation about axis a by t mirrors to one about M a by -t: where the partner's axis is
    # -M a (x, or the map's tilted hinges, mirrored between the sides) the DOF keeps its value,
    # where it is M a (y, z) it changes sign; so does the root's x translation. The DOF
    # displacement between two mirrored poses is then the partners' one with those signs: the
    # map's hinges stay hinges.
    clip = mr.load_bvh(REF)
    a, b = clip.slice(0, 100), clip.slice(300, 400)
    d = _core.dof_displacement(a, b)
    dm = _core.dof_displacement(mirror_motion(a), mirror_motion(b))
    dof_map = clip.skeleton.dof_map
    names = clip.skeleton.joint_names
    expected = np.zeros_like(d)
    if dof_map.root_translation:
        expected[:, :3] = d[:, :3] * np.array([-1.0, 1.0, 1.0])
    checked = 0
    for j, n in enumerate(names):
        k, off = dof_map.joint_dofs[j], dof_map.joint_offsets[j]
        if k == 0:
            continue
        p = names.index(side_partner(n))
        mirrored_axes = dof_map.axes(j) * np.array([-1.0, 1.0, 1.0])
        sign = -np.sum(mirrored_axes * dof_map.axes(p), axis=1)
        np.testing.assert_allclose(np.abs(sign), 1.0, atol=1e-9)
        expected[:, off:off + k] = d[:, dof_map.joint_offsets[p]:dof_map.joint_offsets[p] + k] * sign
        checked += k
    assert checked >= 30
    np.testing.assert_allclose(dm, expected, atol=1e-9)


def test_a_skeleton_without_both_sides_has_no_mirror() -> None:
    smpl = _core.Skeleton(["Pelvis", "L_Hip", "ROOTLESS"], [-1, 0, 0],
                          np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]]))
    with pytest.raises(mr.InvalidArgumentError, match="'L_Hip' has no partner 'R_Hip'"):
        mirror_skeleton(smpl)  # (not reflected onto itself: a left joint on the right)
    s = _core.Skeleton(["Hips", "Spine", "LeftArm"], [-1, 0, 1],
                       np.array([[0, 0, 0], [0, 0.2, 0], [0.2, 0, 0]]))
    with pytest.raises(mr.InvalidArgumentError, match="'LeftArm' has no partner 'RightArm'"):
        mirror_skeleton(s)
    lopsided = _core.Skeleton(["Hips", "LeftArm", "Spine", "RightArm"], [-1, 0, 0, 2],
                              np.array([[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [-0.2, 0, 0]]))
    with pytest.raises(mr.InvalidArgumentError, match="do not mirror each other"):
        mirror_skeleton(lopsided)


def test_mirrored_keytimes_trade_the_feet_and_the_mismatch_says_so() -> None:
    keys = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json")
    m = mirror_keytimes(keys)
    assert m.groups["left_foot"].events == keys.groups["right_foot"].events
    assert m.groups["left_foot"].joints == tuple(side_partner(j) for j in keys.groups["right_foot"].joints)
    assert m.groups["right_foot"].times == keys.groups["left_foot"].times
    reference = load_keytimes(REF.with_suffix(".keytimes.json")).window(4.2, 5.7)
    video = keys.window(2.25, 3.45)
    check_keytime_pair(reference, video)
    with pytest.raises(mr.InvalidArgumentError, match="with left and right exchanged they match"):
        check_keytime_pair(reference, mirror_keytimes(video))
    check_keytime_pair(mirror_keytimes(reference), mirror_keytimes(video))


@pytest.fixture(scope="module")
def left_footed():
    """A left-footed kick: CMU 10_02's, mirrored, filmed 60 degrees from the front, 15 down."""
    truth = mirror_motion(mr.load_bvh(ACTOR))
    camera = TrackingCamera(azimuth=60.0, elevation=15.0, distance=6.0)
    f = synthesize_features(truth, camera, fps=25.0, noise_px=2.5, occlusion=0.15, seed=1, start=2.25,
                            end=3.45)
    keys = mirror_keytimes(load_keytimes(ACTOR.with_suffix(".keytimes.json")).window(2.25, 3.45))
    return truth, f, keys


def test_the_mirrored_reference_reconstructs_a_left_footed_kick(left_footed) -> None:
    # The mirror of the right-footed pairing seen from the other side (-60 degrees): the same
    # problem up to the skeleton's small left / right differences and the noise.
    truth, f, keys = left_footed
    ref = mr.load_bvh(REF)
    reference = ref.slice(round(4.2 * ref.fps), round(5.7 * ref.fps) + 1)
    ref_keys = load_keytimes(REF.with_suffix(".keytimes.json")).window(4.2, 5.7)
    names = [n for n in f.point_names if n in truth.skeleton.point_names]
    r = mr.reconstruct(mirror_motion(reference), f, mirror_keytimes(ref_keys), keys)
    mirrored = evaluate(r.motion, truth, 2.25, names, keys).mpjpe_features_mm
    actor = mr.load_bvh(ACTOR)
    other_side = TrackingCamera(azimuth=-60.0, elevation=15.0, distance=6.0)
    g = synthesize_features(actor, other_side, fps=25.0, noise_px=2.5, occlusion=0.15, seed=1, start=2.25,
                            end=3.45)
    plain_keys = load_keytimes(ACTOR.with_suffix(".keytimes.json")).window(2.25, 3.45)
    plain = evaluate(mr.reconstruct(reference, g, ref_keys, plain_keys).motion, actor, 2.25, names,
                     plain_keys).mpjpe_features_mm
    assert mirrored < 1.15 * plain
    with pytest.raises(mr.InvalidArgumentError, match="mirror the reference"):
        mr.reconstruct(reference, f, ref_keys, keys)


def test_the_library_with_mirrors_ranks_a_mirrored_kick_first(left_footed) -> None:
    _, f, _ = left_footed
    library = MotionLibrary.from_directory(DATA)
    both = library.with_mirrors()
    assert len(both.clips) == 2 * len(library.clips)
    assert both.with_mirrors().clips == both.clips  # a mirror is not mirrored again
    # (10_02's own takes left out: the video is its mirror image)
    ranked = both.rank(f, exclude={"cmu_10_02_soccer_kick": (0.0, 1e3),
                                   "cmu_10_02_soccer_kick (mirrored)": (2.15, 3.55)})
    assert ranked[0].clip.mirrored and "kick" in ranked[0].clip.name


def test_the_command_line_mirrors_the_reference(left_footed, tmp_path: Path, capsys) -> None:
    _, f, keys = left_footed
    save_features(f, tmp_path / "f.json")
    save_keytimes(keys, tmp_path / "k.json")
    common = ["--features", str(tmp_path / "f.json"), "--keytimes", str(tmp_path / "k.json"), "--quiet",
              "--no-figures", "--threads", "1"]
    assert main(["reconstruct", "--reference", str(REF), "--reference-range", "4.2:5.7", "--out",
                 str(tmp_path / "plain"), *common]) == 1
    assert "--mirror-reference" in capsys.readouterr().err
    assert not (tmp_path / "plain").exists()
    assert main(["reconstruct", "--reference", str(REF), "--reference-range", "4.2:5.7", "--mirror-reference",
                 "--out", str(tmp_path / "m"), *common]) == 0
    report = json.loads((tmp_path / "m" / "report.json").read_text())
    assert report["inputs"]["reference_mirrored"] is True
    assert main(["reconstruct", "--reference", str(REF), "--mirrored", "--out", str(tmp_path / "x"),
                 *common]) == 1
    assert "--mirror-reference" in capsys.readouterr().err
    assert main(["reconstruct", "--library", str(DATA), "--mirror-reference", "--features",
                 str(tmp_path / "f.json"), "--out", str(tmp_path / "y"), "--quiet"]) == 1
    assert "--mirrored" in capsys.readouterr().err
    assert main(["keytimes", "--reference", str(REF), "--mirrored", "--features", str(tmp_path / "f.json"),
                 "--out", str(tmp_path / "k2.json")]) == 1
    assert "--mirrored" in capsys.readouterr().err and not (tmp_path / "k2.json").exists()
