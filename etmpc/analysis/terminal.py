"""Terminal ingredients of Assumptions 3-5 for a concrete nonlinear model.

Recipe (the standard quasi-infinite-horizon construction):

1. ``h(x) = K x`` is the LQR gain of the linearisation ``(A, B)`` at the origin
   (``u = Kx`` convention);
2. ``V(x) = x'Px`` with ``(A+BK)'P(A+BK) - P = -kappa (Q + K'RK)``, ``kappa > 1``,
   which leaves a margin ``(kappa - 1)(Q + K'RK)`` for the nonlinear terms;
3. ``alpha`` is the largest level such that on ``X_f^n = {V <= alpha}`` the
   decrease (3.6) ``V(f(x, h(x))) - V(x) <= -L(x, h(x))`` holds, ``h(x) in U``
   and ``x in X``;
4. ``alpha_v = max_{x in X_f^n} V(f(x, h(x)))`` (Assumption 5: ``f(x, h(x)) in X_f``).

What is exact and what is estimated:

* **box constraints** given as bounds (``x_bound``, ``u_bound``): the level
  where ``X_f^n`` leaves the box is exact, ``min_i xbar_i^2 / (P^{-1})_ii`` and
  ``min_j ubar_j^2 / (K P^{-1} K')_jj`` (:func:`~etmpc.analysis.box_level`);
  general sets (callables ``x_ok``, ``u_ok``) are checked on samples;
* **(3.6) and alpha_v**, default (``optimise=False``): maxima over samples
  (uniform in the ellipsoid plus points on its boundary), *sampled estimates*;
* with ``optimise=True`` the same maxima are also sought by multi-start local
  maximisation over the ellipsoid (:func:`~etmpc.analysis.maximise_on_ellipsoid`):
  ``alpha`` is lowered until the optimised worst ratio
  ``[V(f(x,h)) - V(x) + L(x,h)] / V(x)`` is ``<= 0``, and ``alpha_v``, ``L_fh``
  are the optimised maxima. Both the sampled and the optimised values are kept
  (:class:`TerminalOptimisation`). An optimised maximum is attained at a point,
  so it is still a **lower bound** of the true maximum (not certified), only a
  tighter one than the samples give.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import (as_vector, check_callable, check_instance, lq_matrices, positive_int, positive_scalar,
                           scalar_in)
from ..linalg import dlqr, dlyap
from .terminal_set import EllipsoidMax, box_level, maximise_on_ellipsoid, sample_ellipsoid

__all__ = ["TerminalCheck", "TerminalIngredients", "TerminalOptimisation", "check_terminal", "sample_ellipsoid",
           "terminal_ingredients"]


@dataclass(frozen=True)
class TerminalOptimisation:
    """Sampled against optimised values of :func:`terminal_ingredients` (``optimise=True``).

    Each :class:`~etmpc.analysis.EllipsoidMax` holds the best sample
    (``.sampled``) and the optimised maximum (``.value``, a lower bound of the
    true maximum) at the chosen ``alpha``.

    Attributes
    ----------
    alpha_sampled : float
        The level of the sampled bisection (before the optimised check lowered it).
    alpha_v_sampled, L_fh_sampled : float
        ``max V(f(x,h(x)))`` and ``max ||f(x,h(x))|| / ||x||`` over the
        construction's own samples at the chosen ``alpha``.
    successor : EllipsoidMax
        ``V(f(x, h(x)))`` on ``X_f^n``: ``alpha_v`` of Assumption 5.
    decrease : EllipsoidMax
        ``V(f(x,h(x))) - V(x) + L(x,h(x))`` on the boundary ``{V = alpha}``, (3.6).
    decrease_ratio : EllipsoidMax
        The same divided by ``V(x)`` on ``X_f^n`` (less ``{V < r_min^2 alpha}``):
        ``<= 0`` iff (3.6) holds at the points searched.
    gain : EllipsoidMax
        ``||f(x, h(x))|| / ||x||`` on ``X_f^n``: ``L_fh`` of Assumption 4.
    """

    alpha_sampled: float
    alpha_v_sampled: float
    L_fh_sampled: float
    successor: EllipsoidMax
    decrease: EllipsoidMax
    decrease_ratio: EllipsoidMax
    gain: EllipsoidMax

    @property
    def decrease_margin(self) -> float:
        """``-max_{V = alpha} [V(f(x,h)) - V(x) + L(x,h)]`` at the optimised worst point (>= 0: (3.6) holds there)."""
        return -self.decrease.value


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
        Levels of ``X_f^n`` and ``X_f`` (Assumption 5), ``alpha_v <= alpha``;
        ``alpha_v`` is the largest ``V(f(x, h(x)))`` found (sampled, or
        optimised with ``optimise=True``): a lower bound of the true maximum.
    L_V : float
        Lipschitz constant of ``V`` on ``X_f^n``: ``2 sqrt(alpha lambda_max(P))`` (exact).
    L_h : float
        ``||K||`` (Assumption 4, exact for a linear ``h``).
    L_fh : float
        Largest ``||f(x, h(x))|| / ||x||`` found on ``X_f^n`` (Assumption 4).
    decrease_margin : float
        Sampled ``max [V(f(x,h(x))) - V(x) + L(x,h(x))]`` on ``X_f^n`` (must be <= 0).
    kappa : float
    n_samples : int
    alpha_constraint : float
        The exact level where ``X_f^n`` leaves the boxes ``x_bound``, ``u_bound``
        (``inf`` when none was given); ``alpha <= alpha_constraint``.
    optimisation : TerminalOptimisation or None
        The sampled and optimised values (``optimise=True``), else ``None``.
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
    alpha_constraint: float = np.inf
    optimisation: TerminalOptimisation | None = None

    def h(self, x: np.ndarray) -> np.ndarray:
        """The local controller ``h(x) = K x``."""
        return self.K @ as_vector("x", x, self.K.shape[1])

    def V(self, x: np.ndarray) -> float:
        """The terminal cost ``V(x) = x'Px``."""
        x = as_vector("x", x, self.P.shape[0])
        return float(x @ self.P @ x)


