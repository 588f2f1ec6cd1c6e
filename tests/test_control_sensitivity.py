"""Tests of etmpc.control.sensitivity: d u*/d x0 and d X*/d x0 of a solved OCP (Chapter 5, (5.7)),
against the finite-horizon LQ gain and against central differences of re-solved OCPs."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import (LinearMPC, NMPCSettings, NonlinearMPC, PWAMPC, Sensitivity, bemporad_morari_pwa, models,
                   solution_sensitivity)

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q = np.diag([1.0, 0.5])
R = np.array([[0.1]])
PF = np.array([[5.0, 1.0], [1.0, 3.0]])  # not the DARE solution: the recursion matters
TIGHT = NMPCSettings(solver="ipopt", solver_options={"ipopt.tol": 1e-12}, warm_start=False)


def riccati_gains(A, B, Q, R, P, N):
    """K_0..K_{N-1} of the finite-horizon LQ problem with terminal weight P (u_j = K_j x_j)."""
    gains = []
    for _ in range(N):
        K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        gains.append(K)
        P = Q + A.T @ P @ A + A.T @ P @ B @ K
    return gains[::-1]


def lq_nmpc(N, **kw):
    return NonlinearMPC(lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1, N,
                        lambda x, u: ca.bilin(Q, x, x) + ca.bilin(R, u, u), lambda x: ca.bilin(PF, x, x),
                        settings=TIGHT, **kw)


def central_differences(solve, x0, h=1e-5):
    """(d inputs / d x0, d states / d x0) by central differences of re-solved OCPs."""
    cols_u, cols_x = [], []
    for e in np.eye(x0.size):
        up, dn = solve(x0 + h * e), solve(x0 - h * e)
        cols_u.append((up.inputs - dn.inputs) / (2 * h))
        cols_x.append((up.states - dn.states) / (2 * h))
    return np.stack(cols_u, axis=-1), np.stack(cols_x, axis=-1)


# ------------------------------------------------------------------ the LQ closed form


@pytest.mark.parametrize("N", [1, 3, 8])
def test_unconstrained_lq_nmpc_gain_is_the_riccati_gain(N):
    mpc = lq_nmpc(N)
    s = solution_sensitivity(mpc, mpc.solve([1.0, -0.5]))
    assert isinstance(s, Sensitivity) and s.active == () and s.weakly_active == ()
    K = riccati_gains(A, B, Q, R, PF, N)
    np.testing.assert_allclose(s.du0_dx0, K[0], rtol=1e-8)
    # the whole sequence: u_j = K_j x_j along x_{j+1} = A x_j + B u_j, so dX/dx0 is the closed-loop product
    Phi = np.eye(2)
    for j in range(N):
        np.testing.assert_allclose(s.dX_dx0[j], Phi, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(s.dU_dx0[j], K[j] @ Phi, rtol=1e-7, atol=1e-12)
        Phi = (A + B @ K[j]) @ Phi
    np.testing.assert_allclose(s.dX_dx0[N], Phi, rtol=1e-7, atol=1e-12)
    # linear in x0: the same at another state
    s2 = solution_sensitivity(mpc, mpc.solve([-3.0, 2.0]))
    np.testing.assert_allclose(s2.dU_dx0, s.dU_dx0, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("N", [1, 3, 8])
def test_unconstrained_linear_mpc_gain_is_the_riccati_gain(N):
    mpc = LinearMPC(A, B, Q, R, N, P=PF)
    s = solution_sensitivity(mpc, mpc.solve([1.0, -0.5]))
    np.testing.assert_allclose(s.du0_dx0, riccati_gains(A, B, Q, R, PF, N)[0], rtol=1e-8)
    assert s.active == ()


def test_linear_and_nonlinear_agree_and_correction_is_first_order():
    N = 6
    lin, nl = LinearMPC(A, B, Q, R, N, P=PF, u_bounds=(-1.0, 1.0)), lq_nmpc(N, u_bounds=(-1.0, 1.0))
    x = np.array([3.0, 1.0])  # the first inputs saturate
    a, b = solution_sensitivity(lin, lin.solve(x)), solution_sensitivity(nl, nl.solve(x))
    assert a.active == b.active and len(a.active) > 0
    assert all(label.startswith("u_bounds[j=") and label.endswith("lower") for label in a.active)
    np.testing.assert_allclose(a.dU_dx0, b.dU_dx0, atol=1e-6)
    np.testing.assert_allclose(a.dX_dx0, b.dX_dx0, atol=1e-6)
    held = [int(label.split("j=")[1].split(",")[0]) for label in a.active]
    np.testing.assert_allclose(a.dU_dx0[held], 0.0, atol=1e-9)  # an input on its bound does not move
    # the correction (5.7) predicts the re-solved inputs to second order
    dx = np.array([1e-3, -2e-3])
    np.testing.assert_allclose(nl.solve(x + dx).inputs, nl.solve(x).inputs + b.correction(dx), atol=1e-8)


CLARABEL_TIGHT = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}


@pytest.mark.parametrize("x,bound", [([0.5, 0.3], "u_bounds"), ([-2.5, 0.4], "x_bounds[j=5, 1] upper")])
def test_linear_mpc_sensitivity_matches_central_differences(x, bound):
    mpc = LinearMPC(A, B, Q, R, 6, P=PF, u_bounds=(-1.0, 1.0), x_bounds=([-4.0, -4.0], [4.0, 0.8]),
                    solver_options=CLARABEL_TIGHT)
    x = np.array(x)
    s = solution_sensitivity(mpc, mpc.solve(x))
    assert bound in " ".join(s.active) and s.weakly_active == ()
    du, dx = central_differences(mpc.solve, x)
    assert np.abs(du[3:]).max() > 0.1  # not all inputs saturated: the test is not vacuous
    np.testing.assert_allclose(s.dU_dx0, du, atol=1e-5 * np.abs(du).max())
    np.testing.assert_allclose(s.dX_dx0, dx, atol=1e-5 * np.abs(dx).max())


def test_ellipsoidal_terminal_set_sensitivity_matches_central_differences():
    from etmpc import QuadraticTerminalCost
    mpc = LinearMPC(A, B, Q, R, 5, P=PF, terminal_set=QuadraticTerminalCost(PF), terminal_level=0.5,
                    solver_options=CLARABEL_TIGHT)
    x = np.array([1.0, 0.5])
    sol = mpc.solve(x)
    s = solution_sensitivity(mpc, sol)
    assert s.active == ("terminal_level",)
    du, _ = central_differences(mpc.solve, x)
    np.testing.assert_allclose(s.dU_dx0, du, atol=1e-5 * np.abs(du).max())


# ------------------------------------------------------------------ nonlinear, against re-solved OCPs


def unicycle_mpc():
    return NonlinearMPC(models.unicycle_step(0.1), 3, 2, 10,
                        lambda x, u: ca.sumsqr(x) + 0.1 * ca.sumsqr(u), lambda x: 10 * ca.sumsqr(x),
                        u_bounds=([-1.0, -2.0], [1.0, 2.0]), settings=TIGHT)


def pendulum_mpc():
    dt = 0.1
    f = lambda x, u: ca.vertcat(x[0] + dt * x[1], x[1] + dt * (9.81 * ca.sin(x[0]) - 0.1 * x[1] + u[0]))  # noqa
    return NonlinearMPC(f, 2, 1, 15, lambda x, u: 10 * x[0] ** 2 + x[1] ** 2 + 0.1 * u[0] ** 2,
                        lambda x: 50 * ca.sumsqr(x), u_bounds=(-15, 15),
                        state_constraints=lambda x: 1.0 + x[1], settings=TIGHT)  # rate >= -1


@pytest.mark.parametrize("make,x0,expect_active", [
    (unicycle_mpc, [1.0, 0.5, 0.3], "u_bounds[j=0, 0] lower"),   # v saturated at -1 for several steps
    (pendulum_mpc, [0.8, 0.0], "state_constraints"),             # the rate bound is active
    (pendulum_mpc, [0.1, 0.0], None),                            # nothing active
], ids=["unicycle", "pendulum-state-constraint", "pendulum-free"])
def test_nmpc_sensitivity_matches_central_differences(make, x0, expect_active):
    mpc = make()
    x0 = np.array(x0)
    s = solution_sensitivity(mpc, mpc.solve(x0))
    if expect_active is None:
        assert s.active == ()
    else:
        assert any(label.startswith(expect_active) for label in s.active), s.active
    assert s.weakly_active == ()
    du, dx = central_differences(mpc.solve, x0)
    scale_u, scale_x = np.abs(du).max(), np.abs(dx).max()
    np.testing.assert_allclose(s.dU_dx0, du, atol=1e-5 * scale_u)
    np.testing.assert_allclose(s.dX_dx0, dx, atol=1e-5 * scale_x)
    np.testing.assert_allclose(s.dX_dx0[0], np.eye(x0.size), atol=1e-12)


def test_margins_and_level_are_held_at_the_solution():
    mpc = NonlinearMPC(lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1, 8,
                       lambda x, u: ca.bilin(Q, x, x) + ca.bilin(R, u, u), lambda x: ca.bilin(PF, x, x),
                       state_constraints=lambda x: 1.0 - x[0], tightening=True, settings=TIGHT)
    x0 = np.array([0.9, 1.0])
    margins = 0.05 * np.arange(1, 9)[None, :]
    s = solution_sensitivity(mpc, mpc.solve(x0, margins=margins))
    assert any(label.startswith("state_constraints") for label in s.active)
    du, _ = central_differences(lambda x: mpc.solve(x, margins=margins), x0)
    np.testing.assert_allclose(s.dU_dx0, du, atol=1e-5 * np.abs(du).max())


# ------------------------------------------------------------------ where it is not valid, and bad input


def test_weakly_active_constraint_is_reported():
    # x+ = x + u, N = 1, J = x^2 + u^2 + (x + u)^2: u* = -x/2 = -1 at x = 2, exactly on the bound u >= -1
    mpc = NonlinearMPC(lambda x, u: x + u, 1, 1, 1, lambda x, u: x**2 + u**2, lambda x: x**2,
                       u_bounds=(-1, 1), settings=TIGHT)
    sol = mpc.solve([2.0])
    s = solution_sensitivity(mpc, sol, active_tol=1e-3)  # the interior-point multiplier is ~1e-6 here
    assert s.active == () and s.weakly_active == ("u_bounds[j=0, 0] lower",)


def test_licq_failure_raises():
    # u <= 1 both as a bound and as an input constraint: two active constraints with the same gradient
    mpc = NonlinearMPC(lambda x, u: x + u, 1, 1, 1, lambda x, u: x**2 + u**2, lambda x: x**2,
                       u_bounds=(-1, 1), input_constraints=lambda u: u - 1, settings=TIGHT)
    with pytest.raises(ValueError, match="KKT matrix .* singular.*input_constraints"):
        solution_sensitivity(mpc, mpc.solve([-5.0]))


def test_bad_arguments():
    mpc = lq_nmpc(3)
    sol = mpc.solve([1.0, 0.0])
    lin = LinearMPC(A, B, Q, R, 3, P=PF)
    ex = bemporad_morari_pwa()
    pwa = PWAMPC(ex.system, np.eye(2), np.eye(1), 2, u_bounds=ex.u_bounds, x_bounds=ex.x_bounds)
    with pytest.raises(TypeError, match="mpc must be a NonlinearMPC or a LinearMPC"):
        solution_sensitivity(pwa, pwa.solve([1.0, 1.0]))
    with pytest.raises(TypeError, match="solution must be a Solution"):
        solution_sensitivity(mpc, sol.inputs)
    with pytest.raises(ValueError, match="solution does not belong to mpc"):
        solution_sensitivity(lq_nmpc(4), sol)
    with pytest.raises(ValueError, match="lam_g, lam_x and parameters"):
        solution_sensitivity(mpc, lin.solve([1.0, 0.0]))
    with pytest.raises(ValueError, match="active_tol must be positive"):
        solution_sensitivity(mpc, sol, active_tol=0.0)
    with pytest.raises(TypeError, match="bound_tol must be a real number"):
        solution_sensitivity(mpc, sol, bound_tol="1e-6")
    s = solution_sensitivity(mpc, sol)
    assert s.correction(np.zeros(2)).shape == (3, 1)
