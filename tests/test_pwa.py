"""Tests of etmpc.pwa: the PWA model, the MILP MPC of Section 3.5, the constants of (3.43)."""

from __future__ import annotations

import itertools
import subprocess
import sys

import cvxpy as cp
import numpy as np
import pytest

from etmpc import SolveError as MPCSolveError
from etmpc import (
    pwa_trigger,
    PWAMPC,
    PWAMPCSettings,
    Solution,
    PWASystem,
    PWATriggerConstants,
    bemporad_morari_pwa,
    pwa_trigger_constants,
    tightening_radii,
)
from etmpc import simulate
from etmpc import CostDecreaseTrigger, PeriodicTrigger

EX = bemporad_morari_pwa()
S = EX.system
Q = np.eye(2)
R = 0.1 * np.eye(1)
P = 2.0 * np.eye(2)
TOL = 1e-6
STATES = [np.array(v) for v in ([-5.0, 5.0], [3.0, -2.0], [0.5, 8.0], [-9.0, -9.0], [0.0, 4.0], [-0.3, 0.2])]


def rot(a):
    return 0.8 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def make(N, norm=1, **kw):
    return PWAMPC(S, Q, R, N, P=P, norm=norm, u_bounds=EX.u_bounds, x_bounds=EX.x_bounds, **kw)


@pytest.fixture(scope="module")
def mpcs():
    return {(N, p): make(N, p) for N in (1, 2, 3, 5) for p in (1, np.inf)}


# ------------------------------------------------------------------ the model


def test_mode_both_sides_and_boundary_tie():
    assert S.mode([1.0, 0.0]) == 0
    assert S.mode([2.0, -7.0]) == 0
    assert S.mode([-1.0, 0.0]) == 1
    assert S.mode([-1e-3, 5.0]) == 1
    # x1 = 0 lies in both closed regions: the lowest index wins (a = +pi/3 at x1 >= 0)
    assert S.contains(0, [0.0, 3.0]) and S.contains(1, [0.0, 3.0])
    assert S.mode([0.0, 3.0]) == 0
    assert S.mode([0.0, 0.0]) == 0
    assert S.mode([-0.5 * S.tol, 1.0]) == 0  # within tol of region 0's closure


def test_step_equals_formula():
    rng = np.random.default_rng(0)
    b = np.array([0.0, 1.0])
    for _ in range(50):
        x = rng.uniform(-10, 10, 2)
        u = rng.uniform(-1, 1, 1)
        a = np.pi / 3 if x[0] >= 0 else -np.pi / 3
        np.testing.assert_allclose(S.step(x, u), rot(a) @ x + b * u[0], atol=1e-14)
    np.testing.assert_allclose(S.step([0.0, 2.0], [0.5]), rot(np.pi / 3) @ [0.0, 2.0] + [0.0, 0.5], atol=1e-14)
    X = S.rollout([1.0, 1.0], [[0.1], [0.2]])
    np.testing.assert_allclose(X[2], S.step(S.step([1.0, 1.0], [0.1]), [0.2]))


def test_benchmark_properties():
    for Aj in S.A:
        np.testing.assert_allclose(np.linalg.svd(Aj, compute_uv=False), [0.8, 0.8])  # 0.8 x rotation
    np.testing.assert_allclose(S.step([0.0, 0.0], [0.0]), [0.0, 0.0])  # origin is an equilibrium
    assert EX.u_bounds == (-1.0, 1.0) and EX.x_bounds == (-10.0, 10.0)
    assert [m.tolist() for m in S.shared_facets()] == [[False], [True]]


def test_affine_term_and_validation():
    sys_c = PWASystem(A=S.A, B=S.B, H=S.H, h=S.h, c=[[1.0, 0.0], [0.0, -1.0]])
    np.testing.assert_allclose(sys_c.step([-1.0, 0.0], [0.0]), S.step([-1.0, 0.0], [0.0]) + [0.0, -1.0])
    with pytest.raises(ValueError, match=r"A must have shape \(s, n, n\)"):
        PWASystem(A=np.zeros((2, 2, 3)), B=S.B, H=S.H, h=S.h)
    with pytest.raises(ValueError, match="B must have shape"):
        PWASystem(A=S.A, B=np.zeros((2, 3, 1)), H=S.H, h=S.h)
    with pytest.raises(ValueError, match="c must have shape"):
        PWASystem(A=S.A, B=S.B, H=S.H, h=S.h, c=np.zeros(2))
    with pytest.raises(ValueError, match="one region per mode"):
        PWASystem(A=S.A, B=S.B, H=S.H[:1], h=S.h[:1])
    with pytest.raises(ValueError, match="rows but h"):
        PWASystem(A=S.A, B=S.B, H=S.H, h=[np.zeros(2), np.zeros(1)])
    with pytest.raises(ValueError, match=r"H\[1\] must have shape"):
        PWASystem(A=S.A, B=S.B, H=[S.H[0], np.ones((1, 3))], h=S.h)
    gap = PWASystem(A=S.A, B=S.B, H=[[[-1.0, 0.0]], [[1.0, 0.0]]], h=[[-1.0], [-1.0]])  # |x1| >= 1
    with pytest.raises(ValueError, match=r"x = \[0\.0, 0\.0\] lies in no region"):
        gap.mode([0.0, 0.0])
    with pytest.raises(ValueError, match="u must have shape"):
        S.step([1.0, 1.0], [1.0, 2.0])


