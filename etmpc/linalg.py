"""Matrix equations and LQR: thin, validated wrappers with residual checks.

Sign convention
---------------
Every gain returned here is for the control law ``u = K x`` (the thesis's
convention, e.g. below (2.41)): ``K = -(R + B'PB)^{-1} B'PA``. python-control's
``control.dlqr`` returns the gain for ``u = -K x``; :func:`dlqr` negates it.

Each solve checks its own residual and raises :class:`ResidualError` if the
relative residual exceeds ``rtol``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from ._validation import as_matrix, check_psd, check_symmetric, lti_matrices
from .errors import ResidualError

__all__ = [
    "LQRSolution",
    "ResidualError",
    "check_stabilizable",
    "dare",
    "dlqr",
    "dlyap",
    "python_control_dlqr",
    "spectral_radius",
]


def spectral_radius(M: np.ndarray) -> float:
    """Largest eigenvalue magnitude of a square matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(M, dtype=float)))))


def check_stabilizable(A: np.ndarray, B: np.ndarray, tol: float = 1e-9) -> None:
    """Raise ``ValueError`` unless ``(A, B)`` is stabilizable in discrete time.

    PBH test: ``rank [A - lambda I, B] = n`` for every eigenvalue with
    ``|lambda| >= 1``.
    """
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


def _relres(residual: np.ndarray, *terms: np.ndarray) -> float:
    """Residual norm relative to the largest term (no absolute floor: scale-invariant)."""
    scale = max(float(np.linalg.norm(t)) for t in terms)
    res = float(np.linalg.norm(residual))
    return res if scale == 0.0 else res / scale


def _square(name: str, M: np.ndarray) -> None:
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"{name} must be square, got shape {M.shape}")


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
    ``A X A' - X + Q = 0``; here ``A'`` is passed to it.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.5, 0.1], [0.0, 0.3]]); Q = np.eye(2)
    >>> P = dlyap(A, Q)
    >>> bool(np.allclose(A.T @ P @ A - P + Q, 0))
    True
    """
    A = as_matrix("A", A)
    _square("A", A)
    n = A.shape[0]
    Q = as_matrix("Q", Q, (n, n))
    check_symmetric("Q", Q)
    rho = spectral_radius(A)
    if rho >= 1:
        raise ValueError(f"A must be Schur (spectral radius < 1) for dlyap; it is {rho:.4g}")
    P = scipy.linalg.solve_discrete_lyapunov(A.T, Q)
    P = (P + P.T) / 2
    res = _relres(A.T @ P @ A - P + Q, A.T @ P @ A, P, Q)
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
        example (2.40)) as long as ``R + B'PB`` is positive definite, which holds
        when ``B`` has full column rank and ``P`` is positive definite; the
        solve checks it.
    rtol : float
        Tolerance on the relative residual.

    Returns
    -------
    P : (n, n) ndarray

    Raises
    ------
    ValueError
        Bad shapes, indefinite ``Q`` or ``R``, unstabilizable ``(A, B)``, or
        ``R + B'PB`` singular.
    ResidualError
        If the residual exceeds ``rtol``.

    Examples
    --------
    >>> import numpy as np
    >>> P = dare([[1.0]], [[1.0]], [[1.0]], [[1.0]])   # scalar: P^2 - P - 1 = 0
    >>> bool(np.isclose(P[0, 0], (1 + 5 ** 0.5) / 2))
    True
    """
    A, B, Q, R = _check_lq_data(A, B, Q, R)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    P = (P + P.T) / 2
    G = R + B.T @ P @ B
    check_psd("R + B'PB", G, definite=True)
    APA = A.T @ P @ A
    res = _relres(APA - A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A) + Q - P, APA, P, Q)
    if res > rtol:
        raise ResidualError(f"dare residual {res:.2e} > rtol {rtol:.1e}")
    K = -np.linalg.solve(G, B.T @ P @ A)
    rho = spectral_radius(A + B @ K)
    if rho >= 1:
        raise ValueError(
            f"the DARE solution found is not stabilizing (spectral radius of A + BK = {rho:.6g}); "
            "(Q, A) is probably not detectable: weight every unstable or marginal mode in Q"
        )
    return P


def _check_lq_data(A, B, Q, R):
    A, B = lti_matrices(A, B)
    n, m = B.shape
    Q = as_matrix("Q", Q, (n, n))
    R = as_matrix("R", R, (m, m))
    check_psd("Q", Q)
    check_psd("R", R)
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

    with ``P`` from :func:`dare`. This is the gain below (2.41). python-control's
    ``control.dlqr(A, B, Q, R)`` returns ``K_pc`` for ``u = -K_pc x``; here
    ``K = -K_pc`` (:func:`python_control_dlqr`; ``tests/test_linalg.py`` checks
    that the two agree).

    Examples
    --------
    >>> import numpy as np
    >>> sol = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> bool(np.isclose(sol.K[0, 0], -sol.P[0, 0] / (1 + sol.P[0, 0])))
    True
    """
    A, B, Q, R = _check_lq_data(A, B, Q, R)
    P = dare(A, B, Q, R, rtol=rtol)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    eig = np.linalg.eigvals(A + B @ K)
    return LQRSolution(K=K, P=P, closed_loop_eigenvalues=eig)


def python_control_dlqr(A, B, Q, R) -> np.ndarray:
    """python-control's gain converted to the ``u = K x`` convention (``-K_pc``).

    Only for cross-checks; :func:`dlqr` is the function to use.
    """
    K_pc, _, _ = control.dlqr(np.asarray(A, float), np.asarray(B, float), np.asarray(Q, float),
                              np.asarray(R, float))
    return -np.asarray(K_pc)
