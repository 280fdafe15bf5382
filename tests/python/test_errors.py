"""Every error bad input causes is one of motionrecon.errors' classes (errors.py's promise)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionrecon as mr
from motionrecon import _core
from motionrecon.errors import ArgumentTypeError, InvalidArgumentError, MotionreconError

DATA = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def kick():
    return mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh")


def test_argument_type_error_is_both() -> None:
    assert issubclass(ArgumentTypeError, InvalidArgumentError)
    assert issubclass(ArgumentTypeError, TypeError)
    assert issubclass(ArgumentTypeError, ValueError)


def test_the_bindings_raise_motionrecons_errors(kick) -> None:
    # Shape, value and type checks made in the bindings themselves (not in the core).
    with pytest.raises(InvalidArgumentError, match="same shape"):
        _core.quat_multiply(np.array([1.0, 0, 0, 0]), np.ones((2, 4)))
    with pytest.raises(ArgumentTypeError, match="float64"):
        _core.quat_exp(np.array(["a", "b", "c"]))
    with pytest.raises(ArgumentTypeError, match="single string"):
        mr.kinematics.Kinematics(kick.skeleton).jacobian(np.zeros(3), kick.rotations[0], points="Hips")
    with pytest.raises(InvalidArgumentError, match="derivatives"):
        fit = mr.displacement.MultilevelBSpline.fit(np.linspace(0, 1, 10), np.zeros((10, 1)), 0.1)
        fit.evaluate(np.array([0.5]), derivatives=3)
    with pytest.raises(InvalidArgumentError, match="method"):
        mr.displacement.MultilevelBSpline.fit(np.linspace(0, 1, 10), np.zeros((10, 1)), 0.1, method="cubic")


def test_the_package_raises_motionrecons_errors(kick) -> None:
    with pytest.raises(InvalidArgumentError, match="scale"):
        mr.load_bvh(DATA / "cmu_10_01_soccer_kick.bvh", scale=-1.0)
    with pytest.raises(ArgumentTypeError, match="unknown option"):
        mr.solver.solve_frames(kick.skeleton, kick.rotations[:2], np.zeros((2, 1, 2)), ["Hips"],
                               no_such_option=1)
    with pytest.raises(MotionreconError, match="features"):
        mr.solver.solve_frames(kick.skeleton, kick.rotations[:2], np.zeros((2, 3, 2)), ["Hips"])
