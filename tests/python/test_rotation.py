"""Rotation utilities against scipy's independent implementation, at their singular regions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionrecon as mr
from motionrecon import _core


def to_scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])  # scipy stores (x, y, z, w)


def test_exp_matches_scipy_random() -> None:
    rng = np.random.default_rng(0)
    v = rng.uniform(-2.0, 2.0, size=(500, 3))
    q = mr.rotation.quat_exp(v)
    assert q.shape == (500, 4)
    expect = Rotation.from_rotvec(v).as_matrix()
    np.testing.assert_allclose(to_scipy(q).as_matrix(), expect, atol=1e-14)


def test_log_is_short_arc_and_inverts_exp() -> None:
    rng = np.random.default_rng(1)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = mr.rotation.quat_log(q)
    assert np.all(np.linalg.norm(v, axis=1) <= np.pi + 1e-12)
    np.testing.assert_allclose(v, to_scipy(q).as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(mr.rotation.quat_log(-q), v, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-300, 1e-12, 1e-8, 1e-6, 1e-4])
def test_near_identity(angle: float) -> None:
    v = angle * np.array([0.6, -0.8, 0.0])
    q = mr.rotation.quat_exp(v)
    assert np.isclose(np.linalg.norm(q), 1.0, atol=1e-15)
    if angle > 0:
        np.testing.assert_allclose(mr.rotation.quat_log(q) / angle, v / angle, atol=1e-10)
    else:
        np.testing.assert_array_equal(q, [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("delta", [1e-3, 1e-7, 1e-10])
def test_near_pi(delta: float) -> None:
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    below = (np.pi - delta) * axis
    np.testing.assert_allclose(mr.rotation.quat_log(mr.rotation.quat_exp(below)), below, atol=1e-9)
    above = (np.pi + delta) * axis
    np.testing.assert_allclose(mr.rotation.quat_log(mr.rotation.quat_exp(above)), -(np.pi - delta) * axis,
                               atol=1e-9)


def test_slerp_short_arc_and_endpoints() -> None:
    a = mr.rotation.quat_exp(np.array([0.0, 0.0, 0.1]))
    b = -mr.rotation.quat_exp(np.array([0.0, 0.0, 0.5]))  # other hemisphere, same rotation
    mid = mr.rotation.slerp(a, b, 0.5)
    assert mr.rotation.quat_angle(mid, mr.rotation.quat_exp(np.array([0.0, 0.0, 0.3]))) < 1e-12
    assert mr.rotation.quat_angle(mr.rotation.slerp(a, b, 0.0), a) < 1e-12
    assert mr.rotation.quat_angle(mr.rotation.slerp(a, b, 1.0), b) < 1e-12


def test_multiply_matches_scipy() -> None:
    rng = np.random.default_rng(2)
    a = mr.rotation.quat_exp(rng.normal(size=(20, 3)))
    b = mr.rotation.quat_exp(rng.normal(size=(20, 3)))
    expect = (to_scipy(a) * to_scipy(b)).as_matrix()
    np.testing.assert_allclose(to_scipy(mr.rotation.quat_multiply(a, b)).as_matrix(), expect, atol=1e-14)


def test_shapes_strides_and_dtypes() -> None:
    rng = np.random.default_rng(3)
    v = rng.normal(size=(4, 5, 6))  # take every other column: a strided (4, 5, 3) view
    view = v[:, :, ::2]
    np.testing.assert_allclose(mr.rotation.quat_exp(view), mr.rotation.quat_exp(np.ascontiguousarray(view)),
                               atol=0)
    np.testing.assert_allclose(
        mr.rotation.quat_exp(view.astype(np.float32)),
        mr.rotation.quat_exp(view.astype(np.float32).astype(np.float64)), atol=0
    )
    assert mr.rotation.quat_exp(np.zeros(3)).shape == (4,)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        mr.rotation.quat_exp(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="NaN"):
        mr.rotation.quat_exp(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="norm"):
        mr.rotation.quat_log(np.array([2.0, 0.0, 0.0, 0.0]))
    with pytest.raises(TypeError):
        mr.rotation.quat_exp("not numbers")


def test_zero_quaternions_are_rejected() -> None:
    with pytest.raises(ValueError, match="norm"):
        mr.rotation.quat_angle(np.zeros(4), np.array([1.0, 0, 0, 0]))
    with pytest.raises(ValueError, match="norm"):
        mr.rotation.quat_multiply(np.zeros(4), np.array([1.0, 0, 0, 0]))


def test_quat_rotate_matches_the_rotation_matrix() -> None:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(6, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(6, 3))
    m = to_scipy(q).as_matrix()
    np.testing.assert_allclose(_core.quat_rotate(q, v), np.einsum("fij,fj->fi", m, v), atol=1e-14)
    with pytest.raises(mr.InvalidArgumentError, match="leading shape"):
        _core.quat_rotate(q, v[:5])
    with pytest.raises(mr.InvalidArgumentError, match="unit quaternions"):
        _core.quat_rotate(2.0 * q, v)


def test_quat_from_matrix_inverts_the_matrix_on_the_short_arc() -> None:
    rng = np.random.default_rng(4)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[:3] = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0]]  # half turns and identity
    back = _core.quat_from_matrix(to_scipy(q).as_matrix())
    assert np.all(back[:, 0] >= 0.0)
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)  # the same rotation
    with pytest.raises(mr.InvalidArgumentError, match="not a rotation"):
        _core.quat_from_matrix(np.diag([1.0, 1.0, -1.0]))  # a mirror
    with pytest.raises(mr.InvalidArgumentError, match="3, 3"):
        _core.quat_from_matrix(np.eye(4))

