"""The whole reconstruction on shipped data (issue 5's end-to-end checks)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon.features import TrackingCamera, synthesize_features
from motionrecon.keytimes import load_keytimes
from motionrecon.reconstruct import ReconstructOptions, reconstruct
from motionrecon.root import GRAVITY, RootOptions, contact_intervals

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
NOISE_PX = 2.0


def clip_range(motion: mr.Motion, start: float, end: float) -> mr.Motion:
    return motion.slice(round(start * motion.fps), round(end * motion.fps) + 1)


@pytest.fixture(scope="module")
def kick():
    """Reference 10_01 (its kick, 4.2-5.7 s) -> a video of 10_02's kick (2.25-3.45 s) at 30 Hz."""
    ref = mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    feats = synthesize_features(actor, TrackingCamera(azimuth=60.0, elevation=8.0, distance=6.0,
                                                      focal_length=2.0),
                                fps=30.0, noise_px=NOISE_PX, occlusion=0.1, seed=1, start=2.25, end=3.45)
    result = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk, ReconstructOptions(knot_spacing=1.0))
    return ref, feats, vk, result


def test_output_rereads_at_the_references_rate_and_spans_the_video(kick, tmp_path: Path) -> None:
    ref, feats, _, r = kick
    mr.save_bvh(r.motion, tmp_path / "motion.bvh")
    again = mr.load_bvh(tmp_path / "motion.bvh")
    assert again.num_frames == r.motion.num_frames
    assert again.fps == pytest.approx(ref.fps, rel=1e-6)
    # It ends at the video's end, to 1 % of a frame (CMU's rounded 0.0083333 s frame time puts
    # frame 144 5 us before 1.2 s: that is the end, not a frame short of it).
    assert feats.duration - 0.01 * again.frame_time <= again.duration
    assert again.duration < feats.duration + 0.99 * again.frame_time
    assert again.num_frames == 145
    assert np.allclose(again.root_positions, r.motion.root_positions, atol=1e-5)


@pytest.mark.parametrize("solve, floors", [("frames", 2.0), ("clip", 3.0)])
def test_the_fit_reaches_the_noise_floor(kick, solve: str, floors: float) -> None:
    """Each frame alone fits to within 2x the noise floor; the whole-clip solve gives up a
    little of the 2D fit for a continuous camera, body and planted feet (docs/reconstruct.md)."""
    ref, feats, vk, r = kick
    if solve == "frames":
        rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
        r = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk,
                        ReconstructOptions(knot_spacing=1.0, solve="frames"))
    noise_floor = 2.0 * (NOISE_PX / 960.0) ** 2 * (feats.confidences > 0).sum(axis=1).mean()
    rows = {row["row"]: row["mean"] for row in r.table()}
    assert rows["reconstructed"] * 10.0 <= rows["timewarped"]
    assert rows["reconstructed"] <= floors * noise_floor
    assert rows["timewarped"] <= rows["original"]  # the keytimes help


def test_stance_feet_stay_planted_and_above_the_ground(kick) -> None:
    _, feats, vk, r = kick
    m = r.motion
    s = m.skeleton
    pos = mr.kinematics.forward_kinematics(m)
    t = np.arange(m.num_frames) * m.frame_time
    feet = {"left_foot": ["LeftFoot", "LeftToeBase"], "right_foot": ["RightFoot", "RightToeBase"]}
    checked = 0
    # Contacts that last to the video's end hold through the output's last frame too.
    for foot, intervals in contact_intervals(vk, float(t[-1])).items():
        idx = [s.point_index(p) for p in feet[foot]]
        for a, b in intervals:
            frames = np.nonzero((t >= a - 1e-9) & (t <= b + 1e-9))[0]
            lowest = idx[int(np.argmin(pos[np.ix_(frames, idx)][:, :, 1].mean(axis=0)))]
            p = pos[frames, lowest][:, [0, 2]]
            assert np.linalg.norm(p.max(0) - p.min(0)) < 0.01, (foot, a, b)
            checked += 1
    assert checked >= 3
    every_foot_point = [s.point_index(p) for pts in feet.values() for p in pts]
    assert pos[:, every_foot_point, 1].min() > -0.005


