"""Tests of the Chapter-3 models in etmpc.models: rk4, the two-link manipulator (3.44), the unicycle.

The manipulator is checked against an independent derivation: the inertia
matrix ``B(q)`` is recomputed as the Hessian (in ``q'``) of the kinetic energy of
the two point masses, written from their Cartesian positions, and the
accelerations from the Euler-Lagrange equations of that kinetic energy and the
potential ``-(m1 + m2) g l1 cos q1 - m2 g l2 cos(q1 + q2)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import ManipulatorParams, manipulator_dynamics, rk4, unicycle_step

P = ManipulatorParams()


def positions(q, p=P):
    """Cartesian positions of the two point masses, angles from the downward vertical."""
    x1, y1 = p.l1 * ca.sin(q[0]), -p.l1 * ca.cos(q[0])
    x2, y2 = x1 + p.l2 * ca.sin(q[0] + q[1]), y1 - p.l2 * ca.cos(q[0] + q[1])
    return x1, y1, x2, y2


def lagrangian_model(p=P):
    """Independent ``(B(q), energy(x), fc(x, u))`` from the Lagrangian of the point-mass arm."""
    q, dq, tau = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("tau", 2)
    x1, y1, x2, y2 = positions(q, p)
    v = [ca.jtimes(c, q, dq) for c in (x1, y1, x2, y2)]
    T = 0.5 * p.m1 * (v[0] ** 2 + v[1] ** 2) + 0.5 * p.m2 * (v[2] ** 2 + v[3] ** 2)
    U = p.m1 * p.g * y1 + p.m2 * p.g * y2
    Bq = ca.hessian(T, dq)[0]
    # Euler-Lagrange: B qdd + (d/dq (dT/ddq)) dq - dT/dq + dU/dq = tau
    dTddq = ca.gradient(T, dq)
    rhs = tau - ca.jtimes(dTddq, q, dq) + ca.gradient(T, q) - ca.gradient(U, q)
    qdd = ca.solve(Bq, rhs)
    x = ca.vertcat(q, dq)
    Bf = ca.Function("B", [q], [Bq])
    Ef = ca.Function("E", [x], [T + U])
    Ff = ca.Function("fc", [x, tau], [ca.vertcat(dq, qdd)])
    return Bf, Ef, Ff


def test_manipulator_origin_is_equilibrium():
    fc = manipulator_dynamics()
    np.testing.assert_array_equal(fc(np.zeros(4), np.zeros(2)), np.zeros(4))
    f = rk4(fc, 0.05)
    np.testing.assert_array_equal(f(np.zeros(4), np.zeros(2)), np.zeros(4))


def test_manipulator_matches_euler_lagrange():
    fc = manipulator_dynamics()
    _, _, F = lagrangian_model()
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = rng.uniform([-np.pi, -np.pi, -3, -3], [np.pi, np.pi, 3, 3])
        u = rng.uniform(-40, 40, size=2)
        np.testing.assert_allclose(fc(x, u), np.asarray(F(x, u)).reshape(-1), rtol=1e-10, atol=1e-10)


def test_manipulator_mass_matrix_symmetric_positive_definite():
    """The model's ``B(q)``, read off as ``(d qdd / d tau)^-1`` at ``q' = 0``, equals the kinetic-energy Hessian."""
    fc = manipulator_dynamics()
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    dqdd_dtau = ca.Function("M", [x, u], [ca.jacobian(fc(x, u)[2:], u)])
    Bf, _, _ = lagrangian_model()
    rng = np.random.default_rng(1)
    for q in ([np.zeros(2), np.array([np.pi / 2, 0.0]), np.array([0.3, np.pi])]
              + list(rng.uniform(-np.pi, np.pi, (20, 2)))):
        # with q' = 0 the Coriolis term vanishes and qdd = B^-1 (tau - g) is affine in tau
        Binv = np.asarray(dqdd_dtau(np.r_[q, 0, 0], np.zeros(2)))
        Bm = np.linalg.inv(Binv)
        np.testing.assert_allclose(Bm, Bm.T, atol=1e-12)
        assert np.linalg.eigvalsh(Bm).min() > 0
        np.testing.assert_allclose(Bm, np.asarray(Bf(q)), rtol=1e-10, atol=1e-12)
        # the printed formula B11 = (m1+m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 cos q2 etc.
        c2 = np.cos(q[1])
        np.testing.assert_allclose(Bm, [[3 + 2 * c2, 1 + c2], [1 + c2, 1.0]], atol=1e-12)


def test_manipulator_energy_conserved_by_rk4():
    """tau = 0, no friction: the total energy is conserved up to the RK4 error (x0 of Section 3.6.1)."""
    f = rk4(manipulator_dynamics(), 0.01)
    p = P

    def energy(x):
        q1, q2, d1, d2 = x
        Bm = np.array([
            [(p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2 * p.m2 * p.l1 * p.l2 * np.cos(q2),
             p.m2 * p.l2**2 + p.m2 * p.l1 * p.l2 * np.cos(q2)],
            [p.m2 * p.l2**2 + p.m2 * p.l1 * p.l2 * np.cos(q2), p.m2 * p.l2**2],
        ])
        dq = np.array([d1, d2])
        return 0.5 * dq @ Bm @ dq - (p.m1 + p.m2) * p.g * p.l1 * np.cos(q1) - p.m2 * p.g * p.l2 * np.cos(q1 + q2)

    _, Ef, _ = lagrangian_model()
    x = np.array([np.pi / 2, 0.0, 0.0, 0.0])
    E0 = energy(x)
    assert E0 == pytest.approx(0.0, abs=1e-12)
    energies, speeds = [], []
    for _ in range(100):
        x = f(x, np.zeros(2))
        energies.append(energy(x))
        speeds.append(np.linalg.norm(x[2:]))
        assert energy(x) == pytest.approx(float(Ef(x)), abs=1e-9)
    # the arm really moves (kinetic energy of order (m1 + m2) g l1 = 19.6 J) ...
    assert max(speeds) > 3.0
    # ... yet the energy drifts by far less than that scale
    drift = max(abs(E - E0) for E in energies)
    assert drift < 1e-4 * (p.m1 + p.m2) * p.g * p.l1


def test_manipulator_gravity_torque_at_initial_state():
    """At q = (pi/2, 0), q' = 0 holding the arm needs tau = g(q) = ((m1+m2) g l1 + m2 g l2, m2 g l2)."""
    fc = manipulator_dynamics()
    x = np.array([np.pi / 2, 0.0, 0.0, 0.0])
    tau_hold = np.array([29.43, 9.81])
    np.testing.assert_allclose(fc(x, tau_hold), np.zeros(4), atol=1e-12)
    # any other torque accelerates the arm
    assert np.linalg.norm(fc(x, tau_hold + [0.1, 0.0])[2:]) > 1e-3
    assert abs(tau_hold[0]) < P.tau_max and abs(tau_hold[1]) < P.tau_max
    # with no torque the arm falls: qdd = -B^-1 g
    Bm = np.array([[5.0, 2.0], [2.0, 1.0]])
    np.testing.assert_allclose(fc(x, np.zeros(2))[2:], -np.linalg.solve(Bm, tau_hold), rtol=1e-12)


