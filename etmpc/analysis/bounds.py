"""Certified constants: a Lipschitz constant used in a guarantee is an upper bound.

A sampled maximum of ``||df/dx||`` over ``X x U`` is only a *lower* bound of
the Lipschitz constant ``L_f`` of Lemma 1; the guarantees of Chapter 3 ((3.11),
(3.12), (3.15), (3.29)) need an *upper* bound. :func:`certified_max_norm` gives
both, as an interval ``[lower, upper]``:

* **lower**: the largest ``||J(z)||_2`` found by sampling and multi-start local
  maximisation (scipy ``minimize`` from the best samples); it is attained at a
  point of the box, so the true maximum is at least this;
* **upper**: interval arithmetic over a subdivided box. The CasADi expression
  graph of ``J`` is evaluated on intervals (:func:`interval_eval`, every
  operation rounded outward by one ulp), which bounds every entry of ``J`` on a
  sub-box; with the midpoint ``J_c`` and radius ``J_r`` of those bounds,
  ``||J||_2 <= min(||J_c||_2 + ||J_r||_2, || |J|_max ||_2)`` (the triangle
  inequality; the spectral norm is monotone on nonnegative matrices), so the largest such
  value over the sub-boxes bounds ``||J(z)||_2`` on the whole box. The sub-box
  with the largest bound is split along its widest side until
  ``upper / lower <= ratio`` or the budget ``max_boxes`` is spent
  (branch and bound; sub-boxes whose bound is below ``ratio * lower`` are
  closed).

By the mean value theorem on a convex box, ``sup ||J||_2`` is the Lipschitz
constant of the map in the Euclidean norm (:func:`lipschitz_bound`). That
function checks first that the traced CasADi graph *is* the model (it agrees
with the model evaluated on numbers at a few seeded points of the box), and
refuses operations whose CasADi derivative is zero where the model jumps
(``floor``, ``ceil``, ``fmod``, ``sign``, comparisons, ...): a Jacobian that
misses a jump bounds nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from .._validation import as_vector, positive_int, real_scalar

__all__ = ["CertifiedBound", "certified_max_norm", "interval_eval", "lipschitz_bound"]


# ---------------------------------------------------------------- interval arithmetic

def _down(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, -np.inf)


def _up(x: np.ndarray) -> np.ndarray:
    return np.nextafter(x, np.inf)


def _mul(a, b, c, d):
    p1, p2, p3, p4 = a * c, a * d, b * c, b * d
    if np.isnan(p1 + p2 + p3 + p4).any():   # 0 * inf (or inf - inf in the test): the general form
        p = np.stack([p1, p2, p3, p4])
        p = np.where(np.isnan(p), 0.0, p)  # 0 * inf inside an interval product
        return p.min(0), p.max(0)
    return (np.minimum(np.minimum(p1, p2), np.minimum(p3, p4)),
            np.maximum(np.maximum(p1, p2), np.maximum(p3, p4)))


def _inv(c, d):
    lo, hi = 1.0 / d, 1.0 / c
    bad = (c <= 0) & (d >= 0)
    return np.where(bad, -np.inf, lo), np.where(bad, np.inf, hi)


def _sq(a, b):
    lo = np.where(a >= 0, a * a, np.where(b <= 0, b * b, 0.0))
    return lo, np.maximum(a * a, b * b)


def _has_extremum(a, b, phase: float) -> np.ndarray:
    """Whether ``[a, b]`` may hold a point ``phase + 2 k pi`` (k integer), decided conservatively.

    ``t = (x - phase) / (2 pi)`` is computed in floating point, with an absolute error below
    ``1e-13 (1 + |t|)``; the test widens ``[t_a, t_b]`` by that much, so a critical point is
    never missed (one found too many only loosens the bound to the extreme value +-1)."""
    ta, tb = (a - phase) / (2 * np.pi), (b - phase) / (2 * np.pi)
    slack = 1e-13 * (1 + np.maximum(abs(ta), abs(tb)))
    return np.floor(tb + slack) >= np.ceil(ta - slack)


def _periodic(fn, a, b, max_at: float, min_at: float):
    """Enclosure of ``sin`` or ``cos`` on ``[a, b]``: the endpoint values, widened to +-1 where a maximum
    (``max_at + 2 k pi``) or a minimum (``min_at + 2 k pi``) may lie inside; ``[-1, 1]`` when unbounded
    or at least one period wide."""
    finite = np.isfinite(a) & np.isfinite(b)
    a, b = np.where(finite, a, 0.0), np.where(finite, b, 2 * np.pi)   # unbounded: [-1, 1]
    fa, fb = fn(a), fn(b)
    lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
    wide = (b - a) >= 2 * np.pi
    hi = np.where(_has_extremum(a, b, max_at) | wide, 1.0, hi)
    lo = np.where(_has_extremum(a, b, min_at) | wide, -1.0, lo)
    return lo, hi


def _sin(a, b):
    return _periodic(np.sin, a, b, np.pi / 2, -np.pi / 2)


def _cos(a, b):
    """``cos`` directly (maxima at ``2 k pi``, minima at ``pi + 2 k pi``), not as ``sin(x + pi/2)``:
    the shifted argument is rounded, which moves the extrema for large ``|x|``."""
    return _periodic(np.cos, a, b, 0.0, np.pi)


def _sign(a, b):
    """Set-valued ``sign`` (Clarke's generalised derivative of ``fabs``): ``[-1, 1]`` wherever the interval
    touches 0, so a kink is never given a zero derivative. It also encloses the values of ``sign``."""
    return np.where(a > 0, 1.0, -1.0), np.where(b < 0, -1.0, 1.0)


def _monotone(fn):
    return lambda a, b: (fn(a), fn(b))


_UNARY = {
    ca.OP_NEG: lambda a, b: (-b, -a),
    ca.OP_SQ: _sq,
    ca.OP_TWICE: lambda a, b: (2 * a, 2 * b),
    ca.OP_SQRT: lambda a, b: (np.sqrt(np.maximum(a, 0.0)), np.sqrt(np.maximum(b, 0.0))),
    ca.OP_SIN: _sin,
    ca.OP_COS: _cos,
    ca.OP_EXP: _monotone(np.exp),
    ca.OP_LOG: lambda a, b: (np.log(np.maximum(a, 0.0)), np.log(np.maximum(b, 0.0))),
    ca.OP_TANH: _monotone(np.tanh),
    ca.OP_ATAN: _monotone(np.arctan),
    ca.OP_INV: lambda a, b: _inv(a, b),
    ca.OP_FABS: lambda a, b: (np.where((a <= 0) & (b >= 0), 0.0, np.minimum(abs(a), abs(b))),
                              np.maximum(abs(a), abs(b))),
    ca.OP_SIGN: _sign,
    ca.OP_ASSIGN: lambda a, b: (a, b),
}


def _int_pow(a, b, k):
    """``x^k`` on ``[a, b]`` for integers ``k`` (an array, one per box; any sign of ``x`` and ``k``)."""
    kabs = np.abs(k)
    pa, pb = a**kabs, b**kabs
    even = kabs % 2 == 0
    # |k| even: the minimum is at the point nearest 0; odd: monotone
    lo = np.where(even, np.where(a >= 0, pa, np.where(b <= 0, pb, 0.0)), pa)
    hi = np.where(even, np.maximum(pa, pb), pb)
    lo, hi = np.where(kabs == 0, 1.0, lo), np.where(kabs == 0, 1.0, hi)   # x^0 = 1 (as CasADi)
    il, ih = _inv(_down(lo), _up(hi))
    return np.where(k < 0, _down(il), lo), np.where(k < 0, _up(ih), hi)


def _pow(a, b, c, d):
    """``x^y`` on ``[a, b] x [c, d]``, per box.

    * ``y`` a single integer ``k`` on the box: :func:`_int_pow`, for every sign of ``x``;
    * otherwise, where ``a >= 0``: ``exp(y log x)``, each step rounded outward (``0^y`` included,
      through ``log 0 = -inf``);
    * otherwise (``x`` may be negative and ``y`` is not one integer): the real power is undefined
      (NaN in CasADi) at some points, and the enclosure is ``(-inf, inf)`` -- never a finite interval
      that misses the defined values (such as ``(-1.5)^2`` for ``y`` in ``[2, 3]``).
    """
    integer = (c == d) & np.isfinite(c) & (c == np.round(np.where(np.isfinite(c), c, 0.0)))
    k = np.where(integer, c, 0.0)
    il, ih = _int_pow(a, b, k)
    with np.errstate(divide="ignore"):
        ll, lh = _down(np.log(np.maximum(a, 0.0))), _up(np.log(np.maximum(b, 0.0)))
    pl, ph = _mul(c, d, ll, lh)
    el, eh = np.exp(_down(pl)), np.exp(_up(ph))
    lo = np.where(integer, il, np.where(a >= 0, el, -np.inf))
    hi = np.where(integer, ih, np.where(a >= 0, eh, np.inf))
    return lo, hi


def _no_nan(lo, hi):
    """``inf - inf`` (two unbounded ends of opposite signs) bounds nothing: ``-inf`` below, ``inf`` above."""
    return np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi)


def _binary(op, a, b, c, d):
    if op == ca.OP_ADD:
        return _no_nan(a + c, b + d)
    if op == ca.OP_SUB:
        return _no_nan(a - d, b - c)
    if op == ca.OP_MUL:
        return _mul(a, b, c, d)
    if op == ca.OP_DIV:
        il, ih = _inv(c, d)
        return _mul(a, b, _down(il), _up(ih))
    if op == ca.OP_FMIN:
        return np.minimum(a, c), np.minimum(b, d)
    if op == ca.OP_FMAX:
        return np.maximum(a, c), np.maximum(b, d)
    if op in (ca.OP_CONSTPOW, ca.OP_POW):
        return _pow(a, b, c, d)
    raise NotImplementedError(f"interval evaluation of CasADi operation {op} is not implemented")


_K_CONST, _K_INPUT, _K_OUTPUT, _K_UNARY, _K_BINARY = range(5)
_PROGRAMS: dict[int, tuple] = {}


def _program(fn: ca.Function) -> tuple[list, int, ca.Sparsity]:
    """The instructions of ``fn`` decoded once (``(kind, op, out, in0, in1, constant)``), its
    work vector size and output sparsity; cached per function object (the function is kept
    with its entry, so its ``id`` is not reused while the entry exists)."""
    hit = _PROGRAMS.get(id(fn))
    if hit is not None and hit[0] is fn:
        return hit[1]
    program = []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        i_in, i_out = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_CONST:
            program.append((_K_CONST, op, i_out[0], 0, 0, fn.instruction_constant(k)))
        elif op == ca.OP_INPUT:
            program.append((_K_INPUT, op, i_out[0], i_in[1], 0, None))
        elif op == ca.OP_OUTPUT:
            program.append((_K_OUTPUT, op, i_out[1], i_in[0], 0, None))
        elif op in _UNARY:
            program.append((_K_UNARY, _UNARY[op], i_out[0], i_in[0], 0, None))
        else:
            program.append((_K_BINARY, op, i_out[0], i_in[0], i_in[1], None))
    entry = (program, fn.sz_w(), fn.sparsity_out(0))
    _PROGRAMS[id(fn)] = (fn, entry)
    return entry


def _run_program(program: list, lo, hi, wl, wh, ol, oh) -> None:
    """Evaluate a decoded program on the boxes (work vectors ``wl``/``wh``, outputs ``ol``/``oh``)."""
    for kind, op, o, i0, i1, v in program:
        if kind == _K_CONST:
            wl[o], wh[o] = v, v
        elif kind == _K_INPUT:
            wl[o], wh[o] = lo[:, i0], hi[:, i0]
        elif kind == _K_OUTPUT:
            ol[o], oh[o] = wl[i0], wh[i0]
        else:
            if kind == _K_UNARY:
                rl, rh = op(wl[i0], wh[i0])
            else:
                rl, rh = _binary(op, wl[i0], wh[i0], wl[i1], wh[i1])
            wl[o], wh[o] = _down(np.minimum(rl, rh)), _up(np.maximum(rl, rh))


def interval_eval(fn: ca.Function, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of every output entry of an SX function over boxes ``[lo, hi]``.

    Parameters
    ----------
    fn : casadi.Function
        An SX function of one input (a column of ``n`` entries) and one output.
    lo, hi : (B, n) array_like
        ``B`` boxes, evaluated at once.

    Returns
    -------
    lo, hi : (B, rows, cols) ndarray
        Entrywise bounds of the (dense) output on each box, rounded outward.

    Notes
    -----
    Each box is evaluated with its own data (no operation looks at another box). Operations where
    care is needed:

    * ``pow(x, y)``: an integer ``y`` (a single integer on the box) is exact for either sign of ``x``
      (``x^2`` on ``[-2, -1]`` is ``[1, 4]``; a negative power of an interval holding 0 is
      ``(-inf, inf)``); otherwise ``exp(y log x)`` where ``x >= 0``, and ``(-inf, inf)`` where ``x``
      may be negative (the real power is NaN there: nothing finite is claimed, no NaN is returned);
    * ``sin``, ``cos``: each evaluated directly, its extrema located conservatively (never missed,
      for any size of ``x``);
    * ``sign``: the set ``[-1, 1]`` on any interval that touches 0 (it encloses ``sign``'s values, and
      is Clarke's generalised derivative of ``fabs``, which is what it bounds inside a Jacobian);
    * ``inf - inf`` gives ``(-inf, inf)``; ``0 * inf`` inside a product is 0.

    Operations without an interval form here (comparisons, ``floor``, ...) raise
    ``NotImplementedError``.

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> f = ca.Function("f", [x], [x * x - 2 * x])     # dependency: [0, 1] -> [-2, 1]
    >>> l, h = interval_eval(f, [[0.0]], [[1.0]])
    >>> float(l[0, 0, 0]) <= -1.0 and float(h[0, 0, 0]) >= 0.0
    True
    """
    if not isinstance(fn, ca.Function) or not fn.is_a("SXFunction"):
        raise TypeError("fn must be a casadi.Function built from SX symbols")
    if fn.n_in() != 1 or fn.n_out() != 1:
        raise ValueError(f"fn must have one input and one output, got {fn.n_in()} and {fn.n_out()}")
    lo = np.atleast_2d(np.asarray(lo, dtype=float))
    hi = np.atleast_2d(np.asarray(hi, dtype=float))
    n = fn.nnz_in(0)
    if lo.shape != hi.shape or lo.shape[1] != n:
        raise ValueError(f"lo and hi must have shape (B, {n}), got {lo.shape} and {hi.shape}")
    if np.any(lo > hi):
        raise ValueError("lo must be <= hi entrywise")
    B = lo.shape[0]
    program, n_work, out_sp = _program(fn)
    wl = np.zeros((n_work, B))
    wh = np.zeros((n_work, B))
    ol = np.zeros((out_sp.nnz(), B))
    oh = np.zeros((out_sp.nnz(), B))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):   # handled where they arise
        _run_program(program, lo, hi, wl, wh, ol, oh)
    rows, cols = out_sp.size()
    dl = np.zeros((B, rows, cols))
    dh = np.zeros((B, rows, cols))
    r, c = out_sp.get_triplet()
    dl[:, r, c], dh[:, r, c] = ol.T, oh.T
    return dl, dh


