"""Checks of Chapter 3's bounds along computed runs (Lemma 1, (3.11), Lemma 3).

Each function takes a :class:`~etmpc.simulate.ClosedLoopResult` and the
constants, and returns the margins at every step where the bound applies, so a
notebook can print the worst one. A negative margin means the bound was violated.

A bound indexed by ``j = k - k_i`` (the steps since the last evaluation) is only
exercised at the ``j`` that occur: a run that re-solves at every step has only
``j = 1``, where Lemma 1 reads ``e <= gamma`` and cannot fail. Each
:class:`BoundCheck` therefore records the ``j`` of its steps
(:attr:`BoundCheck.j_values`, :attr:`BoundCheck.j_counts`), and
:func:`check_lemma1_open_loop` applies a plan open loop for ``J`` steps, so
that ``j = 1..J`` are all checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .._validation import (as_array, as_matrix, as_vector, check_callable, check_choice, positive_int,
                           positive_scalar)
from ..theory.ch03 import prediction_error_bound

if TYPE_CHECKING:  # results come from the loop above; only their attributes are used
    from ..simulate.result import ClosedLoopResult

__all__ = ["BoundCheck", "check_feasibility_bound", "check_lemma1", "check_lemma1_open_loop", "check_lemma3"]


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
    j_values : (p,) int ndarray or None
        The steps ``j = k - k_i`` since the last evaluation at each checked
        step (``None`` where not recorded).
    """

    k: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    rtol: float = 1e-6
    j_values: np.ndarray | None = None

    def __post_init__(self) -> None:
        k = _steps_array("k", self.k)
        value, bound = (as_array(nm, v, 1, allow_empty=True, finite=False)
                        for nm, v in (("value", self.value), ("bound", self.bound)))
        if not (value.shape == bound.shape == k.shape):
            raise ValueError(f"k, value and bound must have one length, got {k.shape}, {value.shape}, {bound.shape}")
        j = None if self.j_values is None else _steps_array("j_values", self.j_values)
        if j is not None and j.shape != k.shape:
            raise ValueError(f"j_values must have the length of k, got {j.shape} and {k.shape}")
        for name, arr in (("k", k), ("value", value), ("bound", bound),
                          ("rtol", positive_scalar("rtol", self.rtol)), ("j_values", j)):
            object.__setattr__(self, name, arr)

    @property
    def j_counts(self) -> dict[int, int]:
        """How many checked steps had each ``j`` (``{}`` if ``j_values`` was not recorded).

        ``{1: p}`` means the bound was only exercised one step after an evaluation.
        """
        if self.j_values is None:
            return {}
        js, counts = np.unique(self.j_values, return_counts=True)
        return {int(j): int(c) for j, c in zip(js, counts)}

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


