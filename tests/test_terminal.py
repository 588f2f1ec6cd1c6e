"""Tests of etmpc.terminal and etmpc.terminal_set: h, V, alpha, alpha_v of Assumptions 3-5.

On the manipulator the levels are sampled estimates; an independent fresh
sample (another seed) of ``{V <= alpha}`` measures how often (3.6) and
``f(x, h(x)) in X_f`` actually hold. The fractions are printed (``pytest -s``).
The exact box levels and the optimised maxima are checked against closed
forms (a linear ``f``, quadratic functions on an ellipsoid).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticStageCost, QuadraticTerminalCost
from etmpc import dlqr
from etmpc import ManipulatorParams, manipulator_dynamics, rk4
from etmpc import TerminalIngredients, check_terminal, sample_ellipsoid, terminal_ingredients
from etmpc import EllipsoidMax, TerminalOptimisation, box_level, ellipsoid_extent, maximise_on_ellipsoid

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


# ------------------------------------------------------------------ exact box levels (ellipsoid in a box)


P_BOX = np.array([[4.0, 1.0, 0.0], [1.0, 2.0, 0.3], [0.0, 0.3, 0.5]])


def test_ellipsoid_extent_is_attained_and_not_exceeded():
    """max |c'x| on {x'Px <= c} is sqrt(c c'P^-1 c), attained at x* = sqrt(c) P^-1 c' / sqrt(c'P^-1 c)."""
    level = 2.5
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.3, -1.0, 2.0]])
    ext = ellipsoid_extent(P_BOX, level, C)
    Pi = np.linalg.inv(P_BOX)
    for c, e in zip(C, ext):
        x_star = np.sqrt(level) * Pi @ c / np.sqrt(c @ Pi @ c)
        assert x_star @ P_BOX @ x_star == pytest.approx(level, rel=1e-12)
        assert abs(c @ x_star) == pytest.approx(e, rel=1e-12)
    X = sample_ellipsoid(P_BOX, level, 5000, seed=3)
    assert np.all(np.abs(X @ C.T) <= ext * (1 + 1e-12))
    np.testing.assert_allclose(ellipsoid_extent(P_BOX, level), np.sqrt(level * np.diag(Pi)), rtol=1e-13)


def test_box_level_state_and_input_boxes():
    xbar = np.array([1.0, 0.5, 2.0])
    c = box_level(P_BOX, xbar)
    Pi = np.linalg.inv(P_BOX)
    assert c == pytest.approx(np.min(xbar**2 / np.diag(Pi)), rel=1e-13)
    # at that level the ellipsoid touches the box, and not before
    ext = ellipsoid_extent(P_BOX, c)
    assert np.all(ext <= xbar * (1 + 1e-12)) and np.any(np.isclose(ext, xbar, rtol=1e-12))
    assert np.any(ellipsoid_extent(P_BOX, 1.001 * c) > xbar)
    K = np.array([[-1.0, 0.5, 0.2], [0.0, 2.0, -1.0]])
    cu = box_level(P_BOX, [3.0, np.inf], K)  # the second input unbounded
    assert cu == pytest.approx(9.0 / (K[0] @ Pi @ K[0]), rel=1e-13)
    assert box_level(P_BOX, np.inf) == np.inf
    assert box_level(P_BOX, 1.0) == pytest.approx(1.0 / np.diag(Pi).max())  # a scalar bound for every row


@pytest.mark.parametrize("bound", [0.0, -1.0, [1.0, float("nan"), 1.0]])
def test_box_level_rejects_non_positive_bounds(bound):
    with pytest.raises(ValueError, match="bound must be positive"):
        box_level(P_BOX, bound)


def test_box_level_validates_P_and_C():
    with pytest.raises(ValueError):
        box_level(-np.eye(2), 1.0)
    with pytest.raises(ValueError, match="C must have shape"):
        box_level(np.eye(2), 1.0, np.ones((1, 3)))


# ------------------------------------------------------------------ maximisation over the ellipsoid


def test_maximise_on_ellipsoid_quadratic_form_closed_form():
    """max x'Mx on {x'Px <= c} = c lambda_max(P^-1/2 M P^-1/2); the samples alone fall short in 6-D."""
    rng = np.random.default_rng(0)
    G = rng.normal(size=(6, 6))
    P = G @ G.T + 6 * np.eye(6)
    v = rng.normal(size=6)
    M = np.eye(6) + 20 * np.outer(v, v) / (v @ v)  # one dominant direction
    w, E = np.linalg.eigh(P)
    Pih = E @ np.diag(w**-0.5) @ E.T
    exact = 3.0 * np.linalg.eigvalsh(Pih @ M @ Pih).max()
    for boundary in (False, True):
        r = maximise_on_ellipsoid(lambda x: x @ M @ x, P, 3.0, boundary=boundary, n_samples=300, seed=1)
        assert isinstance(r, EllipsoidMax) and r.boundary is boundary
        assert r.value == pytest.approx(exact, rel=1e-7)
        assert r.value <= exact * (1 + 1e-12)       # attained: never above the true maximum
        assert r.sampled < 0.99 * exact              # what sampling alone reports
        assert r.gain == pytest.approx(r.value - r.sampled) and r.gain > 0
        assert r.x @ P @ r.x <= 3.0 * (1 + 1e-12)
        assert r.x @ M @ r.x == pytest.approx(r.value)


