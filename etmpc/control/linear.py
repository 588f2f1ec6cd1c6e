"""Linear MPC with cvxpy, built once and re-solved with a parameter (DPP).

The optimal control problem (2.34):

.. math::

    V_N^*(x) = \\min_{u_0..u_{N-1}} \\sum_{i=0}^{N-1} (x_i^\\top Q x_i + u_i^\\top R u_i) + x_N^\\top P x_N
    \\quad \\text{s.t.}\\quad x_{i+1} = A x_i + B u_i,\\; x_0 = x,\\;
    u_i \\in \\mathbb U,\\; x_i \\in \\mathbb X,\\; x_N \\in \\mathbb X_f.

The terminal cost sits on ``x_N`` (``X[:, N]``). The cvxpy solve and its status
handling (:func:`solve_cvxpy`, :class:`LinearMPCSettings`) are shared with
:mod:`etmpc.control.pwa`.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._validation import (as_matrix, box_bounds, check_choice, check_psd, lq_matrices, positive_int,
                           positive_scalar)
from ..errors import SolveError
from ..linalg import dlyap
from .base import (BOUND_TOL, Controller, Solution, as_controller, check_feasible, check_state, check_step,
                   polyhedron, solve_error)
from .costs import QuadraticTerminalCost
from .._lazy import LazyModule

cp = LazyModule("cvxpy")   # imported at its first use (0.8 s): most processes never build a QP

__all__ = ["LinearMPC", "LinearMPCSettings", "LinearModelMethods", "lyapunov_terminal_mpc"]


@dataclass(frozen=True)
class LinearMPCSettings:
    """Solver settings of :class:`LinearMPC` (and, as :class:`~etmpc.control.PWAMPCSettings`, of ``PWAMPC``).

    Attributes
    ----------
    solver : str
        A cvxpy solver name (default ``"CLARABEL"``), one of ``cvxpy.installed_solvers()``.
    solver_options : dict
        Passed to ``problem.solve``; solvers are quiet unless ``verbose=True`` is given.
    accept_inaccurate : bool
        If False (default), cvxpy's ``optimal_inaccurate`` status raises
        :class:`~etmpc.errors.SolveError` (an inaccurate OSQP solution can violate
        ``|u| <= 1`` by ``1e-4``); if True it is accepted as a solution, provided
        it passes the ``bound_tol`` check (raise ``bound_tol`` as well to accept
        its constraint violations).
    bound_tol : float
        Tolerance on the constraints of a solution the solver marked optimal
        (default :data:`~etmpc.control.base.BOUND_TOL` ``= 1e-6``): after every
        solve :class:`LinearMPC` (and ``PWAMPC``) checks ``x_0 = x``, the input and state boxes and
        the terminal set, and a bound ``b`` exceeded by more than
        ``bound_tol * max(1, |b|)`` raises :class:`~etmpc.errors.SolveError` (status
        ``"constraint violation"``). Within the tolerance the solution is returned
        as the solver gave it (not clipped): ``|u|`` may exceed ``1`` by ``1e-6``.
        Clarabel stays below ``1e-9`` on the book's problems; SCS reaches ``2e-5``
        and is refused at the default.

    Examples
    --------
    >>> LinearMPCSettings(solver="OSQP", accept_inaccurate=True).accept_inaccurate
    True
    """

    solver: str = "CLARABEL"
    solver_options: dict = field(default_factory=dict)
    accept_inaccurate: bool = False
    bound_tol: float = BOUND_TOL

    def __post_init__(self) -> None:
        if not isinstance(self.solver, str):
            raise TypeError(f"solver must be a str (a cvxpy solver name), got {type(self.solver).__name__}")
        if self.solver.upper() not in cp.installed_solvers():
            raise ValueError(f"solver must be one of cvxpy's installed solvers {cp.installed_solvers()}, "
                             f"got {self.solver!r}")
        if not isinstance(self.solver_options, dict):
            raise TypeError(f"solver_options must be a dict, got {type(self.solver_options).__name__}")
        if not isinstance(self.accept_inaccurate, (bool, np.bool_)):
            raise TypeError(f"accept_inaccurate must be a bool, got {self.accept_inaccurate!r}")
        object.__setattr__(self, "bound_tol", positive_scalar("bound_tol", self.bound_tol))


def resolve_settings(cls: type, settings, solver: str, solver_options: dict | None):
    """``settings`` if given (then ``solver``/``solver_options`` must keep their defaults),
    else ``cls(solver, solver_options)``."""
    if settings is None:
        return cls(solver=solver, solver_options={} if solver_options is None else solver_options)
    if not isinstance(settings, cls):
        raise TypeError(f"settings must be a {cls.__name__}, got {type(settings).__name__}")
    if solver != cls.solver or solver_options:
        raise ValueError("give either settings or solver/solver_options, not both")
    return settings


def solve_cvxpy(problem: cp.Problem, variable: cp.Variable, settings: LinearMPCSettings, opts: dict, *,
                label: str, x: np.ndarray, k: int | None) -> tuple[str, float, int | None]:
    """Solve a cvxpy ``problem`` and return ``(status, seconds, iterations)``.

    cvxpy's warning "Solution may be inaccurate" is not passed on: the status
    says it, and an inaccurate solution is either refused or accepted on request.

    Raises
    ------
    SolveError
        If the solver raises, or the status is not ``optimal`` (``optimal_inaccurate``
        too unless ``settings.accept_inaccurate``), or ``variable`` has no value;
        the message names ``x``, ``k`` and the status.
    """
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():  # the status is handled below: refused, or accepted on request
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            problem.solve(solver=settings.solver, **opts)
    except cp.error.SolverError as exc:
        raise SolveError(f"{label} solver {settings.solver} failed at x = {np.round(x, 6).tolist()}, "
                         f"k = {k}: {exc}", x=x, k=k, status="exception") from exc
    elapsed = time.perf_counter() - t0
    status = str(problem.status)
    ok = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) if settings.accept_inaccurate else (cp.OPTIMAL,)
    if status not in ok or variable.value is None:
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            detail = " (the state is outside the feasible set X_N)"
        elif status == cp.OPTIMAL_INACCURATE:
            detail = f" from {settings.solver}, refused (settings.accept_inaccurate=False)"
        else:
            detail = f" from {settings.solver}"
        raise solve_error(label, x, k, status, detail)
    stats = problem.solver_stats
    iterations = None if stats is None or stats.num_iters is None else int(stats.num_iters)
    return status, elapsed, iterations


def _duals(constraints) -> np.ndarray | None:
    """cvxpy's dual values of ``constraints``, each flattened column-major (stage by stage)."""
    vals = [c.dual_value for c in constraints]
    if any(v is None for v in vals):
        return None
    return np.concatenate([np.asarray(v, dtype=float).reshape(-1, order="F") for v in vals])


