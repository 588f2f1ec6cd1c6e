"""Tests of etmpc.control.base: one Solution type, one SolveError, one adapter (as_controller),
one rollout, the shared terminal-set parsing; and the option names shared by the three MPC classes."""

from __future__ import annotations

import dataclasses
import warnings

import casadi as ca
import numpy as np
import pytest

import etmpc
from etmpc import (LinearMPC, LinearMPCSettings, NMPCSettings, NonlinearMPC, Plan, PWAMPC, PWAMPCSettings,
                   QuadraticTerminalCost, Solution, SolveError, as_controller, bemporad_morari_pwa, models,
                   rollout, simulate, PeriodicTrigger)
from etmpc.control.base import check_state, check_step, polyhedron
from etmpc.linalg import dlyap

SC = models.stable_constrained_example()
SC_P = dlyap(SC.A, SC.Q)
BM = bemporad_morari_pwa()


def linear(N=SC.N, **kw):
    return LinearMPC(SC.A, SC.B, SC.Q, SC.R, N, P=SC_P, u_bounds=(-SC.u_max, SC.u_max), **kw)


def nonlinear(N=SC.N, **kw):
    A, B = SC.A, SC.B
    return NonlinearMPC(lambda x, u: ca.mtimes(A, x) + ca.mtimes(B, u), 2, 1, N,
                        lambda x, u: ca.bilin(SC.Q, x, x) + ca.bilin(SC.R, u, u),
                        lambda x: ca.bilin(SC_P, x, x), u_bounds=(-SC.u_max, SC.u_max), **kw)


def pwa(N=3, **kw):
    return PWAMPC(BM.system, np.eye(2), np.eye(1), N, P=np.eye(2), u_bounds=BM.u_bounds, x_bounds=BM.x_bounds,
                  **kw)


MAKERS = {"linear": linear, "nonlinear": nonlinear, "pwa": pwa}
X0 = {"linear": SC.x0, "nonlinear": SC.x0, "pwa": np.array([-5.0, 5.0])}


# ------------------------------------------------------------------ one Solution type


@pytest.mark.parametrize("kind", list(MAKERS))
def test_every_mpc_returns_the_one_solution_type(kind):
    mpc = MAKERS[kind]()
    sol = mpc.solve(X0[kind], k=3)
    assert type(sol) is Solution
    assert sol.inputs.shape == (mpc.N, mpc.m) and sol.states.shape == (mpc.N + 1, mpc.n)
    assert sol.success is True and sol.k == 3 and isinstance(sol.status, str)
    assert sol.solve_time >= 0 and np.isfinite(sol.cost)
    assert sol.iterations is None or isinstance(sol.iterations, int)
    assert (sol.gradient is not None) == (kind != "pwa")
    assert (sol.modes is not None) == (kind == "pwa")
    assert (sol.lam_x is not None) == (kind == "nonlinear")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.cost = 0.0


def test_old_solution_names_are_gone():
    for name in ("MPCSolution", "NMPCSolution", "PWAMPCSolution"):
        assert not hasattr(etmpc, name)


# ------------------------------------------------------------------ one error


@pytest.mark.parametrize("kind", list(MAKERS))
def test_every_failure_is_a_solve_error_with_x_k_and_status(kind):
    H = np.vstack([np.eye(2), -np.eye(2)])
    mpc = MAKERS[kind](N=1, terminal_set=(H, np.zeros(4)))  # only the origin is a terminal state
    x = np.array([5.0, -5.0])
    with pytest.raises(SolveError) as info:
        mpc.solve(x, k=7)
    err = info.value
    assert np.array_equal(err.x, x) and err.k == 7 and err.status not in ("optimal", "Solve_Succeeded")
    msg = str(err)
    assert "x = [5.0, -5.0], k = 7" in msg and f"status '{err.status}'" in msg