# ---------------------------------------------------------------- branch and bound


@dataclass(frozen=True)
class CertifiedBound:
    """``lower <= sup_{z in box} ||M(z)||_2 <= upper``.

    Attributes
    ----------
    lower : float
        Attained at :attr:`argmax` (sampling + multi-start local maximisation).
    upper : float
        Interval arithmetic over :attr:`n_boxes` sub-boxes (certified up to the
        accuracy of NumPy's elementary functions and LAPACK's singular values:
        one ulp of outward rounding per operation). ``inf`` when no finite
        bound was reached within the budget (an interval that holds a zero
        divisor on every remaining sub-box).
    argmax : ndarray
        The point where ``lower`` is attained.
    n_boxes : int
        Sub-boxes evaluated.
    converged : bool
        Whether ``upper / lower <= ratio_target`` was reached within the budget.
    ratio_target : float
    method : str
    """

    lower: float
    upper: float
    argmax: np.ndarray
    n_boxes: int
    converged: bool
    ratio_target: float
    method: str = "multi-start local max (lower); interval arithmetic, branch and bound (upper)"

    @property
    def ratio(self) -> float:
        return self.upper / self.lower if self.lower > 0 else np.inf

    @property
    def interval(self) -> tuple[float, float]:
        return self.lower, self.upper

    def __str__(self) -> str:
        state = "" if self.converged else f", budget spent at ratio {self.ratio:.3g}"
        return f"[{self.lower:.4g}, {self.upper:.4g}] ({self.n_boxes} boxes{state})"


