"""The triggering rule (5.27a)-(5.27c) of Chapter 5, with the validity of the correction checked.

After an update at ``k_i = k - 1`` the plan runs with its correction. At
``k_i + 1 + j`` (the thesis's ``k + j``, ``j = 0..N-1``) with
``e_j = ||x_{k+j} - x^(k+j | k-1)||`` (5.5) a new OCP is solved when any of

* (5.27a) ``C_1^j e_j <= sigma (alpha S_j + C_2^j)``,
* (5.27b) ``C_1^j e_j - sigma (alpha S_j + C_2^j) <= C_1^{j-1} e_{j-1} - sigma (alpha S_{j-1} + C_2^{j-1})``
  (``j >= 1``),
* (5.27c) ``||K*(k+j)|| e_j <= gamma^u``,
* the first-order solution keeps its active set (``check_active_set``; a
  constraint that would become active or inactive makes the gain invalid, and
  the change is recorded in :attr:`CorrectedTrigger.active_set_changes`)

fails. ``S_j`` sums ``||z_i||^omega``: as printed, ``z`` are the measured states
``x_{k-i+j}``, ``i = 0..j`` (``states="measured"``: ``x_k .. x_{k+j}``); the proof
(5.16)-(5.23) removes the stage costs of ``J*_N(k-1)`` at ``x_{k-1}`` and the
predicted ``x^(k-1+i | k-1)`` (``states="predicted"``: ``i = 0..j`` from the plan).
``sign=+1`` is (5.27a) as printed (``+ C_2^j``); ``sign=-1`` is (5.25)'s
``sigma (alpha S - C_2)``, the form that (5.24) needs for a decrease.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .._validation import as_vector, check_choice, check_sigma, positive_scalar
from .base import not_nan

__all__ = ["ActiveSetChange", "CorrectedTrigger"]


@dataclass(frozen=True)
class ActiveSetChange:
    """The correction's first-order solution changed its active set at ``j`` steps after an update."""

    j: int
    x: np.ndarray
    constraints: tuple[str, ...]


@dataclass(frozen=True)
class CorrectedTrigger:
    """The rule (5.27a)-(5.27c) (see the module docstring).

    Parameters
    ----------
    C1, C2 : (N,) array_like
        ``C_1^j``, ``C_2^j`` of (5.14)-(5.15) (:func:`etmpc.theory.ch05_constants`).
    alpha, omega : float
        Assumption 11: ``F(x, u) >= alpha ||(x, u)||^omega``.
    sigma : float
        In (0, 1).
    gamma_u : float
        The bound (5.9) on the correction.
    sign : {+1, -1}
        ``+1``: (5.27a) as printed; ``-1``: the form of (5.25).
    states : {"measured", "predicted"}
    check_active_set : bool
    """

    C1: Any
    C2: Any
    alpha: float
    omega: float
    sigma: float
    gamma_u: float
    sign: int = 1
    states: Literal["measured", "predicted"] = "measured"
    check_active_set: bool = True
    active_set_changes: list = field(default_factory=list, compare=False, repr=False)

    def __post_init__(self) -> None:
        C1 = as_vector("C1", self.C1)
        C2 = as_vector("C2", self.C2, C1.size)
        if np.any(C1 <= 0) or np.any(C2 < 0) or not np.all(np.isfinite(np.r_[C1, C2])):
            raise ValueError("C1 must be positive and C2 nonnegative, both finite (5.14)-(5.15)")
        object.__setattr__(self, "C1", C1)
        object.__setattr__(self, "C2", C2)
        positive_scalar("alpha", self.alpha)
        positive_scalar("omega", self.omega)
        check_sigma(self.sigma)
        positive_scalar("gamma_u", self.gamma_u, allow_zero=True)
        if self.sign not in (1, -1):
            raise ValueError(f"sign must be +1 ((5.27a) as printed) or -1 ((5.25)), got {self.sign!r}")
        check_choice("states", self.states, ("measured", "predicted"))

    def update(self, x, plan) -> dict:
        return {"plan": plan, "sum": 0.0, "prev": None}

    def _bound(self, j: int, S: float) -> float:
        return self.sigma * (self.alpha * S + self.sign * self.C2[j])

    def check(self, state: dict, step: int, x, e, tau) -> tuple[bool, float]:
        j = step - 1                      # the thesis's j: k + j = k_i + 1 + j
        if j >= self.C1.size:
            return True, float("nan")
        plan = state["plan"]
        z = x if self.states == "measured" else plan.reference_at(j)
        state["sum"] += not_nan(self, "||z||^omega", float(np.linalg.norm(z)) ** self.omega, step)
        err = not_nan(self, "||e||", np.linalg.norm(e), step)
        value = self.C1[j] * err - self._bound(j, state["sum"])
        threshold = self._bound(j, state["sum"]) / self.C1[j]
        violated = value > 0 or (state["prev"] is not None and value > state["prev"])
        state["prev"] = value
        if (plan.gains is not None and step < plan.gains.shape[0]
                and np.linalg.norm(plan.gains[step], 2) * err > self.gamma_u):
            violated = True
        if self.check_active_set and plan.sensitivity is not None and step < plan.inputs.shape[0]:
            changes = plan.sensitivity.stages[step].active_set_change(-np.asarray(e, dtype=float))
            if changes:
                self.active_set_changes.append(ActiveSetChange(step, np.array(x, dtype=float), changes))
                violated = True
        return violated, threshold
