"""Tests of etmpc.plan.Plan and etmpc.simulate (the one closed-loop loop)."""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from etmpc import models
from etmpc import dlqr
from etmpc import Plan
from etmpc import Agent, ClosedLoopResult, NonFiniteStateError, SolveError, simulate, simulate_decentralized
from etmpc import state_feedback
from etmpc import PeriodicTrigger, RelativeErrorTrigger, SelfTrigger

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
K = dlqr(A, B, np.eye(2), np.eye(1)).K
X0 = np.array([1.0, -0.5])


def plant(x, u):
    return A @ x + B @ u


def noise(rng, k, x):
    return 0.01 * rng.normal(size=x.shape)


NEVER = SelfTrigger(lambda x: None)  # never fires on its own


# -------------------------------------------------------------------------- Plan


def test_plan_normalises_shapes():
    p = Plan(inputs=[[1.0], [2.0]], reference=[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    assert p.inputs.shape == (2, 1) and p.inputs.dtype == float
    assert p.reference.shape == (3, 2)
    assert p.length == 2
    np.testing.assert_array_equal(p.input_at(1), [2.0])
    with pytest.raises(IndexError):
        p.input_at(2)  # a non-hold plan does not extend past its inputs
    assert p.cost is None


def test_plan_hold_extends():
    p = Plan(inputs=[[1.0, 2.0]], reference=[[3.0, 4.0]], hold=True, cost=1.5)
    assert p.length is None
    for j in (0, 1, 10):
        np.testing.assert_array_equal(p.input_at(j), [1.0, 2.0])
        np.testing.assert_array_equal(p.reference_at(j), [3.0, 4.0])
    assert p.cost == 1.5


def test_plan_rejects_zero_rows():
    with pytest.raises(ValueError, match="at least one input"):
        Plan(inputs=np.zeros((0, 1)), reference=[[0.0]])
    with pytest.raises(ValueError, match="at least one reference"):
        Plan(inputs=[[0.0]], reference=np.zeros((0, 2)))


def test_plan_is_frozen():
    p = Plan(inputs=[[1.0]], reference=[[0.0]])
    with pytest.raises(AttributeError):
        p.hold = True


def test_plan_rejects_empty_list():
    with pytest.raises(ValueError, match="input"):
        Plan(inputs=[], reference=[[0.0]])


def test_plan_rejects_short_reference_for_sequence():
    with pytest.raises(ValueError, match="reference"):
        Plan(inputs=np.zeros((3, 1)), reference=np.zeros((1, 2)), hold=False)


# ------------------------------------------------------------------ state_feedback


def test_state_feedback_plan():
    ctrl = state_feedback(K)
    x = np.array([0.3, -0.7])
    p = ctrl(x, 5)
    assert p.hold
    np.testing.assert_allclose(p.inputs, (K @ x)[None, :])
    np.testing.assert_array_equal(p.reference, x[None, :])
    assert p.length is None
    assert p.cost is None
    # 1-D gain for a scalar input is accepted
    p1 = state_feedback(K.ravel())(x, 0)
    np.testing.assert_allclose(p1.inputs, p.inputs)


def test_held_feedback_holds_input():
    res = simulate(plant, state_feedback(K), PeriodicTrigger(4), X0, 12)
    for k in range(12):
        ki = 4 * (k // 4)
        np.testing.assert_allclose(res.u[k], K @ res.x[ki])


# ---------------------------------------------------------------- hold vs non-hold


def sequence_controller(L, log=None):
    """Non-hold plan of length L: u = K x(k_i) repeated, reference = the predicted states."""

    def ctrl(x, k):
        if log is not None:
            log.append(k)
        u = K @ x
        ref = [x]
        for _ in range(L):
            ref.append(A @ ref[-1] + B @ u)
        return Plan(inputs=np.tile(u, (L, 1)), reference=np.array(ref), hold=False, cost=float(k))

    return ctrl


@pytest.mark.parametrize("L", [1, 3, 5])
def test_non_hold_plan_forces_reevaluation(L):
    log = []
    res = simulate(plant, sequence_controller(L, log), NEVER, X0, 17)
    np.testing.assert_array_equal(res.trigger_instants, np.arange(0, 17, L))
    assert log == list(range(0, 17, L))
    # forced updates have no threshold, and no error is recorded at them
    assert np.all(np.isnan(res.thresholds[res.triggered]))
    np.testing.assert_array_equal(res.errors[res.triggered], 0.0)
    # costs logged at the triggered steps only
    np.testing.assert_array_equal(res.costs[res.triggered], res.trigger_instants.astype(float))
    assert np.all(np.isnan(res.costs[~res.triggered]))
    # nominal: the measured state follows the prediction, so the error is zero
    np.testing.assert_allclose(res.errors, 0.0, atol=1e-14)


def test_non_hold_plan_error_against_prediction_with_disturbance():
    res = simulate(plant, sequence_controller(4), NEVER, X0, 12, disturbance=noise, seed=7)
    # rebuild the errors: e(k) = reference[k - k_i] - x(k)
    for k in range(12):
        if res.triggered[k]:
            continue
        ki = 4 * (k // 4)
        u = K @ res.x[ki]
        ref = res.x[ki]
        for _ in range(k - ki):
            ref = A @ ref + B @ u
        np.testing.assert_allclose(res.errors[k], ref - res.x[k], atol=1e-14)
    assert np.any(np.linalg.norm(res.errors, axis=1) > 0)


def test_hold_plan_never_runs_out():
    res = simulate(plant, state_feedback(K), NEVER, X0, 25)
    assert res.n_evaluations == 1
    np.testing.assert_allclose(res.u, np.tile(K @ X0, (25, 1)))
    np.testing.assert_allclose(res.errors[1:], X0[None, :] - res.x[1:-1])


def test_rule_violation_inside_a_sequence():
    # a rule firing before a non-hold plan runs out re-evaluates early
    res = simulate(plant, sequence_controller(10), PeriodicTrigger(3), X0, 12)
    np.testing.assert_array_equal(res.trigger_instants, [0, 3, 6, 9])


# ------------------------------------------------------------- disturbance & seed


def test_disturbance_requires_seed():
    with pytest.raises(ValueError, match="seed"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 5, disturbance=noise)


def test_same_seed_same_result():
    kw = dict(disturbance=noise, seed=42)
    a = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 50, **kw)
    b = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 50, **kw)
    for name in ("x", "u", "w", "errors", "triggered", "costs"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.thresholds, b.thresholds)
    assert a.n_evaluations == b.n_evaluations


def test_different_seed_different_result():
    a = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 50, disturbance=noise, seed=1)
    b = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 50, disturbance=noise, seed=2)
    assert not np.array_equal(a.w, b.w)
    assert not np.array_equal(a.x, b.x)


