"""Tests of etmpc.triggering.CostDecreaseTrigger: the event rule (3.29a)-(3.29b) with (3.11).

Notation: after an update at k_i the rule is checked at k_i + j, m = j - 1, with
e_j = ||x_{k_i+j} - x^(k_i+j | k_i)||. Hand-computed cases use
L_Z = (4, 2, 1), Lbar(r) = r^2 and sigma = 0.5.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticStageCost, QuadraticTerminalCost
from etmpc import dlqr
from etmpc import NMPCSettings, NonlinearMPC
from etmpc import simulate
from etmpc import L_Z as L_Z_of
from etmpc import CostDecreaseTrigger

LZ = (4.0, 2.0, 1.0)


def sq(r):
    return r**2


def vec(norm, dim=2):
    """A vector of the given norm."""
    return np.array([norm] + [0.0] * (dim - 1))


def rule(**kw):
    # the hand-computed cases below use the measured states (as printed in (3.15), (3.29a))
    return CostDecreaseTrigger(L_Z=kw.pop("L_Z", LZ), stage_lower=kw.pop("stage_lower", sq),
                               sigma=kw.pop("sigma", 0.5), states=kw.pop("states", "measured"), **kw)


# ------------------------------------------------------------------ (3.29a), hand-computed


def test_first_step_budget_and_threshold():
    r = rule()
    # ||x_{k_i}|| = 2: budget at m = 0 is sigma Lbar(2) = 2, threshold 2 / L_Z0 = 0.5
    st = r.update(vec(2.0), None)
    violated, thr = r.check(st, 1, vec(1.0), vec(0.4), 1.0)
    assert not violated and thr == pytest.approx(0.5)
    st = r.update(vec(2.0), None)
    violated, thr = r.check(st, 1, vec(1.0), vec(0.6), 1.0)
    assert violated and thr == pytest.approx(0.5)
    # the boundary itself is allowed (<= in (3.29a))
    st = r.update(vec(2.0), None)
    assert r.check(st, 1, vec(1.0), vec(0.5), 1.0) == (False, pytest.approx(0.5))


def test_budget_sums_past_states_not_the_current_one():
    """At m the budget is sigma sum_{l=0}^{m} Lbar(||x_{k_i+l}||): x_{k_i}..x_{k_i+m}, not x_{k_i+m+1}."""
    r = rule()
    st = r.update(vec(2.0), None)                       # ||x_0|| = 2   -> Lbar 4
    assert not r.check(st, 1, vec(1.0), vec(0.1), 1.0)[0]     # x_1: ||.|| = 1 -> Lbar 1
    violated, thr = r.check(st, 2, vec(3.0), vec(0.2), 2.0)   # x_2: ||.|| = 3 (not in this budget)
    # m = 1: budget 0.5 (4 + 1) = 2.5, threshold 2.5 / 2 = 1.25
    assert not violated and thr == pytest.approx(1.25)
    violated, thr = r.check(st, 3, vec(0.0), vec(0.3), 3.0)
    # m = 2: budget 0.5 (4 + 1 + 9) = 7, threshold 7 / 1 = 7
    assert not violated and thr == pytest.approx(7.0)
    assert st["norms"] == [2.0, 1.0, 3.0, 0.0]


def test_3_29a_violation_at_later_step():
    r = rule()
    st = r.update(vec(2.0), None)
    assert not r.check(st, 1, vec(1.0), vec(0.4), 1.0)[0]
    # m = 1: budget 2.5; 2 * 1.3 = 2.6 > 2.5 violates (3.29a); (3.29b) corrected: 2.6 - 0.5 = 2.1 > 1.6 too
    violated, thr = r.check(st, 2, vec(1.0), vec(1.3), 2.0)
    assert violated and thr == pytest.approx(1.25)


# ------------------------------------------------------------------ (3.29b), corrected vs printed


def _two_steps(form, e2):
    """||x_{k_i}|| = 2 (Lbar 4), ||x_{k_i+1}|| = 1 (Lbar 1), e_1 = 0.4 (L_Z0 e_1 = 1.6), then e_2."""
    r = rule(form=form)
    st = r.update(vec(2.0), None)
    assert r.check(st, 1, vec(1.0), vec(0.4), 1.0) == (False, pytest.approx(0.5))
    return r.check(st, 2, vec(0.5), vec(e2), 2.0)


def test_3_29b_corrected_uses_norms_m_printed_uses_norms_m_minus_1():
    """m = 1, e_2 = 1.1: (3.29a) holds (2.2 <= 2.5).

    corrected (l* = m = 1):     2 * 1.1 - 0.5 * Lbar(1) = 1.7 > 1.6 = L_Z0 e_1  -> violated;
    printed   (l* = m - 1 = 0): 2 * 1.1 - 0.5 * Lbar(2) = 0.2 <= 1.6          -> not violated.
    """
    v_corr, thr_corr = _two_steps("corrected", 1.1)
    v_print, thr_print = _two_steps("printed", 1.1)
    assert v_corr and not v_print
    assert thr_corr == thr_print == pytest.approx(1.25)  # the threshold is that of (3.29a)
    # just below the corrected limit e_2 = (1.6 + 0.5) / 2 = 1.05 neither fires
    assert _two_steps("corrected", 1.04)[0] is False
    assert _two_steps("corrected", 1.06)[0] is True


def test_3_29b_alone_can_fire_when_3_29a_has_room():
    """Large budget from a big x_{k_i}, but the error grows faster than the cost decrease allows."""
    r = rule()
    st = r.update(vec(10.0), None)                      # budget at m = 0: 50, at m = 1: 50 + 0
    assert not r.check(st, 1, vec(0.0), vec(1.0), 1.0)[0]     # 4 <= 50; norms[1] = 0 -> Lbar 0
    # m = 1: (3.29a) 2 e <= 50 holds for e = 2.5; (3.29b) 2 * 2.5 - 0 = 5 > 4 = L_Z0 e_1
    violated, thr = r.check(st, 2, vec(0.0), vec(2.5), 2.0)
    assert violated and thr == pytest.approx(25.0)
    st = r.update(vec(10.0), None)
    assert not r.check(st, 1, vec(0.0), vec(1.0), 1.0)[0]
    assert not r.check(st, 2, vec(0.0), vec(2.0), 2.0)[0]     # 4 <= 4: equality allowed


# ------------------------------------------------------------------ (3.11)


def test_feasibility_bound_triggers_and_caps_threshold():
    r = rule(feasibility=(0.3, 10.0, 10.0))
    st = r.update(vec(2.0), None)
    violated, thr = r.check(st, 1, vec(1.0), vec(0.4), 1.0)  # (3.29a) holds (1.6 <= 2) but 0.4 > 0.3
    assert violated and thr == pytest.approx(0.3)
    st = r.update(vec(2.0), None)
    violated, thr = r.check(st, 1, vec(1.0), vec(0.25), 1.0)
    assert not violated and thr == pytest.approx(0.3)
    # where the feasibility bound is the larger one the threshold stays budget / L_Z
    assert r.check(st, 2, vec(1.0), vec(0.1), 2.0) == (False, pytest.approx(1.25))


def test_beyond_the_constants_always_triggers():
    r = rule()
    st = r.update(vec(2.0), None)
    for j in (1, 2, 3):
        assert not r.check(st, j, vec(2.0), vec(0.0), float(j))[0]
    violated, thr = r.check(st, 4, vec(2.0), vec(0.0), 4.0)  # m = 3 >= len(L_Z)
    assert violated is True and math.isnan(thr)


# ------------------------------------------------------------------ longest interval: delta_i <= N - 1 (Section 3.2)


def test_max_interval_forces_a_violation_at_j_equal_to_it():
    """max_interval = N - 1 = 2 (len(L_Z) = 3): j = 1 free, j = 2 forced whatever the conditions.

    The threshold is still logged at the forced step.
    """
    r = rule(max_interval=len(LZ) - 1)
    st = r.update(vec(2.0), None)
    assert r.check(st, 1, vec(2.0), vec(0.0), 1.0) == (False, pytest.approx(0.5))
    violated, thr = r.check(st, 2, vec(2.0), vec(0.0), 2.0)
    assert violated is True and thr == pytest.approx(0.5 * 8 / 2)  # budget sigma (4 + 4), L_Z1 = 2
    # default: no forced violation inside the constants (the loop forces the update when the plan runs out)
    d = rule()
    st = d.update(vec(2.0), None)
    assert d.max_interval is None
    assert [d.check(st, j, vec(2.0), vec(0.0), float(j))[0] for j in (1, 2, 3)] == [False, False, False]


@pytest.mark.parametrize("bad", [0, -1, 2.0, True])
def test_bad_max_interval_raises(bad):
    with pytest.raises((TypeError, ValueError), match="max_interval"):
        rule(max_interval=bad)


def test_zero_error_never_violates_away_from_origin():
    r = rule()
    st = r.update(vec(1.0), None)
    for j in (1, 2, 3):
        assert r.check(st, j, vec(1.0), np.zeros(2), float(j))[0] is False


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize("sigma", [0.0, 1.0, -0.2, 1.5])
def test_bad_sigma_raises(sigma):
    with pytest.raises(ValueError, match="sigma"):
        rule(sigma=sigma)


@pytest.mark.parametrize("lz", [(), (1.0, 0.0), (1.0, -2.0)])
def test_non_positive_L_Z_raises(lz):
    with pytest.raises(ValueError, match="L_Z"):
        rule(L_Z=lz)


def test_wrong_feasibility_length_raises():
    with pytest.raises(ValueError, match="feasibility"):
        rule(feasibility=(1.0, 1.0))


def test_bad_form_raises():
    with pytest.raises(ValueError, match="form"):
        rule(form="thesis")


def test_constants_are_stored_as_float_tuples():
    r = CostDecreaseTrigger(L_Z=np.array([3, 2, 1]), stage_lower=sq, sigma=0.5, feasibility=[1, 2, 3],
                            states="measured")
    assert r.L_Z == (3.0, 2.0, 1.0) and r.feasibility == (1.0, 2.0, 3.0)


# ------------------------------------------------------------------ integration with NonlinearMPC


A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q = np.diag([1.0, 0.5])
R = np.array([[0.1]])
N = 6
STAGE = QuadraticStageCost(Q, R)
X0 = np.array([2.0, -1.0])
SIGMA = 0.5


def plant(x, u):
    return A @ x + B @ u


@pytest.fixture(scope="module")
def setup():
    P = dlqr(A, B, Q, R).P
    V = QuadraticTerminalCost(P)
    radius = 3.0
    L_V = V.lipschitz_on_level_set(float(X0 @ P @ X0))
    L_f = float(np.linalg.norm(A, 2))
    L_c = STAGE.lipschitz_x(radius)
    lz = tuple(L_Z_of(L_V, L_f, L_c, N, m) for m in range(N))
    mpc = NonlinearMPC(lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1, N, STAGE, V,
                       u_bounds=(-5.0, 5.0), settings=NMPCSettings(solver_options={"ipopt.tol": 1e-10}))
    return mpc, CostDecreaseTrigger(L_Z=lz, stage_lower=STAGE.lower, sigma=SIGMA, states="measured")


def recheck(res, trig):
    """Recompute (3.29a)-(3.29b) from the result arrays; return the list of (k, j, a_ok, b_ok)."""
    out = []
    e = res.error_norms
    k_i = None
    for k in range(res.steps):
        if res.triggered[k] and (k_i is None or k - k_i >= N or k == 0):
            k_i = k  # forced update (k = 0 or plan ran out): no check happened
            continue
        j = k - k_i
        m = j - 1
        budget = trig.sigma * sum(trig.stage_lower(np.linalg.norm(res.x[k_i + l])) for l in range(m + 1))
        a_ok = trig.L_Z[m] * e[k] <= budget
        b_ok = True
        if m >= 1:
            b_ok = trig.L_Z[m] * e[k] - trig.sigma * trig.stage_lower(np.linalg.norm(res.x[k_i + m])) \
                <= trig.L_Z[m - 1] * e[k - 1]
        assert res.thresholds[k] == pytest.approx(budget / trig.L_Z[m], rel=1e-12)
        out.append((k, j, a_ok, b_ok, bool(res.triggered[k])))
        if res.triggered[k]:
            k_i = k
    return out


def test_nominal_run_never_triggers_early(setup):
    mpc, trig = setup
    mpc.reset()
    res = simulate(plant, mpc.controller(), trig, X0, 3 * N)
    np.testing.assert_array_equal(res.inter_event_times, [N, N])
    assert res.n_evaluations == 3
    assert res.error_norms.max() < 1e-8  # the nominal prediction is exact up to the solver tolerance
    checks = recheck(res, trig)
    assert len(checks) == 3 * (N - 1)
    for _k, _j, a_ok, b_ok, fired in checks:
        assert a_ok and b_ok and not fired


def test_nominal_run_inter_event_times_default_N_thesis_N_minus_1(setup):
    """Default: the plan's N inputs are used up, delta_i = N. max_interval = N - 1: delta_i = N - 1 (Section 3.2)."""
    mpc, trig = setup
    thesis = CostDecreaseTrigger(L_Z=trig.L_Z, stage_lower=trig.stage_lower, sigma=trig.sigma, states="measured",
                                 max_interval=N - 1)
    mpc.reset()
    default = simulate(plant, mpc.controller(), trig, X0, 3 * N)
    mpc.reset()
    capped = simulate(plant, mpc.controller(), thesis, X0, 3 * N)
    assert default.inter_event_times.max() == N
    np.testing.assert_array_equal(capped.inter_event_times, [N - 1] * 3)
    np.testing.assert_array_equal(capped.trigger_instants, [0, N - 1, 2 * (N - 1), 3 * (N - 1)])
    # the forced steps still log the rule's threshold (the default's forced steps, j = N, log nan)
    assert np.all(np.isfinite(capped.thresholds[capped.trigger_instants[1:]]))
    assert np.all(np.isnan(default.thresholds[default.trigger_instants]))