def test_a_contact_to_the_videos_end_holds_its_last_frame(kick) -> None:
    # (The output's last frame may lie a hair before the video's last: the contact still
    # covers that video frame in the whole-clip solve.)
    _, feats, vk, r = kick
    last = feats.num_frames - 1
    ending = [g for g in contact_intervals(vk, feats.duration).values() if g and g[-1][1] >= feats.duration]
    assert ending
    assert sum(c.last == last for c in r.clip.contacts) == len(ending)


def test_the_root_moves_like_a_body_between_output_frames(kick) -> None:
    """Where a foot lands or lifts, the root shift that plants the feet changes: carried at the
    output's frame time it made the root jump (8 m/s for one output frame in this kick, whose
    body moves at under 2 m/s); carried by a 0.1 s spline (RootOptions.shift_spacing) it stays
    with the body, and the stance feet still stay put (test above)."""
    ref, feats, vk, r = kick
    speed = np.linalg.norm(np.diff(r.motion.root_positions, axis=0), axis=1) / r.motion.frame_time
    assert speed.max() < 2.5, speed.max()
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    per_frame = RootOptions(shift_spacing=None)  # (the IK's spacing: the output's frame time)
    per_frame = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk,
                            ReconstructOptions(knot_spacing=1.0, root_options=per_frame))
    jumpy = np.linalg.norm(np.diff(per_frame.motion.root_positions, axis=0), axis=1) / r.motion.frame_time
    assert jumpy.max() > 2.0 * speed.max()


def test_flight_follows_gravity() -> None:
    """Reference: one hop of 01_01 (1.6-2.6 s); video: another hop (3.3-4.2 s)."""
    jumps = mr.load_bvh(DATA / "cmu_01_01_forward_jumps.bvh")
    k = load_keytimes(DATA / "cmu_01_01_forward_jumps.keytimes.json")
    rk, vk = k.window(1.6, 2.6), k.window(3.3, 4.2)
    feats = synthesize_features(jumps, TrackingCamera(azimuth=120.0, focal_length=2.0), fps=30.0,
                                noise_px=1.0, occlusion=0.05, seed=2, start=3.3, end=4.2)
    r = reconstruct(clip_range(jumps, 1.6, 2.6), feats, rk, vk)
    assert len(r.root_info["flights"]) == 1
    a, b = r.root_info["flights"][0]
    cog = mr.kinematics.centre_of_mass(r.motion)
    t = np.arange(r.motion.num_frames) * r.motion.frame_time
    inside = (t > a + 0.02) & (t < b - 0.02)
    c = np.polyfit(t[inside], cog[inside, 1], 2)
    assert -2.0 * c[0] == pytest.approx(GRAVITY, rel=0.10)
    rows = {row["row"]: row["mean"] for row in r.table()}
    assert rows["reconstructed"] * 10.0 <= rows["timewarped"]


def test_keytimes_land_where_asked(kick) -> None:
    _, _, vk, r = kick
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    for name, g in vk.groups.items():
        got = r.timewarp.to_reference(np.array(g.times), name)
        assert np.allclose(got, rk.groups[name].times, atol=1e-12)


def test_bad_options_are_named() -> None:
    with pytest.raises(mr.InvalidArgumentError, match="knot_spacing"):
        ReconstructOptions(knot_spacing=0.0).validate()
    with pytest.raises(mr.InvalidArgumentError, match="root"):
        ReconstructOptions(root="floor").validate()
    with pytest.raises(mr.InvalidArgumentError, match="warp_ends"):
        ReconstructOptions(warp_ends="clips").validate()


def test_warp_ends_choose_the_timewarps_ends(kick) -> None:
    ref, feats, vk, r = kick
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    scaled = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk,
                         ReconstructOptions(warp_ends="scale", solve="frames"))
    ends = np.array([0.0, scaled.timewarp.video_duration])
    assert np.allclose(scaled.timewarp.to_reference(ends), [0.0, scaled.timewarp.reference_duration])
    # The default's ends run at the pace next to them: the reference's first 0.09 s are left out.
    assert r.timewarp.to_reference(ends[:1])[0] > 0.05