class LinearModelMethods:
    """``step``, ``feedback`` and ``controller`` of a linear MPC with ``A``, ``B`` and ``solve``
    (shared by :class:`LinearMPC` and :class:`~etmpc.control.QPLinearMPC`)."""

    def _set_problem(self, A, B, Q, R, N, P, u_bounds, x_bounds, terminal_set) -> tuple[int, int]:
        """Validate and store the problem data common to both; return ``(n, m)``."""
        A, B, Q, R = lq_matrices(A, B, Q, R)
        n, m = B.shape
        P = np.zeros((n, n)) if P is None else as_matrix("P", P, (n, n))
        check_psd("P", P)
        self.N = positive_int("N", N)
        self.A, self.B, self.Q, self.R, self.P = A, B, Q, R, P
        self.n, self.m = n, m
        self.u_bounds, self.x_bounds, self.terminal_set = u_bounds, x_bounds, terminal_set
        self._u_box = box_bounds("u_bounds", u_bounds, m)
        self._x_box = box_bounds("x_bounds", x_bounds, n)
        return n, m

    def step(self, x, u) -> np.ndarray:
        """The model ``A x + B u`` (for :func:`~etmpc.control.rollout`)."""
        return self.A @ np.asarray(x, dtype=float) + self.B @ np.asarray(u, dtype=float)

    def feedback(self, x, k: int | None = None) -> np.ndarray:
        """The receding-horizon law ``kappa_N(x) = u*(0; x)``."""
        return self.solve(x, k=k).inputs[0]

    def controller(self, mode: Literal["sequence", "hold-first"] = "sequence") -> Controller:
        """Adapter for :func:`etmpc.simulate.simulate` (:func:`~etmpc.control.as_controller`).

        ``"sequence"``: the whole optimal sequence runs open loop and the error is
        measured against the predicted states (Algorithm 2).
        ``"hold-first"``: ``kappa_N(x(k_i))`` is held and ``e = x(k_i) - x(k)``, as in
        (2.6) and (2.35) of Section 2.5.
        """
        check_choice("mode", mode, ("sequence", "hold-first"))
        return as_controller(self, reference="solver", hold_first=mode == "hold-first")


