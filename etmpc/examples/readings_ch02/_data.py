"""The printed data of (2.40)-(2.41), their misprints, and the closed loops of one reading (internal).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ... import linalg, models
from ..._validation import check_choice
from ...errors import RUN_FAILURES, is_run_failure
from ...analysis import matrix_misprints, scalar_misprints

__all__ = ["PrintedData", "data_misprints", "printed_data"]


# ---------------------------------------------------------------- the printed data


@dataclass(frozen=True, eq=False)
class PrintedData:
    """The data of the example (2.40)-(2.41): ``A, B, Q, R``, ``sigma`` and ``x0`` (compared by identity)."""

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    sigma: float
    x0: np.ndarray

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The plant (2.40), ``x+ = Ax + Bu``."""
        return self.A @ x + self.B @ u


def printed_data() -> PrintedData:
    """The data as printed (:func:`etmpc.models.example_2_40`)."""
    ex = models.example_2_40()
    return PrintedData(ex.A, ex.B, ex.Q, ex.R, float(ex.sigma), ex.x0)


def _common_entry(M: np.ndarray) -> float | None:
    """The value of every nonzero entry of ``M``, if they are all equal (``0.01`` for ``0.01 * ones``)."""
    nz = M[M != 0]
    return float(nz[0]) if nz.size and np.all(nz == nz[0]) else None


def _matrix_variants(M: np.ndarray, *, symmetric: bool) -> dict[str, np.ndarray]:
    """:func:`matrix_misprints` of ``M`` and, for ``c`` times a 0/1 pattern, of the pattern.

    ``R = [[0.01, 0.01], [0.01, 0.01]]`` is ``0.01`` times a matrix of ones: the
    structural misprints of the pattern (ones read for an identity) are added,
    scaled. For a weight (``symmetric``) only the symmetric part enters
    ``x'Qx``, so a misprinted off-diagonal entry is read symmetrised.
    """
    c = _common_entry(M)
    pattern = matrix_misprints(M / c, entries=False) if c is not None else {}
    variants = {"as printed": M, **{k: c * S for k, S in pattern.items() if k != "as printed"}}
    for label, V in matrix_misprints(M).items():   # the structural variants first: their label wins
        variants.setdefault(label, V)
    out: dict[str, np.ndarray] = {}
    for label, V in variants.items():
        V = np.atleast_2d(V)
        if symmetric and not np.array_equal(V, V.T):
            V, label = (V + V.T) / 2, f"{label} (symmetric part)"
        if V.shape == M.shape and not any(np.array_equal(V, W) for W in out.values()):
            out[label] = V
    return out


def data_misprints(fields=("A", "B", "Q", "R", "sigma"), data: PrintedData | None = None) -> dict[str, PrintedData]:
    """The printed data and every variant with **one** extraction error, by field.

    Generated systematically (:func:`~etmpc.analysis.matrix_misprints`,
    :func:`~etmpc.analysis.scalar_misprints`): each entry of ``A``, ``B``,
    ``Q``, ``R`` (and ``x0``) and ``sigma`` with a lost or gained sign, a lost
    or doubled digit, a moved decimal point or transposed digits; a transposed
    matrix; ``Q = 0.001 I`` and ``R = 0.01 * ones`` with the identity and the
    matrix of ones exchanged. The first entry is ``"as printed"``.

    Examples
    --------
    >>> v = data_misprints()
    >>> list(v)[0], v["R: ones read as identity"].R.tolist()
    ('as printed', [[0.01, 0.0], [0.0, 0.01]])
    """
    data = data if data is not None else printed_data()
    out = {"as printed": data}
    for name in fields:
        check_choice("field", name, ("A", "B", "Q", "R", "sigma", "x0"))
        value = getattr(data, name)
        if name == "sigma":
            variants = {k: v for k, v in scalar_misprints(f"{value:g}").items()}
        elif name == "x0":
            variants = {k: v.ravel() for k, v in matrix_misprints(value).items() if k != "transposed"}
        else:
            variants = _matrix_variants(value, symmetric=name in ("Q", "R"))
        for label, v in variants.items():
            if label != "as printed":
                out[f"{name}: {label}"] = dataclasses.replace(data, **{name: v})
    return out


# ---------------------------------------------------------------- the loop of one reading


@dataclass(frozen=True, eq=False)
class _Loop:
    """The LQR loop of one data reading (``u = Kx``, ``K = sign * K_LQR``)."""

    data: PrintedData
    K: np.ndarray
    P: np.ndarray
    Q_tilde: np.ndarray

    @property
    def Acl(self) -> np.ndarray:
        return self.data.A + self.data.B @ self.K


class _Loops:
    """The loops of the data readings, solved once each (a failure is kept and raised again)."""

    def __init__(self, data: dict[str, PrintedData]):
        self.data = data
        self._cache: dict[tuple, Any] = {}

    def _cached(self, key: tuple, make: Callable[[], Any]) -> Any:
        if key not in self._cache:
            try:
                self._cache[key] = make()
            except RUN_FAILURES as exc:   # a failed reading is kept and raised again; a bug is raised now
                if not is_run_failure(exc):
                    raise
                self._cache[key] = exc
        value = self._cache[key]
        if isinstance(value, Exception):
            raise value
        return value

    def loop(self, label: str, sign: int = 1) -> _Loop:
        def make():
            d = self.data[label]
            lqr = linalg.dlqr(d.A, d.B, d.Q, d.R)
            K = sign * lqr.K
            Acl = d.A + d.B @ K
            return _Loop(d, K, lqr.P, lqr.P - Acl.T @ lqr.P @ Acl)      # (2.42)
        return self._cached(("loop", label, sign), make)

    def lyapunov_P(self, label: str, sign: int) -> np.ndarray:
        """``P`` of (2.14), ``(A+BK)'P(A+BK) - P = -Q``, with the LQR weight ``Q``."""
        lp = self.loop(label, sign)
        return self._cached(("lyap", label, sign), lambda: linalg.dlyap(lp.Acl, lp.data.Q))


