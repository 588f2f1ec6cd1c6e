"""The event-based parallel force/position scheme that Section 10.2 proposes (new work).

The scheme of Fig. 9-1 (:mod:`etmpc.examples.compliant`) with the position NMPC
(9.9)-(9.13) updated only at triggering instants:

* the force loop (9.2)-(9.4) runs at every step, from the measured force, as in
  Chapter 9 (its integrator must see every ``dt``), and gives ``x^*(k)``, ``u^*(k)``;
* between instants the last computed control vector runs open loop, shifted
  by (9.12)-(9.13) with the ``u^*`` of its instant (the shift
  :class:`~etmpc.control.GradientMPC` itself applies at the next update, so the
  vector the update starts from is the one that was running);
* at each step the rule (:class:`~etmpc.triggering.force_event.ErrorDecreaseTrigger`)
  sees the predicted end-point error (9.10) of the shifted vector from the
  measured state towards the current ``x^*(k)``; when it is violated the
  Newton-like update (9.11) with its Armijo search is carried out.

The loop is Chapter 9's own: :class:`~etmpc.examples.compliant.ParallelLoop` in
:func:`etmpc.simulate.simulate` with ``PeriodicTrigger(1)``; only the position
law differs (:class:`EventGradientLaw`), so every other part of the run, and its
:class:`~etmpc.examples.compliant.ForceRun`, is the Chapter 9 code.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validation import positive_scalar
from ..control import Plan
from ..control.gradient import GradientMPC
from ..triggering.base import as_rule
from .compliant import CompliantExample, ForceRun

__all__ = ["EventCompliantExample", "EventForceRun", "EventGradientLaw", "TradeoffRow", "event_example",
           "force_metrics", "tradeoff"]

OPEN_LOOP = "open loop"


class EventGradientLaw:
    """The gradient NMPC as an event-based position law ``law(x, x*, u*, p_r, k) -> Plan``.

    At the first call and whenever ``rule`` is violated: one update
    :meth:`GradientMPC.plan` (a *solve*). Otherwise the vector of the last
    update, shifted ``j = k - k_i`` times by (9.12)-(9.13) (``u^*`` of ``k_i``,
    projected on the torque box if there is one), with its prediction from the
    measured ``x`` (status ``"open loop"``).

    ``log`` keeps ``(k, solved, ||e_M||, bound)`` per call (``bound`` NaN at a solve).
    """

    def __init__(self, mpc: GradientMPC, rule: Any, dt: float):
        if not isinstance(mpc, GradientMPC):
            raise TypeError(f"mpc must be a GradientMPC, got {type(mpc).__name__}")
        self.mpc, self.rule = mpc, as_rule(rule)
        self.dt = positive_scalar("dt", dt)
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        self.state: Any = None
        self.k_i: int | None = None
        self.log: list[tuple[int, bool, float, float]] = []

    def shifted(self, j: int) -> np.ndarray:
        """The last update's vector ``v_{k_i,M}`` shifted ``j`` times (9.12)-(9.13), ``(M, m)``."""
        mpc = self.mpc
        last = mpc.history[-1]
        U = last.solution.inputs.reshape(-1).copy()
        for _ in range(min(j, mpc.M)):
            U = mpc.G @ U + mpc.F @ last.u_star
            if mpc.u_box is not None:
                U = np.clip(U, np.tile(mpc.u_box[0], mpc.M), np.tile(mpc.u_box[1], mpc.M))
        return U.reshape(mpc.M, mpc.m)

    def __call__(self, x, x_star, u_star, p_r, k: int) -> Plan:
        x_star = np.asarray(x_star, dtype=float)
        if self.state is not None:
            j = k - self.k_i
            U = self.shifted(j)
            ref = self.mpc.predict(x, U)
            e = ref[-1] - x_star
            violated, bound = self.rule.check(self.state, j, x, e, j * self.dt)
            if not violated:
                self.log.append((k, False, float(np.linalg.norm(e)), bound))
                return Plan(inputs=U, reference=ref, cost=0.5 * float(e @ e), status=OPEN_LOOP)
        plan = self.mpc.plan(x, x_star, u_star=u_star, k=k)
        self.state, self.k_i = self.rule.update(x, plan), k
        self.log.append((k, True, float(np.sqrt(2.0 * plan.cost)), float("nan")))
        return plan


