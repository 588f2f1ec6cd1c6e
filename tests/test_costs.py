"""Tests of etmpc.costs: quadratic stage and terminal costs (Assumptions 2-3)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticStageCost, QuadraticTerminalCost

Q = np.array([[3.0, 0.5, 0.0], [0.5, 4.0, 0.2], [0.0, 0.2, 0.05]])
R = np.diag([0.9, 1.0])
P = np.array([[2.0, -0.3, 0.1], [-0.3, 1.0, 0.0], [0.1, 0.0, 0.5]])


def test_stage_cost_numpy_and_casadi_agree():
    L = QuadraticStageCost(Q, R)
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    F = ca.Function("L", [x, u], [L(x, u)])
    xm, um = ca.MX.sym("x", 3), ca.MX.sym("u", 2)
    Fmx = ca.Function("Lmx", [xm, um], [L(xm, um)])
    rng = np.random.default_rng(0)
    for _ in range(20):
        xv, uv = rng.normal(size=3), rng.normal(size=2)
        ref = xv @ Q @ xv + uv @ R @ uv
        assert L(xv, uv) == pytest.approx(ref, rel=1e-12)
        assert float(F(xv, uv)) == pytest.approx(ref, rel=1e-12)
        assert float(L(ca.DM(xv), ca.DM(uv))) == pytest.approx(ref, rel=1e-12)
        assert float(Fmx(xv, uv)) == pytest.approx(ref, rel=1e-12)
    assert L(np.zeros(3), np.zeros(2)) == 0.0  # L(0, 0) = 0 (Assumption 2)


def test_terminal_cost_numpy_and_casadi_agree():
    V = QuadraticTerminalCost(P)
    x = ca.SX.sym("x", 3)
    F = ca.Function("V", [x], [V(x)])
    rng = np.random.default_rng(1)
    for _ in range(20):
        xv = rng.normal(size=3)
        assert V(xv) == pytest.approx(xv @ P @ xv, rel=1e-12)
        assert float(F(xv)) == pytest.approx(xv @ P @ xv, rel=1e-12)


def test_stage_lower_bound_assumption2():
    """Lbar(||x||) <= L(x, u) for all u (Assumption 2), tight along the eigenvector of lambda_min(Q)."""
    L = QuadraticStageCost(Q, R)
    assert L.lower_coefficient == pytest.approx(np.linalg.eigvalsh(Q).min())
    rng = np.random.default_rng(2)
    for r in (0.0, 0.1, 1.0, 7.5):
        for _ in range(200):
            x = rng.normal(size=3)
            x *= r / np.linalg.norm(x)
            u = rng.normal(size=2) * rng.uniform(0, 3)
            assert L.lower(r) <= L(x, u) * (1 + 1e-12) + 1e-15
    w, V = np.linalg.eigh(Q)
    x = 2.0 * V[:, 0]
    assert L(x, np.zeros(2)) == pytest.approx(L.lower(2.0), rel=1e-12)


def test_stage_lipschitz_x_is_a_bound_on_the_ball():
    L = QuadraticStageCost(Q, R)
    radius = 1.5
    Lx = L.lipschitz_x(radius)
    assert Lx == pytest.approx(2 * np.linalg.eigvalsh(Q).max() * radius)
    rng = np.random.default_rng(3)

    def in_ball(n):
        z = rng.normal(size=(n, 3))
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        return radius * rng.uniform(size=(n, 1)) ** (1 / 3) * z

    X1, X2 = in_ball(3000), in_ball(3000)
    X2[:1000] = X1[:1000] + 1e-3 * rng.normal(size=(1000, 3))  # nearby pairs too
    X2[:1000] *= np.minimum(1, radius / np.linalg.norm(X2[:1000], axis=1, keepdims=True))
    u = rng.normal(size=2)
    ratios = [abs(L(a, u) - L(b, u)) / np.linalg.norm(a - b) for a, b in zip(X1, X2)]
    assert max(ratios) <= Lx * (1 + 1e-9)
    # the bound is tight: at radius * v_max, gradient 2 Q x has norm Lx
    v = np.linalg.eigh(Q)[1][:, -1]
    a, b = radius * v, (radius - 1e-6) * v
    assert abs(L(a, u) - L(b, u)) / np.linalg.norm(a - b) == pytest.approx(Lx, rel=1e-5)


def test_stage_lipschitz_u_is_a_bound_on_the_ball():
    L = QuadraticStageCost(Q, R)
    radius = 2.0
    Lu = L.lipschitz_u(radius)
    assert Lu == pytest.approx(2 * 1.0 * radius)
    rng = np.random.default_rng(4)
    x = rng.normal(size=3)
    for _ in range(500):
        a, b = rng.normal(size=(2, 2))
        a *= radius * rng.uniform() / np.linalg.norm(a)
        b *= radius * rng.uniform() / np.linalg.norm(b)
        assert abs(L(x, a) - L(x, b)) <= Lu * np.linalg.norm(a - b) * (1 + 1e-9)


def test_terminal_lipschitz_on_level_set_sampled():
    V = QuadraticTerminalCost(P)
    level = 3.0
    LV = V.lipschitz_on_level_set(level)
    assert LV == pytest.approx(2 * np.sqrt(level * np.linalg.eigvalsh(P).max()))
    rng = np.random.default_rng(5)
    w, E = np.linalg.eigh(P)
    Pih = E @ np.diag(1 / np.sqrt(w)) @ E.T

    def in_level_set(n):
        z = rng.normal(size=(n, 3))
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        return np.sqrt(level) * (rng.uniform(size=(n, 1)) ** (1 / 3) * z) @ Pih.T

    X1, X2 = in_level_set(3000), in_level_set(3000)
    assert np.all(np.einsum("ki,ij,kj->k", X1, P, X1) <= level * (1 + 1e-12))
    ratios = [abs(V(a) - V(b)) / np.linalg.norm(a - b) for a, b in zip(X1, X2)]
    assert max(ratios) <= LV * (1 + 1e-9)
    # tight at the boundary point along the eigenvector of lambda_max(P)
    v = E[:, -1]
    a = np.sqrt(level / w[-1]) * v
    assert V(a) == pytest.approx(level)
    b = a * (1 - 1e-7)
    assert abs(V(a) - V(b)) / np.linalg.norm(a - b) == pytest.approx(LV, rel=1e-5)
    with pytest.raises(ValueError, match="level"):
        V.lipschitz_on_level_set(-1.0)
    assert V.lipschitz_on_level_set(0.0) == 0.0


def test_indefinite_or_singular_weights_raise():
    with pytest.raises(ValueError, match="indefinite|definite"):
        QuadraticStageCost(np.diag([1.0, -1.0]), np.eye(1))
    with pytest.raises(ValueError, match="definite"):
        QuadraticStageCost(np.diag([1.0, 0.0]), np.eye(1))  # Assumption 2 needs Lbar in K_inf: Q > 0
    with pytest.raises(ValueError):
        QuadraticStageCost(np.eye(2), -np.eye(1))
    with pytest.raises(ValueError):
        QuadraticStageCost(np.array([[1.0, 2.0], [0.0, 1.0]]), np.eye(1))  # not symmetric
    with pytest.raises(ValueError, match="definite"):
        QuadraticTerminalCost(np.diag([1.0, -0.5]))
    # R may be singular (positive semidefinite)
    L = QuadraticStageCost(np.eye(2), np.zeros((1, 1)))
    assert L(np.ones(2), np.ones(1)) == 2.0
