"""Certified constants of the examples: every constant of a guarantee as ``[lower, upper]`` with its method.

A Lipschitz constant enters the guarantees of Chapter 3 ((3.11), (3.12),
(3.15), (3.29), the radii of ``B_j``) as an *upper* bound; a sampled maximum is
only a lower one. :class:`Interval` keeps both ends and how each was obtained;
:func:`lipschitz_interval` takes them from :func:`etmpc.analysis.lipschitz_bound`
(multi-start local maximisation below, interval arithmetic with branch and bound
above); the derived constants follow by monotonicity
(:func:`L_Z_intervals`: increasing in ``L_V, L_f, L_c``; :func:`bound_intervals`
for (3.11) and (3.12): decreasing in ``L_V, L_f``; :func:`radius_intervals`:
increasing in ``L_f``). An end that is not finite stays ``inf`` (an upper bound)
or ``0`` (a lower bound of a constant that decreases in it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from ..analysis import CertifiedBound, lipschitz_bound
from ..theory import L_Z_sequence, ball_radii, disturbance_bounds_312, feasibility_error_bounds

__all__ = ["Interval", "constants_text"]


@dataclass(frozen=True)
class Interval:
    """``lower <= c <= upper`` for a constant ``c`` of a guarantee, with the method.

    Attributes
    ----------
    lower, upper : float
        ``upper`` may be ``inf`` (no finite bound was obtained).
    method : str
        How the ends were obtained (printed with the value).
    """

    lower: float
    upper: float
    method: str

    def __post_init__(self) -> None:
        lo, hi = float(self.lower), float(self.upper)
        if math.isnan(lo) or math.isnan(hi) or lo > hi * (1 + 1e-12) + 1e-300:
            raise ValueError(f"need lower <= upper, got [{lo}, {hi}]")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @classmethod
    def exact(cls, value: float, method: str) -> Interval:
        """A constant known exactly (``lower = upper``)."""
        return cls(value, value, method)

    @property
    def finite(self) -> bool:
        """Whether the upper end is finite."""
        return math.isfinite(self.upper)

    def text(self, spec: str = ".4g") -> str:
        """``"[lower, upper]"``, ``"[lower, inf)"``, or the value alone when exact.

        Examples
        --------
        >>> Interval(1.0, 2.5, "m").text(), Interval(36.94, np.inf, "m").text(), Interval.exact(0.8, "m").text()
        ('[1, 2.5]', '[36.94, inf)', '0.8 (exact)')
        """
        if self.lower == self.upper:
            return f"{self.lower:{spec}} (exact)"
        upper = f"{self.upper:{spec}}]" if self.finite else "inf)"
        return f"[{self.lower:{spec}}, {upper}"


def lipschitz_interval(bound: CertifiedBound, what: str = "") -> Interval:
    """An :class:`Interval` from :func:`etmpc.analysis.lipschitz_bound` (its method and budget named)."""
    state = "converged" if bound.converged else f"budget of {bound.n_boxes} boxes spent"
    return Interval(bound.lower, bound.upper,
                    f"{what}lower: multi-start local max of ||J||_2; upper: interval arithmetic, "
                    f"branch and bound ({state})")


def certified_lipschitz(f: Callable, n: int, m: int, x_max, u_lo, u_hi, *, what: str = "",
                        **kwargs) -> tuple[CertifiedBound, Interval]:
    """``lipschitz_bound`` of ``f`` in ``x`` on ``|x_i| <= x_max_i`` times ``[u_lo, u_hi]``, and its interval."""
    x_max = np.asarray(x_max, dtype=float)
    b = lipschitz_bound(f, n, m, -x_max, x_max, u_lo, u_hi, **kwargs)
    return b, lipschitz_interval(b, what)


def quadratic_gradient_bound(M: np.ndarray, x_max, u_dim: int, what: str) -> Interval:
    """``sup ||2 M x||`` on the box ``|x_i| <= x_max_i``: the Lipschitz constant of ``x'Mx`` there.

    Certified by :func:`etmpc.analysis.lipschitz_bound` on the gradient (linear
    in ``x``, so interval arithmetic is exact up to rounding).
    """
    import casadi as ca

    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    b = lipschitz_bound(lambda x, u: ca.bilin(M, x, x), n, u_dim, -np.asarray(x_max), np.asarray(x_max),
                        np.zeros(u_dim), np.zeros(u_dim))
    return lipschitz_interval(b, what)


def _at(fn: Callable, *args: float) -> float:
    return fn(*args) if all(math.isfinite(a) for a in args) else math.inf


def L_Z_intervals(L_V: Interval, L_f: Interval, L_c: Interval, N: int) -> tuple[Interval, ...]:
    """``L_{Z_m}`` of (3.15), ``m = 0..N-1``: increasing in ``L_V``, ``L_f``, ``L_c``, so the ends map to ends."""
    lo = L_Z_sequence(L_V.lower, L_f.lower, L_c.lower, N)
    hi = (L_Z_sequence(L_V.upper, L_f.upper, L_c.upper, N) if L_V.finite and L_f.finite and L_c.finite
          else (math.inf,) * N)
    return tuple(Interval(a, b, "(3.15) at the ends of L_V, L_f, L_c (increasing in each)") for a, b in zip(lo, hi))


def bound_intervals(which: str, alpha: float, alpha_v: float, L_V: Interval, L_f: Interval,
                    N: int) -> tuple[Interval, ...]:
    """(3.11) (``which="3.11"``) or (3.12) (``"3.12"``), ``m = 0..N-1``: decreasing in ``L_V`` and ``L_f``.

    The lower end uses the upper ends of ``L_V, L_f`` (``0`` where one is
    ``inf``): it is the certified bound; the upper end uses their lower ends.
    """
    fn = {"3.11": feasibility_error_bounds, "3.12": disturbance_bounds_312}[which]
    hi = fn(alpha, alpha_v, L_V.lower, L_f.lower, N)
    if L_V.finite and L_f.finite:
        lo = fn(alpha, alpha_v, L_V.upper, L_f.upper, N)
    else:   # L_f^(N-1-m) = inf makes the bound 0, except at m = N-1 for (3.11), where L_f^0 = 1
        lo = tuple(0.0 if (which == "3.12" or m < N - 1 or not L_V.finite) else
                   feasibility_error_bounds(alpha, alpha_v, L_V.upper, 1.0, N)[m] for m in range(N))
    return tuple(Interval(a, b, f"({which}) at the ends of L_V, L_f (decreasing in each)") for a, b in zip(lo, hi))


def radius_intervals(L_f: Interval, gamma: float, J: int) -> tuple[Interval, ...]:
    """Radii of ``B_j`` (Lemma 1), ``j = 1..J``, for ``||w|| <= gamma``: increasing in ``L_f``."""
    lo = ball_radii(L_f.lower, gamma, J)
    hi = ball_radii(L_f.upper, gamma, J) if L_f.finite else np.r_[gamma, np.full(J - 1, np.inf)][:J]
    return tuple(Interval(a, b, "Lemma 1 at the ends of L_f (increasing in it)") for a, b in zip(lo, hi))


def constants_text(constants: Mapping[str, Interval], spec: str = ".4g") -> str:
    """One line per constant: ``name  [lower, upper]  method``, aligned."""
    if not constants:
        return ""
    w = max(len(k) for k in constants)
    vals = {k: v.text(spec) for k, v in constants.items()}
    wv = max(len(v) for v in vals.values())
    return "\n".join(f"{k:<{w}}  {vals[k]:<{wv}}  {c.method}" for k, c in constants.items())