@pytest.mark.parametrize("kind", list(MAKERS))
@pytest.mark.parametrize("bad,exc,match", [
    ([1.0, 2.0, 3.0], ValueError, r"x must have shape \(2,\)"),
    ([np.nan, 1.0], ValueError, "x must be finite"),
    ([np.inf, 1.0], ValueError, "x must be finite"),
    (["a", "b"], TypeError, "x must be an array of real numbers"),
])
def test_bad_state_is_an_argument_error(kind, bad, exc, match):
    with pytest.raises(exc, match=match):
        MAKERS[kind]().solve(bad)


@pytest.mark.parametrize("kind", list(MAKERS))
@pytest.mark.parametrize("k,exc", [(1.5, ValueError), (-1, ValueError), (True, ValueError), ("3", TypeError)])
def test_bad_step_is_an_argument_error(kind, k, exc):
    with pytest.raises(exc, match="k must be a non-negative integer"):
        MAKERS[kind]().solve(X0[kind], k=k)


@pytest.mark.parametrize("build", [
    lambda N: LinearMPC(SC.A, SC.B, SC.Q, SC.R, N),
    lambda N: NonlinearMPC(lambda x, u: x + u, 1, 1, N, lambda x, u: x**2),
    lambda N: PWAMPC(BM.system, np.eye(2), np.eye(1), N, u_bounds=BM.u_bounds, x_bounds=BM.x_bounds),
], ids=list(MAKERS))
@pytest.mark.parametrize("N,exc", [(True, ValueError), (0, ValueError), (2.0, ValueError), ("3", TypeError)])
def test_horizon_is_a_positive_int(build, N, exc):
    with pytest.raises(exc, match="N must be a positive integer"):
        build(N)


def test_dimensions_reject_bool():
    with pytest.raises(ValueError, match="n must be a positive integer"):
        NonlinearMPC(lambda x, u: x + u, True, 1, 2, lambda x, u: x**2)
    with pytest.raises(ValueError, match="max_iter must be a positive integer"):
        NMPCSettings(max_iter=True)


def test_check_helpers():
    np.testing.assert_array_equal(check_state([[1, 2]], 2), [1.0, 2.0])
    assert check_step(None) is None and check_step(np.int64(4)) == 4
    with pytest.raises(TypeError):
        check_step("1")


# ------------------------------------------------------------------ one adapter, Plan.status


def test_plan_carries_status_and_validates_it():
    p = Plan(inputs=[[1.0]], reference=[[0.0]], status="optimal")
    assert p.status == "optimal"
    assert Plan(inputs=[[1.0]], reference=[[0.0]]).status is None
    with pytest.raises(TypeError, match="status"):
        Plan(inputs=[[1.0]], reference=[[0.0]], status=3)


@pytest.mark.parametrize("kind", list(MAKERS))
def test_as_controller_modes(kind):
    mpc = MAKERS[kind]()
    x = X0[kind]
    sol = mpc.solve(x)
    seq = as_controller(mpc, reference="solver")(x, 0)
    np.testing.assert_allclose(seq.inputs, sol.inputs, atol=1e-7)
    np.testing.assert_allclose(seq.reference, sol.states, atol=1e-7)
    assert seq.hold is False and seq.status == sol.status and seq.cost == pytest.approx(sol.cost, rel=1e-7)
    roll = as_controller(mpc)(x, 1)
    np.testing.assert_array_equal(roll.reference, rollout(mpc.step, x, roll.inputs))
    first = as_controller(mpc, hold_first=True)(x, 2)
    assert first.hold is True and first.inputs.shape == (1, mpc.m)
    np.testing.assert_array_equal(first.reference, x[None, :])


def test_as_controller_passes_solve_kwargs_and_k():
    mpc = nonlinear(terminal_set=QuadraticTerminalCost(SC_P), terminal_level=1e6)
    plan = as_controller(mpc, terminal_level=5.0)(SC.x0, 4)
    xN = plan.reference[-1]
    assert xN @ SC_P @ xN <= 5.0 + 1e-5
    assert mpc.last_solution.k == 4


