"""Tests of etmpc.control.nonlinear (nonlinear MPC of (3.5a)-(3.5b) with CasADi)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from etmpc import NMPCSettings, NonlinearMPC, Solution, available_solvers
from etmpc import SolveError as NMPCSolveError
from etmpc import Plan
from etmpc import simulate
from etmpc import SelfTrigger

# A linear system written as CasADi expressions (test 1, 5, 6)
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q = np.diag([1.0, 0.5])
R = np.array([[0.1]])
P = scipy.linalg.solve_discrete_are(A, B, Q, R)
K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)  # u = Kx
STATES = [np.array([1.0, -0.5]), np.array([-2.0, 0.3]), np.array([0.1, 2.0])]


def lin(x, u):
    return A @ x + B @ u


def quad_stage(x, u):
    return ca.bilin(Q, x, x) + ca.bilin(R, u, u)


def quad_terminal(x):
    return ca.bilin(P, x, x)


def lqr_mpc(N, **kw):
    return NonlinearMPC(lin, 2, 1, N, quad_stage, quad_terminal, **kw)


def lqr_closed_loop(x, N):
    xs = [x]
    us = []
    for _ in range(N):
        us.append(K @ xs[-1])
        xs.append((A + B @ K) @ xs[-1])
    return np.array(us), np.array(xs)


# Pendulum (x = [angle, rate]), explicit Euler: test 3 and 8
DT = 0.1


def pendulum(x, u):
    return ca.vertcat(x[0] + DT * x[1], x[1] + DT * (9.81 * ca.sin(x[0]) - 0.1 * x[1] + u[0]))


def pendulum_np(x, u):
    return np.asarray(pendulum(x, u), dtype=float).reshape(-1)


def pendulum_mpc(N=20, **settings):
    return NonlinearMPC(
        pendulum, 2, 1, N,
        stage_cost=lambda x, u: 10 * x[0] ** 2 + x[1] ** 2 + 0.1 * u[0] ** 2,
        terminal_cost=lambda x: 50 * ca.sumsqr(x),
        u_bounds=(-15, 15),
        settings=NMPCSettings(**settings),
    )


# ------------------------------------------------------------ 1. LQR equivalence


@pytest.mark.parametrize("N", [1, 5])
def test_unconstrained_linear_quadratic_equals_lqr(N):
    mpc = lqr_mpc(N)
    for x in STATES:
        sol = mpc.solve(x)
        assert isinstance(sol, Solution) and sol.success
        assert sol.inputs.shape == (N, 1) and sol.states.shape == (N + 1, 2)
        np.testing.assert_allclose(sol.inputs[0], K @ x, atol=1e-6)
        us, xs = lqr_closed_loop(x, N)
        np.testing.assert_allclose(sol.inputs, us, atol=1e-6)
        np.testing.assert_allclose(sol.states, xs, atol=1e-6)
        # with the DARE terminal weight, J_N^*(x) = x'Px for every N
        assert sol.cost == pytest.approx(float(x @ P @ x), rel=1e-6)
        assert sol.iterations >= 0 and sol.solve_time >= 0


# ------------------------------------------------------------ 2. scalar nonlinear


@pytest.mark.parametrize("x", [0.5, -1.2, 2.0])
def test_scalar_nonlinear_known_answer(x):
    # x+ = x^3 + u, N = 1, J = x^2 + u^2 + (x^3 + u)^2:
    # dJ/du = 2u + 2(x^3 + u) = 0  =>  u* = -x^3/2,  J* = x^2 + x^6/2.
    mpc = NonlinearMPC(lambda x, u: x**3 + u, 1, 1, 1, lambda x, u: x**2 + u**2, lambda x: x**2)
    sol = mpc.solve([x])
    assert sol.inputs[0, 0] == pytest.approx(-(x**3) / 2, abs=1e-7)
    assert sol.states[1, 0] == pytest.approx(x**3 / 2, abs=1e-7)
    assert sol.cost == pytest.approx(x**2 + x**6 / 2, rel=1e-8)


def test_integrator_docstring_case():
    # x+ = x + u, N = 1, L = x^2 + u^2, V = x^2  =>  u* = -x/2
    mpc = NonlinearMPC(lambda x, u: x + u, 1, 1, 1, lambda x, u: x**2 + u**2, lambda x: x**2)
    assert mpc.solve([2.0]).inputs[0, 0] == pytest.approx(-1.0, abs=1e-8)
    assert mpc.symbolic == "SX"


def test_mx_only_model_falls_back_to_mx():
    def f(x, u):
        if not isinstance(x, ca.MX):
            raise TypeError("this model only traces with MX")
        return x + u

    mpc = NonlinearMPC(f, 1, 1, 1, lambda x, u: x**2 + u**2, lambda x: x**2)
    assert mpc.symbolic == "MX"
    assert mpc.solve([2.0]).inputs[0, 0] == pytest.approx(-1.0, abs=1e-8)


# ------------------------------------------------------------ 3. warm start


def test_warm_start_reduces_ipopt_iterations():
    x0 = np.array([0.8, 0.0])
    warm = pendulum_mpc(warm_start=True)
    cold = pendulum_mpc(warm_start=False)
    s0 = warm.solve(x0, k=0)
    cold.solve(x0, k=0)
    x1 = pendulum_np(x0, s0.inputs[0])  # nominal step with the first input
    s_warm = warm.solve(x1, k=1)
    s_cold = cold.solve(x1, k=1)
    print(f"ipopt iterations at x(1): warm {s_warm.iterations}, cold {s_cold.iterations}")
    assert s_warm.iterations <= s_cold.iterations
    np.testing.assert_allclose(s_warm.inputs, s_cold.inputs, atol=1e-6)
    assert s_warm.cost == pytest.approx(s_cold.cost, rel=1e-8)


def test_warm_start_guess_is_shifted_previous_solution():
    mpc = pendulum_mpc(N=6)
    x0 = np.array([0.5, 0.0])
    prev = mpc.solve(x0, k=10)
    x = np.array([0.3, -0.2])
    for k, shift in [(12, 2), (11, 1), (10, 0), (30, 6)]:  # k - k_prev, clamped to N
        inputs, states, duals = mpc._guess(x, k, None)
        assert duals is None  # warm_start_dual off by default
        np.testing.assert_array_equal(inputs[: 6 - shift], prev.inputs[shift:])
        np.testing.assert_array_equal(inputs[6 - shift:], np.repeat(prev.inputs[-1:], shift, axis=0))
        # the previous prediction shifted, its tail continued with f and the last input ...
        chain = list(prev.states[shift:])
        while len(chain) < 7:
            chain.append(pendulum_np(chain[-1], prev.inputs[-1]))
        np.testing.assert_allclose(states[1:], np.array(chain[1:]), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(states[1: 7 - shift], prev.states[shift + 1:])
        np.testing.assert_array_equal(states[0], x)  # ... and x_0 = the measured state
    # an explicit guess wins over the warm start; inputs alone are simulated with f
    u = np.full((6, 1), 0.5)
    inputs, states, _ = mpc._guess(x, 12, u)
    np.testing.assert_array_equal(inputs, u)
    np.testing.assert_allclose(states[1], pendulum_np(x, u[0]))
    sol = mpc.solve(x, k=12, initial_guess=u)
    assert sol.k == 12 and mpc.last_solution is sol
    mpc.reset()
    assert mpc.last_solution is None


def test_sqpmethod_warm_start_iterations():
    x0 = np.array([0.8, 0.0])
    warm = pendulum_mpc(solver="sqpmethod", warm_start=True)
    cold = pendulum_mpc(solver="sqpmethod", warm_start=False)
    x1 = pendulum_np(x0, warm.solve(x0, k=0).inputs[0])
    s_warm, s_cold = warm.solve(x1, k=1), cold.solve(x1, k=1)
    print(f"sqpmethod iterations at x(1): warm {s_warm.iterations}, cold {s_cold.iterations}")
    assert s_warm.iterations <= s_cold.iterations


# ------------------------------------------------------------ 4. constraints


def test_input_bounds_and_nonlinear_input_constraint():
    # x+ = x + u in R^2 from far away: unconstrained u would be large
    mpc = NonlinearMPC(
        lambda x, u: x + u, 2, 2, 4,
        stage_cost=lambda x, u: ca.sumsqr(x) + 0.01 * ca.sumsqr(u),
        terminal_cost=lambda x: 10 * ca.sumsqr(x),
        u_bounds=([-1.8, -1.0], 1.8),
        input_constraints=lambda u: ca.sumsqr(u) - 4,  # ||u||^2 - 4 <= 0
    )
    sol = mpc.solve([10.0, 10.0])
    tol = 1e-6
    assert np.all(sol.inputs[:, 0] >= -1.8 - tol) and np.all(sol.inputs <= 1.8 + tol)
    assert np.all(sol.inputs[:, 1] >= -1.0 - tol)
    norms = np.linalg.norm(sol.inputs, axis=1)
    assert np.all(norms <= 2 + tol)
    # both active at the first step: u_2 = -1 on its bound, ||u|| = 2 on the circle
    assert sol.inputs[0, 1] == pytest.approx(-1.0, abs=1e-5)
    assert norms[0] == pytest.approx(2.0, abs=1e-5)
    assert sol.inputs[0, 0] == pytest.approx(-np.sqrt(3.0), abs=1e-5)


def _bounded_double_integrator(N):
    # the cost pulls x1 to 2 but the state constraint is x1 <= 1: g(x) = 1 - x1 >= margin_j
    return NonlinearMPC(
        lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]), 2, 1, N,
        stage_cost=lambda x, u: (x[0] - 2) ** 2 + 0.01 * u[0] ** 2,
        terminal_cost=lambda x: 10 * (x[0] - 2) ** 2,
        u_bounds=(-5, 5),
        state_constraints=lambda x: 1 - x[0],
        tightening=True,
    )


def test_state_constraint_margins_tighten():
    N = 8
    mpc = _bounded_double_integrator(N)
    x0 = [0.5, 1.0]
    tol = 1e-6
    plain = mpc.solve(x0)  # default margins: zeros
    assert np.all(plain.states[1:, 0] <= 1 + tol)
    assert plain.states[1:, 0].max() == pytest.approx(1.0, abs=1e-5)  # the bound is active
    margins = (0.03 * np.arange(1, N + 1))[None, :]  # (n_g, N), growing like B_j
    tight = mpc.solve(x0, margins=margins)
    assert np.all(tight.states[1:, 0] <= 1 - margins[0] + tol)
    assert np.any(np.isclose(tight.states[1:, 0], 1 - margins[0], atol=1e-5))
    assert tight.cost > plain.cost
    # a scalar margin broadcasts to every step; larger margins cost more
    tighter = mpc.solve(x0, margins=0.3)
    assert np.all(tighter.states[1:, 0] <= 0.7 + tol)
    assert tighter.cost > tight.cost
    # the initial state itself is not constrained (x_0 = x is measured)
    assert mpc.solve([0.95, -1.0], margins=0.1).states[0, 0] == pytest.approx(0.95)


def test_state_constraints_without_tightening_are_fixed():
    mpc = NonlinearMPC(
        lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]), 2, 1, 6,
        stage_cost=lambda x, u: (x[0] - 2) ** 2 + 0.01 * u[0] ** 2,
        state_constraints=lambda x: ca.vertcat(1 - x[0], x[1] + 1),  # x1 <= 1, x2 >= -1
    )
    sol = mpc.solve([0.5, 1.0])
    assert np.all(sol.states[1:, 0] <= 1 + 1e-6) and np.all(sol.states[1:, 1] >= -1 - 1e-6)
    assert mpc.n_g == 2
    with pytest.raises(ValueError, match="margins"):
        mpc.solve([0.5, 1.0], margins=0.1)


# ------------------------------------------------------------ 5. terminal set


def test_terminal_set_respected_and_level_is_a_parameter():
    mpc = lqr_mpc(8, u_bounds=(-10, 10), terminal_set=quad_terminal, terminal_level=2.0)
    x = np.array([1.0, 0.5])
    free = lqr_mpc(8, u_bounds=(-10, 10)).solve(x)
    assert float(free.states[-1] @ P @ free.states[-1]) > 2.0  # the set matters here
    sol = mpc.solve(x)
    assert float(sol.states[-1] @ P @ sol.states[-1]) <= 2.0 + 1e-6
    sol2 = mpc.solve(x, terminal_level=0.5)  # tighter level, same instance
    assert float(sol2.states[-1] @ P @ sol2.states[-1]) <= 0.5 + 1e-6
    assert sol2.cost > sol.cost
    big = mpc.solve(x, terminal_level=1e6)  # inactive: the unconstrained answer
    np.testing.assert_allclose(big.inputs, free.inputs, atol=1e-5)


def test_infeasible_terminal_set_raises_with_state_k_and_status():
    mpc = lqr_mpc(1, u_bounds=(-0.1, 0.1), terminal_set=quad_terminal, terminal_level=1e-3)
    ok = mpc.solve([0.01, 0.0], k=6)
    with pytest.raises(NMPCSolveError) as info:
        mpc.solve([5.0, 5.0], k=7)
    err = info.value
    msg = str(err)
    print(msg)
    assert "[5.0, 5.0]" in msg and "k = 7" in msg
    assert err.status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert f"'{err.status}'" in msg
    assert err.k == 7 and np.array_equal(err.x, [5.0, 5.0])
    assert mpc.last_solution is ok  # a failed solve leaves the warm start alone


def test_infeasible_initial_state_for_state_constraints_raises():
    # x+ = x + u, |u| <= 0.5, x <= 1 at j = 1..N: from x = 3, x_1 >= 2.5 > 1
    mpc = NonlinearMPC(
        lambda x, u: x + u, 1, 1, 3, lambda x, u: x**2 + u**2,
        u_bounds=(-0.5, 0.5), state_constraints=lambda x: 1 - x,
    )
    assert mpc.solve([1.2]).success
    # the default "auto": sqpmethod fails, ipopt detects the infeasibility; both are named
    with pytest.raises(NMPCSolveError, match=r"x = \[3\.0\], k = 4: status 'sqpmethod: .*; ipopt: "
                                             r"Infeasible_Problem_Detected' \(ipopt, "):
        mpc.solve([3.0], k=4)


# ------------------------------------------------------------ 6. other solvers, silence


def test_sqpmethod_matches_ipopt_and_both_are_silent(capfd):
    capfd.readouterr()
    ipopt = lqr_mpc(5)
    sqp = lqr_mpc(5, settings=NMPCSettings(solver="sqpmethod"))
    for x in STATES:
        a, b = ipopt.solve(x), sqp.solve(x)
        np.testing.assert_allclose(b.inputs, a.inputs, atol=1e-5)
        np.testing.assert_allclose(b.states, a.states, atol=1e-5)
        assert b.cost == pytest.approx(a.cost, abs=1e-5)
        assert b.status == "Solve_Succeeded"
    # constrained and nonlinear problems, and failures, are silent too
    pendulum_mpc(N=5).solve([0.3, 0.0])
    pendulum_mpc(N=5, solver="sqpmethod").solve([0.3, 0.0])
    bad = lqr_mpc(1, u_bounds=(-0.1, 0.1), terminal_set=quad_terminal, terminal_level=1e-3,
                  settings=NMPCSettings(solver="sqpmethod"))
    with pytest.raises(NMPCSolveError):
        bad.solve([5.0, 5.0])
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.skipif("fatrop" not in available_solvers(), reason="fatrop not in this CasADi build")
def test_fatrop_matches_ipopt_and_is_silent(capfd):
    capfd.readouterr()
    kw = dict(u_bounds=(-10, 10), terminal_set=quad_terminal, terminal_level=2.0,
              input_constraints=lambda u: u**2 - 36, state_constraints=lambda x: 1.1 - x[0], tightening=True)
    ipopt = lqr_mpc(8, **kw)
    fatrop = lqr_mpc(8, settings=NMPCSettings(solver="fatrop"), **kw)
    x = np.array([1.0, 0.5])
    a, b = ipopt.solve(x, margins=0.075), fatrop.solve(x, margins=0.075)
    assert np.abs(a.inputs).max() == pytest.approx(6.0, abs=1e-6)  # u^2 <= 36 active
    assert float(a.states[-1] @ P @ a.states[-1]) == pytest.approx(2.0, abs=1e-6)  # X_f active
    assert a.states[1:, 0].max() <= 1.025 + 1e-6  # x1 <= 1.1 - 0.075
    np.testing.assert_allclose(b.inputs, a.inputs, atol=1e-5)
    assert b.success
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_solver_options_merge_over_quiet_defaults(capfd):
    capfd.readouterr()
    # dotted keys are accepted; max_iter=1 makes a nonlinear problem fail
    mpc = pendulum_mpc(N=10, solver_options={"ipopt.tol": 1e-10}, max_iter=1)
    with pytest.raises(NMPCSolveError, match="Maximum_Iterations_Exceeded"):
        mpc.solve([0.8, 0.0])
    assert capfd.readouterr().out == ""
    with pytest.raises(ValueError, match="solver_options"):
        pendulum_mpc(N=2, solver_options={"no_such_option": 1})


# ------------------------------------------------------------ 7. bad inputs


def test_bad_state():
    mpc = lqr_mpc(2)
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        mpc.solve([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="x must be finite"):
        mpc.solve([np.nan, 1.0])
    with pytest.raises(ValueError, match="x must be finite"):
        mpc.solve([np.inf, 1.0])
    with pytest.raises(ValueError, match="k must be a non-negative integer"):
        mpc.solve([1.0, 0.0], k=1.5)
    with pytest.raises(ValueError, match="terminal_level"):
        mpc.solve([1.0, 0.0], terminal_level=1.0)


@pytest.mark.parametrize("N", [0, -1, 2.5])
def test_bad_horizon(N):
    with pytest.raises(ValueError, match="N must be a positive integer"):
        lqr_mpc(N)


def test_bad_settings_and_arguments():
    with pytest.raises(ValueError, match="solver must be one of"):
        NMPCSettings(solver="snopt-ish")
    with pytest.raises(ValueError, match="max_iter"):
        NMPCSettings(max_iter=0)
    with pytest.raises(TypeError, match="solver_options"):
        NMPCSettings(solver_options=[("a", 1)])
    with pytest.raises(TypeError, match="settings"):
        lqr_mpc(2, settings={"solver": "ipopt"})
    with pytest.raises(ValueError, match="n must be a positive integer"):
        NonlinearMPC(lin, 0, 1, 2, quad_stage)
    with pytest.raises(TypeError, match="f must be callable"):
        NonlinearMPC(A, 2, 1, 2, quad_stage)
    with pytest.raises(ValueError, match="f must return 3 entries"):
        NonlinearMPC(lambda x, u: x[:2], 3, 1, 2, lambda x, u: ca.sumsqr(x))
    with pytest.raises(ValueError, match="stage_cost must return 1 entry"):
        NonlinearMPC(lin, 2, 1, 2, lambda x, u: x)
    with pytest.raises(ValueError, match="u_bounds"):
        lqr_mpc(2, u_bounds=(1, -1))
    with pytest.raises(ValueError, match="tightening"):
        lqr_mpc(2, tightening=True)
    with pytest.raises(ValueError, match="terminal_level is required"):
        lqr_mpc(2, terminal_set=quad_terminal)
    mpc = _bounded_double_integrator(4)
    with pytest.raises(ValueError, match=r"margins must have shape \(1, 4\)"):
        mpc.solve([0.0, 0.0], margins=np.zeros((2, 4)))
    with pytest.raises(ValueError, match="margins must be finite"):
        mpc.solve([0.0, 0.0], margins=np.nan)
    with pytest.raises(ValueError, match="initial_guess"):
        mpc.solve([0.0, 0.0], initial_guess=np.zeros((3, 1)))


# ------------------------------------------------------------ 8. controller / Plan


def test_controller_returns_open_loop_plan():
    N = 5
    mpc = pendulum_mpc(N=N)
    ctrl = mpc.controller()
    x = np.array([0.3, 0.0])
    plan = ctrl(x, 0)
    assert isinstance(plan, Plan)
    assert plan.hold is False and plan.length == N and len(plan.inputs) == N
    sol = mpc.last_solution
    # default reference: forward integration of the nominal model with the optimal inputs
    np.testing.assert_array_equal(plan.reference, mpc.predict(x, sol.inputs))
    np.testing.assert_allclose(plan.reference, sol.states, atol=1e-6)  # the solver's states, to its tolerance
    np.testing.assert_array_equal(plan.inputs, sol.inputs)
    assert plan.cost == sol.cost and sol.k == 0
    plan_s = mpc.controller(reference="solver")(x, 0)
    np.testing.assert_array_equal(plan_s.reference, mpc.last_solution.states)
    with pytest.raises(ValueError, match="reference"):
        mpc.controller(reference="bogus")


def test_nominal_plant_has_exactly_zero_error_with_rollout_reference():
    N = 4
    mpc = pendulum_mpc(N=N)
    res = simulate(mpc.step, mpc.controller(), SelfTrigger(lambda x: None), [0.3, 0.0], 2 * N)
    assert np.max(res.error_norms) == 0.0


def test_controller_in_closed_loop_algorithm_2():
    # a rule that never fires: each sequence runs open loop until it runs out (N steps)
    N = 4
    mpc = pendulum_mpc(N=N)
    res = simulate(pendulum_np, mpc.controller(), SelfTrigger(lambda x: None), [0.3, 0.0], 3 * N)
    assert res.n_evaluations == 3
    np.testing.assert_array_equal(res.trigger_instants, [0, N, 2 * N])
    assert mpc.last_solution.k == 2 * N
    # nominal plant: the states follow the predictions, so the error stays ~0
    assert np.max(res.error_norms) < 1e-8
    assert abs(res.x[-1, 0]) < abs(res.x[0, 0])


# ------------------------------------------------------------ 9. settings, tightening forms, multipliers


ACCEPTABLE = {"ipopt.tol": 1e-30, "ipopt.acceptable_tol": 1e-2, "ipopt.acceptable_iter": 1}


def test_accept_inaccurate_decides_on_ipopts_acceptable_level():
    ok = pendulum_mpc(N=10, solver="ipopt", solver_options=ACCEPTABLE)
    assert ok.settings.accept_inaccurate is True  # the default: Chapter 3's runs accept it
    assert ok.solve([0.8, 0.0]).status == "Solved_To_Acceptable_Level"
    strict = pendulum_mpc(N=10, solver="ipopt", solver_options=ACCEPTABLE, accept_inaccurate=False)
    with pytest.raises(NMPCSolveError, match="status 'Solved_To_Acceptable_Level'") as info:
        strict.solve([0.8, 0.0], k=3)
    assert info.value.k == 3 and info.value.iterations > 0
    with pytest.raises(TypeError, match="accept_inaccurate must be a bool"):
        NMPCSettings(accept_inaccurate="no")
    with pytest.raises(TypeError, match="warm_start must be a bool"):
        NMPCSettings(warm_start=1)
    with pytest.raises(TypeError, match="solver must be a str"):
        NMPCSettings(solver=None)


def test_tightening_array_gives_default_margins():
    N = 8
    margins = (0.03 * np.arange(1, N + 1))[None, :]
    per_solve = _bounded_double_integrator(N)
    default = NonlinearMPC(
        lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]), 2, 1, N,
        stage_cost=lambda x, u: (x[0] - 2) ** 2 + 0.01 * u[0] ** 2,
        terminal_cost=lambda x: 10 * (x[0] - 2) ** 2, u_bounds=(-5, 5),
        state_constraints=lambda x: 1 - x[0], tightening=margins,
    )
    assert default.tightening is True
    np.testing.assert_array_equal(default.margins, margins)
    x0 = [0.5, 1.0]
    a, b = default.solve(x0), per_solve.solve(x0, margins=margins)
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-8)
    # margins= per solve still overrides; set_tightening changes the default
    np.testing.assert_allclose(default.solve(x0, margins=0.0).inputs, per_solve.solve(x0).inputs, atol=1e-8)
    default.set_tightening(None)
    np.testing.assert_array_equal(default.margins, np.zeros((1, N)))
    per_solve.set_tightening(0.3)
    assert np.all(per_solve.solve(x0).states[1:, 0] <= 0.7 + 1e-6)
    with pytest.raises(ValueError, match="set_tightening needs an MPC built with tightening"):
        lqr_mpc(2).set_tightening(0.1)
    with pytest.raises(ValueError, match=r"margins must have shape \(1, 8\)"):
        per_solve.set_tightening(np.zeros((2, 8)))
    with pytest.raises(ValueError, match="tightening needs state_constraints"):
        lqr_mpc(2, tightening=np.zeros((1, 2)))
    assert lqr_mpc(2, tightening=None).tightening is False


def test_solution_carries_multipliers_gradient_and_parameters():
    mpc = _bounded_double_integrator(4)
    sol = mpc.solve([0.5, 1.0], margins=0.1, k=2)
    ocp = mpc.transcription
    assert sol.lam_g.shape == ocp.lbg.shape and sol.lam_x.shape == ocp.lbx.shape
    np.testing.assert_array_equal(sol.parameters, ocp.pack(np.array([0.5, 1.0]), np.full((1, 4), 0.1), None))
    assert sol.gradient.shape == (2,) and sol.k == 2
    # the state constraint is active somewhere: its multiplier is nonzero there (g >= 0: lam <= 0)
    lam = np.concatenate([sol.lam_g[b.rows] for b in ocp.blocks if b.name == "state_constraints"])
    assert lam.min() < -1e-6


def test_argument_kinds():
    with pytest.raises(TypeError, match="stage_cost must be callable"):
        NonlinearMPC(lin, 2, 1, 2, "x'Qx")
    with pytest.raises(TypeError, match="terminal_cost must be callable"):
        NonlinearMPC(lin, 2, 1, 2, quad_stage, P)
    with pytest.raises(TypeError, match="n must be a positive integer"):
        NonlinearMPC(lin, "2", 1, 2, quad_stage)
    with pytest.raises(TypeError, match="terminal_set must be a pair"):
        lqr_mpc(2, terminal_set=P)
    with pytest.raises(ValueError, match="terminal_level given without terminal_set"):
        lqr_mpc(2, terminal_level=1.0)


@pytest.mark.skipif("fatrop" not in __import__("etmpc").available_solvers(), reason="no fatrop in this CasADi")
def test_fatrop_converged_solve_with_a_nonzero_code_is_accepted_after_a_kkt_check():
    """fatrop returns code 1 at converged points of the camera OCP; the KKT residuals decide."""
    import casadi as ca

    from etmpc import NMPCSettings, NonlinearMPC, SolveError, examples

    ex = examples.make_vehicle()
    p, F = ex.params, ex.mpc._F

    def build(solver, margin=0.0, max_iter=None):
        return NonlinearMPC(lambda x, u: F(x, u), 3, 2, p.N, ex.stage, ex.V,
                            input_constraints=lambda u: ca.sumsqr(u) - p.u_norm_max**2,
                            state_constraints=lambda x: ex.camera_range(x) - margin,
                            settings=NMPCSettings(solver=solver, max_iter=max_iter))

    ref = build("ipopt").solve(ex.x0)
    sol = build("fatrop").solve(ex.x0)
    assert sol.cost == pytest.approx(ref.cost, rel=1e-7)
    assert "KKT verified" in sol.status or "SUCCESS" in sol.status
    mpc = build("fatrop", margin=1e3, max_iter=50)   # g(x) >= 1000: infeasible (fatrop may iterate long)
    with pytest.raises(SolveError):
        mpc.solve(ex.x0)
    ocp = mpc.transcription
    assert ocp.kkt_residuals(ocp.initial_point(ref.states, ref.inputs), mpc._parameters(ex.x0, None, None),
                             ref.lam_g, ref.lam_x)[0] > 100   # the ipopt solution of the original violates it


def test_auto_solver_tries_sqpmethod_then_falls_back_to_ipopt_and_says_so():
    from etmpc import NMPCSettings, NonlinearMPC, QuadraticStageCost, auto_chain, models

    assert auto_chain() == ("sqpmethod", "ipopt")   # fatrop left out: it can fail to return
    f = models.unicycle_step(0.1)
    stage = QuadraticStageCost(np.eye(3), np.eye(2))

    def build(**options):
        return NonlinearMPC(f, 3, 2, 20, stage, lambda x: 10 * ca.sumsqr(x), u_bounds=(-2, 2),
                            settings=NMPCSettings(solver="auto", solver_options=options))

    x0 = [-4.0, 1.5, -0.5]
    ref = NonlinearMPC(f, 3, 2, 20, stage, lambda x: 10 * ca.sumsqr(x), u_bounds=(-2, 2),
                       settings=NMPCSettings(solver="ipopt")).solve(x0)
    direct = build().solve(x0)
    assert "fallback" not in direct.status and direct.cost == pytest.approx(ref.cost, rel=1e-7)
    # sqpmethod cannot converge in 1 iteration; its group does not reach ipopt (which would reject it)
    fell = build(**{"sqpmethod.max_iter": 1, "ipopt.tol": 1e-10}).solve(x0)
    assert fell.status.startswith("ipopt: Solve_Succeeded, fallback after sqpmethod")
    assert fell.cost == pytest.approx(ref.cost, rel=1e-7)


# ------------------------------------------------------------ 10. the rollout in one call, the dual warm start


def _python_rollout(mpc, x, inputs, **kw):
    from etmpc.control.base import rollout

    return rollout(mpc.step, x, inputs, **kw)


def _book_models():
    """The unicycle of Example 2 and the arm of Example 1 (RK4 of the manipulator), as the examples build them."""
    from etmpc.models import ManipulatorParams, manipulator_dynamics, rk4, unicycle_step

    uni = NonlinearMPC(unicycle_step(0.1), 3, 2, 20, lambda x, u: ca.sumsqr(x) + ca.sumsqr(u),
                       lambda x: 10 * ca.sumsqr(x), input_constraints=lambda u: ca.sumsqr(u) - 4)
    robot = ManipulatorParams()
    arm = NonlinearMPC(rk4(manipulator_dynamics(robot), 0.1), 4, 2, 10,
                       lambda x, u: ca.sumsqr(x) + 0.1 * ca.sumsqr(u), lambda x: 10 * ca.sumsqr(x),
                       u_bounds=(-robot.tau_max, robot.tau_max))
    return {"unicycle": (uni, 3.0), "arm": (arm, robot.tau_max)}


@pytest.mark.parametrize("model", ["unicycle", "arm"])
def test_predict_equals_the_python_rollout_bit_for_bit(model):
    mpc, u_scale = _book_models()[model]
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.normal(size=mpc.n)
        for L in (mpc.N, 1, 3):
            U = u_scale * rng.uniform(-1, 1, size=(L, mpc.m))
            np.testing.assert_array_equal(mpc.predict(x, U), _python_rollout(mpc, x, U))


def test_predict_shapes_and_errors():
    mpc = pendulum_mpc(N=5)
    x = np.array([0.3, 0.1])
    np.testing.assert_array_equal(mpc.predict(x, np.zeros((0, 1))), x[None, :])
    np.testing.assert_array_equal(mpc.predict(x, [0.1, 0.2]), mpc.predict(x, [[0.1], [0.2]]))  # m = 1
    with pytest.raises(ValueError, match=r"inputs must have shape \(L, 1\)"):
        mpc.predict(x, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="x must have 2 entries"):
        mpc.predict([0.0], np.zeros((3, 1)))


def test_predict_on_an_mx_model_equals_the_python_rollout():
    def f(x, u):
        if not isinstance(x, ca.MX):
            raise TypeError("this model only traces with MX")
        return ca.vertcat(x[0] + 0.1 * ca.sin(x[1]), x[1] + 0.1 * u[0])

    mpc = NonlinearMPC(f, 2, 1, 6, lambda x, u: ca.sumsqr(x) + ca.sumsqr(u))
    assert mpc.symbolic == "MX"
    U = np.linspace(-1, 1, 6)[:, None]
    np.testing.assert_array_equal(mpc.predict([0.4, -0.2], U), _python_rollout(mpc, [0.4, -0.2], U))


def test_warm_start_tail_past_a_blow_up_holds_the_last_finite_state():
    # x+ = 1e200 x^2 + u overflows from x = 1: the Python rollout's hold_nonfinite behaviour is kept
    mpc = NonlinearMPC(lambda x, u: 1e200 * x**2 + u, 1, 1, 3, lambda x, u: x**2 + u**2)
    tail = np.zeros((3, 1))
    with np.errstate(over="ignore"):
        held = mpc._rollout(np.array([1.0]), tail, hold_nonfinite=True)
        np.testing.assert_array_equal(held, _python_rollout(mpc, [1.0], tail, hold_nonfinite=True))
    assert np.all(np.isfinite(held))
    prev = Solution(inputs=tail, states=np.array([[0.0], [0.0], [0.0], [1.0]]), cost=0.0, status="test")
    with np.errstate(over="ignore"):
        inputs, states = mpc._shifted(prev, 2, np.array([0.5]))
    # [x, 1], then the tail f(1, 0) = 1e200 and f(1e200, 0) = inf, held at 1e200
    np.testing.assert_array_equal(states[:, 0], [0.5, 1.0, 1e200, 1e200])


def test_controller_reference_is_the_one_call_prediction():
    mpc = pendulum_mpc(N=8)
    x = np.array([0.4, 0.0])
    plan = mpc.controller()(x, 0)
    np.testing.assert_array_equal(plan.reference, _python_rollout(mpc, x, plan.inputs))


@pytest.mark.parametrize("solver", ["ipopt", "sqpmethod"])
def test_dual_warm_start_reaches_the_cold_dual_optimum(solver):
    warm = pendulum_mpc(solver=solver, warm_start_dual=True)
    cold = pendulum_mpc(solver=solver)
    x = np.array([0.8, 0.0])
    iters_warm = iters_cold = 0
    for k in range(15):
        s_w, s_c = warm.solve(x, k=k), cold.solve(x, k=k)
        np.testing.assert_allclose(s_w.inputs, s_c.inputs, atol=1e-6)
        np.testing.assert_allclose(s_w.lam_g, s_c.lam_g, atol=1e-5)
        assert s_w.cost == pytest.approx(s_c.cost, rel=1e-7)
        iters_warm += s_w.iterations
        iters_cold += s_c.iterations
        x = pendulum_np(x, s_c.inputs[0])
    print(f"{solver} iterations over 15 closed-loop solves: dual warm start {iters_warm}, cold duals {iters_cold}")
    if solver == "ipopt":   # the first solve is cold in both; the warm ones start from the shifted multipliers
        assert warm._warm_chain is not None and warm._warm_chain[0][1] is not warm._chain[0][1]


def test_dual_warm_start_passes_the_shifted_multipliers():
    mpc = pendulum_mpc(N=6, warm_start_dual=True)
    x = np.array([0.5, 0.0])
    _, _, duals = mpc._guess(x, 0, None)
    assert duals is None   # nothing to shift yet: ipopt's own initialisation
    prev = mpc.solve(x, k=0)
    for k, shift in ((1, 1), (3, 3), (0, 0)):
        _, _, (lam_g, lam_x) = mpc._guess(x, k, None)
        rows, cols = mpc.transcription.dual_shift(shift)
        np.testing.assert_array_equal(lam_g, prev.lam_g[rows])
        np.testing.assert_array_equal(lam_x, prev.lam_x[cols])
    # a Solution given as initial_guess brings its own multipliers, unshifted
    _, _, (lam_g, lam_x) = mpc._guess(x, 5, prev)
    np.testing.assert_array_equal(lam_g, prev.lam_g)
    np.testing.assert_array_equal(lam_x, prev.lam_x)
    _, _, duals = mpc._guess(x, 5, prev.inputs)
    assert duals is None


def test_dual_warm_start_options_and_validation():
    from etmpc.control._casadi_options import _solver_options

    assert NMPCSettings().warm_start_dual is False
    with pytest.raises(TypeError, match="warm_start_dual must be a bool"):
        NMPCSettings(warm_start_dual="yes")
    with pytest.raises(ValueError, match="warm_start_dual=True needs warm_start=True"):
        NMPCSettings(warm_start=False, warm_start_dual=True)
    st = NMPCSettings(solver="ipopt", warm_start_dual=True, solver_options={"ipopt.warm_start_bound_push": 1e-9})
    warm = _solver_options(st, [True], warm_dual=True)["ipopt"]
    assert warm["warm_start_init_point"] == "yes" and warm["warm_start_bound_push"] == 1e-9
    assert "warm_start_init_point" not in _solver_options(st, [True])["ipopt"]
    # the user's options win over the warm start's
    st = NMPCSettings(solver="ipopt", warm_start_dual=True, solver_options={"ipopt.warm_start_init_point": "no"})
    assert _solver_options(st, [True], warm_dual=True)["ipopt"]["warm_start_init_point"] == "no"
    # sqpmethod and fatrop take the multipliers without extra options
    for solver in ("sqpmethod", "fatrop"):
        if solver in available_solvers():
            one = NMPCSettings(solver=solver, warm_start_dual=True)
            assert _solver_options(one, [True], warm_dual=True) == _solver_options(one, [True])