def _spectral(M: np.ndarray) -> np.ndarray:
    return np.linalg.svd(M, compute_uv=False)[..., 0]


def certified_max_norm(matrix: ca.Function, lo, hi, *, ratio: float = 1.1, max_boxes: int = 200_000,
                       batch: int = 256, n_samples: int = 2000, n_starts: int = 8, seed: int = 0) -> CertifiedBound:
    """``[lower, upper]`` of ``max_{z in [lo, hi]} ||M(z)||_2`` for an SX matrix function ``M``.

    Parameters
    ----------
    matrix : casadi.Function
        ``z -> M(z)``, SX, one input of ``n`` entries.
    lo, hi : (n,) array_like
        The box (finite).
    ratio : float
        Target ``upper / lower`` (> 1).
    max_boxes : int
        Budget of sub-box evaluations.
    batch : int
        Sub-boxes split per round (evaluated at once).
    n_samples, n_starts : int
        Random samples for the lower bound and local maximisations started from
        the best of them.
    seed : int
        Seed of the samples (deterministic).
    """
    lo = as_vector("lo", lo)
    hi = as_vector("hi", hi, lo.size)
    if np.any(lo > hi):
        raise ValueError("lo must be <= hi entrywise")
    ratio = real_scalar("ratio", ratio)
    if ratio <= 1:
        raise ValueError(f"ratio must be > 1, got {ratio}")
    max_boxes, batch = positive_int("max_boxes", max_boxes), positive_int("batch", batch)
    n_samples, n_starts = positive_int("n_samples", n_samples), positive_int("n_starts", n_starts)
    n = lo.size

    maps: dict[int, ca.Function] = {}

    def norm_at(Z: np.ndarray) -> np.ndarray:
        """``||M(z)||_2`` at each row of ``Z``."""
        B = Z.shape[0]
        if B not in maps:
            maps[B] = matrix.map(B)
        vals = np.asarray(maps[B](Z.T))            # (rows, cols * B): the B matrices side by side
        return _spectral(np.stack(np.hsplit(vals, B)))

    rng = np.random.default_rng(seed)
    Z = lo + (hi - lo) * rng.random((n_samples, n))
    Z = np.vstack([Z, (lo + hi) / 2, lo, hi])
    vals = norm_at(Z)
    best = np.argsort(vals)[::-1][:n_starts]
    lower, argmax = float(vals.max()), Z[int(np.argmax(vals))].copy()
    bounds = list(zip(lo, hi))
    for z0 in Z[best]:
        res = minimize(lambda z: -float(norm_at(z[None, :])[0]), z0, method="L-BFGS-B", bounds=bounds)
        if -res.fun > lower:
            lower, argmax = float(-res.fun), np.clip(res.x, lo, hi)

    def upper_of(L: np.ndarray, H: np.ndarray) -> np.ndarray:
        ml, mh = interval_eval(matrix, L, H)
        bad = ~np.all(np.isfinite(ml) & np.isfinite(mh), axis=(1, 2))   # a division by an interval holding 0
        out = np.full(L.shape[0], np.inf)
        if np.any(~bad):
            ml, mh = ml[~bad], mh[~bad]
            mid, rad = (ml + mh) / 2, _up((mh - ml) / 2)
            # ||M|| <= ||mid|| + ||rad|| and <= || |M|max ||; the first is exact for a constant matrix
            centred = _up(_up(_spectral(mid) * (1 + 4e-16)) + _spectral(rad))
            out[~bad] = np.minimum(centred, _up(_spectral(np.maximum(abs(ml), abs(mh)))))
        return out

    boxes_lo, boxes_hi = lo[None, :].copy(), hi[None, :].copy()
    ub = upper_of(boxes_lo, boxes_hi)
    closed_max, evaluated = 0.0, 1
    while True:
        keep = ub > ratio * lower
        if np.any(~keep):
            closed_max = max(closed_max, float(ub[~keep].max()))
            boxes_lo, boxes_hi, ub = boxes_lo[keep], boxes_hi[keep], ub[keep]
        if ub.size == 0 or evaluated >= max_boxes:
            break
        order = np.argsort(ub)[::-1]
        take, rest = order[:batch], order[batch:]
        L, H = boxes_lo[take], boxes_hi[take]
        k = np.arange(len(take))
        # try a split along every side and keep the one whose worse half has the smaller bound
        trial_lo, trial_hi, trial_ub = [], [], []
        for d in range(n):
            mid = (L[:, d] + H[:, d]) / 2
            H1, L2 = H.copy(), L.copy()
            H1[:, d], L2[:, d] = mid, mid
            u1, u2 = upper_of(L, H1), upper_of(L2, H)
            trial_lo.append((L, L2))
            trial_hi.append((H1, H))
            worst = np.maximum(u1, u2)
            worst = np.where(H[:, d] > L[:, d], worst, np.inf)          # a degenerate side cannot split
            rel = (H[:, d] - L[:, d]) / np.where(hi[d] > lo[d], hi[d] - lo[d], 1.0)
            trial_ub.append((worst, -rel, u1, u2))
        evaluated += 2 * n * len(take)
        worst = np.stack([t[0] for t in trial_ub])          # (n, B)
        neg_rel = np.stack([t[1] for t in trial_ub])
        # smallest worst half; among unbounded ones, the widest side
        key = np.where(np.isfinite(worst), worst, np.inf)
        dim = np.where(np.all(~np.isfinite(worst), axis=0), np.argmin(neg_rel, axis=0), np.argmin(key, axis=0))
        child_lo = np.vstack([np.stack([trial_lo[d][0][i] for i, d in zip(k, dim)]),
                              np.stack([trial_lo[d][1][i] for i, d in zip(k, dim)])])
        child_hi = np.vstack([np.stack([trial_hi[d][0][i] for i, d in zip(k, dim)]),
                              np.stack([trial_hi[d][1][i] for i, d in zip(k, dim)])])
        child_ub = np.concatenate([np.array([trial_ub[d][2][i] for i, d in zip(k, dim)]),
                                   np.array([trial_ub[d][3][i] for i, d in zip(k, dim)])])
        centres = (child_lo + child_hi) / 2
        cv = norm_at(centres)
        if cv.max() > lower:
            lower, argmax = float(cv.max()), centres[int(np.argmax(cv))].copy()
        boxes_lo = np.vstack([boxes_lo[rest], child_lo])
        boxes_hi = np.vstack([boxes_hi[rest], child_hi])
        ub = np.concatenate([ub[rest], child_ub])
    upper = max(closed_max, float(ub.max()) if ub.size else 0.0, lower)
    return CertifiedBound(lower, upper, argmax, evaluated, upper <= ratio * lower, ratio)


