"""Matrix equations and LQR: thin, validated wrappers with residual checks.

Sign convention
---------------
Every gain returned here is for the control law ``u = K x`` (the thesis's
convention, e.g. below (2.41)): ``K = -(R + B'PB)^{-1} B'PA``. python-control's
``control.dlqr`` returns the gain for ``u = -K x``; :func:`dlqr` negates it.

Each solve checks its own residual and raises :class:`ResidualError` if the
relative residual exceeds ``rtol``. Residuals are measured by
:func:`relative_residual`, which scales before taking norms, so that a problem
with tiny or huge data (``Q = 1e-200 I``) cannot pass the check by underflow.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ._validation import as_matrix, check_psd, check_symmetric, lq_matrices, lti_matrices, square_matrix
from .errors import ResidualError

__all__ = [
    "LQRSolution",
    "ResidualError",
    "check_stabilizable",
    "dare",
    "dlqr",
    "dlyap",
    "python_control_dlqr",
    "relative_residual",
    "spectral_radius",
]


def spectral_radius(M) -> float:
    """Largest eigenvalue magnitude of a square matrix.

    Examples
    --------
    >>> spectral_radius([[0.5, 1.0], [0.0, -0.25]])
    0.5
    """
    return float(np.max(np.abs(np.linalg.eigvals(square_matrix("M", M)))))


def check_stabilizable(A, B, tol: float = 1e-9) -> None:
    """Raise ``ValueError`` unless ``(A, B)`` is stabilizable in discrete time.

    PBH test: ``rank [A - lambda I, B] = n`` for every eigenvalue with
    ``|lambda| >= 1``.
    """
    A, B = lti_matrices(A, B)
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        if abs(lam) >= 1 - tol:
            M = np.hstack([A - lam * np.eye(n), B])
            s = np.linalg.svd(M, compute_uv=False)
            if s.min() <= tol * max(1.0, s.max()):
                raise ValueError(
                    f"(A, B) is not stabilizable: the mode lambda = {lam:.4g} (|lambda| >= 1) "
                    "is uncontrollable; no gain K makes A + BK Schur"
                )


def _max_abs(M: np.ndarray) -> float:
    return float(np.max(np.abs(M))) if M.size else 0.0


def relative_residual(residual: np.ndarray, *terms: np.ndarray) -> float:
    """``||residual||_F / max_i ||terms_i||_F``, scale-invariant and safe from under/overflow.

    Every matrix is divided by the largest entry of the terms before its norm is
    taken, so that ``Q = 1e-200 I`` (whose squared entries underflow to 0) is
    measured like ``Q = I``. A non-finite residual gives ``inf``; with all terms
    zero the absolute residual is returned.

    Examples
    --------
    >>> import numpy as np
    >>> relative_residual(np.array([[1e-210]]), np.array([[1e-200]]))
    1e-10
    """
    residual = np.asarray(residual, dtype=float)
    if not np.all(np.isfinite(residual)):
        return math.inf
    scale = max(_max_abs(np.asarray(t, dtype=float)) for t in terms)
    if scale == 0.0:
        r = _max_abs(residual)
        return 0.0 if r == 0.0 else r * float(np.linalg.norm(residual / r))
    return float(np.linalg.norm(residual / scale)) / max(float(np.linalg.norm(np.asarray(t) / scale)) for t in terms)


def _pow2(M: np.ndarray) -> float:
    """The power of two nearest the largest entry of ``M`` (1 for zero): dividing by it is exact."""
    m = _max_abs(M)
    return 1.0 if m == 0.0 else math.ldexp(1.0, math.frexp(m)[1] - 1)


def dlyap(A, Q, *, rtol: float = 1e-8) -> np.ndarray:
    """Solve the discrete Lyapunov equation ``A' P A - P = -Q``, as in (2.14).

    .. math:: A^\\top P A - P + Q = 0

    Parameters
    ----------
    A : (n, n) array_like
        Must be Schur (spectral radius < 1) for a unique positive solution.
    Q : (n, n) array_like
        Symmetric.
    rtol : float
        Tolerance on the relative residual.

    Returns
    -------
    P : (n, n) ndarray
        Symmetric solution.

    Notes
    -----
    Thesis equation (2.14) with ``A = A + BK``. Uses
    :func:`scipy.linalg.solve_discrete_lyapunov`, whose convention is
    ``A X A' - X + Q = 0``; here ``A'`` is passed to it. ``Q`` is divided by the
    power of two nearest its largest entry before the solve and ``P`` multiplied
    back (exact in floating point, and safe for ``Q = 1e-200 I``).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.5, 0.1], [0.0, 0.3]]); Q = np.eye(2)
    >>> P = dlyap(A, Q)
    >>> bool(np.allclose(A.T @ P @ A - P + Q, 0))
    True
    """
    A = square_matrix("A", A)
    n = A.shape[0]
    Q = as_matrix("Q", Q, (n, n))
    check_symmetric("Q", Q)
    rho = spectral_radius(A)
    if rho >= 1:
        raise ValueError(f"A must be Schur (spectral radius < 1) for dlyap; it is {rho:.4g}")
    s = _pow2(Q)
    P = s * scipy.linalg.solve_discrete_lyapunov(A.T, Q / s)
    P = (P + P.T) / 2
    res = relative_residual(A.T @ P @ A - P + Q, A.T @ P @ A, P, Q)
    if res > rtol:
        raise ResidualError(f"dlyap residual {res:.2e} > rtol {rtol:.1e}")
    return P


def dare(A, B, Q, R, *, rtol: float = 1e-8) -> np.ndarray:
    """Solve the discrete algebraic Riccati equation for the stabilizing ``P``.

    .. math:: P = A^\\top P A - A^\\top P B (R + B^\\top P B)^{-1} B^\\top P A + Q

    Equivalently ``P = A'P(A + BK) + Q`` with ``K`` of :func:`dlqr`, the form
    printed below (2.41).

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like
        Symmetric positive semidefinite.
    R : (m, m) array_like
        Symmetric positive semidefinite. ``R`` may be singular (as in the
        example (2.40)) as long as ``R + B'PB`` is positive definite. Before the
        solve: ``R + B'B`` must be positive definite (else no ``P`` can help: an
        input direction is neither weighted nor acts), and ``R + B'QB > 0``
        (with ``R > 0`` as a special case) guarantees the condition, since the
        stabilizing ``P >= Q``. After the solve ``R + B'PB`` is checked.
    rtol : float
        Tolerance on the relative residual (:func:`relative_residual`).

    Returns
    -------
    P : (n, n) ndarray

    Raises
    ------
    ValueError
        Bad shapes, indefinite ``Q`` or ``R``, unstabilizable ``(A, B)``, or
        ``R + B'PB`` singular.
    ResidualError
        If the residual (relative to the terms of the equation) or the forward
        error (the Newton correction relative to ``P``) exceeds ``rtol``, or the
        computed ``P`` is indefinite (see :func:`_accept_dare`): no ``P`` is
        returned that the checks cannot vouch for.

    Notes
    -----
    The problem is first solved as given by
    :func:`scipy.linalg.solve_discrete_are`. If that fails or the solution does
    not pass the checks, it is solved again after dividing ``Q`` and ``R`` by a
    common power of two, then without scipy's balancing, then with ``Q`` and
    ``R`` normalised apart (``DARE(A, B, aQ, bR) = a DARE(A, B sqrt(a/b), Q, R)``).
    Thesis: the gain below (2.41).

    Examples
    --------
    >>> import numpy as np
    >>> P = dare([[1.0]], [[1.0]], [[1.0]], [[1.0]])   # scalar: P^2 - P - 1 = 0
    >>> bool(np.isclose(P[0, 0], (1 + 5 ** 0.5) / 2))
    True
    >>> A, B = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.005], [0.1]])
    >>> Q, R = np.eye(2), np.eye(1)
    >>> P = dare(A, B, Q, R)
    >>> res = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q
    >>> bool(np.allclose(res, 0))
    True
    """
    return _solve_dare(*_check_lq_data(A, B, Q, R), rtol)


def _definite(name: str, M: np.ndarray) -> bool:
    try:
        check_psd(name, M, definite=True)
    except ValueError:
        return False
    return True


def _gain_denominator_guaranteed(B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> bool:
    """Check ``R + B'PB > 0`` as far as it can be checked without ``P`` (see :func:`dare`)."""
    if _definite("R", R):
        return True
    Rn = R / _pow2(R)
    Bn = B / _pow2(B)
    if not _definite("R + B'B", Rn + Bn.T @ Bn):
        v = np.linalg.eigh(Rn + Bn.T @ Bn)[1][:, 0]
        raise ValueError(
            "R + B'PB must be positive definite, and it is singular for every P: R v = 0 and B v = 0 "
            f"for v = {np.round(v, 6).tolist()} (an input direction that is neither weighted nor acts); "
            "make R positive definite or remove the redundant input"
        )
    return _definite("R + B'QB", R + B.T @ Q @ B)