def _bisect_down(passes: Callable[[float], bool], hi: float, rtol: float, what: str) -> float:
    """The largest level in ``(0, hi]`` where ``passes`` holds, by geometric bisection (``hi`` if it passes)."""
    if passes(hi):
        return hi
    lo = hi * 1e-10
    if not passes(lo):
        raise ValueError(f"no positive level alpha satisfies Assumptions 3-5 {what}")
    while hi / lo > 1 + rtol:
        mid = float(np.sqrt(lo * hi))
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    return lo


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
    x_bound=None,
    u_bound=None,
    optimise: bool = False,
    n_starts: int = 8,
    r_min: float = 1e-3,
) -> TerminalIngredients:
    """Compute ``h, V, alpha, alpha_v`` as in the module docstring.

    Parameters
    ----------
    f : callable
        Nominal discrete-time model (numpy).
    A, B : ndarray
        Its linearisation at the origin (e.g. from CasADi's Jacobian).
    Q, R : ndarray
        Weights of the LQR gain; ``stage`` is the OCP's stage cost ``L(x, u)``.
    u_ok, x_ok : callable
        Membership tests of ``U`` and ``X`` (general sets, checked on samples).
    kappa : float
        > 1, the Lyapunov weight multiplier.
    alpha_max : float
        Upper end of the bisection.
    n_samples, seed : int
        Samples of ``X_f^n`` (half on its boundary) and their seed.
    x_bound, u_bound : float or array_like, optional
        Box sets ``|x_i| <= x_bound_i``, ``|u_j| <= u_bound_j``: ``alpha`` is
        capped at the exact level :func:`~etmpc.analysis.box_level` where
        ``X_f^n`` (resp. ``K X_f^n``) leaves the box (``alpha_constraint``).
    optimise : bool
        Also maximise (3.6), ``V(f(x,h(x)))`` and ``||f(x,h(x))|| / ||x||`` over
        the ellipsoid (``n_starts`` local maximisations from the best samples)
        and lower ``alpha`` until the optimised check of (3.6) passes; see
        :class:`TerminalOptimisation`.
    n_starts : int
        Local maximisations per optimised maximum.
    r_min : float
        The ratio of (3.6) to ``V`` is sought on ``{r_min^2 alpha <= V <= alpha}``
        (it is ``0/0`` at the origin; near it the linear part rules,
        ``-(kappa - 1)(Q + K'RK)`` relative to ``P``).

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
    n_samples, n_starts = positive_int("n_samples", n_samples), positive_int("n_starts", n_starts)
    A, B, Q, R = lq_matrices(A, B, Q, R)
    K = dlqr(A, B, Q, R).K
    Acl = A + B @ K
    P = dlyap(Acl, kappa * (Q + K.T @ R @ K))
    alpha_box = min(np.inf if x_bound is None else box_level(P, x_bound),
                    np.inf if u_bound is None else box_level(P, u_bound, K))
    unit = sample_ellipsoid(P, 1.0, n_samples, seed)

    def succ(x: np.ndarray) -> np.ndarray:
        return as_vector("f(x, h(x))", f(x, K @ x), x.size)

    def decrease(x: np.ndarray) -> float:
        xn = succ(x)
        return float(xn @ P @ xn - x @ P @ x + stage(x, K @ x))

    def sampled(level: float) -> tuple[bool, float]:
        worst = -np.inf
        for x in np.sqrt(level) * unit:
            if not (u_ok(K @ x) and x_ok(x)):
                return False, np.inf
            worst = max(worst, decrease(x))
            if worst > 0:
                return False, worst
        return True, worst

    def search(fun, level: float, **kw) -> EllipsoidMax:
        return maximise_on_ellipsoid(fun, P, level, n_samples=n_samples, n_starts=n_starts, seed=seed + 1, **kw)

    def ratio(x: np.ndarray) -> float:
        return decrease(x) / float(x @ P @ x)

    def optimised(level: float) -> bool:
        return sampled(level)[0] and search(ratio, level, r_min=r_min).value <= 0

    alpha_s = _bisect_down(lambda c: sampled(c)[0], float(min(alpha_max, alpha_box)), 1e-4, "on the samples")
    alpha = _bisect_down(optimised, alpha_s, 1e-4, "at the optimised worst points") if optimise else alpha_s
    _, margin = sampled(alpha)
    pts = np.sqrt(alpha) * unit
    nxt = [succ(x) for x in pts]
    alpha_v = max(float(s @ P @ s) for s in nxt)
    L_fh = max(float(np.linalg.norm(s) / np.linalg.norm(x)) for s, x in zip(nxt, pts) if np.linalg.norm(x) > 0)
    opt = None
    if optimise:
        opt = TerminalOptimisation(
            alpha_sampled=alpha_s, alpha_v_sampled=alpha_v, L_fh_sampled=L_fh,
            successor=search(lambda x: float(succ(x) @ P @ succ(x)), alpha),
            decrease=search(decrease, alpha, boundary=True),
            decrease_ratio=search(ratio, alpha, r_min=r_min),
            gain=search(lambda x: float(np.linalg.norm(succ(x)) / np.linalg.norm(x)), alpha, r_min=r_min))
        alpha_v, L_fh = max(alpha_v, opt.successor.value), max(L_fh, opt.gain.value)
    return TerminalIngredients(
        K=K, P=P, alpha=float(alpha), alpha_v=float(alpha_v),
        L_V=float(2 * np.sqrt(alpha * np.linalg.eigvalsh(P).max())), L_h=float(np.linalg.norm(K, 2)),
        L_fh=float(L_fh), decrease_margin=float(margin), kappa=float(kappa), n_samples=n_samples,
        alpha_constraint=float(alpha_box), optimisation=opt,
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
