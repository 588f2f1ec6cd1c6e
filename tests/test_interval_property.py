"""Property tests of etmpc.analysis.bounds: what makes "certified" a claim the project can defend.

Random smooth expression trees (``+``, ``-``, ``*``, ``sin``, ``cos``, ``exp``, ``tanh``, ``sq``, integer
powers of either sign of the base, powers with an interval exponent of a positive base, divisions by
``c + b^2`` with ``c >= 0.5``) over random boxes of ``z = (x0, x1, u0)``:

* :func:`interval_eval` encloses the value at every sampled point of the box;
* :func:`lipschitz_bound` (in ``x``, on ``X x U``) has an upper end at least the largest sampled
  difference quotient ``||f(a, u) - f(b, u)|| / ||a - b||``.

Seeded and bounded (``derandomize=True``, 60 examples each), a few seconds in all.
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from etmpc import interval_eval, lipschitz_bound

N_VAR = 3          # z = (x0, x1, u0); u0 is also the exponent of the "vpow" nodes
PROPERTY = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

_LEAF = st.one_of(st.tuples(st.just("var"), st.integers(0, N_VAR - 1)),
                  st.tuples(st.just("const"), st.floats(-2, 2, allow_nan=False, allow_subnormal=False)))


def _extend(child, *, lipschitz: bool):
    nodes = [
        st.tuples(st.sampled_from(["sin", "cos", "exp", "tanh", "sq", "neg"]), child),
        st.tuples(st.sampled_from(["add", "sub", "mul"]), child, child),
        st.tuples(st.just("div"), child, child, st.floats(0.5, 2)),                 # a / (c + b^2)
        st.tuples(st.just("npow"), child, st.integers(-3, 3), st.floats(0.5, 2)),  # (-(c + a^2))^k
        st.tuples(st.just("fpow"), child, st.floats(0.5, 2), st.floats(-1.5, 1.5)),  # (c + a^2)^p
        st.tuples(st.just("vpow"), child, st.floats(0.5, 2)),                       # (c + a^2)^tanh(u0)
    ]
    if lipschitz:   # f finite on every box: integer powers of a base of any sign, k >= 0
        nodes.append(st.tuples(st.just("ipow"), child, st.integers(0, 4)))
    else:           # k < 0 too (a pole inside the box: an unbounded enclosure), and a^u0 (OP_POW)
        nodes += [st.tuples(st.just("ipow"), child, st.integers(-3, 4)), st.tuples(st.just("upow"), child)]
    return st.one_of(nodes)


TREES = st.recursive(_LEAF, lambda c: _extend(c, lipschitz=False), max_leaves=8)
SMOOTH_TREES = st.recursive(_LEAF, lambda c: _extend(c, lipschitz=True), max_leaves=8)


def _sq(a):
    return a * a                                            # CasADi writes it sq(a)


def build(t, z):
    """The tree ``t`` as an expression of ``z`` (CasADi SX, or DM when ``z`` is numeric)."""
    op = t[0]
    if op == "var":
        return z[t[1]]
    if op == "const":
        return t[1]
    a = build(t[1], z)
    if op in ("sin", "cos", "exp", "tanh"):
        return getattr(ca, op)(a)
    if op == "sq":
        return a * a
    if op == "neg":
        return -a
    if op in ("add", "sub", "mul"):
        b = build(t[2], z)
        return a + b if op == "add" else a - b if op == "sub" else a * b
    if op == "div":
        return a / (t[3] + _sq(build(t[2], z)))
    if op == "ipow":
        return a ** t[2]
    if op == "npow":
        return (-(t[3] + _sq(a))) ** t[2]
    if op == "fpow":
        return (t[2] + _sq(a)) ** t[3]
    if op == "upow":
        return ca.power(a, z[2])                          # OP_POW: an integer exponent when u0's box is one
    return ca.power(t[2] + _sq(a), ca.tanh(z[2]))        # vpow: an interval exponent


def _box(draw_lo, draw_w):
    lo = np.array(draw_lo)
    return lo, lo + np.array(draw_w)


BOXES = st.tuples(st.lists(st.floats(-3, 2, allow_subnormal=False), min_size=N_VAR, max_size=N_VAR),
                  st.lists(st.floats(0.0, 2.0, allow_subnormal=False),
                           min_size=N_VAR, max_size=N_VAR))


def _points(lo, hi, k, rng):
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    return np.vstack([corners, (lo + hi) / 2, lo + (hi - lo) * rng.random((k, lo.size))])


def _values(F, Z):
    return np.asarray(F.map(Z.shape[0])(Z.T), dtype=float).T        # (points, outputs)


@PROPERTY
@given(tree=TREES, box=BOXES, k=st.one_of(st.none(), st.integers(-3, 3)))
def test_interval_eval_encloses_every_sampled_value(tree, box, k):
    z = ca.SX.sym("z", N_VAR)
    F = ca.Function("F", [z], [ca.SX(build(tree, z))])
    lo, hi = _box(*box)
    if k is not None:                      # u0 on one integer: x^u0 has an integer exponent on the box
        lo[2] = hi[2] = k
    rng = np.random.default_rng(0)
    Z = _points(lo, hi, 60, rng)
    vals = _values(F, Z)[:, 0]
    bl, bh = interval_eval(F, lo[None, :], hi[None, :])
    l, h = float(bl[0, 0, 0]), float(bh[0, 0, 0])
    assert not np.isnan(l) and not np.isnan(h)
    ok = np.isnan(vals) | ((vals >= l) & (vals <= h))
    assert ok.all(), f"values {vals[~ok][:3]} at {Z[~ok][:3]} outside [{l}, {h}] for {tree}"
    # the same box among others (each box uses its own data): the same enclosure
    many_lo = np.vstack([lo - 1.0, lo, lo + 0.5])
    ml, mh = interval_eval(F, many_lo, np.vstack([hi - 1.0, hi, hi + 0.5]))
    assert ml[1, 0, 0] == l and mh[1, 0, 0] == h


@PROPERTY
@given(tree=SMOOTH_TREES, tree2=SMOOTH_TREES, box=BOXES)
def test_lipschitz_upper_bounds_every_sampled_difference_quotient(tree, tree2, box):
    def f(x, u):
        zz = ca.vertcat(x, u)
        return ca.vertcat(build(tree, zz), build(tree2, zz))

    lo, hi = _box(*box)
    z = ca.SX.sym("z", N_VAR)
    F = ca.Function("F", [z], [f(z[:2], z[2:])])
    rng = np.random.default_rng(1)
    A = _points(lo, hi, 40, rng)
    assume(np.all(np.isfinite(_values(F, A))))          # exp(exp(exp(.))) may overflow: no constant then
    b = lipschitz_bound(f, 2, 1, lo[:2], hi[:2], lo[2:], hi[2:], n_samples=64, n_starts=1, max_boxes=64,
                        ratio=1.5)
    assert b.lower <= b.upper
    # nearby pairs (the local slope) and far pairs; b differs from a in x only
    step = rng.normal(size=A.shape) * (hi - lo) * rng.choice([0.01, 0.3], size=(A.shape[0], 1))
    step[:, 2] = 0.0
    B = np.clip(A + step, lo, hi)
    d = np.linalg.norm(A - B, axis=1)
    keep = d > 1e-6 * (1 + np.linalg.norm(hi - lo))
    if not keep.any():
        return
    fa, fb = _values(F, A[keep]), _values(F, B[keep])
    dq = np.linalg.norm(fa - fb, axis=1) / d[keep]
    # the quotient's own rounding error (eps |f| / |a - b|) is the only slack
    slack = 1e-12 * (1 + np.maximum(abs(fa).max(axis=1), abs(fb).max(axis=1))) / d[keep]
    ok = np.isnan(dq) | (dq <= b.upper * (1 + 1e-12) + slack)
    assert ok.all(), f"difference quotient {dq[~ok].max()} above the certified {b.upper} for {tree}, {tree2}"
