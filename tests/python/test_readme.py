"""README.md's Python blocks run as written (from a folder where data/ is the shipped data),
so that the README cannot go stale."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_readme_python_block_runs(k, tmp_path, monkeypatch, capsys):
    (tmp_path / "data").symlink_to(ROOT / "data", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[k], f"README.md python block {k + 1}", "exec"), {"__name__": "__readme__"})
    written = [p.name for p in tmp_path.iterdir() if p.suffix == ".bvh"]
    assert written  # each block ends by writing a BVH


def test_the_whole_reconstruction_block_is_what_the_demo_does(tmp_path, monkeypatch, capsys):
    """The README says its reconstruction block is what `motionrecon demo` does: the same video,
    so the same original row of Table 2 (the reference's part against the video)."""
    import json

    from motionrecon.cli import main

    block = next(b for b in BLOCKS if "mr.reconstruct(" in b)
    (tmp_path / "data").symlink_to(ROOT / "data", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    names: dict = {"__name__": "__readme__"}
    exec(compile(block, "README.md reconstruction block", "exec"), names)
    assert main(["demo", "--out", str(tmp_path / "demo"), "--quiet", "--no-figures"]) == 0
    table = json.loads((tmp_path / "demo" / "report.json").read_text())["table2"]
    demo = {r["row"]: r["mean"] for r in table}
    readme = {r["row"]: r["mean"] for r in names["result"].table()}
    assert readme["original"] == pytest.approx(demo["original"], rel=1e-9)
    assert readme["reconstructed"] == pytest.approx(demo["reconstructed"], rel=1e-9)


def test_the_readme_lists_the_top_level_as_it_is():
    """README's list of what the top level holds is the package's __all__ (its functions and
    classes; the submodules and the errors are named apart)."""
    import motionrecon as mr

    text = (ROOT / "README.md").read_text()
    start = text.index("Python: the top level holds")
    listed = set(re.findall(r"`(\w+)`", text[start:text.index("every other", start)]))
    errors = {"ArgumentTypeError", "FileFormatError", "InvalidArgumentError", "MotionreconError"}
    top = {n for n in mr.__all__ if n not in mr._MODULES and n not in errors}
    assert listed == top