def test_as_controller_bad_arguments():
    mpc = linear()
    with pytest.raises(ValueError, match="reference"):
        as_controller(mpc, reference="predicted")
    with pytest.raises(TypeError, match="hold_first"):
        as_controller(mpc, hold_first="yes")
    with pytest.raises(TypeError, match="mpc.solve"):
        as_controller(object())

    class NoStep:
        def solve(self, x, *, k=None):  # pragma: no cover - never called
            raise AssertionError

    with pytest.raises(TypeError, match="mpc.step"):
        as_controller(NoStep())
    as_controller(NoStep(), reference="solver")  # no step needed


def test_controller_methods_are_the_adapter():
    """The notebook calls keep their behaviour: LinearMPC uses the solver's states, the others a rollout."""
    lin = linear()
    a, b = lin.controller("sequence")(SC.x0, 0), as_controller(lin, reference="solver")(SC.x0, 0)
    np.testing.assert_array_equal(a.reference, b.reference)
    h = lin.controller("hold-first")(SC.x0, 0)
    assert h.hold and h.status == "optimal"
    nl = nonlinear()
    p = nl.controller()(SC.x0, 0)
    np.testing.assert_array_equal(p.reference, nl.predict(SC.x0, p.inputs))
    pw = pwa()
    q = pw.controller()(X0["pwa"], 0)
    np.testing.assert_array_equal(q.reference, BM.system.rollout(X0["pwa"], q.inputs))


def test_simulate_records_plans_with_status():
    res = simulate(SC.step, linear().controller("hold-first"), PeriodicTrigger(1), SC.x0, 3)
    assert [p.status for p in res.plans] == ["optimal"] * 3


# ------------------------------------------------------------------ rollout, polyhedron


