"""What the example modules share: a :class:`Case` of a run and the closed loop that runs it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validation import positive_scalar
from ..simulate import ClosedLoopResult, simulate

__all__ = ["Case"]


@dataclass(frozen=True)
class Case:
    """One case of an example: nominal or perturbed, with or without the tightened OCP.

    Attributes
    ----------
    gamma : float or None
        The disturbance level; ``None`` is the nominal case (no disturbance, no
        seed). What ``gamma`` bounds is each example's ``disturbance(gamma)``: the
        Euclidean ``||w|| <= gamma`` of the thesis for the arm and the vehicle,
        ``|w_i| <= gamma`` for the PWA example.
    tightened : bool
        Solve the tightened OCP (``X_j = X ~ B_j`` for this ``gamma``, Section
        3.3.1), where the example has one.

    Examples
    --------
    >>> Case(), Case(1e-3).gamma
    (Case(gamma=None, tightened=False), 0.001)
    """

    gamma: float | None = None
    tightened: bool = False

    def __post_init__(self) -> None:
        if self.gamma is not None:
            object.__setattr__(self, "gamma", positive_scalar("gamma", self.gamma, allow_zero=True))
        if not isinstance(self.tightened, (bool, np.bool_)):
            raise TypeError(f"tightened must be a bool, got {self.tightened!r}")
        if self.tightened and self.gamma is None:
            raise ValueError("a tightened case needs gamma (the tightening is for ||w|| <= gamma)")

    @property
    def nominal(self) -> bool:
        """True without a disturbance."""
        return self.gamma is None


def check_case(case: Any, *, tightened: bool = True, perturbed: bool = True) -> Case:
    """``case`` if it is a :class:`Case` this example can run (``ValueError`` names what it cannot)."""
    if not isinstance(case, Case):
        raise TypeError(f"case must be an etmpc.examples.Case, got {type(case).__name__}")
    if case.tightened and not tightened:
        raise ValueError(f"{case}: this example runs the untightened OCP only")
    if not case.nominal and not perturbed:
        raise ValueError(f"{case}: this example has no external disturbance; use Case()")
    return case


def closed_loop(plant: Callable, controller: Callable, rule: Any, x0: np.ndarray, steps: int, case: Case,
                disturbance: Callable[[float], Callable], seed: int) -> ClosedLoopResult:
    """:func:`etmpc.simulate.simulate` for ``case``: ``disturbance(case.gamma)`` with ``seed`` if perturbed."""
    dist = None if case.nominal else disturbance(case.gamma)
    return simulate(plant, controller, rule, x0, steps, disturbance=dist, seed=None if case.nominal else seed)


def lipschitz_choice(which: Any, bound: Any, sampled: float) -> float:
    """The ``L_f`` a reading takes: ``"lower"``/``"upper"`` end of ``bound`` (an :class:`Interval`),
    ``"sampled"``, or a number (``ValueError`` for an infinite upper end: the rule has no finite constants)."""
    if isinstance(which, str):
        choices = {"lower": bound.lower, "upper": bound.upper, "sampled": float(sampled)}
        if which not in choices:
            raise ValueError(f"L_f must be 'lower', 'upper', 'sampled' or a number, got {which!r}")
        value = choices[which]
    else:
        value = positive_scalar("L_f", which, allow_zero=False) if np.isfinite(which) else float(which)
    if not np.isfinite(value):
        raise ValueError(f"L_f = {value}: no finite upper bound of L_f, so (3.15) and (3.29) have no finite "
                         "constants")
    return float(value)


def max_interval_of(max_interval: Any, N: int) -> int | None:
    """``delta_i <= max_interval``: ``"N - 1"`` (Section 3.2's ``1 <= delta_i <= N - 1``), ``None`` (only the
    plan's ``N`` inputs limit it) or a number of steps."""
    if isinstance(max_interval, str):
        if max_interval != "N - 1":
            raise ValueError(f"max_interval must be 'N - 1', None or an int, got {max_interval!r}")
        return max(N - 1, 1)
    return max_interval


def cost_decrease_rule(L_V: float, L_f: float, L_c: float, N: int, stage_lower: Callable[[float], float],
                       sigma: float, *, feasibility: Callable[[float], tuple] | None = None,
                       max_interval: Any = "N - 1", **options: Any):
    """(3.29a)-(3.29b) with ``L_{Z_m}`` (3.15) for this ``L_f`` and, if given, (3.11) from ``feasibility(L_f)``.

    ``max_interval`` (:func:`max_interval_of`) defaults to the thesis's
    ``delta_i <= N - 1``; ``options`` go to
    :class:`~etmpc.triggering.CostDecreaseTrigger` (``form``, ``states``, ...).
    """
    from ..theory import L_Z_sequence
    from ..triggering import CostDecreaseTrigger

    feas = None if feasibility is None else feasibility(L_f)
    return CostDecreaseTrigger(L_Z_sequence(L_V, L_f, L_c, N), stage_lower, sigma, feasibility=feas,
                               max_interval=max_interval_of(max_interval, N), **options)