def test_actor_scale_scales_the_skeleton_and_the_root_path(kick) -> None:
    ref, feats, vk, r = kick
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    big = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk,
                      ReconstructOptions(actor_scale=1.1, root="reference"))
    base = reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk, ReconstructOptions(root="reference"))
    assert np.allclose(big.motion.skeleton.offsets, 1.1 * base.motion.skeleton.offsets)
    assert np.allclose(big.motion.root_positions, 1.1 * base.motion.root_positions)
    # The 2D fit does not depend on the size (the camera's gamma absorbs it).
    rows_big = {row["row"]: row["mean"] for row in big.table()}
    rows = {row["row"]: row["mean"] for row in base.table()}
    assert rows_big["reconstructed"] == pytest.approx(rows["reconstructed"], rel=0.05)
    with pytest.raises(mr.InvalidArgumentError, match="actor_scale"):
        reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk, ReconstructOptions(actor_scale=-1.0))


def test_one_marked_foot_gives_no_flight_and_frames_without_features_are_left_out(kick) -> None:
    ref, feats, vk, _ = kick
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    one = lambda k: mr.Keytimes({"right_foot": k.groups["right_foot"]}, k.source)  # noqa: E731
    points = feats.points.copy()
    conf = feats.confidences.copy()
    points[5], conf[5] = np.nan, 0.0
    holes = mr.Features(feats.fps, feats.image_size, feats.names, feats.point_names, points, conf)
    r = reconstruct(clip_range(ref, 4.2, 5.7), holes, one(rk), one(vk), ReconstructOptions(focal_length=2.0))
    assert r.root_info["flights"] == []
    assert np.isnan(r.errors["reconstructed"][5]) and np.isfinite(r.errors["reconstructed"][4])
    rows = {row["row"]: row for row in r.table()}
    assert rows["reconstructed"]["frames"] == feats.num_frames - 1 and rows["reconstructed"]["min"] > 0


def test_too_many_output_frames_are_refused(kick) -> None:
    ref, feats, vk, _ = kick
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    with pytest.raises(mr.InvalidArgumentError, match="output_fps"):
        reconstruct(clip_range(ref, 4.2, 5.7), feats, rk, vk, ReconstructOptions(output_fps=1e9))


