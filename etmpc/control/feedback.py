"""Held linear state feedback (Chapter 2), as a controller of the loop.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .._validation import as_matrix
from .base import Plan

__all__ = ["state_feedback"]


def state_feedback(K) -> Callable[[np.ndarray, int], Plan]:
    """Held linear feedback ``u(k) = K x(k_i)`` for ``k in [k_i, k_{i+1})`` (2.5).

    ``K`` is for ``u = Kx`` (thesis convention).
    """
    K = as_matrix("K", np.atleast_2d(K) if np.ndim(K) < 2 else K)

    def controller(x: np.ndarray, k: int) -> Plan:
        return Plan(inputs=(K @ x)[None, :], reference=x[None, :], hold=True)

    return controller
