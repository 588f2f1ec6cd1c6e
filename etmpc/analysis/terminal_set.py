"""The terminal set ``X_f^n = {x'Px <= alpha}`` of Assumptions 3-5: exact box levels,
maximisation over it, and the smallest terminal level for which the OCP is feasible.

* :func:`ellipsoid_extent`, :func:`box_level` (exact): on ``{x'Px <= c}``,
  ``max |c_i'x| = sqrt(c c_i'P^{-1}c_i)``, so a box ``|C_i x| <= b_i`` holds iff
  ``c <= b_i^2 / (C P^{-1} C')_ii``. With ``C = I`` the state box
  ``|x_i| <= xbar_i``; with ``C = K`` the input box ``|K_j x| <= ubar_j`` of
  ``h(x) = Kx in U`` (Assumption 4).
* :func:`maximise_on_ellipsoid`: the largest value of a function on the
  ellipsoid (or its boundary) found by multi-start local maximisation from the
  best of many samples. The result is **attained** at a point of the set, so it
  is a *lower* bound of the true maximum, tighter than the samples' maximum
  but not a certified upper bound.
* :func:`smallest_feasible_level`: bisection on the terminal level of an OCP;
  :func:`reach_bound` is the distance an input of speed ``<= vbar`` covers in
  ``N`` steps (``N dt vbar``), a closed-form reason why a small terminal set can
  make the OCP infeasible from ``x0`` (Example 2, Section 3.6.2).

:func:`sample_ellipsoid` (uniform in the ellipsoid plus points on its boundary)
is defined here and exported by :mod:`etmpc.analysis.terminal`, its public home.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy.optimize import minimize

from .._validation import (as_matrix, check_callable, check_psd, positive_int, positive_scalar,
                           scalar_in, square_matrix)
from ..errors import SolveError

__all__ = ["EllipsoidMax", "LevelBracket", "box_level", "ellipsoid_extent", "maximise_on_ellipsoid",
           "reach_bound", "smallest_feasible_level"]


def _roots(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P^{1/2}, P^{-1/2})`` of a positive definite ``P`` (checked)."""
    P = square_matrix("P", P)
    check_psd("P", P, definite=True)
    w, E = np.linalg.eigh(P)
    return E @ np.diag(np.sqrt(w)) @ E.T, E @ np.diag(1 / np.sqrt(w)) @ E.T


def sample_ellipsoid(P: np.ndarray, level: float, n: int, seed: int = 0, boundary_fraction: float = 0.5) -> np.ndarray:
    """``n`` points of ``{x'Px <= level}``: a fraction on the boundary, the rest uniform inside.

    ``P`` must be positive definite, ``level >= 0``, ``n >= 1`` and
    ``boundary_fraction`` in ``[0, 1]``.
    """
    _, Pih = _roots(P)
    level = positive_scalar("level", level, allow_zero=True)
    n = positive_int("n", n)
    boundary_fraction = scalar_in("boundary_fraction", boundary_fraction, 0.0, 1.0)
    rng = np.random.default_rng(seed)
    d = Pih.shape[0]
    z = rng.normal(size=(n, d))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    r = rng.uniform(size=(n, 1)) ** (1 / d)
    r[: int(boundary_fraction * n)] = 1.0
    return np.sqrt(level) * (r * z) @ Pih.T


def _rows(P: np.ndarray, C) -> tuple[np.ndarray, np.ndarray]:
    P = square_matrix("P", P)
    check_psd("P", P, definite=True)
    C = np.eye(P.shape[0]) if C is None else as_matrix("C", C, (None, P.shape[0]))
    return C, np.einsum("ij,ji->i", C, np.linalg.solve(P, C.T))  # (C P^-1 C')_ii


def ellipsoid_extent(P: np.ndarray, level: float, C: np.ndarray | None = None) -> np.ndarray:
    """``max_{x'Px <= level} |C_i x| = sqrt(level (C P^{-1} C')_ii)`` for each row ``C_i`` (exact).

    ``C = None`` is the identity (the extent of each coordinate).

    Examples
    --------
    >>> ellipsoid_extent(np.diag([4.0, 1.0]), 4.0).tolist()   # x1^2 + x2^2/4 <= 1
    [1.0, 2.0]
    """
    C, d = _rows(P, C)
    return np.sqrt(positive_scalar("level", level, allow_zero=True) * d)


