"""Solvers that must not return a wrong answer as a success (issue 20, part 2).

Each test pins one reproducer of the issue:

* ``QPLinearMPC`` (OSQP) kept the previous state's solution, status "solved",
  when OSQP refused its data update (``x = [1e31, 0]``);
* DAQP said "optimal" on an ill-conditioned condensed Hessian (cost 1649 for 3.73);
* solutions marked optimal were never checked against their bounds (SCS: ``|u| = 1.0000065``);
* ``solution_sensitivity`` gave ``du0/dx0 = 0`` next to (not at) a bound, because
  Clarabel left a multiplier ``1.5e-6`` on the inactive bound;
* ``dare(A, B, 1e-40 I, I)`` returned an indefinite, wrong ``P``.
"""

from __future__ import annotations

import numpy as np
import pytest

from etmpc.control import CorrectedMPC, LinearMPC, LinearMPCSettings, neighbouring_extremal, solution_sensitivity
from etmpc.control.base import BOUND_TOL, constraint_violation
from etmpc.control.linear_qp import QPLinearMPC, QPSettings
from etmpc.errors import DegenerateSolutionError, ResidualError, SolveError
from etmpc.linalg import dare

try:
    import daqp  # noqa: F401
    HAVE_DAQP = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_DAQP = False
needs_daqp = pytest.mark.skipif(not HAVE_DAQP, reason="daqp not installed (pip install -r requirements-bench.txt)")

# the double integrator of the issue: x+ = Ax + Bu, |u| <= 1
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q, R, N, P = np.eye(2), np.array([[0.1]]), 10, 10 * np.eye(2)
TIGHT_CLARABEL = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


def qp(**kw) -> QPLinearMPC:
    return QPLinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1), **kw)


# ------------------------------------------------------------------ 1. OSQP: absurd states, stale solutions


def test_osqp_refuses_an_absurd_state_instead_of_returning_the_previous_solution():
    q = qp()
    q.solve([0.1, 0.0])
    with pytest.raises(ValueError, match=r"x = .*1e\+31.*settings.max_state"):
        q.solve([1e31, 0.0])
    with pytest.raises(ValueError, match="x"):
        q.solve([np.nan, 0.0])
    with pytest.raises(ValueError, match="max_state"), np.errstate(over="ignore"):
        q.solve(np.array([1e200, 0.0]))   # x @ x overflows: the fast check must not let it through
    s = q.solve([0.2, 0.0])                # the solver is still usable, and at the new state
    np.testing.assert_allclose(s.states[0], [0.2, 0.0], atol=1e-9)


def test_max_state_is_a_setting():
    q = qp(settings=QPSettings(max_state=1e40))
    with pytest.raises(SolveError) as info:  # accepted as a state, then OSQP fails: never a stale "solved"
        q.solve([1e31, 0.0])
    assert info.value.status != "solved"
    with pytest.raises(ValueError, match="max_state"):
        QPSettings(max_state=0.0)


def test_osqp_solution_that_does_not_start_at_x_is_a_solve_error(monkeypatch):
    q = qp()
    q.solve([0.1, 0.0])
    monkeypatch.setattr(q.solver, "update", lambda **kw: None)   # a data update that did not happen
    with pytest.raises(SolveError, match=r"x_0 = x .*violated") as info:
        q.solve(np.array([0.3, 0.0]))
    assert info.value.status == "constraint violation" and "'solved'" in str(info.value)


# ------------------------------------------------------------------ 2. DAQP on an ill-conditioned condensed QP

UNSTABLE = (np.array([[1.3, 0.1], [0.0, 1.2]]), B, Q, R)


@needs_daqp
def test_daqp_refuses_an_ill_conditioned_condensed_hessian_at_construction():
    with pytest.raises(ValueError, match=r"condition number 8\.\d+e\+13 .*backend='osqp'.*shorter"):
        QPLinearMPC(*UNSTABLE, 60, P=P, backend="daqp")


