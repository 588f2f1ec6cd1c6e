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
constant of the map in the Euclidean norm (:func:`lipschitz_bound`).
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


def _sin(a, b):
    finite = np.isfinite(a) & np.isfinite(b)
    a, b = np.where(finite, a, 0.0), np.where(finite, b, 2 * np.pi)   # unbounded: [-1, 1]
    lo, hi = np.minimum(np.sin(a), np.sin(b)), np.maximum(np.sin(a), np.sin(b))
    # a maximum pi/2 + 2k pi or a minimum -pi/2 + 2k pi inside [a, b]
    has_max = np.floor((b - np.pi / 2) / (2 * np.pi)) >= np.ceil((a - np.pi / 2) / (2 * np.pi))
    has_min = np.floor((b + np.pi / 2) / (2 * np.pi)) >= np.ceil((a + np.pi / 2) / (2 * np.pi))
    wide = (b - a) >= 2 * np.pi
    hi = np.where(has_max | wide, 1.0, hi)
    lo = np.where(has_min | wide, -1.0, lo)
    return lo, hi


def _monotone(fn):
    return lambda a, b: (fn(a), fn(b))


_UNARY = {
    ca.OP_NEG: lambda a, b: (-b, -a),
    ca.OP_SQ: _sq,
    ca.OP_TWICE: lambda a, b: (2 * a, 2 * b),
    ca.OP_SQRT: lambda a, b: (np.sqrt(np.maximum(a, 0.0)), np.sqrt(np.maximum(b, 0.0))),
    ca.OP_SIN: _sin,
    ca.OP_COS: lambda a, b: _sin(a + np.pi / 2, b + np.pi / 2),
    ca.OP_EXP: _monotone(np.exp),
    ca.OP_LOG: lambda a, b: (np.log(np.maximum(a, 0.0)), np.log(np.maximum(b, 0.0))),
    ca.OP_TANH: _monotone(np.tanh),
    ca.OP_ATAN: _monotone(np.arctan),
    ca.OP_INV: lambda a, b: _inv(a, b),
    ca.OP_FABS: lambda a, b: (np.where((a <= 0) & (b >= 0), 0.0, np.minimum(abs(a), abs(b))),
                              np.maximum(abs(a), abs(b))),
    ca.OP_ASSIGN: lambda a, b: (a, b),
}


def _binary(op, a, b, c, d):
    if op == ca.OP_ADD:
        return a + c, b + d
    if op == ca.OP_SUB:
        return a - d, b - c
    if op == ca.OP_MUL:
        return _mul(a, b, c, d)
    if op == ca.OP_DIV:
        return _mul(a, b, *_inv(c, d))
    if op == ca.OP_FMIN:
        return np.minimum(a, c), np.minimum(b, d)
    if op == ca.OP_FMAX:
        return np.maximum(a, c), np.maximum(b, d)
    if op in (ca.OP_CONSTPOW, ca.OP_POW):
        if np.all(c == d) and np.all(c == np.round(c)):
            k = int(c.flat[0])
            if k >= 0 and k % 2 == 0:
                lo = np.where(a >= 0, a**k, np.where(b <= 0, b**k, 0.0))
                return lo, np.maximum(a**k, b**k)
            if k >= 0:
                return a**k, b**k
        # x^y = exp(y log x) for x > 0
        return _UNARY[ca.OP_EXP](*_mul(c, d, *_UNARY[ca.OP_LOG](a, b)))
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
    with np.errstate(invalid="ignore"):   # 0 * inf and inf - inf are handled where they arise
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


def lipschitz_bound(f: Callable, n: int, m: int, x_lo, x_hi, u_lo=None, u_hi=None, *, wrt: str = "x",
                    **kwargs) -> CertifiedBound:
    """``[lower, upper]`` of the Lipschitz constant of ``f(x, u)`` in ``x`` (or ``u``) on ``X x U``.

    ``L = sup ||df/dx (x, u)||_2`` over the box ``X x U`` (mean value theorem,
    the box being convex): ``L_f`` of Lemma 1 and (3.11)-(3.15) with ``wrt="x"``.

    Parameters
    ----------
    f : callable
        ``f(x, u)`` written for CasADi SX as well as NumPy (the models of
        :mod:`etmpc.models`).
    n, m : int
        State and input dimensions.
    x_lo, x_hi, u_lo, u_hi : array_like
        The box (``u`` bounds required when ``m > 0``).
    wrt : {"x", "u"}
    **kwargs
        Passed to :func:`certified_max_norm`.

    Examples
    --------
    >>> A = np.array([[1.0, 0.1], [0.0, 1.0]])
    >>> b = lipschitz_bound(lambda x, u: ca.mtimes(A, x) + u, 2, 2, [-1, -1], [1, 1], [0, 0], [0, 0])
    >>> bool(abs(b.upper - np.linalg.norm(A, 2)) < 1e-12 and b.converged)
    True
    """
    n, m = positive_int("n", n), positive_int("m", m)
    if wrt not in ("x", "u"):
        raise ValueError(f"wrt must be 'x' or 'u', got {wrt!r}")
    x_lo, x_hi = as_vector("x_lo", x_lo, n), as_vector("x_hi", x_hi, n)
    u_lo = np.zeros(m) if u_lo is None else as_vector("u_lo", u_lo, m)
    u_hi = np.zeros(m) if u_hi is None else as_vector("u_hi", u_hi, m)
    z = ca.SX.sym("z", n + m)
    x, u = z[:n], z[n:]
    fx = f(x, u)
    fx = ca.vertcat(*fx) if isinstance(fx, (list, tuple)) else fx
    J = ca.jacobian(fx, x if wrt == "x" else u)
    return certified_max_norm(ca.Function("J", [z], [ca.densify(J)]), np.r_[x_lo, u_lo], np.r_[x_hi, u_hi],
                              **kwargs)
