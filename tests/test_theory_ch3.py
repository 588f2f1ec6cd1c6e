"""Tests of the Chapter-3 part of etmpc.theory: Lemma 1, (3.11) and L_Z of (3.15)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from etmpc import jacobian_lipschitz
from etmpc import ManipulatorParams, manipulator_dynamics, rk4
from etmpc import L_Z, feasibility_error_bound, prediction_error_bound
from etmpc.theory._common import _geom


# ------------------------------------------------------------------ _geom


@pytest.mark.parametrize("L", [1 + 1e-15, 1 + 1e-12, 1 - 1e-12, 1 + 1e-8, 1 - 1e-6, 1.3, 0.4, 2.0])
@pytest.mark.parametrize("j", [0, 1, 2, 7, 30])
def test_geom_matches_explicit_sum(L, j):
    explicit = math.fsum(L**i for i in range(j))
    assert _geom(L, j) == pytest.approx(explicit, rel=1e-12, abs=1e-300)


def test_geom_near_one_is_better_than_the_naive_quotient():
    L, j = 1 + 1e-13, 10
    naive = (L**j - 1) / (L - 1)
    exact = math.fsum(L**i for i in range(j))
    assert abs(_geom(L, j) - exact) <= 1e-13 * exact
    assert abs(naive - exact) > abs(_geom(L, j) - exact)  # the reason for expm1


def test_geom_edge_cases():
    assert _geom(1.0, 5) == 5.0
    assert _geom(3.0, 0) == 0.0
    assert _geom(3.0, 1) == 1.0
    with pytest.raises(ValueError):
        _geom(2.0, -1)
    with pytest.raises(ValueError):
        _geom(0.0, 2)


# ------------------------------------------------------------------ Lemma 1


@pytest.mark.parametrize("L_f", [0.7, 1.0, 1.25])
def test_lemma1_is_attained_by_aligned_disturbance_on_a_linear_map(L_f):
    """x+ = A x + w with A = L_f * rotation (||A|| = L_f) and w = gamma * A^k v: the bound is attained."""
    th = 0.3
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    A = L_f * rot
    gamma = 0.05
    x_hat = np.array([1.0, -2.0])
    x = x_hat.copy()
    v = np.array([1.0, 0.0])
    for j in range(1, 16):
        # disturbance rotated along with the dynamics so that all contributions line up
        w = gamma * np.linalg.matrix_power(rot, j - 1) @ v
        x, x_hat = A @ x + w, A @ x_hat
        err = np.linalg.norm(x - x_hat)
        bound = prediction_error_bound(L_f, j, gamma)
        assert err <= bound * (1 + 1e-12)
        assert err == pytest.approx(bound, rel=1e-12)
    assert prediction_error_bound(L_f, 0, gamma) == 0.0  # e(k|k) = 0


def test_lemma1_random_disturbances_on_a_linear_map():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 3))
    L_f = np.linalg.norm(A, 2)
    gamma = 0.1
    for _ in range(20):
        x = x_hat = rng.normal(size=3)
        for j in range(1, 8):
            w = rng.normal(size=3)
            w *= gamma * rng.uniform() / np.linalg.norm(w)
            x, x_hat = A @ x + w, A @ x_hat
            assert np.linalg.norm(x - x_hat) <= prediction_error_bound(L_f, j, gamma) * (1 + 1e-12)


def test_lemma1_manipulator_with_sampled_disturbances():
    """RK4 manipulator (dt = 0.05) with ||w|| <= gamma: Lemma 1 with the sampled L_f (x-Jacobian on a box).

    L_f is a sampled estimate of sup ||df/dx|| on the box; every trajectory is checked to stay in
    the box, where L_f applies.
    """
    f = rk4(manipulator_dynamics(ManipulatorParams()), 0.05)
    z = ca.SX.sym("z", 6)
    Jx = ca.Function("Jx", [z], [ca.jacobian(f(z[:4], z[4:]), z[:4])])
    lo = np.array([-np.pi, -np.pi, -10.0, -10.0, -40.0, -40.0])
    est = jacobian_lipschitz(Jx, lo, -lo, n_samples=1500)
    L_f = est.value
    assert L_f > 1
    gamma = 0.02
    rng = np.random.default_rng(1)
    worst_ratio = {1: 0.0, 2: 0.0}  # j = 1 and j >= 2
    for _trial in range(10):
        x0 = rng.uniform([-1.5, -1.5, -1, -1], [1.5, 1.5, 1, 1])
        U = rng.uniform(-5, 5, size=(10, 2))
        x_hat, x = x0.copy(), x0.copy()
        for j, u in enumerate(U, start=1):
            w = rng.normal(size=4)
            w *= gamma / np.linalg.norm(w)  # on the boundary of W
            x_hat, x = f(x_hat, u), f(x, u) + w
            for s in (x_hat, x):
                assert np.all(np.abs(s[:2]) <= np.pi) and np.all(np.abs(s[2:]) <= 10.0)
            ratio = np.linalg.norm(x - x_hat) / prediction_error_bound(L_f, j, gamma)
            worst_ratio[min(j, 2)] = max(worst_ratio[min(j, 2)], ratio)
            assert ratio <= 1.0 + 1e-12  # j = 1: e = ||w|| = gamma, the bound exactly
    print(f"L_f = {L_f:.4g}, worst error/bound: j = 1 {worst_ratio[1]:.4g}, j >= 2 {worst_ratio[2]:.4g}")
    assert worst_ratio[1] == pytest.approx(1.0)  # attained at j = 1 (e = ||w_0|| = gamma)
    assert worst_ratio[2] < 1.0


def test_prediction_error_bound_bad_arguments():
    with pytest.raises(ValueError):
        prediction_error_bound(0.0, 2, 0.1)
    with pytest.raises(ValueError):
        prediction_error_bound(1.2, 2, -0.1)
    with pytest.raises(ValueError):
        prediction_error_bound(1.2, -1, 0.1)


# ------------------------------------------------------------------ L_Z (3.15)


def test_L_Z_by_hand_small_N():
    L_V, L_f, L_c, N = 2.0, 1.5, 3.0, 3
    # m = 0: p = 2: 2 * 1.5^2 + 3 * (1 + 1.5) = 4.5 + 7.5 = 12
    assert L_Z(L_V, L_f, L_c, N, 0) == pytest.approx(12.0)
    # m = 1: p = 1: 2 * 1.5 + 3 * 1 = 6
    assert L_Z(L_V, L_f, L_c, N, 1) == pytest.approx(6.0)
    # m = 2: p = 0: L_V
    assert L_Z(L_V, L_f, L_c, N, 2) == pytest.approx(2.0)
    # L_f = 1: the geometric factor is p
    assert L_Z(2.0, 1.0, 3.0, 4, 0) == pytest.approx(2.0 + 3.0 * 3)
    # L_f < 1 (contractive nominal model)
    assert L_Z(1.0, 0.5, 4.0, 3, 0) == pytest.approx(0.25 + 4.0 * 1.5)


@pytest.mark.parametrize("L_f", [0.8, 1.0, 1.7])
def test_L_Z_last_step_is_L_V(L_f):
    assert L_Z(3.3, L_f, 7.0, 10, 9) == 3.3


def test_L_Z_decreasing_in_m_for_expansive_model():
    vals = [L_Z(2.0, 1.2, 1.0, 8, m) for m in range(8)]
    assert all(a > b for a, b in zip(vals, vals[1:]))


def test_L_Z_matches_3_43_linear_form():
    """(3.43): L_j^linear = xi eta^((N-1)-j) + ||Q|| (eta^((N-1)-j) - 1)/(eta - 1)."""
    xi, eta, Qn, N = 4.0, 1.1, 2.5, 6
    for j in range(N):
        p = N - 1 - j
        assert L_Z(xi, eta, Qn, N, j) == pytest.approx(xi * eta**p + Qn * (eta**p - 1) / (eta - 1))


@pytest.mark.parametrize("m", [-1, 5])
def test_L_Z_m_out_of_range(m):
    with pytest.raises(ValueError, match="m must"):
        L_Z(1.0, 1.1, 1.0, 5, m)


# ------------------------------------------------------------------ (3.11)


def test_feasibility_error_bound_formula():
    alpha, alpha_v, L_V, L_f, N = 10.0, 6.0, 2.0, 1.5, 4
    for m in range(N):
        expected = (alpha - alpha_v) / (L_V * L_f ** (N - 1 - m))
        assert feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, m) == pytest.approx(expected, rel=1e-15)
    assert feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, N - 1) == pytest.approx(2.0)
    assert feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, 0) == pytest.approx(4.0 / (2.0 * 3.375))
    assert feasibility_error_bound(5.0, 5.0, 1.0, 1.2, 3, 0) == 0.0  # alpha = alpha_v is allowed


def test_feasibility_error_bound_keeps_terminal_state_in_Xf_n():
    """(3.9)-(3.11) on a linear map: an error at the bound moves V(x^(k+N-1|.)) by at most alpha - alpha_v."""
    A = np.array([[1.1, 0.2], [0.0, 0.9]])
    L_f = np.linalg.norm(A, 2)
    Pm = np.array([[2.0, 0.3], [0.3, 1.0]])
    alpha, alpha_v, N = 4.0, 3.0, 5
    L_V = 2 * np.sqrt(alpha * np.linalg.eigvalsh(Pm).max())
    rng = np.random.default_rng(2)
    for m in range(N):
        e_max = feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, m)
        for _ in range(50):
            # a terminal-ish point at level alpha_v, predicted from k-1, and a perturbed x_{k+m}
            z = rng.normal(size=2)
            xT = z * np.sqrt(alpha_v / (z @ Pm @ z))
            d = rng.normal(size=2)
            d *= e_max / np.linalg.norm(d)
            # propagate the error (N-1-m) steps through A
            xT2 = xT + np.linalg.matrix_power(A, N - 1 - m) @ d
            assert xT2 @ Pm @ xT2 <= alpha * (1 + 1e-12)


def test_feasibility_error_bound_errors():
    with pytest.raises(ValueError, match="alpha"):
        feasibility_error_bound(1.0, 2.0, 1.0, 1.1, 5, 0)
    with pytest.raises(ValueError, match="m must"):
        feasibility_error_bound(2.0, 1.0, 1.0, 1.1, 5, 5)
    with pytest.raises(ValueError, match="m must"):
        feasibility_error_bound(2.0, 1.0, 1.0, 1.1, 5, -1)
