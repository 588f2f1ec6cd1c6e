"""Small helpers: disturbances, sensing constraints, Chapter 3 radii and bounds, option paths."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import QuadraticTerminalCost, models, pairwise_lipschitz, theory
from etmpc import uniform_box, uniform_disk
from etmpc import Plan
from etmpc import simulate
from etmpc import RelativeErrorTrigger


def test_uniform_box_and_disk_are_bounded_and_seeded():
    rng = np.random.default_rng(0)
    w = uniform_box(0.5, 3)
    W = np.array([w(rng, k, None) for k in range(500)])
    assert W.shape == (500, 3) and np.all(np.abs(W) <= 0.5)
    d = uniform_disk(0.07, (0, 1), 3)
    D = np.array([d(np.random.default_rng(k), k, None) for k in range(500)])
    assert np.all(np.linalg.norm(D[:, :2], axis=1) <= 0.07 + 1e-15) and np.all(D[:, 2] == 0)
    assert np.array_equal(d(np.random.default_rng(3), 0, None), d(np.random.default_rng(3), 0, None))
    with pytest.raises(ValueError):
        uniform_box(-1, 2)
    with pytest.raises(ValueError, match="two coordinates"):
        uniform_disk(1.0, (0, 1, 2), 3)


def test_camera_range_constraints_numpy_and_casadi_agree():
    g = models.camera_range_constraints(np.pi / 3, 10.0, -0.5)
    x0 = np.array([-7.0, 2.0, -np.pi / 6])
    np.testing.assert_allclose(g(x0), [-2 + 7 * np.tan(np.pi / 3) + 0.5, 2.5, 47.0])
    x = ca.SX.sym("x", 3)
    G = ca.Function("g", [x], [g(x)])
    np.testing.assert_allclose(np.array(G(x0)).ravel(), g(x0))
    # the desired state x_d = 0 is admissible iff y_T <= 0
    assert np.all(models.camera_range_constraints(np.pi / 3, 10.0, 0.0)(np.zeros(3)) >= 0)
    assert np.any(models.camera_range_constraints(np.pi / 3, 10.0, 0.5)(np.zeros(3)) < 0)
    with pytest.raises(ValueError):
        models.camera_range_constraints(4.0, 10.0, 0.0)


def test_ball_radii_and_disturbance_bound_312():
    r = theory.ball_radii(2.0, 0.1, 4)
    np.testing.assert_allclose(r, [0.1, 0.3, 0.7, 1.5])
    assert theory.ball_radii(2.0, 0.1, 0).size == 0
    # (3.12) is (3.11) with e replaced by the Lemma 1 bound at j = m + 1
    for m in range(5):
        g = theory.disturbance_bound_312(3.0, 1.0, 2.0, 1.5, 5, m)
        assert theory.prediction_error_bound(1.5, m + 1, g) == pytest.approx(
            theory.feasibility_error_bound(3.0, 1.0, 2.0, 1.5, 5, m))


def test_L_Z_printed_form_of_3_36():
    assert theory.L_Z(2.0, 1.5, 3.0, 4, 1, form="printed") == pytest.approx(2 * 1.5**2 + 3 * 1.5**2 / 0.5)
    assert theory.L_Z(2.0, 1.5, 3.0, 4, 1) == pytest.approx(2 * 1.5**2 + 3 * (1.5**2 - 1) / 0.5)
    with pytest.raises(ValueError, match="form"):
        theory.L_Z(2.0, 1.5, 3.0, 4, 1, form="x")


def test_pairwise_lipschitz_vary_restricts_to_x():
    # f(x, u) = x + 10 u: the constant in x is 1, jointly it is ~10
    f = lambda z: np.array([z[0] + 10 * z[1]])
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    assert pairwise_lipschitz(f, lo, hi, vary=slice(0, 1)) == pytest.approx(1.0)
    assert pairwise_lipschitz(f, lo, hi) > 5


def test_terminal_cost_lipschitz_on_ball():
    V = QuadraticTerminalCost(np.diag([1.0, 4.0]))
    assert V.lipschitz_on_ball(2.0) == pytest.approx(16.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, b = rng.uniform(-1.4, 1.4, size=(2, 2))
        if np.linalg.norm(a) <= 2 and np.linalg.norm(b) <= 2:
            assert abs(V(a) - V(b)) <= 16.0 * np.linalg.norm(a - b) + 1e-12


def test_lti_iss_gains_norm_option():
    ex = models.example_2_40()
    from etmpc import dlqr

    s = dlqr(ex.A, ex.B, ex.Q, ex.R)
    Acl = ex.A + ex.B @ s.K
    Qt = s.P - Acl.T @ s.P @ Acl
    g2 = theory.lti_iss_gains(ex.A, ex.B, s.K, s.P, Qt)
    gf = theory.lti_iss_gains(ex.A, ex.B, s.K, s.P, Qt, norm="fro")
    assert gf.cross_norm >= g2.cross_norm - 1e-15  # Frobenius >= spectral


def test_error_recorded_at_forced_update():
    # a plan of length 2 with 3 reference states: at j = 2 the plan runs out, the error is still recorded
    def controller(x, k):
        return Plan(inputs=np.zeros((2, 1)), reference=np.vstack([x, x, x + 1.0]), hold=False)

    res = simulate(lambda x, u: x, controller, RelativeErrorTrigger(1e9), np.zeros(1), 5)
    np.testing.assert_array_equal(res.trigger_instants, [0, 2, 4])
    assert res.errors[2, 0] == pytest.approx(1.0) and res.errors[4, 0] == pytest.approx(1.0)


def test_results_table_renders_html_not_markdown():
    from etmpc import ResultsTable
    t = ResultsTable(("scheme", "cost ∫F dt"), [("event", "1.2 [1.1, 1.3]"), ("a < b", "x & y")])
    html = t._repr_html_()
    assert html.startswith("<table") and "<th>cost ∫F dt</th>" in html
    assert "a &lt; b" in html and "x &amp; y" in html          # escaped
    assert "| --- |" not in html and "| --- |" not in str(t)
    assert t.as_dict() == {"event": {"cost ∫F dt": "1.2 [1.1, 1.3]"}, "a < b": {"cost ∫F dt": "x & y"}}
    with pytest.raises(ValueError, match=r"rows\[0\] has 1 cells, the header 2"):
        ResultsTable(("a", "b"), [("only one",)])
    with pytest.raises(ValueError, match="header is empty"):
        ResultsTable((), [])
