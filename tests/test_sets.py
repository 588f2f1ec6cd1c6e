"""Tests of etmpc.sets: Pontryagin differences for the tightening X_j = X ~ B_j (Section 3.3.1).

The exact formulas are checked against the definition
``A ~ B = {x : x + xi in A for all xi in B}`` evaluated by brute force in 2-D.
For a convex ``A`` it suffices to test the points ``xi`` on the boundary sphere of
the ball (their convex hull is the ball), so a fine sample of the circle is used;
grid points too close to the exact boundary (where the sample's resolution
matters) are left out of the comparison.
"""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import ball_minus_ball, box_minus_ball, box_minus_box, lipschitz_margin, polytope_minus_ball


def circle(r: float, n: int) -> np.ndarray:
    """``n`` points on the circle of radius ``r`` (n a multiple of 4: the axis points are included)."""
    t = 2 * np.pi * np.arange(n) / n
    return r * np.column_stack([np.cos(t), np.sin(t)])


def grid(lo, hi, n: int) -> np.ndarray:
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def in_box(P, lo, hi, tol=0.0):
    return np.all((P >= lo - tol) & (P <= hi + tol), axis=-1)


# ------------------------------------------------------------------ box ~ ball


@pytest.mark.parametrize("lo,hi,r", [
    ([-1.0, -2.0], [3.0, 1.0], 0.4),
    ([0.0, 0.0], [1.0, 5.0], 0.5),   # exactly 2r wide along x: a segment remains
    ([-1.0, -1.0], [1.0, 1.0], 0.0),
])
def test_box_minus_ball_matches_brute_force(lo, hi, r):
    lo, hi = np.array(lo), np.array(hi)
    new_lo, new_hi = box_minus_ball(lo, hi, r)
    np.testing.assert_allclose(new_lo, lo + r)
    np.testing.assert_allclose(new_hi, hi - r)
    xi = circle(r, 400)
    pts = grid(lo - 0.3, hi + 0.3, 61) + 1e-3 * np.array([0.37, 0.71])  # off the exact boundary
    # brute force: x + xi in the box for every sampled xi
    brute = np.array([np.all(in_box(x + xi, lo, hi)) for x in pts])
    formula = in_box(pts, new_lo, new_hi)
    near = np.min(np.abs(np.concatenate([pts - new_lo, pts - new_hi], axis=1)), axis=1) < 1e-6
    assert np.array_equal(brute[~near], formula[~near])
    assert (~formula).any()
    if np.all(new_hi - new_lo > 0):
        assert formula.any()
    # the points of the exact result (including its corners) pass the brute-force test
    corners = np.array([[a, b] for a in (new_lo[0], new_hi[0]) for b in (new_lo[1], new_hi[1])])
    for x in np.vstack([corners, (new_lo + new_hi) / 2]):
        assert np.all(in_box(x + xi, lo, hi, tol=1e-12))


def test_box_minus_ball_empty_raises():
    with pytest.raises(ValueError, match="empty"):
        box_minus_ball([0.0, 0.0], [1.0, 5.0], 0.51)


@pytest.mark.parametrize("r", [-0.1, np.inf, np.nan])
def test_box_minus_ball_bad_radius_raises(r):
    with pytest.raises(ValueError, match="radius"):
        box_minus_ball([0.0], [1.0], r)


# ------------------------------------------------------------------ box ~ box


def test_box_minus_box_matches_brute_force():
    lo, hi = np.array([-2.0, -1.0]), np.array([2.0, 3.0])
    w_lo, w_hi = np.array([-0.5, -0.2]), np.array([0.3, 0.6])
    new_lo, new_hi = box_minus_box(lo, hi, w_lo, w_hi)
    np.testing.assert_allclose(new_lo, [-1.5, -0.8])
    np.testing.assert_allclose(new_hi, [1.7, 2.4])
    # the vertices of W suffice for a convex A; add some interior points too
    rng = np.random.default_rng(0)
    W = np.array([[a, b] for a in (w_lo[0], w_hi[0]) for b in (w_lo[1], w_hi[1])])
    W = np.vstack([W, rng.uniform(w_lo, w_hi, size=(50, 2))])
    pts = grid(lo - 0.5, hi + 0.5, 51) + 1e-3 * np.array([0.37, 0.71])
    brute = np.array([np.all(in_box(x + W, lo, hi)) for x in pts])
    assert np.array_equal(brute, in_box(pts, new_lo, new_hi))


def test_box_minus_box_empty_raises():
    with pytest.raises(ValueError, match="empty"):
        box_minus_box([0.0], [1.0], [-0.6], [0.6])


# ------------------------------------------------------------------ ball ~ ball


