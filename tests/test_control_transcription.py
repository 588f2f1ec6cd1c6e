"""Tests of etmpc.control.transcription: the NLP of (3.5a)-(3.5b) in the open, apart from the solver,
and the multipliers NonlinearMPC returns with it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from etmpc import MultipleShootingOCP, NMPCSettings, NonlinearMPC, QuadraticTerminalCost, SolveError

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
P = 5.0 * np.eye(2)
TIGHT = NMPCSettings(solver="ipopt", solver_options={"ipopt.tol": 1e-12})


def lin(x, u):
    return ca.mtimes(A, x) + ca.mtimes(B, u)


def stage(x, u):
    return ca.sumsqr(x) + 0.1 * ca.sumsqr(u)


def full_ocp(N=3, sym=ca.SX):
    return MultipleShootingOCP(
        lin, 2, 1, N, stage, lambda x: ca.bilin(P, x, x), u_bounds=(np.array([-2.0]), np.array([3.0])),
        input_constraints=lambda u: u**2 - 4, state_constraints=lambda x: ca.vertcat(1 - x[0], 1 + x[0]),
        tightening=True, terminal_set=QuadraticTerminalCost(P), sym=sym,
    )


# ------------------------------------------------------------------ the layout


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
def test_variables_and_constraints_stage_by_stage(sym):
    N = 3
    ocp = full_ocp(N, sym)
    # w = [x_0, u_0, x_1, u_1, x_2, u_2, x_3]
    np.testing.assert_array_equal(ocp.idx_X, [[0, 1], [3, 4], [6, 7], [9, 10]])
    np.testing.assert_array_equal(ocp.idx_U, [[2], [5], [8]])
    assert ocp.nlp["x"].shape == (11, 1) and ocp.lbx.shape == (11,)
    np.testing.assert_array_equal(ocp.lbx[ocp.idx_U.ravel()], -2.0)
    np.testing.assert_array_equal(ocp.ubx[ocp.idx_U.ravel()], 3.0)
    assert np.all(np.isinf(ocp.lbx[ocp.idx_X.ravel()]))
    # g: per stage the shooting gap first, then the stage's path constraints; X_f last
    assert [(b.name, b.stage) for b in ocp.blocks] == [
        ("dynamics", 0), ("initial", 0), ("input_constraints", 0),
        ("dynamics", 1), ("state_constraints", 1), ("input_constraints", 1),
        ("dynamics", 2), ("state_constraints", 2), ("input_constraints", 2),
        ("state_constraints", 3), ("terminal_set", 3),
    ]
    sizes = [b.rows.stop - b.rows.start for b in ocp.blocks]
    assert sizes == [2, 2, 1, 2, 2, 1, 2, 2, 1, 2, 1]
    assert ocp.blocks[-1].rows.stop == ocp.lbg.size == ocp.nlp["g"].shape[0]
    eq = ocp.equality
    for b in ocp.blocks:
        assert np.all(eq[b.rows]) == (b.name in ("dynamics", "initial"))
    assert ocp.block("initial") == slice(2, 4)
    with pytest.raises(KeyError, match="terminal_set"):
        ocp.block("terminal_set", 0)
    assert ocp.label(4) == "input_constraints[j=0, 0]" and ocp.bound_label(5) == "u_bounds[j=1, 0]"
    assert ocp.bound_label(3) == "x[j=1, 0]"
    assert ocp.n_g == 2 and ocp.n_c == 1


def test_parameter_layout():
    ocp = full_ocp(3)
    assert ocp.p_x0 == slice(0, 2) and ocp.p_margins == slice(2, 8) and ocp.p_level == 8
    margins = np.arange(6.0).reshape(2, 3)
    p = ocp.pack(np.array([9.0, 8.0]), margins, 0.5)
    np.testing.assert_array_equal(p, [9.0, 8.0, 0.0, 3.0, 1.0, 4.0, 2.0, 5.0, 0.5])  # column-major margins
    # the margins enter the state constraints of step j with column j - 1
    g = ca.Function("g", [ocp.w, ocp.p], [ocp.nlp["g"]])
    w = np.zeros(ocp.lbx.size)
    gv = np.asarray(g(w, p)).ravel()
    np.testing.assert_array_equal(gv[ocp.block("state_constraints", 1)], 1 - margins[:, 0])
    np.testing.assert_array_equal(gv[ocp.block("state_constraints", 3)], 1 - margins[:, 2])
    np.testing.assert_array_equal(gv[ocp.block("initial")], [-9.0, -8.0])
    np.testing.assert_allclose(gv[ocp.block("terminal_set", 3)], [-0.5])
    states, inputs = np.arange(8.0).reshape(4, 2), np.array([[10.0], [11.0], [12.0]])
    s2, u2 = ocp.unpack(ocp.initial_point(states, inputs))
    np.testing.assert_array_equal(s2, states)
    np.testing.assert_array_equal(u2, inputs)
    with pytest.raises(ValueError, match=r"margins must have shape \(2, 3\)"):
        ocp.check_margins(np.zeros((3, 3)))


def test_polyhedral_terminal_set_block():
    H, h = np.vstack([np.eye(2), -np.eye(2)]), np.full(4, 0.2)
    ocp = MultipleShootingOCP(lin, 2, 1, 2, stage, terminal_set=(H, h))
    assert ocp.p_level is None and ocp.p.shape == (2, 1)
    rows = ocp.block("terminal_set", 2)
    assert rows.stop - rows.start == 4
    assert np.all(np.isinf(ocp.lbg[rows])) and np.all(ocp.ubg[rows] == 0)


def test_the_nlp_solves_with_any_nlpsol_to_the_same_answer():
    """The NLP in the open: a solver built from ocp.nlp by hand gives NonlinearMPC's solution."""
    mpc = NonlinearMPC(lin, 2, 1, 5, stage, lambda x: ca.bilin(P, x, x), u_bounds=(-0.5, 0.5), settings=TIGHT)
    ocp = mpc.transcription
    x = np.array([1.0, -0.5])
    sol = mpc.solve(x)
    solver = ca.nlpsol("s", "ipopt", ocp.nlp, {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                                              "tol": 1e-12}})
    res = solver(x0=np.zeros(ocp.lbx.size), p=ocp.pack(x, None, None), lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg,
                 ubg=ocp.ubg)
    states, inputs = ocp.unpack(res["x"])
    np.testing.assert_allclose(inputs, sol.inputs, atol=1e-8)
    np.testing.assert_allclose(states, sol.states, atol=1e-8)
    np.testing.assert_allclose(np.asarray(res["lam_g"]).ravel(), sol.lam_g, atol=1e-6)


