"""Multilevel B-splines and displacement maps from Python."""

from __future__ import annotations

import numpy as np
import pytest

import motionrecon as mr
from conftest import MOCAP


def test_cubic_reproduced_and_derivatives() -> None:
    t = np.linspace(0.0, 2.0, 49)  # 24 Hz over 2 s, seconds
    v = np.stack([1 + 2 * t - t**2 + 0.5 * t**3, -t**3], axis=1)
    s = mr.displacement.MultilevelBSpline.fit(t, v, knot_spacing=4 / 24)
    dense = np.linspace(0.0, 2.0, 241)  # 120 Hz
    val, d1, d2 = s.evaluate(dense, derivatives=2)
    np.testing.assert_allclose(val[:, 0], 1 + 2 * dense - dense**2 + 0.5 * dense**3, atol=1e-8)
    np.testing.assert_allclose(d1[:, 1], -3 * dense**2, atol=1e-7)
    np.testing.assert_allclose(d2[:, 0], -2 + 3 * dense, atol=1e-6)


def test_noise_attenuation() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(101.0)
    truth = np.sin(2 * np.pi * t / 40)[:, None]
    noisy = truth + rng.normal(scale=0.05, size=truth.shape)
    e = {}
    for h in (1.0, 4.0):
        s = mr.displacement.MultilevelBSpline.fit(t, noisy, h)
        e[h] = float(np.sqrt(np.mean((s.evaluate(t) - truth) ** 2)))
    assert e[4.0] < 0.7 * e[1.0]


def test_missing_values_weights_and_strided_input() -> None:
    t = np.arange(20.0)
    v = np.stack([np.cos(t / 3), np.sin(t / 3)], axis=1)
    v_missing = v.copy()
    v_missing[5, 0] = np.nan
    a = mr.displacement.MultilevelBSpline.fit(t, v_missing, 2.0)
    w = np.ones(20)
    w[5] = 0.0
    b = mr.displacement.MultilevelBSpline.fit(t, v, 2.0, weights=w)
    np.testing.assert_allclose(a.evaluate(t)[:, 0], b.evaluate(t)[:, 0], atol=1e-12)
    wide = np.zeros((20, 4))
    wide[:, ::2] = v
    np.testing.assert_allclose(mr.displacement.MultilevelBSpline.fit(t, wide[:, ::2], 2.0).evaluate(t),
                               mr.displacement.MultilevelBSpline.fit(t, v, 2.0).evaluate(t), atol=0)


@pytest.mark.parametrize(
    "times, values, spacing, says",
    [
        ([0.0, 2.0, 1.0], [[0.0], [1.0], [2.0]], 1.0, "sorted"),
        ([0.0, 1.0, 2.0], [[0.0], [1.0], [2.0]], 0.0, "knot_spacing"),
        ([0.0, np.nan, 2.0], [[0.0], [1.0], [2.0]], 1.0, "not finite"),
        ([], np.zeros((0, 1)), 1.0, "no samples"),
        ([0.0, 1.0, 2.0], [[0.0], [1.0]], 1.0, r"values: expected .* \(3, any\)"),
    ],
)
def test_bad_input(times, values, spacing, says) -> None:
    with pytest.raises(ValueError, match=says):
        mr.displacement.MultilevelBSpline.fit(np.array(times), np.array(values), spacing)


def test_evaluate_outside_domain() -> None:
    s = mr.displacement.MultilevelBSpline.fit(np.arange(5.0), np.zeros((5, 1)), 1.0)
    with pytest.raises(ValueError, match="outside the domain"):
        s.evaluate([5.5])


def test_displacement_round_trip_on_real_clips() -> None:
    a = mr.load_bvh(MOCAP / "cmu_10_01_soccer_kick.bvh").slice(1, 201)
    b = mr.load_bvh(MOCAP / "cmu_10_05_soccer_kick.bvh").slice(1, 201).with_skeleton(a.skeleton)
    root, rots = mr.displacement.displacement(a, b)
    back = mr.displacement.add_displacement(b, root, rots)
    assert mr.rotation.quat_angle(back.rotations, a.rotations).max() < 1e-12
    np.testing.assert_allclose(back.root_positions, a.root_positions, atol=1e-12)
    moved = mr.displacement.add_dof_displacement(b, np.full((200, 40), 0.1))
    theta = mr.displacement.dof_displacement(moved, b)
    np.testing.assert_allclose(theta, 0.1, atol=1e-12)
    same = mr.displacement.add_displacement(b, np.zeros((200, 3)), np.zeros((200, 31, 3)))
    assert mr.rotation.quat_angle(same.rotations, b.rotations).max() < 1e-15


def test_smooth_dof_displacement_at_the_reference_rate() -> None:
    ref = mr.load_bvh(MOCAP / "cmu_10_04_walk.bvh").slice(1, 241)  # 2 s at 120 Hz
    times = np.arange(0, 48) / 24.0  # video frames inside the reference's 1.99 s
    theta = np.zeros((48, 40))
    theta[:, 10] = 0.2 * times  # a slowly growing hip rotation
    out = mr.displacement.smooth_dof_displacement(ref, times, theta, knot_spacing=4 / 24)
    assert out.num_frames == ref.num_frames and out.fps == ref.fps
    d = mr.displacement.dof_displacement(out, ref)
    np.testing.assert_allclose(d[:, 10], 0.2 * np.arange(240) / ref.fps, atol=1e-7)
    np.testing.assert_allclose(np.delete(d, 10, axis=1), 0.0, atol=1e-9)


def test_review_regressions() -> None:
    rng = np.random.default_rng(0)
    # Noisy samples with a 1.25 s gap: the spline stays near the data.
    t = np.arange(161) / 24
    t = np.r_[t[:30], t[60:]]
    v = 0.05 * rng.normal(size=(131, 1))
    s = mr.displacement.MultilevelBSpline.fit(t, v, 4 / 24, domain=(0, 7))
    assert np.abs(s.evaluate(np.linspace(0, 7, 20001))).max() < 2 * np.abs(v).max()
    # One NaN in channel 0 switches to the per-channel form; the other channels do not change.
    t3 = np.arange(51) / 24
    z = np.stack([np.sin(3 * t3 + c) for c in range(4)], 1) + 0.01 * rng.normal(size=(51, 4))
    a = mr.displacement.MultilevelBSpline.fit(t3, z, 1 / 24).evaluate(t3)
    z2 = z.copy()
    z2[10, 0] = np.nan
    b = mr.displacement.MultilevelBSpline.fit(t3, z2, 1 / 24).evaluate(t3)
    np.testing.assert_allclose(a[:, 1:], b[:, 1:], atol=1e-12)
    # Huge weights and absurdly fine spacings.
    r = mr.displacement.MultilevelBSpline.fit(np.arange(50.0), np.sin(np.arange(50.0))[:, None], 1.0,
                                              weights=np.full(50, 1e308))
    assert np.all(np.isfinite(r.evaluate([10.0])))
    with pytest.raises(ValueError, match="too small"):
        mr.displacement.MultilevelBSpline.fit(np.arange(10.0), np.arange(10.0)[:, None], 3e-6)