def box_level(P: np.ndarray, bound, C: np.ndarray | None = None) -> float:
    """The largest ``c`` with ``|C_i x| <= bound_i`` on ``{x'Px <= c}``: ``min_i bound_i^2 / (C P^{-1} C')_ii``.

    Exact (the ellipsoid-in-box test). ``bound`` is a scalar or one positive
    entry per row of ``C`` (``inf`` for an unbounded row); ``C = None`` is the
    identity, so ``box_level(P, xbar)`` is the level of the state box
    ``|x_i| <= xbar_i`` and ``box_level(P, ubar, K)`` that of the input box
    ``|K_j x| <= ubar_j``. ``inf`` if no row bounds the set.

    Examples
    --------
    >>> box_level(np.diag([4.0, 1.0]), [1.0, 1.0])            # x2 reaches 1 first: c = 1
    1.0
    >>> box_level(np.eye(2), 2.0, np.array([[1.0, 1.0]]))     # |x1 + x2| <= 2 on x'x <= c iff 2c <= 4
    2.0
    """
    C, d = _rows(P, C)
    b = np.broadcast_to(np.asarray(bound, dtype=float), d.shape)
    if np.any(np.isnan(b)) or np.any(b <= 0):
        raise ValueError(f"bound must be positive (inf for an unbounded row), got {np.asarray(bound).tolist()}")
    with np.errstate(divide="ignore", invalid="ignore"):
        levels = np.where((d > 0) & np.isfinite(b), b**2 / d, np.inf)
    return float(levels.min())


@dataclass(frozen=True)
class EllipsoidMax:
    """The largest value of a function found on ``{x'Px <= level}`` (or on its boundary).

    Attributes
    ----------
    value : float
        The best value after local maximisation (``>= sampled``). Attained at
        :attr:`x`: a **lower** bound of the true maximum, not a certified bound.
    x : (n,) ndarray
    sampled : float
        The best value over the samples alone (what a sampled estimate reports).
    x_sampled : (n,) ndarray
    level : float
    boundary : bool
        Whether the search was on ``{x'Px = level}`` only.
    r_min : float
        The search left out ``{x'Px < r_min^2 level}`` (0: nothing).
    n_samples, n_starts : int
    """

    value: float
    x: np.ndarray
    sampled: float
    x_sampled: np.ndarray
    level: float
    boundary: bool
    r_min: float
    n_samples: int
    n_starts: int

    @property
    def gain(self) -> float:
        """``value - sampled`` (>= 0): how much the optimisation found beyond the samples."""
        return self.value - self.sampled


def maximise_on_ellipsoid(fun: Callable[[np.ndarray], float], P: np.ndarray, level: float, *,
                          boundary: bool = False, r_min: float = 0.0, n_samples: int = 1000, n_starts: int = 8,
                          seed: int = 0) -> EllipsoidMax:
    """``max fun(x)`` over ``{x'Px <= level}`` by sampling and multi-start local maximisation.

    The set is parametrised as ``x = sqrt(level) r P^{-1/2} s / ||s||`` with
    ``s in R^n`` free and ``r in [r_min, 1]`` (``r = 1`` on the boundary,
    ``boundary=True``); scipy's L-BFGS-B maximises ``fun`` over ``(s, r)`` from
    the ``n_starts`` best of ``n_samples`` samples (:func:`sample_ellipsoid`,
    all on the boundary with ``boundary=True``, half otherwise).

    The maximum found is attained, hence a **lower bound** of the true maximum
    (a local method can miss a better basin); it is never below the best
    sample. ``r_min > 0`` leaves out a small ellipsoid around the origin, where
    a ratio such as ``fun(x) / V(x)`` is ``0/0``.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> float``, finite on the set.
    P : (n, n) ndarray
        Positive definite.
    level : float
        ``> 0``.
    boundary : bool
    r_min : float
        In ``[0, 1)``; ignored with ``boundary=True``.
    n_samples, n_starts : int
    seed : int

    Examples
    --------
    >>> M = np.diag([1.0, 3.0])                    # max x'Mx on x'x <= 2 is 2 lambda_max(M) = 6
    >>> round(maximise_on_ellipsoid(lambda x: x @ M @ x, np.eye(2), 2.0, n_samples=20).value, 6)
    6.0
    """
    check_callable("fun", fun)
    Ph, Pih = _roots(P)
    level = positive_scalar("level", level)
    r_min = 1.0 if boundary else scalar_in("r_min", r_min, 0.0, 1.0, open_high=True)
    n_samples, n_starts = positive_int("n_samples", n_samples), positive_int("n_starts", n_starts)
    n, scale = Ph.shape[0], np.sqrt(level)

    def point(theta: np.ndarray) -> np.ndarray:
        s, r = theta[:n], (1.0 if boundary else float(np.clip(theta[n], r_min, 1.0)))
        ns = np.linalg.norm(s)
        return scale * r * (Pih @ s) / ns if ns > 0 else np.zeros(n)

    def value(x: np.ndarray) -> float:
        v = float(fun(x))
        return v if np.isfinite(v) else -np.inf

    # samples -> parameters (s, r), r clipped to [r_min, 1]
    Z = sample_ellipsoid(P, level, n_samples, seed, boundary_fraction=1.0 if boundary else 0.5) @ Ph.T / scale
    r = np.linalg.norm(Z, axis=1)
    S = np.where(r[:, None] > 0, Z / np.where(r > 0, r, 1.0)[:, None], np.eye(n)[0])
    thetas = S if boundary else np.column_stack([S, np.clip(r, r_min, 1.0)])
    xs = [point(t) for t in thetas]
    vals = np.array([value(x) for x in xs])
    if not np.any(np.isfinite(vals)):
        raise ValueError("fun is not finite at any sample of the ellipsoid")
    i0 = int(np.argmax(vals))
    best_val, best_x = float(vals[i0]), xs[i0]
    bounds = None if boundary else [(None, None)] * n + [(r_min, 1.0)]
    for i in np.argsort(vals)[::-1][:n_starts]:
        res = minimize(lambda t: -value(point(t)), thetas[i], method="L-BFGS-B", bounds=bounds)
        x = point(res.x)
        v = value(x)
        if v > best_val:
            best_val, best_x = v, x
    return EllipsoidMax(value=best_val, x=best_x, sampled=float(vals[i0]), x_sampled=xs[i0], level=level,
                        boundary=bool(boundary), r_min=float(r_min), n_samples=n_samples, n_starts=n_starts)


