"""Tests of etmpc.control.linear.LinearMPC and etmpc.analysis.estimates."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import models
from etmpc import MPCISSConstants, estimate_mpc_iss_constants
from etmpc import dlqr, dlyap
from etmpc import LinearMPC, LinearMPCSettings, Solution, lyapunov_terminal_mpc
from etmpc import SolveError as MPCSolveError
from etmpc import simulate
from etmpc import PeriodicTrigger, RelativeErrorTrigger

SC = models.stable_constrained_example()
SC_P = dlyap(SC.A, SC.Q)
EX = models.example_2_40()

SLOW_A = np.array([[1.0, 0.1], [0.0, 1.0]])
SLOW_B = np.array([[0.005], [0.1]])


@pytest.fixture(scope="module")
def constrained():
    return LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-SC.u_max, SC.u_max))


# ---------------------------------------------------- unconstrained = LQR (terminal P)

SYSTEMS = {
    "example_2_40": (EX.A, EX.B, EX.Q, EX.R),  # singular R
    "stable_constrained": (SC.A, SC.B, SC.Q, SC.R),
    "slow": (SLOW_A, SLOW_B, np.eye(2), np.eye(1)),
}


@pytest.mark.parametrize("N", [1, 3, 10])
@pytest.mark.parametrize("system", list(SYSTEMS))
def test_unconstrained_mpc_with_dare_terminal_is_lqr(system, N):
    A, B, Q, R = SYSTEMS[system]
    sol = dlqr(A, B, Q, R)
    mpc = LinearMPC(A, B, Q, R, N=N, P=sol.P)
    rng = np.random.default_rng(N)
    for x in rng.normal(size=(4, A.shape[0])):
        s = mpc.solve(x)
        scale = np.linalg.norm(sol.K @ x)
        np.testing.assert_allclose(s.inputs[0], sol.K @ x, rtol=1e-5, atol=1e-6 * scale)
        np.testing.assert_allclose(mpc.feedback(x), sol.K @ x, rtol=1e-5, atol=1e-6 * scale)
        # V_N = x'Px, and the whole predicted sequence is the LQR one
        assert s.cost == pytest.approx(x @ sol.P @ x, rel=1e-6)
        for i in range(N):
            np.testing.assert_allclose(s.inputs[i], sol.K @ s.states[i], rtol=1e-4,
                                       atol=1e-5 * scale)
        # gradient of x'Px
        np.testing.assert_allclose(s.gradient, 2 * sol.P @ x, rtol=1e-5, atol=1e-7 * np.linalg.norm(2 * sol.P @ x))


def test_zero_terminal_cost_N1_gives_zero_input():
    # with P = 0 and N = 1 only R penalises u_0: u* = 0 (terminal cost sits on x_N, not x_0)
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=1)
    np.testing.assert_allclose(mpc.feedback([1.0, 2.0]), 0.0, atol=1e-8)


def test_N1_terminal_cost_on_x1_by_hand():
    # scalar: min q x^2 + r u^2 + p (a x + b u)^2  ->  u = -p a b x / (r + p b^2)
    a, b, q, r, p, x = 0.9, 2.0, 1.0, 0.5, 3.0, 1.7
    mpc = LinearMPC([[a]], [[b]], [[q]], [[r]], N=1, P=[[p]])
    s = mpc.solve([x])
    u = -p * a * b * x / (r + p * b * b)
    assert s.inputs[0, 0] == pytest.approx(u, rel=1e-6)
    assert s.cost == pytest.approx(q * x**2 + r * u**2 + p * (a * x + b * u) ** 2, rel=1e-6)


# -------------------------------------------------------------------- the solution


def test_solution_structure(constrained):
    x = SC.x0
    s = constrained.solve(x)
    assert isinstance(s, Solution)
    assert s.inputs.shape == (SC.N, 1)
    assert s.states.shape == (SC.N + 1, 2)
    assert s.gradient.shape == (2,)
    assert s.status == "optimal"
    np.testing.assert_allclose(s.states[0], x, atol=1e-8)
    for i in range(SC.N):
        np.testing.assert_allclose(s.states[i + 1], SC.A @ s.states[i] + SC.B @ s.inputs[i], atol=1e-7)
    J = sum(s.states[i] @ SC.Q @ s.states[i] + s.inputs[i] @ SC.R @ s.inputs[i] for i in range(SC.N))
    J += s.states[SC.N] @ SC_P @ s.states[SC.N]
    assert s.cost == pytest.approx(J, rel=1e-6)


@pytest.mark.parametrize("x", [[5.0, -5.0], [0.3, 0.2], [2.0, 1.0], [-4.0, 0.5], [0.0, 3.0]])
def test_gradient_matches_finite_differences(constrained, x):
    x = np.array(x)
    g = constrained.solve(x).gradient
    h = 1e-5 * max(1.0, np.linalg.norm(x))
    fd = np.array([(constrained.solve(x + h * e).cost - constrained.solve(x - h * e).cost) / (2 * h)
                   for e in np.eye(2)])
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-5 * np.linalg.norm(fd))


def test_constrained_value_function_decreases(constrained):
    # with P = dlyap(A, Q) the shifted sequence + 0 is feasible: V(x) - V(x+) >= x'Qx
    for x in np.random.default_rng(3).uniform(-5, 5, size=(10, 2)):
        s = constrained.solve(x)
        xp = SC.A @ x + SC.B @ s.inputs[0]
        assert s.cost - constrained.solve(xp).cost >= x @ SC.Q @ x - 1e-6 * s.cost


def test_input_box_respected(constrained):
    s = constrained.solve(SC.x0)
    assert np.all(np.abs(s.inputs) <= SC.u_max + 1e-7)
    assert np.max(np.abs(s.inputs)) == pytest.approx(SC.u_max, abs=1e-6)  # saturated from x0


def test_state_and_vector_bounds_respected():
    lo, hi = np.array([-6.0, -2.0]), np.array([6.0, 2.0])
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=8, P=SC_P, u_bounds=([-0.5], [0.8]), x_bounds=(lo, hi))
    x = np.array([3.0, -1.5])
    s = mpc.solve(x)
    assert np.all(s.inputs >= -0.5 - 1e-7) and np.all(s.inputs <= 0.8 + 1e-7)
    assert np.all(s.states[1:] >= lo - 1e-7) and np.all(s.states[1:] <= hi + 1e-7)
    # the bounds are active somewhere (the test is not vacuous)
    free = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=8, P=SC_P).solve(x)
    assert np.any(free.inputs < -0.5) or np.any(free.inputs > 0.8) or \
        np.any(free.states[1:] < lo) or np.any(free.states[1:] > hi)


def test_terminal_set_respected():
    H = np.vstack([np.eye(2), -np.eye(2)])
    h = 0.5 * np.ones(4)
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=10, u_bounds=(-1, 1), terminal_set=(H, h))
    s = mpc.solve([2.0, -2.0])
    assert np.all(H @ s.states[-1] <= h + 1e-7)


# --------------------------------------------------------------------- infeasibility


def test_infeasible_state_bounds_raise():
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=3, u_bounds=(-1, 1), x_bounds=(-0.1, 0.1))
    with pytest.raises(MPCSolveError, match="infeasible") as info:
        mpc.solve([5.0, -5.0])
    assert "[5.0, -5.0]" in str(info.value)


def test_infeasible_terminal_set_raises():
    H = np.vstack([np.eye(2), -np.eye(2)])
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=1, u_bounds=(-0.1, 0.1), terminal_set=(H, np.zeros(4)))
    with pytest.raises(MPCSolveError, match="infeasible") as info:
        mpc.solve([5.0, -5.0])
    assert "x = [5.0, -5.0]" in str(info.value)
    # the origin is feasible; the same object solves again after a failure
    s = mpc.solve([0.0, 0.0])
    np.testing.assert_allclose(s.inputs, 0.0, atol=1e-8)
    assert issubclass(MPCSolveError, RuntimeError)


# ------------------------------------------------------------------------ validation


@pytest.mark.parametrize("kwargs,match", [
    (dict(B=np.ones((3, 1))), "B"),
    (dict(Q=np.eye(3)), "Q"),
    (dict(R=np.eye(2)), "R"),
    (dict(P=np.eye(3)), "P"),
    (dict(Q=np.diag([1.0, -1.0])), "Q"),
    (dict(R=[[-1.0]]), "R"),
    (dict(P=np.diag([1.0, -1.0])), "P"),
    (dict(N=0), "N"),
    (dict(N=2.5), "N"),
    (dict(u_bounds=(1.0, -1.0)), "u_bounds"),
    (dict(x_bounds=([1.0, 0.0], [0.0, 1.0])), "x_bounds"),
    (dict(terminal_set=(np.eye(2), [0.0, 0.0, 0.0])), "terminal_set"),
    (dict(terminal_set=(np.eye(3), [0.0, 0.0, 0.0])), "terminal_set"),
    (dict(A=np.ones((2, 3))), None),
])
def test_bad_construction_raises(kwargs, match):
    base = dict(A=SC.A, B=SC.B, Q=SC.Q, R=SC.R, N=3)
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        LinearMPC(**base)


def test_non_square_A_message_names_A():
    with pytest.raises(ValueError, match=r"\bA\b"):
        LinearMPC(np.ones((2, 3)), SC.B, SC.Q, SC.R, N=3)


def test_bad_state_shape(constrained):
    with pytest.raises(ValueError, match="x must have shape"):
        constrained.solve([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="x must have shape"):
        constrained.feedback([1.0])


# ---------------------------------------------------------------------- controller


def test_controller_sequence(constrained):
    ctrl = constrained.controller("sequence")
    p = ctrl(SC.x0, 0)
    s = constrained.solve(SC.x0)
    assert p.hold is False
    assert p.length == SC.N
    np.testing.assert_allclose(p.inputs, s.inputs, atol=1e-9)
    np.testing.assert_allclose(p.reference, s.states, atol=1e-9)
    assert p.cost == pytest.approx(s.cost)
    assert constrained.controller()(SC.x0, 0).hold is False  # default mode is "sequence"


def test_controller_hold_first(constrained):
    p = constrained.controller("hold-first")(SC.x0, 0)
    s = constrained.solve(SC.x0)
    assert p.hold is True
    assert p.length is None
    assert p.inputs.shape == (1, 1)
    np.testing.assert_allclose(p.inputs[0], s.inputs[0], atol=1e-9)
    np.testing.assert_array_equal(p.reference, SC.x0[None, :])
    assert p.cost == pytest.approx(s.cost)


@pytest.mark.parametrize("mode", ["hold", "Sequence", "", None])
def test_controller_invalid_mode(constrained, mode):
    with pytest.raises(ValueError, match="mode"):
        constrained.controller(mode)


def test_classic_mpc_loop(constrained):
    # period 1 + hold-first = Algorithm 1: u(k) = kappa_N(x(k))
    res = simulate(SC.step, constrained.controller("hold-first"), PeriodicTrigger(1), SC.x0, 8)
    assert res.n_evaluations == 8
    for k in range(8):
        np.testing.assert_allclose(res.u[k], constrained.feedback(res.x[k]), atol=1e-7)
    assert np.all(np.isfinite(res.costs))
    assert np.all(np.diff(res.costs) < 0)


def test_sequence_mode_nominal_runs_whole_plan(constrained):
    # nominally the state follows the prediction: e = 0, only the plan running out re-evaluates
    res = simulate(SC.step, constrained.controller("sequence"), RelativeErrorTrigger(0.1), SC.x0, 25)
    np.testing.assert_array_equal(res.trigger_instants, [0, 10, 20])
    assert np.max(np.linalg.norm(res.errors, axis=1)) < 1e-6


def test_sequence_mode_with_disturbance_triggers_events(constrained):
    res = simulate(SC.step, constrained.controller("sequence"), RelativeErrorTrigger(0.05), SC.x0, 25,
                   disturbance=lambda rng, k, x: 0.2 * rng.normal(size=2), seed=0)
    ti = res.trigger_instants
    assert set(np.diff(ti)) != {10}  # some event fired before the plan ran out
    k = np.arange(res.steps)
    quiet = ~res.triggered & (k > 0)
    assert np.all(res.error_norms[quiet] <= 0.05 * np.linalg.norm(res.x[:-1][quiet], axis=1))


# -------------------------------------------------------------------------- quiet


def test_solver_is_quiet(capfd):
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=5, P=SC_P, u_bounds=(-1, 1))
    mpc.solve(SC.x0)
    mpc.feedback([1.0, 1.0])
    mpc.controller("sequence")(SC.x0, 0)
    out, err = capfd.readouterr()
    assert out == ""
    assert err == ""


def test_solver_verbose_opt_in(capfd):
    # the capture works: verbose=True does print
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=3, solver_options={"verbose": True})
    mpc.solve(SC.x0)
    out, err = capfd.readouterr()
    assert out + err != ""


@pytest.mark.parametrize("solver", ["OSQP"])
def test_other_solver(solver):
    sol = dlqr(SC.A, SC.B, SC.Q, SC.R)
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=3, P=sol.P, solver=solver,
                    solver_options={"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100000})
    np.testing.assert_allclose(mpc.feedback(SC.x0), sol.K @ SC.x0, rtol=1e-4)


# ---------------------------------------------------------------------- estimates


def _estimate(seed=0, n=20):
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-1, 1))
    return estimate_mpc_iss_constants(mpc, radius=5.0, n_samples=n, seed=seed)


@pytest.fixture(scope="module")
def estimate():
    return _estimate()


def test_estimates_positive_finite(estimate):
    c = estimate
    assert isinstance(c, MPCISSConstants)
    for v in (c.C_q, c.L_tilde, c.C_A, c.C_B):
        assert np.isfinite(v) and v > 0
    assert c.n_samples == 20 and c.radius == 5.0
    # V(x) - V(x+) >= x'Qx = ||x||^2 with Q = I and P = dlyap(A, Q) (a theorem, not an estimate)
    assert c.C_q >= 1 - 1e-5
    # the closed loop contracts in V, so ||A x + B kappa(x)|| / ||x|| stays moderate
    assert c.C_A < 10


def test_estimates_deterministic(estimate):
    again = _estimate()
    assert again == estimate
    other = _estimate(seed=1)
    assert other != estimate


def test_estimates_validation():
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=3)
    with pytest.raises(ValueError, match="radius"):
        estimate_mpc_iss_constants(mpc, radius=0.0, n_samples=5)
    with pytest.raises(ValueError, match="n_samples"):
        estimate_mpc_iss_constants(mpc, radius=1.0, n_samples=0)


def test_lyapunov_terminal_mpc_factory():
    from etmpc import linalg, models
    from etmpc import lyapunov_terminal_mpc

    ex = models.stable_constrained_example()
    mpc = lyapunov_terminal_mpc(ex.A, ex.B, ex.Q, ex.R, ex.N, ex.u_max)
    np.testing.assert_allclose(mpc.P, linalg.dlyap(ex.A, ex.Q))
    assert np.all(np.abs(mpc.solve(ex.x0).inputs) <= ex.u_max + 1e-7)
    with pytest.raises(ValueError, match="Schur"):
        lyapunov_terminal_mpc(np.array([[1.1]]), np.eye(1), np.eye(1), np.eye(1), 3, 1.0)


# ---------------------------------------------------------------------- settings, inaccurate solutions


def test_inaccurate_solution_is_refused_by_default():
    # SCS stopped after 50 iterations reports optimal_inaccurate with |u| = 1.75 > u_max = 1
    opts = {"max_iters": 50}
    refuse = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-1, 1), solver="SCS", solver_options=opts)
    with pytest.raises(MPCSolveError) as info:
        refuse.solve(SC.x0, k=5)
    err = info.value
    assert err.status == "optimal_inaccurate" and err.k == 5
    assert "status 'optimal_inaccurate'" in str(err) and "accept_inaccurate" in str(err)
    # accepting the status does not accept the bound violation (settings.bound_tol still holds) ...
    status_only = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-1, 1),
                            settings=LinearMPCSettings(solver="SCS", solver_options=opts, accept_inaccurate=True))
    with pytest.raises(MPCSolveError, match="u_upper.*bound_tol") as info:
        status_only.solve(SC.x0)
    assert info.value.status == "constraint violation" and "'optimal_inaccurate'" in str(info.value)
    # ... both are accepted only on request
    accept = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-1, 1),
                       settings=LinearMPCSettings(solver="SCS", solver_options=opts, accept_inaccurate=True,
                                                  bound_tol=1.0))
    sol = accept.solve(SC.x0)
    assert sol.status == "optimal_inaccurate" and np.abs(sol.inputs).max() > 1.0 + 1e-3


def test_other_non_optimal_status_raises_naming_it():
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, N=SC.N, P=SC_P, u_bounds=(-1, 1), solver="OSQP",
                    solver_options={"max_iter": 5})
    with pytest.raises(MPCSolveError, match=r"status 'user_limit' from OSQP") as info:
        mpc.solve(SC.x0)
    assert info.value.status == "user_limit"


def test_settings_object_and_plain_arguments():
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, 3, settings=LinearMPCSettings(solver="OSQP"))
    assert mpc.solver == "OSQP" and mpc.solver_options == {} and mpc.settings.accept_inaccurate is False
    plain = LinearMPC(SC.A, SC.B, SC.Q, SC.R, 3, solver="OSQP", solver_options={"eps_abs": 1e-9})
    assert plain.settings == LinearMPCSettings(solver="OSQP", solver_options={"eps_abs": 1e-9})
    with pytest.raises(ValueError, match="either settings or solver"):
        LinearMPC(SC.A, SC.B, SC.Q, SC.R, 3, solver="OSQP", settings=LinearMPCSettings())
    with pytest.raises(TypeError, match="settings must be a LinearMPCSettings"):
        LinearMPC(SC.A, SC.B, SC.Q, SC.R, 3, settings={"solver": "OSQP"})
    with pytest.raises(ValueError, match="installed solvers"):
        LinearMPCSettings(solver="NO_SUCH_SOLVER")
    with pytest.raises(TypeError, match="solver must be a str"):
        LinearMPCSettings(solver=1)
    with pytest.raises(TypeError, match="solver_options must be a dict"):
        LinearMPCSettings(solver_options=[("verbose", True)])
    with pytest.raises(TypeError, match="accept_inaccurate must be a bool"):
        LinearMPCSettings(accept_inaccurate=1)


# ---------------------------------------------------------------------- a plain class, k, multipliers


def test_plain_class_with_the_dataclass_parameters():
    import dataclasses
    assert not dataclasses.is_dataclass(LinearMPC)
    # positional order and defaults as before: A, B, Q, R, N, P, u_bounds, x_bounds, terminal_set, solver, options
    H = np.vstack([np.eye(2), -np.eye(2)])
    mpc = LinearMPC(SC.A, SC.B, SC.Q, SC.R, 4, SC_P, (-1, 1), (-10, 10), (H, 10 * np.ones(4)), "CLARABEL", {})
    for name in ("A", "B", "Q", "R", "P"):
        assert isinstance(getattr(mpc, name), np.ndarray)
    assert (mpc.N, mpc.n, mpc.m) == (4, 2, 1)
    assert mpc.u_bounds == (-1, 1) and mpc.x_bounds == (-10, 10) and mpc.terminal_set[0] is H
    assert mpc.solver == "CLARABEL" and mpc.solver_options == {}
    np.testing.assert_array_equal(LinearMPC(SC.A, SC.B, SC.Q, SC.R, 2).P, np.zeros((2, 2)))


def test_k_is_recorded_and_multipliers_follow_the_layout(constrained):
    sol = constrained.solve(SC.x0, k=12)
    assert sol.k == 12 and sol.iterations is not None and sol.solve_time > 0
    layout = {name: (a, b) for name, a, b in constrained.constraint_layout}
    assert layout["initial"] == (0, 2) and sol.lam_g.size == constrained.constraint_layout[-1][2]
    a, b = layout["u_lower"]
    lower = sol.lam_g[a:b]  # multipliers of u >= -1: nonzero exactly where u saturates at -1
    np.testing.assert_array_equal(lower > 1e-6, sol.inputs[:, 0] < -1 + 1e-7)
    np.testing.assert_array_equal(sol.gradient, -sol.lam_g[:2])
    with pytest.raises(ValueError, match="k must be a non-negative integer"):
        constrained.solve(SC.x0, k=True)


@pytest.mark.parametrize("x", [[np.nan, 0.0], [0.0, np.inf]])
def test_non_finite_state_is_rejected(constrained, x):
    with pytest.raises(ValueError, match="x must be finite"):
        constrained.solve(x)


def test_lyapunov_terminal_mpc_checks_u_max():
    with pytest.raises(ValueError, match="u_max must be positive"):
        lyapunov_terminal_mpc(SC.A, SC.B, SC.Q, SC.R, 3, 0.0)
    with pytest.raises(TypeError, match="u_max must be a real number"):
        lyapunov_terminal_mpc(SC.A, SC.B, SC.Q, SC.R, 3, "1")
