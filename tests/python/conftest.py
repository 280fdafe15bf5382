from __future__ import annotations

from pathlib import Path

import pytest

import motionrecon as mr

ROOT = Path(__file__).resolve().parents[2]
MOCAP = ROOT / "data" / "mocap"
FIXTURES = ROOT / "tests" / "fixtures"
CLIPS = sorted(p.name for p in MOCAP.glob("*.bvh"))


@pytest.fixture(scope="session")
def kick() -> mr.Motion:
    return mr.load_bvh(MOCAP / "cmu_10_01_soccer_kick.bvh")


@pytest.fixture(scope="session")
def walk() -> mr.Motion:
    return mr.load_bvh(MOCAP / "cmu_10_04_walk.bvh")


def raw_rows(path: Path) -> list[list[float]]:
    """The numbers of a BVH file's MOTION rows, read without the library."""
    text = path.read_text()
    lines = text.split("Frame Time:")[1].splitlines()[1:]
    return [[float(x) for x in line.split()] for line in lines if line.strip()]


@pytest.fixture(scope="session")
def kick_video(tmp_path_factory) -> Path:
    """``motionrecon synth`` of CMU 10_02's kick (2.25-3.45 s, seed 3): features.json and
    keytimes.json, the video the CLI tests reconstruct with 10_01's kick."""
    from motionrecon.cli import main

    out = tmp_path_factory.mktemp("video")
    assert main(["synth", "--motion", str(MOCAP / "cmu_10_02_soccer_kick.bvh"), "--start", "2.25", "--end",
                 "3.45", "--out", str(out), "--seed", "3"]) == 0
    return out