def reach_bound(N: int, dt: float, vbar: float) -> float:
    """``N dt vbar``: the largest distance covered in ``N`` steps of length ``dt`` at speed ``<= vbar``.

    For a kinematic model ``p+ = p + dt v(.)`` with ``||v|| <= vbar`` (the
    unicycle of Example 2: ``||(chi+ - chi, y+ - y)|| = dt |v| <= dt ||u||``),
    ``||p_N - p_0|| <= N dt vbar``; the OCP from ``x0`` is infeasible whenever the
    terminal set does not meet that ball.

    Examples
    --------
    >>> reach_bound(20, 0.1, 2.0)                  # Section 3.6.2: N = 20, dt = 0.1, ||u|| <= 2
    4.0
    """
    return float(positive_int("N", N) * positive_scalar("dt", dt) * positive_scalar("vbar", vbar, allow_zero=True))


@dataclass(frozen=True)
class LevelBracket:
    """``infeasible < c* <= feasible`` for the smallest feasible terminal level ``c*``.

    Attributes
    ----------
    infeasible, feasible : float
        Levels at which the OCP failed and succeeded; ``feasible - infeasible <= rtol feasible``.
    history : tuple of (float, bool)
        Every level tried, with its outcome, in order (``len(history)`` OCP attempts).
    rtol : float
    """

    infeasible: float
    feasible: float
    history: tuple
    rtol: float


def smallest_feasible_level(solve: Callable[[float], Any], lo: float, hi: float, *,
                            rtol: float = 1e-3) -> LevelBracket:
    """Bisection for the smallest terminal level ``c`` at which the OCP is feasible.

    ``solve(c)`` tries the OCP with the terminal set ``{V(x_N) <= c}``: it returns
    ``True``/``False``, or a solution (counts as feasible), or raises
    :class:`~etmpc.errors.SolveError` (counts as infeasible; any other exception
    propagates). A larger level gives a larger terminal set, hence a larger
    feasible set, so feasibility is monotone in ``c`` and bisection applies; a
    local solver can still fail at a feasible level, so ``solve`` should start
    each attempt cold (e.g. ``mpc.reset()`` first) so that one attempt does not
    steer the next.

    Parameters
    ----------
    solve : callable
        ``solve(level)``, see above. E.g.
        ``lambda c: mpc.solve(x0, terminal_level=c)`` for a
        :class:`~etmpc.control.NonlinearMPC` with a level-set terminal set.
    lo, hi : float
        ``0 <= lo < hi``; ``solve(lo)`` must fail and ``solve(hi)`` succeed.
    rtol : float
        Stop when ``feasible - infeasible <= rtol feasible`` (``0 < rtol < 1``).

    Returns
    -------
    LevelBracket

    Raises
    ------
    ValueError
        If ``[lo, hi]`` does not bracket the smallest level (``lo`` feasible,
        or ``hi`` infeasible).

    Examples
    --------
    >>> b = smallest_feasible_level(lambda c: c >= 2.0, 0.0, 10.0, rtol=1e-6)
    >>> b.infeasible < 2.0 <= b.feasible and b.feasible - b.infeasible <= 1e-6 * b.feasible
    True
    """
    check_callable("solve", solve)
    lo, hi = positive_scalar("lo", lo, allow_zero=True), positive_scalar("hi", hi)
    if not lo < hi:
        raise ValueError(f"need lo < hi, got lo = {lo}, hi = {hi}")
    rtol = scalar_in("rtol", rtol, 0.0, 1.0, open_low=True, open_high=True)
    history: list[tuple[float, bool]] = []

    def feasible(c: float) -> bool:
        try:
            out = solve(c)
            ok = bool(out) if isinstance(out, (bool, np.bool_)) else True
        except SolveError:
            ok = False
        history.append((c, ok))
        return ok

    if not feasible(hi):
        raise ValueError(f"the OCP is infeasible at hi = {hi}: raise hi")
    if feasible(lo):
        raise ValueError(f"the OCP is feasible at lo = {lo}: the smallest level is <= lo, lower lo")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return LevelBracket(infeasible=lo, feasible=hi, history=tuple(history), rtol=rtol)
