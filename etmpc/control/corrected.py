"""The controller of Algorithm 3: the last optimal sequence plus the correction ``K*(k+j) dx`` (Chapter 5).

At a triggering instant the OCP is solved and the plan carries the optimal
inputs, the predicted states ``x^_F`` and the gains ``K*_F = [0, K*(k+1), ...,
K*(k+N-1)]`` (Algorithm 3, step 3); between updates the loop applies
``u*(k - k_0) + K*(k - k_0)(x_k - x^(k | k_0))`` (:attr:`~etmpc.control.Plan.gains`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateSolutionError
from .base import Plan
from .linear import LinearMPC
from .nonlinear import NonlinearMPC
from .sensitivity import neighbouring_extremal

__all__ = ["CorrectedMPC", "DegenerateUpdate"]


@dataclass(frozen=True)
class DegenerateUpdate:
    """An update at which ``K*`` did not exist: the plan ran uncorrected (open loop) instead."""

    k: int
    constraints: tuple[str, ...]


@dataclass
class CorrectedMPC:
    """Algorithm 3's controller: ``controller(x, k) -> Plan`` with the neighbouring-extremal gains.

    Parameters
    ----------
    mpc : NonlinearMPC or LinearMPC
        Solves the OCP (5.10a)-(5.10d).
    correct : bool
        ``False`` gives the same plans without gains (Chapter 3's open-loop
        sequence), for a comparison on the same solver.
    active_tol, bound_tol : float
        Passed to :func:`~etmpc.control.neighbouring_extremal`.

    Attributes
    ----------
    degenerate : list of DegenerateUpdate
        Updates where the gain could not be trusted (a weakly active constraint,
        a singular KKT matrix, or a constraint whose slack and multiplier
        disagree, i.e. an active set the solution does not determine): no gain
        is invented; that plan runs open loop (``Plan.gains is None``, Chapter 3's
        sequence) and the fact is recorded here. Any other error of the
        sensitivity propagates.
    """

    mpc: NonlinearMPC | LinearMPC
    correct: bool = True
    active_tol: float = 1e-6
    bound_tol: float = 1e-6
    degenerate: list[DegenerateUpdate] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not isinstance(self.mpc, (NonlinearMPC, LinearMPC)):
            raise TypeError(f"mpc must be a NonlinearMPC or a LinearMPC, got {type(self.mpc).__name__}")

    def __call__(self, x, k: int) -> Plan:
        sol = self.mpc.solve(x, k=k)
        gains = ne = None
        if self.correct:
            try:
                ne = neighbouring_extremal(self.mpc, sol, active_tol=self.active_tol, bound_tol=self.bound_tol)
            except DegenerateSolutionError as exc:
                self.degenerate.append(DegenerateUpdate(k=k, constraints=exc.constraints))
            else:
                gains = ne.gains.copy()
                gains[0] = 0.0          # K*_F = [0, K*(k+1), ...]: e(k|k) = 0 (Algorithm 3)
        return Plan(inputs=sol.inputs, reference=sol.states, cost=sol.cost, status=sol.status,
                    gains=gains, sensitivity=ne)

    @staticmethod
    def gain_norms(plan: Plan) -> np.ndarray:
        """``||K*(k+j)||_2`` of a plan, ``j = 0..N-1`` (zeros without gains)."""
        if plan.gains is None:
            return np.zeros(plan.inputs.shape[0])
        return np.array([np.linalg.norm(G, 2) for G in plan.gains])
