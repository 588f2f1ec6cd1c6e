"""An event rule for the gradient-based position NMPC of Chapter 9 (new work, Section 10.2).

Chapter 10 proposes that "the parallel force control scheme via NMPC of
Chapter 9 can be formulated as an event-based parallel scheme" and gives no
rule. The rule here is an *error-decrease* test, not the Lipschitz rule (3.29)
of Chapter 3: the gradient scheme (9.9)-(9.13) solves no optimal control
problem, so there is no optimal value ``J*_N`` whose decrease (3.15) the
constants ``L_Z`` would bound. The quantity the scheme does decrease is the
predicted end-point error (9.10), ``e_M(k) = phi_M(x(k), u_{k,M}) - x^*(k)``:
its Armijo rule accepts an update only if ``||e_M||`` decreases. The event
version asks the same of the *shifted, not updated* control vector.

Between updates the last vector runs open loop, shifted by (9.12)-(9.13).
At step ``k_i + j`` the predicted error of the shifted vector from the
measured ``x(k_i + j)`` towards the current ``x^*(k_i + j)`` is ``e_j``. No
update is needed while

* ``||e_j|| <= sigma ||e_{j-1}||`` (the open-loop vector still decreases the
  predicted error at the rate ``sigma``), or
* ``||e_j|| <= threshold`` (the predicted error is within tolerance),

with ``e_0`` the error after the update at ``k_i`` (``||e_0|| =
sqrt(2 cost)`` of the :class:`~etmpc.control.Plan` that
:meth:`etmpc.control.GradientMPC.plan` returns). When both fail the rule is
violated and the vector is updated (9.11).

What it guarantees: along every interval, by induction,
``||e_j|| <= max(sigma^j ||e_0||, threshold)``. That is a statement about the
*model's* prediction, computed exactly from the measured state (no constant
to bound), not about the plant (whose wall stiffness may differ from the
model's) nor about the force error: the force loop's effect enters only
through ``x^*(k)``. A rule with a certified guarantee on the plant would need
a bound on the plant-model mismatch, which the chapter does not provide.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import check_sigma, positive_int, positive_scalar
from .base import not_nan

__all__ = ["ErrorDecreaseTrigger"]


@dataclass(frozen=True)
class ErrorDecreaseTrigger:
    """Re-solve the gradient NMPC when the predicted error (9.10) stops decreasing.

    A :class:`~etmpc.triggering.TriggerRule`: ``update(x_i, plan)`` at an
    update, ``check(state, j, x, e, tau)`` in between, where ``e`` is the
    predicted end-point error ``e_M`` (9.10) of the shifted vector (not the
    deviation of ``x`` from the plan). See the module docstring for the rule
    and what it guarantees.

    Parameters
    ----------
    sigma : float
        Required decrease per step of ``||e_M||``, in (0, 1).
    threshold : float
        ``||e_M||`` below which no update is needed, > 0 (units of the
        state: rad and rad/s for the arm).
    max_interval : int, optional
        ``>= 1``: force an update at ``j = max_interval``.
    name : str

    Examples
    --------
    >>> from etmpc.control import Plan
    >>> rule = ErrorDecreaseTrigger(sigma=0.5, threshold=1e-3)
    >>> plan = Plan(inputs=[[0.0]], reference=[[0.0], [0.0]], cost=0.5)
    >>> s = rule.update([0.0], plan)          # ||e_0|| = 1
    >>> rule.check(s, 1, [0.0], [0.4], 0.1)   # 0.4 <= 0.5 * 1
    (False, 0.5)
    >>> rule.check(s, 2, [0.0], [0.3], 0.2)   # 0.3 > 0.5 * 0.4 and > 1e-3
    (True, 0.2)
    """

    sigma: float
    threshold: float
    max_interval: int | None = None
    name: str = "event-triggered (e_M decrease)"

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", check_sigma(self.sigma))
        object.__setattr__(self, "threshold", positive_scalar("threshold", self.threshold))
        if self.max_interval is not None:
            object.__setattr__(self, "max_interval", positive_int("max_interval", self.max_interval))

    def update(self, x_i: np.ndarray, plan: Any) -> dict:
        """Memory of the interval: ``||e_0|| = sqrt(2 plan.cost)`` after the update (9.11)."""
        cost = getattr(plan, "cost", None)
        if cost is None or not np.isfinite(cost) or cost < 0:
            raise ValueError(f"plan.cost must be ||e_M||^2 / 2 >= 0 of the gradient NMPC's plan "
                             f"(GradientMPC.plan), got {cost!r}")
        return {"e_prev": float(np.sqrt(2.0 * cost))}

    def bound(self, e_prev: float) -> float:
        """The largest ``||e_j||`` that passes: ``max(sigma ||e_{j-1}||, threshold)``."""
        return max(self.sigma * float(e_prev), self.threshold)

    def check(self, state: dict, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        """``(violated, bound)`` at step ``j >= 1`` of the interval, ``e`` the predicted ``e_M``."""
        en = float(np.linalg.norm(np.asarray(e, dtype=float)))
        if not np.isfinite(en):
            raise ValueError(f"the predicted error e_M is not finite at j = {j}: {e!r}")
        bound = not_nan(self, "bound max(sigma ||e_(j-1)||, threshold)", self.bound(state["e_prev"]), j)
        violated = en > bound
        if self.max_interval is not None:
            violated |= j >= self.max_interval
        state["e_prev"] = en
        return bool(violated), float(bound)