def test_manipulator_numpy_and_casadi_agree():
    for dt in (0.01, 0.05):
        f = rk4(manipulator_dynamics(), dt)
        x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
        F = ca.Function("f", [x, u], [f(x, u)])
        MXx, MXu = ca.MX.sym("x", 4), ca.MX.sym("u", 2)
        Fmx = ca.Function("f", [MXx, MXu], [f(MXx, MXu)])
        rng = np.random.default_rng(2)
        for _ in range(20):
            xv = rng.uniform([-np.pi, -np.pi, -3, -3], [np.pi, np.pi, 3, 3])
            uv = rng.uniform(-40, 40, size=2)
            ref = f(xv, uv)
            assert ref.shape == (4,)
            np.testing.assert_allclose(np.asarray(F(xv, uv)).reshape(-1), ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(np.asarray(Fmx(xv, uv)).reshape(-1), ref, rtol=1e-12, atol=1e-12)


def test_manipulator_params_change_the_model():
    p = ManipulatorParams(m1=2.0, m2=0.5, l1=0.7, l2=1.3, g=9.0)
    fc = manipulator_dynamics(p)
    _, _, F = lagrangian_model(p)
    x, u = np.array([0.4, -1.0, 0.5, -0.2]), np.array([3.0, -1.0])
    np.testing.assert_allclose(fc(x, u), np.asarray(F(x, u)).reshape(-1), rtol=1e-10)


def test_unicycle_numpy_casadi_and_origin():
    f = unicycle_step()
    np.testing.assert_array_equal(f(np.zeros(3), np.zeros(2)), np.zeros(3))
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    F = ca.Function("f", [x, u], [f(x, u)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        xv, uv = rng.normal(size=3) * [5, 5, 2], rng.normal(size=2)
        ref = np.array([xv[0] + 0.1 * np.cos(xv[2]) * uv[0], xv[1] + 0.1 * np.sin(xv[2]) * uv[0], xv[2] + 0.1 * uv[1]])
        np.testing.assert_allclose(f(xv, uv), ref, rtol=1e-14)
        np.testing.assert_allclose(np.asarray(F(xv, uv)).reshape(-1), ref, rtol=1e-14)
    # dt is honoured
    np.testing.assert_allclose(unicycle_step(0.5)(np.zeros(3), np.array([1.0, 2.0])), [0.5, 0.0, 1.0])


@pytest.mark.parametrize("dt", [0.0, -0.1])
def test_nonpositive_dt_raises(dt):
    with pytest.raises(ValueError, match="dt"):
        rk4(lambda x, u: -x, dt)
    with pytest.raises(ValueError, match="dt"):
        unicycle_step(dt)


def test_rk4_local_error_is_order_five():
    """One RK4 step of x' = -x is the degree-4 Taylor polynomial of exp(-dt): error dt^5/120 + O(dt^6)."""
    errs = {}
    for dt in (0.2, 0.1, 0.05, 0.025):
        f = rk4(lambda x, u: -x, dt)
        x1 = f(np.array([1.0]), np.zeros(1))[0]
        assert x1 == pytest.approx(1 - dt + dt**2 / 2 - dt**3 / 6 + dt**4 / 24, rel=1e-14)
        errs[dt] = abs(x1 - np.exp(-dt))
        assert errs[dt] / dt**5 == pytest.approx(1 / 120, rel=0.2)
    for dt in (0.2, 0.1, 0.05):
        assert errs[dt] / errs[dt / 2] == pytest.approx(32, rel=0.1)


def test_rk4_holds_the_input_and_works_on_casadi():
    """x' = u (constant): one step is exactly x + dt u, numpy and CasADi alike."""
    f = rk4(lambda x, u: u + 0 * x, 0.3)
    np.testing.assert_allclose(f(np.array([1.0, 2.0]), np.array([-1.0, 0.5])), [0.7, 2.15])
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 2)
    F = ca.Function("f", [x, u], [f(x, u)])
    np.testing.assert_allclose(np.asarray(F([1.0, 2.0], [-1.0, 0.5])).reshape(-1), [0.7, 2.15])


def test_linearize_and_state_jacobian():
    from etmpc import linearize, state_jacobian

    A = np.array([[1.0, 0.1], [-0.2, 0.9]])
    B = np.array([[0.0], [0.1]])
    Al, Bl = linearize(lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1)
    np.testing.assert_allclose(Al, A)
    np.testing.assert_allclose(Bl, B)
    # the manipulator at the origin: A = I + dt * [[0, I], [-B0^-1 dg/dq, 0]] + O(dt^2)
    dt = 0.01
    f = rk4(manipulator_dynamics(), dt)
    Am, Bm = linearize(f, 4, 2)
    B0 = np.array([[5.0, 2.0], [2.0, 1.0]])  # B(q = 0)
    G = 9.81 * np.array([[3.0, 1.0], [1.0, 1.0]])  # dg/dq at q = 0
    Ac = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(B0, G), np.zeros((2, 2))]])
    np.testing.assert_allclose(Am, np.eye(4) + dt * Ac, atol=dt**2 * 40)
    np.testing.assert_allclose(Bm[2:], dt * np.linalg.inv(B0), atol=dt**2 * 10)
    # linearisation about another point, and the state Jacobian used for L_f
    xe, ue = np.array([0.3, -0.2, 0.1, 0.4]), np.array([1.0, -2.0])
    Ae, _ = linearize(f, 4, 2, xe, ue)
    Jx = state_jacobian(f, 4, 2)
    np.testing.assert_allclose(Jx(np.r_[xe, ue]), Ae, rtol=1e-12)
    fd = np.column_stack([(f(xe + 1e-6 * e, ue) - f(xe - 1e-6 * e, ue)) / 2e-6 for e in np.eye(4)])
    np.testing.assert_allclose(Ae, fd, atol=1e-7)
