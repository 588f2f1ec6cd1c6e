"""A sample-and-hold loop for a continuous-time plant, with dense event location (Chapters 6-7).

The plant ``xdot = f(x, u) + w`` (6.3) is integrated with :func:`scipy.integrate.solve_ivp`.
The controller is the discrete one of the other loops, ``controller(x, k) -> Plan``,
read on a grid of period ``beta``:

* **inputs**: after an update at ``t_i`` the plan's inputs are held piecewise
  constant, ``u(t) = plan.input_at(j)`` on ``[t_i + j beta, t_i + (j+1) beta)``
  (the ``u*(t; x(t_i))`` of (6.6) and (7.11) on the grid its OCP was discretised on);
* **reference** (the prediction ``x^(t, u*, x(t_i))`` of (6.11)): between grid
  points it is dense. For a plan that is not held it is the nominal flow
  ``r' = f(r, u)`` (no ``w``) from the plan's own ``reference[j]`` at each grid
  point, so that at the grid points ``e`` is the discrete loop's
  ``reference[j] - x`` and in between it follows the nominal model; a held plan
  (``u = K x(t_i)``, Chapter 2) keeps its reference constant, ``e(t) = x(t_i) - x(t)``;
* **when the rule is checked**: never on ``[t_i, t_i + beta)``, so that every
  update time is a *proper recalculation time*, ``beta <= t_{i+1} - t_i``
  (Assumption 16 of Chapter 6, Assumption 20 of Chapter 7; ``beta`` is "the
  smallest triggering period" of Section 7.4); from ``t_i + beta`` on,
  at every grid point and densely in between. The first time the rule is
  violated is located to within ``event_tol`` (the violation is bracketed on the
  solver's steps and ``probes`` equispaced points per period, then bisected on the
  rule's verdict along the dense output), and the OCP is solved again there;
* **so the update times are not multiples of beta** when the rule is continuous
  (the relative error (2.16), a rule of the form (6.19)): the new plan's grid
  starts at the event time. Rules in steps (periodic, self-triggered, (2.32),
  (3.29)) change their verdict only at grid points and so update on the grid,
  ``t_i + j beta``; a self-trigger whose time ``t_{i+1}`` solves (7.23) is used
  through :class:`~etmpc.triggering.SelfTrigger` as ``floor((t_{i+1} - t_i) / beta)``
  periods, on the safe side;
* **rule calls**: ``check(state, j, x, e, tau)`` with ``j = floor(tau / beta)``
  and ``tau = t - t_i``. At each grid point the rule is called once on its own
  memory (which thus advances once per ``j``, as in the discrete loop); every
  trial call between grid points gets a copy of the memory from before that grid
  point's call, so a rule with memory ((3.29)) is not disturbed by the search.

**The result** is a :class:`~etmpc.simulate.ClosedLoopResult` sampled at the grid
points and the event times (and at ``T``): ``t`` is not uniform, ``x[k]`` is
the state at ``t[k]``, ``u[k]`` and ``w[k]`` are held on ``[t[k], t[k+1])``,
``errors[k]``/``thresholds[k]`` are what the rule saw at ``t[k]`` (before an
update there; ``nan`` thresholds where it was not checked), ``triggered[k]``
marks the updates, and ``dt = beta``. The controller is called with ``k`` the
sample index (its time is ``t[k]``).

**Disturbances** ``disturbance(rng, t, x) -> w`` are drawn at the start of each
sample interval and held over it, so the ODE stays smooth for the solver's error
control; the run is reproducible from ``seed``. Failures keep what was computed,
as in :func:`~etmpc.simulate.simulate`: ``SolveError`` and
:class:`~etmpc.errors.NonFiniteStateError` (a non-finite state, disturbance or
value of ``f``, checked inside the right-hand side; a failed integration; more
than ``max_f_evals`` evaluations of ``f`` in one integration) carry ``k``, ``x``
and ``partial``; any other exception raised inside the loop is raised again, of
its own type, with ``partial`` and a note.
"""

from __future__ import annotations

import copy
from typing import Any, Callable

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import as_vector, check_callable, check_choice, positive_int, positive_scalar
from ..control.base import Controller
from ..errors import NonFiniteStateError, attach_partial
from ..triggering.base import TriggerRule
from .discrete import _Channel, _seeded, checked_state
from .result import ClosedLoopResult

