"""The fuzz targets' seed corpus and every crash the fuzzers found, replayed on each test run
(fuzz/fuzz_loaders.py's ``check``; the C++ targets replay in ctest)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parents[2] / "fuzz"
_spec = importlib.util.spec_from_file_location("fuzz_loaders", FUZZ / "fuzz_loaders.py")
fuzz_loaders = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz_loaders)

CASES = [(loader, p) for loader in fuzz_loaders.LOADERS
         for folder in (FUZZ / "corpus" / "python" / loader, FUZZ / "crashes" / "python" / loader)
         if folder.is_dir() for p in sorted(folder.iterdir()) if p.is_file()]


def test_every_loader_has_a_seed():
    assert {loader for loader, _ in CASES} == set(fuzz_loaders.LOADERS)


@pytest.mark.parametrize("loader, path", CASES,
                         ids=[f"{loader}/{p.parent.parent.name}/{p.name}" for loader, p in CASES])
def test_replay(loader, path):
    fuzz_loaders.check(loader, path.read_bytes())


def test_check_fails_on_a_loader_that_accepts_a_non_finite_value(monkeypatch):
    import numpy as np

    import motionrecon as mr

    good = (FUZZ / "corpus" / "python" / "features" / "walk_4_frames.json").read_bytes()
    real = mr.load_features

    def broken(path):
        f = real(path)
        f.points[0, 0, 0] = np.inf
        f.confidences[0, 0] = 1.0
        return f

    monkeypatch.setattr(mr, "load_features", broken)
    with pytest.raises(AssertionError, match="non-finite"):
        fuzz_loaders.check("features", good)
