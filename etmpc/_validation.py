"""Argument checks in one place (a leaf of :mod:`etmpc`).

Every public function of ``etmpc`` validates its arguments through these
helpers, so that a bad argument gets the same kind of message everywhere: the
argument's name, what was expected, what was given, and how to fix it.

The rule (after python-control's ``exception.py``):

* ``TypeError`` when an argument is of the wrong *kind* (a string where a number
  is wanted, a non-callable where a function is wanted, an object of the wrong
  class);
* ``ValueError`` when it is of the right kind but a wrong *value* (shape, sign,
  range, NaN, complex entries, an unknown option).

Each ``check_*``/``as_*`` helper returns the normalised value (a float array, a
Python ``int`` or ``float``), like python-control's ``_check_shape`` and scipy's
``_are_validate_args``.

Examples
--------
>>> as_vector("x0", [1j, 2])
Traceback (most recent call last):
    ...
ValueError: x0 must be real, got a complex array; pass its real part explicitly if intended
"""

from __future__ import annotations

import numbers
from typing import Any, Callable, Iterable

import numpy as np

__all__ = [
    "as_array",
    "as_matrix",
    "as_vector",
    "box_bounds",
    "check_box",
    "check_callable",
    "check_choice",
    "check_fields",
    "check_instance",
    "check_psd",
    "check_sigma",
    "check_symmetric",
    "int_in_range",
    "lq_matrices",
    "lti_matrices",
    "nonnegative_int",
    "positive_int",
    "positive_scalar",
    "real_scalar",
    "scalar_in",
    "square_matrix",
]


def _real_array(name: str, value) -> np.ndarray:
    """``value`` as a float array; complex -> ValueError, strings and other kinds -> TypeError."""
    arr = np.asarray(value)
    items = list(arr.flat) if arr.dtype.kind == "O" else []  # e.g. None or a string among numbers
    if arr.dtype.kind in "USV" or not all(isinstance(e, numbers.Number) for e in items):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__} {value!r}")
    if np.iscomplexobj(arr) or not all(isinstance(e, numbers.Real) for e in items):
        raise ValueError(f"{name} must be real, got a complex array; pass its real part explicitly if intended")
    try:
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}: {exc}") from exc


def as_array(name: str, value, ndim: int | None = None, *, allow_empty: bool = False,
             finite: bool = True) -> np.ndarray:
    """Return ``value`` as a finite, non-empty float array (with ``ndim`` dimensions, if given).

    Not numeric (e.g. a string): ``TypeError``; complex, empty (unless
    ``allow_empty``), not finite (unless ``finite=False``) or of the wrong
    ``ndim``: ``ValueError`` naming ``name``.
    """
    arr = _real_array(name, value)
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got an array of shape {arr.shape}")
    if arr.size == 0 and not allow_empty:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has non-finite entries")
    return arr


def as_matrix(name: str, value, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``value`` as a finite, non-empty 2-D float array of ``shape`` (``None`` entries are free).

    ``ValueError`` naming ``name`` if ``value`` is complex, empty, not 2-D, not
    finite or of the wrong shape; ``TypeError`` if it is not numeric.

    Examples
    --------
    >>> as_matrix("A", [[1, 2], [3, 4]]).dtype
    dtype('float64')
    >>> as_matrix("B", [[1.0, 2.0]], (2, None))
    Traceback (most recent call last):
        ...
    ValueError: B must have shape (2, None) (None = any), got (1, 2)
    """
    arr = _real_array(name, value)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix, got an array of shape {arr.shape}")
    arr = as_array(name, arr)
    if shape is not None:
        for want, got in zip(shape, arr.shape):
            if want is not None and want != got:
                raise ValueError(f"{name} must have shape {shape} (None = any), got {arr.shape}")
    return arr


def square_matrix(name: str, value, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite square matrix (``n x n``, if ``n`` is given)."""
    M = as_matrix(name, value, None if n is None else (n, n))
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"{name} must be square, got shape {M.shape}")
    return M