def _steps_array(name: str, value) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1 or not (arr.size == 0 or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must be a 1-D array of integer steps, got {arr.dtype} of shape {arr.shape}")
    return arr.astype(int)


def _steps(result: ClosedLoopResult):
    j = result.steps_since_update
    ks = np.arange(1, result.steps)
    return ks, j[1:]


def _lemma1(k: np.ndarray, j: np.ndarray, errors: np.ndarray, L_f: float, gamma: float) -> BoundCheck:
    bound = np.array([prediction_error_bound(L_f, int(jj), gamma) for jj in j])
    return BoundCheck(k=k, value=errors, bound=bound, j_values=j)


def check_lemma1(result: ClosedLoopResult, L_f: float, gamma: float, *, min_j: int = 1) -> BoundCheck:
    """Lemma 1: ``||x^(k_i+j | k_i) - x_{k_i+j}|| <= (L_f^j - 1)/(L_f - 1) gamma`` at every step.

    ``j = k - k_i`` steps after the last evaluation ``k_i``; the bound is
    :func:`~etmpc.theory.prediction_error_bound` (``L_f > 0``, ``gamma >= 0``).
    At ``j = 1`` the bound is ``gamma`` whatever ``L_f``: only ``j >= 2`` tests
    ``L_f``. ``min_j`` keeps the steps with ``j >= min_j`` (``min_j=2``: the
    steps where ``L_f`` enters); :attr:`BoundCheck.j_counts` says which ``j``
    occurred.
    """
    L_f, gamma = positive_scalar("L_f", L_f), positive_scalar("gamma", gamma, allow_zero=True)
    ks, js = _steps(result)
    keep = js >= positive_int("min_j", min_j)
    return _lemma1(ks[keep], js[keep], result.error_norms[ks[keep]], L_f, gamma)


def check_lemma1_open_loop(f: Callable[[np.ndarray, np.ndarray], np.ndarray], x0: np.ndarray, inputs: np.ndarray,
                           L_f: float, gamma: float, disturbance, *, seed: int | None = None) -> BoundCheck:
    """Lemma 1 along one open-loop interval of ``J = len(inputs)`` steps, ``j = 1..J``.

    From ``x0 = x_{k_i}`` the plan's inputs ``u_0..u_{J-1}`` are applied to the
    nominal model, ``x^(j+1) = f(x^(j), u_j)`` (the prediction), and to the
    disturbed plant, ``x_{j+1} = f(x_j, u_j) + w_j`` with ``||w_j|| <= gamma``;
    the check compares ``||x^(j) - x_j||`` with ``(L_f^j - 1)/(L_f - 1) gamma``
    (:func:`~etmpc.theory.prediction_error_bound`) for ``j = 1..J``. Unlike a
    closed-loop run that re-solves at every step, every ``j`` up to ``J``
    occurs, so an ``L_f`` below the Lipschitz constant of ``f`` on the states
    visited can show as a violation.

    Parameters
    ----------
    f : callable
        Nominal model ``f(x, u)`` (numpy).
    x0 : (n,) array
    inputs : (J, m) array
        The plan, e.g. ``mpc.solve(x0).inputs`` (or its first ``J`` rows).
    L_f, gamma : float
        ``L_f > 0``, ``gamma >= 0``.
    disturbance : (J, n) array or callable
        The ``w_j``, or ``disturbance(rng, j, x) -> w`` as for
        :func:`etmpc.simulate` (then ``seed`` is required).
    seed : int, optional

    Returns
    -------
    BoundCheck
        ``k = j_values = 1..J``.

    Raises
    ------
    ValueError
        If some ``||w_j|| > gamma`` (Lemma 1 assumes ``||w|| <= gamma``).
    """
    check_callable("f", f)
    L_f, gamma = positive_scalar("L_f", L_f), positive_scalar("gamma", gamma, allow_zero=True)
    x = as_vector("x0", x0)
    U = as_matrix("inputs", inputs)
    rng = None
    if callable(disturbance):
        if seed is None:
            raise ValueError("pass seed= with a disturbance function: the check must be reproducible")
        rng = np.random.default_rng(seed)
    else:
        W = as_matrix("disturbance", disturbance, (U.shape[0], x.size))
    xhat, errors = x.copy(), []
    for j, u in enumerate(U):
        w = as_vector("disturbance", disturbance(rng, j, x), x.size) if rng is not None else W[j]
        if np.linalg.norm(w) > gamma * (1 + 1e-12):
            raise ValueError(f"||w_{j}|| = {np.linalg.norm(w):.6g} > gamma = {gamma:.6g}: Lemma 1 does not apply")
        xhat = as_vector("f(x, u)", f(xhat, u), x.size)
        x = as_vector("f(x, u)", f(x, u), x.size) + w
        errors.append(float(np.linalg.norm(xhat - x)))
    j = np.arange(1, U.shape[0] + 1)
    return _lemma1(j, j, np.array(errors), L_f, gamma)


def check_feasibility_bound(result: ClosedLoopResult, bounds: Sequence[float]) -> BoundCheck:
    """(3.11): ``e(k_i+j | k_i) <= bounds[j-1]`` (``m = j - 1``) at every step with ``j <= N``.

    ``bounds`` are the ``N`` values of :func:`~etmpc.theory.feasibility_error_bound`
    for ``m = 0..N-1``.
    """
    bounds = as_vector("bounds", bounds)
    ks, js = _steps(result)
    keep = js <= len(bounds)
    ks, js = ks[keep], js[keep]
    return BoundCheck(k=ks, value=result.error_norms[ks], bound=np.array([bounds[j - 1] for j in js]), j_values=js)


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
    return BoundCheck(k=ks, value=np.array(values), bound=np.array(bounds), j_values=js)
