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
