"""Chapter 3: the constants of the event-based NMPC (centralized, decentralized, PWA).

==============================  ============================================
function                        thesis
==============================  ============================================
:func:`prediction_error_bound`  Lemma 1, the radius of ``B_j``
:func:`ball_radii`              the radii of ``B_1..B_J`` (tightening ``X_j = X ~ B_j``)
:func:`feasibility_error_bound` (3.11)
:func:`disturbance_bound_312`   (3.12)
:func:`L_Z`                     ``L_{Z_m}`` of Lemma 3 (3.15), also (3.36) and (3.43)
:func:`L_Z_sequence`            ``L_{Z_m}`` for ``m = 0..N-1``
:func:`tightening_radii`        the radii of Section 3.5 (PWA)
:func:`pwa_trigger_constants`   ``eta``, ``xi``, ``||Q||``, ``q``, ``L_j^{linear}`` of (3.40)-(3.43)
==============================  ============================================

No optimal control problem is solved here.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .._validation import (as_matrix, check_choice, check_instance, int_in_range, nonnegative_int, positive_int,
                           positive_scalar, scalar_in)
from ..models.pwa import PWASystem
from ._common import FORMS, Form, _geom

__all__ = [
    "cost_norm_order",
    "L_Z",
    "L_Z_sequence",
    "PWATriggerConstants",
    "ball_radii",
    "disturbance_bound_312",
    "disturbance_bounds_312",
    "feasibility_error_bound",
    "feasibility_error_bounds",
    "prediction_error_bound",
    "pwa_trigger_constants",
    "tightening_radii",
]


def prediction_error_bound(L_f: float, j: int, gamma: float) -> float:
    r"""Lemma 1 ([MAC02]): ``||x^(k+j|k) - x_{k+j}|| <= (L_f^j - 1)/(L_f - 1) gamma``.

    .. math:: \|\hat x(k+j \mid k) - x_{k+j}\| \le \frac{L_f^j - 1}{L_f - 1}\,\gamma

    The radius of ``B_j`` in the tightening ``X_j = X ~ B_j`` (Section 3.3.1),
    for a disturbance ``||w|| <= gamma`` and a model with Lipschitz constant ``L_f``.

    Parameters
    ----------
    L_f : float
        > 0 (``L_f = 1`` gives the limit ``j gamma``).
    j : int
        >= 0 steps of open-loop prediction.
    gamma : float
        >= 0.

    Examples
    --------
    >>> round(prediction_error_bound(2.0, 3, 0.1), 12)      # (1 + 2 + 4) * 0.1
    0.7
    >>> round(prediction_error_bound(1.0, 3, 0.1), 12)      # the limit L_f -> 1: j * gamma
    0.3
    """
    L_f = positive_scalar("L_f", L_f)
    gamma = positive_scalar("gamma", gamma, allow_zero=True)
    return _geom(L_f, nonnegative_int("j", j)) * gamma


def feasibility_error_bound(alpha: float, alpha_v: float, L_V: float, L_f: float, N: int, m: int) -> float:
    """(3.11): the error ``e(k+m|k-1)`` that keeps the shifted sequence (3.7) feasible.

    .. math:: e(k+m\\mid k-1) \\le \\frac{\\alpha - \\alpha_v}{L_V L_f^{(N-1)-m}}

    Parameters
    ----------
    alpha, alpha_v : float
        Levels of ``X_f^n`` and ``X_f`` with ``alpha >= alpha_v >= 0`` (Assumption 5).
    L_V, L_f : float
        Lipschitz constants (> 0) of the terminal cost on ``X_f^n`` and of the model.
    N : int
        Horizon (>= 1).
    m : int
        ``0 <= m <= N - 1``.

    Examples
    --------
    >>> feasibility_error_bound(3.0, 1.0, 2.0, 1.5, N=3, m=1)   # (3 - 1) / (2 * 1.5)
    0.6666666666666666
    """
    m, L_V, L_f = _lemma3_args(N, m, L_V, L_f)
    alpha_v = positive_scalar("alpha_v", alpha_v, allow_zero=True)
    alpha = scalar_in("alpha", alpha, alpha_v, why=" (Assumption 5 needs alpha >= alpha_v)")
    return float((alpha - alpha_v) / (L_V * L_f ** ((N - 1) - m)))


def _lemma3_args(N, m, L_V, L_f) -> tuple[int, float, float]:
    """``m`` in ``0..N-1`` and the Lipschitz constants ``L_V, L_f > 0`` of (3.11) and (3.15)."""
    N = positive_int("N", N)
    m = int_in_range("m", m, 0, N - 1, what="0..N-1")
    return m, positive_scalar("L_V", L_V), positive_scalar("L_f", L_f)


def L_Z(L_V: float, L_f: float, L_c: float, N: int, m: int, form: Form = "corrected") -> float:
    """``L_{Z_m}`` of Lemma 3, (3.15): the gain from ``e(k+m|k-1)`` to the cost increase.

    .. math:: L_{Z_m} = L_V L_f^{(N-1)-m} + L_c \\frac{L_f^{(N-1)-m} - 1}{L_f - 1}

    The same expression, with ``L_V = ||P||``, ``L_f = eta``, ``L_c = ||Q||``, is
    ``L_j^{linear}`` of (3.43). (3.36) prints the decentralized ``L_{Z_{s,j}}``
    without the ``-1`` in the numerator, which is inconsistent with (3.15); this
    function is used for both; ``form="printed"`` returns the (3.36) expression.

    Parameters
    ----------
    L_V, L_f : float
        Lipschitz constants (> 0) of the terminal cost and of the model.
    L_c : float
        Lipschitz constant (>= 0) of the stage cost.
    N, m : int
        Horizon and ``0 <= m <= N - 1``.
    form : {"corrected", "printed"}

    Examples
    --------
    >>> L_Z(2.0, 1.5, 3.0, N=4, m=1)           # 2 * 1.5**2 + 3 * (1.5**2 - 1) / 0.5
    12.0
    >>> L_Z(2.0, 1.5, 3.0, N=4, m=1, form="printed")   # (3.36): no -1
    18.0
    """
    m, L_V, L_f = _lemma3_args(N, m, L_V, L_f)
    L_c = positive_scalar("L_c", L_c, allow_zero=True)
    check_choice("form", form, FORMS)
    p = (N - 1) - m
    if form == "printed":
        if L_f == 1.0:
            raise ValueError("(3.36) as printed divides by L_f - 1; it is undefined for L_f = 1")
        return float(L_V * L_f**p + L_c * L_f**p / (L_f - 1))
    return float(L_V * L_f**p + L_c * _geom(L_f, p))


def L_Z_sequence(L_V: float, L_f: float, L_c: float, N: int, form: Form = "corrected") -> tuple[float, ...]:
    """``(L_{Z_0}, ..., L_{Z_{N-1}})`` of (3.15): :func:`L_Z` for every ``m = 0..N-1``.

    The sequence :class:`etmpc.triggering.CostDecreaseTrigger` takes as ``L_Z``.

    Examples
    --------
    >>> L_Z_sequence(1.0, 1.0, 0.0, 3)
    (1.0, 1.0, 1.0)
    """
    N = positive_int("N", N)
    return tuple(L_Z(L_V, L_f, L_c, N, m, form) for m in range(N))


def ball_radii(L_f: float, gamma: float, J: int) -> np.ndarray:
    """Radii of ``B_j``, ``j = 1..J``, by Lemma 1: ``(L_f^j - 1)/(L_f - 1) gamma``."""
    J = nonnegative_int("J", J)
    return np.array([prediction_error_bound(L_f, j, gamma) for j in range(1, J + 1)], dtype=float)


def disturbance_bound_312(alpha: float, alpha_v: float, L_V: float, L_f: float, N: int, m: int) -> float:
    r"""(3.12): the disturbance bound under which the feasible sequence stays feasible without measuring e.

    .. math:: \gamma \le \frac{(\alpha - \alpha_v)(L_f - 1)}{L_V L_f^{(N-1)-m}(L_f^{m+1} - 1)}

    (that is, (3.11) with ``e`` replaced by its Lemma 1 bound at ``j = m + 1``).
    """
    return float(feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, m) / _geom(L_f, m + 1))


def tightening_radii(gamma: float, eta: float, N: int) -> np.ndarray:
    """Radii ``r_i = gamma sum_{p=0}^{i-1} eta^p`` of ``B_i`` (Section 3.5), ``i = 1..N-1``.

    Shape ``(N-1,)`` (empty for ``N = 1``), as :class:`PWAMPC`'s ``tightening`` wants.
    """
    N = positive_int("N", N)
    positive_scalar("gamma", gamma, allow_zero=True)
    return ball_radii(eta, gamma, N - 1)


def cost_norm_order(norm) -> float:
    """The cost norm ``p`` of Section 3.5 (``1`` or ``inf``) from ``1``, ``"1"``, ``np.inf`` or ``"inf"``."""
    if norm in (1, "1"):
        return 1.0
    if norm in (np.inf, "inf", "Inf"):
        return np.inf
    raise ValueError(f"norm must be 1 or inf (Section 3.5: norm costs make the OCP a MILP), got {norm!r}")


def _induced_2_to_p(M: np.ndarray, p: float, max_rows_exact: int = 16) -> float:
    """``max_{||x||_2 = 1} ||M x||_p`` for ``p in {1, inf}``.

    ``p = inf``: the largest Euclidean row norm (exact). ``p = 1``:
    ``max_{s in {-1,1}^rows} ||M' s||_2`` (exact, enumerated up to
    ``max_rows_exact`` rows; beyond that the upper bound
    ``min(sqrt(rows) ||M||_2, sum of row norms)``).
    """
    if p == np.inf:
        return float(np.max(np.linalg.norm(M, axis=1)))
    rows = M.shape[0]
    if rows <= max_rows_exact:
        best = 0.0
        for signs in itertools.product((1.0, -1.0), repeat=rows - 1):  # s and -s give the same value
            s = np.array((1.0,) + signs)
            best = max(best, float(np.linalg.norm(M.T @ s)))
        return best
    return float(min(math.sqrt(rows) * np.linalg.norm(M, 2), np.linalg.norm(M, axis=1).sum()))


@dataclass(frozen=True)
class PWATriggerConstants:
    """The constants of the PWA rule (3.43), with the norm each one is in.

    The error ``e`` of (3.39) and the ``||x||`` of (3.43a) are Euclidean; the costs
    are ``p``-norms (``p = norm``).

    Attributes
    ----------
    eta : float
        ``max_j ||A_j||_2`` (induced 2-norm): the growth of a Euclidean error per
        step, (3.40), while nominal and real state share a mode.
    xi : float
        ``||P||_{2->p} = max_{||x||_2=1} ||P x||_p``, so ``|V(a) - V(b)| <= xi ||a - b||_2`` (3.42).
    Q_norm : float
        ``||Q||_{2->p}``, so ``|L(a, u) - L(b, u)| <= Q_norm ||a - b||_2`` (3.41).
    q : float
        ``||Q x||_p >= q ||x||_2`` for all ``x``: ``sigma_min(Q)/sqrt(rows(Q))`` for
        ``p = inf`` (from ``||y||_inf >= ||y||_2 / sqrt(rows)``), ``sigma_min(Q)`` for
        ``p = 1`` (from ``||y||_1 >= ||y||_2``). Valid, not tight.
    L_linear : (N,) ndarray
        ``L_j^{linear} = xi eta^{(N-1)-j} + ||Q|| (eta^{(N-1)-j} - 1)/(eta - 1)``,
        ``j = 0..N-1`` (3.43) (:func:`etmpc.theory.L_Z`).
    norm : float
        ``p``.
    N : int
    """

    eta: float
    xi: float
    Q_norm: float
    q: float
    L_linear: np.ndarray
    norm: float
    N: int


def pwa_trigger_constants(system: PWASystem, Q, P, N: int, norm=1) -> PWATriggerConstants:
    """``eta``, ``xi``, ``||Q||``, ``q`` and ``L_j^{linear}`` of Section 3.5 (3.40)-(3.43).

    Parameters
    ----------
    system : PWASystem
    Q : (q, n) array_like
        Stage weight; must have full column rank (Section 3.5), so that ``q > 0``.
    P : (p, n) array_like
        Terminal weight.
    N : int
        Horizon.
    norm : {1, inf}
        The cost norm ``p``.

    Notes
    -----
    Norms are induced from the Euclidean norm of the state (the error (3.39) is
    Euclidean) to the cost norm: see :class:`PWATriggerConstants`. (3.40) with
    ``eta = max_j ||A_j||_2`` assumes the nominal and the real trajectory are in the
    same mode at every step; the tightening ``X_i = union_j (Omega_j ~ B_i)`` is
    what keeps them so.
    """
    check_instance("system", system, PWASystem)
    n = system.n
    p = cost_norm_order(norm)
    Q = as_matrix("Q", Q, (None, n))
    P = as_matrix("P", P, (None, n))
    N = positive_int("N", N)
    sv = np.linalg.svd(Q, compute_uv=False)
    if Q.shape[0] < n or sv.min() <= 1e-12 * max(1.0, sv.max()):
        raise ValueError("Q must have full column rank (Section 3.5), so that ||Qx|| >= q ||x|| with q > 0")
    eta = max(float(np.linalg.norm(Aj, 2)) for Aj in system.A)
    xi = _induced_2_to_p(P, p)
    Qn = _induced_2_to_p(Q, p)
    q = float(sv.min() / math.sqrt(Q.shape[0])) if p == np.inf else float(sv.min())
    L = np.array([L_Z(xi, eta, Qn, int(N), j) for j in range(int(N))])
    return PWATriggerConstants(eta=eta, xi=xi, Q_norm=Qn, q=q, L_linear=L, norm=p, N=int(N))


def feasibility_error_bounds(alpha: float, alpha_v: float, L_V: float, L_f: float, N: int) -> tuple[float, ...]:
    """The bounds (3.11) for ``m = 0..N-1`` (:func:`feasibility_error_bound` for each ``m``).

    The sequence :class:`etmpc.triggering.CostDecreaseTrigger` takes as ``feasibility``.

    Examples
    --------
    >>> feasibility_error_bounds(2.0, 1.0, 1.0, 2.0, 3)
    (0.25, 0.5, 1.0)
    """
    N = positive_int("N", N)
    return tuple(feasibility_error_bound(alpha, alpha_v, L_V, L_f, N, m) for m in range(N))


def disturbance_bounds_312(alpha: float, alpha_v: float, L_V: float, L_f: float, N: int) -> tuple[float, ...]:
    """The disturbance bounds (3.12) for ``m = 0..N-1`` (:func:`disturbance_bound_312` for each ``m``)."""
    N = positive_int("N", N)
    return tuple(disturbance_bound_312(alpha, alpha_v, L_V, L_f, N, m) for m in range(N))