@needs_daqp
def test_daqp_wrong_optimal_is_caught_by_the_kkt_residual():
    # construction forced through: DAQP says "optimal" at cost 1649 (the truth is 3.73)
    d = QPLinearMPC(*UNSTABLE, 60, P=P, backend="daqp", settings=QPSettings(max_condition=1e15))
    with pytest.raises(SolveError, match=r"KKT residual .* > settings.kkt_tol") as info:
        d.solve([0.1, 0.0])
    assert info.value.status == "KKT residual"
    truth = QPLinearMPC(*UNSTABLE, 60, P=P).solve([0.1, 0.0]).cost
    assert truth == pytest.approx(3.7301, abs=1e-3)


@needs_daqp
def test_daqp_stays_accurate_where_it_is_accepted():
    d = QPLinearMPC(*UNSTABLE, 20, P=P, backend="daqp")   # condition number 4e4
    s, ref = d.solve([0.1, 0.0]), QPLinearMPC(*UNSTABLE, 20, P=P).solve([0.1, 0.0])
    assert s.cost == pytest.approx(ref.cost, rel=1e-8)
    np.testing.assert_allclose(s.inputs, ref.inputs, atol=1e-7)


# ------------------------------------------------------------------ 3. bound tolerance


def test_bound_tolerance_is_stated_and_validated():
    assert BOUND_TOL == 1e-6
    assert LinearMPCSettings().bound_tol == QPSettings().bound_tol == BOUND_TOL
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="bound_tol"):
            LinearMPCSettings(bound_tol=bad)
        with pytest.raises(ValueError, match="bound_tol"):
            QPSettings(bound_tol=bad)


def test_constraint_violation_names_the_constraint():
    box = (np.array([-1.0]), np.array([1.0]))
    where, v = constraint_violation(np.zeros(2), np.array([[0.5], [-1.0000065]]), np.zeros((3, 2)), u_box=box)
    assert where == "u_lower[j=1, 0]" and v == pytest.approx(6.5e-6)
    assert constraint_violation(np.zeros(2), np.array([[1.0]]), np.zeros((2, 2)), u_box=box) == ("", 0.0)
    assert constraint_violation(np.zeros(2), np.array([[np.nan]]), np.zeros((2, 2)), u_box=box)[1] == np.inf
    H, h = np.array([[1.0, 0.0]]), np.array([0.5])
    where, v = constraint_violation(np.zeros(2), np.zeros((1, 1)), np.array([[0.0, 0.0], [0.6, 0.0]]),
                                    polytope=(H, h))
    assert where == "terminal_set[0]" and v == pytest.approx(0.1)


def test_scs_bound_violation_beyond_the_tolerance_is_a_solve_error():
    mpc = LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1), solver="SCS")
    with pytest.raises(SolveError, match=r"reported 'optimal' but u_(upper|lower)\[j=\d+, 0\] is violated") as info:
        mpc.solve([8.0, -1.0])   # SCS: |u| = 1 + 2e-5
    assert info.value.status == "constraint violation" and "bound_tol" in str(info.value)
    loose = LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1),
                      settings=LinearMPCSettings(solver="SCS", bound_tol=1e-4))
    s = loose.solve([8.0, -1.0])   # within the tolerance: accepted as the solver gave it, not clipped
    assert 1.0 + BOUND_TOL < np.abs(s.inputs).max() <= 1.0 + 1e-4


def test_clarabel_solutions_pass_the_default_tolerance():
    mpc = LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1), x_bounds=(-10, 10),
                    terminal_set=(np.vstack([np.eye(2), -np.eye(2)]), 5 * np.ones(4)))
    for x in ([5.0, 0.0], [3.0, 1.0], [-4.0, 0.5], [0.376198, 0.0]):
        s = mpc.solve(x)
        assert constraint_violation(np.asarray(x), s.inputs, s.states, u_box=mpc._u_box)[1] <= BOUND_TOL


