"""Chapter 8: the closed forms of the Appendix, the local OCP, the self-trigger (8.18), bad input."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import CooperatingAgent, Plan, PeriodicTrigger, simulate_agents
from etmpc.control.distributed import CooperativeNMPC, neighbour_broadcast
from etmpc.examples.agents import make_agents, team_graph
from etmpc.models import unicycle_step
from etmpc.simulate.agents import Message
from etmpc.theory.ch08 import (coupling_lipschitz, deviation_bound, lemma11_prediction, lemma12_prediction,
                               next_interval, trigger_margins)
from etmpc.triggering.distributed import CooperativeSelfTrigger

DT = 0.1
U_BAR = np.array([10.0, 0.1])
f = unicycle_step(DT)


def _roll(x, inputs):
    out = [np.asarray(x, float)]
    for u in inputs:
        out.append(np.asarray(f(out[-1], np.asarray(u, float)), float).ravel())
    return out


def _draws(n=30, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform([-20, -20, -np.pi], [20, 20, np.pi]), rng.uniform(-U_BAR, U_BAR)


def test_lemma11_is_the_rollout_under_the_held_velocity():
    for x, u in _draws():
        traj = _roll(x, [u] * 12)
        for t in range(13):
            np.testing.assert_allclose(lemma11_prediction(x, u, DT, t), traj[t], atol=1e-12)


def test_lemma12_corrected_is_the_rollout_and_the_printed_heading_is_not():
    worst_printed = 0.0
    for x, u in _draws():
        traj = _roll(x, [u] + [U_BAR] * 11)
        for t in range(1, 12):
            np.testing.assert_allclose(lemma12_prediction(x, u, U_BAR, DT, t), traj[t], atol=1e-12)
            printed = lemma12_prediction(x, u, U_BAR, DT, t, form="printed")
            np.testing.assert_allclose(printed[:2], traj[t][:2], atol=1e-12)   # positions as printed are right
            # the printed heading adds (t - 1) dt omega_k
            assert printed[2] - traj[t][2] == pytest.approx((t - 1) * DT * u[1], abs=1e-12)
            worst_printed = max(worst_printed, abs(printed[2] - traj[t][2]))
    assert worst_printed > 1e-3


def test_8_21_as_printed_fails_at_m_1_and_holds_with_t_minus_1():
    x, u = np.array([0.0, 0.0, 0.3]), np.array([5.0, 0.0])
    dev = np.linalg.norm(lemma12_prediction(x, u, U_BAR, DT, 3) - lemma11_prediction(x, u, DT, 3))
    assert deviation_bound(1, [5.0], U_BAR, DT) == 0.0 < dev
    for x, u in _draws(seed=3):
        for t in range(1, 10):
            dev = np.linalg.norm(lemma12_prediction(x, u, U_BAR, DT, t) - lemma11_prediction(x, u, DT, t))
            assert dev <= deviation_bound(t, [abs(u[0])], U_BAR, DT) + 1e-12


def test_deviation_bound_by_hand():
    # sum over two neighbours of dt (m-1) sqrt(2 (v_bar + |v|)^2 + omega_bar^2)
    expected = 0.1 * 2 * (np.sqrt(2 * 10**2 + 0.01) + np.sqrt(2 * 14**2 + 0.01))
    assert deviation_bound(3, [0.0, -4.0], U_BAR, DT) == pytest.approx(expected)


def test_coupling_lipschitz_is_the_attained_maximum_of_the_gradient():
    Q, d = np.diag([8.0, 8.0, 0.1]), np.array([3.0, 3.0, 0.0])
    lo, hi = np.array([-5.0, -5.0, -1.0]), np.array([5.0, 5.0, 1.0])
    L = coupling_lipschitz(Q, 2, lo, hi, d)
    rng = np.random.default_rng(1)
    sampled = 0.0
    for _ in range(2000):
        x, w1, w2 = (rng.uniform(lo, hi) for _ in range(3))
        g = np.concatenate([2 * Q @ (w1 - x + d), 2 * Q @ (w2 - x + d)])
        sampled = max(sampled, np.linalg.norm(g))
    assert sampled <= L
    corner = np.concatenate([2 * Q @ (hi - lo + d)] * 2)        # w = hi, x = lo
    assert np.linalg.norm(corner) == pytest.approx(L)


def test_trigger_margins_and_next_interval():
    r = [4.0, 3.0, 2.0, 1.0]
    g = trigger_margins(2.0, 0.5, r, [0.0], [1.0, 0.0], 1.0)
    lhs = 2.0 * np.arange(4) * np.sqrt(2.0)
    np.testing.assert_allclose(g, 0.5 * np.cumsum(r) - lhs)
    assert next_interval(g) == 3 and next_interval(g, instant="last-hold") == 2
    assert next_interval([1.0, 1.0, 1.0]) == 3                 # holds up to N - 1
    assert next_interval(trigger_margins(0.0, 0.5, r, [1.0], [1.0, 0.0], 1.0)) == 4


def test_local_ocp_predicts_neighbours_with_lemma11():
    mpc = CooperativeNMPC(DT, 6, np.diag([3, 5, 0.1]), np.eye(2), np.diag([8, 8, 0.1]), [3, 3, 0],
                          [6, -9, 0], 2, U_BAR)
    nb = [(np.array([1.0, 2.0, 0.3]), np.array([4.0, 0.05])), (np.array([-3.0, 0.0, 2.0]), np.array([2.0, -0.1]))]
    sol = mpc.solve([-20.0, 7.0, np.pi / 4], nb, k=0)
    for j, (w, u) in enumerate(nb):
        pred = sol.states[:, 3 + 3 * j: 6 + 3 * j]
        for t in range(7):
            np.testing.assert_allclose(pred[t], lemma11_prediction(w, u, DT, t), atol=1e-7)
    assert np.all(np.abs(sol.inputs) <= U_BAR * (1 + 1e-6))   # ipopt relaxes bounds by 1e-8 relative
    # the closed-loop stage cost is L + Q at the given neighbour states
    x, u = np.array([0.0, 1.0, 0.2]), np.array([1.0, 0.05])
    e = x - np.array([6, -9, 0])
    c = [w - x + np.array([3, 3, 0]) for w, _ in nb]
    expected = e @ np.diag([3, 5, 0.1]) @ e + u @ u + sum(ci @ np.diag([8, 8, 0.1]) @ ci for ci in c)
    assert mpc.stage_cost(x, u, [w for w, _ in nb]) == pytest.approx(expected)


def test_short_team_run_halves_solves_and_messages_and_meets_8_21():
    ex = make_agents(steps=8)
    st, tt = ex.run("self-triggered"), ex.run("time-triggered")
    assert tt.result.n_evaluations == 3 * 8 and tt.result.n_messages == 3 * 2 * 8
    assert st.result.n_evaluations == 3 * 4 and st.result.n_messages == 3 * 2 * 4
    assert all(r.interval == 2 for i in (1, 2, 3) for r in st.records[i])
    assert ex.check_8_21(st)["violations"] == 0
    assert ex.check_8_10(st)["violations"] == 0


# ------------------------------------------------------------------ bad input


def test_graph_naming_a_missing_agent_is_refused():
    ex = make_agents(steps=2)
    mpc = ex.mpc(1)
    agent = CooperatingAgent(mpc.step, mpc.controller((2, 3), {2: ex.x0[2], 3: ex.x0[3]}), PeriodicTrigger(1),
                             ex.x0[1])
    with pytest.raises(ValueError, match="do not exist|existing agents"):
        simulate_agents({1: agent}, {1: (2, 3)}, 2)
    with pytest.raises(ValueError, match="initial has no state"):
        mpc.controller((2, 3), {2: ex.x0[2]})
    with pytest.raises(ValueError, match="graph must be"):
        team_graph("ring")
    with pytest.raises(ValueError, match="graph must be one of"):
        make_agents(graph="ring")


def test_mismatched_dimensions_between_agents_are_refused():
    ex = make_agents(steps=3)
    mpc = ex.mpc(1)
    uni = CooperatingAgent(mpc.step, mpc.controller((2, 3), {2: ex.x0[2], 3: ex.x0[3]}), PeriodicTrigger(1),
                           ex.x0[1])

    def flat(x, k, received):   # a 2-state agent with a 1-D input
        return Plan(inputs=[[0.0]] * 3, reference=[x] * 4)

    others = {j: CooperatingAgent(lambda x, u: x, flat, PeriodicTrigger(1), [0.0, 0.0]) for j in (2, 3)}
    with pytest.raises(ValueError, match="needs every agent's state to have 3 entries"):
        simulate_agents({1: uni, **others}, {1: (2, 3), 2: (1,), 3: (1,)}, 3)
    with pytest.raises(ValueError, match="velocity"):
        neighbour_broadcast(Message(2, 0, np.zeros((2, 3)), np.zeros((1, 1))), DT, 1)
    with pytest.raises(ValueError, match="neighbours must hold 2"):
        mpc.solve(ex.x0[1], [(ex.x0[2], np.zeros(2))])
    with pytest.raises(ValueError):
        mpc.solve(ex.x0[1], [(ex.x0[2], np.zeros(2)), (np.zeros(2), np.zeros(2))])


@pytest.mark.parametrize("sigma", [0.0, 1.0, 1.5, -0.2])
def test_sigma_outside_the_open_unit_interval_is_refused(sigma):
    ex = make_agents(steps=2)
    with pytest.raises(ValueError, match="sigma"):
        CooperativeSelfTrigger(ex.mpc(1), 1.0, sigma, ex.r)
    with pytest.raises(ValueError, match="sigma"):
        trigger_margins(1.0, sigma, [1.0], [0.0], U_BAR, DT)
    with pytest.raises(ValueError, match="sigma"):
        make_agents(sigma=sigma)


def test_other_bad_input():
    with pytest.raises(ValueError, match="N must be >= 2"):
        CooperativeNMPC(DT, 1, np.eye(3), np.eye(2), np.eye(3), [0, 0, 0], [0, 0, 0], 0, U_BAR)
    with pytest.raises(ValueError, match="coupling"):
        CooperativeNMPC(DT, 3, np.eye(3), np.eye(2), np.eye(3), [0, 0, 0], [0, 0, 0], 0, U_BAR, coupling="x")
    with pytest.raises(ValueError, match="neighbour_targets"):
        CooperativeNMPC(DT, 3, np.eye(3), np.eye(2), np.eye(3), [0, 0, 0], [0, 0, 0], 1, U_BAR, coupling="error")
    with pytest.raises(ValueError, match="diagonal"):
        coupling_lipschitz([[1.0, 0.5], [0.5, 1.0]], 1, [0, 0], [1, 1], [0, 0])
    with pytest.raises(ValueError, match="t must be >= 1"):
        lemma12_prediction([0, 0, 0], [1, 0], U_BAR, DT, 0)
    with pytest.raises(TypeError, match="CooperativeNMPC"):
        CooperativeSelfTrigger(object(), 1.0, 0.5, lambda e: 0.0)
    with pytest.raises(ValueError, match="scheme"):
        make_agents(steps=2).run("event-triggered")


def test_rescheduled_literal_matches_the_run_and_readings_runner():
    from etmpc.examples.agents import run_readings
    ex = make_agents(steps=6)
    st = ex.run("self-triggered")
    lit = ex.rescheduled(st)
    assert lit.tolist() == [r.interval for i in (1, 2, 3) for r in st.records[i]]
    assert set(ex.rescheduled(st, instant="last-hold").tolist()) == {1}
    with pytest.raises(ValueError, match="L_qw must be"):
        ex.rescheduled(st, L_qw="sampled")
    out = run_readings([dict(steps=4), dict(steps=4, coupling="bad")], n_jobs=1)
    good, bad = out[(("steps", 4),)], out[(("coupling", "bad"), ("steps", 4))]
    assert good["solves"] == 3 * 2 and "coupling must be one of" in bad["error"]


def test_plots_return_figures_and_refuse_other_results():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from etmpc.plotting.agents import plot_agent_triggers, plot_team_paths, plot_team_positions

    ex = make_agents(steps=4)
    res = ex.run("self-triggered").result
    for fig in (plot_team_paths(res, ex.targets, scheme="self-triggered"),
                plot_team_positions(res, scheme="self-triggered"),
                plot_agent_triggers(res, scheme="self-triggered")):
        assert isinstance(fig, Figure)
        plt.close(fig)
    with pytest.raises(TypeError, match="MultiAgentResult"):
        plot_team_positions(object(), scheme="x")


def test_local_lipschitz_is_the_coupling_gradient_along_the_prediction():
    ex = make_agents(steps=2, lipschitz="local", stage_lower="stage")
    run = ex.run("self-triggered")
    mpc, rec = run.mpcs[1], run.records[1][0]
    expected = max(np.linalg.norm(np.concatenate(
        [2 * ex.Q[1] @ (lemma11_prediction(w, u, DT, t) - rec.states[t] + np.array(ex.params.d))
         for w, u in zip(rec.neighbours, rec.velocities)])) for t in range(ex.params.N))
    assert mpc.local_lipschitz() == pytest.approx(expected, rel=1e-12)
    assert expected < ex.L_qw[1]
    e = rec.states[0] - ex.targets[1]
    assert ex.r(e) == pytest.approx(e @ ex.S @ e)
    with pytest.raises(ValueError, match="L_qw"):
        CooperativeSelfTrigger(mpc, "global", 0.5, ex.r)


def _coupling_only(mpc, x, neighbours):
    """The stage cost at the agent's own target with zero input: the coupling term alone."""
    return mpc.stage_cost(x, np.zeros(2), neighbours)


