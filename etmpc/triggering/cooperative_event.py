"""The event rule (4.24a)-(4.24b) of Chapter 4 for one cooperating agent, with the delay case (4.25)-(4.29).

After an instant ``k - 1`` (the OCP solved with the neighbours' states
``w_{k-1}`` held, (4.7)) the rule is checked at every step ``k + t``: it reads the
neighbours' states available to the agent at that step (``sense(k + t)``:
``w_{k+t}`` without delay, ``w_{k+t-Delta}`` with one), forms the error (4.11)
``e_w = ||w_{k+t} - w_{k-1}||`` and triggers a new solve when (4.24a) or (4.24b)
fails (:func:`etmpc.theory.ch04.event_margins`). See :mod:`etmpc.theory.ch04` for
the two forms of the bound (``"corrected"``, ``"printed"``) and for ``gamma``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .._validation import check_callable, check_choice, positive_scalar, scalar_in
from ..control.cooperative_ch04 import HeldNeighbourNMPC
from ..theory.ch04 import event_margins
from .base import not_nan

__all__ = ["CooperativeEventTrigger", "EventCheck"]


@dataclass(frozen=True)
class EventCheck:
    """One check of (4.24a)-(4.24b).

    Attributes
    ----------
    k : int
        The step ``k + t`` checked.
    instant : int
        The instant ``k - 1`` of the plan in force.
    t : int
    e_w : float
        ``||w(sensed) - w_{k-1}||`` ((4.11), or ``e_wd`` with delays).
    coupling : float
        The coupling term of the bound at ``t`` (see :class:`CooperativeEventTrigger`).
    margin_a, margin_b : float
        Of (4.24a) and (4.24b) (``inf`` where void); negative: triggered.
    """

    k: int
    instant: int
    t: int
    e_w: float
    coupling: float
    margin_a: float
    margin_b: float


class _Interval:
    """The rule's memory over one interval (internal)."""

    def __init__(self, k0: int, w0: np.ndarray, states: np.ndarray, x0: np.ndarray) -> None:
        self.k0, self.w0, self.states = k0, w0, states
        self.xs = [x0]
        self.before: float | None = None


@dataclass(frozen=True)
class CooperativeEventTrigger:
    """Event-triggered rule (4.24a)-(4.24b) of agent ``i``.

    Parameters
    ----------
    mpc : HeldNeighbourNMPC
        The agent's OCP; its :attr:`~HeldNeighbourNMPC.last` solve is read at each instant.
    L_qw : float
        Assumption 9's constant (:func:`etmpc.theory.ch04.coupling_lipschitz_w`).
    sigma : float
        In ``(0, 1)``.
    r : callable
        ``r(x~)`` on the deviation from the target (``r^i(||x~||)`` of Assumption 8).
    sense : callable
        ``sense(k) -> w``: the stacked neighbour states available to the agent at step ``k``
        (the same information its OCP reads).
    form : {"corrected", "printed"}
        The bound (4.10) re-derived (``N - t - 1``, ``r`` at ``x_{k-1} .. x_{k+t-1}``) or as printed
        (``N - t - 2``, ``x_k .. x_{k+t}``).
    bound : {"lipschitz", "exact"}
        The coupling term: ``(N - t - c) L_qw e_w`` (as (4.16)), or the exact difference
        ``sum_{l=t+1}^{N-1} [Q(x^(k-1+l), w_sensed) - Q(x^(k-1+l), w_{k-1})]`` along the plan
        (the step of (4.16) before the Lipschitz bound; a sufficient condition too, never larger).
    gamma : float
        ``gamma`` of (4.25): the coupling term gets ``(N - t - c) L_qw 2 gamma`` more ((4.28)-(4.29));
        0 without delays.
    name : str

    Attributes
    ----------
    checks : list of EventCheck
        Every check, in order (filled by the run).
    """

    mpc: HeldNeighbourNMPC
    L_qw: float
    sigma: float
    r: Callable[[np.ndarray], float]
    sense: Callable[[int], np.ndarray]
    form: str = "corrected"
    bound: str = "lipschitz"
    gamma: float = 0.0
    name: str = "event-triggered (4.24)"
    checks: list = field(default_factory=list, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.mpc, HeldNeighbourNMPC):
            raise TypeError(f"mpc must be a HeldNeighbourNMPC, got {type(self.mpc).__name__}")
        object.__setattr__(self, "L_qw", positive_scalar("L_qw", self.L_qw, allow_zero=True))
        object.__setattr__(self, "sigma", scalar_in("sigma", self.sigma, 0.0, 1.0, open_low=True, open_high=True,
                                                    why=" (the rule (4.24) needs 0 < sigma < 1)"))
        check_callable("r", self.r)
        check_callable("sense", self.sense)
        check_choice("form", self.form, ("corrected", "printed"))
        check_choice("bound", self.bound, ("lipschitz", "exact"))
        object.__setattr__(self, "gamma", positive_scalar("gamma", self.gamma, allow_zero=True))

    def update(self, x_i: np.ndarray, plan: Any) -> _Interval:
        last = self.mpc.last
        if last is None:
            raise RuntimeError("the agent's OCP has not been solved yet (the rule reads its latest solve)")
        return _Interval(last.k, last.w.reshape(-1).copy(), last.states, np.array(x_i, float))

    def coupling_term(self, memory: _Interval, t: int, w_now: np.ndarray) -> tuple[float, float]:
        """``(e_w, coupling term)`` at ``t`` for the sensed ``w_now``."""
        c = 1 if self.form == "corrected" else 2
        factor = self.mpc.N - t - c
        e = float(np.linalg.norm(w_now - memory.w0))
        if self.bound == "lipschitz":
            term = factor * self.L_qw * (e + 2.0 * self.gamma)
        else:
            term = sum(self.mpc.coupling(memory.states[l], w_now) - self.mpc.coupling(memory.states[l], memory.w0)
                       for l in range(t + 1, self.mpc.N))
            term += factor * self.L_qw * 2.0 * self.gamma
        return e, float(term)

    def check(self, state: _Interval, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        t = j - 1
        state.xs.append(np.array(x, float))
        k = state.k0 + j
        w_now = np.asarray(self.sense(k), dtype=float).reshape(-1)
        if w_now.shape != state.w0.shape:
            raise ValueError(f"sense({k}) returned {w_now.size} entries, the OCP holds {state.w0.size}")
        xs = state.xs[0:t + 1] if self.form == "corrected" else state.xs[1:t + 2]
        r_values = [float(self.r(xv - self.mpc.target)) for xv in xs]
        e_w, term = self.coupling_term(state, t, w_now)
        not_nan(self, "the coupling term", term, j)
        a, b = event_margins(t, self.mpc.N, self.sigma, term, state.before, r_values)
        a, b = not_nan(self, "the margin of (4.24a)", a, j), not_nan(self, "the margin of (4.24b)", b, j)
        state.before = term
        self.checks.append(EventCheck(k, state.k0, t, e_w, term, a, b))
        return bool(a < 0 or b < 0), a
