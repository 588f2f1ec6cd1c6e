"""Pontryagin differences for constraint tightening, ``X_j = X ~ B_j`` (Section 3.3.1).

``A ~ B = {x : x + xi in A for all xi in B}``. Exact for the cases below; for a
nonlinear constraint ``g(x) >= 0`` with Lipschitz constant ``L_g`` the inner
approximation ``g(x) >= L_g r`` is used (:func:`lipschitz_margin`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ball_minus_ball", "box_minus_ball", "box_minus_box", "lipschitz_margin", "polytope_minus_ball"]


def _radius(r: float) -> float:
    r = float(r)
    if not (np.isfinite(r) and r >= 0):
        raise ValueError(f"radius must be finite and >= 0, got {r!r}")
    return r


def box_minus_ball(lo, hi, r: float) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ~ {||xi||_2 <= r} = [lo + r, hi - r]`` (exact: the ball's extent along each axis is r).

    Raises
    ------
    ValueError
        If the difference is empty (some ``hi - lo < 2 r``).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    r = _radius(r)
    new_lo, new_hi = lo + r, hi - r
    if np.any(new_lo > new_hi):
        raise ValueError(f"box ~ ball(r={r:.4g}) is empty: the box is narrower than 2r along some axis")
    return new_lo, new_hi


def box_minus_box(lo, hi, w_lo, w_hi) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ~ [w_lo, w_hi] = [lo - w_lo, hi - w_hi]`` (exact)."""
    lo, hi, w_lo, w_hi = (np.asarray(v, float) for v in (lo, hi, w_lo, w_hi))
    if np.any(w_lo > w_hi):
        raise ValueError("the subtracted box has w_lo > w_hi")
    new_lo, new_hi = lo - w_lo, hi - w_hi
    if np.any(new_lo > new_hi):
        raise ValueError("box ~ box is empty")
    return new_lo, new_hi


def ball_minus_ball(R: float, r: float) -> float:
    """``{||x|| <= R} ~ {||xi|| <= r} = {||x|| <= R - r}`` (exact); returns the radius."""
    R, r = _radius(R), _radius(r)
    if r > R:
        raise ValueError(f"ball(R={R:.4g}) ~ ball(r={r:.4g}) is empty")
    return R - r


def polytope_minus_ball(H, h, r: float) -> tuple[np.ndarray, np.ndarray]:
    """``{Hx <= h} ~ {||xi||_2 <= r} = {Hx <= h - r ||H_i||_2}`` (exact, row by row).

    Emptiness of the result is not checked (that needs an LP); check a point of
    interest with ``H @ x <= h_new``.
    """
    H = np.atleast_2d(np.asarray(H, float))
    h = np.asarray(h, float).reshape(-1)
    if h.size != H.shape[0]:
        raise ValueError(f"H has {H.shape[0]} rows but h has {h.size} entries")
    return H, h - _radius(r) * np.linalg.norm(H, axis=1)


def lipschitz_margin(L_g, r: float) -> np.ndarray:
    """Margin ``L_g r`` such that ``g(x) >= L_g r`` implies ``g(x + xi) >= 0`` for all ``||xi|| <= r``.

    An inner approximation of ``{g >= 0} ~ B_r`` for Lipschitz ``g`` (exact for affine ``g``
    with ``L_g`` the row norms).
    """
    L_g = np.asarray(L_g, float)
    if np.any(L_g < 0):
        raise ValueError("Lipschitz constants must be >= 0")
    return L_g * _radius(r)
