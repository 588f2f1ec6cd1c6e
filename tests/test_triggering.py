"""Tests of etmpc.triggering: the rule objects and their behaviour inside simulate()."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from etmpc import models, theory
from etmpc import dlqr
from etmpc import simulate, state_feedback
from etmpc import (
    LyapunovLineTrigger,
    PeriodicTrigger,
    RelativeErrorTrigger,
    SelfTrigger,
    lti_self_trigger,
    self_trigger_margin,
)

EX = models.example_2_40()
EX_SOL = dlqr(EX.A, EX.B, EX.Q, EX.R)
EX_K = EX_SOL.K
_Acl = EX.A + EX.B @ EX_K
EX_MU = theory.event_threshold(
    theory.lti_iss_gains(EX.A, EX.B, EX_K, EX_SOL.P, EX_SOL.P - _Acl.T @ EX_SOL.P @ _Acl), EX.sigma)

SLOW_A = np.array([[1.0, 0.1], [0.0, 1.0]])
SLOW_B = np.array([[0.005], [0.1]])
SLOW_K = dlqr(SLOW_A, SLOW_B, np.eye(2), np.eye(1)).K
SLOW_MU = 0.3


def slow_plant(x, u):
    return SLOW_A @ x + SLOW_B @ u


def gaussian(scale):
    def w(rng, k, x):
        return scale * rng.normal(size=x.shape)
    return w


# ------------------------------------------------------------------- PeriodicTrigger


@pytest.mark.parametrize("bad", [0, -1, 1.5, 2.0, "3", None])
def test_periodic_validation(bad):
    # wrong kind (str, None) -> TypeError, wrong value -> ValueError (etmpc._validation)
    with pytest.raises((TypeError, ValueError), match="period"):
        PeriodicTrigger(bad)


@pytest.mark.parametrize("p", [1, 2, 3, 7, np.int64(4)])
def test_periodic_instants(p):
    res = simulate(slow_plant, state_feedback(SLOW_K), PeriodicTrigger(p), [1.0, -0.5], 30)
    np.testing.assert_array_equal(res.trigger_instants, np.arange(0, 30, int(p)))
    assert res.n_evaluations == len(range(0, 30, int(p)))
    assert res.rule == "time-triggered"
    assert np.all(np.isnan(res.thresholds))


def test_periodic_check_direct():
    r = PeriodicTrigger(3)
    assert r.update(np.zeros(2), None) is None
    assert [r.check(None, j, None, None, float(j))[0] for j in range(1, 6)] == [False, False, True, True, True]
    assert np.isnan(r.check(None, 1, None, None, 1.0)[1])


def test_periodic_1_is_classic_feedback():
    # period 1 = u(k) = K x(k) at every step
    res = simulate(slow_plant, state_feedback(SLOW_K), PeriodicTrigger(1), [1.0, -0.5], 20)
    assert res.triggered.all()
    np.testing.assert_allclose(res.u, res.x[:-1] @ SLOW_K.T)


# ---------------------------------------------------------------- RelativeErrorTrigger


@pytest.mark.parametrize("mu", [0.0, -0.1, float("nan"), float("inf")])
def test_relative_error_rejects_bad_mu(mu):
    with pytest.raises(ValueError, match="mu"):
        RelativeErrorTrigger(mu)


def test_relative_error_check_direct():
    r = RelativeErrorTrigger(0.5)
    x = np.array([3.0, 4.0])  # ||x|| = 5, threshold 2.5
    v, thr = r.check(None, 1, x, np.array([2.5, 0.0]), 1.0)
    assert thr == pytest.approx(2.5) and not v  # equality is not a violation
    v, _ = r.check(None, 1, x, np.array([2.5 + 1e-9, 0.0]), 1.0)
    assert v


def test_from_theta():
    r = RelativeErrorTrigger.from_theta(0.09)
    assert r.mu == pytest.approx(0.3)
    assert r.name == "event-triggered"
    assert RelativeErrorTrigger.from_theta(4.0, name="thm2").name == "thm2"
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="Theta"):
            RelativeErrorTrigger.from_theta(bad)
    # the squared rule ||e||^2 <= Theta ||x||^2 and ||e|| <= sqrt(Theta) ||x|| agree
    rng = np.random.default_rng(0)
    for _ in range(200):
        x, e = rng.normal(size=2), rng.normal(size=2) * 0.3
        assert r.check(None, 1, x, e, 1.0)[0] == (e @ e > 0.09 * (x @ x))


CASES = {
    "ex-nominal": (EX.step, EX_K, EX_MU, EX.x0, None),
    "ex-disturbed": (EX.step, EX_K, EX_MU, EX.x0, gaussian(1e-3)),
    "slow-nominal": (slow_plant, SLOW_K, SLOW_MU, np.array([1.0, -0.5]), None),
    "slow-disturbed": (slow_plant, SLOW_K, SLOW_MU, np.array([1.0, -0.5]), gaussian(0.01)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_relative_error_invariant(case):
    plant, K, mu, x0, dist = CASES[case]
    res = simulate(plant, state_feedback(K), RelativeErrorTrigger(mu), x0, 80,
                   disturbance=dist, seed=None if dist is None else 3)
    en = np.linalg.norm(res.errors, axis=1)
    xn = np.linalg.norm(res.x[:-1], axis=1)
    k = np.arange(res.steps)
    quiet = ~res.triggered & (k > 0)
    fired = res.triggered & (k > 0)
    assert np.all(en[quiet] <= mu * xn[quiet])
    assert np.all(en[fired] > mu * xn[fired])
    np.testing.assert_allclose(res.thresholds[k > 0], mu * xn[k > 0])
    assert np.isnan(res.thresholds[0])
    assert res.triggered[0]
    # e(k) = x(k_i) - x(k) for the held feedback
    for kk in np.flatnonzero(quiet):
        ki = res.trigger_instants[res.trigger_instants < kk].max()
        np.testing.assert_allclose(res.errors[kk], res.x[ki] - res.x[kk], atol=1e-15)
    if case.startswith("slow"):
        assert res.inter_event_times.max() > 1  # non-trivial instants
    if dist is not None:
        assert np.any(res.w != 0)


def test_relative_error_disturbed_differs_from_nominal():
    nominal = simulate(slow_plant, state_feedback(SLOW_K), RelativeErrorTrigger(SLOW_MU), [1.0, -0.5], 80)
    disturbed = simulate(slow_plant, state_feedback(SLOW_K), RelativeErrorTrigger(SLOW_MU), [1.0, -0.5], 80,
                         disturbance=gaussian(0.05), seed=1)
    assert not np.array_equal(nominal.x, disturbed.x)


# ------------------------------------------------------------------------ SelfTrigger


@dataclass(frozen=True)
class GarbageFeeder:
    """Wraps a rule and hands its check() garbage instead of x, e and tau."""

    inner: object
    name: str = "self-triggered (garbage)"

    def update(self, x_i, plan):
        return self.inner.update(x_i, plan)

    def check(self, state, j, x, e, tau):
        garbage = np.full_like(x, np.nan)
        return self.inner.check(state, j, garbage, -1e300 * np.ones_like(e), np.nan)


def test_self_trigger_ignores_x_and_e():
    rule = lti_self_trigger(SLOW_A, SLOW_B, SLOW_K, SLOW_MU)
    a = simulate(slow_plant, state_feedback(SLOW_K), rule, [1.0, -0.5], 60)
    b = simulate(slow_plant, state_feedback(SLOW_K), GarbageFeeder(rule), [1.0, -0.5], 60)
    np.testing.assert_array_equal(a.triggered, b.triggered)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.inter_event_times.max() > 1
    # direct calls: the result depends only on (state, j)
    for j in range(1, 6):
        assert rule.check(3, j, None, None, float(j)) == pytest.approx(
            rule.check(3, j, np.ones(2), "junk", float(j)), nan_ok=True)
        assert rule.check(3, j, None, None, float(j))[0] == (j >= 3)


def test_self_trigger_schedule_semantics():
    calls = []

    def schedule(x_i):
        calls.append(x_i.copy())
        return 4

    rule = SelfTrigger(schedule)
    res = simulate(slow_plant, state_feedback(SLOW_K), rule, [1.0, -0.5], 20)
    np.testing.assert_array_equal(res.trigger_instants, [0, 4, 8, 12, 16])
    assert len(calls) == 5
    np.testing.assert_array_equal(calls[1], res.x[4])


def test_self_trigger_none_schedule():
    never = SelfTrigger(lambda x: None)
    res = simulate(slow_plant, state_feedback(SLOW_K), never, [1.0, -0.5], 20)
    assert res.n_evaluations == 1  # held plan, no prediction: never re-evaluated
    capped = SelfTrigger(lambda x: None, max_interval=5)
    res = simulate(slow_plant, state_feedback(SLOW_K), capped, [1.0, -0.5], 20)
    np.testing.assert_array_equal(res.trigger_instants, [0, 5, 10, 15])


@pytest.mark.parametrize("bad", [0, -2])
def test_self_trigger_rejects_nonpositive_schedule(bad):
    with pytest.raises(ValueError, match="schedule"):
        simulate(slow_plant, state_feedback(SLOW_K), SelfTrigger(lambda x: bad), [1.0, -0.5], 5)


def _nominal_instants_agree(A, B, K, mu, x0, steps, plant):
    ev = simulate(plant, state_feedback(K), RelativeErrorTrigger(mu), x0, steps)
    st_ = simulate(plant, state_feedback(K), lti_self_trigger(A, B, K, mu), x0, steps)
    np.testing.assert_array_equal(ev.trigger_instants, st_.trigger_instants)
    np.testing.assert_allclose(ev.x, st_.x, rtol=0, atol=0)
    return ev


@settings(max_examples=30, deadline=None)
@given(angle=st.floats(0, 2 * np.pi), radius=st.floats(1e-2, 1e2))
def test_lti_self_trigger_matches_event_trigger_slow(angle, radius):
    x0 = radius * np.array([np.cos(angle), np.sin(angle)])
    _nominal_instants_agree(SLOW_A, SLOW_B, SLOW_K, SLOW_MU, x0, 40, slow_plant)


@settings(max_examples=20, deadline=None)
@given(angle=st.floats(0, 2 * np.pi), radius=st.floats(1e-2, 1e2),
       mu=st.sampled_from([EX_MU, 1.0, 3.0]))
def test_lti_self_trigger_matches_event_trigger_example_2_40(angle, radius, mu):
    x0 = radius * np.array([np.cos(angle), np.sin(angle)])
    _nominal_instants_agree(EX.A, EX.B, EX_K, mu, x0, 25, EX.step)


def test_lti_self_trigger_matches_event_trigger_at_origin():
    _nominal_instants_agree(SLOW_A, SLOW_B, SLOW_K, SLOW_MU, np.zeros(2), 30, slow_plant)


def test_lti_self_trigger_nontrivial_run():
    ev = _nominal_instants_agree(SLOW_A, SLOW_B, SLOW_K, SLOW_MU, np.array([1.0, -0.5]), 100, slow_plant)
    assert ev.inter_event_times.max() > 1
    assert ev.n_evaluations < 100


# ----------------------------------------------------------------- self_trigger_margin


def test_self_trigger_margin_formula():
    x = np.array([[3.0, 4.0], [1.0, 0.0]])
    e = np.array([[0.0, 1.0], [2.0, 2.0]])
    mu = 0.5
    D = self_trigger_margin(x, e, mu)
    # D = ||y||^2 - (1 + mu^2)||x||^2 = ||e||^2 - mu^2 ||x||^2
    np.testing.assert_allclose(D, [1.0 - 0.25 * 25.0, 8.0 - 0.25 * 1.0])
    y = np.hstack([x, e])
    np.testing.assert_allclose(D, np.sum(y**2, 1) - (1 + mu**2) * np.sum(x**2, 1))
    # 1-D input is one step
    assert self_trigger_margin(np.array([3.0, 4.0]), np.array([0.0, 1.0]), mu).shape == (1,)
    with pytest.raises(ValueError, match="same shape"):
        self_trigger_margin(np.zeros((3, 2)), np.zeros((2, 2)), mu)


def test_self_trigger_margin_sign_matches_event_rule():
    res = simulate(slow_plant, state_feedback(SLOW_K), RelativeErrorTrigger(SLOW_MU), [1.0, -0.5], 60)
    D = self_trigger_margin(res.x[:-1], res.errors, SLOW_MU)
    k = np.arange(res.steps)
    assert np.all(D[res.triggered & (k > 0)] > 0)
    assert np.all(D[~res.triggered & (k > 0)] <= 0)


# ----------------------------------------------------------------- LyapunovLineTrigger


def test_lyapunov_line_trigger():
    with pytest.raises(ValueError, match="xi"):
        LyapunovLineTrigger(abs, 0.0)
    with pytest.raises(ValueError, match="xi"):
        LyapunovLineTrigger(abs, float("nan"))
    W = lambda x: float(np.linalg.norm(x))  # noqa: E731
    r = LyapunovLineTrigger(W, 0.25)
    s = r.update(np.array([2.0]), None)
    assert s == 2.0
    v, line = r.check(s, 2, np.array([0.99]), None, 2.0)
    assert line == pytest.approx(1.0) and not v
    v, _ = r.check(s, 2, np.array([1.0]), None, 2.0)
    assert not v  # W on the line: not yet violated (strict, like the other rules)
    v, _ = r.check(s, 2, np.array([1.01]), None, 2.0)
    assert v  # W above the line


# ------------------------------------------------------------ validation at construction


@pytest.mark.parametrize("mu", ["0.5", None, [0.5]])
def test_relative_error_rejects_mu_of_wrong_kind(mu):
    with pytest.raises(TypeError, match="mu"):
        RelativeErrorTrigger(mu)


def test_relative_error_stores_mu_as_float():
    r = RelativeErrorTrigger(np.float32(0.25))
    assert type(r.mu) is float and r.mu == 0.25
    with pytest.raises(TypeError, match="Theta"):
        RelativeErrorTrigger.from_theta("0.09")


def test_lyapunov_line_validation():
    with pytest.raises(TypeError, match="W must be callable"):
        LyapunovLineTrigger(2.0, 0.5)
    with pytest.raises(TypeError, match="xi"):
        LyapunovLineTrigger(abs, "0.5")
    with pytest.raises(ValueError, match="xi"):
        LyapunovLineTrigger(abs, -0.5)


def test_self_trigger_rejects_non_callable_schedule():
    with pytest.raises(TypeError, match="schedule must be callable"):
        SelfTrigger(4)


@pytest.mark.parametrize("bad", [0, -1, 2.5, 3.0, True])
def test_self_trigger_rejects_bad_max_interval_value(bad):
    with pytest.raises(ValueError, match="max_interval"):
        SelfTrigger(lambda x: None, max_interval=bad)


def test_self_trigger_rejects_max_interval_of_wrong_kind():
    with pytest.raises(TypeError, match="max_interval"):
        SelfTrigger(lambda x: None, max_interval="5")


def test_self_trigger_max_interval_is_int():
    r = SelfTrigger(lambda x: None, max_interval=np.int64(5))
    assert type(r.max_interval) is int and r.update(np.zeros(1), None) == 5


@pytest.mark.parametrize("bad", [2.7, 3.0, 0, -2])
def test_self_trigger_schedule_value_must_be_a_positive_int(bad):
    rule = SelfTrigger(lambda x: bad)
    with pytest.raises(ValueError, match="schedule"):
        rule.update(np.zeros(2), None)
    with pytest.raises(ValueError, match="schedule"):  # no truncation of 2.7 to 2 inside the loop either
        simulate(slow_plant, state_feedback(SLOW_K), rule, [1.0, -0.5], 5)


def test_self_trigger_schedule_value_of_wrong_kind():
    with pytest.raises(TypeError, match="schedule"):
        SelfTrigger(lambda x: "3").update(np.zeros(2), None)


def test_self_trigger_schedule_numpy_int_accepted():
    assert SelfTrigger(lambda x: np.int64(3)).update(np.zeros(2), None) == 3


@pytest.mark.parametrize("rule", [PeriodicTrigger(2), RelativeErrorTrigger(0.3), SelfTrigger(lambda x: 2),
                                  LyapunovLineTrigger(abs, 0.1)])
def test_rules_are_frozen(rule):
    from dataclasses import FrozenInstanceError

    with pytest.raises(FrozenInstanceError):
        rule.name = "other"


# ------------------------------------------------------------------ the protocol


def test_as_rule_accepts_every_rule_and_names_the_argument():
    from etmpc.triggering.base import as_rule, rule_name

    for r in (PeriodicTrigger(2), RelativeErrorTrigger(0.3), SelfTrigger(lambda x: 2), LyapunovLineTrigger(abs, 0.1)):
        assert as_rule(r) is r
    with pytest.raises(TypeError, match="agents\\[0\\].rule must follow"):
        as_rule(object(), "agents[0].rule")
    assert rule_name(PeriodicTrigger(2)) == "time-triggered"
    assert rule_name(GarbageFeeder(PeriodicTrigger(1))) == "self-triggered (garbage)"

    class Nameless:
        def update(self, x_i, plan):
            return None

        def check(self, state, j, x, e, tau):
            return False, float("nan")

    assert rule_name(Nameless()) == "Nameless"