def _dare_attempts(A, B, Q, R):
    """The solves tried in turn by :func:`dare`: as given, then normalised (see its Notes)."""
    yield lambda: scipy.linalg.solve_discrete_are(A, B, Q, R)
    s = _pow2(np.concatenate([Q.ravel(), R.ravel()]))
    for balanced in (True, False):
        yield lambda bal=balanced: s * scipy.linalg.solve_discrete_are(A, B, Q / s, R / s, balanced=bal)
    a, b = _pow2(Q), _pow2(R)
    if _max_abs(Q) > 0 and _max_abs(R) > 0:
        yield lambda: a * scipy.linalg.solve_discrete_are(A, B * math.sqrt(a / b), Q / a, R / b, balanced=False)


def _accept_dare(A, B, Q, R, P, rtol: float) -> np.ndarray:
    """Return the symmetrised ``P`` after the checks of :func:`dare`; raise if one fails.

    The checks: ``R + B'PB > 0``; the relative residual, measured against the
    terms of the equation (``A'PA``, ``A'PB (R + B'PB)^{-1} B'PA`` and ``Q``);
    ``A + BK`` Schur; ``P`` symmetric positive semidefinite (eigenvalues
    ``>= -PSD_TOL ||P||``); and the *forward* error: the Newton correction
    ``dP`` with ``(A + BK)' dP (A + BK) - dP + residual = 0`` relative to ``P``.
    The last one is what a small residual cannot show: near a closed-loop pole
    on the unit circle (``Q = 1e-40 I`` on a double integrator) the DARE is so
    ill-conditioned that a ``P`` wrong by 25 % leaves a residual of ``1e-12``
    relative to itself.
    """
    P = (P + P.T) / 2
    G = R + B.T @ P @ B
    check_psd("R + B'PB", G, definite=True)
    APA = A.T @ P @ A
    gain_term = A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A)
    residual = APA - gain_term + Q - P
    res = relative_residual(residual, APA, gain_term, Q)
    if res > rtol:
        raise ResidualError(f"dare residual {res:.2e} > rtol {rtol:.1e}")
    K = -np.linalg.solve(G, B.T @ P @ A)
    rho = spectral_radius(A + B @ K)
    if rho >= 1:
        raise ValueError(
            f"the DARE solution found is not stabilizing (spectral radius of A + BK = {rho:.6g}); "
            "(Q, A) is probably not detectable: weight every unstable or marginal mode in Q"
        )
    _check_psd_solution(P)
    fwd = _forward_error(A + B @ K, residual, P)
    if fwd > rtol:
        raise ResidualError(
            f"dare forward error {fwd:.2e} > rtol {rtol:.1e}: the residual is small but the Newton correction "
            f"is large (spectral radius of A + BK = {rho:.10g}, close to 1), so P is not accurate; the problem is "
            "too ill-conditioned (weight the marginal modes more in Q)")
    return P


