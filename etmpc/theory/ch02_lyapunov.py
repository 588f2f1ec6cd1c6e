"""Chapter 2, Sections 2.4-2.5: Lyapunov-based triggering and event-triggered MPC for LTI systems.

========================  ============================================
function                  thesis
========================  ============================================
:func:`assumption1_lti`   L, L_1, a, gamma of Assumption 1 (2.25)-(2.28)
:func:`error_bound`       the bound (2.29), as printed and corrected
:func:`lyapunov_bound`    the bound (2.31), as printed and corrected
:func:`k_triple_star`     k*** of (2.33), as printed and corrected
:func:`theta_printed`     Theta of Theorem 2 (2.39), as printed
:func:`theta_rederived`   Theta from the ISS inequality (2.38)
:func:`maximize_theta`    the ``eps`` of (2.38) that maximises ``Theta``
========================  ============================================

Norms are Euclidean for vectors and induced 2-norms for matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._validation import (check_choice, check_instance, check_psd, check_sigma, lti_matrices, nonnegative_int,
                           positive_int, positive_scalar, square_matrix)
from ._common import FORMS, Form, _geom

__all__ = [
    "Assumption1Constants",
    "assumption1_lti",
    "error_bound",
    "k_triple_star",
    "lyapunov_bound",
    "maximize_theta",
    "theta_printed",
    "theta_rederived",
]


@dataclass(frozen=True)
class Assumption1Constants:
    """Constants of Assumption 1 for an LTI loop with ``W(x) = ||x||_P = sqrt(x'Px)``.

    Attributes
    ----------
    L : float
        (2.25): ``||(A+BK)x + BKe|| <= L||x|| + L||e||`` with ``L = max(||A+BK||, ||BK||)``.
    L1 : float
        (2.28): ``alpha_1(r) = sqrt(lambda_min(P)) r``, so ``alpha_1^{-1}(r) <= L1 r``
        with ``L1 = 1/sqrt(lambda_min(P))``.
    a : float
        (2.27): ``W(x+) <= (1-a)W(x) + gamma||e||`` with
        ``1 - a = ||P^{1/2}(A+BK)P^{-1/2}||``.
    gamma : float
        (2.27): ``gamma = ||P^{1/2} B K||``.
    """

    L: float
    L1: float
    a: float
    gamma: float


def assumption1_lti(A, B, K, P) -> Assumption1Constants:
    """Derive ``L, L_1, a, gamma`` of Assumption 1 for ``x+ = Ax + BK(x+e)``.

    Take ``W(x) = ||P^{1/2} x||`` with ``P > 0`` (e.g. a Lyapunov matrix of
    ``A+BK``). By the triangle inequality,
    ``W(x+) <= ||P^{1/2}(A+BK)P^{-1/2}|| W(x) + ||P^{1/2}BK|| ||e||``, which is
    (2.27) with ``a = 1 - ||P^{1/2}(A+BK)P^{-1/2}||`` (needs ``a > 0``).
    ``W`` is a norm, C^1 away from the origin (Assumption 1 asks C^1; the
    comparison argument only uses the inequalities).

    Raises
    ------
    ValueError
        If ``P`` is not positive definite or the contraction factor is not < 1.
    """
    A, B, K = lti_matrices(A, B, K)
    P = square_matrix("P", P, A.shape[0])
    check_psd("P", P, definite=True)
    w, V = np.linalg.eigh(P)
    Ph = V @ np.diag(np.sqrt(w)) @ V.T
    Phi = V @ np.diag(1 / np.sqrt(w)) @ V.T
    Acl = A + B @ K
    rho = float(np.linalg.norm(Ph @ Acl @ Phi, 2))
    if rho >= 1:
        raise ValueError(
            f"||P^(1/2)(A+BK)P^(-1/2)|| = {rho:.4g} >= 1: W = ||x||_P does not contract; "
            "choose P as a Lyapunov matrix of A+BK"
        )
    L = max(float(np.linalg.norm(Acl, 2)), float(np.linalg.norm(B @ K, 2)))
    return Assumption1Constants(L=L, L1=float(1 / np.sqrt(w.min())), a=1 - rho,
                                gamma=float(np.linalg.norm(Ph @ B @ K, 2)))


def error_bound(L: float, k: int, form: Form = "corrected") -> float:
    """Coefficient ``b(k)`` of the bound ``||e(k_i+k)|| <= b(k) ||x(k_i)||`` of (2.29).

    ``form="printed"``: ``((2L)^k - 1) / (2(2L - 1))`` as printed.

    ``form="corrected"``: from ``||e(k+1)|| <= ||x(k_i)|| + ||x(k+1)||``,
    (2.25) and ``||x(k)|| <= ||x(k_i)|| + ||e(k)||`` one gets
    ``||e(k+1)|| <= 2L||e(k)|| + (1+L)||x(k_i)||``, and the comparison principle
    with ``e(k_i) = 0`` gives

    .. math:: b(k) = (1+L)\\frac{(2L)^k - 1}{2L - 1}

    (the printed derivation uses ``||e(k+1)|| <= ||x(k+1)||``, which does not hold
    in general). At ``2L = 1`` the limit ``k(1+L)`` is used.
    """
    check_choice("form", form, FORMS)
    L = positive_scalar("L", L)
    geom = _geom(2 * L, nonnegative_int("k", k))
    return float(geom / 2 if form == "printed" else (1 + L) * geom)


def lyapunov_bound(c: Assumption1Constants, k: int, form: Form = "corrected") -> float:
    """Coefficient ``w(k)`` of ``W(x(k_i+k)) <= w(k) W(x(k_i))`` of (2.31).

    ``form="printed"``: ``(1 - (1-a)^k) / (a (1-a)) * psi(k)`` with
    ``psi(k) = gamma L_1 ((2L)^k - 1)/(2(2L-1))`` (reading the garbled
    ``(2L)^{k-1}`` as ``(2L)^k - 1``, consistent with (2.29)).

    ``form="corrected"``: iterating ``W(k+1) <= (1-a) W(k) + gamma L_1 b(k) W(k_i)``
    from ``W(k_i)``:

    .. math:: w(k) = (1-a)^k + \\gamma L_1 \\sum_{j=0}^{k-1} (1-a)^{k-1-j} b(j)

    with ``b`` of :func:`error_bound` (corrected). The printed form drops the
    homogeneous term ``(1-a)^k``, so at ``k = 0`` it claims ``W(x(k_i)) <= 0``.
    """
    check_choice("form", form, FORMS)
    check_instance("c", c, Assumption1Constants)
    k = nonnegative_int("k", k)
    a, g, L1, L = c.a, c.gamma, c.L1, c.L
    if form == "printed":
        if a >= 1:
            raise ValueError(f"(2.31) as printed divides by a(1 - a); it is undefined for a = {a} (deadbeat loop)")
        psi = g * L1 * error_bound(L, k, "printed")
        return float((1 - (1 - a) ** k) / (a * (1 - a)) * psi)
    return float((1 - a) ** k + g * L1 * sum((1 - a) ** (k - 1 - j) * error_bound(L, j) for j in range(k)))


def k_triple_star(c: Assumption1Constants, xi: float, *, k_max: int = 1000,
                  form: Form = "corrected") -> int | None:
    """The instant k*** of (2.33) for the rule (2.32), as printed or corrected.

    Events fire when ``W(x(k))`` reaches the line ``(1 - xi (k - k_i)) W(x(k_i))``.

    ``form="corrected"``: no event can fire while the bound ``w(k)`` of
    :func:`lyapunov_bound` (corrected) lies below the line, so the earliest
    possible event is

    .. math:: k^{***} = \\min\\{k \\ge 1 : w(k) \\ge 1 - \\xi k\\},

    and ``k*** > 1`` is then a sufficient condition for a non-trivial inter-event
    time, as the text states.

    ``form="printed"``: (2.33) as printed, with its inequality and its bound
    (2.31): ``min{k >= 1 : 1 - xi k >= w_printed(k)}``, the first step at which the
    printed bound lies *below* the line. That says when an event certainly has
    not yet fired, not when one can fire, so it is not a lower bound on the
    inter-event time: it is ``1`` whenever ``w_printed(1) <= 1 - xi``, and has no
    solution when the printed bound stays above the line.

    Steps are counted from ``k_i``, starting at 1 as in (2.21). Returns ``None``
    if no ``k <= k_max`` satisfies the condition.
    """
    xi = positive_scalar("xi", xi)  # the line (2.32) must decrease
    check_choice("form", form, FORMS)
    k_max = positive_int("k_max", k_max)
    for k in range(1, k_max + 1):
        w, line = lyapunov_bound(c, k, form), 1 - xi * k
        if (w >= line) if form == "corrected" else (line >= w):
            return k
    return None


def _theta_constants(C_q, L_tilde, C_A, C_B, eps) -> tuple[float, ...]:
    """``C_q, L~, C_A, C_B, eps`` as positive floats, and the margin ``C_q - eps L~ C_A > 0`` of (2.38)."""
    C_q, L_tilde, C_A, C_B, eps = (positive_scalar(nm, v) for nm, v in
                                   (("C_q", C_q), ("L_tilde", L_tilde), ("C_A", C_A), ("C_B", C_B), ("eps", eps)))
    margin = C_q - eps * L_tilde * C_A
    if margin <= 0:
        raise ValueError(f"need the margin C_q - eps L~ C_A > 0 of (2.38); got eps={eps}, margin={margin:.4g}: "
                         f"take eps < C_q / (L~ C_A) = {C_q / (L_tilde * C_A):.4g}")
    return C_q, L_tilde, C_A, C_B, eps, margin


def theta_printed(C_q: float, L_tilde: float, C_A: float, C_B: float, eps: float, sigma: float) -> float:
    """``Theta`` of Theorem 2 (2.39): update when ``||e||^2 <= Theta ||x||^2`` fails.

    .. math::

        \\Theta = \\frac{(1 + 1/\\varepsilon)\\tilde L C_A C_B}{\\sigma (C_q - \\varepsilon \\tilde L C_A)}

    as printed, from the ISS inequality (2.38). Requires ``C_q > eps L~ C_A``.

    Notes
    -----
    As printed, (2.39) puts the ``e`` gain in the numerator; the trigger that
    follows from (2.38), ``gain_e ||e||^2 <= sigma (C_q - eps L~ C_A) ||x||^2``,
    has it in the denominator. :func:`theta_rederived` computes
    ``Theta`` from that inequality; this function keeps the printed expression
    so that both can be shown.
    """
    s = check_sigma(sigma)
    C_q, L_tilde, C_A, C_B, eps, margin = _theta_constants(C_q, L_tilde, C_A, C_B, eps)
    return float((1 + 1 / eps) * L_tilde * C_A * C_B / (s * margin))


def theta_rederived(C_q: float, L_tilde: float, C_A: float, C_B: float, eps: float, sigma: float,
                    gain: Literal["thesis", "tight"] = "thesis") -> float:
    """``Theta`` from the ISS inequality: ``||e||^2 <= sigma (C_q - eps L~ C_A) / g_e ||x||^2``.

    Parameters
    ----------
    gain : {"thesis", "tight"}
        ``"thesis"``: ``g_e = (1 + 1/eps) L~ C_A C_B`` as in (2.38).
        ``"tight"``: ``g_e = L~ C_B (C_A/(4 eps) + 1/2)``, from
        ``V(y+d) - V(y) <= L~(||y|| + ||d||/2)||d||`` (mean value theorem with
        ``||grad V(z)|| <= L~||z||``), ``||y|| <= C_A||x||``, ``||d||^2 <= C_B||e||^2``
        and Young's inequality.
    """
    s = check_sigma(sigma)
    C_q, L_tilde, C_A, C_B, eps, margin = _theta_constants(C_q, L_tilde, C_A, C_B, eps)
    if check_choice("gain", gain, ("thesis", "tight")) == "thesis":
        g = (1 + 1 / eps) * L_tilde * C_A * C_B
    else:
        g = L_tilde * C_B * (C_A / (4 * eps) + 0.5)
    return float(s * margin / g)


def maximize_theta(C_q: float, L_tilde: float, C_A: float, C_B: float, sigma: float,
                   gain: Literal["thesis", "tight"] = "thesis") -> tuple[float, float]:
    """The ``eps`` in ``(0, C_q / (L~ C_A))`` that maximises :func:`theta_rederived`.

    ``eps`` is free in (2.38); the largest ``Theta`` gives the least frequent updates.
    Bounded scalar search (scipy ``minimize_scalar``) over ``t`` with
    ``eps = upper / (1 + exp(-t))``, which keeps ``eps`` inside the open interval.

    Returns
    -------
    (eps, Theta)
    """
    from scipy.optimize import minimize_scalar

    check_sigma(sigma)
    check_choice("gain", gain, ("thesis", "tight"))
    C_q, L_tilde, C_A, C_B = (positive_scalar(nm, v) for nm, v in
                              (("C_q", C_q), ("L_tilde", L_tilde), ("C_A", C_A), ("C_B", C_B)))
    upper = C_q / (L_tilde * C_A)
    res = minimize_scalar(lambda t: -theta_rederived(C_q, L_tilde, C_A, C_B, upper / (1 + np.exp(-t)), sigma, gain),
                          bounds=(-30, 30), method="bounded", options={"xatol": 1e-10})
    eps = float(upper / (1 + np.exp(-res.x)))
    return eps, theta_rederived(C_q, L_tilde, C_A, C_B, eps, sigma, gain)
