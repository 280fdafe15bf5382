"""Skeleton profiles: the shipped ones, profile files and their errors, profile init, and the whole
command line on a clip of each shipped profile's layout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.cli import main
from motionrecon.errors import FileFormatError, InvalidArgumentError
from motionrecon.profiles import REQUIRED_NAMES, init_profile, load_profile, load_rig, shipped_profiles
from rig_layouts import layout_bvh, run_pipeline

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
# The paper's 40 DOF; LAFAN1's knees and elbows are balls (its rest pose gives no hinge axis).
DOFS = {"cmu": 40, "mixamo": 40, "bandai_namco": 40, "lafan1": 48}


@pytest.fixture(scope="module")
def walk() -> mr.Motion:
    return mr.load_bvh(DATA / "cmu_10_04_walk.bvh")


@pytest.fixture(scope="module")
def layouts(walk, tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("layouts")
    out = {}
    for name, profile in shipped_profiles().items():
        out[name] = folder / f"{name}.bvh"
        out[name].write_text(layout_bvh(walk, profile))
    return out


def test_each_layout_reads_at_its_height_picks_its_profile_and_gets_the_papers_dofs(walk, layouts) -> None:
    cmu = shipped_profiles()["cmu"]
    idx = [walk.skeleton.point_index(n) for n in cmu.feature_points]
    truth = mr.kinematics.forward_kinematics(walk)[:, idx]
    for name, path in layouts.items():
        rigged, profile = load_rig(path)  # LAFAN1's: no height to infer the unit from, its profile's
        assert profile is not None and profile.name == name
        m = rigged
        assert rigged.skeleton.dof_map.num_dofs == DOFS[name], name  # not 3 per joint with channels
        assert len(rigged.skeleton.segment_masses) == 14, name
        idx = [m.skeleton.point_index(n) for n in profile.feature_points]
        got = mr.kinematics.forward_kinematics(rigged)[:, idx]
        np.testing.assert_allclose(got, truth, atol=1e-5, err_msg=name)  # the same person, the same motion
    assert "mixamorig:Hips" in mr.load_bvh(layouts["mixamo"]).skeleton.joint_names
    with pytest.raises(FileFormatError, match="cannot infer the length unit"):
        mr.load_bvh(layouts["lafan1"])  # its rest pose lies along x, as LAFAN1's files do


def test_the_cmu_profile_changes_nothing(walk) -> None:
    applied = shipped_profiles()["cmu"].apply(walk)
    assert applied.skeleton.dof_map.num_dofs == walk.skeleton.dof_map.num_dofs
    for j in range(walk.skeleton.num_joints):
        np.testing.assert_array_equal(applied.skeleton.dof_map.axes(j), walk.skeleton.dof_map.axes(j))
    assert [m.name for m in applied.skeleton.segment_masses] == [m.name for m in walk.skeleton.segment_masses]


def test_a_hinge_turns_about_the_axis_across_the_bone(walk) -> None:
    # The rule's knee and elbow axes on the CMU rig, against the ASF axes of the paper's map:
    # across the bone, and within 35 degrees of CMU's (whose axes are tilted by their rig).
    profile = init_profile(walk.skeleton, "cmu-by-rule")
    dm = profile.dof_map(walk.skeleton)
    rest = walk.skeleton.rest_positions()
    for joint, child in (("LeftLeg", "LeftFoot"), ("RightForeArm", "RightHand")):
        j = walk.skeleton.joint_index(joint)
        axis = dm.axes(j)[0]
        bone = rest[walk.skeleton.point_index(child)] - rest[j]
        assert abs(axis @ bone) < 1e-9 * np.linalg.norm(bone)
        asf = walk.skeleton.dof_map.axes(j)[0]
        assert np.degrees(np.arccos(min(1.0, abs(axis @ asf)))) < 35.0, joint


def test_profile_init_names_each_shipped_layout_as_its_profile_does(layouts) -> None:
    for name, path in layouts.items():
        skeleton = mr.load_bvh(path, scale=0.01 if name == "lafan1" else "auto").skeleton
        guessed = init_profile(skeleton, name)
        shipped = shipped_profiles()[name]
        for cmu in REQUIRED_NAMES:
            assert guessed.names.get(cmu) == shipped.names[cmu], (name, cmu)
        assert guessed.fits(skeleton)


def test_profile_files_round_trip_and_errors_name_the_file_and_field(tmp_path, walk) -> None:
    path = tmp_path / "rig.profile.json"
    shipped_profiles()["mixamo"].save(path)
    again = load_profile(path)
    assert again.names == shipped_profiles()["mixamo"].names and again.source == str(path)
    raw = json.loads(path.read_text())
    for change, message in ((lambda d: d.update(colour="red"), "unknown field 'colour'"),
                            (lambda d: d["names"].update(Hips=None), "'Hips' is needed"),
                            (lambda d: d["names"].update(Nose="x"), "'Nose' is not a CMU point"),
                            (lambda d: d.update(dof={"LeftLeg": "twist"}), '"dof": \'LeftLeg\' must be'),
                            (lambda d: d.update(unit="furlong"), '"unit" must be'),
                            (lambda d: d.update(format="other"), "not a skeleton profile")):
        bad = json.loads(json.dumps(raw))
        change(bad)
        path.write_text(json.dumps(bad))
        with pytest.raises(FileFormatError, match=message) as e:
            load_profile(path)
        assert str(path) in str(e.value)
    with pytest.raises(InvalidArgumentError, match="not a shipped profile"):
        load_profile(tmp_path / "nothing.json")
    # A profile that does not fit says which point, what it named it and how to fix it.
    with pytest.raises(InvalidArgumentError, match=r"'mixamorig:Hips'.*profile init"):
        shipped_profiles()["mixamo"].check(walk.skeleton)


@pytest.mark.parametrize("name", ["cmu", "mixamo", "bandai_namco", "lafan1"])
def test_the_whole_command_line_runs_on_each_layout(walk, name, tmp_path, capsys) -> None:
    r = run_pipeline(walk, shipped_profiles()[name], tmp_path)
    assert r["status"] == {"keytimes": 0, "synth": 0, "reconstruct": 0, "overlay": 0}, capsys.readouterr().err
    assert r["joints"][0] == shipped_profiles()[name].names["Hips"] and r["dofs"] == DOFS[name]
    assert r["frames"] > 100  # 1 s at the reference's 120 Hz
    assert r["mpjpe_mm"] < 20.0  # its own clip as the reference, 2 px noise: about 10 mm (profiles.md)
    if name != "cmu":
        assert f"skeleton profile: {name} (chosen from the joint names)" in capsys.readouterr().out


def test_profile_init_and_check_from_the_command_line(layouts, tmp_path, capsys) -> None:
    out = tmp_path / "mine.json"
    assert main(["profile", "init", str(layouts["bandai_namco"]), "--out", str(out), "--name", "mine"]) == 0
    assert load_profile(out).names["LeftUpLeg"] == "UpperLeg_L"
    assert main(["profile", "check", str(layouts["bandai_namco"]), "--profile", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "profile   mine (given)" in printed and "DOF       40" in printed
    # A profile that does not fit the clip is refused with the fix, before any output.
    assert main(["synth", "--motion", str(layouts["lafan1"]), "--profile", "mixamo", "--out",
                 str(tmp_path / "video")]) == 1
    err = capsys.readouterr().err
    assert "profile 'mixamo' does not fit" in err and "Traceback" not in err
    assert not (tmp_path / "video").exists()


def test_a_library_of_another_rig_is_indexed_with_its_profiles_feet(layouts, tmp_path) -> None:
    folder = tmp_path / "library"
    folder.mkdir()
    (folder / "walk.bvh").write_text(layouts["mixamo"].read_text())
    assert main(["library", "index", str(folder)]) == 0
    keys = mr.load_keytimes(folder / "walk.keytimes.json")
    left = keys.groups["left_foot"]
    assert left.joints[0] == "mixamorig:LeftUpLeg" and len(left.times) > 2


def test_a_video_and_keytimes_named_for_cmu_reconstruct_on_another_rig(layouts, tmp_path, capsys) -> None:
    # Features and keytimes written with CMU names (import, detect, hand-made keytimes) against a
    # Mixamo reference whose side-car also names CMU joints: mapped through the profile.
    video, out = tmp_path / "video", tmp_path / "out"
    assert main(["synth", "--motion", str(DATA / "cmu_10_04_walk.bvh"), "--start", "1", "--end", "2",
                 "--fps", "25", "--out", str(video)]) == 0
    reference = tmp_path / "walk.bvh"
    reference.write_text(layouts["mixamo"].read_text())
    (tmp_path / "walk.keytimes.json").write_text((DATA / "cmu_10_04_walk.keytimes.json").read_text())
    assert main(["reconstruct", "--reference", str(reference), "--features", str(video / "features.json"),
                 "--keytimes", str(video / "keytimes.json"), "--reference-range", "1:2", "--focal", "2",
                 "--no-figures", "--quiet", "--out", str(out)]) == 0, capsys.readouterr().err
    assert mr.load_bvh(out / "motion.bvh").skeleton.joint_names[0] == "mixamorig:Hips"


def test_a_real_detectors_video_reconstructs_on_a_mixamo_rig(layouts, tmp_path) -> None:
    # MediaPipe on the street video (its pelvis, neck and head as the virtual points MidHip,
    # MidShoulder and MidEars, defined on CMU joints): with the walk as a Mixamo rig, through
    # its profile, the same physical checks pass as with the CMU walk (test_street_walk.py).
    root = DATA.parent
    feats = tmp_path / "street.json"
    detected = root / "video" / "street_walk.mediapipe.json"
    assert main(["import", "--format", "mediapipe", str(detected), "--fps", "50", "--image-size", "1280x720",
                 "--out", str(feats)]) == 0
    reference = tmp_path / "walk.bvh"
    reference.write_text(layouts["mixamo"].read_text())
    (tmp_path / "walk.keytimes.json").write_text((DATA / "cmu_10_04_walk.keytimes.json").read_text())
    marked = mr.load_keytimes(root / "video" / "street_walk_156-204.keytimes.json")
    shifted = mr.Keytimes({n: mr.KeytimeGroup(g.joints, tuple(t + 3.12 for t in g.times), g.events)
                           for n, g in marked.groups.items()})
    mr.save_keytimes(shifted, tmp_path / "k.json")
    out = tmp_path / "out"
    assert main(["reconstruct", "--quiet", "--reference", str(reference), "--reference-range", "1.95:3.2167",
                 "--features", str(feats), "--keytimes", str(tmp_path / "k.json"), "--start", "3.12", "--end",
                 "4.08", "--no-figures", "--out", str(out)]) == 0
    physics = json.loads((out / "report.json").read_text())["physics"]
    assert physics["flags"] == [] and physics["fit_rms_px"] < 20.0
    assert physics["root_speed_m_s"]["max"] < 3.0 and physics["camera_turn_deg"]["max"] < 15.0
    assert {c["point"] for c in physics["contacts"]} == {"mixamorig:LeftToeBase", "mixamorig:RightToeBase"}


def test_a_real_video_against_a_mixamo_library_with_no_hand_work(layouts, tmp_path) -> None:
    # import --profile names the detector's points as the rig does; the library (one Mixamo
    # walk, its side-car detected by `library index`) picks the clip, its part and the keytimes.
    feats = tmp_path / "street.json"
    detected = DATA.parent / "video" / "street_walk.mediapipe.json"
    assert main(["import", "--format", "mediapipe", str(detected), "--fps", "50", "--image-size", "1280x720",
                 "--profile", "mixamo", "--out", str(feats)]) == 0
    assert "mixamorig:LeftUpLeg" in json.loads(feats.read_text())["joints"]
    library = tmp_path / "library"
    library.mkdir()
    (library / "walk.bvh").write_text(layouts["mixamo"].read_text())
    assert main(["library", "index", str(library)]) == 0
    out = tmp_path / "out"
    assert main(["reconstruct", "--quiet", "--library", str(library), "--features", str(feats), "--start",
                 "3.12", "--end", "4.08", "--no-figures", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["inputs"]["reference_choice"]["clip"] == "walk" and report["physics"]["flags"] == []


def test_info_names_the_profile_and_shows_its_dofs_and_masses(layouts, capsys) -> None:
    assert main(["info", str(layouts["bandai_namco"])]) == 0
    out = capsys.readouterr().out
    assert "profile   bandai_namco" in out and "centre of mass" in out
    assert "LowerLeg_L" in out and "1 DOF" in out  # the knee a hinge, as the commands solve it


def test_a_rig_of_your_own_runs_with_the_profile_init_writes(layouts, tmp_path, capsys) -> None:
    # The Mixamo layout under other names (rig:...), so that no shipped profile fits: profile
    # init's file alone carries it through a real detector's video (its virtual points found
    # through the profile) and the overlay (its bones drawn through it).
    text = layouts["mixamo"].read_text().replace("mixamorig:", "rig:")
    clip = tmp_path / "walk.bvh"
    clip.write_text(text)
    (tmp_path / "walk.keytimes.json").write_text((DATA / "cmu_10_04_walk.keytimes.json").read_text())
    prof = tmp_path / "rig.json"
    assert main(["profile", "init", str(clip), "--out", str(prof)]) == 0
    assert load_profile(prof).names["LeftUpLeg"] == "rig:LeftUpLeg"
    assert main(["profile", "check", str(clip)]) == 1  # no shipped profile fits
    feats = tmp_path / "street.json"
    detected = DATA.parent / "video" / "street_walk.mediapipe.json"
    assert main(["import", "--format", "mediapipe", str(detected), "--fps", "50", "--image-size", "1280x720",
                 "--out", str(feats)]) == 0
    marked = mr.load_keytimes(DATA.parent / "video" / "street_walk_156-204.keytimes.json")
    shifted = mr.Keytimes({n: mr.KeytimeGroup(g.joints, tuple(t + 3.12 for t in g.times), g.events)
                           for n, g in marked.groups.items()})
    mr.save_keytimes(shifted, tmp_path / "k.json")
    out = tmp_path / "out"
    capsys.readouterr()
    keys = str(tmp_path / "k.json")
    assert main(["reconstruct", "--quiet", "--reference", str(clip), "--profile", str(prof),
                 "--reference-range", "1.95:3.2167", "--features", str(feats), "--keytimes", keys,
                 "--start", "3.12", "--end", "4.08", "--no-figures", "--out", str(out)]) == 0, \
        capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    assert report["physics"]["flags"] == [] and report["inputs"]["profile"] == str(prof)
    from motionrecon.render import _load_result, bone_points

    motion, _, _, _, profile = _load_result(out, with_features=False)
    xy = np.zeros((motion.skeleton.num_points, 2))
    assert profile is not None and len(bone_points(motion.skeleton, xy, profile)) >= 17
    assert main(["overlay", "--result", str(out), "--out", str(tmp_path / "o.avi"), "--quiet"]) == 0