class LinearMPC(LinearModelMethods):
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
        Box constraints (scalars broadcast); ``x_bounds`` holds for ``x_1..x_N``.
    terminal_set : (H, h) or QuadraticTerminalCost, optional
        ``X_f``: the polyhedron ``H x_N <= h``, or the ellipsoid ``x_N' P_f x_N <= level``
        of a :class:`~etmpc.control.QuadraticTerminalCost` ``V_f`` with ``terminal_level``.
    solver : str
        A cvxpy solver name (default ``"CLARABEL"``).
    solver_options : dict, optional
        Passed to ``problem.solve``; solvers are quiet unless ``verbose=True`` is given.
    terminal_level : float, optional
        The level of an ellipsoidal ``terminal_set`` (a parameter: :meth:`solve`
        may override it).
    settings : LinearMPCSettings, optional
        Solver, options and ``accept_inaccurate`` in one object (instead of
        ``solver``/``solver_options``).

    Attributes
    ----------
    A, B, Q, R, P : ndarray
        The validated matrices.
    N, n, m : int
    u_bounds, x_bounds, terminal_set : as given
    solver : str
    solver_options : dict
    settings : LinearMPCSettings
    problem : cvxpy.Problem
    constraint_layout : tuple of (name, start, stop)
        Where each constraint's multipliers sit in :attr:`Solution.lam_g`.

    Notes
    -----
    ``step``, ``feedback`` and ``controller`` come from :class:`LinearModelMethods`.

    Examples
    --------
    >>> mpc = LinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=1, P=[[1.0]])
    >>> round(float(mpc.solve([2.0]).inputs[0, 0]), 6)      # min x^2 + u^2 + (x + u)^2: u* = -x/2
    -1.0
    """

    def __init__(self, A, B, Q, R, N: int, P=None, u_bounds: tuple | None = None,
                 x_bounds: tuple | None = None, terminal_set=None, solver: str = "CLARABEL",
                 solver_options: dict | None = None, *, terminal_level: float | None = None,
                 settings: LinearMPCSettings | None = None) -> None:
        n, m = self._set_problem(A, B, Q, R, N, P, u_bounds, x_bounds, terminal_set)
        self.settings = resolve_settings(LinearMPCSettings, settings, solver, solver_options)
        self.solver, self.solver_options = self.settings.solver, self.settings.solver_options
        self._polytope, self._ellipsoid, self._level = None, None, None
        if isinstance(terminal_set, QuadraticTerminalCost):
            self._ellipsoid = as_matrix("terminal_set P", terminal_set.P, (n, n))
            if terminal_level is None:
                raise ValueError("terminal_level is required with an ellipsoidal terminal_set "
                                 "(x'Px <= level)")
            self._level = positive_scalar("terminal_level", terminal_level, allow_zero=True)
        elif terminal_set is not None:
            if callable(terminal_set):
                raise TypeError("terminal_set of LinearMPC must be (H, h) or a QuadraticTerminalCost; "
                                "a general callable s(x) <= level needs NonlinearMPC")
            self._polytope = polyhedron("terminal_set", terminal_set, n)
        if terminal_level is not None and self._ellipsoid is None:
            raise ValueError("terminal_level given without an ellipsoidal terminal_set "
                             "(a QuadraticTerminalCost)")
        self._build()

    def _build(self) -> None:
        n, m, N = self.n, self.m, self.N
        A, B, Q, R, P = self.A, self.B, self.Q, self.R, self.P
        self._x0 = cp.Parameter(n, name="x0")
        X = cp.Variable((n, N + 1), name="X")
        U = cp.Variable((m, N), name="U")
        cost = 0
        cons = []
        names = []
        self._init = X[:, 0] == self._x0  # initial condition; its multiplier gives dV/dx
        cons.append(self._init)
        names.append("initial")
        for i in range(N):
            cost += cp.quad_form(X[:, i], cp.psd_wrap(Q)) + cp.quad_form(U[:, i], cp.psd_wrap(R))
            cons.append(X[:, i + 1] == A @ X[:, i] + B @ U[:, i])  # dynamics
            names.append("dynamics")
        cost += cp.quad_form(X[:, N], cp.psd_wrap(P))  # terminal cost on x_N
        if self._u_box is not None:
            cons += [U >= self._u_box[0][:, None], U <= self._u_box[1][:, None]]
            names += ["u_lower", "u_upper"]
        if self._x_box is not None:
            cons += [X[:, 1:] >= self._x_box[0][:, None], X[:, 1:] <= self._x_box[1][:, None]]
            names += ["x_lower", "x_upper"]
        if self._polytope is not None:
            cons.append(self._polytope[0] @ X[:, N] <= self._polytope[1])
            names.append("terminal_set")
        if self._ellipsoid is not None:
            self._level_p = cp.Parameter(nonneg=True, name="terminal_level")
            cons.append(cp.quad_form(X[:, N], cp.psd_wrap(self._ellipsoid)) <= self._level_p)
            names.append("terminal_level")
        layout, start = [], 0
        for name, c in zip(names, cons):
            layout.append((name, start, start + c.size))
            start += c.size
        self.constraint_layout = tuple(layout)
        self._X, self._U = X, U
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():
            raise RuntimeError("internal error: the MPC problem is not DPP")

    def solve(self, x, *, k: int | None = None, terminal_level: float | None = None) -> Solution:
        """Solve the OCP (2.34) at the state ``x``.

        Parameters
        ----------
        x : (n,) array_like
            The measured state (finite).
        k : int, optional
            The current step (recorded in the solution and in error messages).
        terminal_level : float, optional
            Level of an ellipsoidal terminal set; default the constructor's.

        Returns
        -------
        Solution
            With ``gradient = dV_N^*/dx`` and ``lam_g``, cvxpy's dual values of
            the constraints in the order of :attr:`constraint_layout` (each
            flattened stage by stage).

        Raises
        ------
        ValueError, TypeError
            A bad ``x`` (shape, non-finite), ``k`` or ``terminal_level``.
        SolveError
            If the status is not optimal (infeasible, unbounded, solver error, and
            ``optimal_inaccurate`` unless ``settings.accept_inaccurate``), or the
            solution violates ``x_0 = x``, a bound or the terminal set by more than
            ``settings.bound_tol`` (status ``"constraint violation"``).
        """
        x = check_state(x, self.n)
        k = check_step(k)
        if self._ellipsoid is not None:
            self._level_p.value = self._level if terminal_level is None else \
                positive_scalar("terminal_level", terminal_level, allow_zero=True)
        elif terminal_level is not None:
            raise ValueError("terminal_level given but the MPC has no ellipsoidal terminal_set")
        self._x0.value = x
        opts = {"verbose": False, **self.solver_options}
        status, elapsed, iterations = solve_cvxpy(self.problem, self._U, self.settings, opts,
                                                  label="MPC", x=x, k=k)
        # cvxpy's multiplier y of "X0 == x0" enters the Lagrangian as y'(X0 - x0),
        # so dV/dx0 = -y ... verified against finite differences in tests/test_mpc.py.
        lam_g = _duals(self.problem.constraints)
        inputs, states = np.asarray(self._U.value).T.copy(), np.asarray(self._X.value).T.copy()
        ellipsoid = None if self._ellipsoid is None else (self._ellipsoid, float(self._level_p.value))
        check_feasible("MPC", x, k, status, inputs, states, tol=self.settings.bound_tol, iterations=iterations,
                       u_box=self._u_box, x_box=self._x_box, polytope=self._polytope, ellipsoid=ellipsoid)
        return Solution(
            inputs=inputs,
            states=states,
            cost=float(self.problem.value),
            status=status,
            iterations=iterations,
            solve_time=elapsed,
            k=k,
            lam_g=lam_g,
            gradient=None if lam_g is None else -lam_g[: self.n].copy(),
        )



def lyapunov_terminal_mpc(A, B, Q, R, N: int, u_max: float, **kwargs) -> LinearMPC:
    """MPC of an open-loop **stable** plant with ``|u_i| <= u_max`` and terminal cost ``x'P_f x``.

    ``A'P_f A - P_f = -Q``: ``P_f`` is the infinite-horizon cost of ``u = 0``, which
    makes ``V_N^*`` a global Lyapunov function of the input-constrained closed loop
    (the setting of [JM02] used in Section 2.5, and Chapter 1's illustration).
    Extra keyword arguments go to :class:`LinearMPC`.

    Raises
    ------
    ValueError
        If ``A`` is not Schur (then ``u = 0`` has no finite cost), or ``u_max <= 0``.

    Examples
    --------
    >>> mpc = lyapunov_terminal_mpc([[0.5]], [[1.0]], [[1.0]], [[1.0]], 3, 1.0)
    >>> round(float(mpc.P[0, 0]), 6)                          # 1 / (1 - 0.5^2)
    1.333333
    """
    u_max = positive_scalar("u_max", u_max)
    return LinearMPC(A, B, Q, R, N, P=dlyap(A, Q), u_bounds=(-u_max, u_max), **kwargs)