@dataclass(frozen=True)
class EventCompliantExample(CompliantExample):
    """:class:`CompliantExample` whose ``"gradient"`` position law is event-based with ``rule``."""

    rule: Any = None

    def position_law(self, scheme: str, tau_max: float | None = None, **options: Any) -> Callable:
        if scheme != "gradient" or self.rule is None:
            return super().position_law(scheme, tau_max, **options)
        return EventGradientLaw(self.gradient_mpc(tau_max, **options), self.rule, self.params.dt)


def event_example(ex: CompliantExample, rule: Any) -> EventCompliantExample:
    """``ex`` with its gradient position loop under ``rule`` (a TriggerRule, see :class:`EventGradientLaw`)."""
    if not isinstance(ex, CompliantExample):
        raise TypeError(f"ex must be a CompliantExample (make_compliant()), got {type(ex).__name__}")
    fields = {f.name: getattr(ex, f.name) for f in dataclasses.fields(CompliantExample)}
    return EventCompliantExample(**fields, rule=as_rule(rule))


@dataclass(frozen=True)
class EventForceRun:
    """Force tracking of one run, and its updates (9.11).

    Attributes
    ----------
    run : ForceRun
    solves : int
        Updates (9.11) carried out (a periodic run: one per step).
    steps : int
    rms_force_error : float
        RMS of ``f_x - f_d,x`` [N] from the contact step to the end.
    overshoot : float
        ``max f_x - f_d,x`` [N] (0 if never above).
    final_force_error : float
        ``|f_x - f_d,x|`` [N] at the last step.
    contact_step : int or None
    """

    run: ForceRun
    solves: int
    steps: int
    rms_force_error: float
    overshoot: float
    final_force_error: float
    contact_step: int | None

    @property
    def saved(self) -> float:
        """Share of the steps without an update."""
        return 1.0 - self.solves / self.steps


def force_metrics(run: ForceRun, f_d: float) -> EventForceRun:
    """The force-tracking numbers of ``run`` against ``f_d`` [N] (solves: plans not run open loop)."""
    if not isinstance(run, ForceRun):
        raise TypeError(f"run must be a ForceRun, got {type(run).__name__}")
    statuses = run.result.statuses
    solves = sum(1 for s in statuses if s != OPEN_LOOP)
    c = run.contact_step
    f = run.force[:, 0]
    err = f[(c if c is not None else 0):] - float(f_d)
    return EventForceRun(run=run, solves=int(solves), steps=len(statuses),
                         rms_force_error=float(np.sqrt(np.mean(err ** 2))), overshoot=run.overshoot(f_d),
                         final_force_error=float(abs(f[-1] - f_d)), contact_step=c)


@dataclass(frozen=True)
class TradeoffRow:
    """One run of the sweep: ``rule`` is ``"periodic"`` or ``"sigma=.., threshold=.."``."""

    k_f: float
    rule: str
    sigma: float
    threshold: float
    metrics: EventForceRun


def tradeoff(ex: CompliantExample, stiffnesses, rules: dict, *, periodic: bool = True) -> tuple[TradeoffRow, ...]:
    """The periodic scheme of Chapter 9 and each event rule, for each plant stiffness ``k_f``.

    ``rules`` maps a label to an :class:`~etmpc.triggering.force_event.ErrorDecreaseTrigger`.
    Each run is nominal (no disturbance): one run per (``k_f``, rule).
    """
    f_d = float(ex.params.f_desired[0])
    rows = []
    for k_f in stiffnesses:
        k_f = positive_scalar("k_f", k_f)
        if periodic:
            rows.append(TradeoffRow(k_f, "periodic", float("nan"), float("nan"),
                                    force_metrics(ex.run("gradient", k_f=k_f), f_d)))
        for label, rule in rules.items():
            run = event_example(ex, rule).run("gradient", k_f=k_f)
            rows.append(TradeoffRow(k_f, label, float(getattr(rule, "sigma", np.nan)),
                                    float(getattr(rule, "threshold", np.nan)), force_metrics(run, f_d)))
    return tuple(rows)
