"""Tests of etmpc.terminal: h, V, alpha, alpha_v of Assumptions 3-5.

On the manipulator the levels are sampled estimates; an independent fresh
sample (another seed) of ``{V <= alpha}`` measures how often (3.6) and
``f(x, h(x)) in X_f`` actually hold. The fractions are printed (``pytest -s``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticStageCost, QuadraticTerminalCost
from etmpc import dlqr
from etmpc import ManipulatorParams, manipulator_dynamics, rk4
from etmpc import TerminalIngredients, sample_ellipsoid, terminal_ingredients

# ------------------------------------------------------------------ sample_ellipsoid


@pytest.mark.parametrize("n", [200, 301])
def test_sample_ellipsoid_inside_and_half_on_boundary(n):
    P = np.array([[4.0, 1.0, 0.0], [1.0, 2.0, 0.3], [0.0, 0.3, 0.5]])
    level = 2.5
    X = sample_ellipsoid(P, level, n, seed=7)
    assert X.shape == (n, 3)
    v = np.einsum("ki,ij,kj->k", X, P, X)
    assert np.all(v <= level + 1e-12)
    on = np.abs(v - level) <= 1e-10 * level
    assert on.sum() == int(0.5 * n)
    assert np.all(on[: int(0.5 * n)])
    assert np.all(v[int(0.5 * n):] < level * (1 - 1e-10))  # the rest strictly inside (almost surely)
    np.testing.assert_array_equal(X, sample_ellipsoid(P, level, n, seed=7))


def test_sample_ellipsoid_boundary_fraction():
    P = np.diag([1.0, 9.0])
    X = sample_ellipsoid(P, 1.0, 100, seed=0, boundary_fraction=0.2)
    v = np.einsum("ki,ij,kj->k", X, P, X)
    assert np.sum(np.abs(v - 1) < 1e-12) == 20
    # the interior points fill the ellipsoid: some are deep inside
    assert v[20:].min() < 0.2


# ------------------------------------------------------------------ linear system


A_LIN = np.array([[1.0, 0.1], [0.0, 1.0]])
B_LIN = np.array([[0.005], [0.1]])
Q_LIN = np.diag([1.0, 0.5])
R_LIN = np.array([[0.1]])


def test_linear_system_alpha_is_alpha_max():
    """f(x, u) = Ax + Bu: no nonlinearity limits the level, (3.6) holds with margin (kappa - 1)(Q + K'RK)."""
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    ti = terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage,
                              kappa=2.0, alpha_max=1e3, n_samples=400)
    assert isinstance(ti, TerminalIngredients)
    assert ti.alpha == 1e3
    assert ti.decrease_margin <= 0
    assert 0 < ti.alpha_v < ti.alpha
    np.testing.assert_allclose(ti.K, dlqr(A_LIN, B_LIN, Q_LIN, R_LIN).K)
    Acl = A_LIN + B_LIN @ ti.K
    # P solves the kappa-Lyapunov equation
    np.testing.assert_allclose(Acl.T @ ti.P @ Acl - ti.P, -2.0 * (Q_LIN + ti.K.T @ R_LIN @ ti.K), atol=1e-8)
    # exact constants
    assert ti.L_V == pytest.approx(QuadraticTerminalCost(ti.P).lipschitz_on_level_set(ti.alpha))
    assert ti.L_h == pytest.approx(np.linalg.norm(ti.K, 2))
    assert ti.L_fh <= np.linalg.norm(Acl, 2) * (1 + 1e-12)
    # alpha_v is bounded by the exact max of V(Acl x) on {V <= alpha}: alpha * lambda_max(P^-1/2 Acl' P Acl P^-1/2)
    w, E = np.linalg.eigh(ti.P)
    Pih = E @ np.diag(w**-0.5) @ E.T
    exact = ti.alpha * np.linalg.eigvalsh(Pih @ Acl.T @ ti.P @ Acl @ Pih).max()
    assert ti.alpha_v <= exact * (1 + 1e-12)
    assert ti.alpha_v >= 0.95 * exact  # the boundary samples come close
    assert ti.h(np.array([1.0, 2.0])) == pytest.approx(ti.K @ [1.0, 2.0])
    assert ti.V(np.array([1.0, 2.0])) == pytest.approx(np.array([1.0, 2.0]) @ ti.P @ [1.0, 2.0])


