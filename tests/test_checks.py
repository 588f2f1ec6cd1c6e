"""Unit tests of the checks along runs (etmpc.analysis.checks, Chapter 3) and of the
Chapter 2 sample checks (etmpc.analysis.lti_checks), on tiny systems whose bounds are
known in closed form; the notebooks exercise them only through nbval.

The Chapter 3 loop is the scalar ``x+ = a x + w`` under an open-loop plan of
``N`` zero inputs whose reference is the nominal prediction ``a^j x(k_i)``. With
the constant disturbance ``w = gamma`` the error after ``j`` steps is
``gamma (a^j - 1)/(a - 1)``: Lemma 1 with ``L_f = a`` holds with equality.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from etmpc import BoundCheck, PeriodicTrigger, Plan, check_feasibility_bound, check_lemma1, check_lemma3
from etmpc import check_lemma1_open_loop
from etmpc import boundary_decrease_ratio, check_lti_iss_gains, dlqr, models, simulate, theory
from etmpc import worst_error_bound_ratio

A_SC, N, GAMMA, X0, T = 1.5, 4, 0.1, 1.0, 12


def open_loop_controller(a: float, cost=None):
    """``N`` zero inputs; reference ``a^j x``, ``j = 0..N``; cost ``cost(x)`` if given."""
    def controller(x, k):
        ref = np.array([[a**j * x[0]] for j in range(N + 1)])
        return Plan(inputs=np.zeros((N, 1)), reference=ref, hold=False,
                    cost=None if cost is None else float(cost(x)))

    return controller


def run(a=A_SC, gamma=GAMMA, cost=None, steps=T):
    w = None if gamma == 0 else (lambda rng, k, x: np.array([gamma]))
    return simulate(lambda x, u: a * x + u, open_loop_controller(a, cost), PeriodicTrigger(N), np.array([X0]),
                    steps, disturbance=w, seed=None if w is None else 0)


@pytest.fixture(scope="module")
def disturbed():
    return run()


def test_the_run_is_what_the_module_docstring_says(disturbed):
    np.testing.assert_array_equal(disturbed.trigger_instants, [0, 4, 8])
    j = disturbed.steps_since_update
    expected = GAMMA * (A_SC ** j - 1) / (A_SC - 1)
    np.testing.assert_allclose(disturbed.error_norms[1:], expected[1:], rtol=1e-12)


# ------------------------------------------------------------------ Lemma 1


def test_lemma1_holds_with_equality_for_the_worst_disturbance(disturbed):
    c = check_lemma1(disturbed, A_SC, GAMMA)
    np.testing.assert_array_equal(c.k, np.arange(1, T))
    np.testing.assert_allclose(c.bound, [theory.prediction_error_bound(A_SC, j, GAMMA)
                                         for j in disturbed.steps_since_update[1:]])
    assert c.holds
    assert np.max(np.abs(c.margin)) <= 1e-12
    assert c.worst_ratio == pytest.approx(1.0, rel=1e-12)


def test_lemma1_violated_when_L_f_is_too_small(disturbed):
    c = check_lemma1(disturbed, 1.0, GAMMA)  # the bound j gamma, below the true (a^j - 1)/(a - 1) gamma
    assert not c.holds
    assert c.margin.min() < 0
    j = disturbed.steps_since_update[1:]
    np.testing.assert_allclose(c.margin, j * GAMMA - GAMMA * (A_SC ** j - 1) / (A_SC - 1), atol=1e-12)
    assert c.worst_ratio == pytest.approx((A_SC**4 - 1) / (A_SC - 1) / 4)  # at j = N = 4


def test_lemma1_nominal_run_has_zero_error():
    c = check_lemma1(run(gamma=0.0), A_SC, 0.0)
    assert c.holds and np.all(c.value == 0) and np.all(c.bound == 0)
    assert math.isnan(c.worst_ratio)  # 0 / 0 everywhere


def test_lemma1_records_which_j_occurred(disturbed):
    """Updates at 0, 4, 8 (N = 4), 12 steps: j = 1, 2, 3 three times each, j = 4 twice."""
    c = check_lemma1(disturbed, A_SC, GAMMA)
    np.testing.assert_array_equal(c.j_values, disturbed.steps_since_update[1:])
    assert c.j_counts == {1: 3, 2: 3, 3: 3, 4: 2}
    # min_j = 2: only the steps where L_f enters (at j = 1 the bound is gamma whatever L_f)
    c2 = check_lemma1(disturbed, A_SC, GAMMA, min_j=2)
    assert c2.j_counts == {2: 3, 3: 3, 4: 2} and np.all(c2.j_values >= 2)
    np.testing.assert_array_equal(c2.k, [2, 3, 4, 6, 7, 8, 10, 11])
    assert c2.holds
    assert not check_lemma1(disturbed, 1.0, GAMMA, min_j=2).holds


def test_lemma1_every_step_update_has_only_j_1():
    """A run that re-solves at every step checks only j = 1, where the bound is gamma: it cannot test L_f."""
    w = lambda rng, k, x: np.array([GAMMA])  # noqa: E731
    r = simulate(lambda x, u: A_SC * x + u, open_loop_controller(A_SC), PeriodicTrigger(1), np.array([X0]),
                 6, disturbance=w, seed=0)
    c = check_lemma1(r, 1e-6, GAMMA)  # any L_f passes
    assert c.j_counts == {1: 5} and c.holds
    assert check_lemma1(r, A_SC, GAMMA, min_j=2).k.size == 0


def test_lemma1_open_loop_equality_and_violation():
    """x+ = a x + u + gamma: e_j = gamma (a^j - 1)/(a - 1), Lemma 1 with equality for j = 1..J; L_f < a fails."""
    J = 6
    f = lambda x, u: A_SC * x + u  # noqa: E731
    U = np.zeros((J, 1))
    W = np.full((J, 1), GAMMA)
    c = check_lemma1_open_loop(f, [X0], U, A_SC, GAMMA, W)
    np.testing.assert_array_equal(c.k, np.arange(1, J + 1))
    assert c.j_counts == {j: 1 for j in range(1, J + 1)}
    j = np.arange(1, J + 1)
    np.testing.assert_allclose(c.value, GAMMA * (A_SC**j - 1) / (A_SC - 1), rtol=1e-12)
    assert c.holds and c.worst_ratio == pytest.approx(1.0, rel=1e-12)
    bad = check_lemma1_open_loop(f, [X0], U, 1.2, GAMMA, W)
    assert not bad.holds
    np.testing.assert_array_less(bad.margin[1:], 0.0)   # violated at every j >= 2 ...
    assert bad.margin[0] == pytest.approx(0.0, abs=1e-15)  # ... but not at j = 1, where the bound is gamma


def test_lemma1_open_loop_nonlinear_and_random_disturbance():
    """x+ = x + 0.5 sin(x) + u: Lipschitz constant 1.5 (at x = 0); a sampled L_f on |x| >= 1 is too small."""
    f = lambda x, u: x + 0.5 * np.sin(x) + u  # noqa: E731
    J = 8
    U = np.zeros((J, 1))
    disturbance = lambda rng, k, x: rng.uniform(-GAMMA, GAMMA, size=1)  # noqa: E731
    ok = check_lemma1_open_loop(f, [0.0], U, 1.5, GAMMA, disturbance, seed=3)
    assert ok.holds and ok.j_counts == {j: 1 for j in range(1, J + 1)}
    # 1 + 0.5 cos(1) = 1.27: the slope away from the origin, below the slope 1.5 near it
    low = check_lemma1_open_loop(f, [0.0], U, 1 + 0.5 * np.cos(1.0), GAMMA, np.full((J, 1), GAMMA))
    assert not low.holds and low.worst_ratio > 1
    again = check_lemma1_open_loop(f, [0.0], U, 1.5, GAMMA, disturbance, seed=3)
    np.testing.assert_array_equal(ok.value, again.value)


def test_lemma1_open_loop_arguments():
    f = lambda x, u: x + u  # noqa: E731
    U = np.zeros((3, 1))
    with pytest.raises(ValueError, match="Lemma 1 does not apply"):
        check_lemma1_open_loop(f, [0.0], U, 1.0, GAMMA, np.full((3, 1), 2 * GAMMA))
    with pytest.raises(ValueError, match="seed"):
        check_lemma1_open_loop(f, [0.0], U, 1.0, GAMMA, lambda rng, k, x: np.zeros(1))
    with pytest.raises(ValueError, match="disturbance must have shape"):
        check_lemma1_open_loop(f, [0.0], U, 1.0, GAMMA, np.zeros((2, 1)))
    with pytest.raises(ValueError, match="L_f must be positive"):
        check_lemma1_open_loop(f, [0.0], U, 0.0, GAMMA, np.zeros((3, 1)))
    with pytest.raises(TypeError, match="f must be callable"):
        check_lemma1_open_loop(None, [0.0], U, 1.0, GAMMA, np.zeros((3, 1)))


def test_other_checks_record_j(disturbed, nominal):
    exact = [theory.prediction_error_bound(A_SC, j, GAMMA) for j in range(1, N + 1)]
    assert check_feasibility_bound(disturbed, exact).j_counts == {1: 3, 2: 3, 3: 3, 4: 2}
    assert check_lemma3(nominal, J, [7.0] * N, LBAR).j_counts == {1: 3, 2: 3, 3: 3, 4: 2}


def test_lemma1_arguments():
    r = run(steps=3)
    with pytest.raises(ValueError, match="L_f must be positive"):
        check_lemma1(r, 0.0, GAMMA)
    with pytest.raises(ValueError, match="gamma must be >= 0"):
        check_lemma1(r, A_SC, -GAMMA)


# ------------------------------------------------------------------ (3.11)


def test_feasibility_bound_holds_and_fails(disturbed):
    exact = [theory.prediction_error_bound(A_SC, j, GAMMA) for j in range(1, N + 1)]
    ok = check_feasibility_bound(disturbed, [1.01 * b for b in exact])
    assert ok.holds and ok.margin.min() > 0 and ok.k.size == T - 1
    bad = check_feasibility_bound(disturbed, [0.5 * b for b in exact])
    assert not bad.holds
    np.testing.assert_allclose(bad.margin, -bad.bound, rtol=1e-12)  # bound = value / 2
    assert bad.worst_ratio == pytest.approx(2.0)


def test_feasibility_bound_checks_only_steps_with_a_bound(disturbed):
    # two bounds (m = 0, 1): only the steps with j <= 2 are checked
    c = check_feasibility_bound(disturbed, [1.0, 1.0])
    np.testing.assert_array_equal(c.k, [1, 2, 5, 6, 9, 10])
    with pytest.raises(ValueError, match="bounds must not be empty"):
        check_feasibility_bound(disturbed, [])
    with pytest.raises(ValueError, match="bounds must be real"):
        check_feasibility_bound(disturbed, [1j])


# ------------------------------------------------------------------ Lemma 3
# Nominal stable loop (a = 0.5, e = 0) with J(x) = c x^2 and Lbar(r) = (1 - a^2) c r^2:
# J(a^j x) - J(x) = -c x^2 (1 - a^{2j}) = -sum_{l<j} Lbar(a^l |x|), so (3.15) holds with equality.

A_ST, C = 0.5, 3.0
J = lambda x: C * float(x @ x)  # noqa: E731
LBAR = lambda r: (1 - A_ST**2) * C * r**2  # noqa: E731


@pytest.fixture(scope="module")
def nominal():
    return run(a=A_ST, gamma=0.0, cost=J)


@pytest.mark.parametrize("states", ["predicted", "measured"])
def test_lemma3_telescoping_equality(nominal, states):
    c = check_lemma3(nominal, J, [7.0] * N, LBAR, states=states)  # e = 0: L_Z does not enter
    np.testing.assert_array_equal(c.k, np.arange(1, T))
    assert c.holds
    np.testing.assert_allclose(c.margin, 0.0, atol=1e-13)
    j = nominal.steps_since_update[1:]
    k_i = np.arange(1, T) - j
    np.testing.assert_allclose(c.value, -C * (X0 * A_ST**k_i) ** 2 * (1 - A_ST ** (2 * j)), rtol=1e-12)


def test_lemma3_violated_with_a_too_large_lower_bound(nominal):
    c = check_lemma3(nominal, J, [7.0] * N, lambda r: 2 * LBAR(r))
    assert not c.holds
    np.testing.assert_allclose(c.margin, c.value, rtol=1e-12)  # bound = 2 value, both negative
    assert c.margin.max() < 0


def test_lemma3_error_term_and_truncation():
    # a disturbed run: the bound gains L_Z[m] e; with L_Z of length 2 only steps with j <= 2 count
    r = run(a=A_ST, gamma=0.05, cost=J)
    c = check_lemma3(r, J, [100.0, 100.0], LBAR)
    np.testing.assert_array_equal(c.k, [1, 2, 5, 6, 9, 10])
    assert c.holds  # a large gain covers the disturbance's cost increase
    assert not check_lemma3(r, J, [0.0, 0.0], LBAR).holds  # without it, the bound fails


def test_lemma3_arguments(nominal):
    with pytest.raises(ValueError, match="states must be one of"):
        check_lemma3(nominal, J, [1.0] * N, LBAR, states="both")
    with pytest.raises(TypeError, match="optimal_cost must be callable"):
        check_lemma3(nominal, 1.0, [1.0] * N, LBAR)
    with pytest.raises(ValueError, match="L_Z must be finite"):
        check_lemma3(nominal, J, [np.inf] * N, LBAR)


# ------------------------------------------------------------------ BoundCheck


def test_bound_check_by_hand():
    c = BoundCheck(k=np.array([1, 2, 3]), value=np.array([1.0, 2.0, 3.0]), bound=np.array([2.0, 2.0, 2.5]))
    np.testing.assert_allclose(c.margin, [1.0, 0.0, -0.5])
    assert not c.holds
    assert c.worst_ratio == pytest.approx(1.2)
    # within rtol * max(1, |value|, |bound|) counts as holding
    assert BoundCheck(k=[1], value=[1.0 + 1e-7], bound=[1.0]).holds
    assert not BoundCheck(k=[1], value=[1.0 + 1e-7], bound=[1.0], rtol=1e-9).holds
    assert BoundCheck(k=[1], value=[1.0], bound=[0.0]).worst_ratio == math.inf
    empty = BoundCheck(k=np.array([], dtype=int), value=[], bound=[])
    assert empty.holds and math.isnan(empty.worst_ratio)


def test_bound_check_j_values():
    c = BoundCheck(k=[3, 4, 5], value=[0.0] * 3, bound=[1.0] * 3, j_values=[1, 2, 1])
    assert c.j_counts == {1: 2, 2: 1} and c.j_values.dtype.kind == "i"
    assert BoundCheck(k=[1], value=[0.0], bound=[1.0]).j_counts == {}
    with pytest.raises(ValueError, match="j_values must have the length of k"):
        BoundCheck(k=[1, 2], value=[0.0] * 2, bound=[1.0] * 2, j_values=[1])
    with pytest.raises(ValueError, match="j_values must be a 1-D array of integer steps"):
        BoundCheck(k=[1], value=[0.0], bound=[1.0], j_values=[1.5])


def test_bound_check_validation():
    with pytest.raises(ValueError, match="one length"):
        BoundCheck(k=[1, 2], value=[1.0], bound=[1.0, 2.0])
    with pytest.raises(ValueError, match="k must be a 1-D array of integer steps"):
        BoundCheck(k=[1.5], value=[1.0], bound=[1.0])
    with pytest.raises(ValueError, match="value must be real"):
        BoundCheck(k=[1], value=[1j], bound=[1.0])
    with pytest.raises(ValueError, match="rtol must be positive"):
        BoundCheck(k=[1], value=[1.0], bound=[1.0], rtol=0.0)


# ------------------------------------------------------------------ Chapter 2 (lti_checks)

EX = models.example_2_40()
LQR = dlqr(EX.A, EX.B, EX.Q, EX.R)
ACL = EX.A + EX.B @ LQR.K
QT = LQR.P - ACL.T @ LQR.P @ ACL  # (2.42)
GAINS = theory.lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, QT)


def test_iss_gain_check_identity_and_a_violated_gain():
    c = check_lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, QT, GAINS, n_samples=300)
    assert c.identity_error < 1e-12 and c.inequality_holds and c.n_samples == 300
    # gamma too small: the ISS inequality (2.15) fails on some sampled (x, e)
    small = theory.ISSGains(GAINS.alpha, 0.1 * GAINS.gamma, GAINS.lambda_min_Q, GAINS.cross_norm, GAINS.quad_norm)
    assert not check_lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, QT, small, n_samples=300).inequality_holds
    # a Q that is not the Lyapunov Q of (2.14): the identity (2.15) breaks
    assert check_lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, 2 * QT, GAINS, n_samples=50).identity_error > 1e-3


def test_boundary_decrease_ratio_at_and_beyond_the_threshold():
    mu = theory.event_threshold(GAINS, 0.98)
    assert boundary_decrease_ratio(EX.A, EX.B, LQR.K, LQR.P, GAINS, mu, 0.98, n_states=30) >= 1 - 1e-9
    assert boundary_decrease_ratio(EX.A, EX.B, LQR.K, LQR.P, GAINS, 40 * mu, 0.98, n_states=30) < 1
    with pytest.raises(ValueError, match="n = 2"):
        boundary_decrease_ratio(np.eye(3), np.eye(3), -0.5 * np.eye(3), np.eye(3), GAINS, mu, 0.5)
    with pytest.raises(ValueError, match="sigma"):
        boundary_decrease_ratio(EX.A, EX.B, LQR.K, LQR.P, GAINS, mu, 1.5)


def test_worst_error_bound_ratio_scalar_by_hand():
    # x+ = a x + b k x_i: e(k) = x_i - x(k) = (1 - a^k - b k (a^k - 1)/(a - 1)) x_i, whatever x_i
    a, b, k_gain = 0.9, 1.0, -0.5
    exact = lambda k: abs(1 - a**k - b * k_gain * (a**k - 1) / (a - 1))  # noqa: E731
    ratio = worst_error_bound_ratio([[a]], [[b]], [[k_gain]], exact, k_max=6, n_states=5)
    assert ratio == pytest.approx(1.0, rel=1e-12)
    assert worst_error_bound_ratio([[a]], [[b]], [[k_gain]], lambda k: 0.5 * exact(k), k_max=6) == pytest.approx(2.0)
    with pytest.raises(TypeError, match="bound must be callable"):
        worst_error_bound_ratio([[a]], [[b]], [[k_gain]], 1.0)


def test_error_bound_2_29_printed_fails_corrected_holds():
    c = theory.assumption1_lti(EX.A, EX.B, LQR.K, LQR.P)
    assert worst_error_bound_ratio(EX.A, EX.B, LQR.K, lambda k: theory.error_bound(c.L, k, "printed")) > 1
    assert worst_error_bound_ratio(EX.A, EX.B, LQR.K, lambda k: theory.error_bound(c.L, k)) <= 1


def test_lti_checks_validate_matrices():
    with pytest.raises(ValueError, match="P must have shape"):
        check_lti_iss_gains(EX.A, EX.B, LQR.K, np.eye(3), QT, GAINS)
    with pytest.raises(ValueError, match="K must be real"):
        check_lti_iss_gains(EX.A, EX.B, LQR.K + 0j, LQR.P, QT, GAINS)
    with pytest.raises(ValueError, match="n_samples"):
        check_lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, QT, GAINS, n_samples=0)