def test_pwampc_validation():
    with pytest.raises(ValueError, match="needs u_bounds and x_bounds"):
        PWAMPC(S, Q, R, 2, u_bounds=EX.u_bounds)
    with pytest.raises(ValueError, match="norm must be 1 or inf"):
        PWAMPC(S, Q, R, 2, norm=2, u_bounds=EX.u_bounds, x_bounds=EX.x_bounds)
    with pytest.raises(ValueError, match="N must be a positive integer"):
        make(0)
    with pytest.raises(ValueError, match="N-1 = 2 radii"):
        make(3, tightening=[0.1])


# ------------------------------------------------------------------ the MILP vs brute force


def modes_of(system, X):
    """Vectorised PWASystem.mode (lowest index wins) for states X of shape (G, n)."""
    out = np.full(X.shape[0], -1)
    for j in reversed(range(system.s)):
        inside = np.all(X @ system.H[j].T <= system.h[j] + system.tol, axis=1)
        out[inside] = j
    assert np.all(out >= 0)
    return out


def brute_force(x0, N, grid, p, terminal=None):
    """Minimum of J_N over all input sequences on the grid^N (feasible ones only)."""
    U = np.array(list(itertools.product(grid, repeat=N)))  # (G, N), m = 1
    X = np.repeat(x0[None, :], U.shape[0], axis=0)
    J = np.full(U.shape[0], np.linalg.norm(Q @ x0, p))
    feasible = np.ones(U.shape[0], dtype=bool)
    for i in range(N):
        if i > 0:
            J += np.linalg.norm(X @ Q.T, p, axis=1)
        J += np.linalg.norm(U[:, i:i + 1] @ R.T, p, axis=1)
        md = modes_of(S, X)
        X = np.einsum("gkl,gl->gk", S.A[md], X) + np.einsum("gkl,gl->gk", S.B[md], U[:, i:i + 1])
        feasible &= np.all(np.abs(X) <= 10.0, axis=1)
    J += np.linalg.norm(X @ P.T, p, axis=1)
    J[~feasible] = np.inf
    return float(J.min())


@pytest.mark.parametrize("p", [1, np.inf])
@pytest.mark.parametrize("N,points", [(1, 201), (2, 41), (3, 21)])
def test_milp_matches_brute_force(mpcs, N, points, p):
    mpc = mpcs[(N, p)]
    grid = np.linspace(-1.0, 1.0, points)
    for x0 in STATES:
        sol = mpc.solve(x0)
        assert isinstance(sol, Solution) and sol.status == cp.OPTIMAL
        assert sol.inputs.shape == (N, 1) and sol.states.shape == (N + 1, 2) and sol.modes.shape == (N,)
        bf = brute_force(x0, N, grid, p)
        assert sol.cost <= bf + TOL, (x0, sol.cost, bf)
        # the reported cost is that of a genuine PWA trajectory
        assert mpc.cost_of(x0, sol.inputs) == pytest.approx(sol.cost, abs=TOL)
        np.testing.assert_allclose(S.rollout(x0, sol.inputs), sol.states, atol=1e-6)
        if N == 1:  # convex in u (the mode of x_0 is fixed): the grid optimum is near-optimal
            lip = np.linalg.norm(R, p) + np.linalg.norm(P @ S.B[S.mode(x0)], p)
            assert bf - sol.cost <= lip * (grid[1] - grid[0]) / 2 + TOL


