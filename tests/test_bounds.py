"""Tests of etmpc.analysis.bounds: certified [lower, upper] Lipschitz constants."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import CertifiedBound, certified_max_norm, interval_eval, jacobian_lipschitz, lipschitz_bound, models


def test_a_linear_map_is_exact():
    A = np.array([[0.9, 0.3], [-0.2, 1.1]])
    b = lipschitz_bound(lambda x, u: ca.mtimes(A, x) + ca.vertcat(u, u), 2, 1, [-5, -5], [5, 5], [-1], [1])
    assert b.lower == pytest.approx(np.linalg.norm(A, 2), rel=1e-12)
    assert b.lower <= np.linalg.norm(A, 2) * (1 + 1e-15) and np.linalg.norm(A, 2) <= b.upper
    assert b.upper / b.lower < 1 + 1e-12 and b.converged


def test_unicycle_closed_form_lies_between_the_bounds():
    # df/dx = I + dt [[0, 0, -v sin th], [0, 0, v cos th], 0]: ||.||_2 = (c + sqrt(c^2 + 4)) / 2, c = dt |v|max
    dt, vbar = 0.1, 2.0
    b = lipschitz_bound(models.unicycle_step(dt), 3, 2, [-10, -10, -np.pi], [10, 10, np.pi], [-vbar, -1], [vbar, 1])
    c = dt * vbar
    exact = (c + np.sqrt(c * c + 4)) / 2
    assert b.lower <= exact + 1e-12 and exact <= b.upper
    assert b.converged and b.ratio <= 1.1
    assert b.lower == pytest.approx(exact, rel=1e-6)         # the max is attained at |v| = vbar


def test_local_maximisation_beats_sampling_on_the_arm():
    arm = models.ManipulatorParams()
    f = models.rk4(models.manipulator_dynamics(arm), 0.1)
    X = np.array([np.pi] * 4)
    lo, hi = np.r_[-X, -arm.tau_max, -arm.tau_max], np.r_[X, arm.tau_max, arm.tau_max]
    sampled = jacobian_lipschitz(models.state_jacobian(f, 4, 2), lo, hi, n_samples=3000, seed=0).value
    b = lipschitz_bound(f, 4, 2, -X, X, [-arm.tau_max] * 2, [arm.tau_max] * 2, max_boxes=500)
    assert b.lower > 1.2 * sampled                         # the sampled maximum is far from the sup
    assert b.upper >= b.lower and not b.converged          # budget spent: reported, not hidden
    assert "budget spent" in str(b)
    assert np.all(np.abs(b.argmax[:4]) <= np.pi + 1e-12)


@pytest.mark.parametrize("expr", [
    lambda x: ca.sin(x[0]) * ca.cos(x[1]),
    lambda x: x[0] / (2 + ca.cos(x[1])),
    lambda x: ca.sqrt(1 + x[0] ** 2) - ca.exp(-x[1]) + x[0] ** 3,
    lambda x: ca.fabs(x[0] - x[1]) * ca.tanh(x[0]) + ca.atan(x[1]),
])
def test_interval_eval_encloses_every_point(expr):
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [expr(x)])
    rng = np.random.default_rng(0)
    lo = rng.uniform(-3, 1, size=(50, 2))
    hi = lo + rng.uniform(0, 2, size=(50, 2))
    bl, bh = interval_eval(f, lo, hi)
    for i in range(50):
        pts = lo[i] + (hi[i] - lo[i]) * rng.random((40, 2))
        vals = np.array([float(f(p)) for p in pts])
        assert np.all(vals >= bl[i, 0, 0]) and np.all(vals <= bh[i, 0, 0])


def test_division_by_an_interval_holding_zero_is_unbounded():
    x = ca.SX.sym("x")
    l, h = interval_eval(ca.Function("f", [x], [1 / x]), [[-1.0]], [[1.0]])
    assert l[0, 0, 0] == -np.inf and h[0, 0, 0] == np.inf


def test_bad_arguments():
    x = ca.SX.sym("x", 2)
    M = ca.Function("M", [x], [ca.diag(x)])
    with pytest.raises(ValueError, match="ratio"):
        certified_max_norm(M, [0, 0], [1, 1], ratio=1.0)
    with pytest.raises(ValueError, match="lo must be <= hi"):
        certified_max_norm(M, [1, 0], [0, 1])
    with pytest.raises(TypeError, match="SX"):
        interval_eval(ca.Function("g", [ca.MX.sym("y")], [ca.MX.sym("y") * 0 + 1]), [[0.0]], [[1.0]])
    with pytest.raises(ValueError, match="wrt"):
        lipschitz_bound(lambda x, u: x, 1, 1, [0], [1], [0], [1], wrt="z")
    b = certified_max_norm(M, [0, 0], [1, 2])
    assert isinstance(b, CertifiedBound) and b.lower == pytest.approx(2.0) and b.upper == pytest.approx(2.0)


def test_interval_eval_decodes_a_function_once_and_gives_the_same_bounds():
    """The decoded program is cached per function; the bounds are those of a fresh decode."""
    import casadi as ca

    from etmpc.analysis import bounds

    x = ca.SX.sym("x", 2)
    fn = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.sin(x[0]) / (2 + x[1] ** 2))])
    lo, hi = np.array([[-1.0, 0.5], [0.0, -3.0]]), np.array([[2.0, 1.5], [0.1, 3.0]])
    first = bounds.interval_eval(fn, lo, hi)
    assert bounds._PROGRAMS[id(fn)][0] is fn
    bounds._PROGRAMS.clear()
    again = bounds.interval_eval(fn, lo, hi)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    # 0 * inf inside a product is 0, not NaN (the general form of the product)
    inv = ca.Function("g", [x], [x[0] * (1 / x[1])])
    l, h = bounds.interval_eval(inv, [[0.0, -1.0]], [[0.0, 1.0]])
    assert l[0, 0, 0] <= 0.0 <= h[0, 0, 0] and not np.isnan(l).any()


# ---------------------------------------------------------------- issue 20, section 1: soundness

@pytest.mark.parametrize("f", [
    lambda x, u: np.array([np.sin(float(x[0]))]),                   # float() of a symbol is NaN, silently
    lambda x, u: np.sin(np.asarray(x[0], dtype=float)) + 0 * x,     # np.asarray(..., float) of a symbol too
    lambda x, u: x if float(x[0]) > 0 else -x,                      # a branch on a symbol's value: one branch
])
def test_a_model_that_tracing_does_not_see_is_refused(f):
    """Before: ``upper`` about 5e-324 for ``sin(float(x))`` (true constant 1); after: TypeError."""
    with pytest.raises(TypeError, match="CasADi-compatible operations"):
        lipschitz_bound(f, 1, 1, [-1.0], [1.0], [0.0], [0.0])


def test_the_cross_check_is_a_handful_of_evaluations_and_accepts_casadi_functions():
    calls = []

    def f(x, u):
        calls.append(type(x).__name__)
        return ca.sin(x) * (1 + 0.1 * u)

    b = lipschitz_bound(f, 1, 1, [-1.0], [1.0], [0.0], [1.0])
    assert b.lower == pytest.approx(1.1) and b.upper >= 1.1
    assert calls.count("SX") == 1 and len(calls) <= 6              # one trace, five numeric evaluations
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    F = ca.Function("F", [x, u], [ca.vertcat(x[1], -ca.sin(x[0]) + u)])   # a Function: evaluated on DM
    assert lipschitz_bound(F, 2, 1, [-1, -1], [1, 1], [-1], [1]).upper == pytest.approx(1.0)


def test_a_model_that_is_not_finite_in_the_box_is_refused():
    with pytest.raises(ValueError, match="not finite"):
        lipschitz_bound(lambda x, u: ca.log(x), 1, 1, [-1.0], [1.0], [0.0], [0.0])


@pytest.mark.parametrize("op, expr", [
    ("floor", lambda x: x + ca.floor(8 * x) / 8),                   # before: "certified" 1.0, quotients ~1248
    ("ceil", lambda x: x + ca.ceil(8 * x) / 8),
    ("fmod", lambda x: ca.fmod(4 * x, 0.5)),
    ("sign", lambda x: x + ca.sign(x)),
    ("fmin", lambda x: ca.fmin(x, 0.3)),
    ("fmax", lambda x: ca.fmax(2 * x, 0.3)),
    ("if_else", lambda x: ca.if_else(x > 0, x, 3 * x)),
])
def test_a_non_smooth_operation_is_refused_by_name(op, expr):
    with pytest.raises(ValueError, match=f"non-smooth CasADi operation.*{op}"):
        lipschitz_bound(lambda x, u: expr(x), 1, 1, [-1.0], [1.0], [0.0], [0.0])


def test_fabs_is_bounded_with_a_set_valued_derivative():
    """``fabs`` is Lipschitz; the ``sign`` of its derivative is the set [-1, 1] on an interval touching 0."""
    b = lipschitz_bound(lambda x, u: ca.fabs(x) + 0.5 * x, 1, 1, [-1.0], [1.0], [0.0], [0.0])
    assert b.lower == pytest.approx(1.5) and 1.5 <= b.upper <= 1.5 * (1 + 1e-12)
    # on [0, 1] (the kink at the corner) and on the single point 0: never a zero derivative
    b0 = lipschitz_bound(lambda x, u: ca.fabs(x), 1, 1, [0.0], [1.0], [0.0], [0.0])
    assert b0.upper >= 1.0
    x = ca.SX.sym("x")
    sign = ca.Function("s", [x], [ca.sign(x)])
    l, h = interval_eval(sign, [[0.0], [-1.0], [0.5], [-2.0]], [[0.0], [0.0], [1.0], [-1.0]])
    assert l[0, 0, 0] <= -1 and h[0, 0, 0] >= 1 and l[1, 0, 0] <= -1 and h[1, 0, 0] >= 1
    assert 0.99 < l[2, 0, 0] <= 1 <= h[2, 0, 0] < 1.01 and l[3, 0, 0] <= -1 <= h[3, 0, 0] < -0.99


def test_u_bounds_are_required_when_f_depends_on_u():
    """Before: ``x + 0.5 x u`` without u bounds fixed u at 0 silently; after: ValueError naming them."""
    with pytest.raises(ValueError, match="u_lo and u_hi are required"):
        lipschitz_bound(lambda x, u: x + 0.5 * x * u, 1, 1, [-1.0], [1.0])
    with pytest.raises(ValueError, match="both u_lo and u_hi"):
        lipschitz_bound(lambda x, u: x + 0.5 * x * u, 1, 1, [-1.0], [1.0], u_lo=[-1.0])
    with pytest.raises(ValueError, match="u_lo must be <= u_hi"):
        lipschitz_bound(lambda x, u: x + 0.5 * x * u, 1, 1, [-1.0], [1.0], [1.0], [-1.0])
    assert lipschitz_bound(lambda x, u: x + 0.5 * x * u, 1, 1, [-1.0], [1.0], [-1.0], [1.0]).upper >= 1.5
    # f independent of u (a stage cost in x): the input box does not matter and may be omitted
    Q = np.diag([1.0, 2.0])
    b = lipschitz_bound(lambda x, u: ca.bilin(Q, x, x), 2, 1, [-1, -1], [1, 1])
    assert b.lower == pytest.approx(np.linalg.norm(2 * Q @ [1.0, 1.0])) and b.converged


def _pow_fn():
    xy = ca.SX.sym("xy", 2)
    return ca.Function("p", [xy], [ca.power(xy[0], xy[1])])


def test_pow_of_a_negative_base_is_enclosed():
    """Before: x in [-2, -1], y in [2, 3] gave a tiny interval near 0 though (-1.5)^2 = 2.25."""
    p = _pow_fn()
    l, h = interval_eval(p, [[-2.0, 2.0]], [[-1.0, 3.0]])
    assert l[0, 0, 0] <= -8 and h[0, 0, 0] >= 4            # the real values at y = 2 and y = 3 are inside
    assert not np.isnan(l).any() and not np.isnan(h).any()
    l, h = interval_eval(p, [[-2.0, 2.0], [-2.0, 3.0], [-2.0, -1.0], [-1.0, 2.0], [0.5, 0.5]],
                         [[-1.0, 2.0], [-1.0, 3.0], [-1.0, -1.0], [2.0, 2.0], [4.0, 0.5]])
    expect = [(1, 4), (-8, -1), (-1, -0.5), (0, 4), (np.sqrt(0.5), 2)]
    for i, (lo, hi) in enumerate(expect):                  # each box with its own exponent
        assert lo - 1e-12 <= l[i, 0, 0] <= lo and hi <= h[i, 0, 0] <= hi + 1e-12, (i, l[i], h[i])


def test_pow_with_a_non_integer_exponent_of_a_negative_base_is_unbounded():
    x = ca.SX.sym("x")
    l, h = interval_eval(ca.Function("p", [x], [x**2.5]), [[-1.0], [1.0]], [[1.0], [4.0]])
    assert l[0, 0, 0] == -np.inf and h[0, 0, 0] == np.inf  # NaN at x < 0: nothing finite is claimed
    assert l[1, 0, 0] <= 1 and 32 <= h[1, 0, 0] < 32 * (1 + 1e-12)


def test_cos_is_evaluated_directly():
    """Before: cos(x) = sin(x + pi/2) missed the value at fl(pi/2) and the maxima for large x."""
    x = ca.SX.sym("x")
    c = ca.Function("c", [x], [ca.cos(x)])
    k = 2 * np.pi * 1e6
    pts = np.array([[np.pi / 2], [1e17], [k - 1e-9], [-0.1]])
    l, h = interval_eval(c, pts, pts + np.array([[0.0], [0.0], [2e-9], [0.2]]))
    assert l[0, 0, 0] <= np.cos(np.pi / 2) <= h[0, 0, 0] < 1e-16
    assert l[1, 0, 0] <= np.cos(1e17) <= h[1, 0, 0]
    assert h[2, 0, 0] >= 1.0                               # the maximum at 2 pi 1e6 is inside
    assert l[3, 0, 0] <= np.cos(0.1) and h[3, 0, 0] >= 1.0


def test_a_traced_model_that_depends_on_no_input_is_named():
    """A model that tracing turns into a constant (``float(x) > 0`` is False for the NaN of a symbol)."""
    def f(x, u):
        return np.array([2.0 if float(x[0]) > 0 else 0.0]) + 0 * np.ones(1)

    with pytest.raises(TypeError, match="does not depend on x or u at all"):
        lipschitz_bound(f, 1, 1, [-1.0], [1.0], [0.0], [0.0])