def test_disturbance_is_added_and_receives_k_and_x():
    seen = []

    def dist(rng, k, x):
        seen.append((k, x.copy()))
        return np.array([0.1 * k, -0.2])

    res = simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 6, disturbance=dist, seed=0)
    assert [k for k, _ in seen] == list(range(6))
    for k in range(6):
        np.testing.assert_array_equal(seen[k][1], res.x[k])
        np.testing.assert_array_equal(res.w[k], [0.1 * k, -0.2])
        np.testing.assert_allclose(res.x[k + 1], plant(res.x[k], res.u[k]) + res.w[k])


def test_nominal_has_zero_w():
    res = simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 6, seed=3)
    np.testing.assert_array_equal(res.w, 0.0)


# --------------------------------------------------------------------- the result


@pytest.mark.parametrize("rule", [PeriodicTrigger(1), PeriodicTrigger(3), RelativeErrorTrigger(0.3)])
def test_result_shapes_and_counts(rule):
    T = 30
    res = simulate(plant, state_feedback(K), rule, X0, T, disturbance=noise, seed=0)
    assert isinstance(res, ClosedLoopResult)
    assert res.x.shape == (T + 1, 2)
    assert res.u.shape == (T, 1)
    assert res.w.shape == (T, 2)
    assert res.errors.shape == (T, 2)
    assert res.thresholds.shape == (T,)
    assert res.triggered.shape == (T,) and res.triggered.dtype == bool
    assert res.costs.shape == (T,)
    assert res.steps == T
    assert res.n_evaluations == int(res.triggered.sum())
    np.testing.assert_array_equal(res.x[0], X0)
    np.testing.assert_array_equal(res.trigger_instants, np.flatnonzero(res.triggered))
    np.testing.assert_array_equal(res.inter_event_times, np.diff(res.trigger_instants))
    np.testing.assert_allclose(res.error_norms, np.linalg.norm(res.errors, axis=1))
    assert res.controller_time >= 0.0
    assert res.rule == rule.name


