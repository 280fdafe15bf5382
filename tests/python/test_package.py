"""The package's surface: its names, its stubs and its public C++ headers."""

from __future__ import annotations

from pathlib import Path

import pytest

import motionrecon as mr


def test_public_names_exist_and_stubs_ship() -> None:
    for name in mr.__all__:
        assert hasattr(mr, name), name
    # One name per function: the specialist ones live in their submodule only.
    for module, name in (("rotation", "quat_exp"), ("kinematics", "forward_kinematics"),
                         ("displacement", "MultilevelBSpline"), ("solver", "solve_frames"),
                         ("timewarp", "build_timewarp"), ("dof_maps", "DofMap")):
        assert callable(getattr(getattr(mr, module), name)), (module, name)
        assert name not in mr.__all__ and not hasattr(mr, name), name
    for name in mr.__all__:  # a submodule's names are in its own __all__
        value = getattr(mr, name)
        if isinstance(value, type(mr)):
            assert all(hasattr(value, n) for n in getattr(value, "__all__", [])), name
    pkg = Path(mr.__file__).parent
    assert (pkg / "py.typed").exists()
    assert (pkg / "_core.pyi").exists()


def test_no_public_header_includes_ceres() -> None:
    # Ceres is the core's implementation: a C++ application that links the core includes only
    # motionrecon's own headers, GLM and the standard library.
    include = Path(__file__).resolve().parents[2] / "cpp" / "include" / "motionrecon"
    headers = sorted(include.glob("*.h"))
    assert headers
    for h in headers:
        for line in h.read_text().splitlines():
            assert not (line.startswith("#include") and ("ceres" in line or "Eigen" in line)), (h.name, line)


def test_package_names_load_on_first_use_and_reconstruct_stays_the_function():
    import importlib

    assert callable(mr.reconstruct) and callable(mr.load_bvh) and mr.Skeleton.__name__ == "Skeleton"
    importlib.import_module("motionrecon.reconstruct")  # binding the submodule must not replace the function
    assert callable(mr.reconstruct) and mr.reconstruct.__module__ == "motionrecon.reconstruct"
    assert set(mr.__all__) <= set(dir(mr))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = mr.nope
