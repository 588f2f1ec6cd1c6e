"""Checks of Chapter 2's constants on samples and by direct simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import check_callable, check_sigma, lti_matrices, positive_int, positive_scalar, square_matrix

__all__ = [
    "ISSGainCheck",
    "boundary_decrease_ratio",
    "check_lti_iss_gains",
    "sampled_first_step_ratio",
    "worst_error_bound_ratio",
]


@dataclass(frozen=True)
class ISSGainCheck:
    """Result of :func:`check_lti_iss_gains`.

    Attributes
    ----------
    identity_error : float
        ``max |dV - rhs(2.15)| / max |dV|`` over the samples.
    inequality_holds : bool
        ``dV <= -alpha ||x||^2 + gamma ||e||^2`` at every sample.
    n_samples : int
    """

    identity_error: float
    inequality_holds: bool
    n_samples: int


def _loop_matrices(A, B, K, *weights) -> tuple[np.ndarray, ...]:
    """``A, B, K`` of the loop ``x+ = (A+BK)x + BKe`` and the ``n x n`` weights ``P`` (and ``Q``)."""
    A, B, K = lti_matrices(A, B, K)
    return (A, B, K, *(square_matrix(nm, M, A.shape[0]) for nm, M in zip(("P", "Q"), weights)))


def check_lti_iss_gains(A, B, K, P, Q, gains, *, n_samples: int = 2000, seed: int = 0) -> ISSGainCheck:
    """Check the identity (2.15) and the ISS inequality with ``gains`` on random ``(x, e)``.

    ``x+ = (A+BK)x + BKe``, ``V = x'Px``, ``Q`` the Lyapunov matrix of (2.14);
    ``gains`` has ``alpha`` and ``gamma`` (an :class:`~etmpc.theory.ISSGains`).
    """
    A, B, K, P, Q = _loop_matrices(A, B, K, P, Q)
    n_samples = positive_int("n_samples", n_samples)
    rng = np.random.default_rng(seed)
    n = A.shape[0]
    xs = rng.normal(size=(n_samples, n))
    es = rng.normal(size=(n_samples, n)) * rng.uniform(0, 2, size=(n_samples, 1))
    Acl, BK = A + B @ K, B @ K
    quad = lambda Z, M, Y: np.einsum("ki,ij,kj->k", Z, M, Y)
    dV = quad(xs @ Acl.T + es @ BK.T, P, xs @ Acl.T + es @ BK.T) - quad(xs, P, xs)
    rhs = -quad(xs, Q, xs) + 2 * quad(xs, Acl.T @ P @ BK, es) + quad(es, BK.T @ P @ BK, es)
    bound = -gains.alpha * np.sum(xs**2, 1) + gains.gamma * np.sum(es**2, 1)
    scale = float(np.max(np.abs(dV)))
    return ISSGainCheck(identity_error=float(np.max(np.abs(dV - rhs)) / scale),
                        inequality_holds=bool(np.all(dV <= bound + 1e-12 * scale)), n_samples=n_samples)


def boundary_decrease_ratio(A, B, K, P, gains, mu: float, sigma: float, *, n_states: int = 200,
                            n_directions: int = 721, seed: int = 1) -> float:
    """Smallest ratio of the actual decrease of ``V = x'Px`` to the decrease (2.9) guarantees,
    ``(1 - sigma) alpha ||x||^2``, over errors on the boundary ``||e|| = mu ||x||`` (2.16).

    A value >= 1 means (2.9) holds on the boundary for every sampled direction of ``e``.
    """
    A, B, K, P = _loop_matrices(A, B, K, P)
    mu, sigma = positive_scalar("mu", mu), check_sigma(sigma)
    n_states, n_directions = positive_int("n_states", n_states), positive_int("n_directions", n_directions)
    if A.shape[0] != 2:
        raise ValueError("boundary_decrease_ratio samples directions of e on a circle: it needs n = 2")
    th = np.linspace(0, 2 * np.pi, n_directions)
    Acl, BK = A + B @ K, B @ K
    worst = np.inf
    for x in np.random.default_rng(seed).normal(size=(n_states, 2)):
        e = mu * np.linalg.norm(x) * np.stack([np.cos(th), np.sin(th)], 1)
        xn = (Acl @ x)[None, :] + e @ BK.T
        d = np.einsum("ki,ij,kj->k", xn, P, xn) - x @ P @ x
        worst = min(worst, float(np.min(d / ((sigma - 1) * gains.alpha * (x @ x)))))
    return worst


def worst_error_bound_ratio(A, B, K, bound: Callable[[int], float], *, k_max: int = 8, n_states: int = 50,
                            seed: int = 3) -> float:
    """``max ||e(k)|| / (bound(k) ||x(k_i)||)`` over random ``x(k_i)`` and ``k = 1..k_max``,
    by direct simulation of the held input ``u = K x(k_i)``; <= 1 means ``bound`` is a bound ((2.29))."""
    A, B, K = lti_matrices(A, B, K)
    check_callable("bound", bound)
    k_max, n_states = positive_int("k_max", k_max), positive_int("n_states", n_states)
    worst = 0.0
    for x_i in np.random.default_rng(seed).normal(size=(n_states, A.shape[0])):
        x = x_i.copy()
        for k in range(1, k_max + 1):
            x = A @ x + B @ K @ x_i
            worst = max(worst, float(np.linalg.norm(x_i - x) / (bound(k) * np.linalg.norm(x_i))))
    return worst


def sampled_first_step_ratio(A, B, K, *, n_directions: int = 20001) -> tuple[float, float]:
    """``min`` and ``max`` of ``||e(k_i+1)|| / ||x(k_i+1)||`` over sampled directions of ``x(k_i)``.

    By direct simulation of one step of the held input (2.17): ``x(k_i+1) =
    A x(k_i) + B K x(k_i)``, ``e(k_i+1) = x(k_i) - x(k_i+1)``, for ``n_directions``
    directions evenly spaced on the half circle (the ratio is even in ``x(k_i)``;
    ``n = 2`` only). A direction that ``A + BK`` maps to 0 gives ``inf``. The
    control of :func:`etmpc.theory.ch02.first_step_error_ratio_range` (Propositions
    1 and 2): its range must contain these values, and its ends be attained.
    """
    A, B, K = lti_matrices(A, B, K)
    n_directions = positive_int("n_directions", n_directions)
    if A.shape[0] != 2:
        raise ValueError("sampled_first_step_ratio samples directions on a circle: it needs n = 2")
    th = np.linspace(0.0, np.pi, n_directions, endpoint=False)
    X = np.stack([np.cos(th), np.sin(th)], 1)
    Xn = X @ A.T + X @ (B @ K).T
    num, den = np.linalg.norm(X - Xn, axis=1), np.linalg.norm(Xn, axis=1)
    ratio = np.divide(num, den, out=np.full(num.shape, np.inf), where=den > 0)
    return float(np.min(ratio)), float(np.max(ratio))