def test_applied_errors_zero_at_triggers():
    res = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 60)
    ae = res.applied_errors
    np.testing.assert_array_equal(ae[res.triggered], 0.0)
    np.testing.assert_array_equal(ae[~res.triggered], res.errors[~res.triggered])
    # the error that caused an update is kept in .errors
    later = res.trigger_instants[1:]
    assert later.size and np.all(np.linalg.norm(res.errors[later], axis=1) > 0)
    # (2.12): x(k+1) = (A + BK) x(k) + BK e(k) with the applied e
    np.testing.assert_allclose(res.x[1:], res.x[:-1] @ (A + B @ K).T + ae @ (B @ K).T, atol=1e-13)


def test_stage_cost_by_hand():
    x = np.array([[1.0, 2.0], [0.5, -1.0], [9.0, 9.0]])
    u = np.array([[3.0], [-2.0]])
    res = ClosedLoopResult(x=x, u=u, w=np.zeros((2, 2)), errors=np.zeros((2, 2)),
                           thresholds=np.full(2, np.nan), triggered=np.array([True, False]),
                           n_evaluations=1, controller_time=0.0, costs=np.full(2, np.nan), rule="r")
    Q = np.array([[2.0, 0.5], [0.5, 1.0]])
    R = np.array([[0.1]])
    # x0'Qx0 = 2 + 2*0.5*2 + 4 = 8; x1'Qx1 = 0.5 - 0.5 + 1 = 1; u: 0.9 + 0.4; x(T) excluded
    assert res.stage_cost(Q, R) == pytest.approx(8.0 + 1.0 + 0.9 + 0.4)


def test_stage_cost_matches_simulation_loop():
    res = simulate(plant, state_feedback(K), PeriodicTrigger(2), X0, 20)
    Q, R = np.diag([1.0, 3.0]), np.array([[0.5]])
    expected = sum(res.x[k] @ Q @ res.x[k] + res.u[k] @ R @ res.u[k] for k in range(20))
    assert res.stage_cost(Q, R) == pytest.approx(expected)


# -------------------------------------------------------------------- validation


@pytest.mark.parametrize("x0", [[np.nan, 0.0], [np.inf, 1.0], [0.0, -np.inf]])
def test_non_finite_x0(x0):
    with pytest.raises(ValueError, match="x0"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), x0, 5)


@pytest.mark.parametrize("steps", [0, -3, 2.5, "10"])
def test_bad_steps(steps):
    with pytest.raises((TypeError, ValueError), match="steps"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, steps)


def test_plant_returning_wrong_shape():
    with pytest.raises(ValueError, match="shape"):
        simulate(lambda x, u: np.zeros(3), state_feedback(K), PeriodicTrigger(1), X0, 3)


def test_divergence_raises():
    big = np.array([[10.0, 0.0], [0.0, 10.0]])
    with np.errstate(over="ignore"), pytest.raises(FloatingPointError, match="non-finite"):
        simulate(lambda x, u: big @ x * 1e100, state_feedback(np.zeros((1, 2))), PeriodicTrigger(1),
                 X0, 50)


def test_example_2_40_converges_under_event_trigger():
    ex = models.example_2_40()
    sol = dlqr(ex.A, ex.B, ex.Q, ex.R)
    res = simulate(ex.step, state_feedback(sol.K), RelativeErrorTrigger(0.35), ex.x0, 40)
    assert np.linalg.norm(res.x[-1]) < 1e-3 * np.linalg.norm(ex.x0)


# -------------------------------------------------------------------------- plot


def test_plot_returns_figure():
    res = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 30)
    fig = res.plot()
    try:
        assert isinstance(fig, Figure)
        assert len(fig.axes) == 3
        assert "event-triggered" in fig._suptitle.get_text()
    finally:
        plt.close(fig)
    fig = res.plot(title="custom", state_labels=["p", "v"], input_labels=["a"])
    try:
        assert fig._suptitle.get_text() == "custom"
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- decentralized loop (Section 3.4)



