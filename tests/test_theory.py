"""Tests of etmpc.theory: the constants of Chapter 2, checked by hand and against simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from etmpc import _validation, models, theory
from etmpc import dlqr, dlyap
from etmpc import simulate, state_feedback
from etmpc import LyapunovLineTrigger, PeriodicTrigger, RelativeErrorTrigger

# ----------------------------------------------------------------- shared systems


def lqr_setup(A, B, Q, R):
    sol = dlqr(A, B, Q, R)
    Acl = A + B @ sol.K
    Qt = sol.P - Acl.T @ sol.P @ Acl  # (2.42)
    return sol.K, sol.P, Qt


EX = models.example_2_40()
EX_K, EX_P, EX_QT = lqr_setup(EX.A, EX.B, EX.Q, EX.R)
EX_GAINS = theory.lti_iss_gains(EX.A, EX.B, EX_K, EX_P, EX_QT)

# A slow 2-state loop (sampled double integrator) whose event-trigger instants are non-trivial
SLOW_A = np.array([[1.0, 0.1], [0.0, 1.0]])
SLOW_B = np.array([[0.005], [0.1]])
SLOW_K, SLOW_P, SLOW_QT = lqr_setup(SLOW_A, SLOW_B, np.eye(2), np.eye(1))
SLOW_MU = 0.3

# A slow scalar loop: x+ = 0.99 x - 0.05 x_i
SC_A, SC_B, SC_K, SC_MU = np.array([[0.99]]), np.array([[1.0]]), np.array([[-0.05]]), 0.2

# Assumption 1 scalar example: x+ = 1.1 x - 0.9 x_i
A1 = models.assumption1_example()
A1_K = np.array([[-0.9]])
A1_P = np.eye(1)


def held_run(A, B, K, x_i, k_max):
    """Direct simulation of x(k+1) = A x(k) + B K x_i: returns x(0..k_max), e(0..k_max)."""
    x_i = np.asarray(x_i, float)
    xs = [x_i.copy()]
    x = x_i.copy()
    u = K @ x_i
    for _ in range(k_max):
        x = A @ x + B @ u
        xs.append(x.copy())
    X = np.array(xs)
    return X, x_i[None, :] - X


def unit_vectors(seed, n, count):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(count, n))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# ------------------------------------------------------------- event threshold mu


def test_event_threshold_scalar_by_hand():
    # x+ = a x + b k (x + e), a = 1.1, b = 1, k = -0.9, Lyapunov q = 1:
    # a + bk = 0.2, P = q / (1 - 0.04) = 25/24,
    # M = |(a+bk) P b k| = 0.2 * 25/24 * 0.9 = 3/16, N = |k b P b k| = 0.81 * 25/24 = 27/32, lambda = 1
    a, b, k, q, s = 1.1, 1.0, -0.9, 1.0, 0.5
    P = q / (1 - (a + b * k) ** 2)
    assert P == pytest.approx(25 / 24)
    M, N, lam = 3 / 16, 27 / 32, 1.0
    g = theory.lti_iss_gains([[a]], [[b]], [[k]], [[P]], [[q]])
    assert g.cross_norm == pytest.approx(M)
    assert g.quad_norm == pytest.approx(N)
    assert g.lambda_min_Q == pytest.approx(lam)
    assert g.alpha == pytest.approx(lam / 2)
    assert g.gamma == pytest.approx(2 * M**2 / lam + N)
    X = 4 * M**2 / (s * lam**2) + 2 * N / (s * lam)
    assert X == pytest.approx(3.65625)
    mu_c = theory.event_threshold(g, s, "corrected")
    mu_p = theory.event_threshold(g, s, "printed")
    assert mu_c == pytest.approx(X**-0.5, rel=1e-12)
    assert mu_p == pytest.approx(1 / X, rel=1e-12)
    assert mu_p == pytest.approx(mu_c**2, rel=1e-12)
    assert theory.event_threshold(g, s) == mu_c  # default is corrected


@pytest.mark.parametrize("a,b,k,q,s", [(0.5, 2.0, -0.1, 3.0, 0.9), (1.3, -0.5, 1.8, 0.2, 0.1)])
def test_event_threshold_scalar_general(a, b, k, q, s):
    acl = a + b * k
    assert abs(acl) < 1
    P = q / (1 - acl**2)
    M, N = abs(acl * P * b * k), (b * k) ** 2 * P
    g = theory.lti_iss_gains([[a]], [[b]], [[k]], [[P]], [[q]])
    # mu^2 from gamma ||e||^2 = sigma alpha ||x||^2
    mu2 = s * (q / 2) / (2 * M**2 / q + N)
    assert theory.event_threshold(g, s) == pytest.approx(math.sqrt(mu2), rel=1e-10)
    assert theory.event_threshold(g, s, "printed") == pytest.approx(mu2, rel=1e-10)


def test_event_threshold_rejects_bad_input():
    with pytest.raises(ValueError, match="sigma"):
        theory.event_threshold(EX_GAINS, 1.0)
    with pytest.raises(ValueError, match="form"):
        theory.event_threshold(EX_GAINS, 0.5, "typo")


def test_example_2_40_gains():
    g = EX_GAINS
    assert g.lambda_min_Q == pytest.approx(np.linalg.eigvalsh(EX_QT).min())
    Acl = EX.A + EX.B @ EX_K
    assert g.cross_norm == pytest.approx(np.linalg.norm(Acl.T @ EX_P @ EX.B @ EX_K, 2))
    assert g.quad_norm == pytest.approx(np.linalg.norm(EX_K.T @ EX.B.T @ EX_P @ EX.B @ EX_K, 2))
    mu = theory.event_threshold(g, EX.sigma)
    assert 0 < mu < 1
    assert theory.event_threshold(g, EX.sigma, "printed") == pytest.approx(mu**2)


def test_lti_iss_gains_rejects_wrong_Q():
    # the LQR weight is not the Lyapunov Q of (2.14); neither is 2 Q~
    with pytest.raises(ValueError, match=r"\(2.14\)"):
        theory.lti_iss_gains(EX.A, EX.B, EX_K, EX_P, 2 * EX_QT)
    with pytest.raises(ValueError, match="Q"):
        theory.lti_iss_gains(EX.A, EX.B, EX_K, EX_P, np.diag([1.0, -1.0]))


def test_lti_iss_gains_residual_check_is_scale_invariant():
    c = 1e-7
    g = theory.lti_iss_gains(EX.A, EX.B, EX_K, c * EX_P, c * EX_QT)
    assert theory.event_threshold(g, EX.sigma) == pytest.approx(theory.event_threshold(EX_GAINS, EX.sigma))
    with pytest.raises(ValueError, match=r"\(2.14\)"):
        theory.lti_iss_gains(EX.A, EX.B, EX_K, c * EX_P, 2 * c * EX_QT)


def test_event_threshold_scale_invariant():
    # mu does not depend on the scale of (P, Q)
    c = 1e3
    g = theory.lti_iss_gains(EX.A, EX.B, EX_K, c * EX_P, c * EX_QT)
    assert theory.event_threshold(g, 0.5) == pytest.approx(theory.event_threshold(EX_GAINS, 0.5), rel=1e-9)


@pytest.mark.parametrize("form", ["printed", "corrected"])
def test_both_forms_of_2_16_are_dimensionless(form):
    # the printed form is not ruled out by dimensions (the docstring used to say so): a change of
    # the units of P (c P, c Q~; a state scaling x = t z scales both by t^2) and of the input
    # (B -> t B, K -> K / t) leaves both forms unchanged; only the derivation from (2.8) decides
    mu0 = theory.event_threshold(EX_GAINS, EX.sigma, form)
    t, c = 7.0, 1e-4
    g = theory.lti_iss_gains(EX.A, t * EX.B, EX_K / t, c * EX_P, c * EX_QT)
    assert theory.event_threshold(g, EX.sigma, form) == pytest.approx(mu0, rel=1e-9)
    # and the corrected form is the root of (2.8) solved for ||e|| / ||x||
    if form == "corrected":
        assert mu0 == pytest.approx(math.sqrt(EX.sigma * EX_GAINS.alpha / EX_GAINS.gamma), rel=1e-12)
    else:
        assert mu0 == pytest.approx(EX.sigma * EX_GAINS.alpha / EX_GAINS.gamma, rel=1e-12)


# --------------------------------------------------------------- ISS inequality (2.15)


def _V(P, x):
    return np.einsum("...i,ij,...j->...", x, P, x)


def test_iss_identity_2_15_and_inequality():
    A, B, K, P, Qt, g = EX.A, EX.B, EX_K, EX_P, EX_QT, EX_GAINS
    rng = np.random.default_rng(1)
    X = rng.normal(size=(2000, 2)) * rng.lognormal(0, 1, size=(2000, 1))
    E = rng.normal(size=(2000, 2)) * rng.lognormal(0, 1, size=(2000, 1))
    Acl = A + B @ K
    Xp = X @ Acl.T + E @ (B @ K).T  # (2.12)
    dV = _V(P, Xp) - _V(P, X)
    # (2.15) exactly
    rhs = -_V(Qt, X) + 2 * np.einsum("ki,ij,kj->k", X, Acl.T @ P @ B @ K, E) + _V(K.T @ B.T @ P @ B @ K, E)
    np.testing.assert_allclose(dV, rhs, rtol=1e-8, atol=1e-12 * np.abs(dV).max())
    nx2, ne2 = np.sum(X**2, 1), np.sum(E**2, 1)
    bound = -g.alpha * nx2 + g.gamma * ne2
    slack = 1e-10 * (g.alpha * nx2 + g.gamma * ne2)
    assert np.all(dV <= bound + slack)


@settings(max_examples=200, deadline=None)
@given(
    x=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
    e=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
)
def test_iss_inequality_property(x, e):
    x, e = np.array(x), np.array(e)
    g = EX_GAINS
    Acl = EX.A + EX.B @ EX_K
    xp = Acl @ x + EX.B @ EX_K @ e
    dV = xp @ EX_P @ xp - x @ EX_P @ x
    bound = -g.alpha * (x @ x) + g.gamma * (e @ e)
    assert dV <= bound + 1e-9 * (g.alpha * (x @ x) + g.gamma * (e @ e)) + 1e-300


@pytest.mark.parametrize("sigma", [0.1, 0.5, 0.98])
def test_decrease_under_trigger_condition(sigma):
    g = EX_GAINS
    mu = theory.event_threshold(g, sigma)
    Acl = EX.A + EX.B @ EX_K
    rng = np.random.default_rng(2)
    X = rng.normal(size=(3000, 2))
    dirs = unit_vectors(3, 2, 3000)
    scale = rng.uniform(0, 1, size=(3000, 1))
    scale[:500] = 1.0  # on the boundary ||e|| = mu ||x||
    E = dirs * scale * mu * np.linalg.norm(X, axis=1, keepdims=True)
    Xp = X @ Acl.T + E @ (EX.B @ EX_K).T
    dV = _V(EX_P, Xp) - _V(EX_P, X)
    nx2 = np.sum(X**2, 1)
    assert np.all(dV <= -(1 - sigma) * g.alpha * nx2 * (1 - 1e-9))


# ---------------------------------------------------------- closed forms (2.17)-(2.22)


@pytest.mark.parametrize("system", ["ex", "slow", "a1"])
def test_error_and_state_closed_forms_match_simulation(system):
    A, B, K = {"ex": (EX.A, EX.B, EX_K), "slow": (SLOW_A, SLOW_B, SLOW_K),
               "a1": (A1.A, A1.B, A1_K)}[system]
    n = A.shape[0]
    rng = np.random.default_rng(4)
    for x_i in rng.normal(size=(5, n)):
        X, E = held_run(A, B, K, x_i, 25)
        for k in range(26):
            xk = theory.state_closed_form(A, B, K, x_i, k)
            ek = theory.error_closed_form(A, B, K, x_i, k, "corrected")
            scale = max(1.0, np.abs(X[k]).max())
            np.testing.assert_allclose(xk, X[k], rtol=1e-10, atol=1e-12 * scale)
            np.testing.assert_allclose(ek, E[k], rtol=1e-9, atol=1e-11 * scale)
        # default form is corrected
        np.testing.assert_array_equal(theory.error_closed_form(A, B, K, x_i, 7),
                                      theory.error_closed_form(A, B, K, x_i, 7, "corrected"))


def test_closed_forms_match_simulator():
    x_i = np.array([0.3, -1.2])
    res = simulate(lambda x, u: SLOW_A @ x + SLOW_B @ u, state_feedback(SLOW_K), PeriodicTrigger(1000),
                   x_i, 40)
    assert res.n_evaluations == 1
    for k in range(1, 40):
        np.testing.assert_allclose(res.x[k], theory.state_closed_form(SLOW_A, SLOW_B, SLOW_K, x_i, k),
                                   rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(res.errors[k], theory.error_closed_form(SLOW_A, SLOW_B, SLOW_K, x_i, k),
                                   rtol=1e-9, atol=1e-12)


def test_printed_error_closed_form_is_wrong_for_example_2_40():
    x_i = EX.x0
    X, E = held_run(EX.A, EX.B, EX_K, x_i, 10)
    e0 = theory.error_closed_form(EX.A, EX.B, EX_K, x_i, 0, "printed")
    np.testing.assert_array_equal(e0, 0.0)  # both start at e(k_i) = 0
    for k in range(1, 11):
        printed = theory.error_closed_form(EX.A, EX.B, EX_K, x_i, k, "printed")
        assert np.linalg.norm(printed - E[k]) > 1e-2 * np.linalg.norm(x_i)
    # at k = 1 the printed (2.19) adds an extra -BK x(k_i)
    np.testing.assert_allclose(theory.error_closed_form(EX.A, EX.B, EX_K, x_i, 1, "printed") - E[1],
                               -EX.B @ EX_K @ x_i, atol=1e-12)


def test_self_trigger_matrix_structure():
    C = theory.self_trigger_matrix(EX.A, EX.B, EX_K)
    BK = EX.B @ EX_K
    assert C.shape == (4, 4)
    np.testing.assert_allclose(C[:2, :2], EX.A + BK)
    np.testing.assert_allclose(C[:2, 2:], BK)
    np.testing.assert_allclose(C[2:, :2], np.eye(2) - EX.A - BK)
    np.testing.assert_allclose(C[2:, 2:], np.eye(2) - BK)


@pytest.mark.parametrize("system", ["ex", "slow"])
def test_self_trigger_matrix_reproduces_evolution(system):
    A, B, K = (EX.A, EX.B, EX_K) if system == "ex" else (SLOW_A, SLOW_B, SLOW_K)
    C = theory.self_trigger_matrix(A, B, K)
    rng = np.random.default_rng(5)
    for x_i in rng.normal(size=(4, 2)):
        X, E = held_run(A, B, K, x_i, 20)
        y = np.concatenate([x_i, np.zeros(2)])
        for k in range(21):
            np.testing.assert_allclose(y[:2], X[k], rtol=1e-9, atol=1e-11 * max(1, np.abs(X[k]).max()))
            np.testing.assert_allclose(y[2:], E[k], rtol=1e-8, atol=1e-10 * max(1, np.abs(X[k]).max()))
            y = C @ y


def _first_event(res):
    ti = res.trigger_instants
    return int(ti[1]) if ti.size > 1 else None


def test_k_star_equals_simulated_first_violation_slow():
    plant = lambda x, u: SLOW_A @ x + SLOW_B @ u  # noqa: E731
    rule = RelativeErrorTrigger(SLOW_MU)
    ks = []
    for x_i in unit_vectors(6, 2, 40):
        k = theory.k_star(SLOW_A, SLOW_B, SLOW_K, x_i, SLOW_MU)
        res = simulate(plant, state_feedback(SLOW_K), rule, x_i, 30)
        assert k is not None
        assert _first_event(res) == k
        ks.append(k)
    assert max(ks) > 1 and min(ks) >= 1  # instants are non-trivial for some directions


def test_k_star_equals_simulated_first_violation_example_2_40():
    mu = theory.event_threshold(EX_GAINS, EX.sigma)
    for x_i in unit_vectors(7, 2, 20):
        k = theory.k_star(EX.A, EX.B, EX_K, x_i, mu)
        res = simulate(EX.step, state_feedback(EX_K), RelativeErrorTrigger(mu), x_i, 10)
        assert _first_event(res) == k


def test_k_star_scalar_slow_by_hand():
    # x(1) = 0.94 x_i, e(1) = 0.06 x_i; ratios |e|/|x| grow: 0.064, 0.136, 0.216 > 0.2 -> k* = 3
    ratios = []
    X, E = held_run(SC_A, SC_B, SC_K, np.array([1.0]), 5)
    ratios = np.abs(E[1:, 0]) / np.abs(X[1:, 0])
    expected = int(np.argmax(ratios >= SC_MU)) + 1
    assert expected == 3
    for x_i in ([1.0], [-2.5], [1e-3]):
        assert theory.k_star(SC_A, SC_B, SC_K, x_i, SC_MU) == 3
        assert theory.k_double_star(theory.self_trigger_matrix(SC_A, SC_B, SC_K), x_i, SC_MU) == 3


TIE_A, TIE_B, TIE_K = np.array([[1.0]]), np.array([[1.0]]), np.array([[-0.5]])


def test_tie_example_is_exact():
    # x(1) = 0.5 x_i and e(1) = 0.5 x_i exactly: ||e(1)|| = mu ||x(1)|| with mu = 1
    X, E = held_run(TIE_A, TIE_B, TIE_K, np.array([1.0]), 2)
    assert X[1, 0] == 0.5 and E[1, 0] == 0.5 and X[2, 0] == 0.0


def test_k_star_tie_matches_event_trigger():
    res = simulate(lambda x, u: TIE_A @ x + TIE_B @ u, state_feedback(TIE_K), RelativeErrorTrigger(1.0),
                   [1.0], 5)
    assert _first_event(res) == 2
    assert theory.k_star(TIE_A, TIE_B, TIE_K, [1.0], 1.0) == _first_event(res)


def test_k_star_none_and_validation():
    assert theory.k_star(SLOW_A, SLOW_B, SLOW_K, [1.0, 0.0], 1e6, k_max=5) is None
    with pytest.raises(ValueError, match="mu"):
        theory.k_star(SLOW_A, SLOW_B, SLOW_K, [1.0, 0.0], 0.0)
    C = theory.self_trigger_matrix(SLOW_A, SLOW_B, SLOW_K)
    assert theory.k_double_star(C, [1.0, 0.0], 1e6, k_max=5) is None
    with pytest.raises(ValueError, match="mu"):
        theory.k_double_star(C, [1.0, 0.0], -1.0)
    with pytest.raises(ValueError, match="C must have shape"):
        theory.k_double_star(C, [1.0, 0.0, 0.0], 0.3)


@settings(max_examples=60, deadline=None)
@given(angle=st.floats(0, 2 * np.pi), radius=st.floats(1e-3, 1e3))
def test_k_double_star_equals_k_star(angle, radius):
    x_i = radius * np.array([np.cos(angle), np.sin(angle)])
    C = theory.self_trigger_matrix(SLOW_A, SLOW_B, SLOW_K)
    assert theory.k_double_star(C, x_i, SLOW_MU) == theory.k_star(SLOW_A, SLOW_B, SLOW_K, x_i, SLOW_MU)


def test_k_double_star_equals_k_star_random_and_nontrivial():
    C = theory.self_trigger_matrix(SLOW_A, SLOW_B, SLOW_K)
    ks = []
    for x_i in np.random.default_rng(8).normal(size=(100, 2)):
        k2 = theory.k_double_star(C, x_i, SLOW_MU)
        assert k2 == theory.k_star(SLOW_A, SLOW_B, SLOW_K, x_i, SLOW_MU)
        ks.append(k2)
    assert len(set(ks)) > 1 and max(ks) > 1


# ------------------------------------------------------------------- Assumption 1


def test_assumption1_scalar_constants_exact():
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    assert c.L == pytest.approx(0.9, abs=1e-14)
    assert c.L1 == pytest.approx(1.0, abs=1e-14)
    assert c.a == pytest.approx(0.8, abs=1e-14)
    assert c.gamma == pytest.approx(0.9, abs=1e-14)


def test_assumption1_inequalities_example_2_40():
    c = theory.assumption1_lti(EX.A, EX.B, EX_K, EX_P)
    assert c.L > 0 and c.L1 > 0 and 0 < c.a < 1 and c.gamma > 0
    W = lambda x: np.sqrt(_V(EX_P, x))  # noqa: E731
    rng = np.random.default_rng(9)
    X = rng.normal(size=(3000, 2)) * rng.lognormal(0, 1, size=(3000, 1))
    E = rng.normal(size=(3000, 2)) * rng.lognormal(0, 1, size=(3000, 1))
    Xp = X @ EX.A.T + (X + E) @ (EX.B @ EX_K).T  # f(x, p(x + e))
    nx, ne = np.linalg.norm(X, axis=1), np.linalg.norm(E, axis=1)
    tol = 1 + 1e-10
    # (2.25)
    assert np.all(np.linalg.norm(Xp, axis=1) <= (c.L * nx + c.L * ne) * tol)
    # (2.27)
    assert np.all(W(Xp) - W(X) <= -c.a * W(X) + c.gamma * ne + 1e-10 * (W(X) + c.gamma * ne))
    # (2.26) with alpha_1(r) = sqrt(lambda_min(P)) r and (2.28) alpha_1^{-1}(r) <= L1 r
    assert np.all(W(X) * tol >= nx / c.L1)
    assert np.all(nx <= c.L1 * W(X) * tol)


def test_assumption1_rejects():
    with pytest.raises(ValueError, match="P"):
        theory.assumption1_lti(A1.A, A1.B, A1_K, [[0.0]])
    # Schur but ||A+BK|| > 1: W = ||x|| does not contract
    A = np.array([[0.5, 2.0], [0.0, 0.5]])
    with pytest.raises(ValueError, match="contract"):
        theory.assumption1_lti(A, np.eye(2), np.zeros((2, 2)), np.eye(2))
    # with a Lyapunov P it works
    P = dlyap(A, np.eye(2))
    assert 0 < theory.assumption1_lti(A, np.eye(2), np.zeros((2, 2)), P).a < 1


# ------------------------------------------------------------ bounds (2.29), (2.31)


@pytest.mark.parametrize("L", [0.3, 0.5, 0.9, 1.27, 3.0])
def test_error_bound_recursion(L):
    # corrected b(k+1) = 2L b(k) + (1+L), b(0) = 0
    b = 0.0
    for k in range(12):
        assert theory.error_bound(L, k) == pytest.approx(b, rel=1e-6, abs=1e-12)
        b = 2 * L * b + (1 + L)
    assert theory.error_bound(L, 0, "printed") == 0.0
    assert theory.error_bound(L, 3, "printed") == pytest.approx(
        ((2 * L) ** 3 - 1) / (2 * (2 * L - 1)) if L != 0.5 else 1.5)


def test_error_bound_near_2L_equal_1_is_still_an_upper_bound():
    L, k = 0.500004, 1000
    q = 2 * L
    exact = (1 + L) * math.fsum(q**j for j in range(k))  # b(k) = (1+L) sum_{j<k} (2L)^j
    assert theory.error_bound(L, k) >= exact * (1 - 1e-12)


def test_error_bound_validation():
    with pytest.raises(ValueError, match="L"):
        theory.error_bound(0.0, 1)
    with pytest.raises(ValueError, match="k"):
        theory.error_bound(1.0, -1)
    with pytest.raises(ValueError, match="form"):
        theory.error_bound(1.0, 1, "as printed")


def _systems_for_bounds():
    return {
        "ex": (EX.A, EX.B, EX_K, EX_P),
        "a1": (A1.A, A1.B, A1_K, A1_P),
    }


def _assert_corrected_bound_holds_in_simulation(system, seed, ratio, bound):
    """``ratio(P, x_i, X, E)[k] <= bound(c, k)`` along held runs from 50 random ``x(k_i)``, ``k = 0..10``;
    returns the Assumption 1 constants ``c``."""
    A, B, K, P = _systems_for_bounds()[system]
    c = theory.assumption1_lti(A, B, K, P)
    for x_i in np.random.default_rng(seed).normal(size=(50, A.shape[0])):
        X, E = held_run(A, B, K, x_i, 10)
        r = ratio(P, x_i, X, E)
        for k in range(11):
            assert r[k] <= bound(c, k) * (1 + 1e-10)
    return c


@pytest.mark.parametrize("system", ["ex", "a1"])
def test_corrected_error_bound_holds_in_simulation(system):
    _assert_corrected_bound_holds_in_simulation(
        system, 10, lambda P, x_i, X, E: np.linalg.norm(E, axis=1) / np.linalg.norm(x_i),
        lambda c, k: theory.error_bound(c.L, k))


@pytest.mark.parametrize("system", ["ex", "a1"])
def test_printed_error_bound_violated_at_k1(system):
    # documents an error in (2.29) as printed: ||e(k_i+1)|| <= ||x(k_i)|| / 2 fails
    A, B, K, P = _systems_for_bounds()[system]
    c = theory.assumption1_lti(A, B, K, P)
    assert theory.error_bound(c.L, 1, "printed") == pytest.approx(0.5)
    F = np.eye(A.shape[0]) - A - B @ K  # e(k_i + 1) = (I - A - BK) x(k_i)
    _, s, Vt = np.linalg.svd(F)
    x_i = Vt[0]
    X, E = held_run(A, B, K, x_i, 1)
    ratio = np.linalg.norm(E[1]) / np.linalg.norm(x_i)
    assert ratio == pytest.approx(s[0])
    assert ratio > theory.error_bound(c.L, 1, "printed")
    assert ratio <= theory.error_bound(c.L, 1, "corrected")


def test_printed_error_bound_violated_for_random_states_example_2_40():
    c = theory.assumption1_lti(EX.A, EX.B, EX_K, EX_P)
    b1 = theory.error_bound(c.L, 1, "printed")
    ratios = [np.linalg.norm(held_run(EX.A, EX.B, EX_K, x, 1)[1][1]) / np.linalg.norm(x)
              for x in np.random.default_rng(11).normal(size=(200, 2))]
    assert max(ratios) > b1


def test_lyapunov_bound_recursion_and_printed_k0():
    c = theory.assumption1_lti(EX.A, EX.B, EX_K, EX_P)
    w = 1.0
    for k in range(10):
        assert theory.lyapunov_bound(c, k) == pytest.approx(w, rel=1e-10)
        w = (1 - c.a) * w + c.gamma * c.L1 * theory.error_bound(c.L, k)
    assert theory.lyapunov_bound(c, 0, "corrected") == 1.0
    assert theory.lyapunov_bound(c, 0, "printed") == 0.0  # printed (2.31) claims W(x(k_i)) <= 0


def test_lyapunov_bound_scalar_by_hand():
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    # w(1) = 0.2, w(2) = 0.04 + 0.9 * b(1) = 0.04 + 0.9 * 1.9
    assert theory.lyapunov_bound(c, 1) == pytest.approx(0.2)
    assert theory.lyapunov_bound(c, 2) == pytest.approx(0.04 + 0.9 * 1.9)


@pytest.mark.parametrize("system", ["ex", "a1"])
def test_corrected_lyapunov_bound_holds_in_simulation(system):
    c = _assert_corrected_bound_holds_in_simulation(
        system, 12, lambda P, x_i, X, E: np.sqrt(_V(P, X)) / np.sqrt(x_i @ P @ x_i), theory.lyapunov_bound)
    # the printed bound fails at k = 0 (W(x_i)/W(x_i) = 1 > 0)
    assert theory.lyapunov_bound(c, 0, "printed") < 1.0


# ------------------------------------------------------------------------- k***


@settings(max_examples=40, deadline=None)
@given(xi=st.floats(0.01, 0.79))
def test_k_triple_star_scalar_nontrivial(xi):
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    assert xi < c.a
    k3 = theory.k_triple_star(c, xi)
    assert k3 is not None and k3 > 1
    assert k3 == 2  # w(1) = 0.2 < 1 - xi, w(2) = 1.75 >= 1 - 2 xi


def test_k_triple_star_trivial_when_xi_large():
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    assert theory.k_triple_star(c, 0.85) == 1
    with pytest.raises(ValueError, match="xi"):
        theory.k_triple_star(c, 0.0)


def test_k_triple_star_as_printed():
    # (2.33) as printed: min{k >= 1 : 1 - xi k >= w_printed(k)}, the first k with the printed bound
    # below the line. On the scalar loop the printed bound (2.31) is 0, 2.25, 7.56, ... so no k >= 1
    # satisfies it; the corrected k*** = 2 is the observed minimum inter-event time.
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    xi = 0.4
    w = [theory.lyapunov_bound(c, k, "printed") for k in range(1, 6)]
    assert all(1 - xi * k < wk for k, wk in zip(range(1, 6), w))
    assert theory.k_triple_star(c, xi, form="printed") is None
    assert theory.k_triple_star(c, xi, form="corrected") == 2
    # where the printed bound starts below the line, the printed form is 1: trivial
    slow = theory.assumption1_lti([[0.5]], [[1.0]], [[-0.01]], [[1.0]])
    assert theory.lyapunov_bound(slow, 1, "printed") < 1 - xi
    assert theory.k_triple_star(slow, xi, form="printed") == 1
    with pytest.raises(ValueError, match="form"):
        theory.k_triple_star(c, xi, form="as printed")


@pytest.mark.parametrize("xi", [0.05, 0.3, 0.6, 0.79])
@pytest.mark.parametrize("x0", [1.0, -3.0])
def test_lyapunov_line_trigger_never_fires_before_k_triple_star(xi, x0):
    c = theory.assumption1_lti(A1.A, A1.B, A1_K, A1_P)
    k3 = theory.k_triple_star(c, xi)
    rule = LyapunovLineTrigger(lambda x: float(np.sqrt(x @ A1_P @ x)), xi)
    res = simulate(A1.step, state_feedback(A1_K), rule, [x0], 60)
    assert res.n_evaluations >= 3
    assert np.all(res.inter_event_times >= k3)


# ------------------------------------------------------------------ Theorem 2 Theta


def test_theta_by_hand():
    C_q, L, C_A, C_B, eps, s = 2.0, 1.5, 0.8, 0.3, 0.5, 0.4
    margin = C_q - eps * L * C_A  # 1.4
    g = (1 + 1 / eps) * L * C_A * C_B
    assert theory.theta_printed(C_q, L, C_A, C_B, eps, s) == pytest.approx(g / (s * margin))
    assert theory.theta_rederived(C_q, L, C_A, C_B, eps, s) == pytest.approx(s * margin / g)
    assert theory.theta_rederived(C_q, L, C_A, C_B, eps, s, "thesis") * \
        theory.theta_printed(C_q, L, C_A, C_B, eps, s) == pytest.approx(1.0)
    g_t = L * C_B * (C_A / (4 * eps) + 0.5)
    assert theory.theta_rederived(C_q, L, C_A, C_B, eps, s, "tight") == pytest.approx(s * margin / g_t)


@pytest.mark.parametrize("func", [theory.theta_printed, theory.theta_rederived])
def test_theta_rejects(func):
    for sigma in (0.0, 1.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="sigma"):
            func(2.0, 1.0, 1.0, 1.0, 0.5, sigma)
    # margin C_q - eps L C_A <= 0
    for eps in (2.0, 3.0):
        with pytest.raises(ValueError, match="margin"):
            func(2.0, 1.0, 1.0, 1.0, eps, 0.5)
    for eps in (0.0, -0.1):
        with pytest.raises(ValueError, match="eps"):
            func(2.0, 1.0, 1.0, 1.0, eps, 0.5)


def test_theta_rederived_bad_gain():
    with pytest.raises(ValueError, match="gain"):
        theory.theta_rederived(2.0, 1.0, 1.0, 1.0, 0.5, 0.5, "loose")


def test_theta_rederived_trigger_guarantees_decrease():
    # with ||e||^2 <= Theta ||x||^2 the right-hand side of (2.38) is <= -(1-sigma)(C_q - eps L C_A)||x||^2
    C_q, L, C_A, C_B, eps, s = 2.0, 1.5, 0.8, 0.3, 0.5, 0.4
    Th = theory.theta_rederived(C_q, L, C_A, C_B, eps, s)
    nx2 = 1.7
    ne2 = Th * nx2
    rhs = (-C_q + eps * L * C_A) * nx2 + (1 + 1 / eps) * L * C_A * C_B * ne2
    assert rhs == pytest.approx(-(1 - s) * (C_q - eps * L * C_A) * nx2)


@pytest.mark.parametrize("C_q,L,C_A,C_B,s", [(2.0, 1.5, 0.8, 0.3, 0.4), (0.5, 3.0, 1.2, 2.0, 0.9)])
def test_maximize_theta_closed_form(C_q, L, C_A, C_B, s):
    # Theta(eps) ~ eps (C_q - eps L C_A) / (eps + 1): maximal at eps* = sqrt(1 + C_q/(L C_A)) - 1
    eps_star = math.sqrt(1 + C_q / (L * C_A)) - 1
    eps, Th = theory.maximize_theta(C_q, L, C_A, C_B, s)
    assert 0 < eps < C_q / (L * C_A)
    assert eps == pytest.approx(eps_star, rel=1e-5)
    assert Th == pytest.approx(theory.theta_rederived(C_q, L, C_A, C_B, eps_star, s), rel=1e-9)
    grid = np.linspace(1e-4, 1 - 1e-4, 200) * C_q / (L * C_A)
    assert Th >= max(theory.theta_rederived(C_q, L, C_A, C_B, e, s) for e in grid) * (1 - 1e-9)
    eps_t, Th_t = theory.maximize_theta(C_q, L, C_A, C_B, s, gain="tight")
    assert Th_t >= max(theory.theta_rederived(C_q, L, C_A, C_B, e, s, "tight") for e in grid) * (1 - 1e-9)
    with pytest.raises(ValueError, match="sigma"):
        theory.maximize_theta(C_q, L, C_A, C_B, 1.0)


@pytest.mark.parametrize("system", ["slow", "ex"])
def test_first_step_error_ratio_range(system):
    A, B, K = (SLOW_A, SLOW_B, SLOW_K) if system == "slow" else (EX.A, EX.B, EX_K)
    lo, hi = theory.first_step_error_ratio_range(A, B, K)
    Acl = A + B @ K
    F = np.eye(2) - Acl
    ratios = []
    for x_i in unit_vectors(13, 2, 4000):
        ratios.append(np.linalg.norm(F @ x_i) / np.linalg.norm(Acl @ x_i))
        X, E = held_run(A, B, K, x_i, 1)
        assert np.linalg.norm(E[1]) / np.linalg.norm(X[1]) == pytest.approx(ratios[-1], rel=1e-9)
    ratios = np.array(ratios)
    assert lo <= ratios.min() * (1 + 1e-9)
    assert ratios.min() == pytest.approx(lo, rel=1e-3)
    if system == "ex":
        assert hi == float("inf")  # A + BK of the LQR loop is singular (a deadbeat mode)
    else:
        assert np.isfinite(hi)
        assert ratios.max() <= hi * (1 + 1e-9)
        assert ratios.max() == pytest.approx(hi, rel=1e-3)
        # Proposition 1: k* > 1 for some x_i iff mu > lo; for all iff mu > hi
        mid = (lo + hi) / 2
        ks = [theory.k_star(A, B, K, x, mid) for x in unit_vectors(14, 2, 200)]
        assert min(ks) == 1 and max(ks) > 1
        assert all(theory.k_star(A, B, K, x, hi * 1.01) > 1 for x in unit_vectors(15, 2, 50))
        assert all(theory.k_star(A, B, K, x, lo * 0.99) == 1 for x in unit_vectors(16, 2, 50))


@pytest.mark.parametrize("system", ["slow", "ex", "sc"])
def test_self_trigger_first_step_range_equals_event_range(system):
    # (2.23) <=> (2.16) at the first step: the range from C of (2.22) is the range from (A, B, K)
    A, B, K = {"slow": (SLOW_A, SLOW_B, SLOW_K), "ex": (EX.A, EX.B, EX_K), "sc": (SC_A, SC_B, SC_K)}[system]
    lo, hi = theory.first_step_error_ratio_range(A, B, K)
    lo_c, hi_c = theory.self_trigger_first_step_range(theory.self_trigger_matrix(A, B, K))
    assert lo_c == pytest.approx(lo, rel=1e-9)
    assert hi_c == hi or hi_c == pytest.approx(hi, rel=1e-9)
    if system == "sc":   # scalar: one ratio, |1 - a - bk| / |a + bk|
        acl = float(SC_A[0, 0] + SC_B[0, 0] * SC_K[0, 0])
        assert lo == pytest.approx(abs(1 - acl) / abs(acl)) and hi == pytest.approx(lo)


def test_self_trigger_first_step_range_hypothesis_of_prop2():
    # k** > 1 for all x_i iff mu >= the maximum of the range (slow loop: finite)
    C = theory.self_trigger_matrix(SLOW_A, SLOW_B, SLOW_K)
    _, hi = theory.self_trigger_first_step_range(C)
    assert all(theory.k_double_star(C, x, hi * 1.001) > 1 for x in unit_vectors(17, 2, 50))
    assert min(theory.k_double_star(C, x, hi * 0.9) for x in unit_vectors(18, 2, 400)) == 1
    with pytest.raises(ValueError, match="2n"):
        theory.self_trigger_first_step_range(np.eye(3))


@pytest.mark.parametrize("sigma", [0, 1, -0.1, 1.5, float("nan"), float("inf")])
def test_check_sigma_rejects(sigma):
    with pytest.raises(ValueError, match="sigma"):
        _validation.check_sigma(sigma)


def test_check_sigma_accepts():
    assert _validation.check_sigma(0.5) == 0.5
    assert isinstance(_validation.check_sigma(np.float32(0.25)), float)


def test_first_step_ratio_range_matches_one_simulated_step():
    """The control of Propositions 1-2 (issue 22, part 6): the closed-form range of ||e(k_i+1)||/||x(k_i+1)||
    against one simulated step from 20001 directions, on (2.40) (A + BK singular: hi = inf) and with K/2."""
    from etmpc import linalg, models, theory
    from etmpc.analysis import sampled_first_step_ratio

    ex = models.example_2_40()
    K = linalg.dlqr(ex.A, ex.B, ex.Q, ex.R).K
    for KK, finite in ((K, False), (K / 2, True)):
        lo, hi = theory.first_step_error_ratio_range(ex.A, ex.B, KK)
        s_lo, s_hi = sampled_first_step_ratio(ex.A, ex.B, KK)
        assert s_lo == pytest.approx(lo, rel=1e-6)
        assert s_hi <= hi * (1 + 1e-9)
        assert np.isfinite(hi) == finite
        if finite:
            assert s_hi == pytest.approx(hi, rel=1e-5)
    with pytest.raises(ValueError, match="n = 2"):
        sampled_first_step_ratio(np.eye(3), np.ones((3, 1)), np.ones((1, 3)))