def test_disturbed_run_triggers_earlier_and_obeys_the_rule(setup):
    mpc, trig = setup
    mpc.reset()

    def disturbance(rng, k, x):
        return 0.003 * rng.uniform(-1, 1, size=2)  # ||w|| <= 0.003 sqrt(2)

    res = simulate(plant, mpc.controller(), trig, X0, 4 * N, disturbance=disturbance, seed=0)
    assert res.n_evaluations > 4  # a nominal run of 4N steps has 4
    assert res.inter_event_times.min() < N
    checks = recheck(res, trig)
    n_fired = n_b_only = 0
    for k, _j, a_ok, b_ok, fired in checks:
        if fired:
            n_fired += 1
            n_b_only += a_ok and not b_ok
            assert not (a_ok and b_ok), f"k = {k}: triggered though (3.29a)-(3.29b) hold"
        else:
            assert a_ok and b_ok, f"k = {k}: (3.29a) {a_ok}, (3.29b) {b_ok} but no trigger"
    assert n_fired >= 1
    assert n_b_only >= 1  # this seeded run also exercises (3.29b) alone (j >= 2)
    # near the origin the budget sum Lbar(||x||) shrinks below L_Z ||w||: updates at every step
    assert np.all(res.inter_event_times[-3:] == 1)
    # the run is reproducible
    mpc.reset()
    res2 = simulate(plant, mpc.controller(), trig, X0, 4 * N, disturbance=disturbance, seed=0)
    np.testing.assert_array_equal(res.triggered, res2.triggered)