def test_linear_system_input_bound_limits_alpha():
    """With |u| <= 1 the level is the largest sampled one with |Kx| <= 1 on {V <= alpha}."""
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    ti = terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage,
                              u_ok=lambda u: bool(np.all(np.abs(u) <= 1.0)), n_samples=400)
    # exact: max |Kx| on {x'Px <= alpha} = sqrt(alpha K P^-1 K')
    exact_alpha = 1.0 / (ti.K @ np.linalg.solve(ti.P, ti.K.T)).item()
    assert ti.alpha <= exact_alpha * (1 + 1e-9)
    assert ti.alpha >= 0.9 * exact_alpha
    assert ti.decrease_margin <= 0


@pytest.mark.parametrize("kappa", [1.0, 0.5])
def test_kappa_at_most_one_raises(kappa):
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    with pytest.raises(ValueError, match="kappa"):
        terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage, kappa=kappa)


def test_no_admissible_level_raises():
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    with pytest.raises(ValueError, match="no positive level"):
        terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage,
                             u_ok=lambda u: False, n_samples=50)


# ------------------------------------------------------------------ manipulator


DT = 0.05
Q_M = np.diag([10.0, 10.0, 1.0, 1.0])
R_M = 0.1 * np.eye(2)
F_M = rk4(manipulator_dynamics(ManipulatorParams()), DT)
STAGE_M = QuadraticStageCost(Q_M, R_M)


@pytest.fixture(scope="module")
def manip():
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    fx = F_M(x, u)
    A = np.asarray(ca.Function("A", [x, u], [ca.jacobian(fx, x)])(np.zeros(4), np.zeros(2)))
    B = np.asarray(ca.Function("B", [x, u], [ca.jacobian(fx, u)])(np.zeros(4), np.zeros(2)))
    tau = ManipulatorParams().tau_max
    ti = terminal_ingredients(F_M, A, B, Q_M, R_M, STAGE_M, u_ok=lambda v: bool(np.all(np.abs(v) <= tau)),
                              n_samples=300)
    return ti


def test_manipulator_levels(manip):
    ti = manip
    assert 0 < ti.alpha_v <= ti.alpha < 1e3  # the nonlinearity limits alpha
    assert ti.decrease_margin <= 0
    assert ti.n_samples == 300 and ti.kappa == 2.0
    assert ti.L_V == pytest.approx(2 * np.sqrt(ti.alpha * np.linalg.eigvalsh(ti.P).max()))
    assert ti.L_h == pytest.approx(np.linalg.norm(ti.K, 2))
    # h(x) in U on X_f^n (sampled; the bound of Assumption 4)
    X = sample_ellipsoid(ti.P, ti.alpha, 300, seed=0)
    assert np.all(np.abs(X @ ti.K.T) <= 40.0)


def test_manipulator_fresh_sample(manip):
    """Independent sample (seed 11) of {V <= alpha}: how often do (3.6) and f(x, h(x)) in X_f hold?"""
    ti = manip
    X = sample_ellipsoid(ti.P, ti.alpha, 2000, seed=11)
    dec, succ = [], []
    for x in X:
        u = ti.h(x)
        xn = F_M(x, u)
        succ.append(ti.V(xn))
        dec.append(ti.V(xn) - ti.V(x) + STAGE_M(x, u))
    dec, succ = np.array(dec), np.array(succ)
    frac_dec = float(np.mean(dec <= 0))
    frac_inv = float(np.mean(succ <= ti.alpha_v))
    print(f"\nmanipulator terminal set: alpha = {ti.alpha:.4g}, alpha_v = {ti.alpha_v:.4g}; fresh sample of 2000: "
          f"(3.6) holds for {frac_dec:.2%} (worst excess {dec.max():.3g}), "
          f"f(x,h(x)) in X_f for {frac_inv:.2%} (max V(f)/alpha_v = {succ.max() / ti.alpha_v:.4f})")
    assert frac_dec >= 0.99
    # sampled estimate: alpha_v is the max over 300 samples, so on a fresh sample of the same
    # (half-boundary) distribution about 1/151 of the boundary points exceed it in expectation
    assert frac_inv >= 0.98
    assert succ.max() <= 1.05 * ti.alpha_v
    # ... and every successor stays inside X_f^n, which is what feasibility (3.10)-(3.11) uses
    assert succ.max() <= ti.alpha
