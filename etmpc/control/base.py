"""The one controller interface: the :class:`Plan` a controller hands to the loop,
the :class:`Solution` of one optimal control problem, and the :class:`Controller`
protocol with an adapter from any MPC object to it.

Every MPC class of :mod:`etmpc.control` (``LinearMPC``, ``NonlinearMPC``,
``PWAMPC``) returns a :class:`Solution` from ``solve`` and raises
:class:`etmpc.errors.SolveError` when the OCP is not solved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["Controller", "Plan"]


@dataclass(frozen=True)
class Plan:
    """What a controller returns at a triggering instant ``k_i``.

    Attributes
    ----------
    inputs : (L, m) ndarray
        ``u(k_i), ..., u(k_i + L - 1)``.
    reference : (L or L+1, n) ndarray
        States the error is measured against: ``e(k_i + j) = reference[j] - x(k_i + j)``.
    hold : bool
        If True the last input and reference are held once the plan runs out
        (zero-order hold, e.g. ``u = Kx(k_i)`` with ``L = 1``); if False, running
        out of the plan forces a new evaluation.
    cost : float or None
        Optimal cost of the evaluation, if the controller has one.
    """

    inputs: np.ndarray
    reference: np.ndarray
    hold: bool = False
    cost: float | None = None

    def __post_init__(self) -> None:
        u = np.asarray(self.inputs, dtype=float)
        r = np.asarray(self.reference, dtype=float)
        if u.ndim != 2 or r.ndim != 2:
            raise ValueError(
                f"inputs and reference must be 2-D (steps x dimension), got shapes {u.shape} and {r.shape}; "
                "wrap a single step as x[None, :]"
            )
        if u.size == 0:
            raise ValueError("a plan needs at least one input")
        if r.size == 0:
            raise ValueError("a plan needs at least one reference state")
        if not self.hold and r.shape[0] < u.shape[0]:
            raise ValueError(
                f"a non-hold plan needs a reference state for every input: {u.shape[0]} inputs, "
                f"{r.shape[0]} reference states"
            )
        object.__setattr__(self, "inputs", u)
        object.__setattr__(self, "reference", r)

    @property
    def length(self) -> int | None:
        """Steps the plan covers; ``None`` if held indefinitely."""
        return None if self.hold else self.inputs.shape[0]

    def input_at(self, j: int) -> np.ndarray:
        """Input at ``k_i + j``."""
        return self.inputs[min(j, self.inputs.shape[0] - 1)] if self.hold else self.inputs[j]

    def reference_at(self, j: int) -> np.ndarray:
        """Reference state at ``k_i + j``."""
        return self.reference[min(j, self.reference.shape[0] - 1)]


class Controller(Protocol):
    """A controller: ``controller(x, k) -> Plan``."""

    def __call__(self, x: np.ndarray, k: int) -> Plan: ...
