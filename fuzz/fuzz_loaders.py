"""Atheris target: the Python loaders on any bytes (issue 13; docs/fuzzing.md).

    .venv/bin/python fuzz/fuzz_loaders.py LOADER [libFuzzer flags] [corpus folders]

LOADER is one of LOADERS. Every input is written to a file and read by the loader, which must
return or raise a MotionreconError; anything else (another exception, a hang, a memory
blow-up, a non-finite value in what it returns) is a bug. ``check`` is also what
tests/python/test_fuzz_replay.py runs on the corpus and on past crashes without Atheris.
"""

from __future__ import annotations

import atexit
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

LOADERS = ("bvh", "features", "keytimes", "openpose", "coco", "mediapipe", "detector_map", "joint_map")
_work: list[Path] = []


def _folder() -> Path:
    """The folder the inputs are written to: made on first use, removed at exit."""
    if not _work:
        _work.append(Path(tempfile.mkdtemp(prefix="motionrecon-fuzz-")))
        atexit.register(shutil.rmtree, _work[0], True)
    return _work[0]


def _finite_features(f) -> None:
    present = f.confidences > 0
    if not (math.isfinite(f.fps) and np.all(np.isfinite(f.confidences))
            and np.all(np.isfinite(f.points[present]))):
        raise AssertionError("a loader accepted a non-finite value")


def _load(loader: str, data: bytes):
    import motionrecon as mr
    from motionrecon import detectors
    from motionrecon.features import load_joint_map

    path = _folder() / ("input.bvh" if loader == "bvh" else "input.json")
    if loader == "openpose":
        folder = _folder() / "openpose"
        folder.mkdir(exist_ok=True)
        half = len(data) // 2
        (folder / "v_000000000000_keypoints.json").write_bytes(data[:half])
        (folder / "v_000000000001_keypoints.json").write_bytes(data[half:])
        return detectors.load_openpose(folder, 30.0, (1920, 1080))
    path.write_bytes(data)
    if loader == "bvh":
        m = mr.load_bvh(path)
        _ = m.skeleton.joint_names, m.skeleton.point_names  # the names reach Python as text
        roots, rotations = m.root_positions, m.rotations
        if not (np.all(np.isfinite(roots)) and np.all(np.isfinite(rotations))):
            raise AssertionError("load_bvh accepted a non-finite value")
        return m
    if loader == "features":
        return mr.load_features(path)
    if loader == "keytimes":
        k = mr.load_keytimes(path)
        if not all(math.isfinite(t) for g in k.groups.values() for t in g.times):
            raise AssertionError("load_keytimes accepted a non-finite time")
        return k
    if loader == "coco":
        return detectors.load_coco(path, 30.0, (1920, 1080))
    if loader == "mediapipe":
        return detectors.load_mediapipe(path, 30.0, (1920, 1080))
    if loader == "detector_map":
        return detectors.load_detector_map(path)
    if loader == "joint_map":
        return load_joint_map(path)
    raise ValueError(f"unknown loader {loader!r}; one of {', '.join(LOADERS)}")


def check(loader: str, data: bytes) -> None:
    """Run one input; raises (AssertionError or the loader's unexpected exception) on a bug."""
    from motionrecon.errors import MotionreconError
    from motionrecon.features import Features

    try:
        out = _load(loader, data)
    except MotionreconError as e:
        str(e).encode("utf-8")  # the message itself must be printable text
        return
    if isinstance(out, Features):
        _finite_features(out)


def main() -> None:
    import atheris

    if len(sys.argv) < 2 or sys.argv[1] not in LOADERS:
        sys.exit(f"usage: {sys.argv[0]} LOADER [libFuzzer flags] [corpus]; LOADER one of "
                 f"{', '.join(LOADERS)}")
    loader = sys.argv.pop(1)
    with atheris.instrument_imports(include=["motionrecon"]):
        import importlib

        for module in ("motionrecon", "motionrecon.detectors", "motionrecon.features",
                       "motionrecon.keytimes"):
            importlib.import_module(module)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    atheris.Setup(sys.argv, lambda data: check(loader, data))
    atheris.Fuzz()


if __name__ == "__main__":
    main()