def lp_fixed_modes(x0, N, p, seq, eps=1e-5):
    """The OCP with the modes of x_1..x_{N-1} fixed to seq (an LP), as a big-M-free reference."""
    X = cp.Variable((2, N + 1), bounds=[-10.0, 10.0])  # x0 is inside the box for all STATES
    U = cp.Variable((1, N), bounds=[-1.0, 1.0])
    modes = [S.mode(x0), *seq]
    cons = [X[:, 0] == x0]
    cost = 0
    for i in range(N):
        j = modes[i]
        cons.append(X[:, i + 1] == S.A[j] @ X[:, i] + S.B[j] @ U[:, i])
        if i > 0:
            shared = S.shared_facets()[j]
            cons.append(S.H[j] @ X[:, i] <= S.h[j] - eps * shared)
        nm = cp.norm1 if p == 1 else cp.norm_inf
        cost += nm(Q @ X[:, i]) + nm(R @ U[:, i])
    cost += (cp.norm1 if p == 1 else cp.norm_inf)(P @ X[:, N])
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver="HIGHS")
    return prob.value if prob.status == cp.OPTIMAL else np.inf


@pytest.mark.parametrize("p", [1, np.inf])
def test_big_m_is_exact_against_mode_enumeration(mpcs, p):
    """Big-M neither cuts off nor adds solutions: MILP = min over the 2^(N-1) mode LPs."""
    N = 3
    for x0 in STATES:
        best = min(lp_fixed_modes(x0, N, p, seq) for seq in itertools.product(range(S.s), repeat=N - 1))
        assert mpcs[(N, p)].solve(x0).cost == pytest.approx(best, abs=1e-6)


def test_prediction_matches_rollout_near_the_origin():
    """Regression: with HiGHS's default mip_feasibility_tolerance (1e-6) this solution's
    states near the origin drifted ~1e-6 from the rollout and its cost by 3e-6."""
    mpc = make(10, np.inf)
    x0 = np.array([3.1619913263, -1.6424386217])
    sol = mpc.solve(x0)
    assert mpc.cost_of(x0, sol.inputs) == pytest.approx(sol.cost, abs=1e-8)
    np.testing.assert_allclose(S.rollout(x0, sol.inputs), sol.states, atol=1e-8)
    assert [S.mode(x) for x in sol.states[:-1]] == sol.modes.tolist()


@pytest.mark.parametrize("p", [1, np.inf])
def test_modes_and_bounds(mpcs, p):
    mpc = mpcs[(5, p)]
    for x0 in STATES:
        sol = mpc.solve(x0)
        for i in range(5):
            assert S.contains(sol.modes[i], sol.states[i])
            assert S.mode(sol.states[i]) == sol.modes[i]
        assert np.all(np.abs(sol.inputs) <= 1.0 + 1e-7)
        assert np.all(np.abs(sol.states[1:]) <= 10.0 + 1e-7)
        assert sol.solve_time > 0


def test_is_dpp_and_resolves(mpcs):
    mpc = mpcs[(3, 1)]
    assert mpc.problem.is_dpp()
    a = mpc.solve(STATES[0]).cost
    mpc.solve(STATES[1])
    assert mpc.solve(STATES[0]).cost == pytest.approx(a, abs=1e-9)


def test_tightening_keeps_predictions_away_from_boundaries():
    N = 4
    r = tightening_radii(gamma=0.2, eta=0.8, N=N)
    np.testing.assert_allclose(r, [0.2, 0.2 * 1.8, 0.2 * (1 + 0.8 + 0.64)])
    mpc = make(N, tightening=r)
    # B = [0, 1]': the first component of x_1 does not depend on u_0. From [-9, -9] it
    # is -9.84, outside the tightened box |x| <= 10 - r_1; from [-0.3, 0.2] it is 0.019,
    # inside the excluded strip |x_1| < r_1 around the switching line (which passes
    # through the origin, so no neighbourhood of the origin is feasible).
    for x0 in ([-9.0, -9.0], [-0.3, 0.2], [1e-3, 1e-3]):
        with pytest.raises(MPCSolveError, match="infeasible"):
            mpc.solve(x0)
    for x0 in STATES[:3] + STATES[4:5]:
        sol = mpc.solve(x0)
        for i in range(1, N):
            x = sol.states[i]
            assert abs(x[0]) >= r[i - 1] - 1e-6  # distance to the switching line x1 = 0
            assert np.all(np.abs(x) <= 10.0 - r[i - 1] + 1e-6)  # box tightened by B_i
    # the radii are a parameter: re-solving after set_tightening changes nothing else
    free = make(N)
    mpc.set_tightening(None)
    for x0 in STATES[:3]:
        assert mpc.solve(x0).cost == pytest.approx(free.solve(x0).cost, abs=1e-6)
    mpc.set_tightening(r)
    assert mpc.solve(STATES[0]).cost >= free.solve(STATES[0]).cost - 1e-9


