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
