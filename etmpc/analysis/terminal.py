"""Terminal ingredients of Assumptions 3-5 for a concrete nonlinear model.

Recipe (the standard quasi-infinite-horizon construction):

1. ``h(x) = K x`` is the LQR gain of the linearisation ``(A, B)`` at the origin
   (``u = Kx`` convention);
2. ``V(x) = x'Px`` with ``(A+BK)'P(A+BK) - P = -kappa (Q + K'RK)``, ``kappa > 1``,
   which leaves a margin ``(kappa - 1)(Q + K'RK)`` for the nonlinear terms;
3. ``alpha`` is the largest level (bisection on a grid of sampled states) such
   that on ``X_f^n = {V <= alpha}`` the decrease (3.6)
   ``V(f(x, h(x))) - V(x) <= -L(x, h(x))`` holds, ``h(x) in U`` and ``x in X``;
4. ``alpha_v = max_{x in X_f^n} V(f(x, h(x)))`` (Assumption 5: ``f(x, h(x)) in X_f``).

Every check is on samples (uniform in the ellipsoid plus points on its
boundary): ``alpha`` and ``alpha_v`` are **sampled estimates**, and the sampled
margins are reported so that the notebook can print them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import (as_vector, check_callable, check_instance, check_psd, lq_matrices, positive_int,
                           positive_scalar, scalar_in, square_matrix)
from ..linalg import dlqr, dlyap

__all__ = ["TerminalCheck", "TerminalIngredients", "check_terminal", "sample_ellipsoid", "terminal_ingredients"]


@dataclass(frozen=True)
class TerminalIngredients:
    """``h``, ``V``, ``alpha``, ``alpha_v`` and the constants of Assumptions 3-4.

    Attributes
    ----------
    K : (m, n) ndarray
        Local controller ``h(x) = K x``.
    P : (n, n) ndarray
        ``V(x) = x'Px``.
    alpha, alpha_v : float
        Levels of ``X_f^n`` and ``X_f`` (Assumption 5), ``alpha_v <= alpha``.
    L_V : float
        Lipschitz constant of ``V`` on ``X_f^n``: ``2 sqrt(alpha lambda_max(P))`` (exact).
    L_h : float
        ``||K||`` (Assumption 4, exact for a linear ``h``).
    L_fh : float
        Sampled ``max ||f(x, h(x))|| / ||x||`` on ``X_f^n`` (Assumption 4).
    decrease_margin : float
        Sampled ``max [V(f(x,h(x))) - V(x) + L(x,h(x))]`` on ``X_f^n`` (must be <= 0).
    kappa : float
    n_samples : int
    """

    K: np.ndarray
    P: np.ndarray
    alpha: float
    alpha_v: float
    L_V: float
    L_h: float
    L_fh: float
    decrease_margin: float
    kappa: float
    n_samples: int

    def h(self, x: np.ndarray) -> np.ndarray:
        """The local controller ``h(x) = K x``."""
        return self.K @ as_vector("x", x, self.K.shape[1])

    def V(self, x: np.ndarray) -> float:
        """The terminal cost ``V(x) = x'Px``."""
        x = as_vector("x", x, self.P.shape[0])
        return float(x @ self.P @ x)


def sample_ellipsoid(P: np.ndarray, level: float, n: int, seed: int = 0, boundary_fraction: float = 0.5) -> np.ndarray:
    """``n`` points of ``{x'Px <= level}``: a fraction on the boundary, the rest uniform inside.

    ``P`` must be positive definite, ``level >= 0``, ``n >= 1`` and
    ``boundary_fraction`` in ``[0, 1]``.
    """
    P = square_matrix("P", P)
    check_psd("P", P, definite=True)
    level = positive_scalar("level", level, allow_zero=True)
    n = positive_int("n", n)
    boundary_fraction = scalar_in("boundary_fraction", boundary_fraction, 0.0, 1.0)
    rng = np.random.default_rng(seed)
    d = P.shape[0]
    z = rng.normal(size=(n, d))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    r = rng.uniform(size=(n, 1)) ** (1 / d)
    r[: int(boundary_fraction * n)] = 1.0
    w, V = np.linalg.eigh(P)
    Pih = V @ np.diag(1 / np.sqrt(w)) @ V.T
    return np.sqrt(level) * (r * z) @ Pih.T