def test_maximise_on_ellipsoid_interior_maximum_and_r_min():
    """-||x - x_c||^2 with x_c inside: the maximum 0 is interior; the boundary search cannot reach it."""
    P = np.diag([1.0, 4.0])
    xc = np.array([0.3, 0.1])
    inside = maximise_on_ellipsoid(lambda x: -float((x - xc) @ (x - xc)), P, 1.0, n_samples=200)
    assert inside.value == pytest.approx(0.0, abs=1e-10)
    np.testing.assert_allclose(inside.x, xc, atol=1e-5)
    on = maximise_on_ellipsoid(lambda x: -float((x - xc) @ (x - xc)), P, 1.0, boundary=True, n_samples=200)
    assert on.value < -0.1 and on.x @ P @ on.x == pytest.approx(1.0)
    # r_min leaves out {x'Px < r_min^2 level}: the origin's value 0 of -||x||^2 is not reached
    away = maximise_on_ellipsoid(lambda x: -float(x @ x), P, 1.0, r_min=0.5, n_samples=200)
    assert away.value == pytest.approx(-0.25 / 4.0, rel=1e-6)  # closest point of {x'Px = 1/4}: (0, 1/4)
    with pytest.raises(ValueError, match="r_min"):
        maximise_on_ellipsoid(lambda x: 0.0, P, 1.0, r_min=1.0)
    with pytest.raises(ValueError, match="level"):
        maximise_on_ellipsoid(lambda x: 0.0, P, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        maximise_on_ellipsoid(lambda x: float("nan"), P, 1.0, n_samples=5)


def test_linear_system_optimised_ingredients_closed_form():
    """f linear: V(f(x,Kx)) = x'Acl'P Acl x, (3.6) = -(kappa-1) x'(Q+K'RK)x, ||Acl x|| / ||x|| <= ||Acl||."""
    kappa = 2.0
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    ti = terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage,
                              kappa=kappa, alpha_max=50.0, n_samples=300, optimise=True)
    o = ti.optimisation
    assert isinstance(o, TerminalOptimisation)
    assert ti.alpha == o.alpha_sampled == 50.0 and ti.alpha_constraint == np.inf
    Acl = A_LIN + B_LIN @ ti.K
    w, E = np.linalg.eigh(ti.P)
    Pih = E @ np.diag(w**-0.5) @ E.T
    alpha_v = ti.alpha * np.linalg.eigvalsh(Pih @ Acl.T @ ti.P @ Acl @ Pih).max()
    assert ti.alpha_v == pytest.approx(alpha_v, rel=1e-8) and o.successor.value == ti.alpha_v
    assert o.alpha_v_sampled <= alpha_v * (1 + 1e-12) and o.successor.sampled <= o.successor.value
    lam = np.linalg.eigvalsh(Pih @ (Q_LIN + ti.K.T @ R_LIN @ ti.K) @ Pih).min()
    assert o.decrease.value == pytest.approx(-(kappa - 1) * ti.alpha * lam, rel=1e-7)
    assert o.decrease_margin == pytest.approx((kappa - 1) * ti.alpha * lam, rel=1e-7)
    assert o.decrease_ratio.value == pytest.approx(-(kappa - 1) * lam, rel=1e-7)
    assert ti.L_fh == pytest.approx(np.linalg.norm(Acl, 2), rel=1e-8) and o.gain.value == ti.L_fh
    assert o.L_fh_sampled <= ti.L_fh * (1 + 1e-12)
    # the default construction is unchanged: no optimisation attached
    plain = terminal_ingredients(lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage,
                                 kappa=kappa, alpha_max=50.0, n_samples=300)
    assert plain.optimisation is None and plain.alpha_v == o.alpha_v_sampled and plain.L_fh == o.L_fh_sampled