def test_min_distance_coupling_is_a_distance_hinge():
    """Zero whenever every neighbour is at least d_min away in the plane, positive when one is closer.

    The earlier elementwise hinge max(0, d - |w - x|) was a band: it penalised agents sharing nearly
    the same chi or the same y, however far apart they were (the first case below).
    """
    d = np.array([3.0, 3.0, 0.0])
    d_min = float(np.hypot(3.0, 3.0))
    target = np.zeros(3)
    mpc = CooperativeNMPC(DT, 3, np.diag([3, 5, 0.1]), np.eye(2), np.diag([8, 8, 0.1]), d, target, 2, U_BAR,
                          coupling="min-distance", terminal_weight=0.0)
    assert mpc.min_distance == pytest.approx(d_min)
    # same y, 20 m apart in chi; same chi, 20 m apart in y: far apart, so no penalty
    assert _coupling_only(mpc, target, [np.array([20.0, 0.0, 1.0]), np.array([0.0, -20.0, 2.0])]) == 0.0
    rng = np.random.default_rng(8)
    for _ in range(200):
        far = []
        for _ in range(2):
            angle, r = rng.uniform(0, 2 * np.pi), d_min * (1 + rng.uniform(1e-6, 3.0))
            far.append(np.array([r * np.cos(angle), r * np.sin(angle), rng.uniform(-np.pi, np.pi)]))
        assert _coupling_only(mpc, target, far) == 0.0
        near = far.copy()
        angle, r = rng.uniform(0, 2 * np.pi), d_min * rng.uniform(0.05, 0.99)
        near[int(rng.integers(2))] = np.array([r * np.cos(angle), r * np.sin(angle), 0.0])
        # the shortfall along the joining line, weighted by Q's position block (8 on both axes here)
        assert _coupling_only(mpc, target, near) == pytest.approx(8.0 * (d_min - r) ** 2, rel=1e-6)