def test_infeasible_terminal_set_raises():
    Hf = np.vstack([np.eye(2), -np.eye(2)])
    mpc = make(1, terminal_set=(Hf, np.zeros(4)))
    with pytest.raises(MPCSolveError, match=r"x = \[5\.0, 5\.0\].*infeasible"):
        mpc.solve([5.0, 5.0])
    # the origin itself can stay at the origin
    assert mpc.solve([0.0, 0.0]).cost == pytest.approx(0.0, abs=1e-9)


def test_solver_is_quiet(capfd, mpcs):
    mpc = make(3)
    mpc.solve(STATES[0])
    mpcs[(5, np.inf)].solve(STATES[1])
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_solver_is_quiet_in_a_fresh_process():
    """HiGHS's once-per-process banner must not reach stdout either."""
    code = (
        "import numpy as np\n"
        "from etmpc import PWAMPC, bemporad_morari_pwa\n"
        "ex = bemporad_morari_pwa()\n"
        "m = PWAMPC(ex.system, np.eye(2), np.eye(1), 3, norm=1, u_bounds=ex.u_bounds, x_bounds=ex.x_bounds)\n"
        "m.solve([-5.0, 5.0])\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""


# ------------------------------------------------------------------ closed loop


def test_controller_plan_reference_is_forward_simulation(mpcs):
    mpc = mpcs[(5, 1)]
    ctrl = mpc.controller()
    x0 = np.array([-5.0, 5.0])
    plan = ctrl(x0, 0)
    sol = mpc.solve(x0)
    assert plan.hold is False and plan.cost == pytest.approx(sol.cost)
    np.testing.assert_allclose(plan.inputs, sol.inputs)
    np.testing.assert_allclose(plan.reference, S.rollout(x0, sol.inputs), atol=1e-12)
    np.testing.assert_allclose(plan.reference, sol.states, atol=1e-6)


@pytest.mark.parametrize("p", [1, np.inf])
def test_closed_loop_converges(mpcs, p):
    res = simulate(S.step, mpcs[(5, p)].controller(), PeriodicTrigger(1), [-5.0, 5.0], 30)
    assert np.linalg.norm(res.x[-1]) < 1e-3
    assert np.all(np.abs(res.u) <= 1.0 + 1e-7) and np.all(np.abs(res.x) <= 10.0 + 1e-7)
    assert res.n_evaluations == 30


def test_event_triggered_closed_loop_with_rule_343(mpcs):
    k = pwa_trigger_constants(S, Q, P, 5, norm=1)
    rule = pwa_trigger(k, sigma=0.5)
    assert isinstance(rule, CostDecreaseTrigger)
    res = simulate(S.step, mpcs[(5, 1)].controller(), rule, [-5.0, 5.0], 30)
    assert np.linalg.norm(res.x[-1]) < 1e-2
    assert 1 <= res.n_evaluations <= 30


# ------------------------------------------------------------------ constants of (3.43)


def test_trigger_constants_by_hand():
    N = 3
    for p, Qn, xi, q in [(1, np.sqrt(2), 2 * np.sqrt(2), 1.0), (np.inf, 1.0, 2.0, 1 / np.sqrt(2))]:
        k = pwa_trigger_constants(S, Q, P, N, norm=p)
        assert isinstance(k, PWATriggerConstants)
        assert k.eta == pytest.approx(0.8)  # the A_j are 0.8 x rotations
        assert k.Q_norm == pytest.approx(Qn) and k.xi == pytest.approx(xi) and k.q == pytest.approx(q)
        expected = [xi * 0.8**2 + Qn * (1 + 0.8), xi * 0.8 + Qn, xi]
        np.testing.assert_allclose(k.L_linear, expected)
        np.testing.assert_allclose(k.L_linear, [xi * 0.8 ** (N - 1 - j) + Qn * (0.8 ** (N - 1 - j) - 1) / (0.8 - 1)
                                                for j in range(N)])
    with pytest.raises(ValueError, match="full column rank"):
        pwa_trigger_constants(S, [[1.0, 0.0]], P, N)


@pytest.mark.parametrize("p", [1, np.inf])
def test_norm_inequalities_on_samples(p):
    rng = np.random.default_rng(1)
    for Qm, Pm in [(Q, P), (rng.normal(size=(3, 2)), rng.normal(size=(4, 2))), (np.diag([3.0, 0.5]), np.eye(2))]:
        k = pwa_trigger_constants(S, Qm, Pm, 4, norm=p)
        X = rng.normal(size=(4000, 2)) * rng.uniform(0.01, 10, (4000, 1))
        nx = np.linalg.norm(X, axis=1)
        nQ = np.linalg.norm(X @ Qm.T, p, axis=1)
        nP = np.linalg.norm(X @ Pm.T, p, axis=1)
        assert np.all(nQ >= k.q * nx * (1 - 1e-12))  # ||Qx||_p >= q ||x||_2
        assert np.all(nQ <= k.Q_norm * nx * (1 + 1e-12))  # ||Qx||_p <= ||Q||_{2->p} ||x||_2
        assert np.all(nP <= k.xi * nx * (1 + 1e-12))
        # the induced norms are attained (to sampling accuracy): they are not loose bounds
        assert np.max(nQ / nx) >= 0.99 * k.Q_norm and np.max(nP / nx) >= 0.99 * k.xi
        sv = np.linalg.svd(Qm, compute_uv=False)
        assert k.q == pytest.approx(sv.min() / (np.sqrt(Qm.shape[0]) if p == np.inf else 1.0))


# ------------------------------------------------------------------ plain class, settings, validation


def test_plain_class_attributes_and_k():
    import dataclasses
    assert not dataclasses.is_dataclass(PWAMPC)
    mpc = make(3, np.inf)
    assert (mpc.N, mpc.n, mpc.m, mpc.s, mpc.p) == (3, 2, 1, 2, np.inf)
    assert mpc.norm == np.inf and mpc.u_bounds == EX.u_bounds and mpc.x_bounds == EX.x_bounds
    assert mpc.boundary_eps == 1e-5 and mpc.solver == "HIGHS" and mpc.solver_options == {}
    np.testing.assert_array_equal(mpc.tightening, np.zeros(2))
    sol = mpc.solve(STATES[0], k=9)
    assert sol.k == 9 and sol.status == "optimal" and sol.modes.dtype.kind == "i"
    assert mpc.controller()(STATES[0], 4).status == "optimal"


@pytest.mark.parametrize("flag", [None, False, True])
def test_tightening_flags_start_from_zero_radii(flag):
    mpc = make(3, tightening=flag)
    np.testing.assert_array_equal(mpc.tightening, np.zeros(2))
    mpc.set_tightening([0.1, 0.2])
    np.testing.assert_array_equal(mpc.tightening, [0.1, 0.2])


@pytest.mark.parametrize("kw,exc,match", [
    (dict(u_bounds=(-np.inf, 1.0)), ValueError, "u_bounds must be finite"),
    (dict(x_bounds=(-10.0, np.inf)), ValueError, "x_bounds must be finite"),
    (dict(boundary_eps=-1e-3), ValueError, "boundary_eps must be >= 0"),
    (dict(boundary_eps="small"), TypeError, "boundary_eps must be a real number"),
    (dict(N=True), ValueError, "N must be a positive integer"),
    (dict(tightening=[0.1, -0.1]), ValueError, "radii must be finite and >= 0"),
    (dict(terminal_set=np.eye(2)), TypeError, r"terminal_set must be a pair \(H, h\)"),
    (dict(settings={"solver": "HIGHS"}), TypeError, "settings must be a PWAMPCSettings"),
    (dict(solver="SCIPY", settings=PWAMPCSettings()), ValueError, "either settings or solver"),
    (dict(system="bm"), TypeError, "system must be a PWASystem"),
])
def test_bad_arguments_name_themselves(kw, exc, match):
    base = dict(system=S, Q=Q, R=R, N=3, u_bounds=EX.u_bounds, x_bounds=EX.x_bounds)
    base.update(kw)
    with pytest.raises(exc, match=match):
        PWAMPC(**base)


def test_bad_states():
    mpc = make(2)
    with pytest.raises(ValueError, match="x must be finite"):
        mpc.solve([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        mpc.solve([0.0])


def test_settings_object():
    mpc = PWAMPC(S, Q, R, 2, u_bounds=EX.u_bounds, x_bounds=EX.x_bounds,
                 settings=PWAMPCSettings(solver_options={"mip_feasibility_tolerance": 1e-8}))
    assert mpc.solver == "HIGHS" and mpc.solver_options == {"mip_feasibility_tolerance": 1e-8}
    assert mpc.solve(STATES[0]).status == "optimal"