def test_predicted_states_budget_uses_the_plan():
    """states='predicted' (default): the sums use ||x^(k_i+l | k_i)|| from the plan, not the measured states."""
    from etmpc import Plan

    ref = np.array([vec(2.0), vec(1.0), vec(0.5), vec(0.25)])
    plan = Plan(inputs=np.zeros((3, 1)), reference=ref, hold=False)
    r = CostDecreaseTrigger(L_Z=LZ, stage_lower=sq, sigma=0.5)
    assert r.states == "predicted"
    s = r.update(ref[0], plan)
    # j = 1 (m = 0): budget sigma * ||z_0||^2 = 0.5 * 4 = 2 -> threshold 2 / L_Z[0] = 0.5
    v, thr = r.check(s, 1, vec(5.0), vec(0.1), 1.0)      # the measured state does not enter
    assert thr == pytest.approx(0.5) and not v
    # j = 2 (m = 1): budget 0.5 * (4 + 1) = 2.5 -> threshold 2.5 / 2
    v, thr = r.check(s, 2, vec(9.0), vec(0.1), 2.0)
    assert thr == pytest.approx(1.25) and not v


def test_bad_states_option():
    with pytest.raises(ValueError, match="states"):
        CostDecreaseTrigger(L_Z=LZ, stage_lower=sq, sigma=0.5, states="bogus")


