"""One closed-loop simulation loop for every chapter.

Algorithm 1 (classic MPC) and Algorithm 2 (event-based MPC) of Chapter 1 are
this loop with two different trigger rules:

1. at ``k = 0`` (and whenever the rule is violated, or the plan runs out) the
   controller is evaluated at the measured ``x(k)``: it returns a :class:`Plan`
   (an input sequence, and the states the error is measured against);
2. between evaluations the plan runs open loop, ``u(k) = plan.inputs[k - k_i]``;
3. at each step the error ``e(k) = plan.reference[k - k_i] - x(k)`` is formed and
   the rule decides whether to evaluate again, given ``j = k - k_i`` and the
   elapsed time ``tau = j dt`` (:class:`~etmpc.triggering.TriggerRule`).

For a held state feedback ``u = K x(k_i)`` (Chapter 2) the reference is
``x(k_i)`` itself, so ``e(k) = x(k_i) - x(k)`` as in (2.6); for an MPC sequence it
is the predicted ``x^(k | k_i)``.

A failure keeps what was computed: *any* exception raised inside the loop at
step ``k`` (by the controller, the rule, the plant, the disturbance: a
:class:`~etmpc.errors.SolveError`, a plant of the wrong shape, a controller's
``ValueError`` or bug) is raised again, of the same type, with
``exc.partial``, the result of steps ``0..k-1`` (``partial.x[-1] = x(k)``), and
a note saying so (:func:`~etmpc.errors.attach_partial`). A ``SolveError`` also
gets ``exc.k = k`` and ``exc.x`` (the state the controller was given); a
non-finite state raises :class:`~etmpc.errors.NonFiniteStateError` with the
same attributes.

The per-agent part of the loop, :class:`_Channel`, is shared by the
decentralized loop here, the communicating agents of :mod:`.agents` and the
sample-and-hold loop of :mod:`.continuous`.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Iterable

import numpy as np

from .._validation import as_vector, check_callable, positive_int, positive_scalar
from ..control.base import Controller, Plan
from ..errors import NonFiniteStateError, SolveError, attach_partial
from ..triggering.base import TriggerRule, as_rule, rule_name
from .result import Agent, ClosedLoopResult, DecentralizedResult

__all__ = ["simulate", "simulate_decentralized"]

Disturbance = Callable[[np.random.Generator, int, np.ndarray], np.ndarray]


def checked_state(what: str, value: Any, n: int) -> np.ndarray:
    """``value`` as a float vector of ``n`` entries (``(n,)``, ``(n, 1)`` or ``(1, n)``), else ``ValueError``.

    Checked before anything is added to it, so that a scalar or a wrong shape
    cannot broadcast against the state.
    """
    arr = np.asarray(value, dtype=float)
    if arr.size != n or arr.ndim > 2:
        raise ValueError(f"{what} returned an array of shape {arr.shape}, expected ({n},)")
    return arr.reshape(n)


class _Channel:
    """Per-agent loop state (internal): the plan in force, the rule's memory and the logs.

    ``j`` is the step (period) since the last evaluation; the loops call
    :meth:`error`, :meth:`check`, :meth:`evaluate` and :meth:`log` in that order
    at every sample (:meth:`step` is the discrete loop's sequence).
    """

    def __init__(self, controller: Controller, rule: TriggerRule, states: Iterable[int], dt: float):
        self.controller = check_callable("controller", controller)
        self.rule = as_rule(rule)
        self.idx = np.asarray(tuple(states), dtype=int)
        self.dt = dt
        self.rows: list[tuple[np.ndarray, float, bool, np.ndarray]] = []   # (e, threshold, triggered, u)
        self.evaluations: list[tuple[int, Plan, float]] = []              # (k, plan, seconds)
        self.plan: Plan | None = None
        self.state: Any = None
        self.j = 0

    @property
    def due(self) -> bool:
        """No plan yet, or a non-hold plan ran out: an evaluation is forced."""
        return self.plan is None or (self.plan.length is not None and self.j >= self.plan.length)

    def error(self, xs: np.ndarray) -> np.ndarray:
        """``reference[j] - x_s`` (also when the plan ran out, if it has that reference); zeros without one."""
        plan = self.plan
        if plan is not None and (plan.hold or self.j < plan.reference.shape[0]):
            return plan.reference_at(self.j) - xs
        return np.zeros_like(xs)

    def check(self, state: Any, xs: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        violated, threshold = self.rule.check(state, self.j, xs, e, tau)
        return bool(violated), float(threshold)

    def evaluate(self, xs: np.ndarray, k: int) -> Plan:
        """Evaluate the controller at ``x_s`` (step or sample ``k``) and start a new interval."""
        t0 = time.perf_counter()
        try:
            plan = self.controller(xs, k)
        except SolveError as exc:
            exc.k, exc.x = k, np.array(xs)
            raise
        seconds = time.perf_counter() - t0
        if not isinstance(plan, Plan):
            raise TypeError(f"controller must return an etmpc.Plan (controller(x, k) -> Plan), got "
                            f"{type(plan).__name__} at step {k}")
        self.evaluations.append((k, plan, seconds))
        self.state = self.rule.update(xs, plan)
        self.plan, self.j = plan, 0
        return plan

    def log(self, e: np.ndarray, threshold: float, triggered: bool, xs: np.ndarray) -> np.ndarray:
        """Record the sample and return the input held from it: ``plan.input_at(j)``.

        ``e`` is what the rule saw (against the plan before an update at this
        sample); a plan with feedback gains is corrected by the error against the
        plan in force, ``reference[j] - x_s`` (zero right after an update).
        """
        plan = self.plan
        u = plan.input_at(self.j, self.error(xs) if plan.gains is not None else None)
        u = np.asarray(u, dtype=float).reshape(-1)
        self.rows.append((e, threshold, triggered, u))
        return u

    def step(self, k: int, x: np.ndarray) -> np.ndarray:
        """One step of the discrete loop: check (``tau = j dt``), evaluate if due, return ``u(k)``."""
        xs = x[self.idx]
        e, threshold, trigger = self.error(xs), float("nan"), self.due
        if not trigger:
            trigger, threshold = self.check(self.state, xs, e, self.j * self.dt)
        if trigger:
            self.evaluate(xs, k)
        u = self.log(e, threshold, trigger, xs)
        self.j += 1
        return u

    @property
    def inputs(self) -> np.ndarray:
        m = self.evaluations[0][1].inputs.shape[1] if self.evaluations else 0
        return np.array([r[3] for r in self.rows]).reshape(len(self.rows), m)

    def result(self, X: np.ndarray, W: np.ndarray, t: np.ndarray, dt: float) -> ClosedLoopResult:
        """The agent's :class:`ClosedLoopResult` for the samples ``t`` (``len(t) - 1`` steps)."""
        T = len(t) - 1
        del self.rows[T:]   # a failure may leave the row of step T of the channels before it
        evals = [ev for ev in self.evaluations if ev[0] < T]
        costs = np.full(T, np.nan)
        for k, plan, _ in evals:
            costs[k] = np.nan if plan.cost is None else plan.cost
        return ClosedLoopResult(
            x=X[:, self.idx], u=self.inputs, w=W[:, self.idx],
            errors=np.array([r[0] for r in self.rows]).reshape(T, self.idx.size),
            thresholds=np.array([r[1] for r in self.rows], dtype=float).reshape(T),
            triggered=np.array([r[2] for r in self.rows], dtype=bool).reshape(T),
            n_evaluations=len(evals), controller_time=float(sum(ev[2] for ev in evals)), costs=costs,
            rule=rule_name(self.rule), plans=tuple(ev[1] for ev in evals),
            evaluation_times=tuple(ev[2] for ev in evals), t=t, dt=dt,
            statuses=tuple(getattr(ev[1], "status", None) for ev in evals),
        )


def _seeded(disturbance: Disturbance | None, seed: int | None) -> np.random.Generator:
    check_callable("disturbance", disturbance, required=False)
    if disturbance is not None and seed is None:
        raise ValueError("pass seed= with a disturbance: runs must be reproducible")
    return np.random.default_rng(seed)


def _run(plant, channels: list[_Channel], x0: np.ndarray, steps, disturbance: Disturbance | None,
         seed: int | None, finish: Callable[[np.ndarray, np.ndarray], Any],
         on_step: Callable[[int], None] | None = None):
    """The loop: ``x(k+1) = plant(x(k), u(k)) + w(k)``; returns ``finish(X, W)``.

    ``on_step(k)`` is called after the inputs of step ``k`` are known (the
    agents' broadcasts). On a failure the partial result is ``finish`` of what
    was computed.
    """
    check_callable("plant", plant)
    steps = positive_int("steps", steps)
    rng = _seeded(disturbance, seed)
    n = x0.size
    covered = sorted(int(i) for c in channels for i in c.idx)
    if covered != list(range(n)):
        raise ValueError(f"the agents' states must partition the {n} state indices, got {covered}")
    X = np.empty((steps + 1, n))
    X[0] = x0
    W = np.zeros((steps, n))
    for k in range(steps):
        try:
            _step(plant, channels, X, W, k, disturbance, rng, on_step)
        except Exception as exc:   # any failure: re-raised as it is, with what was computed attached
            attach_partial(exc, lambda k=k: finish(X[: k + 1], W[:k]), f"step {k} of the closed loop")
            raise
        if not np.all(np.isfinite(X[k + 1])):
            raise NonFiniteStateError(f"state became non-finite at step {k + 1}: {X[k + 1]}", k=k + 1,
                                      x=X[k + 1].copy(), partial=finish(X[: k + 2], W[: k + 1]))
    return finish(X, W)


def _step(plant, channels: list[_Channel], X: np.ndarray, W: np.ndarray, k: int, disturbance: Disturbance | None,
          rng: np.random.Generator, on_step: Callable[[int], None] | None) -> None:
    """Step ``k`` of :func:`_run`: the channels' inputs, the broadcasts, ``w(k)`` and ``X[k + 1]``."""
    x = X[k]
    u = np.concatenate([c.step(k, x) for c in channels])
    if on_step is not None:
        on_step(k)
    if disturbance is not None:
        W[k] = checked_state("disturbance", disturbance(rng, k, x), X.shape[1])
    X[k + 1] = checked_state("plant", plant(x, u), X.shape[1]) + W[k]


def _times(X: np.ndarray, dt: float) -> np.ndarray:
    return np.arange(X.shape[0]) * dt


def simulate(
    plant: Callable[[np.ndarray, np.ndarray], np.ndarray],
    controller: Controller,
    rule: TriggerRule,
    x0,
    steps: int,
    *,
    disturbance: Disturbance | None = None,
    seed: int | None = None,
    dt: float = 1.0,
) -> ClosedLoopResult:
    """Run the closed loop ``x(k+1) = plant(x(k), u(k)) + w(k)`` for ``steps`` steps.

    Parameters
    ----------
    plant : callable
        ``plant(x, u) -> x_next`` (nominal model); its output must have ``n``
        entries (checked before ``w`` is added).
    controller : callable
        ``controller(x, k) -> Plan``.
    rule : TriggerRule
        See :mod:`etmpc.triggering`; ``rule.check`` gets ``tau = j dt``.
    x0 : (n,) array_like
        Initial state (finite).
    steps : int
        Number of steps ``T``.
    disturbance : callable, optional
        ``disturbance(rng, k, x) -> w`` with ``rng = np.random.default_rng(seed)``.
    seed : int, optional
        Seed of the disturbance generator; required when ``disturbance`` is given
        (runs are deterministic).
    dt : float
        Sampling period: the result's time axis is ``t = k dt`` (finite, > 0).

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    SolveError
        From the controller at step ``k``, with ``k``, ``x`` and ``partial`` set.
    Exception
        Any other exception raised inside the loop at step ``k`` is raised again
        unchanged in type, with ``partial`` (steps ``0..k-1``) and a note.
    NonFiniteStateError
        If the state becomes non-finite (a ``FloatingPointError``), with ``partial``.
    TypeError
        For a non-callable plant or controller, a rule that does not follow
        :class:`~etmpc.triggering.TriggerRule`, or a controller that does not return a Plan.

    Examples
    --------
    >>> from etmpc import PeriodicTrigger, state_feedback
    >>> res = simulate(lambda x, u: 0.5 * x + u, state_feedback([[0.1]]), PeriodicTrigger(2), [1.0], 4, dt=0.1)
    >>> np.allclose(res.t, [0.0, 0.1, 0.2, 0.3, 0.4]), res.trigger_instants.tolist()
    (True, [0, 2])
    """
    x0 = as_vector("x0", x0)
    dt = positive_scalar("dt", dt)
    channel = _Channel(controller, rule, range(x0.size), dt)
    return _run(plant, [channel], x0, steps, disturbance, seed,
                lambda X, W: channel.result(X, W, _times(X, dt), dt))


def simulate_decentralized(plant: Callable[[np.ndarray, np.ndarray], np.ndarray], agents: "list[Agent]", x0,
                           steps: int, *, disturbance: Disturbance | None = None, seed: int | None = None,
                           dt: float = 1.0) -> DecentralizedResult:
    """The same loop for ``M`` agents, each with its own controller and rule (Section 3.4).

    At every step each agent measures its own ``x_s``, checks its own rule on
    ``e_s = x^_s - x_s`` (3.34) and re-solves its own OCP when violated; the
    inputs are concatenated in agent order and applied to the coupled
    ``plant(x, u)`` (3.32). Arguments and errors as in :func:`simulate`; the
    partial result of a failure is a :class:`DecentralizedResult`.
    """
    if not agents:
        raise ValueError("agents must be a non-empty list of Agent")
    for i, a in enumerate(agents):
        if not isinstance(a, Agent):
            raise TypeError(f"agents[{i}] must be an etmpc.Agent(controller, rule, states), got {type(a).__name__}")
    x0 = as_vector("x0", x0)
    dt = positive_scalar("dt", dt)
    channels = [_Channel(a.controller, a.rule, a.states, dt) for a in agents]

    def finish(X, W):
        t = _times(X, dt)
        results = tuple(c.result(X, W, t, dt) for c in channels)
        return DecentralizedResult(x=X, u=np.hstack([r.u for r in results]), w=W, agents=results, t=t, dt=dt)

    return _run(plant, channels, x0, steps, disturbance, seed, finish)