#: Eigenvalues of a DARE solution ``P`` must be at least ``-PSD_TOL * max|eig|`` (about 100 n eps for n <= 10).
PSD_TOL = 1e-12


def _check_psd_solution(P: np.ndarray) -> None:
    """``ResidualError`` unless the computed ``P`` is positive semidefinite within :data:`PSD_TOL`."""
    eig = np.linalg.eigvalsh(P / _pow2(P))
    if eig.size and eig.min() < -PSD_TOL * max(float(np.max(np.abs(eig))), 0.0):
        raise ResidualError(
            f"the computed DARE solution is indefinite (eigenvalues {np.array2string(eig * _pow2(P), precision=3)}; "
            f"the stabilizing P is positive semidefinite): the solve is not accurate")


def _forward_error(Acl: np.ndarray, residual: np.ndarray, P: np.ndarray) -> float:
    """``||dP|| / ||P||`` for the Newton correction ``Acl' dP Acl - dP + residual = 0`` (a forward-error estimate)."""
    s = _pow2(P)
    with np.errstate(all="ignore"), warnings.catch_warnings():  # an ill-conditioned solve shows in dP
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        dP = scipy.linalg.solve_discrete_lyapunov(Acl.T, residual / s)
    if not np.all(np.isfinite(dP)):
        return math.inf
    return relative_residual(dP, P / s)


