"""Linear MPC with cvxpy, built once and re-solved with a parameter (DPP).

The optimal control problem (2.34):

.. math::

    V_N^*(x) = \\min_{u_0..u_{N-1}} \\sum_{i=0}^{N-1} (x_i^\\top Q x_i + u_i^\\top R u_i) + x_N^\\top P x_N
    \\quad \\text{s.t.}\\quad x_{i+1} = A x_i + B u_i,\\; x_0 = x,\\;
    u_i \\in \\mathbb U,\\; x_i \\in \\mathbb X,\\; x_N \\in \\mathbb X_f.

The terminal cost sits on ``x_N`` (``X[:, N]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import cvxpy as cp
import numpy as np

from .._validation import as_matrix, box_bounds, check_psd, positive_int
from ..errors import SolveError
from ..linalg import dlyap
from .base import Plan

__all__ = ["LinearMPC", "MPCSolution", "lyapunov_terminal_mpc"]


@dataclass(frozen=True)
class MPCSolution:
    """Solution of one OCP.

    Attributes
    ----------
    inputs : (N, m) ndarray
        Optimal ``u*(k|k), ..., u*(k+N-1|k)``.
    states : (N+1, n) ndarray
        Predicted ``x^(k|k) = x, ..., x^(k+N|k)``.
    cost : float
        ``V_N^*(x)``.
    gradient : (n,) ndarray
        ``dV_N^*/dx`` from the multiplier of the constraint ``x_0 = x``.
    status : str
        Solver status.
    """

    inputs: np.ndarray
    states: np.ndarray
    cost: float
    gradient: np.ndarray
    status: str


@dataclass
class LinearMPC:
    """Linear MPC of (2.34), built once with ``cp.Parameter`` for the state.

    Parameters
    ----------
    A, B : array_like
        Model ``x+ = Ax + Bu``.
    Q, R : array_like
        Stage weights (symmetric PSD; ``R`` may be singular if the problem stays
        strictly convex in ``u`` through ``B'PB``; cvxpy only needs convexity).
    N : int
        Horizon.
    P : array_like, optional
        Terminal weight (zero if omitted).
    u_bounds, x_bounds : (lower, upper), optional
        Box constraints (scalars broadcast).
    terminal_set : (H, h), optional
        ``H x_N <= h``.
    solver : str
        A cvxpy solver name (default ``"CLARABEL"``).
    solver_options : dict, optional
        Passed to ``problem.solve``; solvers are quiet unless ``verbose=True`` is given.
    """

    A: Any
    B: Any
    Q: Any
    R: Any
    N: int
    P: Any = None
    u_bounds: tuple | None = None
    x_bounds: tuple | None = None
    terminal_set: tuple | None = None
    solver: str = "CLARABEL"
    solver_options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        A = as_matrix("A", self.A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {A.shape}")
        B = as_matrix("B", self.B, (n, None))
        m = B.shape[1]
        Q = as_matrix("Q", self.Q, (n, n))
        R = as_matrix("R", self.R, (m, m))
        check_psd("Q", Q)
        check_psd("R", R)
        P = np.zeros((n, n)) if self.P is None else as_matrix("P", self.P, (n, n))
        check_psd("P", P)
        self.N = positive_int("N", self.N)
        self.A, self.B, self.Q, self.R, self.P = A, B, Q, R, P
        self.n, self.m = n, m
        N = int(self.N)
        self._x0 = cp.Parameter(n, name="x0")
        X = cp.Variable((n, N + 1), name="X")
        U = cp.Variable((m, N), name="U")
        cost = 0
        cons = []
        self._init = X[:, 0] == self._x0  # initial condition; its multiplier gives dV/dx
        cons.append(self._init)
        for i in range(N):
            cost += cp.quad_form(X[:, i], cp.psd_wrap(Q)) + cp.quad_form(U[:, i], cp.psd_wrap(R))
            cons.append(X[:, i + 1] == A @ X[:, i] + B @ U[:, i])  # dynamics
        cost += cp.quad_form(X[:, N], cp.psd_wrap(P))  # terminal cost on x_N
        ub = box_bounds("u_bounds", self.u_bounds, m)
        if ub is not None:
            cons += [U >= ub[0][:, None], U <= ub[1][:, None]]
        xb = box_bounds("x_bounds", self.x_bounds, n)
        if xb is not None:
            cons += [X[:, 1:] >= xb[0][:, None], X[:, 1:] <= xb[1][:, None]]
        if self.terminal_set is not None:
            H = as_matrix("terminal_set H", self.terminal_set[0], (None, n))
            h = np.asarray(self.terminal_set[1], dtype=float).reshape(-1)
            if h.size != H.shape[0]:
                raise ValueError(f"terminal_set: H has {H.shape[0]} rows but h has {h.size} entries")
            cons.append(H @ X[:, N] <= h)
        self._X, self._U = X, U
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():
            raise RuntimeError("internal error: the MPC problem is not DPP")

    def solve(self, x) -> MPCSolution:
        """Solve the OCP at state ``x``.

        Raises
        ------
        SolveError
            If the status is not optimal (infeasible, unbounded, solver error).
        """
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.shape != (self.n,):
            raise ValueError(f"x must have shape ({self.n},), got {x.shape}")
        self._x0.value = x
        opts = {"verbose": False, **self.solver_options}
        try:
            self.problem.solve(solver=self.solver, **opts)
        except cp.error.SolverError as exc:
            raise SolveError(f"MPC solver {self.solver} failed at x = {x.tolist()}: {exc}") from exc
        status = self.problem.status
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self._U.value is None:
            raise SolveError(
                f"MPC OCP not solved at x = {np.round(x, 6).tolist()}: status '{status}'"
                + (" (the state is outside the feasible set X_N)" if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) else "")
            )
        # cvxpy's multiplier y of "X0 == x0" enters the Lagrangian as y'(X0 - x0),
        # so dV/dx0 = -y ... verified against finite differences in tests/test_mpc.py.
        grad = -np.asarray(self._init.dual_value, dtype=float).reshape(-1)
        return MPCSolution(
            inputs=np.asarray(self._U.value).T.copy(),
            states=np.asarray(self._X.value).T.copy(),
            cost=float(self.problem.value),
            gradient=grad,
            status=status,
        )

    def feedback(self, x) -> np.ndarray:
        """The receding-horizon law ``kappa_N(x) = u*(0; x)``."""
        return self.solve(x).inputs[0]

    def controller(self, mode: Literal["sequence", "hold-first"] = "sequence"):
        """Adapter for :func:`etmpc.simulate.simulate`.

        ``"sequence"``: the whole optimal sequence runs open loop and the error is
        measured against the predicted states (Algorithm 2).
        ``"hold-first"``: ``kappa_N(x(k_i))`` is held and ``e = x(k_i) - x(k)``, as in
        (2.6) and (2.35) of Section 2.5.
        """
        if mode not in ("sequence", "hold-first"):
            raise ValueError(f"mode must be 'sequence' or 'hold-first', got {mode!r}")

        def controller(x: np.ndarray, k: int) -> Plan:
            sol = self.solve(x)
            if mode == "sequence":
                return Plan(inputs=sol.inputs, reference=sol.states, hold=False, cost=sol.cost)
            return Plan(inputs=sol.inputs[:1], reference=x[None, :], hold=True, cost=sol.cost)

        return controller


def lyapunov_terminal_mpc(A, B, Q, R, N: int, u_max: float, **kwargs) -> LinearMPC:
    """MPC of an open-loop **stable** plant with ``|u_i| <= u_max`` and terminal cost ``x'P_f x``.

    ``A'P_f A - P_f = -Q``: ``P_f`` is the infinite-horizon cost of ``u = 0``, which
    makes ``V_N^*`` a global Lyapunov function of the input-constrained closed loop
    (the setting of [JM02] used in Section 2.5, and Chapter 1's illustration).
    Extra keyword arguments go to :class:`LinearMPC`.

    Raises
    ------
    ValueError
        If ``A`` is not Schur (then ``u = 0`` has no finite cost).
    """
    return LinearMPC(A, B, Q, R, N, P=dlyap(A, Q), u_bounds=(-u_max, u_max), **kwargs)
