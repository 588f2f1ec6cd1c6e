"""Argument checks in one place (a leaf of :mod:`etmpc`).

Every public function of ``etmpc`` validates its arguments through these
helpers, so that a bad argument gets the same kind of message everywhere: the
argument's name, what was expected, what was given, and how to fix it.

The rule (after python-control's ``exception.py``):

* ``TypeError`` when an argument is of the wrong *kind* (a string where a number
  is wanted, a non-callable where a function is wanted, an object of the wrong
  class);
* ``ValueError`` when it is of the right kind but a wrong *value* (shape, sign,
  range, NaN, an unknown option).

Each ``check_*``/``as_*`` helper returns the normalised value (a float array, a
Python ``int`` or ``float``), like python-control's ``_check_shape`` and scipy's
``_are_validate_args``.
"""

from __future__ import annotations

import numbers
from typing import Any, Callable, Iterable

import numpy as np

__all__ = [
    "as_matrix",
    "as_vector",
    "box_bounds",
    "check_callable",
    "check_choice",
    "check_psd",
    "check_sigma",
    "check_symmetric",
    "lti_matrices",
    "nonnegative_int",
    "positive_int",
    "positive_scalar",
    "real_scalar",
]


def _real_array(name: str, value) -> np.ndarray:
    arr = np.asarray(value)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got a complex array; pass its real part explicitly if intended")
    try:
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}: {exc}") from exc


def as_matrix(name: str, value, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``value`` as a finite, non-empty 2-D float array, checking its shape.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : array_like
        The matrix.
    shape : tuple, optional
        Expected shape; ``None`` entries are free.

    Raises
    ------
    ValueError
        Naming ``name``, if ``value`` is complex, empty, not 2-D, not finite, or
        has the wrong shape.

    Examples
    --------
    >>> as_matrix("A", [[1, 2], [3, 4]]).dtype
    dtype('float64')
    """
    arr = _real_array(name, value)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix, got an array of shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite entries")
    if shape is not None:
        for want, got in zip(shape, arr.shape):
            if want is not None and want != got:
                raise ValueError(f"{name} must have shape {shape} (None = any), got {arr.shape}")
    return arr


def as_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array (of ``size`` entries, if given)."""
    arr = _real_array(name, value).reshape(-1)
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty")
    if size is not None and arr.size != size:
        raise ValueError(f"{name} must have shape ({size},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def check_symmetric(name: str, M: np.ndarray, tol: float = 1e-10) -> None:
    """Raise ``ValueError`` unless ``M`` is square and symmetric (relative ``tol``)."""
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"{name} must be square, got shape {M.shape}")
    scale = max(1.0, float(np.max(np.abs(M))))
    if np.max(np.abs(M - M.T)) > tol * scale:
        raise ValueError(f"{name} must be symmetric; symmetrise it with ({name} + {name}.T)/2")


def check_psd(name: str, M: np.ndarray, *, definite: bool = False, tol: float = 1e-12) -> None:
    """Raise ``ValueError`` unless ``M`` is symmetric positive semidefinite (or definite).

    The test is on the eigenvalues, relative to the largest magnitude, with
    tolerance ``tol``.
    """
    check_symmetric(name, M)
    eig = np.linalg.eigvalsh((M + M.T) / 2)
    scale = float(np.max(np.abs(eig))) if eig.size else 0.0
    if scale == 0.0:
        if definite:
            raise ValueError(f"{name} must be positive definite; it is the zero matrix")
        return
    if definite and eig.min() <= tol * scale:
        raise ValueError(
            f"{name} must be positive definite; its smallest eigenvalue is {eig.min():.3g}"
        )
    if eig.min() < -tol * scale:
        raise ValueError(
            f"{name} must be positive semidefinite; it has eigenvalue {eig.min():.3g} < 0 (indefinite)"
        )


def lti_matrices(A, B, K=None) -> tuple[np.ndarray, ...]:
    """Validate ``A`` (n x n), ``B`` (n x m) and optionally ``K`` (m x n); return them as arrays."""
    A = as_matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = as_matrix("B", B, (n, None))
    if K is None:
        return A, B
    K = as_matrix("K", K, (B.shape[1], n))
    return A, B, K


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _integer(name: str, value, what: str) -> int:
    if not isinstance(value, numbers.Number):
        raise TypeError(f"{name} must be {what}, got {type(value).__name__} {value!r}")
    if not _is_int(value):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value)


def positive_int(name: str, value) -> int:
    """Return ``value`` as an ``int`` after checking that it is an integer >= 1.

    A non-number raises ``TypeError``; a bool, a float (even ``3.0``) or a value
    below 1 raises ``ValueError``.
    """
    out = _integer(name, value, "a positive integer")
    if out < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return out


def nonnegative_int(name: str, value) -> int:
    """Return ``value`` as an ``int`` after checking that it is an integer >= 0."""
    out = _integer(name, value, "a non-negative integer")
    if out < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return out


def real_scalar(name: str, value) -> float:
    """Return ``value`` as a finite ``float``; strings and booleans are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if not (isinstance(value, np.ndarray) and value.shape == () and np.isrealobj(value)):
            raise TypeError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def positive_scalar(name: str, value, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite ``float`` > 0 (>= 0 with ``allow_zero``)."""
    out = real_scalar(name, value)
    if out < 0 or (out == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else 'positive'}, got {value!r}")
    return out


def check_sigma(sigma) -> float:
    """Return ``sigma`` as a float after checking ``0 < sigma < 1`` (as (2.8) requires)."""
    s = real_scalar("sigma", sigma)
    if not (0.0 < s < 1.0):
        raise ValueError(f"sigma must lie in the open interval (0, 1), as (2.8) requires; got {sigma!r}")
    return s


def check_callable(name: str, fn, *, required: bool = True) -> Callable | None:
    """Raise ``TypeError`` unless ``fn`` is callable (``None`` passes when not ``required``)."""
    if fn is None and not required:
        return None
    if not callable(fn):
        raise TypeError(f"{name} must be callable, got {type(fn).__name__}")
    return fn


def check_choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def box_bounds(name: str, bounds, dim: int, *, finite: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
    """Validate a box ``(lower, upper)`` of scalars or ``dim``-vectors; ``None`` passes through.

    ``finite=True`` also refuses infinite bounds (the PWA big-M constants need them).

    Raises
    ------
    ValueError
        Naming ``name``, for a wrong shape, NaN (or, with ``finite``, infinite)
        entries or ``lower > upper``.
    """
    if bounds is None:
        return None
    try:
        lo, hi = bounds
        lo, hi = (_real_array(name, b) for b in (lo, hi))
        lo, hi = (np.broadcast_to(b.reshape(-1) if b.size == dim else b, (dim,)).copy() for b in (lo, hi))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be (lower, upper) with scalars or {dim}-vectors: {exc}") from exc
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise ValueError(f"{name} has NaN entries")
    if finite and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError(f"{name} must be finite, got ({lo.tolist()}, {hi.tolist()})")
    if np.any(lo > hi):
        raise ValueError(f"{name}: lower bound above upper bound: {lo} > {hi}")
    return lo, hi