def test_rollout_is_the_model_applied_step_by_step():
    f = lambda x, u: np.array([x[0] + u[0], 2 * x[1]])  # noqa: E731
    X = rollout(f, [1.0, 1.0], [[1.0], [2.0]])
    np.testing.assert_array_equal(X, [[1.0, 1.0], [2.0, 2.0], [4.0, 4.0]])
    assert rollout(f, [1.0, 1.0], np.zeros((0, 1))).shape == (1, 2)
    blow = lambda x, u: x * np.inf  # noqa: E731
    np.testing.assert_array_equal(rollout(blow, [1.0], [[0.0]], hold_nonfinite=True), [[1.0], [1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not np.all(np.isfinite(rollout(blow, [1.0], [[0.0]])))


@pytest.mark.parametrize("value,exc,match", [
    ((np.eye(2), [1.0, 1.0, 1.0]), ValueError, "H has 2 rows but h has 3"),
    ((np.eye(3), [1.0, 1.0, 1.0]), ValueError, "terminal_set H must have shape"),
    ((np.eye(2), [1.0, np.nan]), ValueError, "terminal_set h must be finite"),
    (np.eye(2), TypeError, r"pair \(H, h\)"),
    ("box", TypeError, r"pair \(H, h\)"),
])
def test_polyhedron_errors(value, exc, match):
    with pytest.raises(exc, match=match):
        polyhedron("terminal_set", value, 2)


# ------------------------------------------------------------------ the same names for the same options


@pytest.mark.parametrize("kind,H,h", [
    ("linear", [[1.0, 0.0]], [-3.0]),       # x_N,1 <= -3
    ("nonlinear", [[1.0, 0.0]], [-3.0]),
    ("pwa", [[0.0, 1.0]], [0.0]),           # x_N,2 <= 0
])
def test_polyhedral_terminal_set_in_all_three(kind, H, h):
    H, h = np.array(H), np.array(h)
    free = MAKERS[kind](N=4).solve(X0[kind])
    assert np.any(H @ free.states[-1] > h + 1e-3)  # the set matters
    sol = MAKERS[kind](N=4, terminal_set=(H, h)).solve(X0[kind])
    assert np.all(H @ sol.states[-1] <= h + 1e-6)
    assert sol.cost >= free.cost - 1e-9  # (norm costs may have several optima)


def test_level_set_terminal_set_in_linear_and_nonlinear_agree():
    Vf = QuadraticTerminalCost(SC_P)
    level, x = 0.01, np.array([2.0, -2.0])
    lin = linear(4, terminal_set=Vf, terminal_level=level)
    nl = nonlinear(4, terminal_set=Vf, terminal_level=level,
                   settings=NMPCSettings(solver_options={"ipopt.tol": 1e-10}))
    free = linear(4).solve(x)
    assert free.states[-1] @ SC_P @ free.states[-1] > level  # the set matters
    a, b = lin.solve(x), nl.solve(x)
    assert a.states[-1] @ SC_P @ a.states[-1] == pytest.approx(level, rel=1e-6)
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-5)
    assert a.cost == pytest.approx(b.cost, rel=1e-6)
    # the level is a parameter in both
    a2, b2 = lin.solve(x, terminal_level=level / 2), nl.solve(x, terminal_level=level / 2)
    assert a2.cost == pytest.approx(b2.cost, rel=1e-6) and a2.cost > a.cost


def test_terminal_set_errors():
    Vf = QuadraticTerminalCost(SC_P)
    H = np.eye(2)
    with pytest.raises(ValueError, match="terminal_level is required"):
        linear(terminal_set=Vf)
    with pytest.raises(ValueError, match="terminal_level given without"):
        linear(terminal_set=(H, np.ones(2)), terminal_level=1.0)
    with pytest.raises(TypeError, match="needs NonlinearMPC"):
        linear(terminal_set=lambda x: x @ x, terminal_level=1.0)
    with pytest.raises(ValueError, match="terminal_level"):
        linear().solve(SC.x0, terminal_level=1.0)
    with pytest.raises(ValueError, match="terminal_level is for a level-set"):
        nonlinear(terminal_set=(H, np.ones(2)), terminal_level=1.0)
    with pytest.raises(TypeError, match=r"pair \(H, h\)"):
        pwa(terminal_set=Vf)
    with pytest.raises(TypeError, match="terminal_level must be a real number"):
        nonlinear(terminal_set=Vf, terminal_level="1")


def test_settings_dataclasses_share_their_fields():
    names = lambda cls: [f.name for f in dataclasses.fields(cls)]  # noqa: E731
    assert names(LinearMPCSettings) == names(PWAMPCSettings) == ["solver", "solver_options", "accept_inaccurate",
                                                                      "bound_tol"]
    assert {"solver", "solver_options", "accept_inaccurate"} <= set(names(NMPCSettings))
    assert LinearMPCSettings().solver == "CLARABEL" and PWAMPCSettings().solver == "HIGHS"
    assert LinearMPCSettings().accept_inaccurate is False and NMPCSettings().accept_inaccurate is True
    assert linear().settings == LinearMPCSettings() and pwa().settings == PWAMPCSettings()


def test_as_controller_takes_the_rollout_from_predict_when_the_mpc_has_one():
    from etmpc import Solution
    from etmpc.control.base import as_controller
    class Model:
        def solve(self, x, *, k=None):
            return Solution(inputs=np.ones((2, 1)), states=np.zeros((3, 1)), cost=0.0, status="ok")

        def step(self, x, u):
            return x + u

    class WithPredict(Model):
        def predict(self, x, inputs):
            return np.full((3, 1), 7.0)

    x = np.zeros(1)
    np.testing.assert_array_equal(as_controller(Model())(x, 0).reference.ravel(), [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(as_controller(WithPredict())(x, 0).reference, np.full((3, 1), 7.0))
    assert as_controller(WithPredict(), reference="solver")(x, 0).reference.sum() == 0.0