def terminal_ingredients(
    f: Callable[[np.ndarray, np.ndarray], np.ndarray],
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    stage: Callable[[np.ndarray, np.ndarray], float],
    *,
    u_ok: Callable[[np.ndarray], bool] = lambda u: True,
    x_ok: Callable[[np.ndarray], bool] = lambda x: True,
    kappa: float = 2.0,
    alpha_max: float = 1e3,
    n_samples: int = 2000,
    seed: int = 0,
) -> TerminalIngredients:
    """Compute ``h, V, alpha, alpha_v`` as in the module docstring and check them on samples.

    Parameters
    ----------
    f : callable
        Nominal discrete-time model (numpy).
    A, B : ndarray
        Its linearisation at the origin (e.g. from CasADi's Jacobian).
    Q, R : ndarray
        Weights of the LQR gain; ``stage`` is the OCP's stage cost ``L(x, u)``.
    u_ok, x_ok : callable
        Membership tests of ``U`` and ``X``.
    kappa : float
        > 1, the Lyapunov weight multiplier.
    alpha_max : float
        Upper end of the bisection.

    Raises
    ------
    ValueError
        If no positive level passes the checks (the linearisation is too poor or
        ``U`` too small).
    """
    for name, fn in (("f", f), ("stage", stage), ("u_ok", u_ok), ("x_ok", x_ok)):
        check_callable(name, fn)
    kappa = scalar_in("kappa", kappa, 1.0, open_low=True, why=" (it leaves a margin for the nonlinearity)")
    alpha_max = positive_scalar("alpha_max", alpha_max)
    n_samples = positive_int("n_samples", n_samples)
    A, B, Q, R = lq_matrices(A, B, Q, R)
    lqr = dlqr(A, B, Q, R)
    K = lqr.K
    Acl = A + B @ K
    P = dlyap(Acl, kappa * (Q + K.T @ R @ K))
    unit = sample_ellipsoid(P, 1.0, n_samples, seed)

    def passes(level: float) -> tuple[bool, float]:
        worst = -np.inf
        for x in np.sqrt(level) * unit:
            u = K @ x
            if not (u_ok(u) and x_ok(x)):
                return False, np.inf
            xn = as_vector("f(x, h(x))", f(x, u), x.size)
            worst = max(worst, float(xn @ P @ xn - x @ P @ x + stage(x, u)))
            if worst > 0:
                return False, worst
        return True, worst

    hi = float(alpha_max)
    if passes(hi)[0]:
        alpha = hi
    else:
        lo = hi * 1e-10
        if not passes(lo)[0]:
            raise ValueError("no positive level alpha satisfies Assumptions 3-5 on the samples")
        while hi / lo > 1 + 1e-4:  # geometric bisection
            mid = float(np.sqrt(lo * hi))
            lo, hi = (mid, hi) if passes(mid)[0] else (lo, mid)
        alpha = lo
    _, margin = passes(alpha)
    pts = np.sqrt(alpha) * unit
    succ = [as_vector("f(x, h(x))", f(x, K @ x), x.size) for x in pts]
    alpha_v = max(float(s @ P @ s) for s in succ)
    nz = [np.linalg.norm(x) for x in pts]
    L_fh = max(float(np.linalg.norm(s)) / r for s, r in zip(succ, nz) if r > 0)
    return TerminalIngredients(
        K=K, P=P, alpha=float(alpha), alpha_v=float(alpha_v),
        L_V=float(2 * np.sqrt(alpha * np.linalg.eigvalsh(P).max())), L_h=float(np.linalg.norm(K, 2)),
        L_fh=float(L_fh), decrease_margin=float(margin), kappa=float(kappa), n_samples=n_samples,
    )


@dataclass(frozen=True)
class TerminalCheck:
    """An independent sampled check of :class:`TerminalIngredients`.

    Attributes
    ----------
    decrease_fraction : float
        Fraction of fresh samples of ``X_f^n`` where (3.6) holds.
    invariance_fraction : float
        Fraction where ``f(x, h(x)) in X_f`` (Assumption 5).
    worst_level_ratio : float
        ``max V(f(x, h(x))) / alpha_v`` over the fresh samples.
    n_samples : int
    """

    decrease_fraction: float
    invariance_fraction: float
    worst_level_ratio: float
    n_samples: int


def check_terminal(ti: TerminalIngredients, f, stage, *, n_samples: int = 2000, seed: int = 1) -> TerminalCheck:
    """Re-check (3.6) and Assumption 5 on a fresh sample (another seed) of ``X_f^n``.

    ``alpha`` and ``alpha_v`` are sampled extremes, so a fresh sample can find
    points that violate them slightly; this says how often and by how much.
    """
    check_instance("ti", ti, TerminalIngredients)
    check_callable("f", f)
    check_callable("stage", stage)
    n_samples = positive_int("n_samples", n_samples)
    pts = sample_ellipsoid(ti.P, ti.alpha, n_samples, seed)
    dec, inv, worst = 0, 0, 0.0
    for x in pts:
        u = ti.h(x)
        xn = as_vector("f(x, h(x))", f(x, u), x.size)
        Vn = float(xn @ ti.P @ xn)
        dec += Vn - ti.V(x) + float(stage(x, u)) <= 0
        inv += Vn <= ti.alpha_v
        worst = max(worst, Vn / ti.alpha_v)
    return TerminalCheck(dec / n_samples, inv / n_samples, worst, n_samples)
