"""Tests of etmpc.lipschitz: sampled Lipschitz estimates (L_f of Lemma 1, Section 3.3.1)."""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pytest

from etmpc import LipschitzEstimate, jacobian_lipschitz, pairwise_lipschitz, sample_box
from etmpc import ManipulatorParams, manipulator_dynamics, rk4, unicycle_step


def test_sample_box_has_centre_corners_and_is_deterministic():
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 0.5, 3.0])
    Z = sample_box(lo, hi, 50, seed=3)
    assert Z.shape == (50, 3)
    np.testing.assert_allclose(Z[0], (lo + hi) / 2)
    corners = {tuple(c) for c in itertools.product(*zip(lo, hi))}
    assert corners <= {tuple(z) for z in Z[1:9]}
    assert np.all((Z >= lo) & (Z <= hi))
    np.testing.assert_array_equal(Z, sample_box(lo, hi, 50, seed=3))
    # fewer requested samples than centre + corners: all of those are still there
    assert len(sample_box(lo, hi, 2)) == 9


def test_sample_box_rejects_bad_box():
    with pytest.raises(ValueError):
        sample_box([1.0], [0.0], 10)
    with pytest.raises(ValueError):
        sample_box([0.0, 0.0], [1.0], 10)


def test_jacobian_lipschitz_linear_map_is_exact():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 3))
    est = jacobian_lipschitz(lambda z: A, -np.ones(3), np.ones(3), n_samples=30)
    assert isinstance(est, LipschitzEstimate)
    assert est.value == est.raw == np.linalg.norm(A, 2)
    assert est.inflate == 1.0
    assert est.n_samples == 30  # centre + 8 corners + 21 uniform


def test_jacobian_lipschitz_sin_attained_at_corner():
    """d/dx sin x = cos x on [0, 1]: the sup 1 is attained at the corner x = 0 only."""
    est = jacobian_lipschitz(lambda z: np.array([[np.cos(z[0])]]), [0.0], [1.0], n_samples=100)
    assert est.raw == 1.0
    np.testing.assert_array_equal(est.argmax, [0.0])
    # the same with a stated safety factor
    est2 = jacobian_lipschitz(lambda z: np.array([[np.cos(z[0])]]), [0.0], [1.0], n_samples=100, inflate=1.2)
    assert est2.value == pytest.approx(1.2) and est2.raw == 1.0


def test_jacobian_lipschitz_inflate_below_one_raises():
    with pytest.raises(ValueError, match="inflate"):
        jacobian_lipschitz(lambda z: np.eye(1), [0.0], [1.0], inflate=0.99)


def _casadi_pair(f, n, m):
    z = ca.SX.sym("z", n + m)
    expr = f(z[:n], z[n:])
    F = ca.Function("F", [z], [expr])
    J = ca.Function("J", [z], [ca.jacobian(expr, z)])
    return (lambda v: np.asarray(F(v), float).reshape(-1)), J


def test_pairwise_below_jacobian_manipulator():
    f = rk4(manipulator_dynamics(ManipulatorParams()), 0.05)
    F, J = _casadi_pair(f, 4, 2)
    lo = np.array([-np.pi / 2, -np.pi / 2, -2.0, -2.0, -40.0, -40.0])
    hi = -lo
    est = jacobian_lipschitz(J, lo, hi, n_samples=1500)
    pw = pairwise_lipschitz(F, lo, hi, n_pairs=1500)
    assert 1.0 < pw <= est.raw * 1.01
    # the Jacobian from CasADi agrees with finite differences at the argmax
    z = est.argmax
    Jfd = np.column_stack([(F(z + 1e-6 * e) - F(z - 1e-6 * e)) / 2e-6 for e in np.eye(6)])
    np.testing.assert_allclose(np.asarray(J(z)), Jfd, atol=1e-6)


def test_pairwise_below_jacobian_unicycle():
    F, J = _casadi_pair(unicycle_step(0.1), 3, 2)
    lo = np.array([-8.0, -3.0, -np.pi, -2.0, -2.0])
    hi = -lo
    est = jacobian_lipschitz(J, lo, hi, n_samples=1500)
    pw = pairwise_lipschitz(F, lo, hi, n_pairs=1500)
    assert 1.0 <= pw <= est.raw * 1.01
    # the identity part of the Jacobian bounds it below by 1
    assert est.raw >= 1.0


def test_pairwise_linear_map_bounded_by_norm():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(2, 4))
    pw = pairwise_lipschitz(lambda z: A @ z, -np.ones(4), np.ones(4), n_pairs=500, seed=2)
    assert pw <= np.linalg.norm(A, 2) + 1e-12
    assert pw >= 0.5 * np.linalg.norm(A, 2)
