"""Checks of Chapter 3's bounds along computed runs (Lemma 1, (3.11), Lemma 3).

Each function takes a :class:`~etmpc.simulate.ClosedLoopResult` and the
constants, and returns the margins at every step where the bound applies, so a
notebook can print the worst one. A negative margin means the bound was violated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .._validation import as_array, as_vector, check_callable, check_choice, positive_scalar
from ..theory.ch03 import prediction_error_bound

if TYPE_CHECKING:  # results come from the loop above; only their attributes are used
    from ..simulate.result import ClosedLoopResult

__all__ = ["BoundCheck", "check_feasibility_bound", "check_lemma1", "check_lemma3"]


@dataclass(frozen=True)
class BoundCheck:
    """Values and bounds at the steps where a bound applies.

    Attributes
    ----------
    k : (p,) int ndarray
        Steps checked.
    value, bound : (p,) ndarray
        The quantity and its bound (``p`` may be 0: nothing to check).
    rtol : float
        Relative tolerance of :attr:`holds` (> 0).
    """

    k: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    rtol: float = 1e-6

    def __post_init__(self) -> None:
        k = np.asarray(self.k)
        if k.ndim != 1 or not (k.size == 0 or np.issubdtype(k.dtype, np.integer)):
            raise ValueError(f"k must be a 1-D array of integer steps, got {k.dtype} of shape {k.shape}")
        value, bound = (as_array(nm, v, 1, allow_empty=True, finite=False)
                        for nm, v in (("value", self.value), ("bound", self.bound)))
        if not (value.shape == bound.shape == k.shape):
            raise ValueError(f"k, value and bound must have one length, got {k.shape}, {value.shape}, {bound.shape}")
        for name, arr in (("k", k.astype(int)), ("value", value), ("bound", bound),
                          ("rtol", positive_scalar("rtol", self.rtol))):
            object.__setattr__(self, name, arr)

    @property
    def margin(self) -> np.ndarray:
        """``bound - value`` (>= 0 where the bound holds)."""
        return self.bound - self.value

    @property
    def holds(self) -> bool:
        """True if the bound holds at every checked step, up to ``rtol * max(1, |value|, |bound|)``.

        The tolerance is at the scale of an optimisation solver's (values that come
        from OCP solves are only that accurate), far above floating-point noise.
        """
        scale = np.maximum(1.0, np.maximum(np.abs(self.value), np.abs(self.bound)))
        return bool(np.all(self.margin >= -self.rtol * scale))

    @property
    def worst_ratio(self) -> float:
        """``max value / bound`` (<= 1 where the bound holds; ``nan`` if nothing checked).

        A positive value over a bound <= 0 counts as ``inf``; steps where both are
        <= 0 (``0 / 0``) are left out.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.bound > 0, self.value / self.bound, np.where(self.value > 0, np.inf, np.nan))
        return float("nan") if np.all(np.isnan(ratio)) else float(np.nanmax(ratio))


def _steps(result: ClosedLoopResult):
    j = result.steps_since_update
    ks = np.arange(1, result.steps)
    return ks, j[1:]


def check_lemma1(result: ClosedLoopResult, L_f: float, gamma: float) -> BoundCheck:
    """Lemma 1: ``||x^(k_i+j | k_i) - x_{k_i+j}|| <= (L_f^j - 1)/(L_f - 1) gamma`` at every step.

    ``j = k - k_i`` steps after the last evaluation ``k_i``; the bound is
    :func:`~etmpc.theory.prediction_error_bound` (``L_f > 0``, ``gamma >= 0``).
    """
    L_f, gamma = positive_scalar("L_f", L_f), positive_scalar("gamma", gamma, allow_zero=True)
    ks, js = _steps(result)
    bound = np.array([prediction_error_bound(L_f, int(j), gamma) for j in js])
    return BoundCheck(k=ks, value=result.error_norms[ks], bound=bound)


def check_feasibility_bound(result: ClosedLoopResult, bounds: Sequence[float]) -> BoundCheck:
    """(3.11): ``e(k_i+j | k_i) <= bounds[j-1]`` (``m = j - 1``) at every step with ``j <= N``.

    ``bounds`` are the ``N`` values of :func:`~etmpc.theory.feasibility_error_bound`
    for ``m = 0..N-1``.
    """
    bounds = as_vector("bounds", bounds)
    ks, js = _steps(result)
    keep = js <= len(bounds)
    ks, js = ks[keep], js[keep]
    return BoundCheck(k=ks, value=result.error_norms[ks], bound=np.array([bounds[j - 1] for j in js]))


def check_lemma3(result: ClosedLoopResult, optimal_cost: Callable[[np.ndarray], float], L_Z: Sequence[float],
                 stage_lower: Callable[[float], float], states: str = "predicted") -> BoundCheck:
    """Lemma 3, (3.15): ``J*_N(k_i+j) - J*_N(k_i) <= L_{Z_m} e(k_i+j|k_i) - sum_{l<=m} Lbar(||z_l||)``.

    ``m = j - 1``; ``z_l`` are the predicted states ``x^(k_i+l | k_i)`` (what the
    proof removes, ``states="predicted"``) or the measured ``x_{k_i+l}`` (as
    printed, ``states="measured"``); see
    :class:`etmpc.triggering.CostDecreaseTrigger`. ``J*_N(k_i)`` is the cost of the plan computed at ``k_i``;
    ``optimal_cost(x)`` must return ``J*_N(x)`` (a verification solve, e.g. a
    separate :class:`~etmpc.control.NonlinearMPC` instance, so that the run's warm
    start is not disturbed). ``L_Z`` lists ``L_{Z_m}``, ``m = 0..N-1``
    (:func:`~etmpc.theory.L_Z_sequence`); ``stage_lower(r)`` is ``Lbar(r)``.
    """
    check_callable("optimal_cost", optimal_cost)
    check_callable("stage_lower", stage_lower)
    L_Z = as_vector("L_Z", L_Z)
    check_choice("states", states, ("predicted", "measured"))
    ks, js = _steps(result)
    keep = js <= len(L_Z)
    ks, js = ks[keep], js[keep]
    ti = list(result.trigger_instants)
    values, bounds = [], []
    for k, j in zip(ks, js):
        k_i = k - j
        J_i = result.plans[ti.index(k_i)].cost
        m = j - 1
        values.append(optimal_cost(result.x[k]) - J_i)
        plan = result.plans[ti.index(k_i)]
        z = plan.reference if states == "predicted" else result.x[k_i:]
        lower = sum(stage_lower(float(np.linalg.norm(z[l]))) for l in range(m + 1))
        bounds.append(L_Z[m] * result.error_norms[k] - lower)
    return BoundCheck(k=ks, value=np.array(values), bound=np.array(bounds))
