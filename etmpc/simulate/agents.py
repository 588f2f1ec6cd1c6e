"""A multi-agent loop whose agents exchange their predictions, with every message counted
(Chapter 4, Sections 4.2-4.3.3; Chapter 8).

The agents are dynamically decoupled, ``x^i(k+1) = f^i(x^i(k), u^i(k))`` (4.1),
and coupled through their costs only: agent ``i``'s controller sees the
information of its neighbours ``G^i`` (the ``w^i`` of (4.4)). Here that
information is what the neighbours *broadcast*: a :class:`Message` with the
sender's predicted trajectory from the sending step on (``states[0]`` is the
measured state when it is sent at an update). The loop is the one of
:func:`etmpc.simulate.simulate` (the same per-agent channel), with

* ``controller(x_i, k, received) -> Plan``, where ``received[j]`` is the last
  :class:`Message` of each neighbour ``j in G^i`` that has reached ``i`` by step
  ``k`` (neighbours that have sent nothing yet are absent);
* broadcasts **at the sender's own triggering instants** (the event- and
  self-triggered exchange of Chapters 4 and 8, which "exchange information ...
  only on their own triggering instants"), or every ``broadcast_period`` steps
  (the periodic baseline; ``1`` sends at every step);
* timing: agents evaluate simultaneously at a step, so a broadcast made at step
  ``k`` is first used at step ``k + 1``; a delay ``Delta_ij`` (Section 4.3.3,
  (4.25)) postpones it by ``Delta_ij`` more steps: ``delivered_at = k + 1 + Delta_ij``.
  What agent ``i`` receives with a delay ``d`` on a link is what it would have
  received ``d`` steps earlier without it;
* every delivered copy counted, per sender and per receiver: one broadcast to
  ``|out-neighbours|`` receivers is that many messages.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Hashable, Mapping, Sequence

import numpy as np

from .._validation import as_vector, check_callable, nonnegative_int, positive_int, positive_scalar
from ..triggering.base import TriggerRule, as_rule
from .discrete import Disturbance, _Channel, _run, _times, checked_state
from .result import ClosedLoopResult

__all__ = ["CooperatingAgent", "Delivery", "Message", "MultiAgentResult", "simulate_agents"]


def _frozen_copy(value: Any) -> np.ndarray:
    """A read-only float copy: what a message carries is the sender's, as it was when sent."""
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Message:
    """One broadcast: the sender's prediction from ``sent_at`` on.

    Attributes
    ----------
    sender : hashable
        The sending agent's id.
    sent_at : int
        The step of the broadcast.
    states : (L, n_j) ndarray
        ``states[l]`` is the sender's predicted state for step ``sent_at + l``
        (``states[0]`` is its measured state when it broadcasts at an update).
    inputs : (L', m_j) ndarray or None
        The sender's planned inputs from ``sent_at`` on (the ``w_u`` of Chapter 8).

    Both arrays are read-only copies made when the message is built: a
    receiver cannot change the sender's plan through them (nor what other
    receivers of the same broadcast see); ``np.array(message.states)`` gives
    a writable copy.
    """

    sender: Hashable
    sent_at: int
    states: np.ndarray
    inputs: np.ndarray | None = None

    def __post_init__(self) -> None:
        states = _frozen_copy(self.states)
        if states.ndim != 2 or states.shape[0] == 0:
            raise ValueError(f"states must be a non-empty 2-D array (steps x n), got shape {states.shape}")
        object.__setattr__(self, "states", states)
        if self.inputs is not None:
            object.__setattr__(self, "inputs", _frozen_copy(self.inputs))

    def state_at(self, k: int) -> np.ndarray:
        """The sender's predicted state for step ``k >= sent_at`` (the last one held beyond the end)."""
        if k < self.sent_at:
            raise ValueError(f"the message was sent at step {self.sent_at}; no prediction for step {k}")
        return self.states[min(k - self.sent_at, self.states.shape[0] - 1)]


@dataclass(frozen=True)
class Delivery:
    """One counted message: a broadcast's copy to one receiver, usable from ``delivered_at`` on."""

    message: Message
    receiver: Hashable
    delivered_at: int


