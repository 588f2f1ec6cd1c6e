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
    """Deterministic sample of the box ``[lo, hi]``: centre, corners (if <= 2^10), then uniform points."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lo.shape != hi.shape or np.any(lo > hi):
        raise ValueError("need lo <= hi of the same shape")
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
    if inflate < 1:
        raise ValueError(f"inflate must be >= 1, got {inflate}")
    Z = sample_box(lo, hi, n_samples, seed)
    norms = np.array([np.linalg.norm(np.asarray(jac(z), float), 2) for z in Z])
    i = int(np.argmax(norms))
    return LipschitzEstimate(value=float(inflate * norms[i]), raw=float(norms[i]), inflate=float(inflate),
                             n_samples=len(Z), argmax=Z[i])


def pairwise_lipschitz(fun: Callable[[np.ndarray], np.ndarray], lo, hi, *, n_pairs: int = 2000,
                       seed: int = 1, scale: float = 0.05, vary: slice | None = None) -> float:
    """Largest ``||fun(a) - fun(b)|| / ||a - b||`` over sampled nearby pairs in the box.

    ``vary`` selects the coordinates that differ within a pair (e.g. ``slice(0, n)``
    for the Lipschitz constant in ``x`` of ``f(x, u)`` with ``z = [x; u]``); the
    others are shared.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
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
            best = max(best, float(np.linalg.norm(np.asarray(fun(a), float) - np.asarray(fun(b), float)) / d))
    return best
