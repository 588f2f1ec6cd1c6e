"""Linear examples of Chapters 1 and 2, as factories with documented defaults.

Every factory returns a frozen :class:`LTIExample`; values printed in the
thesis cite their equation or page, values the thesis does not print say
"chosen here" and why.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_vector, check_sigma, lq_matrices, positive_int, positive_scalar

__all__ = ["LTIExample", "assumption1_example", "example_2_40", "stable_constrained_example"]


@dataclass(frozen=True)
class LTIExample:
    """A linear example ``x+ = A x + B u`` with its weights and set-up.

    Attributes
    ----------
    A, B : ndarray
    Q, R : ndarray
        Stage weights.
    x0 : ndarray
        Initial state.
    sigma : float or None
        Trigger parameter ``sigma`` in (0, 1), where the example fixes one.
    u_max : float or None
        Input bound ``|u_i| <= u_max`` (None: unconstrained).
    N : int or None
        MPC horizon, where the example has one.
    sources : dict
        Where each value comes from.

    The constructor validates shapes (``Q`` n x n and ``R`` m x m positive
    semidefinite, ``x0`` of n entries), ``sigma`` in (0, 1), ``u_max > 0`` and
    ``N >= 1``, and stores float arrays.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    x0: np.ndarray
    sigma: float | None = None
    u_max: float | None = None
    N: int | None = None
    sources: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        A, B, Q, R = lq_matrices(self.A, self.B, self.Q, self.R)
        checked = dict(A=A, B=B, Q=Q, R=R, x0=as_vector("x0", self.x0, A.shape[0]))
        if self.sigma is not None:
            checked["sigma"] = check_sigma(self.sigma)
        if self.u_max is not None:
            checked["u_max"] = positive_scalar("u_max", self.u_max)
        if self.N is not None:
            checked["N"] = positive_int("N", self.N)
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Nominal successor ``A x + B u``."""
        return self.A @ x + self.B @ u


def example_2_40() -> LTIExample:
    """The example (2.40)-(2.41) of Section 2.6 (unstable, two inputs).

    ``A = [[0.1, 1.2], [0.007, 1.05]]``, ``B = [[300, 200], [0.5, 0.001]]``,
    ``Q = 0.001 I``, ``R = 0.01 [[1, 1], [1, 1]]`` (singular), ``sigma = 0.98``,
    ``x0 = [-0.2, 0.5]``, all as printed on the example's page.
    """
    return LTIExample(
        A=np.array([[0.1, 1.2], [0.007, 1.05]]),
        B=np.array([[300.0, 200.0], [0.5, 0.001]]),
        Q=0.001 * np.eye(2),
        R=0.01 * np.ones((2, 2)),
        x0=np.array([-0.2, 0.5]),
        sigma=0.98,
        sources={"A, B": "(2.40)", "Q, R": "below (2.41)", "sigma, x0": "Section 2.6, below (2.42)"},
    )


def assumption1_example() -> LTIExample:
    """A scalar loop for Section 2.4 (chosen here: the thesis gives no example).

    ``x+ = 1.1 x + u`` (open-loop unstable) with ``u = K x(k_i)``; the gain is
    ``K = -0.9`` (so ``A + BK = 0.2``), chosen so that Assumption 1 holds with
    ``W(x) = |x|`` and the constants ``L = 0.9``, ``a = 0.8``, ``gamma = 0.9``,
    ``L_1 = 1`` can be checked by hand. ``Q, R`` are unused here.
    """
    return LTIExample(
        A=np.array([[1.1]]), B=np.array([[1.0]]), Q=np.eye(1), R=np.eye(1), x0=np.array([1.0]),
        sigma=None,
        sources={"all": "chosen here: a scalar loop whose Assumption 1 constants are exact"},
    )


def stable_constrained_example() -> LTIExample:
    """An open-loop stable, input-constrained plant for Section 2.5 (chosen here).

    Theorem 2 needs an open-loop stable system with input constraints (the
    setting of [JM02] in the thesis); the thesis gives no example. Chosen here:
    a lightly damped oscillator ``A = 0.985 [[cos 0.4, sin 0.4], [-sin 0.4, cos 0.4]]``
    (spectral radius 0.985), ``B = [0, 1]'``, ``|u| <= 1``, ``Q = I``,
    ``R = 1``, ``N = 10``, ``x0 = [5, -5]`` (large enough that the input saturates).
    """
    th = 0.4
    rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    return LTIExample(
        A=0.985 * rot, B=np.array([[0.0], [1.0]]), Q=np.eye(2), R=np.eye(1),
        x0=np.array([5.0, -5.0]), sigma=0.5, u_max=1.0, N=10,
        sources={"all": "chosen here (Section 2.5 has no example); sigma = 0.5 chosen as the midpoint of (0, 1)"},
    )
