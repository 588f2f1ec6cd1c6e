"""Loops that never hang and never lose what they computed (issue 20, section 3; section 5's broad excepts).

Each test pins one reproducer of the issue: it failed (hung, lost the partial
result, or was silent) before the fix.
"""

from __future__ import annotations

import os
import signal
import time
from contextlib import contextmanager

import numpy as np
import pytest

from etmpc import (
    Agent,
    CooperatingAgent,
    CostDecreaseTrigger,
    NonFiniteStateError,
    PeriodicTrigger,
    Plan,
    RelativeErrorTrigger,
    SolveError,
    run_seeds,
    simulate,
    simulate_agents,
    simulate_continuous,
    simulate_decentralized,
    state_feedback,
)
from etmpc.analysis.readings import Axis, explore_readings
from etmpc.analysis.seeds import failure_reason, short_message
from etmpc.analysis.sweep import run_sweep
from etmpc.errors import NOT_RUN_FAILURES, RUN_FAILURES, is_run_failure
from etmpc.ledger import Printed
from etmpc.simulate.agents import Message


@contextmanager
def deadline(seconds: float):
    """Turn a hang into a failure (SIGALRM; the tests run in the main thread)."""
    def expired(signum, frame):
        raise TimeoutError(f"did not return within {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def unstable(x, u):
    return x + u


# ------------------------------------------------------------------ 1. simulate_continuous never hangs

def test_event_tol_below_float_resolution_returns():
    with deadline(30):
        res = simulate_continuous(unstable, state_feedback([[-2.0]]), RelativeErrorTrigger(0.5), [1.0], 1.0,
                                  beta=0.1, event_tol=1e-17)
    # the events are located to float resolution: the same instants as with the default tolerance
    ref = simulate_continuous(unstable, state_feedback([[-2.0]]), RelativeErrorTrigger(0.5), [1.0], 1.0, beta=0.1)
    np.testing.assert_allclose(res.trigger_times, ref.trigger_times, atol=1e-5)
    assert np.allclose(np.diff(res.trigger_times), np.log(4 / 3), atol=1e-9)


def test_huge_time_scales_return():
    # t ~ 1e10: np.spacing(t) ~ 2e-6 exceeds the default event_tol = 1e-6
    with deadline(60):
        res = simulate_continuous(lambda x, u: 1e-8 * x + u, state_feedback([[-2e-8]]), RelativeErrorTrigger(0.5),
                                  [1.0], 1e10, beta=1e9)
    assert res.t[-1] == 1e10 and res.n_evaluations >= 10


def test_nan_disturbance_raises_non_finite_with_partial():
    def w(rng, t, x):
        return np.array([np.nan]) if t > 0.25 else np.zeros(1)

    with deadline(30), pytest.raises(NonFiniteStateError, match="disturbance") as info:
        simulate_continuous(unstable, state_feedback([[-2.0]]), PeriodicTrigger(1), [1.0], 1.0, beta=0.1,
                            disturbance=w, seed=0)
    exc = info.value
    assert exc.partial.steps == exc.k == 3
    np.testing.assert_array_equal(exc.partial.x[-1], exc.x)


def test_nan_in_f_raises_non_finite_with_partial():
    def f(x, u):
        return np.array([np.nan]) if x[0] < 0.5 else x + u

    with deadline(30), pytest.raises(NonFiniteStateError, match="f returned a non-finite value") as info:
        simulate_continuous(f, state_feedback([[-2.0]]), RelativeErrorTrigger(0.5), [1.0], 3.0, beta=0.1)
    exc = info.value
    assert exc.partial.steps == exc.k >= 1
    np.testing.assert_array_equal(exc.partial.x[-1], exc.x)
    assert np.isfinite(exc.partial.x[:-1]).all()


def test_integration_is_bounded_by_max_f_evals():
    # a stiff plant under the explicit RK45 over a long period
    with deadline(30), pytest.raises(NonFiniteStateError, match="max_f_evals") as info:
        simulate_continuous(lambda x, u: -1e4 * x + u, state_feedback([[0.0]]), PeriodicTrigger(1), [1.0], 100.0,
                            beta=100.0, max_f_evals=2000)
    assert info.value.partial is not None
    with pytest.raises(ValueError, match="max_f_evals"):
        simulate_continuous(unstable, state_feedback([[-2.0]]), PeriodicTrigger(1), [1.0], 1.0, beta=0.1,
                            max_f_evals=0)


# ------------------------------------------------------------------ 2. every exception keeps the partial result

def failing_plant(at: int, exc: Exception):
    calls = []

    def plant(x, u):
        calls.append(1)
        if len(calls) == at + 1:
            raise exc
        return 0.5 * x + u

    return plant


def test_plant_that_raises_keeps_partial_and_type():
    with pytest.raises(RuntimeError, match="plant broke") as info:
        simulate(failing_plant(3, RuntimeError("plant broke")), state_feedback([[-0.1]]), PeriodicTrigger(1),
                 [1.0], 10)
    exc = info.value
    assert type(exc) is RuntimeError and exc.partial.steps == 3 and exc.partial.x.shape == (4, 1)
    assert any("exc.partial" in note for note in exc.__notes__)


def test_plant_of_the_wrong_shape_keeps_partial():
    calls = []

    def plant(x, u):
        calls.append(1)
        return np.zeros(3) if len(calls) == 3 else 0.5 * x + u

    with pytest.raises(ValueError, match="plant returned an array of shape") as info:
        simulate(plant, state_feedback([[-0.1]]), PeriodicTrigger(1), [1.0], 10)
    assert info.value.partial.steps == 2


def test_controller_bug_keeps_partial():
    def controller(x, k):
        if k == 4:
            raise KeyError("a bug in the controller")
        return Plan(inputs=[[-0.1 * x[0]]], reference=[x], hold=True)

    with pytest.raises(KeyError) as info:
        simulate(lambda x, u: 0.5 * x + u, controller, PeriodicTrigger(2), [1.0], 10)
    part = info.value.partial
    assert part.steps == 4 and part.trigger_instants.tolist() == [0, 2]


def test_decentralized_and_agents_keep_partial():
    agents = [Agent(state_feedback([[-0.1]]), PeriodicTrigger(1), (0,)),
              Agent(state_feedback([[-0.1]]), PeriodicTrigger(1), (1,))]
    with pytest.raises(ZeroDivisionError) as info:
        simulate_decentralized(failing_plant(2, ZeroDivisionError("bad")), agents, [1.0, 2.0], 6)
    assert info.value.partial.x.shape == (3, 2) and len(info.value.partial.agents) == 2

    def ctrl(x, k, received):
        if k == 3:
            raise np.linalg.LinAlgError("singular")
        return Plan(inputs=[[-0.5 * x[0]]], reference=[x], hold=True)

    team = {i: CooperatingAgent(lambda x, u: 0.9 * x + u, ctrl, PeriodicTrigger(1), [1.0 + i]) for i in (0, 1)}
    with pytest.raises(np.linalg.LinAlgError) as info:
        simulate_agents(team, {0: (1,), 1: (0,)}, 8)
    part = info.value.partial
    assert all(r.steps == 3 for r in part.agents.values()) and part.n_messages == 6


def test_continuous_loop_keeps_partial_for_any_exception():
    def controller(x, k):
        if k == 5:
            raise AttributeError("a bug")
        return Plan(inputs=[[-2.0 * x[0]]], reference=[x], hold=True)

    with pytest.raises(AttributeError) as info:
        simulate_continuous(unstable, controller, PeriodicTrigger(1), [1.0], 1.0, beta=0.1)
    part = info.value.partial
    assert part.steps == 5 and part.x.shape == (6, 1) and part.w.shape == (5, 1)


# ------------------------------------------------------------------ 3. one crashed or hung run loses only itself

def crashing_run(seed):
    if seed == 2:
        os._exit(3)   # a worker that dies (segfault, memory killer)
    return {"x": float(seed)}


def sleeping_run(seed):
    if seed == 1:
        time.sleep(120)
    return {"x": float(seed)}


def solve_failing_run(seed):
    if seed == 1:
        raise SolveError("NMPC OCP not solved at x = [1.0], k = 7: status 'infeasible'\nmore detail",
                         status="infeasible")
    return {"x": float(seed)}


def test_a_crashed_worker_loses_only_its_run():
    s = run_seeds(crashing_run, 5, n_jobs=2)
    assert [r.ok for r in s.runs] == [True, True, False, True, True]
    assert s.runs[2].failure.startswith("worker crashed: TerminatedWorkerError")
    assert s.fmt("x") == "2 [0, 4]" and "1 of 5 seeds failed: worker crashed" in s.failure_text()


def test_a_hung_run_times_out_and_the_others_are_kept():
    t0 = time.monotonic()
    s = run_seeds(sleeping_run, 3, n_jobs=2, timeout=5)
    assert time.monotonic() - t0 < 60
    assert s.runs[1].failure == "timeout: no result within 5 s"
    assert s.failure_text() == "1 of 3 seeds failed: timeout (seeds 1)"
    assert s.failure_text(messages=True) == "1 of 3 seeds failed: timeout: no result within 5 s (seeds 1)"
    assert s.values("x").tolist() == [0.0, 2.0]


def test_sweep_timeout_and_its_refusal_on_dask():
    df = run_sweep(lambda a, seed: sleeping_run(seed + a), {"a": [0]}, seeds=2, backend="serial", timeout=5)
    assert list(df["failure"]) == ["", "timeout: no result within 5 s"]
    with pytest.raises(ValueError, match="timeout"):
        run_sweep(lambda a, seed: {}, {"a": [0]}, seeds=1, backend="dask", timeout=1)
    with pytest.raises(ValueError, match="timeout"):
        run_seeds(crashing_run, 2, timeout=-1)


def test_failure_string_keeps_the_message_short_and_deterministic():
    s = run_seeds(solve_failing_run, 3, n_jobs=1)
    assert s.runs[1].failure == "SolveError (infeasible): NMPC OCP not solved at x = [1.0], k = 7: status 'infeasible'"
    assert s.runs[1].kind == "SolveError (infeasible)"
    long = ValueError("y" * 300 + "\nsecond line")
    assert len(short_message(long)) == 100 and "second" not in short_message(long)
    assert short_message(RuntimeError("f is <function g at 0x7ffde12a0b80>")) == "f is <function g>"
    assert failure_reason(SolveError("infeasible", status="infeasible"))[0] == "SolveError (infeasible)"


def test_failure_text_groups_by_kind_and_shows_the_first_message():
    def run(seed):
        if seed in (1, 3):
            raise SolveError(f"not solved at k = {seed}", status="infeasible")
        return {"x": 1.0}

    s = run_seeds(run, 4, n_jobs=1)
    text = s.failure_text(messages=True)
    assert text == "2 of 4 seeds failed: SolveError (infeasible) (seeds 1, 3; seed 1: not solved at k = 1)"
    # printed summaries show the reasons only (a message names a state to six digits)
    assert s.failure_text() == "2 of 4 seeds failed: SolveError (infeasible) (seeds 1, 3)"
    assert s.runs[3].failure == "SolveError (infeasible): not solved at k = 3"


# ------------------------------------------------------------------ 4. NaN metrics are failures

def test_nan_metric_is_a_counted_failure():
    s = run_seeds(lambda k: {"x": float("nan") if k == 1 else float(k), "n": k}, 3, n_jobs=1)
    assert s.n_failed == 1 and s.runs[1].failure == "nan metric 'x'"
    assert s.fmt("x") == "1 [0, 2]"
    assert s.failure_text() == "1 of 3 seeds failed: nan metric 'x' (seeds 1)"
    df = run_sweep(lambda a, seed: {"y": np.float64("nan") if seed == 0 else 1.0}, {"a": [1]}, seeds=2,
                   backend="serial")
    assert list(df["failure"]) == ["nan metric 'y'", ""]


# ------------------------------------------------------------------ 5. a NaN inside a rule is an error

def test_nan_stage_lower_raises_naming_the_rule():
    rule = CostDecreaseTrigger(L_Z=(1.0, 1.0, 1.0), stage_lower=lambda r: float("nan"), sigma=0.5)
    state = rule.update(np.array([1.0]), Plan(inputs=[[0.0]] * 3, reference=[[1.0]] * 4))
    with pytest.raises(FloatingPointError, match="stage_lower.*nan at j = 1"):
        rule.check(state, 1, np.array([1.0]), np.array([0.1]), 1.0)


def test_nan_in_a_rule_stops_the_loop_with_partial():
    def W(x):
        return float("nan") if abs(x[0]) < 0.3 else float(x[0] ** 2)

    from etmpc.triggering import LyapunovLineTrigger

    with pytest.raises(FloatingPointError, match="W\\(x\\) is nan") as info:
        simulate(lambda x, u: 0.9 * x + u, state_feedback([[-0.2]]), LyapunovLineTrigger(W, 0.01), [1.0], 30)
    assert info.value.partial.steps >= 1
    with pytest.raises(FloatingPointError, match="RelativeErrorTrigger"):
        RelativeErrorTrigger(0.5).check(None, 1, np.array([np.nan]), np.array([0.0]), 1.0)


# ------------------------------------------------------------------ 6. a message cannot corrupt its sender

def test_message_states_are_read_only_copies():
    plan = np.array([[1.0, 2.0], [3.0, 4.0]])
    msg = Message("a", 0, plan, plan[:, :1])
    with pytest.raises(ValueError, match="read-only"):
        msg.states[0, 0] = 99.0
    with pytest.raises(ValueError, match="read-only"):
        msg.inputs[0, 0] = 99.0
    plan[0, 0] = -1.0                       # nor does the sender's later change reach the receivers
    assert msg.states[0, 0] == 1.0

    seen = []

    def ctrl(i):
        def c(x, k, received):
            for m in received.values():
                seen.append(m)
                with pytest.raises(ValueError):
                    m.states[...] = 0.0
            return Plan(inputs=[[-0.5 * x[0]]] * 3, reference=[x, x, x, x])
        return c

    team = {i: CooperatingAgent(lambda x, u: 0.9 * x + u, ctrl(i), PeriodicTrigger(2), [1.0 + i]) for i in (0, 1)}
    res = simulate_agents(team, {0: (1,), 1: (0,)}, 6)
    assert seen and all(np.all(p.reference == np.asarray(p.reference)) for r in res.agents.values() for p in r.plans)
    assert res.agents[0].plans[0].reference[0, 0] == 1.0


# ------------------------------------------------------------------ 7. the run helpers catch the project's errors only

def test_run_failures_tuple():
    for exc in (SolveError("x"), NonFiniteStateError("x", k=0, x=None), FloatingPointError(), ZeroDivisionError(),
                ValueError(), np.linalg.LinAlgError(), RuntimeError("casadi")):
        assert is_run_failure(exc), exc
    for exc in (TypeError(), AttributeError(), NameError(), KeyError(), IndexError(), NotImplementedError(),
                RecursionError()):
        assert not is_run_failure(exc), exc
    assert all(issubclass(c, BaseException) for c in RUN_FAILURES + NOT_RUN_FAILURES)


@pytest.mark.parametrize("bug", [TypeError, NameError, AttributeError, NotImplementedError])
def test_a_programming_error_in_a_run_propagates(bug):
    def run(seed):
        raise bug("a bug, not a failed seed")

    with pytest.raises(bug):
        run_seeds(run, 2, n_jobs=1)
    with pytest.raises(bug):
        run_sweep(lambda a, seed: run(seed), {"a": [1]}, seeds=1, backend="serial")


def test_a_programming_error_in_a_reading_propagates():
    with pytest.raises(TypeError, match="unexpected keyword"):
        explore_readings(lambda wrong_name: 1.0, [Axis("a", {"x": 1})], Printed("1.0"))
    with pytest.raises(RuntimeError, match="every reading failed"):
        explore_readings(lambda a: float("nan"), [Axis("a", {"x": 1})], Printed("1.0"))


def test_example_run_helpers_record_failures_and_raise_bugs(monkeypatch):
    from etmpc.examples import agents as ex_agents

    def infeasible(**kw):
        raise SolveError("infeasible", status="infeasible")

    def bug(**kw):
        raise NameError("undefined")

    monkeypatch.setattr(ex_agents, "make_agents", infeasible)
    assert ex_agents.reading_metrics(()) == {"error": "SolveError: infeasible"}
    monkeypatch.setattr(ex_agents, "make_agents", bug)
    with pytest.raises(NameError):
        ex_agents.reading_metrics(())