def test_kkt_functions_shapes():
    ocp = full_ocp(2)
    fn = ocp.kkt_functions()
    assert fn is ocp.kkt_functions()  # built once
    nw, ng, npar = ocp.lbx.size, ocp.lbg.size, ocp.p.shape[0]
    out = fn(np.zeros(nw), np.zeros(npar), np.zeros(ng))
    assert [o.shape for o in out] == [(nw, nw), (ng, nw), (nw, npar), (ng, npar), (ng, 1)]
    # H with zero multipliers is the Hessian of the cost: 2 I on x_0, 0.2 on u_0, 2P on x_N
    H = np.asarray(out[0])
    np.testing.assert_allclose(H[np.ix_(ocp.idx_X[0], ocp.idx_X[0])], 2 * np.eye(2))
    np.testing.assert_allclose(H[np.ix_(ocp.idx_U[0], ocp.idx_U[0])], [[0.2]])
    np.testing.assert_allclose(H[np.ix_(ocp.idx_X[2], ocp.idx_X[2])], 2 * P)


# ------------------------------------------------------------------ multipliers in the Solution


def test_multipliers_and_gradient_of_the_value_function():
    mpc = NonlinearMPC(lin, 2, 1, 8, stage, lambda x: ca.bilin(P, x, x), u_bounds=(-0.5, 0.5), settings=TIGHT)
    ocp = mpc.transcription
    x = np.array([2.0, -1.0])
    sol = mpc.solve(x)
    assert sol.lam_g.shape == ocp.lbg.shape and sol.lam_x.shape == ocp.lbx.shape
    np.testing.assert_array_equal(sol.parameters, x)
    np.testing.assert_array_equal(sol.gradient, -sol.lam_g[ocp.block("initial")])
    # an active input bound has a nonzero multiplier (lower bound: negative in CasADi's convention)
    active = np.flatnonzero(np.abs(sol.lam_x) > 1e-6)
    assert active.size > 0 and np.all(np.isin(active, ocp.idx_U.ravel()))
    u_act = sol.lam_x[ocp.idx_U[0]]
    assert np.sign(u_act[0]) == (-1 if sol.inputs[0, 0] < 0 else 1)
    # dJ*/dx by central differences
    h = 1e-5
    fd = [(mpc.solve(x + h * e).cost - mpc.solve(x - h * e).cost) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(sol.gradient, fd, rtol=1e-6)


def test_polyhedral_terminal_set_in_nonlinear_mpc():
    H, h = np.vstack([np.eye(2), -np.eye(2)]), np.full(4, 0.2)
    mpc = NonlinearMPC(lin, 2, 1, 10, stage, u_bounds=(-5, 5), terminal_set=(H, h))
    sol = mpc.solve([1.0, 0.5])
    assert np.all(H @ sol.states[-1] <= h + 1e-6)
    assert np.max(H @ sol.states[-1] - h) == pytest.approx(0.0, abs=1e-6)  # active
    with pytest.raises(ValueError, match="terminal_level given but"):
        mpc.solve([1.0, 0.5], terminal_level=1.0)
    tight = NonlinearMPC(lin, 2, 1, 1, stage, u_bounds=(-0.1, 0.1), terminal_set=(H, np.zeros(4)))
    with pytest.raises(SolveError, match=r"x = \[1\.0, 0\.5\], k = 2: status"):
        tight.solve([1.0, 0.5], k=2)


# ------------------------------------------------------------------ rollout and the dual shift


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
def test_rollout_function_is_F_stage_by_stage_bit_for_bit(sym):
    ocp = full_ocp(4, sym)
    rng = np.random.default_rng(3)
    for length in (1, 4, 7):
        fn = ocp.rollout_function(length)
        assert ocp.rollout_function(length) is fn   # built once per length
        x, U = rng.normal(size=2), rng.normal(size=(length, 1))
        X = np.asarray(fn(x, U.T), dtype=float).T
        xj = x
        for j in range(length):
            xj = np.asarray(ocp.F(xj, U[j]), dtype=float).reshape(-1)
            np.testing.assert_array_equal(X[j], xj)


def test_bounds_are_read_only():
    ocp = full_ocp()
    for bound in (ocp.lbx, ocp.ubx, ocp.lbg, ocp.ubg):
        with pytest.raises(ValueError):
            bound[0] = 0.0


def test_dual_shift_moves_every_block_by_the_shift():
    N = 4
    ocp = full_ocp(N)
    rows0, cols0 = ocp.dual_shift(0)
    np.testing.assert_array_equal(rows0, np.arange(ocp.lbg.size))
    np.testing.assert_array_equal(cols0, np.arange(ocp.lbx.size))
    # label every row by its block and stage, then shift the labels
    lam_g = np.arange(ocp.lbg.size, dtype=float)
    lam_x = np.arange(ocp.lbx.size, dtype=float)
    last = {"dynamics": N - 1, "state_constraints": N, "input_constraints": N - 1, "terminal_set": N}
    for shift in (1, 2, N):
        rows, cols = ocp.dual_shift(shift)
        new_g, new_x = lam_g[rows], lam_x[cols]
        for b in ocp.blocks:
            if b.name == "initial":
                src = ocp.block("dynamics", shift - 1)   # the costate of x_shift
            else:
                src = ocp.block(b.name, min(b.stage + shift, last[b.name]))
            np.testing.assert_array_equal(new_g[b.rows], lam_g[src])
        for j in range(N + 1):
            np.testing.assert_array_equal(new_x[ocp.idx_X[j]], lam_x[ocp.idx_X[min(j + shift, N)]])
        for j in range(N):
            np.testing.assert_array_equal(new_x[ocp.idx_U[j]], lam_x[ocp.idx_U[min(j + shift, N - 1)]])
    assert ocp.dual_shift(2) is ocp.dual_shift(2)