def _solve_dare(A, B, Q, R, rtol: float) -> np.ndarray:
    guaranteed = _gain_denominator_guaranteed(B, Q, R)
    first = inaccurate = None
    for attempt in _dare_attempts(A, B, Q, R):
        try:
            with np.errstate(all="ignore"):
                P = attempt()
            return _accept_dare(A, B, Q, R, P, rtol)
        except (ValueError, ResidualError) as exc:  # scipy's LinAlgError is a ValueError
            first = first or exc
            inaccurate = inaccurate or (exc if isinstance(exc, ResidualError) else None)
    if inaccurate is not None:  # a solve produced a P that failed the accuracy checks: say so
        raise inaccurate
    if not guaranteed and (isinstance(first, np.linalg.LinAlgError) or "R + B'PB" in str(first)
                           or "Reordering" in str(first)):
        raise ValueError(
            "R + B'PB must be positive definite for the gain; R is singular and so is R + B'QB, so it is "
            f"not guaranteed, and the DARE solve failed ({first}); make R positive definite or weight in Q "
            "the states that B moves (R + B'QB > 0)"
        ) from first
    if isinstance(first, np.linalg.LinAlgError) or "Reordering" in str(first):
        raise ValueError(f"scipy found no stabilizing DARE solution ({first}); check that (Q, A) is "
                         "detectable: weight every unstable or marginal mode in Q") from first
    raise first


def _check_lq_data(A, B, Q, R):
    A, B, Q, R = lq_matrices(A, B, Q, R)
    check_stabilizable(A, B)
    return A, B, Q, R


@dataclass(frozen=True)
class LQRSolution:
    """Result of :func:`dlqr`.

    Attributes
    ----------
    K : (m, n) ndarray
        Gain for ``u = K x`` (thesis convention).
    P : (n, n) ndarray
        Stabilizing DARE solution.
    closed_loop_eigenvalues : (n,) ndarray
        Eigenvalues of ``A + BK``.
    """

    K: np.ndarray
    P: np.ndarray
    closed_loop_eigenvalues: np.ndarray


def dlqr(A, B, Q, R, *, rtol: float = 1e-8) -> LQRSolution:
    """Discrete-time LQR gain for ``u = K x`` (thesis convention).

    .. math:: K = -(R + B^\\top P B)^{-1} B^\\top P A

    with ``P`` from :func:`dare` (same checks and errors). This is the gain
    below (2.41). python-control's ``control.dlqr(A, B, Q, R)`` returns ``K_pc``
    for ``u = -K_pc x``; here ``K = -K_pc`` (:func:`python_control_dlqr`;
    ``tests/test_linalg.py`` checks that the two agree).

    Examples
    --------
    >>> import numpy as np
    >>> sol = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> bool(np.isclose(sol.K[0, 0], -sol.P[0, 0] / (1 + sol.P[0, 0])))
    True
    """
    A, B, Q, R = _check_lq_data(A, B, Q, R)
    P = _solve_dare(A, B, Q, R, rtol)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    eig = np.linalg.eigvals(A + B @ K)
    return LQRSolution(K=K, P=P, closed_loop_eigenvalues=eig)


def python_control_dlqr(A, B, Q, R) -> np.ndarray:
    """python-control's gain converted to the ``u = K x`` convention (``-K_pc``).

    Only for cross-checks; :func:`dlqr` is the function to use. The arguments
    are validated as for :func:`dlqr` (shapes, finite, real, ``Q, R >= 0``).
    """
    import control   # python-control costs 1.7 s to import (scipy.signal, matplotlib): only for this check

    K_pc, _, _ = control.dlqr(*lq_matrices(A, B, Q, R))
    return -np.asarray(K_pc)