# ---------------------------------------------------------------- checks of a traced model

# CasADi operations whose derivative CasADi sets to zero (or leaves undefined) although the function jumps,
# or whose Jacobian CasADi writes with comparisons that interval arithmetic cannot bound usefully
_NONSMOOTH = {
    ca.OP_FLOOR: "floor", ca.OP_CEIL: "ceil", ca.OP_FMOD: "fmod", ca.OP_REMAINDER: "remainder",
    ca.OP_SIGN: "sign", ca.OP_COPYSIGN: "copysign", ca.OP_LT: "< (lt)", ca.OP_LE: "<= (le)",
    ca.OP_EQ: "== (eq)", ca.OP_NE: "!= (ne)", ca.OP_NOT: "not", ca.OP_AND: "and", ca.OP_OR: "or",
    ca.OP_IF_ELSE_ZERO: "if_else", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax",
}
_NONSMOOTH_HINT = {
    "fmin": "write fmin(a, b) as (a + b - fabs(a - b)) / 2 (fabs is supported, with a set-valued derivative)",
    "fmax": "write fmax(a, b) as (a + b + fabs(a - b)) / 2 (fabs is supported, with a set-valued derivative)",
}
_N_CHECK_POINTS = 4   # seeded points (besides the centre) where the traced f is compared with f itself
# what a model written for CasADi only may raise on NumPy arrays (then it is evaluated on casadi.DM)
_EVAL_ERRORS = (TypeError, ValueError, IndexError, AttributeError, RuntimeError, NotImplementedError,
                ArithmeticError)