def test_qp_bound_violation_beyond_the_tolerance_is_a_solve_error():
    sloppy = QPSettings(eps_abs=1e-2, eps_rel=1e-2, polishing=False)
    with pytest.raises(SolveError, match="violated") as info:
        qp(settings=sloppy).solve([-4.0, 0.5])   # |u| - 1 = 2.5e-2
    assert info.value.status == "constraint violation"
    s = qp(settings=QPSettings(eps_abs=1e-2, eps_rel=1e-2, polishing=False, bound_tol=0.5)).solve([-4.0, 0.5])
    assert np.abs(s.inputs).max() > 1.0 + BOUND_TOL   # accepted within bound_tol, unclipped
    assert np.abs(qp().solve([-4.0, 0.5]).inputs).max() <= 1.0 + 1e-9   # the defaults: polished, exact


# ------------------------------------------------------------------ 4. sensitivity next to a bound

X0 = np.array([0.376198, 0.0])


def fd_gain(mpc, x, h=1e-5):
    return np.column_stack([(mpc.solve(x + h * e).inputs[0] - mpc.solve(x - h * e).inputs[0]) / (2 * h)
                            for e in np.eye(2)])


def test_sensitivity_refuses_when_slack_and_multiplier_disagree():
    mpc = LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1))
    sol = mpc.solve(X0)
    assert sol.inputs[0, 0] == pytest.approx(-0.99735, abs=1e-5)   # 2.6e-3 inside the bound
    with pytest.raises(DegenerateSolutionError, match=r"slack and multiplier disagree.*u_bounds\[j=0, 0\] lower") \
            as info:
        solution_sensitivity(mpc, sol)      # was: du0/dx0 = 0 (the bound taken as active)
    assert "u_bounds[j=0, 0] lower" in info.value.constraints
    with pytest.raises(DegenerateSolutionError, match="disagree"):
        neighbouring_extremal(mpc, sol)


def test_sensitivity_of_a_tight_solve_matches_finite_differences():
    tight = LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1), solver_options=TIGHT_CLARABEL)
    sol = tight.solve(X0)
    fd = fd_gain(tight, X0)
    np.testing.assert_allclose(fd, [[-2.65, -3.44]], atol=0.01)
    s = solution_sensitivity(tight, sol)
    np.testing.assert_allclose(s.du0_dx0, fd, atol=1e-4)
    assert s.active == ()
    np.testing.assert_allclose(neighbouring_extremal(tight, sol).gains[0], fd, atol=1e-4)


def test_corrected_mpc_applies_no_gain_it_cannot_trust():
    ctrl = CorrectedMPC(LinearMPC(A, B, Q, R, N, P=P, u_bounds=(-1, 1)))
    plan = ctrl(X0, 3)
    assert plan.gains is None and plan.sensitivity is None   # the documented fallback: open loop, recorded
    assert [d.k for d in ctrl.degenerate] == [3]
    assert "u_bounds[j=0, 0] lower" in ctrl.degenerate[0].constraints


# ------------------------------------------------------------------ 5. dare


def test_dare_refuses_an_inaccurate_indefinite_solution():
    with pytest.raises(ResidualError, match="indefinite|forward error"):
        dare(A, B, 1e-40 * np.eye(2), np.eye(1))   # was: P22 = 6e-5, eigenvalue -5e-16; truth ~1e-9


def test_dare_forward_error_is_checked():
    with pytest.raises(ResidualError, match=r"forward error .* > rtol"):
        dare(A, B, 1e-28 * np.eye(2), np.eye(1))   # residual 1e-16 relative, Newton correction 3e-4


def test_dare_accepts_well_conditioned_small_weights():
    Pq = dare(A, B, 1e-12 * np.eye(2), np.eye(1))
    assert np.linalg.eigvalsh(Pq).min() > 0
    res = A.T @ Pq @ A - Pq - A.T @ Pq @ B @ np.linalg.solve(1 + B.T @ Pq @ B, B.T @ Pq @ A) + 1e-12 * np.eye(2)
    assert np.abs(res).max() <= 1e-12 * np.abs(Pq).max()