def test_min_distance_is_refused_for_the_other_couplings():
    with pytest.raises(ValueError, match="min_distance is used only"):
        CooperativeNMPC(DT, 3, np.eye(3), np.eye(2), np.eye(3), [3, 3, 0], [0, 0, 0], 1, U_BAR, min_distance=2.0)
    with pytest.raises(ValueError, match="min_distance"):
        CooperativeNMPC(DT, 3, np.eye(3), np.eye(2), np.eye(3), [3, 3, 0], [0, 0, 0], 1, U_BAR,
                        coupling="min-distance", min_distance=-1.0)


def test_rest_point_of_the_printed_cost_is_off_target():
    """Issue 23, Chapter 8 item 2: under the literal coupling the printed stage costs rest with agents 1 and 3
    about 25 m from their targets, whatever the horizon or the run length."""
    ex = make_agents()
    rest = ex.cost_rest_point()
    assert rest.gaps[1] == pytest.approx(25.9, abs=0.1)
    assert rest.gaps[2] == pytest.approx(2.3, abs=0.1)
    assert rest.gaps[3] == pytest.approx(24.3, abs=0.1)
    assert rest.worst_gap == max(rest.gaps.values())
    with pytest.raises(RuntimeError, match="did not settle in max_sweeps = 1"):
        ex.cost_rest_point(max_sweeps=1)
    with pytest.raises(ValueError, match="tol"):
        ex.cost_rest_point(tol=0.0)
