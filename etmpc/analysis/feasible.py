"""The feasible (shifted) sequence (3.7) and its cost ``J^-_N``, for Lemma 3.

After an OCP solved at ``t_i = k - 1`` with optimal inputs
``u*(k-1+j | k-1)``, ``j = 0..N-1``, the feasible sequence at ``k + m``
(``m = 0..N-1``) keeps the remaining optimal inputs and appends the local
controller ``h``:

.. math::

    \\bar u(k+j \\mid k+m) = \\begin{cases} u^*(k+j \\mid k-1) & j = m, \\dots, N-2 \\\\
                                        h(\\hat x(k+j \\mid k+m)) & j = N-1, \\dots, N+m-1 \\end{cases}

propagated with the nominal model from the measured ``x_{k+m}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import as_matrix, as_vector, check_callable, int_in_range

__all__ = ["FeasibleSequence", "feasible_sequence"]


@dataclass(frozen=True)
class FeasibleSequence:
    """The sequence (3.7) and its cost.

    Attributes
    ----------
    inputs : (N, m) ndarray
    states : (N+1, n) ndarray
        Nominal states from ``x_{k+m}``.
    cost : float
        ``J^-_N(k+m) = sum L(x, u) + V(x_N)``.
    """

    inputs: np.ndarray
    states: np.ndarray
    cost: float


def feasible_sequence(f: Callable, h: Callable, stage: Callable, terminal: Callable,
                      optimal_inputs: np.ndarray, x: np.ndarray, m: int) -> FeasibleSequence:
    """Build (3.7) at ``k + m`` from the optimal inputs computed at ``k - 1``.

    Parameters
    ----------
    f : callable
        Nominal model ``x+ = f(x, u)`` (numpy).
    h : callable
        Local controller ``u = h(x)`` of Assumption 3.
    stage, terminal : callable
        ``L(x, u)`` and ``V(x)``.
    optimal_inputs : (N, m) array
        ``u*(k-1+j | k-1)``, ``j = 0..N-1``.
    x : (n,) array
        Measured ``x_{k+m}``.
    m : int
        ``0 <= m <= N-1`` (``m + 1`` steps after the OCP).
    """
    for name, fn in (("f", f), ("h", h), ("stage", stage), ("terminal", terminal)):
        check_callable(name, fn)
    U = as_matrix("optimal_inputs", optimal_inputs)  # N steps x m inputs
    N = U.shape[0]
    m = int_in_range("m", m, 0, N - 1, what="0..N-1")
    xs = [as_vector("x", x)]
    us = []
    for j in range(N):
        u = U[m + 1 + j] if m + 1 + j <= N - 1 else as_vector("h(x)", h(xs[-1]), U.shape[1])
        us.append(u)
        xs.append(as_vector("f(x, u)", f(xs[-1], u), xs[0].size))
    cost = sum(float(stage(xi, ui)) for xi, ui in zip(xs[:-1], us)) + float(terminal(xs[-1]))
    return FeasibleSequence(inputs=np.array(us), states=np.array(xs), cost=float(cost))
