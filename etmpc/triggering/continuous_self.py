"""The self-trigger (7.23) of Chapter 7 and its event-triggered counterpart, for the
sample-and-hold loop :func:`etmpc.simulate.simulate_continuous`.

Both rules compare the bound of (7.20) on the cost change with ``sigma L_Q(t)``,
``L_Q(t) = min{q_i, r_i} int_{t_i}^t ||x^(tau)||^2 dtau`` (7.17), where ``x^`` is the
nominal prediction from ``x(t_i)`` under the plan's inputs (integrated here by RK4
on a fine grid; ``L_Q`` is the cumulative trapezoid, interpolated linearly):

* :class:`ContinuousSelfTrigger` (7.21)/(7.23): the worst-case deviation
  ``gamma(s) = rate s`` (Lemma 9). At ``t_i`` the next time ``t_{i+1}`` is the
  root of (7.23) (:func:`etmpc.theory.ch07.self_trigger_time`), computed from
  ``x(t_i)`` alone; nothing is measured in between. The loop updates on the grid,
  after ``floor((t_{i+1} - t_i) / beta)`` periods (at least one: Assumption 20),
  on the safe side. If (7.23) has no root in ``(t_i, t_i + T_p]`` the fact is
  recorded and the rule falls back to ``t_i + T_p``;
* :class:`MeasuredErrorTrigger`: the same inequality with the measured error
  ``e(t) = ||x(t) - x^(t)||`` in place of ``gamma(t - t_i)`` (the step from (7.14)
  to (7.15) bounds ``||x_1 - x_2||`` by ``e(t_{i+1})``; the form of (6.19)
  without the ``mu`` terms), ``(L_F (T_p - s) + L_E) e(t) <= sigma L_Q(t)``,
  checked continuously by the loop: the event-triggered scheme, which needs the
  state between updates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .._validation import check_callable, check_sigma, positive_int, positive_scalar
from ..models.integrate import rk4
from ..theory.ch07 import SelfTriggerTime, self_trigger_time
from .base import not_nan

__all__ = ["ContinuousSelfTrigger", "MeasuredErrorTrigger", "SelfTriggerRecord", "prediction_cost"]


def prediction_cost(f: Callable, x_i, inputs, beta: float, q_min: float, substeps: int = 10
                    ) -> Callable[[float], float]:
    """``s -> L_Q(t_i + s)`` (7.17) of the nominal prediction from ``x_i`` under ``inputs`` (held on ``beta``).

    Beyond the plan (``s > len(inputs) beta``) the last value is kept.

    Examples
    --------
    ``x' = 0``: ``L_Q(s) = q ||x_i||^2 s``:

    >>> L_Q = prediction_cost(lambda x, u: 0 * x, np.array([1.0, 1.0]), np.zeros((3, 1)), 0.1, 0.5)
    >>> round(L_Q(0.2), 12)
    0.2
    """
    check_callable("f", f)
    beta = positive_scalar("beta", beta)
    q_min = positive_scalar("q_min", q_min, allow_zero=True)
    M = positive_int("substeps", substeps)
    h = beta / M
    x = np.asarray(x_i, dtype=float).reshape(-1)
    states = [x]
    step = rk4(f, h)
    for u in np.atleast_2d(np.asarray(inputs, dtype=float)):
        for _ in range(M):
            x = step(x, u)
            states.append(np.asarray(x, dtype=float).reshape(-1))
    S = np.array(states)
    sq = q_min * np.sum(S**2, axis=1)
    times = h * np.arange(S.shape[0])
    cum = np.concatenate([[0.0], np.cumsum(h * (sq[1:] + sq[:-1]) / 2)])
    return lambda s: float(np.interp(s, times, cum))


@dataclass(frozen=True)
class SelfTriggerRecord:
    """One update of :class:`ContinuousSelfTrigger`: ``x(t_i)``, the solution of (7.23), the periods held."""

    x_i: tuple
    solution: SelfTriggerTime
    periods: int


@dataclass(frozen=True)
class ContinuousSelfTrigger:
    """Self-trigger (7.23): at ``t_i`` compute ``t_{i+1}`` from ``x(t_i)`` and the plan alone.

    Parameters
    ----------
    f : callable
        The nominal vector field (7.1) (NumPy).
    beta, T_p : float
        Grid period and horizon (``T_p / beta = N`` periods in a plan).
    rate : float
        ``gamma(s) = rate s``: ``2 sqrt(2) v_bar + w_bar`` as printed (Lemma 9).
    L_F, L_E : float
        Lemma 10 and Assumption 18.
    sigma : float
        In (0, 1).
    q_min : float
        ``min{q_1, q_2, q_3, r_1, r_2}`` of (7.17).
    substeps, probes : int
        RK4 steps per period for ``L_Q``; probes of ``(0, T_p]`` for the bracket.
    records : list
        Filled by :meth:`update`, one :class:`SelfTriggerRecord` per update (the
        fallbacks are those with ``solution.fallback``).

    Examples
    --------
    >>> from etmpc.control import Plan
    >>> rule = ContinuousSelfTrigger(lambda x, u: 0 * x, 0.1, 1.0, rate=1.0, L_F=0.0, L_E=0.1,
    ...                              sigma=0.5, q_min=1.0)
    >>> plan = Plan(np.zeros((10, 1)), np.ones((11, 1)))
    >>> rule.update(np.ones(1), plan), rule.records[-1].solution.kind
    (10, 'no-root')
    """

    f: Callable
    beta: float
    T_p: float
    rate: float
    L_F: float
    L_E: float
    sigma: float
    q_min: float
    substeps: int = 5
    probes: int = 100
    name: str = "self-triggered (7.23)"
    records: list = field(default_factory=list, compare=False, repr=False)

    def __post_init__(self) -> None:
        check_callable("f", self.f)
        for key in ("beta", "T_p"):
            object.__setattr__(self, key, positive_scalar(key, getattr(self, key)))
        for key in ("rate", "L_F", "L_E", "q_min"):
            object.__setattr__(self, key, positive_scalar(key, getattr(self, key), allow_zero=True))
        object.__setattr__(self, "sigma", check_sigma(self.sigma))
        object.__setattr__(self, "substeps", positive_int("substeps", self.substeps))
        object.__setattr__(self, "probes", positive_int("probes", self.probes))

    @property
    def N(self) -> int:
        return int(round(self.T_p / self.beta))

    def solve(self, x_i, plan: Any) -> SelfTriggerTime:
        """The solution of (7.23) for the plan computed at ``x_i``."""
        L_Q = prediction_cost(self.f, x_i, plan.inputs, self.beta, self.q_min, self.substeps)
        return self_trigger_time(L_Q, self.rate, self.L_F, self.L_E, self.T_p, self.sigma, probes=self.probes)

    def update(self, x_i: np.ndarray, plan: Any) -> int:
        sol = self.solve(x_i, plan)
        periods = min(self.N, max(1, int(math.floor(sol.s / self.beta + 1e-9))))
        self.records.append(SelfTriggerRecord(tuple(float(v) for v in x_i), sol, periods))
        return periods

    def check(self, state: int, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        # x, e and tau are unused: a self-trigger needs no monitoring
        return j >= state, float("nan")

    @property
    def fallbacks(self) -> int:
        """Updates at which (7.23) had no root in ``(t_i, t_i + T_p]`` (fallback ``t_i + T_p``)."""
        return sum(r.solution.fallback for r in self.records)


@dataclass(frozen=True)
class MeasuredErrorTrigger:
    """Event rule: update when ``(L_F (T_p - s) + L_E) ||e(t)|| <= sigma L_Q(t)`` is violated.

    ``s = t - t_i``, ``e`` the loop's ``x^(t) - x(t)`` (measured continuously). The
    threshold logged is the largest admissible ``||e||``.

    Parameters
    ----------
    f, beta, T_p, L_F, L_E, sigma, q_min, substeps
        As for :class:`ContinuousSelfTrigger`.
    """

    f: Callable
    beta: float
    T_p: float
    L_F: float
    L_E: float
    sigma: float
    q_min: float
    substeps: int = 5
    name: str = "event-triggered (7.21), measured e"

    def __post_init__(self) -> None:
        check_callable("f", self.f)
        for key in ("beta", "T_p"):
            object.__setattr__(self, key, positive_scalar(key, getattr(self, key)))
        for key in ("L_F", "L_E", "q_min"):
            object.__setattr__(self, key, positive_scalar(key, getattr(self, key), allow_zero=True))
        object.__setattr__(self, "sigma", check_sigma(self.sigma))
        object.__setattr__(self, "substeps", positive_int("substeps", self.substeps))

    def update(self, x_i: np.ndarray, plan: Any) -> Callable[[float], float]:
        return prediction_cost(self.f, x_i, plan.inputs, self.beta, self.q_min, self.substeps)

    def check(self, state: Callable[[float], float], j: int, x: np.ndarray, e: np.ndarray,
              tau: float) -> tuple[bool, float]:
        gain = self.L_F * max(self.T_p - tau, 0.0) + self.L_E
        budget = not_nan(self, f"sigma L_Q(t_i + tau) at tau = {float(tau):.6g}", self.sigma * state(tau), j)
        threshold = budget / gain if gain > 0 else float("inf")
        return bool(gain * not_nan(self, "||e||", np.linalg.norm(e), j) > budget), float(threshold)