def _coupled_linear():
    A = np.array([[0.9, 0.0, 0.05, 0.0], [0.0, 0.8, 0.0, 0.0], [0.05, 0.0, 0.9, 0.0], [0.0, 0.0, 0.0, 0.8]])
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    return (lambda x, u: A @ x + B @ u), A, B


def test_decentralized_single_agent_equals_simulate():
    plant, A, B = _coupled_linear()
    K = -0.5 * B.T
    x0 = np.array([1.0, -1.0, 0.5, 0.2])
    ref = simulate(plant, state_feedback(K), PeriodicTrigger(3), x0, 20)
    dec = simulate_decentralized(plant, [Agent(state_feedback(K), PeriodicTrigger(3), (0, 1, 2, 3))], x0, 20)
    np.testing.assert_array_equal(dec.x, ref.x)
    np.testing.assert_array_equal(dec.agents[0].triggered, ref.triggered)
    assert dec.n_evaluations == ref.n_evaluations


def test_decentralized_agents_trigger_independently():
    plant, A, B = _coupled_linear()
    k1 = np.array([[-0.5, 0.0]])
    x0 = np.array([1.0, -1.0, 0.5, 0.2])
    agents = [Agent(state_feedback(k1), PeriodicTrigger(2), (0, 1)),
              Agent(state_feedback(k1), PeriodicTrigger(5), (2, 3))]
    res = simulate_decentralized(plant, agents, x0, 20)
    np.testing.assert_array_equal(res.agents[0].trigger_instants, np.arange(0, 20, 2))
    np.testing.assert_array_equal(res.agents[1].trigger_instants, np.arange(0, 20, 5))
    assert res.agents[0].x.shape == (21, 2) and res.u.shape == (20, 2)
    # each agent's held input is K x_s(k_i) of its own state only
    np.testing.assert_allclose(res.agents[1].u[6], k1 @ res.x[5, 2:])
    assert res.n_evaluations == 10 + 4


def test_decentralized_agents_must_partition_the_state():
    plant, _, _ = _coupled_linear()
    k1 = np.array([[-0.5, 0.0]])
    with pytest.raises(ValueError, match="partition"):
        simulate_decentralized(plant, [Agent(state_feedback(k1), PeriodicTrigger(1), (0, 1))], np.zeros(4), 3)
    with pytest.raises(ValueError, match="non-empty"):
        simulate_decentralized(plant, [], np.zeros(4), 3)


# ------------------------------------------------------------------------ time base


def test_time_axis_default_and_dt():
    res = simulate(plant, state_feedback(K), PeriodicTrigger(2), X0, 6)
    np.testing.assert_array_equal(res.t, np.arange(7.0))
    assert res.dt == 1.0
    res = simulate(plant, state_feedback(K), PeriodicTrigger(2), X0, 6, dt=0.25)
    np.testing.assert_allclose(res.t, 0.25 * np.arange(7))
    assert res.t.shape == (res.steps + 1,) and res.dt == 0.25
    np.testing.assert_allclose(res.trigger_times, [0.0, 0.5, 1.0])


def test_dt_changes_nothing_but_the_time_axis():
    a = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 30)
    b = simulate(plant, state_feedback(K), RelativeErrorTrigger(0.3), X0, 30, dt=0.1)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.triggered, b.triggered)


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan"), float("inf")])
def test_bad_dt_value(dt):
    with pytest.raises(ValueError, match="dt"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 3, dt=dt)


def test_bad_dt_kind():
    with pytest.raises(TypeError, match="dt"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 3, dt="0.1")


def test_result_built_by_hand_gets_a_time_axis():
    res = ClosedLoopResult(x=np.zeros((3, 1)), u=np.zeros((2, 1)), w=np.zeros((2, 1)), errors=np.zeros((2, 1)),
                           thresholds=np.full(2, np.nan), triggered=np.array([True, False]), n_evaluations=1,
                           controller_time=0.0, costs=np.full(2, np.nan), rule="r", dt=0.5)
    np.testing.assert_array_equal(res.t, [0.0, 0.5, 1.0])
    assert res.statuses == ()
    with pytest.raises(ValueError, match="t must have shape"):
        ClosedLoopResult(x=np.zeros((3, 1)), u=np.zeros((2, 1)), w=np.zeros((2, 1)), errors=np.zeros((2, 1)),
                         thresholds=np.full(2, np.nan), triggered=np.array([True, False]), n_evaluations=1,
                         controller_time=0.0, costs=np.full(2, np.nan), rule="r", t=[0.0, 1.0])