__all__ = ["simulate_continuous"]

_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

_MAX_BISECTIONS = 2200
"""More halvings than there are doubles between two ends (a guard: bisection stops at float resolution)."""


class _Stop(Exception):
    """Raised inside the right-hand side to stop :func:`scipy.integrate.solve_ivp` (internal)."""

    def __init__(self, t: float, y: np.ndarray, why: str):
        super().__init__(why)
        self.t, self.y, self.why = t, y, why


class _SampleAndHold:
    """The loop's state (internal): samples so far, the last update time, the rule's memory."""

    def __init__(self, f, channel: _Channel, x0: np.ndarray, T: float, beta: float, disturbance, rng,
                 event_tol: float, probes: int, ivp: dict, max_f_evals: int):
        self.f, self.ch, self.T, self.beta, self.max_f_evals = f, channel, T, beta, max_f_evals
        self.disturbance, self.rng, self.event_tol, self.probes, self.ivp = disturbance, rng, event_tol, probes, ivp
        self.n = x0.size
        self.t: list[float] = [0.0]
        self.X: list[np.ndarray] = [x0]
        self.W: list[np.ndarray] = []
        self.t_i = 0.0
        self.pre: Any = None   # the rule's memory before the check at the last grid point

    def result(self) -> ClosedLoopResult:
        W = np.array(self.W).reshape(len(self.W), self.n)
        return self.ch.result(np.array(self.X), W, np.array(self.t), self.beta)

    def run(self) -> ClosedLoopResult:
        event = None
        while self.T - self.t[-1] > 1e-12 * max(1.0, self.T):
            k, t = len(self.W), self.t[-1]
            try:
                event = self.sample(event)
            except Exception as exc:   # any failure: re-raised as it is, with the samples before it
                attach_partial(exc, self.partial, f"sample {k} (t = {t:.6g}) of the continuous loop")
                raise
        return self.result()

    def partial(self) -> ClosedLoopResult:
        """The samples before a failure: the intervals that were integrated (a ``w`` drawn for the
        failing interval is dropped; the channel drops its row)."""
        del self.W[len(self.X) - 1:]
        return self.result()

    def sample(self, event):
        """One sample: the rule (or the located event), an update if due, ``w``, and the integration."""
        k, t, x = len(self.W), self.t[-1], self.X[-1]
        e, threshold, trigger = self.decide(t, x) if event is None else (*event, True)
        if trigger:
            self.ch.evaluate(x, k)
            self.t_i = t
        u = self.ch.log(e, threshold, trigger, x[self.ch.idx])
        w = np.zeros(self.n) if self.disturbance is None else \
            checked_state("disturbance", self.disturbance(self.rng, t, x), self.n)
        if not np.all(np.isfinite(w)):
            raise NonFiniteStateError(f"the disturbance returned a non-finite value at sample {k} (t = {t:.6g}): "
                                      f"{w}", k=k, x=x, partial=self.result())
        self.W.append(w)
        return self.advance(t, x, u, w)

    def decide(self, t: float, x: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """At a grid point (or ``t = 0``): forced update, or the rule's committed check."""
        e = self.ch.error(x)
        if self.ch.due:
            return e, float("nan"), True
        self.pre = copy.deepcopy(self.ch.state)
        violated, threshold = self.ch.check(self.ch.state, x, e, t - self.t_i)
        return e, threshold, violated

    def trial(self, x: np.ndarray, r: np.ndarray, s: float) -> tuple[bool, float]:
        """The rule at time ``s`` inside the current period, on a copy of its memory."""
        return self.ch.check(copy.deepcopy(self.pre), x, r - x, s - self.t_i)

    def integrate(self, x, r, u, w, flow: bool, t0: float, t1: float, dense: bool):
        """``solve_ivp`` of state and reference on ``[t0, t1]``. A non-finite state or value of ``f`` (checked
        at every evaluation), a failed solver, or more than ``max_f_evals`` evaluations raise
        ``NonFiniteStateError``."""
        n, f, evals = self.n, self.f, [0]

        def rhs(t, y):
            evals[0] += 1
            if evals[0] > self.max_f_evals:
                raise _Stop(t, y, f"more than max_f_evals = {self.max_f_evals} evaluations of f on "
                                  f"[{t0:.6g}, {t1:.6g}] (a stiff or fast plant: try method='Radau', 'BDF' or "
                                  "'LSODA', a smaller beta, or a larger max_f_evals)")
            if not np.all(np.isfinite(y)):
                raise _Stop(t, y, "the state became non-finite")
            dx = checked_state("f", f(y[:n], u), n) + w
            dr = checked_state("f", f(y[n:], u), n) if flow else np.zeros(n)
            out = np.concatenate([dx, dr])
            if not np.all(np.isfinite(out)):
                raise _Stop(t, y, f"f returned a non-finite value at a finite state (f = {out[:n]}, "
                                  f"reference flow {out[n:]})")
            return out

        try:
            sol = solve_ivp(rhs, (t0, t1), np.concatenate([x, r]), dense_output=dense, **self.ivp)
        except _Stop as stop:
            self.fail(stop.t, stop.y[:n], stop.why)
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            self.fail(float(sol.t[-1]), sol.y[:n, -1], f"the state became non-finite or the integration failed; "
                      f"solver: {sol.message}")
        return sol

    def fail(self, t: float, x: np.ndarray, why: str):
        """Raise ``NonFiniteStateError`` at ``(t, x)``, the new last sample of the partial result."""
        k = len(self.X)
        self.t.append(float(t))
        self.X.append(np.array(x, dtype=float))
        raise NonFiniteStateError(f"integration stopped at sample {k} (t = {t:.6g}): {why}", k=k,
                                  x=self.X[-1], partial=self.result())

    def advance(self, t: float, x: np.ndarray, u: np.ndarray, w: np.ndarray):
        """Integrate to the next grid point or the first violation; return ``(e, threshold)`` at an event."""
        plan, j = self.ch.plan, self.ch.j
        t_end = min(self.t_i + (j + 1) * self.beta, self.T)
        if not t_end > t:
            raise ValueError(f"beta = {self.beta:g} is below the float resolution at t = {t:.17g} "
                             f"(spacing {np.spacing(t):.3g}): the loop cannot advance; use a larger beta")
        flow = not plan.hold
        r = plan.reference_at(j) if (plan.hold or j < plan.reference.shape[0]) else x
        checked = j >= 1   # no check on [t_i, t_i + beta): proper recalculation times
        sol = self.integrate(x, r, u, w, flow, t, t_end, dense=checked)
        t_event = self.locate(sol, t, t_end) if checked else None
        if t_event is not None:
            sol = self.integrate(x, r, u, w, flow, t, t_event, dense=False)
        y = sol.y[:, -1]
        self.t.append(t_end if t_event is None else t_event)
        self.X.append(y[: self.n].copy())
        if t_event is None:
            self.ch.j += 1
            return None
        e = y[self.n:] - y[: self.n]
        return e, self.trial(y[: self.n], y[self.n:], t_event)[1]

    def locate(self, sol, a: float, b: float) -> float | None:
        """First time in ``(a, b)`` where the rule is violated, to within ``event_tol`` (the later end).

        The bisection stops at ``event_tol`` or at float resolution (no double
        strictly between the ends), whichever comes first, and after at most
        ``_MAX_BISECTIONS`` halvings."""
        n = self.n

        def violated(s: float) -> bool:
            y = sol.sol(s)
            return self.trial(y[:n], y[n:], s)[0]

        probes = np.unique(np.concatenate([sol.t, np.linspace(a, b, self.probes + 1)]))
        lo = a
        for s in probes[(probes > a) & (probes < b)]:
            if violated(s):
                hi = float(s)
                break
            lo = float(s)
        else:
            return None
        for _ in range(_MAX_BISECTIONS):
            mid = 0.5 * (lo + hi)
            if hi - lo <= self.event_tol or not lo < mid < hi:   # to event_tol, or no double in between
                break
            if violated(mid):
                hi = mid
            else:
                lo = mid
        return hi


def simulate_continuous(
    f: Callable[[np.ndarray, np.ndarray], np.ndarray],
    controller: Controller,
    rule: TriggerRule,
    x0,
    T: float,
    *,
    beta: float,
    disturbance: Callable[[np.random.Generator, float, np.ndarray], np.ndarray] | None = None,
    seed: int | None = None,
    event_tol: float = 1e-6,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "RK45",
    probes: int = 16,
    max_f_evals: int = 1_000_000,
) -> ClosedLoopResult:
    """Sample-and-hold closed loop of ``xdot = f(x, u) + w`` on ``[0, T]`` (Chapters 6-7).

    See the module docstring for how inputs, reference, rule checks and the
    result's samples are laid out.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> xdot``, the nominal vector field (6.1); its output must have
        ``n`` entries.
    controller : callable
        ``controller(x, k) -> Plan``; the plan's inputs are held on a grid of period ``beta``.
    rule : TriggerRule
        See :mod:`etmpc.triggering`; ``check`` gets ``j = floor(tau / beta)`` and ``tau = t - t_i``.
    x0 : (n,) array_like
        Initial state (finite).
    T : float
        Final time (> 0).
    beta : float
        The grid period, the smallest time between updates (Assumptions 16, 20).
    disturbance : callable, optional
        ``disturbance(rng, t, x) -> w``, held over each sample interval.
    seed : int, optional
        Seed of the disturbance generator; required with ``disturbance``.
    event_tol : float
        Width to which the first violation of the rule is located; below the
        float resolution at ``t`` (``np.spacing(t)``) it is located to that
        resolution instead.
    rtol, atol : float
        Tolerances of :func:`scipy.integrate.solve_ivp`.
    method : str
        Integrator of :func:`scipy.integrate.solve_ivp`.
    probes : int
        Equispaced points per period at which the rule is probed (besides the
        solver's steps) before bisection; a violation shorter than their spacing
        may be missed.
    max_f_evals : int
        Evaluations of ``f`` allowed in one integration (one sample interval,
        or the search for an event in it); beyond, ``NonFiniteStateError``
        (the integration failed) with the partial result, so that a stiff or
        very long interval cannot keep the loop busy for ever.

    Returns
    -------
    ClosedLoopResult
        With ``t`` at the grid points, the event times and ``T``, and ``dt = beta``.

    Raises
    ------
    NonFiniteStateError
        A non-finite state, disturbance or value of ``f`` (checked at every
        evaluation of ``f``), a failed integration, or more than
        ``max_f_evals`` evaluations; with ``k``, ``x`` and ``partial``.
    SolveError
        From the controller at sample ``k``, with ``k``, ``x`` and ``partial``.
    ValueError
        ``beta`` below the float resolution at the current time (the loop
        cannot advance), besides the bad arguments.
    Exception
        Anything raised inside the loop (``f`` of the wrong shape, a
        controller's or rule's error) is raised again unchanged in type, with
        ``partial`` (the samples before it) and a note.

    Examples
    --------
    Scalar ``xdot = x + u`` under ``u = -2 x(t_i)`` and the rule ``|x(t_i) - x(t)| <= 0.5 |x(t)|``:
    ``x(t_i + tau) = (2 - e^tau) x(t_i)``, so updates come every ``ln(4/3)``:

    >>> from etmpc import RelativeErrorTrigger, state_feedback
    >>> res = simulate_continuous(lambda x, u: x + u, state_feedback([[-2.0]]), RelativeErrorTrigger(0.5),
    ...                           [1.0], 1.0, beta=0.1)
    >>> np.allclose(np.diff(res.trigger_times), np.log(4 / 3), atol=1e-5)
    True
    """
    x0 = as_vector("x0", x0)
    check_callable("f", f)
    T = positive_scalar("T", T)
    beta = positive_scalar("beta", beta)
    ivp = {"rtol": positive_scalar("rtol", rtol), "atol": positive_scalar("atol", atol),
           "method": check_choice("method", method, _METHODS)}
    loop = _SampleAndHold(f, _Channel(controller, rule, range(x0.size), beta), x0, T, beta, disturbance,
                          _seeded(disturbance, seed), positive_scalar("event_tol", event_tol),
                          positive_int("probes", probes), ivp, positive_int("max_f_evals", max_f_evals))
    return loop.run()