@pytest.mark.parametrize("lz", [(float("nan"), 1.0), (1.0, float("inf")), (float("nan"),)])
def test_non_finite_L_Z_raises(lz):
    """A NaN would make L_Z e > budget always False: the rule would silently never fire."""
    with pytest.raises(ValueError, match="L_Z"):
        rule(L_Z=lz)


@pytest.mark.parametrize("lz", ["4, 2, 1", 4.0, None])
def test_L_Z_of_wrong_kind_raises(lz):
    with pytest.raises(TypeError, match="L_Z"):
        rule(L_Z=lz)


def test_L_Z_of_two_dimensions_raises():
    with pytest.raises(ValueError, match="L_Z"):
        rule(L_Z=[[4.0, 2.0], [1.0, 1.0]])


@pytest.mark.parametrize("feas", [(1.0, -0.1, 1.0), (1.0, float("nan"), 1.0), (float("inf"), 1.0, 1.0)])
def test_bad_feasibility_constants_raise(feas):
    with pytest.raises(ValueError, match="feasibility"):
        rule(feasibility=feas)


def test_feasibility_of_wrong_kind_raises():
    with pytest.raises(TypeError, match="feasibility"):
        rule(feasibility="1, 1, 1")


def test_zero_feasibility_bound_is_allowed():
    r = rule(feasibility=(0.0, 1.0, 1.0))
    st = r.update(vec(2.0), None)
    assert r.check(st, 1, vec(1.0), vec(1e-9), 1.0)[0] is True


@pytest.mark.parametrize("sigma", ["0.5", None, [0.5]])
def test_sigma_of_wrong_kind_raises_type_error(sigma):
    with pytest.raises(TypeError, match="sigma"):
        rule(sigma=sigma)


def test_sigma_is_stored_as_float():
    assert type(rule(sigma=np.float64(0.5)).sigma) is float


def test_non_callable_stage_lower_raises():
    with pytest.raises(TypeError, match="stage_lower must be callable"):
        rule(stage_lower=2.0)


def test_rule_is_frozen():
    from dataclasses import FrozenInstanceError

    with pytest.raises(FrozenInstanceError):
        rule().sigma = 0.9


def test_positional_construction_as_in_the_notebooks():
    r = CostDecreaseTrigger([4, 2, 1], sq, 0.5, feasibility=[1, 1, 1])
    assert r.L_Z == (4.0, 2.0, 1.0) and r.states == "predicted"