def test_ball_minus_ball_matches_brute_force():
    R, r = 2.0, 0.7
    rho = ball_minus_ball(R, r)
    assert rho == pytest.approx(1.3)
    xi = circle(r, 400)
    pts = grid([-2.5, -2.5], [2.5, 2.5], 61) + 1e-3 * np.array([0.37, 0.71])
    brute = np.array([np.all(np.linalg.norm(x + xi, axis=1) <= R) for x in pts])
    formula = np.linalg.norm(pts, axis=1) <= rho
    near = np.abs(np.linalg.norm(pts, axis=1) - rho) < 1e-3  # the circle sample's resolution
    assert np.array_equal(brute[~near], formula[~near])


def test_ball_minus_ball_edge_and_empty():
    assert ball_minus_ball(1.0, 1.0) == 0.0
    with pytest.raises(ValueError, match="empty"):
        ball_minus_ball(1.0, 1.5)
    with pytest.raises(ValueError):
        ball_minus_ball(-1.0, 0.0)


# ------------------------------------------------------------------ polytope ~ ball


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_polytope_minus_ball_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    n_rows = 6
    H = rng.normal(size=(n_rows, 2)) * rng.uniform(0.3, 3.0, size=(n_rows, 1))  # rows of various norms
    h = rng.uniform(1.0, 3.0, size=n_rows)  # 0 in the interior
    r = 0.3
    H2, h2 = polytope_minus_ball(H, h, r)
    np.testing.assert_array_equal(H2, H)
    np.testing.assert_allclose(h2, h - r * np.linalg.norm(H, axis=1))
    xi = circle(r, 20000)
    pts = grid([-4.0, -4.0], [4.0, 4.0], 41) + 1e-3 * np.array([0.37, 0.71])
    slack = h2[None, :] - pts @ H.T  # >= 0 iff in the formula's set
    near = np.min(np.abs(slack), axis=1) < 1e-5
    formula = np.all(slack >= 0, axis=1)
    brute = np.array([np.all((x + xi) @ H.T <= h) for x in pts])
    assert np.array_equal(brute[~near], formula[~near])
    assert formula.sum() > 5  # the test is not vacuous


def test_polytope_minus_ball_shape_mismatch_raises():
    with pytest.raises(ValueError, match="rows"):
        polytope_minus_ball(np.eye(2), [1.0, 1.0, 1.0], 0.1)


# ------------------------------------------------------------------ lipschitz_margin


def test_lipschitz_margin_norm_constraint():
    """g(x) = 1 - ||x|| (L_g = 1): g(x) >= r implies g(x + xi) >= 0 for all ||xi|| <= r."""
    r = 0.25
    margin = lipschitz_margin(1.0, r)
    assert float(margin) == pytest.approx(0.25)
    rng = np.random.default_rng(3)
    X = rng.uniform(-1.2, 1.2, size=(3000, 2))
    X = X[1 - np.linalg.norm(X, axis=1) >= margin]
    assert len(X) > 100
    d = rng.normal(size=(len(X), 20, 2))
    d *= (r * rng.uniform(size=(len(X), 20, 1)) ** 0.5) / np.linalg.norm(d, axis=2, keepdims=True)
    d[:, 0] = r * X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-12)  # the worst direction
    g = 1 - np.linalg.norm(X[:, None, :] + d, axis=2)
    assert np.all(g >= -1e-12)


def test_lipschitz_margin_affine_is_exact():
    """Affine g(x) = b - a'x with L_g = ||a|| (row norms): the margin is exactly the Pontryagin difference."""
    a = np.array([[2.0, -1.0], [0.5, 3.0]])
    b = np.array([1.0, 2.0])
    r = 0.2
    margin = lipschitz_margin(np.linalg.norm(a, axis=1), r)
    np.testing.assert_allclose(margin, r * np.linalg.norm(a, axis=1))
    rng = np.random.default_rng(4)
    X = rng.uniform(-2, 2, size=(2000, 2))
    g = b - X @ a.T
    ok = np.all(g >= margin, axis=1)
    xi = circle(r, 400)
    for x in X[ok]:
        assert np.all(b - (x + xi) @ a.T >= -1e-12)
    # exactness: just outside the margin some xi (the worst one, r a_i/||a_i||) breaks g_i >= 0
    for x, gx in zip(X[~ok], g[~ok]):
        i = int(np.argmin(gx - margin))
        worst = r * a[i] / np.linalg.norm(a[i])
        assert b[i] - a[i] @ (x + worst) < 0


def test_lipschitz_margin_negative_constant_raises():
    with pytest.raises(ValueError, match=">= 0"):
        lipschitz_margin([1.0, -0.1], 0.1)
    with pytest.raises(ValueError, match="radius"):
        lipschitz_margin(1.0, -0.1)