def _traced(f: Callable, n: int, m: int) -> tuple[ca.SX, ca.SX, ca.Function]:
    """``z = [x; u]`` (SX), the column ``f(x, u)`` traced on it, and ``F: z -> f``."""
    z = ca.SX.sym("z", n + m)
    fx = f(z[:n], z[n:])
    if isinstance(fx, (list, tuple)):
        fx = ca.vertcat(*fx)
    elif isinstance(fx, np.ndarray):
        fx = ca.vertcat(*fx.ravel().tolist())
    try:
        fx = ca.SX(fx)
    except (NotImplementedError, TypeError, RuntimeError) as exc:
        raise TypeError(f"f(x, u) on CasADi SX symbols must return an SX expression (or a list of them), "
                        f"got {type(fx).__name__}") from exc
    fx = ca.vec(fx)
    return z, fx, ca.Function("f", [z], [fx])


def _reject_nonsmooth(F: ca.Function) -> None:
    """Raise if the traced ``f`` uses an operation whose CasADi derivative is zero where ``f`` jumps."""
    used = {F.instruction_id(k) for k in range(F.n_instructions())}
    bad = sorted(name for op, name in _NONSMOOTH.items() if op in used)
    if bad:
        hints = "; ".join(_NONSMOOTH_HINT[b] for b in bad if b in _NONSMOOTH_HINT)
        raise ValueError(
            f"f uses the non-smooth CasADi operation(s) {', '.join(bad)}: CasADi differentiates them as 0 (or "
            "through comparisons), so a bound from the Jacobian would not bound the difference quotients of f. "
            "Write f with smooth operations (fabs is accepted: its derivative is bounded as the set [-1, 1] at "
            f"the kink){'; ' + hints if hints else ''}")