@dataclass(frozen=True)
class CooperatingAgent:
    """One agent of :func:`simulate_agents`: its own plant, controller and rule (Section 4.2).

    Attributes
    ----------
    plant : callable
        ``plant(x_i, u_i) -> x_i_next`` (4.1).
    controller : callable
        ``controller(x_i, k, received) -> Plan`` with ``received: dict[id, Message]``.
    rule : TriggerRule
        The agent's own rule (:mod:`etmpc.triggering`).
    x0 : (n_i,) ndarray
        Initial state.
    disturbance : callable, optional
        ``disturbance(rng, k, x_i) -> w_i``, added to the agent's state.
    """

    plant: Callable[[np.ndarray, np.ndarray], np.ndarray]
    controller: Callable[[np.ndarray, int, dict], Any]
    rule: TriggerRule
    x0: np.ndarray
    disturbance: Disturbance | None = None

    def __post_init__(self) -> None:
        check_callable("plant", self.plant)
        check_callable("controller", self.controller)
        as_rule(self.rule)
        check_callable("disturbance", self.disturbance, required=False)
        object.__setattr__(self, "x0", as_vector("x0", self.x0))


@dataclass(frozen=True)
class MultiAgentResult:
    """A run of :func:`simulate_agents`.

    Attributes
    ----------
    agents : mapping of id to ClosedLoopResult
        Each agent's own run (its states, inputs, errors, triggering instants).
    log : tuple of Delivery
        Every message, in the order sent.
    message_counts : mapping of (sender, receiver) to int
        Messages on each link of the graph (zero where none was sent).
    t : (T+1,) ndarray
        Times of the steps, ``k dt``.
    dt : float
        Sampling period.
    """

    agents: Mapping[Hashable, ClosedLoopResult]
    log: tuple
    message_counts: Mapping[tuple, int]
    t: np.ndarray
    dt: float = 1.0

    @property
    def messages_sent(self) -> dict:
        """Messages sent by each agent (copies to all its receivers)."""
        return {i: sum(c for (s, _), c in self.message_counts.items() if s == i) for i in self.agents}

    @property
    def messages_received(self) -> dict:
        """Messages addressed to each agent."""
        return {i: sum(c for (_, r), c in self.message_counts.items() if r == i) for i in self.agents}

    @property
    def n_messages(self) -> int:
        """All messages."""
        return len(self.log)

    @property
    def n_evaluations(self) -> int:
        """Controller evaluations summed over the agents."""
        return sum(r.n_evaluations for r in self.agents.values())


class _Network:
    """Who listens to whom, the delays, and the messages so far (internal)."""

    def __init__(self, ids: tuple, neighbours: Mapping, delays):
        if not isinstance(neighbours, Mapping):
            raise TypeError(f"neighbours must be a mapping {{agent: agents it receives from}}, got "
                            f"{type(neighbours).__name__}")
        unknown = [i for i in neighbours if i not in ids]
        if unknown:
            raise ValueError(f"neighbours names agents that do not exist: {unknown}; the agents are {list(ids)}")
        self.listens = {}
        for i in ids:
            heard = tuple(dict.fromkeys(neighbours.get(i, ())))
            if i in heard or any(j not in ids for j in heard):
                raise ValueError(f"neighbours[{i!r}] = {heard} must name other existing agents ({list(ids)})")
            self.listens[i] = heard
        self.links = [(j, i) for i in ids for j in self.listens[i]]          # (sender, receiver)
        self.receivers = {j: tuple(i for (s, i) in self.links if s == j) for j in ids}
        self.delay = self._delays(delays)
        self.log: list[Delivery] = []
        self.inbox: dict[tuple, list[Delivery]] = {link: [] for link in self.links}

    def _delays(self, delays) -> dict:
        if not isinstance(delays, Mapping):
            d = nonnegative_int("delays", delays)
            return {link: d for link in self.links}
        out = {link: 0 for link in self.links}
        for key, d in delays.items():
            receiver, sender = key
            if (sender, receiver) not in out:
                raise ValueError(f"delays[{key!r}]: agent {receiver!r} does not receive from {sender!r} "
                                 "(keys are (receiver i, sender j), as Delta_ij of Section 4.3.3)")
            out[(sender, receiver)] = nonnegative_int(f"delays[{key!r}]", d)
        return out

    def send(self, sender: Hashable, k: int, states: np.ndarray, inputs: np.ndarray) -> None:
        message = Message(sender, k, states, inputs)
        for receiver in self.receivers[sender]:
            d = Delivery(message, receiver, k + 1 + self.delay[(sender, receiver)])
            self.log.append(d)
            self.inbox[(sender, receiver)].append(d)

    def received(self, i: Hashable, k: int) -> dict:
        out = {}
        for j in self.listens[i]:
            arrived = [d for d in self.inbox[(j, i)] if d.delivered_at <= k]
            if arrived:
                out[j] = arrived[-1].message
        return out


