"""Chapter 2, Sections 2.2-2.3: the event threshold mu and the inter-event times.

========================  ============================================
function                  thesis
========================  ============================================
:func:`lti_iss_gains`     alpha, gamma behind (2.15)
:func:`event_threshold`   mu of (2.16), as printed and corrected
:func:`mu_bracket`        the bracket of (2.16) without sigma
:data:`MU_VARIANTS`       (2.16) as printed and its formula readings
:func:`error_closed_form` e(k) by (2.19)-(2.20), as printed and corrected
:func:`state_closed_form` x(k) by (2.17)-(2.18)
:func:`k_star`            k* of (2.21)
:func:`self_trigger_matrix` C of (2.22)
:func:`k_double_star`     k** of (2.24)
========================  ============================================

:func:`first_step_error_ratio_range` range of ``||e||/||x||`` one step after an update (Prop. 1)
:func:`self_trigger_first_step_range` the same range from ``C`` of (2.22) (Prop. 2)

Norms are Euclidean for vectors and induced 2-norms for matrices. No optimal
control problem is solved here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import (as_vector, check_choice, check_instance, check_psd, check_sigma, lti_matrices,
                           nonnegative_int, positive_int, positive_scalar, square_matrix)
from ..linalg import relative_residual
from ._common import FORMS, Form

__all__ = [
    "ISSGains",
    "MU_VARIANTS",
    "mu_bracket",
    "error_closed_form",
    "event_threshold",
    "first_step_error_ratio_range",
    "k_double_star",
    "k_star",
    "lti_iss_gains",
    "self_trigger_first_step_range",
    "self_trigger_matrix",
    "state_closed_form",
]


@dataclass(frozen=True)
class ISSGains:
    """Quadratic ISS gains of (2.15): ``alpha(r) = a r^2``, ``gamma(r) = g r^2``.

    Attributes
    ----------
    alpha : float
        ``a = lambda_min(Q) / 2``.
    gamma : float
        ``g = 2 ||(A+BK)' P B K||^2 / lambda_min(Q) + ||K' B' P B K||``.
    lambda_min_Q : float
        Smallest eigenvalue of the Lyapunov ``Q`` of (2.14).
    cross_norm : float
        ``||(A+BK)' P B K||``.
    quad_norm : float
        ``||K' B' P B K||``.
    """

    alpha: float
    gamma: float
    lambda_min_Q: float
    cross_norm: float
    quad_norm: float


def lti_iss_gains(A, B, K, P, Q, *, norm=2) -> ISSGains:
    """ISS gains of ``V(x) = x'Px`` for ``x+ = (A+BK)x + BKe`` (2.12), behind (2.15).

    With ``P`` solving (2.14), ``(A+BK)'P(A+BK) - P = -Q``,

    .. math::

        V(x^+) - V(x) = -x^\\top Q x + 2 x^\\top (A+BK)^\\top P B K e + e^\\top K^\\top B^\\top P B K e
        \\le -\\tfrac12 \\lambda_{\\min}(Q) \\|x\\|^2 + \\gamma \\|e\\|^2

    by Young's inequality ``2 x'Me <= (lambda/2)||x||^2 + (2||M||^2/lambda)||e||^2``.

    Parameters
    ----------
    A, B, K : array_like
        System and gain (``u = Kx``).
    P, Q : array_like
        ``P`` must solve (2.14) with this ``Q``; the residual is checked.

    norm : {2, "fro", 1, inf}
        Matrix norm in ``||(A+BK)'PBK||`` and ``||K'B'PBK||``. The derivation needs
        the induced 2-norm (default); the others are offered only to test readings
        of the printed constant.

    Notes
    -----
    Thesis (2.13)-(2.15). ``Q`` here is the Lyapunov ``Q`` of (2.14); for an
    LQR gain that is ``Q~ = Q + K'RK`` of (2.42), not the LQR weight.
    """
    A, B, K = lti_matrices(A, B, K)
    n = A.shape[0]
    P = square_matrix("P", P, n)
    Q = square_matrix("Q", Q, n)
    check_psd("Q", Q, definite=True)
    check_choice("norm", norm, (2, "fro", 1, np.inf))
    Acl = A + B @ K
    APA = Acl.T @ P @ Acl
    res = relative_residual(APA - P + Q, APA, P, Q)
    if res > 1e-8:
        raise ValueError(f"P does not solve (2.14) (A+BK)'P(A+BK) - P = -Q for this Q: residual {res:.2e}")
    lam = float(np.linalg.eigvalsh(Q).min())
    M = float(np.linalg.norm(Acl.T @ P @ B @ K, norm))
    N = float(np.linalg.norm(K.T @ B.T @ P @ B @ K, norm))
    return ISSGains(alpha=lam / 2, gamma=2 * M**2 / lam + N, lambda_min_Q=lam, cross_norm=M, quad_norm=N)


def mu_bracket(M: float, N: float, lam: float, alpha_half: bool = True) -> float:
    """``c4 M^2 / lambda^2 + c2 N / lambda``: the bracket of (2.16) without ``sigma``.

    ``M = ||(A+BK)'PBK||``, ``N = ||K'B'PBK||``, ``lambda = lambda_min(Q)``; the printed
    factors ``c4 = 4``, ``c2 = 2`` come with ``alpha = lambda_min(Q) r^2 / 2`` of (2.15);
    ``alpha_half=False`` reads ``alpha`` without its ``1/2`` (``c4 = 2``, ``c2 = 1``).

    Raises
    ------
    ValueError
        If ``lam`` is not positive ((2.16) is undefined).

    Examples
    --------
    >>> mu_bracket(1.0, 1.0, 2.0)
    2.0
    """
    if not lam > 0:
        raise ValueError(f"lambda_min = {lam:.3g} is not positive: (2.16) is undefined")
    c4, c2 = (4.0, 2.0) if alpha_half else (2.0, 1.0)
    return c4 * M**2 / lam**2 + c2 * N / lam


#: (2.16) as printed and the readings of its formula, each ``f(M, N, lambda, sigma)``
#: (:func:`mu_bracket`); the first is the printed one, the second the rule (2.8) with
#: the gains of (2.15) (what :func:`event_threshold` returns by default).
MU_VARIANTS: dict[str, Callable[[float, float, float, float], float]] = {
    "(2.16) as printed, exponent -1": lambda M, N, lam, s: s / mu_bracket(M, N, lam),
    "with the square root of (2.8)": lambda M, N, lam, s: np.sqrt(s / mu_bracket(M, N, lam)),
    "sigma multiplying, not dividing": lambda M, N, lam, s: 1 / (s * mu_bracket(M, N, lam)),
    "sigma multiplying, with the root": lambda M, N, lam, s: 1 / np.sqrt(s * mu_bracket(M, N, lam)),
    "sigma outside the root": lambda M, N, lam, s: s / np.sqrt(mu_bracket(M, N, lam)),
    "alpha without its 1/2 (factors 2, 1)": lambda M, N, lam, s: s / mu_bracket(M, N, lam, alpha_half=False),
    "alpha without its 1/2, with the root": lambda M, N, lam, s: np.sqrt(s / mu_bracket(M, N, lam, alpha_half=False)),
}


def event_threshold(gains: ISSGains, sigma: float, form: Form = "corrected") -> float:
    """The event-trigger constant ``mu`` of (2.16): update when ``||e|| <= mu ||x||`` fails.

    The trigger (2.8), ``gamma(||e||) <= sigma alpha(||x||)``, with the quadratic
    gains of :func:`lti_iss_gains` reads ``g ||e||^2 <= sigma a ||x||^2``, i.e.

    .. math::

        \\|e\\| \\le \\mu \\|x\\|, \\qquad
        \\mu = \\Bigl(\\frac{4\\|(A+BK)^\\top PBK\\|^2}{\\sigma\\lambda_{\\min}^2(Q)}
        + \\frac{2\\|K^\\top B^\\top PBK\\|}{\\sigma\\lambda_{\\min}(Q)}\\Bigr)^{-1/2}.

    Parameters
    ----------
    gains : ISSGains
    sigma : float
        In (0, 1).
    form : {"corrected", "printed"}
        ``"printed"`` returns (2.16) as printed, without the square root, which is
        ``mu_corrected ** 2``.

    Notes
    -----
    Thesis (2.8), (2.10), (2.16). Dimensions do not decide between the two
    forms: ``||(A+BK)'PBK||``, ``||K'B'PBK||`` and ``lambda_min(Q)`` all carry
    the units of ``P``, so both expressions are dimensionless. The derivation
    does: with ``alpha(r) = a r^2`` and ``gamma(r) = g r^2`` of (2.15), the rule
    (2.8) reads ``g ||e||^2 <= sigma a ||x||^2``, and taking the square root gives
    ``||e|| <= sqrt(sigma a / g) ||x||``. The printed expression is
    ``sigma a / g`` itself, the square of the rule's constant (for ``mu < 1`` a
    stricter rule than (2.8), so it still stabilises, but it is not (2.8)).

    Examples
    --------
    The scalar loop ``x+ = 1.1 x - 0.9 (x + e)`` with the Lyapunov ``q = 1``
    (``P = 1 / (1 - 0.2^2)``): ``mu^-2 = 4 M^2 / sigma + 2 N / sigma`` with
    ``M = 0.2 P 0.9``, ``N = 0.81 P``.

    >>> P = 1 / (1 - 0.2 ** 2)
    >>> gains = lti_iss_gains([[1.1]], [[1.0]], [[-0.9]], [[P]], [[1.0]])
    >>> mu = event_threshold(gains, 0.5)
    >>> round(mu, 6), round((4 * (0.18 * P) ** 2 / 0.5 + 2 * 0.81 * P / 0.5) ** -0.5, 6)
    (0.522976, 0.522976)
    >>> bool(abs(event_threshold(gains, 0.5, "printed") - mu ** 2) < 1e-15)
    True
    """
    check_choice("form", form, FORMS)
    check_instance("gains", gains, ISSGains)
    s = check_sigma(sigma)
    lam, M, N = gains.lambda_min_Q, gains.cross_norm, gains.quad_norm
    if mu_bracket(M, N, lam) == 0:
        raise ValueError("the error does not enter the loop (BK = 0): no event threshold is needed, mu is unbounded")
    variant = "(2.16) as printed, exponent -1" if form == "printed" else "with the square root of (2.8)"
    return float(MU_VARIANTS[variant](M, N, lam, s))


def state_closed_form(A, B, K, x_i, k: int) -> np.ndarray:
    """``x(k_i + k)`` under the held input ``u = K x(k_i)``, by (2.18).

    .. math:: x(k) = A^k x(k_i) + \\sum_{j=0}^{k-1} A^{k-1-j} c_1, \\quad c_1 = BKx(k_i)
    """
    A, B, K = lti_matrices(A, B, K)
    x_i = as_vector("x_i", x_i, A.shape[0])
    c1 = B @ K @ x_i
    x = x_i.copy()
    for _ in range(nonnegative_int("k", k)):
        x = A @ x + c1
    return x


def error_closed_form(A, B, K, x_i, k: int, form: Form = "corrected") -> np.ndarray:
    """``e(k_i + k) = x(k_i) - x(k_i + k)`` by (2.20).

    ``form="printed"``: (2.19)-(2.20) as printed,
    ``e(k+1) = (A+BK)e(k) + (I - A - 2BK)x(k_i)``.

    ``form="corrected"``: substituting ``x(k) = x(k_i) - e(k)`` into (2.17) gives

    .. math:: e(k+1) = A e(k) + (I - A - BK) x(k_i), \\qquad e(k_i) = 0,

    so ``e(k) = sum_{j<k} A^{k-1-j} c_2`` with ``c_2 = (I - A - BK) x(k_i)``.
    """
    check_choice("form", form, FORMS)
    A, B, K = lti_matrices(A, B, K)
    n = A.shape[0]
    x_i = as_vector("x_i", x_i, n)
    if form == "printed":
        F, c2 = A + B @ K, (np.eye(n) - A - 2 * B @ K) @ x_i
    else:
        F, c2 = A, (np.eye(n) - A - B @ K) @ x_i
    e = np.zeros(n)
    for _ in range(nonnegative_int("k", k)):
        e = F @ e + c2
    return e


def k_star(A, B, K, x_i, mu: float, *, k_max: int = 1000, form: Form = "corrected") -> int | None:
    """The first step ``k >= 1`` after ``k_i`` at which (2.16) is violated: k* of (2.21).

    .. math:: k^* = \\min\\{k \\ge 1 : \\|e(k)\\| > \\mu \\|x(k)\\|\\}

    with ``e`` and ``x`` from :func:`error_closed_form` (``form``) and
    :func:`state_closed_form`. Steps are counted from ``k_i``. The comparison is
    strict, as in the event trigger (an update happens when (2.16) is
    *violated*); (2.21) prints ``>=``, which differs only on exact ties.

    Returns
    -------
    int or None
        ``None`` if no violation occurs within ``k_max`` steps.
    """
    mu = positive_scalar("mu", mu)
    A, B, K = lti_matrices(A, B, K)
    for k in range(1, positive_int("k_max", k_max) + 1):
        e = error_closed_form(A, B, K, x_i, k, form)
        x = state_closed_form(A, B, K, x_i, k)
        if np.linalg.norm(e) > mu * np.linalg.norm(x):
            return k
    return None


def self_trigger_matrix(A, B, K) -> np.ndarray:
    """The matrix ``C`` of (2.22): ``y(k+1) = C y(k)``, ``y = [x; e]``.

    .. math::

        C = \\begin{bmatrix} A + BK & BK \\\\ I - A - BK & I - BK \\end{bmatrix}

    (from ``x+ = (A+BK)x + BKe`` and ``e+ = x(k_i) - x+ = x + e - x+``).
    """
    A, B, K = lti_matrices(A, B, K)
    n = A.shape[0]
    BK = B @ K
    return np.block([[A + BK, BK], [np.eye(n) - A - BK, np.eye(n) - BK]])


def k_double_star(C, x_i, mu: float, *, k_max: int = 1000) -> int | None:
    """The self-triggered next instant k** of (2.24), from ``x(k_i)`` alone.

    .. math::

        k^{**} = \\min\\{k \\ge 1 : \\|C^k y_0\\|^2 > (1+\\mu^2)\\|\\tilde I C^k y_0\\|^2\\},
        \\quad y_0 = [x(k_i); 0]

    Returns ``None`` if no violation within ``k_max`` steps. Strict comparison,
    as in :func:`k_star` ((2.24) prints ``>=``).
    """
    mu = positive_scalar("mu", mu)
    x_i = as_vector("x_i", x_i)
    n = x_i.size
    C = square_matrix("C", C)
    if C.shape != (2 * n, 2 * n):
        raise ValueError(f"C must have shape {(2 * n, 2 * n)} for a state of size {n}, got {C.shape}")
    y = np.concatenate([x_i, np.zeros(n)])
    for k in range(1, positive_int("k_max", k_max) + 1):
        y = C @ y
        if y @ y > (1 + mu**2) * (y[:n] @ y[:n]):
            return k
    return None


def _ratio_range(X: np.ndarray, E: np.ndarray) -> tuple[float, float]:
    """``(min, max)`` of ``||E v|| / ||X v||`` over ``v != 0`` (``E`` nonsingular).

    From the generalised eigenvalues ``lambda`` of ``(X'X, E'E)``, the values of
    ``||Xv||^2 / ||Ev||^2``: the range is ``[1/sqrt(max lambda), 1/sqrt(min lambda)]``,
    with the maximum ``inf`` where ``X`` is singular (to rounding).
    """
    import scipy.linalg

    lam = scipy.linalg.eigh(X.T @ X, E.T @ E, eigvals_only=True)
    lam = np.clip(lam, 0.0, None)
    hi = float("inf") if lam.min() <= 1e-14 * max(1.0, lam.max()) else float(1 / np.sqrt(lam.min()))
    return float(1 / np.sqrt(lam.max())), hi


def first_step_error_ratio_range(A, B, K) -> tuple[float, float]:
    """Range of ``||e(k_i+1)|| / ||x(k_i+1)||`` over all directions of ``x(k_i)``.

    One step after an update, ``x = (A+BK)x_i`` and ``e = (I - A - BK)x_i``. The
    event rule (2.16) lets the next step pass (``k* > 1``, Proposition 1) from
    ``x_i`` iff this ratio is at most ``mu``; so ``k* > 1`` for *some* ``x_i`` iff
    ``mu`` exceeds the minimum, and for *all* ``x_i`` iff it is at least the
    maximum. Computed from the generalised eigenvalues of
    ``((A+BK)'(A+BK), (I-A-BK)'(I-A-BK))``; the maximum is ``inf`` when
    ``A + BK`` is singular.
    """
    A, B, K = lti_matrices(A, B, K)
    n = A.shape[0]
    Acl = A + B @ K
    F = np.eye(n) - Acl
    if np.linalg.matrix_rank(F) < n:
        raise ValueError("I - A - BK is singular (A + BK has an eigenvalue 1): e(k_i+1) vanishes along some direction "
                         "and the ratio range is not defined by this generalised eigenproblem")
    return _ratio_range(Acl, F)


def self_trigger_first_step_range(C) -> tuple[float, float]:
    """The range of :func:`first_step_error_ratio_range`, computed from ``C`` of (2.22).

    With ``y_0 = [x(k_i); 0]``, ``y(k_i+1) = C y_0``; the self-trigger (2.23)
    passes the first step iff ``||C y_0||^2 <= (1 + mu^2) ||I~ C y_0||^2``, i.e.
    iff ``||e(k_i+1)|| / ||x(k_i+1)|| <= mu`` with ``x(k_i+1) = C_11 x(k_i)`` and
    ``e(k_i+1) = C_21 x(k_i)``. So ``k** > 1`` for all ``x(k_i)`` (Proposition 2)
    iff ``mu`` is at least the maximum returned here. That this range equals
    :func:`first_step_error_ratio_range` is the equivalence of (2.23) and (2.16)
    at the first step.
    """
    C = square_matrix("C", C)
    if C.shape[0] % 2:
        raise ValueError(f"C of (2.22) is (2n, 2n), got {C.shape}")
    n = C.shape[0] // 2
    X, E = C[:n, :n], C[n:, :n]
    if np.linalg.matrix_rank(E) < n:
        raise ValueError("the lower-left block of C (I - A - BK) is singular: the ratio range is not defined")
    return _ratio_range(X, E)