@dataclass(frozen=True)
class Recorder:
    """A rule that records (j, tau) of every check and fires every `period` steps."""

    period: int
    seen: list
    name: str = "recorder"

    def update(self, x_i, plan):
        return None

    def check(self, state, j, x, e, tau):
        self.seen.append((j, tau))
        return j >= self.period, float("nan")


def test_rules_receive_elapsed_time_tau_equal_j_dt():
    seen = []
    simulate(plant, state_feedback(K), Recorder(3, seen), X0, 9, dt=0.2)
    assert [j for j, _ in seen] == [1, 2, 3, 1, 2, 3, 1, 2]   # updates at 0, 3, 6
    np.testing.assert_allclose([tau for _, tau in seen], [0.2 * j for j, _ in seen])


def test_decentralized_result_has_time_axis():
    plant4, _, B4 = _coupled_linear()
    agents = [Agent(state_feedback(np.array([[-0.5, 0.0]])), PeriodicTrigger(2), (0, 1)),
              Agent(state_feedback(np.array([[-0.5, 0.0]])), PeriodicTrigger(3), (2, 3))]
    res = simulate_decentralized(plant4, agents, np.ones(4), 6, dt=0.5)
    np.testing.assert_allclose(res.t, 0.5 * np.arange(7))
    for a in res.agents:
        np.testing.assert_allclose(a.t, res.t)


# ------------------------------------------------------------------ solver statuses


def status_controller(statuses):
    """Held feedback whose plans carry a status from the list, in turn."""
    it = iter(statuses)

    def ctrl(x, k):
        return Plan(inputs=(K @ x)[None, :], reference=x[None, :], hold=True, status=next(it))

    return ctrl


def test_statuses_are_recorded_per_evaluation():
    res = simulate(plant, status_controller(["optimal", "optimal_inaccurate", "optimal", "x"]),
                   PeriodicTrigger(3), X0, 9)
    assert res.statuses == ("optimal", "optimal_inaccurate", "optimal")
    assert len(res.statuses) == len(res.plans) == res.trigger_instants.size


def test_statuses_none_without_a_solver():
    res = simulate(plant, state_feedback(K), PeriodicTrigger(2), X0, 6)
    assert res.statuses == (None, None, None)


# ------------------------------------------------------------- failures keep the run


def failing_controller(fail_at):
    def ctrl(x, k):
        if k == fail_at:
            raise SolveError("infeasible", x=x, status="infeasible")
        return Plan(inputs=(K @ x)[None, :], reference=x[None, :], hold=True, status="optimal")

    return ctrl


def test_solve_error_carries_k_x_status_and_partial():
    with pytest.raises(SolveError) as info:
        simulate(plant, failing_controller(6), PeriodicTrigger(3), X0, 12, dt=0.5)
    exc = info.value
    assert exc.k == 6 and exc.status == "infeasible"
    part = exc.partial
    assert isinstance(part, ClosedLoopResult)
    assert part.steps == 6 and part.x.shape == (7, 2) and part.t.shape == (7,)
    np.testing.assert_array_equal(part.x[-1], exc.x)
    np.testing.assert_allclose(part.t, 0.5 * np.arange(7))
    np.testing.assert_array_equal(part.trigger_instants, [0, 3])
    assert part.statuses == ("optimal", "optimal")
    # the partial run is the full run's beginning
    full = simulate(plant, failing_controller(-1), PeriodicTrigger(3), X0, 12)
    np.testing.assert_array_equal(part.x, full.x[:7])
    np.testing.assert_array_equal(part.u, full.u[:6])


def test_solve_error_at_the_first_step_has_an_empty_partial():
    with pytest.raises(SolveError) as info:
        simulate(plant, failing_controller(0), PeriodicTrigger(1), X0, 4)
    part = info.value.partial
    assert part.steps == 0 and part.x.shape == (1, 2) and part.n_evaluations == 0


