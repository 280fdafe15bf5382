#!/usr/bin/env python3
"""The type stubs of the C++ module, python/motionrecon/_core.pyi, generated from the built
module by pybind11-stubgen (pinned in requirements-dev.txt), so that they cannot drift from it.

    .venv/bin/python scripts/stubs.py           write python/motionrecon/_core.pyi
    .venv/bin/python scripts/stubs.py --check   exit 1 (naming the first difference) if it is stale

Run it after changing the bindings (cpp/bindings/) and reinstalling the package; the test
suite runs the check (tests/python/test_stubs.py).
"""

from __future__ import annotations

import difflib
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUBS = ROOT / "python" / "motionrecon" / "_core.pyi"


def generate() -> str:
    with tempfile.TemporaryDirectory() as out:
        done = subprocess.run([sys.executable, "-m", "pybind11_stubgen", "motionrecon._core", "-o", out],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"stubs: pybind11-stubgen failed: {done.stderr.strip() or done.stdout.strip()}")
        return (Path(out) / "motionrecon" / "_core.pyi").read_text(encoding="utf-8")


def main(argv: list[str]) -> int:
    text = generate()
    if argv[1:] == ["--check"]:
        old = STUBS.read_text(encoding="utf-8") if STUBS.exists() else ""
        if old == text:
            return 0
        diff = list(difflib.unified_diff(old.splitlines(), text.splitlines(), "committed", "generated",
                                         lineterm="", n=1))
        print(f"stubs: {STUBS.relative_to(ROOT)} is stale; run `.venv/bin/python scripts/stubs.py` "
              "after reinstalling the package. First differences:\n" + "\n".join(diff[:20]), file=sys.stderr)
        return 1
    if argv[1:]:
        print(__doc__, file=sys.stderr)
        return 2
    STUBS.write_text(text, encoding="utf-8")
    print(f"stubs: wrote {STUBS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
