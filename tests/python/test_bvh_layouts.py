"""BVH layouts other exporters write, each made here from the CMU walk: every one must read at the
walk's height, give the walk's joint positions, and write back so that it reads the same again."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"
ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


@pytest.fixture(scope="module")
def walk() -> mr.Motion:
    return mr.load_bvh(DATA / "cmu_10_04_walk.bvh").slice(0, 60)


def _with(walk: mr.Motion, channels=None, end_sites=True, z_up=False) -> mr.Motion:
    s = walk.skeleton
    ends = (s.end_site_names, list(s.end_site_parents), s.end_site_offsets) if end_sites else \
        ([], [], np.zeros((0, 3)))
    skeleton = mr.Skeleton(s.joint_names, list(s.parents), s.offsets, channels or s.channels, *ends)
    if z_up:
        skeleton = skeleton.with_file_z_up(True)
    return mr.Motion(skeleton, walk.frame_time, walk.root_positions, walk.rotations)


def _order(walk, order, rotation_first=False):
    rot = [f"{a}rotation" for a in order]
    pos = ["Xposition", "Yposition", "Zposition"]
    root = rot + pos if rotation_first else pos + rot
    return _with(walk, [root] + [rot] * (walk.skeleton.num_joints - 1))


def _six_channels(text: str) -> str:
    from rig_layouts import _positions_everywhere

    return _positions_everywhere(text)


def _layouts(walk):
    text = lambda m, unit=1.0: _core.format_bvh(m, 6, "continuous_root", unit)  # noqa: E731
    out = {f"rotation order {o}": text(_order(walk, o)) for o in ORDERS}
    out["rotation before position (root)"] = text(_order(walk, "ZXY", rotation_first=True))
    out["6 channels on every joint"] = _six_channels(text(walk))
    out["no End Sites"] = text(_with(walk, end_sites=False))
    out["Z-up"] = text(_with(walk, z_up=True))
    out["CRLF line ends"] = text(walk).replace("\n", "\r\n")
    out["tabs"] = text(walk).replace("  ", "\t")
    out["centimetres"] = text(walk, 0.01)
    out["metres"] = text(walk, 1.0)
    out["inches"] = text(walk, 0.0254)
    return out


def test_each_layout_reads_at_the_right_height_and_round_trips(walk, tmp_path) -> None:
    layouts = _layouts(walk)
    assert len(layouts) == 15  # the six orders, each other layout, and metres as well as cm and inches
    truth = mr.kinematics.forward_kinematics(walk)
    ends = [walk.skeleton.point_index(n) for n in walk.skeleton.joint_names]  # the joints (End Sites may go)
    joints = walk.skeleton.num_joints
    height = np.ptp(walk.skeleton.rest_positions()[:joints, 1])  # (End Sites may go)
    for name, text in layouts.items():
        path = tmp_path / "clip.bvh"
        path.write_bytes(text.encode())
        m = mr.load_bvh(path)
        assert np.ptp(m.skeleton.rest_positions()[:joints, 1]) == pytest.approx(height, rel=1e-4), name
        got = mr.kinematics.forward_kinematics(m)
        np.testing.assert_allclose(got[:, ends], truth[:, ends], atol=2e-5, err_msg=name)
        again = tmp_path / "again.bvh"
        mr.save_bvh(m, again)
        back = mr.load_bvh(again)
        assert back.skeleton.file_z_up == m.skeleton.file_z_up, name
        assert back.skeleton.file_unit == m.skeleton.file_unit, name
        np.testing.assert_allclose(mr.kinematics.forward_kinematics(back)[:, ends], truth[:, ends],
                                   atol=4e-5, err_msg=name)
