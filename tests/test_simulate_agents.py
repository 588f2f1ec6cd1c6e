"""Tests of etmpc.simulate_agents: cooperating agents that broadcast their predictions (Chapters 4, 8)."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import (
    ClosedLoopResult,
    CooperatingAgent,
    Message,
    MultiAgentResult,
    PeriodicTrigger,
    Plan,
    RelativeErrorTrigger,
    SolveError,
    simulate,
    simulate_agents,
)

STEPS = 20
PERIODS = {0: 2, 1: 3, 2: 5}
GRAPH = {0: (1, 2), 1: (0,), 2: (0,)}          # G^i: whom agent i listens to
OUT_DEGREE = {0: 2, 1: 1, 2: 1}                 # 0 is heard by 1 and 2; 1 and 2 by 0


def scalar_plant(x, u):
    return 0.9 * x + u


def recording_controller(i, log, coupling=0.0):
    """Held u = -0.5 x + coupling * (sum of the neighbours' predicted states now); logs what it receives."""

    def ctrl(x, k, received):
        log.append((i, k, dict(received)))
        pull = sum(m.state_at(k)[0] for m in received.values())
        return Plan(inputs=[[-0.5 * x[0] + coupling * pull]], reference=[x], hold=True)

    return ctrl


def team(log, coupling=0.0, periods=PERIODS, rule=None):
    return {i: CooperatingAgent(scalar_plant, recording_controller(i, log, coupling),
                                rule or PeriodicTrigger(periods[i]), [1.0 + i]) for i in periods}


def instants(i, periods=PERIODS, steps=STEPS):
    return list(range(0, steps, periods[i]))


def test_messages_are_triggering_instants_times_out_degree():
    res = simulate_agents(team([]), GRAPH, STEPS)
    assert isinstance(res, MultiAgentResult)
    for i in PERIODS:
        assert isinstance(res.agents[i], ClosedLoopResult)
        np.testing.assert_array_equal(res.agents[i].trigger_instants, instants(i))
        assert res.messages_sent[i] == len(instants(i)) * OUT_DEGREE[i]
    assert dict(res.message_counts) == {(1, 0): len(instants(1)), (2, 0): len(instants(2)),
                                        (0, 1): len(instants(0)), (0, 2): len(instants(0))}
    assert res.messages_received == {0: len(instants(1)) + len(instants(2)), 1: len(instants(0)),
                                     2: len(instants(0))}
    assert res.n_messages == len(res.log) == sum(res.messages_sent.values())
    assert res.n_evaluations == sum(len(instants(i)) for i in PERIODS)
    # every logged message was sent at one of its sender's triggering instants, to a listener
    for d in res.log:
        assert d.message.sent_at in instants(d.message.sender)
        assert d.message.sender in GRAPH[d.receiver]
        assert d.delivered_at == d.message.sent_at + 1
    np.testing.assert_array_equal(res.t, np.arange(STEPS + 1))


def test_each_agent_runs_its_own_plant_like_a_single_loop():
    log = []
    res = simulate_agents(team(log), GRAPH, STEPS)   # no coupling: the received data do not change u
    for i in PERIODS:
        alone = simulate(scalar_plant, lambda x, k, i=i: recording_controller(i, [])(x, k, {}),
                         PeriodicTrigger(PERIODS[i]), [1.0 + i], STEPS)
        np.testing.assert_array_equal(res.agents[i].x, alone.x)
        np.testing.assert_array_equal(res.agents[i].u, alone.u)


def test_what_is_received_is_the_neighbours_last_broadcast():
    log = []
    res = simulate_agents(team(log), GRAPH, STEPS)
    assert log
    for i, k, received in log:
        assert set(received) <= set(GRAPH[i])
        for j in GRAPH[i]:
            sent = [kj for kj in instants(j) if kj + 1 <= k]   # used from the step after the broadcast
            if not sent:
                assert j not in received
                continue
            msg = received[j]
            assert isinstance(msg, Message) and msg.sender == j and msg.sent_at == sent[-1]
            # a held plan's prediction is the sender's measured state at the broadcast
            np.testing.assert_array_equal(msg.states, res.agents[j].x[[msg.sent_at]])


@pytest.mark.parametrize("delay", [1, 2, 4])
def test_delays_shift_what_is_received(delay):
    every_step = {0: 2, 1: 1, 2: 5}                 # agent 1 evaluates at every step: it reads its inbox each step
    plain, late = [], []
    simulate_agents(team(plain, periods=every_step), GRAPH, STEPS)
    res = simulate_agents(team(late, periods=every_step), GRAPH, STEPS, delays={(1, 0): delay})
    seen_plain = {k: rec.get(0) for i, k, rec in plain if i == 1}
    seen_late = {k: rec.get(0) for i, k, rec in late if i == 1}
    for k in range(STEPS):
        before = seen_plain.get(k - delay)
        got = seen_late[k]
        if before is None:
            assert got is None
        else:
            assert got.sent_at == before.sent_at
            np.testing.assert_array_equal(got.states, before.states)
    # only the link (1 <- 0) is delayed; agent 2 hears 0 as before
    heard_by_2 = lambda runlog: [(k, rec[0].sent_at) for i, k, rec in runlog if i == 2 and 0 in rec]  # noqa: E731
    assert heard_by_2(late) == heard_by_2(plain)
    assert {d.delivered_at - d.message.sent_at for d in res.log if d.receiver == 1} == {1 + delay}
    # delays change when, not how many, messages are counted
    assert res.messages_sent[0] == len(instants(0, every_step)) * 2


def test_uniform_delay_applies_to_every_link():
    res = simulate_agents(team([]), GRAPH, STEPS, delays=3)
    assert {d.delivered_at - d.message.sent_at for d in res.log} == {4}


def test_periodic_baseline_sends_every_step():
    res = simulate_agents(team([]), GRAPH, STEPS, broadcast_period=1)
    for i in PERIODS:
        assert res.messages_sent[i] == STEPS * OUT_DEGREE[i]
        sent = sorted({d.message.sent_at for d in res.log if d.message.sender == i})
        assert sent == list(range(STEPS))
    # the triggering itself is unchanged: broadcasting is not evaluating
    np.testing.assert_array_equal(res.agents[1].trigger_instants, instants(1))
    every_third = simulate_agents(team([]), GRAPH, STEPS, broadcast_period=3)
    assert every_third.messages_sent[0] == len(range(0, STEPS, 3)) * 2


def sequence_controller(i, log):
    """Non-hold plan of 4 steps: u = -0.5 x(k_i) held, reference = the predicted states."""

    def ctrl(x, k, received):
        log.append((i, k, dict(received)))
        u = -0.5 * x[0]
        ref = [x[0]]
        for _ in range(4):
            ref.append(0.9 * ref[-1] + u)
        return Plan(inputs=[[u]] * 4, reference=np.array(ref)[:, None], hold=False)

    return ctrl


def test_periodic_broadcast_sends_the_rest_of_the_prediction():
    log = []
    agents = {i: CooperatingAgent(scalar_plant, sequence_controller(i, log), PeriodicTrigger(100), [1.0 + i])
              for i in (0, 1)}
    res = simulate_agents(agents, {0: (1,), 1: (0,)}, 8, broadcast_period=1)
    for d in res.log:
        msg = d.message
        j = msg.sent_at % 4                                   # the plans run out every 4 steps
        plan = res.agents[msg.sender].plans[msg.sent_at // 4]
        np.testing.assert_array_equal(msg.states, plan.reference[j:])
        np.testing.assert_array_equal(msg.inputs, plan.inputs[j:])
        np.testing.assert_allclose(msg.state_at(msg.sent_at), res.agents[msg.sender].x[msg.sent_at])


def test_coupling_through_the_received_prediction():
    log = []
    res = simulate_agents(team(log, coupling=0.1), GRAPH, STEPS)
    for i, k, received in log:
        pull = sum(m.state_at(k)[0] for m in received.values())
        np.testing.assert_allclose(res.agents[i].u[k], -0.5 * res.agents[i].x[k] + 0.1 * pull)
    assert any(received for _, _, received in log)


def test_event_triggered_agents_broadcast_only_at_their_updates():
    log = []
    rule = RelativeErrorTrigger(0.3)
    res = simulate_agents(team(log, coupling=0.05, rule=rule), GRAPH, STEPS)
    for i in PERIODS:
        ti = res.agents[i].trigger_instants
        assert res.messages_sent[i] == ti.size * OUT_DEGREE[i]
        assert sorted({d.message.sent_at for d in res.log if d.message.sender == i}) == ti.tolist()
    assert any(res.agents[i].inter_event_times.max() > 1 for i in PERIODS)


def test_string_ids_and_disturbances():
    agents = {"a": CooperatingAgent(scalar_plant, lambda x, k, r: Plan([[-0.5 * x[0]]], [x], hold=True),
                                    PeriodicTrigger(1), [1.0], disturbance=lambda rng, k, x: rng.normal(size=1)),
              "b": CooperatingAgent(scalar_plant, lambda x, k, r: Plan([[0.0]], [x], hold=True),
                                    PeriodicTrigger(2), [0.5])}
    a = simulate_agents(agents, {"a": ["b"]}, 6, seed=1)
    b = simulate_agents(agents, {"a": ["b"]}, 6, seed=1)
    np.testing.assert_array_equal(a.agents["a"].x, b.agents["a"].x)
    assert np.any(a.agents["a"].w != 0) and np.all(a.agents["b"].w == 0)
    assert dict(a.message_counts) == {("b", "a"): 3}
    with pytest.raises(ValueError, match="seed"):
        simulate_agents(agents, {"a": ["b"]}, 6)


def test_solve_error_keeps_the_team_run_and_its_messages():
    def failing(x, k, received):
        if k == 6:
            raise SolveError("infeasible", status="infeasible")
        return Plan([[-0.5 * x[0]]], [x], hold=True)

    agents = [CooperatingAgent(scalar_plant, failing, PeriodicTrigger(3), [1.0]),
              CooperatingAgent(scalar_plant, recording_controller(1, []), PeriodicTrigger(1), [2.0])]
    with pytest.raises(SolveError) as info:
        simulate_agents(agents, {0: [1], 1: [0]}, 12)
    part = info.value.partial
    assert info.value.k == 6 and isinstance(part, MultiAgentResult)
    assert [r.steps for r in part.agents.values()] == [6, 6]
    assert all(d.message.sent_at < 6 for d in part.log)
    assert part.messages_sent == {0: 2, 1: 6}


# ------------------------------------------------------------------ validation


def test_message_checks_and_lookup():
    m = Message("a", 3, [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(m.state_at(3), [1.0, 2.0])
    np.testing.assert_array_equal(m.state_at(10), [3.0, 4.0])   # held past the end
    with pytest.raises(ValueError, match="sent at step 3"):
        m.state_at(2)
    with pytest.raises(ValueError, match="states"):
        Message("a", 0, [1.0, 2.0])


@pytest.mark.parametrize("graph, match", [({5: (0,)}, "do not exist"), ({0: (0,)}, "other existing"),
                                          ({0: (7,)}, "other existing")])
def test_bad_graphs(graph, match):
    with pytest.raises(ValueError, match=match):
        simulate_agents(team([]), graph, 3)


def test_graph_of_wrong_kind():
    with pytest.raises(TypeError, match="neighbours must be a mapping"):
        simulate_agents(team([]), [(0, 1)], 3)


def test_bad_delays():
    with pytest.raises(ValueError, match="does not receive"):
        simulate_agents(team([]), GRAPH, 3, delays={(1, 2): 1})
    with pytest.raises(ValueError, match="delays"):
        simulate_agents(team([]), GRAPH, 3, delays={(1, 0): -1})
    with pytest.raises(ValueError, match="delays"):
        simulate_agents(team([]), GRAPH, 3, delays=-2)
    with pytest.raises(TypeError, match="delays"):
        simulate_agents(team([]), GRAPH, 3, delays="1")


def test_bad_agents_and_options():
    with pytest.raises(TypeError, match="CooperatingAgent"):
        simulate_agents([(scalar_plant, None)], {}, 3)
    with pytest.raises(ValueError, match="at least one"):
        simulate_agents([], {}, 3)
    with pytest.raises(ValueError, match="broadcast_period"):
        simulate_agents(team([]), GRAPH, 3, broadcast_period=0)
    with pytest.raises(TypeError, match="controller must be callable"):
        CooperatingAgent(scalar_plant, None, PeriodicTrigger(1), [1.0])
    with pytest.raises(TypeError, match="rule must follow"):
        CooperatingAgent(scalar_plant, lambda x, k, r: None, "never", [1.0])
    with pytest.raises(ValueError, match="x0"):
        CooperatingAgent(scalar_plant, lambda x, k, r: None, PeriodicTrigger(1), [np.nan])


def test_plant_of_wrong_shape_names_the_agent():
    agents = {"a": CooperatingAgent(lambda x, u: np.zeros(2), lambda x, k, r: Plan([[0.0]], [x], hold=True),
                                    PeriodicTrigger(1), [1.0])}
    with pytest.raises(ValueError, match="plant of agent 'a'"):
        simulate_agents(agents, {}, 3)