def test_solve_error_in_a_decentralized_run_keeps_both_agents():
    plant4, _, _ = _coupled_linear()
    k1 = np.array([[-0.5, 0.0]])

    def bad(x, k):
        if k == 4:
            raise SolveError("boom", status="error")
        return state_feedback(k1)(x, k)

    agents = [Agent(state_feedback(k1), PeriodicTrigger(1), (0, 1)), Agent(bad, PeriodicTrigger(2), (2, 3))]
    with pytest.raises(SolveError) as info:
        simulate_decentralized(plant4, agents, np.ones(4), 10)
    part = info.value.partial
    assert info.value.k == 4 and info.value.x.shape == (2,)
    assert part.x.shape == (5, 4) and part.u.shape == (4, 2)
    assert [a.steps for a in part.agents] == [4, 4]       # the first agent's row of step 4 is dropped
    np.testing.assert_array_equal(part.agents[0].trigger_instants, [0, 1, 2, 3])


def test_non_finite_state_keeps_the_run():
    big = 1e200 * np.eye(2)
    with np.errstate(over="ignore"), pytest.raises(NonFiniteStateError, match="non-finite") as info:
        simulate(lambda x, u: big @ x, state_feedback(np.zeros((1, 2))), PeriodicTrigger(1), X0, 50)
    exc = info.value
    assert isinstance(exc, FloatingPointError)
    assert exc.k == 2 and not np.all(np.isfinite(exc.x))
    assert exc.partial.steps == 2 and exc.partial.x.shape == (3, 2)
    np.testing.assert_array_equal(exc.partial.x[-1], exc.x)


# ------------------------------------------------------------------- bad input kinds


def test_plant_returning_a_scalar_does_not_broadcast():
    with pytest.raises(ValueError, match="plant returned an array of shape"):
        simulate(lambda x, u: 0.5, state_feedback(K), PeriodicTrigger(1), X0, 3)


def test_plant_column_vector_is_accepted():
    a = simulate(lambda x, u: plant(x, u)[:, None], state_feedback(K), PeriodicTrigger(1), X0, 5)
    b = simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 5)
    np.testing.assert_array_equal(a.x, b.x)


def test_disturbance_of_wrong_shape():
    with pytest.raises(ValueError, match="disturbance returned"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 3, disturbance=lambda rng, k, x: 0.1, seed=0)


def test_non_callable_plant_controller_disturbance():
    with pytest.raises(TypeError, match="plant must be callable"):
        simulate(A, state_feedback(K), PeriodicTrigger(1), X0, 3)
    with pytest.raises(TypeError, match="controller must be callable"):
        simulate(plant, K, PeriodicTrigger(1), X0, 3)
    with pytest.raises(TypeError, match="disturbance must be callable"):
        simulate(plant, state_feedback(K), PeriodicTrigger(1), X0, 3, disturbance=0.1, seed=0)


@pytest.mark.parametrize("bad", [None, 3, "periodic", lambda x: x])
def test_rule_of_the_wrong_kind(bad):
    with pytest.raises(TypeError, match="rule must follow the TriggerRule protocol"):
        simulate(plant, state_feedback(K), bad, X0, 3)


def test_rule_with_the_old_four_argument_check():
    class Old:
        def update(self, x_i, plan):
            return None

        def check(self, state, j, x, e):
            return False, 0.0

    with pytest.raises(TypeError, match="tau"):
        simulate(plant, state_feedback(K), Old(), X0, 3)


def test_controller_returning_a_non_plan():
    with pytest.raises(TypeError, match="controller must return an etmpc.Plan"):
        simulate(plant, lambda x, k: K @ x, PeriodicTrigger(1), X0, 3)


def test_decentralized_agents_of_the_wrong_kind():
    plant4, _, _ = _coupled_linear()
    with pytest.raises(TypeError, match="Agent"):
        simulate_decentralized(plant4, [(state_feedback(K), PeriodicTrigger(1), (0, 1, 2, 3))], np.ones(4), 3)


def test_agent_is_validated_at_construction():
    with pytest.raises(TypeError, match="controller must be callable"):
        Agent(K, PeriodicTrigger(1), (0, 1))
    with pytest.raises(TypeError, match="rule must follow"):
        Agent(state_feedback(K), None, (0, 1))
    with pytest.raises(ValueError, match="states\\[1\\]"):
        Agent(state_feedback(K), PeriodicTrigger(1), (0, 1.5))
    with pytest.raises(ValueError, match="at least one"):
        Agent(state_feedback(K), PeriodicTrigger(1), ())
    assert Agent(state_feedback(K), PeriodicTrigger(1), [np.int64(0), 1]).states == (0, 1)
