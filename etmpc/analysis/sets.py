"""Pontryagin differences for constraint tightening, ``X_j = X ~ B_j`` (Section 3.3.1).

``A ~ B = {x : x + xi in A for all xi in B}``. Exact for the cases below; for a
nonlinear constraint ``g(x) >= 0`` with Lipschitz constant ``L_g`` the inner
approximation ``g(x) >= L_g r`` is used (:func:`lipschitz_margin`).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_array, as_matrix, as_vector, check_box, positive_scalar

__all__ = ["ball_minus_ball", "box_minus_ball", "box_minus_box", "lipschitz_margin", "polytope_minus_ball"]


def _radius(r: float, name: str = "radius") -> float:
    return positive_scalar(name, r, allow_zero=True)


def box_minus_ball(lo, hi, r: float) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ~ {||xi||_2 <= r} = [lo + r, hi - r]`` (exact: the ball's extent along each axis is r).

    ``lo, hi`` are vectors of the same size (infinite ends allowed), ``r >= 0``.

    Raises
    ------
    ValueError
        If the difference is empty (some ``hi - lo < 2 r``).

    Examples
    --------
    >>> lo, hi = box_minus_ball([-1.0, -2.0], [1.0, 2.0], 0.5)
    >>> lo.tolist(), hi.tolist()
    ([-0.5, -1.5], [0.5, 1.5])
    """
    lo, hi = check_box(lo, hi, finite=False)
    r = _radius(r)
    new_lo, new_hi = lo + r, hi - r
    if np.any(new_lo > new_hi):
        raise ValueError(f"box ~ ball(r={r:.4g}) is empty: the box is narrower than 2r along some axis")
    return new_lo, new_hi


def box_minus_box(lo, hi, w_lo, w_hi) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ~ [w_lo, w_hi] = [lo - w_lo, hi - w_hi]`` (exact)."""
    lo, hi = check_box(lo, hi, finite=False)
    w_lo, w_hi = check_box(w_lo, w_hi, names=("w_lo", "w_hi"))
    if w_lo.shape != lo.shape:
        raise ValueError(f"the subtracted box must have the box's dimension {lo.size}, got {w_lo.size}")
    new_lo, new_hi = lo - w_lo, hi - w_hi
    if np.any(new_lo > new_hi):
        raise ValueError("box ~ box is empty")
    return new_lo, new_hi


def ball_minus_ball(R: float, r: float) -> float:
    """``{||x|| <= R} ~ {||xi|| <= r} = {||x|| <= R - r}`` (exact); returns the radius."""
    R, r = _radius(R, "R"), _radius(r)
    if r > R:
        raise ValueError(f"ball(R={R:.4g}) ~ ball(r={r:.4g}) is empty")
    return R - r


def polytope_minus_ball(H, h, r: float) -> tuple[np.ndarray, np.ndarray]:
    """``{Hx <= h} ~ {||xi||_2 <= r} = {Hx <= h - r ||H_i||_2}`` (exact, row by row).

    Emptiness of the result is not checked (that needs an LP); check a point of
    interest with ``H @ x <= h_new``.
    """
    H = as_matrix("H", np.atleast_2d(as_array("H", H)))
    h = as_vector("h", h)
    if h.size != H.shape[0]:
        raise ValueError(f"H has {H.shape[0]} rows but h has {h.size} entries")
    return H, h - _radius(r) * np.linalg.norm(H, axis=1)


def lipschitz_margin(L_g, r: float) -> np.ndarray:
    """Margin ``L_g r`` such that ``g(x) >= L_g r`` implies ``g(x + xi) >= 0`` for all ``||xi|| <= r``.

    An inner approximation of ``{g >= 0} ~ B_r`` for Lipschitz ``g`` (exact for affine ``g``
    with ``L_g`` the row norms). ``L_g`` (a scalar or one constant per row) must be >= 0.

    Examples
    --------
    >>> float(lipschitz_margin(2.0, 0.25))
    0.5
    """
    L_g = as_array("L_g", L_g)
    if np.any(L_g < 0):
        raise ValueError(f"Lipschitz constants L_g must be >= 0, got {L_g.tolist()}")
    return L_g * _radius(r)