def test_linear_system_exact_input_and_state_levels():
    """With box bounds the constraint part of alpha is exact: alpha = ubar^2 / (K P^-1 K')."""
    stage = QuadraticStageCost(Q_LIN, R_LIN)
    lin = (lambda x, u: A_LIN @ x + B_LIN @ u, A_LIN, B_LIN, Q_LIN, R_LIN, stage)
    ti = terminal_ingredients(*lin, u_bound=1.0, n_samples=200)
    exact = 1.0 / (ti.K @ np.linalg.solve(ti.P, ti.K.T)).item()
    assert ti.alpha == ti.alpha_constraint == pytest.approx(exact, rel=1e-14)
    assert np.all(ellipsoid_extent(ti.P, ti.alpha, ti.K) <= 1.0 + 1e-12)
    both = terminal_ingredients(*lin, u_bound=1.0, x_bound=[0.5, 10.0], n_samples=200)
    assert both.alpha == pytest.approx(min(exact, 0.25 / np.linalg.inv(both.P)[0, 0]), rel=1e-14)
    # the sampled path reaches the exact level only from below
    sampled = terminal_ingredients(*lin, u_ok=lambda u: bool(np.all(np.abs(u) <= 1.0)), n_samples=200)
    assert sampled.alpha <= exact and sampled.alpha_constraint == np.inf


def test_manipulator_optimised_against_sampled(manip):
    """dt = 0.05: the optimised alpha_v and L_fh are >= the sampled ones; (3.6) has a margin at the worst point."""
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    fx = F_M(x, u)
    A = np.asarray(ca.Function("A", [x, u], [ca.jacobian(fx, x)])(np.zeros(4), np.zeros(2)))
    B = np.asarray(ca.Function("B", [x, u], [ca.jacobian(fx, u)])(np.zeros(4), np.zeros(2)))
    ti = terminal_ingredients(F_M, A, B, Q_M, R_M, STAGE_M, u_bound=40.0, x_bound=np.pi, n_samples=300,
                              optimise=True)
    o = ti.optimisation
    print(f"\nmanipulator (dt = {DT}): alpha = {ti.alpha:.4g} (sampled {o.alpha_sampled:.4g}, box "
          f"{ti.alpha_constraint:.4g}); alpha_v optimised {o.successor.value:.5g} vs sampled {o.alpha_v_sampled:.5g}; "
          f"(3.6) margin at the worst boundary point {o.decrease_margin:.3g}; L_fh {ti.L_fh:.4g} vs "
          f"sampled {o.L_fh_sampled:.4g}")
    assert ti.alpha <= ti.alpha_constraint and ti.alpha <= o.alpha_sampled
    assert o.decrease_ratio.value <= 0 and o.decrease_margin >= 0
    assert ti.alpha_v >= o.alpha_v_sampled and ti.alpha_v == max(o.alpha_v_sampled, o.successor.value)
    assert ti.alpha_v < ti.alpha
    # near the origin ||f(x,Kx)|| / ||x|| tends to ||A + BK||: the optimised L_fh finds at least that
    assert ti.L_fh >= np.linalg.norm(A + B @ ti.K, 2) * (1 - 1e-6)
    # the worst points are where they say, and the same call gives the same numbers
    assert ti.V(o.successor.x) <= ti.alpha * (1 + 1e-12)
    assert ti.V(F_M(o.successor.x, ti.h(o.successor.x))) == pytest.approx(o.successor.value, rel=1e-12)
    again = terminal_ingredients(F_M, A, B, Q_M, R_M, STAGE_M, u_bound=40.0, x_bound=np.pi, n_samples=300,
                                 optimise=True)
    assert again.alpha == ti.alpha and again.alpha_v == ti.alpha_v


def test_manipulator_optimised_alpha_passes_the_fresh_sample(manip):
    """The sampled alpha fails (3.6) at some fresh samples (test above); the optimised check lowers it.

    After that no fresh sample violates (3.6) or leaves X_f.
    """
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    fx = F_M(x, u)
    A = np.asarray(ca.Function("A", [x, u], [ca.jacobian(fx, x)])(np.zeros(4), np.zeros(2)))
    B = np.asarray(ca.Function("B", [x, u], [ca.jacobian(fx, u)])(np.zeros(4), np.zeros(2)))
    ti = terminal_ingredients(F_M, A, B, Q_M, R_M, STAGE_M, u_ok=lambda v: bool(np.all(np.abs(v) <= 40.0)),
                              n_samples=300, optimise=True)
    o = ti.optimisation
    assert o.alpha_sampled == pytest.approx(manip.alpha, rel=1e-12)  # the same sampled bisection first
    assert ti.alpha < 0.95 * o.alpha_sampled                         # then lowered by the optimised check
    assert o.decrease_ratio.value <= 0
    chk = check_terminal(ti, F_M, STAGE_M, n_samples=2000, seed=11)
    print(f"\noptimised: alpha = {ti.alpha:.4g} (sampled {o.alpha_sampled:.4g}), alpha_v = {ti.alpha_v:.4g}; "
          f"fresh sample: (3.6) {chk.decrease_fraction:.2%}, f(x,h(x)) in X_f {chk.invariance_fraction:.2%}, "
          f"max V(f)/alpha_v = {chk.worst_level_ratio:.4f}")
    assert chk.decrease_fraction == 1.0 and chk.invariance_fraction == 1.0 and chk.worst_level_ratio <= 1.0