def _numeric(f: Callable, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``f(x, u)`` on NumPy vectors (as a flat float vector); on ``casadi.DM`` if ``f`` refuses NumPy."""
    try:
        out = f(x.copy(), u.copy())
    except _EVAL_ERRORS:   # f may be written for CasADi types only: try DM
        out = f(ca.DM(x), ca.DM(u))
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*out)
    return np.asarray(ca.DM(out) if isinstance(out, (ca.SX, ca.MX)) else out, dtype=float).reshape(-1)


def _cross_check(f: Callable, F: ca.Function, n: int, lo: np.ndarray, hi: np.ndarray, *,
                 constant: bool = False) -> None:
    """Compare the traced ``F`` with ``f`` itself at the centre and a few seeded points of the box.

    ``float(x[0])`` or ``np.asarray(x, float)`` of a CasADi symbol gives NaN without an error, and
    branching on a symbol's value picks one branch: the traced function is then not ``f`` (a constant or
    NaN, with a zero Jacobian). The check costs ``1 + _N_CHECK_POINTS`` evaluations of ``f``.
    ``constant``: the traced graph depends on no input (said in the message).
    """
    rng = np.random.default_rng(12345)
    points = np.vstack([(lo + hi) / 2, lo + (hi - lo) * rng.random((_N_CHECK_POINTS, lo.size))])
    fix = ("write f(x, u) with CasADi-compatible operations (ca.sin, ca.mtimes, ca.vertcat, ...): no float(), "
           "np.asarray(..., float), math.* functions or Python branches on the value of x or u")
    for zk in points:
        traced = np.asarray(F(zk), dtype=float).reshape(-1)
        try:
            value = _numeric(f, zk[:n], zk[n:])
        except _EVAL_ERRORS as exc:
            raise TypeError(f"f(x, u) could not be evaluated on numbers at z = {zk.tolist()} "
                            f"({type(exc).__name__}: {exc}); f must accept NumPy arrays or casadi.DM") from exc
        if not np.all(np.isfinite(value)):
            raise ValueError(f"f(x, u) is not finite at z = [x; u] = {zk.tolist()} in the box: {value.tolist()}; "
                             "no Lipschitz bound exists there (shrink the box)")
        if not np.all(np.isfinite(traced)):
            raise TypeError(f"f(x, u) traced on CasADi symbols gives {traced.tolist()} at z = {zk.tolist()}, "
                            f"but f itself gives {value.tolist()}: a CasADi symbol was converted to a number "
                            f"(which gives NaN); {fix}")
        if traced.shape != value.shape or not np.allclose(traced, value, rtol=1e-8,
                                                           atol=1e-8 * (1 + np.max(np.abs(value), initial=0))):
            raise TypeError(f"f(x, u) traced on CasADi symbols gives {traced.tolist()} at z = {zk.tolist()}, but "
                            f"f itself gives {value.tolist()}: the traced function is not f"
                            f"{' (it does not depend on x or u at all)' if constant else ''}; {fix}")


def _u_box(m: int, u_lo, u_hi, depends_on_u: bool) -> tuple[np.ndarray, np.ndarray]:
    """The input box; it may be omitted (both bounds ``None``) only when ``f`` does not depend on ``u``."""
    if u_lo is None and u_hi is None:
        if depends_on_u:
            raise ValueError(f"u_lo and u_hi are required when m = {m} > 0 and f depends on u: pass the input "
                             "box U (e.g. u_lo=-u_max, u_hi=u_max); the bound holds on X x U only")
        return np.zeros(m), np.zeros(m)
    if u_lo is None or u_hi is None:
        raise ValueError(f"pass both u_lo and u_hi (got u_lo={u_lo!r}, u_hi={u_hi!r})")
    u_lo, u_hi = as_vector("u_lo", u_lo, m), as_vector("u_hi", u_hi, m)
    if np.any(u_lo > u_hi):
        raise ValueError(f"u_lo must be <= u_hi entrywise, got {u_lo.tolist()} and {u_hi.tolist()}")
    return u_lo, u_hi


def lipschitz_bound(f: Callable, n: int, m: int, x_lo, x_hi, u_lo=None, u_hi=None, *, wrt: str = "x",
                    **kwargs) -> CertifiedBound:
    """``[lower, upper]`` of the Lipschitz constant of ``f(x, u)`` in ``x`` (or ``u``) on ``X x U``.

    ``L = sup ||df/dx (x, u)||_2`` over the box ``X x U`` (mean value theorem,
    the box being convex): ``L_f`` of Lemma 1 and (3.11)-(3.15) with ``wrt="x"``.

    ``f`` is traced on CasADi SX symbols, and the traced function is checked
    before anything is certified:

    * it must agree with ``f`` evaluated on NumPy arrays (or ``casadi.DM``) at the
      box's centre and a few seeded points (``float()`` of a symbol gives NaN
      silently, and the traced Jacobian would be 0): ``TypeError`` otherwise;
    * it must not use ``floor``, ``ceil``, ``fmod``, ``remainder``, ``sign``,
      ``copysign``, comparisons, ``if_else``, ``fmin`` or ``fmax``, whose CasADi
      derivative is zero where ``f`` jumps (or is written with comparisons):
      ``ValueError`` naming the operation. ``fabs`` is accepted: it is Lipschitz,
      and the ``sign`` in its derivative is bounded as the set ``[-1, 1]`` on any
      interval that touches 0 (Clarke's generalised derivative), so the upper
      bound holds by Lebourg's mean value theorem; the lower bound is a norm of
      CasADi's Jacobian at a point (``sign(0) = 0``), an element of that set.

    Parameters
    ----------
    f : callable
        ``f(x, u)`` written for CasADi SX as well as NumPy (the models of
        :mod:`etmpc.models`).
    n, m : int
        State and input dimensions.
    x_lo, x_hi, u_lo, u_hi : array_like
        The box. ``u_lo`` and ``u_hi`` are required when ``f`` depends on ``u``
        (``ValueError`` otherwise); they may be omitted only when it does not.
    wrt : {"x", "u"}
    **kwargs
        Passed to :func:`certified_max_norm`.

    Examples
    --------
    >>> A = np.array([[1.0, 0.1], [0.0, 1.0]])
    >>> b = lipschitz_bound(lambda x, u: ca.mtimes(A, x) + u, 2, 2, [-1, -1], [1, 1], [0, 0], [0, 0])
    >>> bool(abs(b.upper - np.linalg.norm(A, 2)) < 1e-12 and b.converged)
    True
    >>> lipschitz_bound(lambda x, u: x + ca.floor(8 * x) / 8, 1, 1, [-1], [1], [0], [0])
    Traceback (most recent call last):
        ...
    ValueError: f uses the non-smooth CasADi operation(s) floor: ...
    """
    n, m = positive_int("n", n), positive_int("m", m)
    if wrt not in ("x", "u"):
        raise ValueError(f"wrt must be 'x' or 'u', got {wrt!r}")
    x_lo, x_hi = as_vector("x_lo", x_lo, n), as_vector("x_hi", x_hi, n)
    z, fx, F = _traced(f, n, m)
    u_lo, u_hi = _u_box(m, u_lo, u_hi, bool(ca.depends_on(fx, z[n:])))
    lo, hi = np.r_[x_lo, u_lo], np.r_[x_hi, u_hi]
    if np.any(lo > hi):
        raise ValueError("x_lo must be <= x_hi entrywise")
    _reject_nonsmooth(F)
    _cross_check(f, F, n, lo, hi, constant=not ca.depends_on(fx, z))
    J = ca.jacobian(fx, z[:n] if wrt == "x" else z[n:])
    return certified_max_norm(ca.Function("J", [z], [ca.densify(J)]), lo, hi, **kwargs)
