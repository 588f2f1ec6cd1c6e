"""Tests of etmpc.simulate_continuous: the sample-and-hold loop with dense event location (Chapters 6-7).

Closed form used throughout: the scalar plant xdot = a x + b u under the held feedback
u = k x(t_i) has, with c = a + b k and tau = t - t_i,

    x(t_i + tau) = rho(tau) x(t_i),   rho(tau) = (c e^{a tau} - b k) / a,

so the relative-error rule |x(t_i) - x(t)| <= mu |x(t)| is first violated where
rho = 1 / (1 + mu) (rho decreasing from 1), i.e. at tau* = ln((a / (1 + mu) + b k) / c) / a,
and, the system being linear and homogeneous, every interval repeats the first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.linalg import expm

from etmpc import (
    CostDecreaseTrigger,
    NonFiniteStateError,
    PeriodicTrigger,
    Plan,
    RelativeErrorTrigger,
    SelfTrigger,
    SolveError,
    simulate,
    simulate_continuous,
    state_feedback,
)

TIGHT = dict(event_tol=1e-7, rtol=1e-11, atol=1e-13)


def tau_star(a, b, k, mu):
    return math.log((a / (1 + mu) + b * k) / (a + b * k)) / a


@pytest.mark.parametrize("a, b, k, mu", [(1.0, 1.0, -2.0, 0.5), (-0.5, 1.0, -1.0, 0.5), (0.3, 2.0, -1.0, 0.5)])
def test_event_times_match_the_closed_form(a, b, k, mu):
    ts = tau_star(a, b, k, mu)
    beta = 0.1
    assert ts > beta
    res = simulate_continuous(lambda x, u: a * x + b * u, state_feedback([[k]]), RelativeErrorTrigger(mu),
                              [1.0], 6 * ts + 0.05, beta=beta, **TIGHT)
    i = np.arange(res.trigger_times.size)
    assert res.trigger_times.size == 7
    # each located event is at most event_tol late; the errors add up along the run
    assert np.all(np.abs(res.trigger_times - i * ts) <= (i + 1) * 2e-7)
    np.testing.assert_allclose(np.diff(res.trigger_times), ts, rtol=0, atol=2e-7)
    # at an event the rule has just become violated: ||e|| = mu ||x|| up to the location tolerance
    ev = res.trigger_instants[1:]
    ratio = res.error_norms[ev] / (mu * np.abs(res.x[ev, 0]))
    assert np.all(ratio > 1) and np.all(ratio < 1 + 1e-5)
    # the state follows the closed form: x(t) = rho(t - t_i) x(t_i)
    last = np.searchsorted(res.trigger_times, res.t, side="right") - 1
    t_i = res.trigger_times[last]
    rho = ((a + b * k) * np.exp(a * (res.t - t_i)) - b * k) / a
    np.testing.assert_allclose(res.x[:, 0], rho * res.x[res.trigger_instants[last], 0], rtol=1e-8)


def test_samples_are_grid_points_and_event_times():
    a, b, k, mu, beta = 1.0, 1.0, -2.0, 0.5, 0.1
    res = simulate_continuous(lambda x, u: a * x + b * u, state_feedback([[k]]), RelativeErrorTrigger(mu),
                              [1.0], 1.0, beta=beta)
    ts = tau_star(a, b, k, mu)   # 0.2877: grid points 0.1, 0.2 after each event, then the event
    expected = np.sort([i * ts + j * beta for i in range(4) for j in range(3) if i * ts + j * beta < 1.0] + [1.0])
    np.testing.assert_allclose(res.t, expected, atol=1e-5)
    assert res.dt == beta and res.x.shape == (res.t.size, 1) and res.u.shape == (res.t.size - 1, 1)
    # thresholds only where checked: at the grid points >= t_i + beta and at events, never at t_i + 0
    checked = ~np.isnan(res.thresholds)
    assert not checked[0] and checked[1:].all()
    # u is held from each update: u = k x(t_i)
    last = np.maximum.accumulate(np.where(res.triggered, np.arange(res.steps), 0))
    np.testing.assert_allclose(res.u[:, 0], k * res.x[last, 0])


def test_no_update_before_beta_even_when_the_rule_is_violated_earlier():
    """Proper recalculation times (Assumptions 16, 20): t_{i+1} - t_i >= beta."""
    a, b, k, mu, beta = 1.0, 1.0, -2.0, 0.05, 0.1
    assert tau_star(a, b, k, mu) < beta
    res = simulate_continuous(lambda x, u: a * x + b * u, state_feedback([[k]]), RelativeErrorTrigger(mu),
                              [1.0], 1.0, beta=beta)
    np.testing.assert_allclose(res.trigger_times, beta * np.arange(10), atol=1e-12)
    assert res.triggered.all()


A2 = np.array([[0.0, 1.0], [0.0, 0.0]])
B2 = np.array([[0.0], [1.0]])
K2 = np.array([[-1.0, -1.5]])


def exact_discretization(A, B, beta):
    n, m = B.shape
    M = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * beta)
    return M[:n, :n], M[:n, n:]


@pytest.mark.parametrize("period", [1, 3])
def test_periodic_rule_reproduces_plain_sample_and_hold(period):
    beta, steps = 0.1, 30
    Ad, Bd = exact_discretization(A2, B2, beta)
    x0 = np.array([1.0, -0.5])
    cont = simulate_continuous(lambda x, u: A2 @ x + B2 @ u, state_feedback(K2), PeriodicTrigger(period), x0,
                               steps * beta, beta=beta, rtol=1e-11, atol=1e-13)
    disc = simulate(lambda x, u: Ad @ x + Bd @ u, state_feedback(K2), PeriodicTrigger(period), x0, steps, dt=beta)
    np.testing.assert_allclose(cont.t, disc.t, atol=1e-12)
    np.testing.assert_array_equal(cont.triggered, disc.triggered)
    np.testing.assert_allclose(cont.x, disc.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cont.u, disc.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cont.errors, disc.errors, rtol=0, atol=1e-9)


def test_self_trigger_updates_on_the_grid():
    res = simulate_continuous(lambda x, u: A2 @ x + B2 @ u, state_feedback(K2), SelfTrigger(lambda x: 4),
                              [1.0, 0.0], 2.0, beta=0.1)
    np.testing.assert_allclose(res.trigger_times, [0.0, 0.4, 0.8, 1.2, 1.6], atol=1e-12)


def sequence_controller(L, beta):
    """A non-hold plan: u = K x(t_i) for L periods, reference = the exact predicted grid states."""
    Ad, Bd = exact_discretization(A2, B2, beta)

    def ctrl(x, k):
        u = K2 @ x
        ref = [x]
        for _ in range(L):
            ref.append(Ad @ ref[-1] + Bd @ u)
        return Plan(inputs=np.tile(u, (L, 1)), reference=np.array(ref), hold=False, status="optimal")

    return ctrl


def test_non_hold_reference_is_the_nominal_flow_between_grid_points():
    """Nominal run: the dense reference (nominal flow) equals the state, so no event fires."""
    beta, L = 0.1, 5
    res = simulate_continuous(lambda x, u: A2 @ x + B2 @ u, sequence_controller(L, beta), RelativeErrorTrigger(1e-6),
                              [1.0, -0.5], 2.0, beta=beta, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(res.trigger_times, beta * L * np.arange(4), atol=1e-12)   # forced: plan ran out
    assert res.error_norms.max() < 1e-9
    assert res.statuses == ("optimal",) * 4


def wind(rng, t, x):
    return np.array([0.0, 0.3 * rng.uniform(-1, 1)])


def test_disturbance_triggers_events_between_grid_points_reproducibly():
    beta = 0.1
    kw = dict(beta=beta, disturbance=wind, seed=5)
    run = lambda: simulate_continuous(lambda x, u: A2 @ x + B2 @ u, sequence_controller(10, beta),  # noqa: E731
                                      RelativeErrorTrigger(0.05), [1.0, -0.5], 3.0, **kw)
    a, b = run(), run()
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.x, b.x)
    off_grid = (a.trigger_times / beta) % 1
    assert np.any((off_grid > 1e-3) & (off_grid < 1 - 1e-3))   # events between grid points
    assert np.all(np.diff(a.trigger_times) >= beta - 1e-12)
    assert np.any(a.w != 0)
    with pytest.raises(ValueError, match="seed"):
        simulate_continuous(lambda x, u: A2 @ x + B2 @ u, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], 1.0,
                            beta=beta, disturbance=wind)


@dataclass(frozen=True)
class Memory:
    """A rule with memory: its state lists the j of its committed checks; it logs what it sees."""

    seen: list
    period: int = 1000
    name: str = "memory"

    def update(self, x_i, plan):
        return []

    def check(self, state, j, x, e, tau):
        self.seen.append((list(state), j, tau))
        state.append(j)
        return j >= self.period, float("nan")


def test_rule_memory_advances_once_per_grid_point_and_tau_is_elapsed_time():
    seen = []
    beta = 0.1
    simulate_continuous(lambda x, u: A2 @ x + B2 @ u, state_feedback(K2), Memory(seen, period=4), [1.0, 0.0],
                        1.0, beta=beta)
    assert seen
    for state, j, tau in seen:
        assert j >= 1
        assert j == math.floor(tau / beta + 1e-9)          # j counts whole periods since t_i
        assert state == list(range(1, j))                  # one committed call per earlier grid point
    taus = [tau for _, _, tau in seen]
    assert any(abs(t / beta - round(t / beta)) > 1e-3 for t in taus)   # also checked between grid points


def test_cost_decrease_rule_runs_in_the_continuous_loop():
    rule = CostDecreaseTrigger(L_Z=(2.0,) * 10, stage_lower=lambda r: r**2, sigma=0.5)
    res = simulate_continuous(lambda x, u: A2 @ x + B2 @ u, sequence_controller(10, 0.1), rule, [1.0, -0.5], 2.0,
                              beta=0.1)
    assert res.n_evaluations >= 2 and np.isfinite(res.x).all()


# ---------------------------------------------------------------- failures and input


def test_solve_error_keeps_the_samples_before_it():
    calls = []

    def ctrl(x, k):
        calls.append(k)
        if len(calls) == 3:
            raise SolveError("infeasible", status="infeasible")
        return Plan(inputs=(K2 @ x)[None, :], reference=x[None, :], hold=True)

    with pytest.raises(SolveError) as info:
        simulate_continuous(lambda x, u: A2 @ x + B2 @ u, ctrl, PeriodicTrigger(2), [1.0, 0.0], 2.0, beta=0.1)
    exc = info.value
    part = exc.partial
    assert exc.k == 4 and part.steps == 4
    np.testing.assert_allclose(part.t, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    np.testing.assert_array_equal(part.x[-1], exc.x)
    np.testing.assert_array_equal(part.trigger_instants, [0, 2])


def test_finite_time_blow_up_raises_non_finite_with_partial():
    with pytest.raises(NonFiniteStateError) as info:
        simulate_continuous(lambda x, u: x**2 + u, state_feedback([[0.0]]), PeriodicTrigger(1), [1.0], 3.0,
                            beta=0.1)
    exc = info.value
    assert isinstance(exc, FloatingPointError)
    assert exc.partial.t[-1] <= 1.0 + 1e-6 and exc.partial.steps == exc.k
    np.testing.assert_array_equal(exc.partial.x[-1], exc.x)


def test_wrong_shape_of_f_is_refused_before_integration():
    with pytest.raises(ValueError, match="f returned an array of shape"):
        simulate_continuous(lambda x, u: 1.0, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], 1.0, beta=0.1)


@pytest.mark.parametrize("name, kwargs", [("beta", dict(beta=0.0)), ("beta", dict(beta=-1.0)),
                                          ("beta", dict(beta=float("nan"))), ("event_tol", dict(event_tol=0.0)),
                                          ("rtol", dict(rtol=-1.0)), ("probes", dict(probes=0)),
                                          ("method", dict(method="Euler"))])
def test_bad_options(name, kwargs):
    kwargs = {"beta": 0.1, **kwargs}
    with pytest.raises(ValueError, match=name):
        simulate_continuous(lambda x, u: A2 @ x + B2 @ u, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], 1.0,
                            **kwargs)


def test_bad_kinds():
    f = lambda x, u: A2 @ x + B2 @ u  # noqa: E731
    with pytest.raises(TypeError, match="f must be callable"):
        simulate_continuous(A2, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], 1.0, beta=0.1)
    with pytest.raises(TypeError, match="TriggerRule"):
        simulate_continuous(f, state_feedback(K2), "periodic", [1.0, 0.0], 1.0, beta=0.1)
    with pytest.raises(TypeError, match="beta"):
        simulate_continuous(f, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], 1.0, beta="0.1")
    with pytest.raises(ValueError, match="T"):
        simulate_continuous(f, state_feedback(K2), PeriodicTrigger(1), [1.0, 0.0], -1.0, beta=0.1)
    with pytest.raises(TypeError, match="Plan"):
        simulate_continuous(f, lambda x, k: K2 @ x, PeriodicTrigger(1), [1.0, 0.0], 1.0, beta=0.1)
