"""Sampled Lipschitz estimates of concrete models on their constraint sets.

On a convex set the smallest Lipschitz constant of a C^1 map is the supremum
of the Jacobian's induced 2-norm. :func:`jacobian_lipschitz` evaluates that
norm on a deterministic sample (the box's corners and centre plus seeded uniform
points), so it is an **estimate from below** of the true constant, not a
certified bound; :func:`pairwise_lipschitz` gives the difference-quotient
estimate on sampled pairs, which can never exceed the true constant either and
serves as a consistency check. Use ``inflate`` to add a stated safety factor.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import as_array, check_box, check_callable, nonnegative_int, positive_int, positive_scalar, scalar_in

__all__ = ["LipschitzEstimate", "jacobian_lipschitz", "pairwise_lipschitz", "sample_box"]


@dataclass(frozen=True)
class LipschitzEstimate:
    """A sampled Lipschitz constant.

    Attributes
    ----------
    value : float
        ``inflate * max ||J(z)||_2`` over the samples.
    raw : float
        The sampled maximum itself.
    inflate : float
        The stated safety factor (1 = none).
    n_samples : int
    argmax : ndarray
        The sample where the maximum was attained.
    """

    value: float
    raw: float
    inflate: float
    n_samples: int
    argmax: np.ndarray


def sample_box(lo, hi, n: int, seed: int = 0) -> np.ndarray:
    """Deterministic sample of the box ``[lo, hi]``: centre, corners (if <= 2^10), then uniform points.

    ``lo, hi`` are finite vectors of one size with ``lo <= hi``; at least ``n``
    points are returned (more when the centre and corners exceed ``n``).

    Examples
    --------
    >>> sample_box([0.0, 0.0], [1.0, 2.0], 3).tolist()     # centre and the 4 corners
    [[0.5, 1.0], [0.0, 0.0], [0.0, 2.0], [1.0, 0.0], [1.0, 2.0]]
    """
    lo, hi = check_box(lo, hi)
    n = nonnegative_int("n", n)
    pts = [(lo + hi) / 2]
    if lo.size <= 10:
        pts += [np.array(c) for c in itertools.product(*zip(lo, hi))]
    rng = np.random.default_rng(seed)
    pts += list(rng.uniform(lo, hi, size=(max(0, n - len(pts)), lo.size)))
    return np.array(pts)


def jacobian_lipschitz(jac: Callable[[np.ndarray], np.ndarray], lo, hi, *, n_samples: int = 2000,
                       seed: int = 0, inflate: float = 1.0) -> LipschitzEstimate:
    """Estimate ``sup ||J(z)||_2`` over the box (see module docstring).

    Parameters
    ----------
    jac : callable
        ``jac(z) -> (p, d)`` Jacobian at ``z`` (e.g. a CasADi ``Function``).
    lo, hi : array_like
        The box (the model's constraint set, inputs included where they enter).
    inflate : float
        Safety factor >= 1 applied to the sampled maximum.
    """
    check_callable("jac", jac)
    inflate = scalar_in("inflate", inflate, 1.0, why=" (a safety factor)")
    Z = sample_box(lo, hi, positive_int("n_samples", n_samples), seed)
    norms = np.array([np.linalg.norm(as_array("jac(z)", jac(z)), 2) for z in Z])
    i = int(np.argmax(norms))
    return LipschitzEstimate(value=float(inflate * norms[i]), raw=float(norms[i]), inflate=float(inflate),
                             n_samples=len(Z), argmax=Z[i])


def pairwise_lipschitz(fun: Callable[[np.ndarray], np.ndarray], lo, hi, *, n_pairs: int = 2000,
                       seed: int = 1, scale: float = 0.05, vary: slice | None = None) -> float:
    """Largest ``||fun(a) - fun(b)|| / ||a - b||`` over sampled nearby pairs in the box.

    ``vary`` selects the coordinates that differ within a pair (e.g. ``slice(0, n)``
    for the Lipschitz constant in ``x`` of ``f(x, u)`` with ``z = [x; u]``); the
    others are shared. ``n_pairs >= 1``, ``scale > 0`` (the pairs' spread as a
    fraction of the box's sides).

    Examples
    --------
    >>> import numpy as np
    >>> round(pairwise_lipschitz(lambda z: 3 * z, [-1.0], [1.0], n_pairs=50), 12)   # a linear map: exact
    3.0
    """
    check_callable("fun", fun)
    lo, hi = check_box(lo, hi)
    n_pairs, scale = positive_int("n_pairs", n_pairs), positive_scalar("scale", scale)
    rng = np.random.default_rng(seed)
    A = rng.uniform(lo, hi, size=(n_pairs, lo.size))
    step = rng.normal(size=A.shape) * scale * (hi - lo)
    if vary is not None:
        mask = np.zeros(lo.size, dtype=bool)
        mask[vary] = True
        step[:, ~mask] = 0.0
    B = np.clip(A + step, lo, hi)  # pairs stay inside the box
    best = 0.0
    for a, b in zip(A, B):
        d = np.linalg.norm(a - b)
        if d > 0:
            best = max(best, float(np.linalg.norm(as_array("fun(z)", fun(a)) - as_array("fun(z)", fun(b))) / d))
    return best