def _renamed_rig(tmp_path: Path, clip: str = "cmu_10_04_walk"):
    """A CMU clip with every joint renamed as a Mixamo rig's (``mixamorig:Hips``...), its
    keytimes and synthetic features on those names: the default (CMU) feet do not fit."""
    import json
    import re

    text = (DATA / f"{clip}.bvh").read_text()
    bvh = tmp_path / "rig.bvh"
    bvh.write_text(re.sub(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", r"\1mixamorig:\2", text, flags=re.M))
    keys = json.loads((DATA / f"{clip}.keytimes.json").read_text())
    for g in keys["groups"].values():
        g["joints"] = ["mixamorig:" + j for j in g["joints"]]
    (tmp_path / "rig.keytimes.json").write_text(json.dumps(keys))
    motion = mr.load_bvh(bvh, scale=mr.bvh.CMU_UNIT_METRES)  # (CMU units: inferred from CMU names only)
    names = [n for n in motion.skeleton.point_names if not n.endswith("_End")][:17]
    feats = synthesize_features(motion, fps=25.0, start=1.0, end=2.0, points=names)
    return bvh, motion, mr.load_keytimes(tmp_path / "rig.keytimes.json", motion.skeleton), feats


def test_a_rig_without_the_default_feet_is_told_how_to_fix_it(tmp_path: Path) -> None:
    bvh, motion, keys, feats = _renamed_rig(tmp_path)
    with pytest.raises(mr.InvalidArgumentError, match=r"'LeftFoot'.*CMU.*ReconstructOptions.feet"):
        mr.reconstruct(motion, feats, keys, keys.window(1.0, 2.0))
    # The fix it names works: the rig's own feet, or the reference's root path.
    feet = {side: {"points": tuple("mixamorig:" + p for p in spec["points"]),
                   "joints": tuple("mixamorig:" + j for j in spec["joints"])}
            for side, spec in mr.keytimes.CMU_FEET.items()}
    part = mr.keytimes.clip_part(motion, keys, 1.0, 2.0)
    r = mr.reconstruct(part.motion, feats, part.keytimes, part.keytimes,
                       mr.ReconstructOptions(feet=feet, focal_length=2.0))
    assert r.motion.num_frames > 1
    # The command line says it before any work, naming the reference file.
    feats_path, video_keys = tmp_path / "features.json", tmp_path / "video.keytimes.json"
    mr.save_features(feats, feats_path)
    mr.save_keytimes(keys.window(1.0, 2.0), video_keys)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "motionrecon", "reconstruct", "--reference", str(bvh),
                           "--features", str(feats_path), "--keytimes", str(video_keys),
                           "--reference-range", "1.0:2.0", "--scale", str(mr.bvh.CMU_UNIT_METRES),
                           "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 1, proc.stderr
    assert str(bvh) in proc.stderr and "'LeftFoot'" in proc.stderr and "--root reference" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists() or not any(out.iterdir())


def test_a_flight_of_a_rig_without_segment_masses_is_refused_with_the_fix(tmp_path: Path) -> None:
    # Forward jumps on a renamed rig: no segment masses (only the CMU skeleton has them).
    _, motion, keys, _ = _renamed_rig(tmp_path, "cmu_01_01_forward_jumps")
    assert not motion.skeleton.segment_masses
    part = mr.keytimes.clip_part(motion, keys, 1.0, 3.0)
    feats = synthesize_features(part.motion, fps=25.0, points=[n for n in motion.skeleton.point_names
                                                                if not n.endswith("_End")][:17])
    feet = {side: {"points": tuple("mixamorig:" + p for p in spec["points"]),
                   "joints": tuple("mixamorig:" + j for j in spec["joints"])}
            for side, spec in mr.keytimes.CMU_FEET.items()}
    from motionrecon.root import RootOptions, flight_intervals

    assert flight_intervals(contact_intervals(part.keytimes, part.motion.duration), part.motion.duration)
    options = mr.ReconstructOptions(feet=feet, focal_length=2.0)
    with pytest.raises(mr.InvalidArgumentError, match=r"flight.*RootOptions\(flight=False\)"):
        mr.reconstruct(part.motion, feats, part.keytimes, part.keytimes, options)
    from dataclasses import replace

    r = mr.reconstruct(part.motion, feats, part.keytimes, part.keytimes,
                       replace(options, root_options=RootOptions(flight=False)))
    assert r.motion.num_frames > 1


def test_the_command_line_runs_a_rig_other_than_cmus_with_a_feet_file(tmp_path: Path) -> None:
    import json

    bvh, motion, _, feats = _renamed_rig(tmp_path)
    feet = {side: {"points": ["mixamorig:" + p for p in spec["points"]],
                   "joints": ["mixamorig:" + j for j in spec["joints"]]}
            for side, spec in mr.keytimes.CMU_FEET.items()}
    feet_file = tmp_path / "feet.json"
    feet_file.write_text(json.dumps(feet))
    scale = ["--scale", str(mr.bvh.CMU_UNIT_METRES)]

    def run(*args):
        return subprocess.run([sys.executable, "-m", "motionrecon", *args], capture_output=True, text=True)

    # The clip's own keytimes: refused without the rig's feet, detected with them.
    detected = tmp_path / "detected.keytimes.json"
    proc = run("keytimes", "--motion", str(bvh), *scale, "--out", str(detected))
    assert proc.returncode == 1 and "--feet" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("keytimes", "--motion", str(bvh), *scale, "--feet", str(feet_file), "--out", str(detected))
    assert proc.returncode == 0, proc.stderr
    keys = mr.load_keytimes(detected, motion.skeleton)
    assert {"left_foot", "right_foot"} <= set(keys.groups)
    left = keys.groups["left_foot"]
    assert left.joints[0] == "mixamorig:LHipJoint" and len(left.times) > 2
    # A synthetic video on the rig's points, then the reconstruction with its feet.
    names = ",".join(feats.point_names)
    proc = run("synth", "--motion", str(bvh), *scale, "--points", names, "--feet", str(feet_file),
               "--start", "1.0", "--end", "2.0", "--fps", "25", "--out", str(tmp_path / "video"))
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    video = tmp_path / "video"
    proc = run("reconstruct", "--reference", str(bvh), *scale, "--features", str(video / "features.json"),
               "--keytimes", str(video / "keytimes.json"), "--reference-range", "1.0:2.0",
               "--feet", str(feet_file), "--focal", "2", "--no-figures", "--quiet", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    result = mr.load_bvh(out / "motion.bvh", scale=mr.bvh.CMU_UNIT_METRES)  # written in the file's unit
    assert result.skeleton.joint_names[0] == "mixamorig:Hips" and result.num_frames > 100
    for bad in (",", "mixamorig:Hips,mixamorig:Hips", "mixamorig:Hips,Nose"):
        proc = run("synth", "--motion", str(bvh), *scale, "--points", bad, "--feet", str(feet_file),
                   "--out", str(tmp_path / "bad"))
        assert proc.returncode == 1 and "--points" in proc.stderr and "Traceback" not in proc.stderr, bad
    assert not (tmp_path / "bad").exists()
    # A wrong name in the feet file is named with the file.
    feet["left_foot"]["points"] = ["mixamorig:LeftFootX"]
    feet_file.write_text(json.dumps(feet))
    proc = run("keytimes", "--motion", str(bvh), *scale, "--feet", str(feet_file), "--out", str(detected))
    assert proc.returncode == 1 and str(feet_file) in proc.stderr and "LeftFootX" in proc.stderr


def test_the_conjugate_gradients_budget_grows_with_the_rate(monkeypatch) -> None:
    # The 25 Hz budgets (5 per final step, 3 per rough one) hold at 25 Hz and below; above, they
    # grow with the square of the rate (30 Hz: 1.44x), capped at MAX_LINEAR_ITERATIONS; a budget
    # set below the cap grows as the default does, one set above it stays.
    rec = sys.modules["motionrecon.reconstruct"]  # (the package's reconstruct() shadows the module)
    seen: list[tuple[int, int]] = []
    solve = rec.solve_clip

    def spy(*args, **kwargs):
        seen.append((args[11].max_iterations, args[11].linear_iterations))
        return solve(*args, **kwargs)

    monkeypatch.setattr(rec, "solve_clip", spy)
    reference = clip_range(mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh"), 4.2, 5.7)
    actor = mr.load_bvh(DATA / "cmu_10_02_soccer_kick.bvh")
    rk = load_keytimes(DATA / "cmu_10_01_soccer_kick.keytimes.json").window(4.2, 5.7)
    vk = load_keytimes(DATA / "cmu_10_02_soccer_kick.keytimes.json").window(2.25, 3.45)
    budgets = {}
    for fps, given in ((20.0, None), (25.0, None), (30.0, None), (50.0, None), (50.0, 8), (50.0, 30)):
        feats = synthesize_features(actor, TrackingCamera(azimuth=60.0), fps=fps, noise_px=2.0, seed=1,
                                    start=2.25, end=3.45)
        options = ReconstructOptions()
        if given is not None:
            clip = mr.ClipSolverOptions()
            clip.linear_iterations = given
            options = ReconstructOptions(clip=clip)
        seen.clear()
        reconstruct(reference, feats, rk, vk, options)
        # {Levenberg-Marquardt iterations: conjugate-gradient budget}: rough 4, final 6
        budgets[fps, given] = dict(sorted(set(seen)))
    assert budgets[20.0, None] == budgets[25.0, None] == {4: 3, 6: 5}
    assert budgets[30.0, None] == {4: 5, 6: 8}
    assert budgets[50.0, None] == {4: 12, 6: rec.MAX_LINEAR_ITERATIONS}
    assert budgets[50.0, 8] == {4: 12, 6: rec.MAX_LINEAR_ITERATIONS}
    assert budgets[50.0, 30] == {4: 12, 6: 30}