def _tail(rows: np.ndarray, j: int) -> np.ndarray:
    """``rows[j:]``, or the last row if the plan is held past its end."""
    return rows[j:] if j < rows.shape[0] else rows[-1:]


def simulate_agents(agents: Mapping[Hashable, CooperatingAgent] | Sequence[CooperatingAgent],
                    neighbours: Mapping[Hashable, Sequence[Hashable]], steps: int, *,
                    delays: int | Mapping[tuple, int] = 0, broadcast_period: int | None = None,
                    seed: int | None = None, dt: float = 1.0) -> MultiAgentResult:
    """Run cooperating agents that exchange their predictions (Sections 4.2-4.3.3, Chapter 8).

    Parameters
    ----------
    agents : mapping of id to CooperatingAgent, or sequence
        The agents (a sequence gets the ids ``0..M-1``).
    neighbours : mapping of id to sequence of ids
        ``neighbours[i] = G^i``, the agents whose broadcasts ``i`` receives (4.4);
        an agent not listed receives nothing.
    steps : int
        Number of steps.
    delays : int or mapping of (i, j) to int
        ``Delta_ij``: extra steps a message from ``j`` takes to reach ``i``
        (receiver first, as in Section 4.3.3); an int applies to every link,
        links not in a mapping have none.
    broadcast_period : int, optional
        ``None``: an agent broadcasts at its own triggering instants only;
        ``p``: every ``p`` steps, whatever its triggering (the periodic baseline).
    seed : int, optional
        Seed of the disturbances (required if an agent has one).
    dt : float
        Sampling period of the time axis.

    Returns
    -------
    MultiAgentResult

    Raises
    ------
    SolveError, NonFiniteStateError
        As in :func:`etmpc.simulate.simulate`, with a partial :class:`MultiAgentResult`.
    """
    members = dict(agents) if isinstance(agents, Mapping) else dict(enumerate(agents))
    if not members:
        raise ValueError("agents must name at least one CooperatingAgent")
    for i, a in members.items():
        if not isinstance(a, CooperatingAgent):
            raise TypeError(f"agents[{i!r}] must be a CooperatingAgent, got {type(a).__name__}")
    ids = tuple(members)
    dt = positive_scalar("dt", dt)
    period = None if broadcast_period is None else positive_int("broadcast_period", broadcast_period)
    net = _Network(ids, neighbours, delays)
    sizes = np.cumsum([0] + [members[i].x0.size for i in ids])
    channels = {i: _Channel(lambda x, k, i=i: members[i].controller(x, k, net.received(i, k)), members[i].rule,
                            range(sizes[n], sizes[n + 1]), dt) for n, i in enumerate(ids)}

    def plant(x, u):   # the agents' own plants, each on its own state and input
        return np.concatenate([checked_state(f"plant of agent {i!r}", members[i].plant(x[c.idx], c.rows[-1][3]),
                                             c.idx.size) for i, c in channels.items()])

    def disturbance(rng, k, x):
        return np.concatenate([np.zeros(c.idx.size) if members[i].disturbance is None else
                               checked_state(f"disturbance of agent {i!r}", members[i].disturbance(rng, k, x[c.idx]),
                                             c.idx.size) for i, c in channels.items()])

    def broadcast(k):
        for i, c in channels.items():
            if (c.rows[-1][2] if period is None else k % period == 0):
                j = k - c.evaluations[-1][0]
                net.send(i, k, _tail(c.plan.reference, j), _tail(c.plan.inputs, j))

    def finish(X, W):
        t = _times(X, dt)
        T = len(t) - 1
        log = tuple(d for d in net.log if d.message.sent_at < T)
        counts = {link: sum(1 for d in log if (d.message.sender, d.receiver) == link) for link in net.links}
        return MultiAgentResult(agents=MappingProxyType({i: c.result(X, W, t, dt) for i, c in channels.items()}),
                                log=log, message_counts=MappingProxyType(counts), t=t, dt=dt)

    any_noise = any(a.disturbance is not None for a in members.values())
    x0 = np.concatenate([members[i].x0 for i in ids])
    return _run(plant, list(channels.values()), x0, steps, disturbance if any_noise else None, seed, finish,
                on_step=broadcast)
