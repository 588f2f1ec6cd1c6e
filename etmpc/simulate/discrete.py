"""One closed-loop simulation loop for every chapter.

Algorithm 1 (classic MPC) and Algorithm 2 (event-based MPC) of Chapter 1 are
this loop with two different trigger rules:

1. at ``k = 0`` (and whenever the rule is violated, or the plan runs out) the
   controller is evaluated at the measured ``x(k)``: it returns a :class:`Plan`
   (an input sequence, and the states the error is measured against);
2. between evaluations the plan runs open loop, ``u(k) = plan.inputs[k - k_i]``;
3. at each step the error ``e(k) = plan.reference[k - k_i] - x(k)`` is formed and
   the rule decides whether to evaluate again.

For a held state feedback ``u = K x(k_i)`` (Chapter 2) the reference is
``x(k_i)`` itself, so ``e(k) = x(k_i) - x(k)`` as in (2.6); for an MPC sequence it
is the predicted ``x^(k | k_i)``.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from .._validation import positive_int
from ..control.base import Controller, Plan
from .result import Agent, ClosedLoopResult, DecentralizedResult

__all__ = ["simulate", "simulate_decentralized"]


class _Channel:
    """Per-agent loop state (internal)."""

    def __init__(self, agent: Agent, steps: int):
        self.agent = agent
        self.idx = np.asarray(agent.states, dtype=int)
        ns = self.idx.size
        self.E = np.zeros((steps, ns))
        self.thresholds = np.full(steps, np.nan)
        self.triggered = np.zeros(steps, dtype=bool)
        self.costs = np.full(steps, np.nan)
        self.U: list[np.ndarray] = []
        self.plans: list[Plan] = []
        self.times: list[float] = []
        self.plan: Plan | None = None
        self.state = None
        self.j = 0

    def input(self, k: int, x: np.ndarray) -> np.ndarray:
        xs = x[self.idx]
        plan, j = self.plan, self.j
        trigger = plan is None or (plan.length is not None and j >= plan.length)
        if plan is not None and (plan.hold or j < plan.reference.shape[0]):
            self.E[k] = plan.reference_at(j) - xs   # recorded also when the plan ran out
        if not trigger:
            violated, thr = self.agent.rule.check(self.state, j, xs, self.E[k])
            self.thresholds[k] = thr
            trigger = bool(violated)
        if trigger:
            t0 = time.perf_counter()
            plan = self.agent.controller(xs, k)
            self.times.append(time.perf_counter() - t0)
            self.plans.append(plan)
            self.state = self.agent.rule.update(xs, plan)
            self.triggered[k] = True
            self.costs[k] = np.nan if plan.cost is None else plan.cost
            self.plan, self.j = plan, 0
        u = np.asarray(self.plan.input_at(self.j), dtype=float).reshape(-1)
        self.U.append(u)
        self.j += 1
        return u

    def result(self, X: np.ndarray, W: np.ndarray) -> ClosedLoopResult:
        rule = self.agent.rule
        return ClosedLoopResult(
            x=X[:, self.idx], u=np.array(self.U), w=W[:, self.idx], errors=self.E, thresholds=self.thresholds,
            triggered=self.triggered, n_evaluations=len(self.plans), controller_time=float(sum(self.times)),
            costs=self.costs, rule=getattr(rule, "name", type(rule).__name__), plans=tuple(self.plans),
            evaluation_times=tuple(self.times),
        )


def _run(plant, agents, x0, steps, disturbance, seed):
    x = np.asarray(x0, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x0 must be finite, got {x0!r}")
    steps = positive_int("steps", steps)
    if disturbance is not None and seed is None:
        raise ValueError("pass seed= with a disturbance: runs must be reproducible")
    n = x.size
    covered = sorted(i for a in agents for i in a.states)
    if covered != list(range(n)):
        raise ValueError(f"the agents' states must partition the {n} state indices, got {covered}")
    rng = np.random.default_rng(seed)
    X = np.empty((steps + 1, n))
    X[0] = x
    W = np.zeros((steps, n))
    channels = [_Channel(a, steps) for a in agents]
    U = []
    for k in range(steps):
        x = X[k]
        u = np.concatenate([c.input(k, x) for c in channels])
        U.append(u)
        if disturbance is not None:
            W[k] = np.asarray(disturbance(rng, k, x), dtype=float).reshape(n)
        x_next = np.asarray(plant(x, u), dtype=float).reshape(-1) + W[k]
        if x_next.shape != (n,):
            raise ValueError(f"plant returned a state of shape {x_next.shape}, expected {(n,)}")
        if not np.all(np.isfinite(x_next)):
            raise FloatingPointError(f"state became non-finite at step {k + 1}")
        X[k + 1] = x_next
    return X, np.array(U), W, channels


def simulate(
    plant: Callable[[np.ndarray, np.ndarray], np.ndarray],
    controller: Controller,
    rule: Any,
    x0,
    steps: int,
    *,
    disturbance: Callable[[np.random.Generator, int, np.ndarray], np.ndarray] | None = None,
    seed: int | None = None,
) -> ClosedLoopResult:
    """Run the closed loop ``x(k+1) = plant(x(k), u(k)) + w(k)`` for ``steps`` steps.

    Parameters
    ----------
    plant : callable
        ``plant(x, u) -> x_next`` (nominal model).
    controller : callable
        ``controller(x, k) -> Plan``.
    rule : trigger rule
        See :mod:`etmpc.triggering`.
    x0 : (n,) array_like
        Initial state.
    steps : int
        Number of steps ``T``.
    disturbance : callable, optional
        ``disturbance(rng, k, x) -> w`` with ``rng = np.random.default_rng(seed)``.
    seed : int, optional
        Seed of the disturbance generator; required when ``disturbance`` is given
        (runs are deterministic).

    Returns
    -------
    ClosedLoopResult
    """
    n = np.asarray(x0, dtype=float).reshape(-1).size
    X, _, W, (channel,) = _run(plant, [Agent(controller, rule, tuple(range(n)))], x0, steps, disturbance, seed)
    return channel.result(X, W)


def simulate_decentralized(
    plant: Callable[[np.ndarray, np.ndarray], np.ndarray],
    agents: "list[Agent]",
    x0,
    steps: int,
    *,
    disturbance: Callable[[np.random.Generator, int, np.ndarray], np.ndarray] | None = None,
    seed: int | None = None,
) -> DecentralizedResult:
    """The same loop for ``M`` agents, each with its own controller and rule (Section 3.4).

    At every step each agent measures its own ``x_s``, checks its own rule on
    ``e_s = x^_s - x_s`` (3.34) and re-solves its own OCP when violated; the
    inputs are concatenated in agent order and applied to the coupled
    ``plant(x, u)`` (3.32). Arguments as in :func:`simulate`.
    """
    if not agents:
        raise ValueError("agents must be a non-empty list of Agent")
    X, U, W, channels = _run(plant, list(agents), x0, steps, disturbance, seed)
    return DecentralizedResult(x=X, u=U, w=W, agents=tuple(c.result(X, W) for c in channels))
