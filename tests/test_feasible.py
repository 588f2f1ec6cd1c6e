"""Tests of etmpc.feasible: the shifted sequence (3.7) and its cost J^-_N (Lemma 3); and of the
smallest terminal level for which the OCP is feasible (etmpc.analysis.terminal_set)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticStageCost, QuadraticTerminalCost
from etmpc import FeasibleSequence, feasible_sequence
from etmpc import NMPCSettings, NonlinearMPC
from etmpc import terminal_ingredients
from etmpc import LevelBracket, reach_bound, smallest_feasible_level

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q = np.diag([1.0, 0.5])
R = np.array([[0.1]])
STAGE = QuadraticStageCost(Q, R)


def lin(x, u):
    return A @ x + B @ u


# ------------------------------------------------------------------ structure of (3.7)


@pytest.mark.parametrize("m", range(5))
def test_feasible_sequence_structure(m):
    """inputs = [u*(k+m|k-1) .. u*(k+N-2|k-1), h(x^(k+N-1|k+m)) .. h(x^(k+N+m-1|k+m))]."""
    N = 5
    K = np.array([[-2.0, -3.0]])
    U = np.arange(1.0, N + 1).reshape(N, 1) * 10  # u*(k-1+i|k-1) = 10 (i + 1): recognisable
    x = np.array([0.3, -0.2])
    fs = feasible_sequence(lin, lambda z: K @ z, STAGE, QuadraticTerminalCost(np.eye(2)), U, x, m)
    assert isinstance(fs, FeasibleSequence)
    assert fs.inputs.shape == (N, 1) and fs.states.shape == (N + 1, 2)
    n_opt = N - 1 - m  # remaining optimal inputs, j = m..N-2
    np.testing.assert_array_equal(fs.inputs[:n_opt], U[m + 1:])
    for j in range(n_opt, N):  # m + 1 inputs of the local controller
        np.testing.assert_allclose(fs.inputs[j], K @ fs.states[j], rtol=1e-14)
    np.testing.assert_array_equal(fs.states[0], x)
    for j in range(N):
        np.testing.assert_allclose(fs.states[j + 1], lin(fs.states[j], fs.inputs[j]), rtol=1e-14)
    cost = sum(STAGE(a, b) for a, b in zip(fs.states[:-1], fs.inputs)) + fs.states[-1] @ fs.states[-1]
    assert fs.cost == pytest.approx(cost, rel=1e-13)


@pytest.mark.parametrize("m", [-1, 4, 10])
def test_feasible_sequence_bad_m_raises(m):
    U = np.zeros((4, 1))
    with pytest.raises(ValueError, match="m must"):
        feasible_sequence(lin, lambda z: np.zeros(1), STAGE, lambda z: 0.0, U, np.zeros(2), m)


def test_feasible_sequence_scalar_by_hand():
    """x+ = x + u, h(x) = -x, N = 3, m = 0: inputs [u*_1, u*_2, h(x_2)] from x = 0."""
    U = np.array([[1.0], [2.0], [3.0]])
    fs = feasible_sequence(lambda x, u: x + u, lambda z: -z, lambda x, u: float(x @ x), lambda x: 0.0,
                           U, np.array([0.0]), 0)
    np.testing.assert_allclose(fs.inputs.ravel(), [2.0, 3.0, -5.0])
    np.testing.assert_allclose(fs.states.ravel(), [0.0, 2.0, 5.0, 0.0])


# ------------------------------------------------------------------ Lemma 3, nominal case


@pytest.fixture(scope="module")
def terminal():
    return terminal_ingredients(lin, A, B, Q, R, STAGE, kappa=2.0, alpha_max=50.0, n_samples=300)


@pytest.fixture(scope="module")
def solution(terminal):
    V = QuadraticTerminalCost(terminal.P)
    mpc = NonlinearMPC(
        lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1, 8,
        stage_cost=STAGE, terminal_cost=V,
        u_bounds=(-2.0, 2.0),
        terminal_set=V, terminal_level=terminal.alpha_v,
        settings=NMPCSettings(solver_options={"ipopt.tol": 1e-10}),
    )
    return mpc.solve(np.array([1.5, -0.5]))


@pytest.mark.parametrize("m", range(8))
def test_lemma3_nominal_cost_decrease(terminal, solution, m):
    """e = 0 (x_{k+m} = x^(k+m|k-1)): J^-_N(k+m) <= J*_N(k-1) - sum_{i=0}^m L(x_{k-1+i}, u_{k-1+i}).

    This is (3.15) with e = 0; it follows from (3.6) on X_f, where the optimal
    terminal state lies (and X_f^n is invariant under h for this linear model).
    """
    U, X = solution.inputs, solution.states
    N = U.shape[0]
    V = QuadraticTerminalCost(terminal.P)
    fs = feasible_sequence(lin, terminal.h, STAGE, V, U, X[m + 1], m)
    # the kept part reproduces the optimal prediction (up to the solver's shooting tolerance)
    np.testing.assert_allclose(fs.states[: N - m], X[m + 1:], atol=1e-7)
    # the optimal terminal state is in X_f, so the appended h-steps satisfy (3.6)
    assert V(X[N]) <= terminal.alpha_v * (1 + 1e-6)
    spent = sum(STAGE(X[i], U[i]) for i in range(m + 1))
    assert fs.cost <= solution.cost - spent + 1e-6 * solution.cost
    # the decrease is strict here: kappa = 2 leaves (kappa - 1)(Q + K'RK) per h-step
    if np.linalg.norm(X[N]) > 1e-6:
        assert fs.cost < solution.cost - spent


def test_lemma3_linear_lqr_terminal_is_equality():
    """Unconstrained linear MPC with the LQR terminal cost: (3.6) holds with equality, so does Lemma 3 at e = 0."""
    from etmpc import dlqr

    lqr = dlqr(A, B, Q, R)
    V = QuadraticTerminalCost(lqr.P)
    N = 6
    x0 = np.array([1.0, 0.4])
    # the unconstrained MPC with V = LQR cost-to-go is the LQR: build its solution in closed form
    xs, us = [x0], []
    for _ in range(N):
        us.append(lqr.K @ xs[-1])
        xs.append(lin(xs[-1], us[-1]))
    U, X = np.array(us), np.array(xs)
    J = sum(STAGE(a, b) for a, b in zip(X[:-1], U)) + V(X[-1])
    assert J == pytest.approx(x0 @ lqr.P @ x0, rel=1e-9)
    for m in range(N):
        fs = feasible_sequence(lin, lambda z: lqr.K @ z, STAGE, V, U, X[m + 1], m)
        spent = sum(STAGE(X[i], U[i]) for i in range(m + 1))
        assert fs.cost == pytest.approx(J - spent, rel=1e-9)


# ------------------------------------------------------------------ Lemma 3 with an error


@pytest.mark.parametrize("m", [0, 2, 5, 7])
@pytest.mark.parametrize("e", [1e-3, 0.05, 0.3])
def test_lemma3_bound_with_error(terminal, solution, m, e):
    """x_{k+m} = x^(k+m|k-1) + d, ||d|| = e: J^-_N(k+m) - J*_N(k-1) <= L_Zm e - sum_{i=0}^m L(x^(k-1+i|k-1), u*).

    The proof of Lemma 3 ((3.17)-(3.24)) subtracts the stage costs of the optimal
    prediction; L_c, L_V are the exact constants on sets containing both the optimal
    and the feasible trajectories, L_f = ||A||.
    """
    from etmpc import L_Z

    U, X = solution.inputs, solution.states
    N = U.shape[0]
    V = QuadraticTerminalCost(terminal.P)
    rng = np.random.default_rng(100 * m + int(1e3 * e))
    L_f = float(np.linalg.norm(A, 2))
    worst = -np.inf
    for _ in range(20):
        d = rng.normal(size=2)
        d *= e / np.linalg.norm(d)
        fs = feasible_sequence(lin, terminal.h, STAGE, V, U, X[m + 1] + d, m)
        # both trajectories lie in these sets (convex), where the constants hold
        radius = max(np.linalg.norm(X, axis=1).max(), np.linalg.norm(fs.states, axis=1).max())
        level = max(V(X[N]), V(fs.states[N - 1 - m]))
        assert level <= terminal.alpha  # x^(k+N-1|k+m) in X_f^n: (3.6) applies to the h-steps
        lz = L_Z(V.lipschitz_on_level_set(level), L_f, STAGE.lipschitz_x(radius), N, m)
        spent = sum(STAGE(X[i], U[i]) for i in range(m + 1))
        lhs = fs.cost - solution.cost
        rhs = lz * e - spent
        assert lhs <= rhs + 1e-7 * solution.cost
        worst = max(worst, (lhs + spent) / (lz * e))
    assert worst <= 1.0


# ------------------------------------------------------------------ the smallest feasible terminal level
# x+ = x + u, |u| <= ubar, N steps from x0: |x_N| >= |x0| - N ubar (reach_bound(N, 1, ubar)), so the OCP
# with the terminal set {x_N^2 <= c} is feasible iff c >= (|x0| - N ubar)^2.

X0_INT, N_INT, UBAR = 5.0, 3, 1.0
C_STAR = (X0_INT - reach_bound(N_INT, 1.0, UBAR)) ** 2  # = 4


def test_reach_bound_closed_form():
    assert reach_bound(N_INT, 1.0, UBAR) == 3.0
    assert reach_bound(20, 0.1, 2.0) == pytest.approx(4.0)  # Example 2 (Section 3.6.2)
    assert reach_bound(5, 0.1, 0.0) == 0.0
    with pytest.raises(ValueError, match="dt"):
        reach_bound(5, 0.0, 1.0)
    with pytest.raises(ValueError, match="N"):
        reach_bound(0, 0.1, 1.0)


def test_smallest_feasible_level_closed_form_integrator():
    calls = []

    def solve(c):
        calls.append(c)
        return np.sqrt(c) >= X0_INT - N_INT * UBAR

    b = smallest_feasible_level(solve, 0.0, 100.0, rtol=1e-6)
    assert isinstance(b, LevelBracket)
    assert b.infeasible < C_STAR <= b.feasible
    assert b.feasible - b.infeasible <= 1e-6 * b.feasible
    assert [c for c, _ in b.history] == calls
    assert b.history[0] == (100.0, True) and b.history[1] == (0.0, False)
    assert b.rtol == 1e-6


def test_smallest_feasible_level_nmpc_integrator():
    """The same answer from real OCP solves: NonlinearMPC raises SolveError where the terminal set is out of reach."""
    mpc = NonlinearMPC(lambda x, u: x + u, 1, 1, N_INT, QuadraticStageCost(np.eye(1), np.eye(1)),
                       QuadraticTerminalCost(np.eye(1)), u_bounds=(-UBAR, UBAR),
                       terminal_set=QuadraticTerminalCost(np.eye(1)), terminal_level=100.0)

    def solve(c):
        mpc.reset()
        return mpc.solve(np.array([X0_INT]), terminal_level=c)   # a Solution, or SolveError

    b = smallest_feasible_level(solve, 0.0, 10.0, rtol=1e-3)
    assert b.infeasible < C_STAR <= b.feasible
    assert b.feasible - b.infeasible <= 1e-3 * b.feasible
    assert any(not ok for _, ok in b.history[2:]) and any(ok for _, ok in b.history[2:])


def test_smallest_feasible_level_needs_a_bracket():
    with pytest.raises(ValueError, match="infeasible at hi"):
        smallest_feasible_level(lambda c: c >= 20.0, 0.0, 10.0)
    with pytest.raises(ValueError, match="feasible at lo"):
        smallest_feasible_level(lambda c: c >= 1.0, 2.0, 10.0)
    with pytest.raises(ValueError, match="lo < hi"):
        smallest_feasible_level(lambda c: True, 3.0, 3.0)
    with pytest.raises(ValueError, match="rtol"):
        smallest_feasible_level(lambda c: c >= 1.0, 0.0, 3.0, rtol=0.0)
    with pytest.raises(TypeError, match="solve must be callable"):
        smallest_feasible_level(1.0, 0.0, 3.0)


def test_smallest_feasible_level_lets_other_errors_through():
    def solve(c):
        raise RuntimeError("not a solver failure")

    with pytest.raises(RuntimeError, match="not a solver failure"):
        smallest_feasible_level(solve, 0.0, 1.0)