def as_vector(name: str, value, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array (of ``size`` entries, if given).

    Examples
    --------
    >>> as_vector("x", [[1], [2]], 2).shape
    (2,)
    """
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

    Examples
    --------
    >>> check_psd("R", np.diag([1.0, 0.0]))                 # singular is fine
    >>> check_psd("R", np.diag([1.0, 0.0]), definite=True)
    Traceback (most recent call last):
        ...
    ValueError: R must be positive definite; its smallest eigenvalue is 0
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
    A = square_matrix("A", A)
    n = A.shape[0]
    B = as_matrix("B", B, (n, None))
    if K is None:
        return A, B
    K = as_matrix("K", K, (B.shape[1], n))
    return A, B, K


def lq_matrices(A, B, Q, R) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate the data of an LQ problem: :func:`lti_matrices` ``A, B``; ``Q`` (n x n) and ``R``
    (m x m) symmetric positive semidefinite (:func:`check_psd`). Returns the four float arrays."""
    A, B = lti_matrices(A, B)
    n, m = B.shape
    Q, R = as_matrix("Q", Q, (n, n)), as_matrix("R", R, (m, m))
    check_psd("Q", Q)
    check_psd("R", R)
    return A, B, Q, R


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


def int_in_range(name: str, value, low: int, high: int, *, what: str = "") -> int:
    """Return ``value`` as an ``int`` after checking ``low <= value <= high``.

    ``what`` names the range in the message (e.g. ``"0..N-1"``).

    Examples
    --------
    >>> int_in_range("m", 5, 0, 4, what="0..N-1")
    Traceback (most recent call last):
        ...
    ValueError: m must lie in 0..N-1 = 0..4, got 5
    """
    out = _integer(name, value, "an integer")
    if not (low <= out <= high):
        raise ValueError(f"{name} must lie in {what + ' = ' if what else ''}{low}..{high}, got {value!r}")
    return out


def real_scalar(name: str, value) -> float:
    """Return ``value`` as a finite ``float``; strings and booleans are refused (``TypeError``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if not (isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf"):
            raise TypeError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def positive_scalar(name: str, value, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite ``float`` > 0 (>= 0 with ``allow_zero``).

    Examples
    --------
    >>> positive_scalar("dt", 0.1)
    0.1
    >>> positive_scalar("dt", float("inf"))
    Traceback (most recent call last):
        ...
    ValueError: dt must be finite, got inf
    """
    out = real_scalar(name, value)
    if out < 0 or (out == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else 'positive'}, got {value!r}")
    return out


def scalar_in(name: str, value, low: float = -np.inf, high: float = np.inf, *,
              open_low: bool = False, open_high: bool = False, why: str = "") -> float:
    """Return ``value`` as a finite ``float`` in the interval from ``low`` to ``high``.

    The ends are closed unless ``open_low``/``open_high``; ``why`` is added to the message.

    Examples
    --------
    >>> scalar_in("kappa", 1.0, 1.0, open_low=True, why=" (a margin for the nonlinearity)")
    Traceback (most recent call last):
        ...
    ValueError: kappa must lie in (1, inf) (a margin for the nonlinearity), got 1.0
    """
    out = real_scalar(name, value)
    below = out <= low if open_low else out < low
    above = out >= high if open_high else out > high
    if below or above:
        interval = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high or high == np.inf else ']'}"
        raise ValueError(f"{name} must lie in {interval}{why}, got {value!r}")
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


def check_instance(name: str, value, cls: type | tuple[type, ...]) -> Any:
    """Raise ``TypeError`` (naming ``name`` and the wanted class) unless ``value`` is a ``cls``."""
    if not isinstance(value, cls):
        want = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        raise TypeError(f"{name} must be a {want}, got {type(value).__name__}")
    return value


def check_choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``; return ``value``."""
    choices = tuple(choices)
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def check_fields(obj, *, positive: Iterable[str] = (), nonnegative: Iterable[str] = ()) -> None:
    """Validate scalar fields of a (frozen) dataclass in place and store them as ``float``.

    For a model's ``__post_init__``: each named field must be a finite real
    number, > 0 if listed in ``positive``, >= 0 if in ``nonnegative``; the message
    names ``Class.field`` (e.g. ``ManipulatorParams.m1 must be positive``).
    """
    cls = type(obj).__name__
    for names, allow_zero in ((positive, False), (nonnegative, True)):
        for name in names:
            out = positive_scalar(f"{cls}.{name}", getattr(obj, name), allow_zero=allow_zero)
            object.__setattr__(obj, name, out)  # frozen dataclasses too


def check_box(lo, hi, *, names: tuple[str, str] = ("lo", "hi"), finite: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Validate a box ``[lo, hi]`` given as two vectors of the same size with ``lo <= hi``.

    Unlike :func:`box_bounds` nothing is broadcast (``check_box([0, 0], [1])`` is a
    ``ValueError``). ``finite=False`` admits infinite (not NaN) ends.
    """
    if finite:
        lo, hi = as_vector(names[0], lo), as_vector(names[1], hi)
    else:
        lo, hi = (_real_array(nm, v).reshape(-1) for nm, v in zip(names, (lo, hi)))
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise ValueError(f"{names[0]} and {names[1]} must not contain NaN")
    if lo.shape != hi.shape or lo.size == 0:
        raise ValueError(f"{names[0]} and {names[1]} must have the same shape, got {lo.shape} and {hi.shape}")
    if np.any(lo > hi):
        raise ValueError(f"need {names[0]} <= {names[1]} entrywise, got {lo.tolist()} and {hi.tolist()}")
    return lo, hi


def box_bounds(name: str, bounds, dim: int, *, finite: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
    """Validate a box ``(lower, upper)`` of scalars or ``dim``-vectors; ``None`` passes through.

    ``finite=True`` also refuses infinite bounds (the PWA big-M constants need them).
    ``ValueError`` naming ``name`` for a wrong shape, NaN (or, with ``finite``,
    infinite) entries or ``lower > upper``.

    Examples
    --------
    >>> lo, hi = box_bounds("u_bounds", (-1.0, 1.0), 2)
    >>> lo.tolist(), hi.tolist()
    ([-1.0, -1.0], [1.0, 1.0])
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
