"""python/motionrecon/_core.pyi is what pybind11-stubgen makes of the built module (scripts/stubs.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_stubs_are_the_generated_ones() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "stubs.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
