"""Linear MPC as one QP, built once and re-solved with OSQP's or DAQP's own API.

The optimal control problem is that of :class:`~etmpc.control.LinearMPC`
(2.34), with a polyhedral terminal set:

.. math::

    V_N^*(x) = \\min \\sum_{i=0}^{N-1} (x_i^\\top Q x_i + u_i^\\top R u_i) + x_N^\\top P x_N
    \\quad \\text{s.t.}\\quad x_0 = x,\\; x_{i+1} = A x_i + B u_i,\\;
    u_i \\in \\mathbb U,\\; x_i \\in \\mathbb X\\ (i = 1..N),\\; H x_N \\le h.

:class:`QPLinearMPC` writes it once in the **sparse** (non-condensed) form
``min z' H z  s.t.  l <= C z <= u`` over ``z = (x_0, ..., x_N, u_0, ..., u_{N-1})``,
hands it to OSQP, and at each solve changes only the ``n`` entries of ``l`` and
``u`` that hold ``x_0 = x``. Why sparse and not condensed:

* nothing of the matrices depends on ``x``: the state enters only the bounds of
  the initial-condition rows, so OSQP factors its KKT matrix once (until it
  adapts ``rho``) and a solve is one vector update;
* the sparse form has ``O(N n (n + m))`` non-zeros, the condensed one a dense
  ``Nm x Nm`` Hessian and state constraints with ``A^i`` blocks, which are
  ill-conditioned for an unstable ``A`` and long horizons;
* the multiplier of ``x_0 = x`` is ``-dV_N^*/dx`` (as in :class:`LinearMPC`), and
  every constraint of :class:`LinearMPC` has its own rows, so :attr:`Solution.lam_g`
  can be returned in exactly :class:`LinearMPC`'s layout.

The ellipsoidal terminal set of :class:`LinearMPC` (``x_N' P_f x_N <= level``) is
a second-order-cone constraint, not a QP constraint: it is refused with a
``TypeError`` naming :class:`LinearMPC`.

The cvxpy path (:class:`LinearMPC`) stays the readable formulation and the
cross-check; ``tests/test_linear_qp.py`` checks that both give the same solution.

``backend="daqp"`` solves the **condensed** form instead (:meth:`QPLinearMPC.condensed`,
built once at construction) with DAQP, a dense dual active-set solver
(``pip install daqp``; an optional peer, pinned in ``requirements-bench.txt``).
There the state enters the linear cost term ``F x`` and the bounds of the state
and terminal rows; each solve updates those and re-solves from the previous
active set (DAQP's warm start). The predicted states, the multipliers of the
dynamics and of ``x_0 = x`` (hence the gradient) are recovered from the inputs
and DAQP's multipliers by precomputed linear maps (the stationarity conditions
of the sparse QP), so :class:`~etmpc.control.Solution` has the same layout for
both backends. The condensed form suits short horizons and stable or
moderately unstable ``A`` (its conditioning degrades with ``|A^N|``).

Speed (``benchmarks/linear_mpc.py``, a shared 2-core machine, so indicative;
``benchmarks/results/linear_mpc.json`` holds the latest run, DAQP included):
on Chapter 1's example (n = 2, N = 10) a solve takes about 85 us against 1.5 to
1.8 ms for :class:`LinearMPC` with Clarabel, and bare OSQP on the same QP about
70 us. ADMM's iteration count is problem dependent: 25 to 325 along the loops
measured with input bounds, but thousands (once 107 000) with a state box active
over most of the horizon of an unstable system (see :attr:`QPSettings.max_iter`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import osqp
import scipy.sparse as sp

from .._validation import check_choice, check_instance, positive_int, positive_scalar
from .base import BOUND_TOL, Solution, check_state, check_step, polyhedron, solve_error
from .costs import QuadraticTerminalCost
from .linear import LinearModelMethods

__all__ = ["CondensedQP", "QPData", "QPLinearMPC", "QPSettings"]

#: The QP solvers of :class:`QPLinearMPC` (its ``backend``).
BACKENDS = ("osqp", "daqp")

#: DAQP's exit flags (``daqp.h``) and the status strings of :class:`QPLinearMPC` for them.
DAQP_STATUS = {2: "soft optimal", 1: "optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
               -4: "iteration limit", -5: "nonconvex", -6: "overdetermined initial active set"}

_DAQP_PIP = "pip install daqp==0.11.0 (pinned in requirements-bench.txt)"


def _import_daqp():
    """The ``daqp`` module, or ``ImportError`` naming the pip line."""
    try:
        import daqp
    except ImportError as exc:
        raise ImportError(f"backend='daqp' needs the daqp package, which is not installed: {_DAQP_PIP}") from exc
    return daqp

_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_INACCURATE = osqp.SolverStatus.OSQP_SOLVED_INACCURATE
_INFEASIBLE = (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE, osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)


@dataclass(frozen=True)
class QPSettings:
    """Solver settings of :class:`QPLinearMPC` (OSQP's, and DAQP's for ``backend="daqp"``).

    The defaults are tight (``eps_abs = eps_rel = 1e-8``, polishing on) so that
    the solution agrees with :class:`~etmpc.control.LinearMPC`'s Clarabel solve.
    All fields but ``warm_start``, ``bound_tol``, ``max_state``, ``max_condition``, ``kkt_tol`` and
    ``daqp_options`` are OSQP's: with
    ``backend="daqp"`` they must stay at their defaults (:class:`QPLinearMPC`
    raises ``ValueError`` otherwise, rather than ignore them).

    Attributes
    ----------
    eps_abs, eps_rel : float
        OSQP's absolute and relative tolerances (> 0).
    polishing : bool
        OSQP's solution polishing (a solve on the detected active set).
    polish_refine_iter : int
        Iterative-refinement steps of the polished solution (OSQP's default is 3;
        10 removes the ``1e-8`` dynamics residual that OSQP's regularisation
        ``delta`` leaves, which an unstable ``A`` amplifies into a cost error of
        ``1e-6`` relative; measured on the random systems of ``tests/test_linear_qp.py``).
    max_iter : int
        ADMM iteration limit; reaching it raises :class:`~etmpc.errors.SolveError`.
        The default is high because ADMM's tail can be long: with a state box
        active over most of the horizon of an unstable system (a random system of
        ``tests/test_linear_qp.py``, n = 4, N = 12) OSQP needed 5 000 to 107 000
        iterations (10 to 200 ms) where Clarabel needs 8; with input bounds and a
        terminal set, 50 to 275.
    warm_start : bool
        If True (default), each solve starts from the previous solve's primal and
        dual iterate (OSQP's ``warm_starting``) or active set (DAQP); if False,
        from zero (OSQP) or from the empty active set (DAQP).
    accept_inaccurate : bool
        If False (default), OSQP's ``solved inaccurate`` raises
        :class:`~etmpc.errors.SolveError`; if True it is accepted.
    osqp_options : dict
        Further OSQP settings passed to ``OSQP.setup`` (e.g. ``{"verbose": True}``,
        ``{"adaptive_rho": False}``); they override the fields above.
    daqp_options : dict
        DAQP settings (``backend="daqp"`` only), e.g. ``{"primal_tol": 1e-8}``,
        ``{"iter_limit": 100}``: the keys of ``daqp.Model().settings``; DAQP's
        defaults otherwise.
    bound_tol : float
        Tolerance on the constraints of every solution (both backends; default
        :data:`~etmpc.control.base.BOUND_TOL` ``= 1e-6``): ``x_0 = x``, the input and
        state boxes and the terminal set are checked after each solve, and a bound
        ``b`` exceeded by more than ``bound_tol * max(1, |b|)`` raises
        :class:`~etmpc.errors.SolveError` (status ``"constraint violation"``). Within
        it the solution is returned unclipped. The ``x_0 = x`` check is what stops a
        solve whose data update failed from returning the previous state's solution.
    max_state : float
        Largest ``|x_i|`` that :meth:`QPLinearMPC.solve` accepts (default ``1e15``;
        ``ValueError`` beyond it). OSQP treats bounds beyond ``1e30`` as infinite
        and refuses its data update, so a state of ``1e31`` used to leave the
        previous solution in place; ``1e15`` leaves room for the growth ``|A^N|``.
    max_condition : float
        ``backend="daqp"`` only: the largest condition number of the condensed
        Hessian accepted at construction (default ``1e10``). DAQP works on the
        dense Hessian, and beyond about ``1e12`` it returns "optimal" for wrong
        inputs (``A = [[1.3, 0.1], [0, 1.2]]``, ``N = 60``: ``8e13``, cost 1649
        instead of 3.73); use ``backend="osqp"`` or a shorter horizon instead.
    kkt_tol : float
        ``backend="daqp"`` only: the largest relative KKT residual accepted from an
        "optimal" DAQP solve (default ``1e-6``). The residual is the stationarity
        ``P z + C' y`` of the *sparse* QP at the recovered solution (states and all
        multipliers), relative to ``|P| |z| + |C'| |y|``: ``1e-13`` on well-conditioned
        problems, ``1e-8`` at a condensed condition number of ``2e9``, ``5e-3`` at ``8e13``.
        Beyond it :class:`~etmpc.errors.SolveError` (status ``"KKT residual"``).

    Examples
    --------
    >>> QPSettings(eps_abs=1e-6).eps_rel
    1e-08
    """

    eps_abs: float = 1e-8
    eps_rel: float = 1e-8
    polishing: bool = True
    polish_refine_iter: int = 10
    max_iter: int = 200_000
    warm_start: bool = True
    accept_inaccurate: bool = False
    osqp_options: dict = field(default_factory=dict)
    daqp_options: dict = field(default_factory=dict)
    bound_tol: float = BOUND_TOL
    max_state: float = 1e15
    max_condition: float = 1e10
    kkt_tol: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel", "bound_tol", "max_state", "max_condition", "kkt_tol"):
            object.__setattr__(self, name, positive_scalar(name, getattr(self, name)))
        for name in ("max_iter", "polish_refine_iter"):
            object.__setattr__(self, name, positive_int(name, getattr(self, name)))
        for name in ("polishing", "warm_start", "accept_inaccurate"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")
        for name in ("osqp_options", "daqp_options"):
            if not isinstance(getattr(self, name), dict):
                raise TypeError(f"{name} must be a dict, got {type(getattr(self, name)).__name__}")

    def osqp_only_changed(self) -> tuple[str, ...]:
        """The OSQP-only fields that differ from their defaults (refused with ``backend="daqp"``)."""
        default = QPSettings()
        names = ("eps_abs", "eps_rel", "polishing", "polish_refine_iter", "max_iter", "accept_inaccurate",
                 "osqp_options")
        return tuple(n for n in names if getattr(self, n) != getattr(default, n))

    def osqp_kwargs(self) -> dict:
        """The keyword arguments of ``OSQP.setup`` (quiet unless ``osqp_options`` says otherwise)."""
        return {"verbose": False, "eps_abs": self.eps_abs, "eps_rel": self.eps_rel,
                "polishing": bool(self.polishing),
                "polish_refine_iter": self.polish_refine_iter, "max_iter": self.max_iter,
                "warm_starting": bool(self.warm_start), **self.osqp_options}


@dataclass(frozen=True)
class QPData:
    """The QP ``min 0.5 z' P z  s.t.  l <= C z <= u`` of :class:`QPLinearMPC` (OSQP's form, ``q = 0``).

    ``z = (x_0, ..., x_N, u_0, ..., u_{N-1})``; rows ``0..n-1`` of ``C`` are
    ``x_0 = x``, and ``l``, ``u`` hold zeros there (:meth:`bounds` fills in ``x``).

    Attributes
    ----------
    P : scipy.sparse.csc_matrix
        ``2 blkdiag(Q, ..., Q, P, R, ..., R)``, upper triangle only (as OSQP takes it).
    q : ndarray
        Zeros.
    C : scipy.sparse.csc_matrix
        Rows in the order of :attr:`QPLinearMPC.constraint_layout` (input and
        state boxes as one row each, ``l <= z <= u``).
    l, u : ndarray
        Bounds for ``x = 0`` (infinite entries are ``-inf``/``inf``).
    n : int
        State dimension (the first ``n`` rows are the initial condition).
    """

    P: sp.csc_matrix
    q: np.ndarray
    C: sp.csc_matrix
    l: np.ndarray
    u: np.ndarray
    n: int

    def bounds(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(l, u)`` with ``x_0 = x`` (copies)."""
        l, u = self.l.copy(), self.u.copy()
        l[: self.n] = x
        u[: self.n] = x
        return l, u


@dataclass(frozen=True)
class CondensedQP:
    """The same OCP condensed onto ``U = (u_0, ..., u_{N-1})`` (the states eliminated).

    With ``X = (x_1, ..., x_N) = Phi x + Gamma U``, the cost is
    ``0.5 U' H U + (F x)' U + x' Y x`` and the constraints are
    ``u_lower <= U <= u_upper`` (simple bounds) and
    ``g_lower + E x <= G U <= g_upper + E x`` (the state box on ``x_1..x_N``, then
    the terminal set ``H_f x_N <= h``). Not used by :class:`QPLinearMPC` (see the
    module docstring for why); for dense active-set solvers such as DAQP and for
    cross-checks.

    Attributes
    ----------
    H : (Nm, Nm) ndarray
        ``2 (Gamma' Qbar Gamma + Rbar)``, ``Qbar = blkdiag(Q, ..., Q, P)``, ``Rbar = blkdiag(R, ..., R)``.
    F : (Nm, n) ndarray
        ``2 Gamma' Qbar Phi``.
    Y : (n, n) ndarray
        ``Q + Phi' Qbar Phi`` (the cost that does not depend on ``U``).
    u_lower, u_upper : (Nm,) ndarray or None
        The input box over the horizon (``None`` without ``u_bounds``).
    G, E : ndarray
        ``(rows, Nm)`` and ``(rows, n)``; zero rows without state box and terminal set.
    g_lower, g_upper : (rows,) ndarray
    """

    H: np.ndarray
    F: np.ndarray
    Y: np.ndarray
    u_lower: np.ndarray | None
    u_upper: np.ndarray | None
    G: np.ndarray
    E: np.ndarray
    g_lower: np.ndarray
    g_upper: np.ndarray

    def at(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(f, lower, upper, constant)`` at the state ``x``: ``f = F x``, the bounds of ``G U``, ``x' Y x``."""
        x = np.asarray(x, dtype=float)
        Ex = self.E @ x
        return self.F @ x, self.g_lower + Ex, self.g_upper + Ex, float(x @ self.Y @ x)


def _matvec_form(M) -> np.ndarray | sp.csr_matrix:
    """``M`` as a dense array if small (a dense product is faster than scipy's below ~20 000 entries), else CSR."""
    return M.toarray() if M.shape[0] * M.shape[1] <= 20_000 else sp.csr_matrix(M)


class QPLinearMPC(LinearModelMethods):
    """Linear MPC of (2.34) as one QP solved by OSQP or DAQP, warm-started (the fast path of :class:`LinearMPC`).

    Same problem, interface and :class:`~etmpc.control.Solution` as
    :class:`~etmpc.control.LinearMPC`; the QP is built once (see the module
    docstring for the formulation). With OSQP (sparse QP) each :meth:`solve`
    changes only the bounds of ``x_0 = x``; with DAQP (condensed QP) the linear
    cost term and the bounds of the state and terminal rows.

    Parameters
    ----------
    A, B : array_like
        Model ``x+ = Ax + Bu``.
    Q, R : array_like
        Stage weights (symmetric PSD; the QP must stay convex, which PSD gives).
    N : int
        Horizon.
    P : array_like, optional
        Terminal weight on ``x_N`` (zero if omitted).
    u_bounds, x_bounds : (lower, upper), optional
        Box constraints (scalars broadcast, infinite ends allowed); ``x_bounds``
        holds for ``x_1..x_N``.
    terminal_set : (H, h), optional
        The polyhedron ``H x_N <= h``. An ellipsoidal set (a
        :class:`~etmpc.control.QuadraticTerminalCost`) is a cone constraint and
        raises ``TypeError``: use :class:`LinearMPC` for it.
    settings : QPSettings, optional
        Solver settings (default :class:`QPSettings()`: OSQP tolerances ``1e-8``,
        polishing, warm start, quiet; DAQP's own defaults).
    backend : {"osqp", "daqp"}
        ``"osqp"`` (default): the sparse QP, ADMM (OSQP). ``"daqp"``: the
        condensed QP, dual active set (DAQP; ``pip install daqp``).

    Attributes
    ----------
    A, B, Q, R, P : ndarray
    N, n, m : int
    u_bounds, x_bounds, terminal_set : as given
    settings : QPSettings
    backend : str
    qp : QPData
        The sparse QP (handed to OSQP; for a bare-OSQP comparison).
    condensed_qp : CondensedQP or None
        The condensed QP handed to DAQP (``backend="daqp"``; ``None`` for OSQP).
    constraint_layout : tuple of (name, start, stop)
        Where each constraint's multipliers sit in :attr:`Solution.lam_g`: the
        same names, order and sizes as :attr:`LinearMPC.constraint_layout`.
    solver : osqp.OSQP or daqp.Model
        The solver object (set up once).

    Examples
    --------
    >>> mpc = QPLinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=1, P=[[1.0]])
    >>> round(float(mpc.solve([2.0]).inputs[0, 0]), 6)      # min x^2 + u^2 + (x + u)^2: u* = -x/2
    -1.0

    Raises
    ------
    ValueError
        An unknown ``backend``, or OSQP-only settings changed with ``backend="daqp"``
        (or ``daqp_options`` with ``"osqp"``, or an unknown DAQP setting); with
        ``backend="daqp"``, a condensed Hessian whose condition number exceeds
        ``settings.max_condition`` (the message gives it; use ``backend="osqp"``).
    ImportError
        ``backend="daqp"`` without the ``daqp`` package (the message has the pip line).
    """

    def __init__(self, A, B, Q, R, N: int, P=None, u_bounds: tuple | None = None,
                 x_bounds: tuple | None = None, terminal_set=None, *,
                 settings: QPSettings | None = None, backend: str = "osqp") -> None:
        n, m = self._set_problem(A, B, Q, R, N, P, u_bounds, x_bounds, terminal_set)
        N = self.N
        self.settings = QPSettings() if settings is None else check_instance("settings", settings, QPSettings)
        self.backend = check_choice("backend", backend, BACKENDS)
        daqp = _import_daqp() if backend == "daqp" else None
        if backend == "daqp" and self.settings.osqp_only_changed():
            raise ValueError(f"settings {', '.join(self.settings.osqp_only_changed())} are OSQP settings, "
                             "unused by backend='daqp': leave them at their defaults and set DAQP's "
                             "through settings.daqp_options")
        if backend == "osqp" and self.settings.daqp_options:
            raise ValueError("settings.daqp_options are DAQP settings, unused by backend='osqp': "
                             "pass backend='daqp' or set OSQP's through settings.osqp_options")
        self._polytope = None
        if isinstance(terminal_set, QuadraticTerminalCost):
            raise TypeError("terminal_set of QPLinearMPC must be a polyhedron (H, h): the ellipsoid "
                            "x'P_f x <= level of a QuadraticTerminalCost is a second-order-cone "
                            "constraint, not a QP; use LinearMPC (cvxpy) for it")
        if terminal_set is not None:
            if callable(terminal_set):
                raise TypeError("terminal_set of QPLinearMPC must be (H, h); a general callable "
                                "s(x) <= level needs NonlinearMPC")
            self._polytope = polyhedron("terminal_set", terminal_set, n)
        self._max_state_sq = self.settings.max_state ** 2
        self._daqp_reset = True
        self._build()
        self.condensed_qp = None
        if daqp is None:
            self.solver = osqp.OSQP()
            self.solver.setup(self.qp.P, self.qp.q, self.qp.C, self._l, self._u, **self.settings.osqp_kwargs())
        else:
            self._build_daqp(daqp)

    @classmethod
    def from_linear_mpc(cls, mpc, *, settings: QPSettings | None = None, backend: str = "osqp") -> "QPLinearMPC":
        """The fast path of a :class:`~etmpc.control.LinearMPC`: the same matrices, bounds and terminal set.

        Raises
        ------
        TypeError
            If ``mpc`` is not a ``LinearMPC``, or its terminal set is an ellipsoid
            (a cone constraint; keep ``LinearMPC`` for it).
        """
        from .linear import LinearMPC  # lazy: this module does not need cvxpy otherwise

        check_instance("mpc", mpc, LinearMPC)
        return cls(mpc.A, mpc.B, mpc.Q, mpc.R, mpc.N, P=mpc.P, u_bounds=mpc.u_bounds,
                   x_bounds=mpc.x_bounds, terminal_set=mpc.terminal_set, settings=settings, backend=backend)

    # ------------------------------------------------------------------ build

    def _build(self) -> None:
        n, m, N = self.n, self.m, self.N
        nx, nu = n * (N + 1), m * N
        eye_N = sp.identity(N, format="csc")
        hess = 2.0 * sp.block_diag([sp.kron(eye_N, self.Q), self.P, sp.kron(eye_N, self.R)], format="csc")
        # rows 0..n-1: x_0 = x; rows n(i+1)..: x_{i+1} - A x_i - B u_i = 0 (signs as in LinearMPC)
        cx = sp.kron(sp.identity(N + 1), sp.identity(n)) - sp.kron(sp.eye(N + 1, k=-1), self.A)
        cu = sp.vstack([sp.csc_matrix((n, nu)), -sp.kron(eye_N, self.B)])
        blocks, lows, ups = [sp.hstack([cx, cu])], [np.zeros(nx)], [np.zeros(nx)]
        names, sizes = ["initial"] + ["dynamics"] * N, [n] * (N + 1)
        self._split = []  # (name_lower, name_upper, row slice) of the two-sided box rows
        row = nx
        if self._u_box is not None:
            blocks.append(sp.hstack([sp.csc_matrix((nu, nx)), sp.identity(nu)]))
            lows.append(np.tile(self._u_box[0], N))
            ups.append(np.tile(self._u_box[1], N))
            names += ["u_lower", "u_upper"]
            sizes += [nu, nu]
            self._split.append(slice(row, row + nu))
            row += nu
        if self._x_box is not None:
            blocks.append(sp.hstack([sp.csc_matrix((n * N, n)), sp.identity(n * N), sp.csc_matrix((n * N, nu))]))
            lows.append(np.tile(self._x_box[0], N))
            ups.append(np.tile(self._x_box[1], N))
            names += ["x_lower", "x_upper"]
            sizes += [n * N, n * N]
            self._split.append(slice(row, row + n * N))
            row += n * N
        self._terminal_rows = None
        if self._polytope is not None:
            H, h = self._polytope
            blocks.append(sp.hstack([sp.csc_matrix((H.shape[0], n * N)), sp.csc_matrix(H),
                                     sp.csc_matrix((H.shape[0], nu))]))
            lows.append(np.full(h.size, -np.inf))
            ups.append(h.copy())
            names.append("terminal_set")
            sizes.append(h.size)
            self._terminal_rows = slice(row, row + h.size)
        layout, start = [], 0
        for name, size in zip(names, sizes):
            layout.append((name, start, start + size))
            start += size
        self.constraint_layout = tuple(layout)
        self.qp = QPData(P=sp.triu(hess, format="csc"), q=np.zeros(nx + nu),
                         C=sp.vstack(blocks, format="csc"), l=np.concatenate(lows), u=np.concatenate(ups), n=n)
        self._l, self._u = self.qp.l.copy(), self.qp.u.copy()
        self._nx = nx
        # _lam_g as one gather: lam_g[nx:] = max(sign * y[rows], 0) (box rows twice: lower, upper side)
        rows, signs = [], []
        for r in self._split:
            idx = np.arange(r.start, r.stop)
            rows += [idx, idx]
            signs += [-np.ones(idx.size), np.ones(idx.size)]
        if self._terminal_rows is not None:
            idx = np.arange(self._terminal_rows.start, self._terminal_rows.stop)
            rows.append(idx)
            signs.append(np.ones(idx.size))
        self._ineq_rows = np.concatenate(rows).astype(np.intp) if rows else np.zeros(0, dtype=np.intp)
        # the feasibility check after every solve (settings.bound_tol): l <= C z <= u, row by row
        self._feas_C = _matvec_form(self.qp.C)
        finite = lambda b: np.where(np.isfinite(b), np.abs(b), 0.0)  # noqa: E731
        self._feas_inv_scale = 1.0 / np.maximum.reduce([np.ones(self.qp.l.size), finite(self.qp.l), finite(self.qp.u)])
        self._ineq_signs = np.concatenate(signs) if signs else np.zeros(0)

    def _build_daqp(self, daqp) -> None:
        """Condense once and set up DAQP; precompute the maps from ``(x, U, lam)`` to the rest of the solution.

        DAQP's variables are ``U``; its constraints are the input box as simple
        bounds (first), then the rows ``G U`` of :class:`CondensedQP` (state box,
        terminal set), in the order of the sparse QP's inequality rows, so DAQP's
        multipliers ``lam`` (``> 0`` at an upper bound, ``< 0`` at a lower one)
        are OSQP's ``y`` on those rows. The predicted states are
        ``(x, Phi x + Gamma U)``. The multipliers ``y_eq`` of ``x_0 = x`` and of
        the dynamics follow from the stationarity of the sparse QP's Lagrangian in
        the states, ``P_xx X + C_eq' y_eq + C_in,x' y_in = 0``, with ``C_eq`` (the
        initial-condition and dynamics rows in the states) square and invertible.
        Both maps are linear in ``(x, U, lam_s)``, ``lam_s`` the multipliers of the
        rows that involve the states (not the input box): one matrix ``_daqp_map``.
        """
        cq = self.condensed_qp = self.condensed()
        self._check_condition(cq.H)
        n, m, N, nx = self.n, self.m, self.N, self._nx
        nu = N * m
        if cq.u_lower is None:  # no simple bounds: all of bupper/blower are the rows G U
            ub0, lb0, Ex = cq.g_upper, cq.g_lower, cq.E
        else:
            ub0, lb0 = np.concatenate([cq.u_upper, cq.g_upper]), np.concatenate([cq.u_lower, cq.g_lower])
            Ex = np.vstack([np.zeros((nu, n)), cq.E])
        self._daqp_bounds = (ub0, lb0, Ex)
        self._daqp_upper, self._daqp_lower = ub0.copy(), lb0.copy()
        self._daqp_cold = np.zeros(ub0.size, dtype=np.intc)
        n_in = ub0.size  # = inequality rows of the sparse QP
        Phi, Gamma = self._prediction_matrices()  # X_full = Sx x + Su U
        Sx, Su = np.vstack([np.eye(n), Phi]), np.vstack([np.zeros((n, nu)), Gamma])
        # y_eq = -C_eq,x'^{-1} (P_xx X_full + C_in,x' y_in)
        C = self.qp.C.tocsr()
        Ceq_x = C[:nx, :nx].toarray()
        Cin_x = C[nx:, :nx].toarray()
        Pxx = self.qp.P[:nx, :nx].toarray()
        Pxx = Pxx + np.triu(Pxx, 1).T  # qp.P holds the upper triangle
        K = -np.linalg.inv(Ceq_x.T)
        KP = K @ Pxx
        first = 0 if cq.u_lower is None else nu  # lam[first:]: the state and terminal rows
        self._daqp_first = first
        top = np.hstack([Sx, Su, np.zeros((nx, n_in - first))])
        bottom = np.hstack([KP @ Sx, KP @ Su, K @ Cin_x[first:].T])
        self._daqp_map = np.vstack([top, bottom])
        self._daqp_Y = cq.Y
        # the sparse QP's stationarity P z + C' y = 0, checked after every DAQP solve
        kkt = sp.hstack([self.qp.P + sp.triu(self.qp.P, 1).T, self.qp.C.T])
        self._kkt_M, self._kkt_absM = _matvec_form(kkt), _matvec_form(abs(kkt))
        known = set(daqp.Model().settings)
        unknown = sorted(set(self.settings.daqp_options) - known)
        if unknown:
            raise ValueError(f"settings.daqp_options has unknown DAQP settings {unknown}; "
                             f"known: {sorted(known)}")
        f0 = np.zeros(nu)
        self.solver = daqp.Model()
        self.solver.settings = dict(self.settings.daqp_options)
        flag, _ = self.solver.setup(cq.H, f0, cq.G, self._daqp_upper, self._daqp_lower, self._daqp_cold.copy())
        if flag < 0:  # pragma: no cover - H is positive definite for a valid problem
            raise ValueError(f"DAQP setup failed (exit flag {flag}): is the condensed Hessian positive definite?")
        self._daqp_reset = True  # the next solve starts from the empty active set

    def _check_condition(self, H: np.ndarray) -> None:
        """``ValueError`` if the condensed Hessian is too ill-conditioned for DAQP (``settings.max_condition``)."""
        eig = np.linalg.eigvalsh(H)
        cond = math.inf if eig[0] <= 0 else float(eig[-1] / eig[0])
        if cond > self.settings.max_condition:
            raise ValueError(
                f"backend='daqp': the condensed Hessian has condition number {cond:.2e} > "
                f"settings.max_condition = {self.settings.max_condition:.1e} (it grows with |A^N|; "
                f"here N = {self.N}, spectral radius of A {float(np.max(np.abs(np.linalg.eigvals(self.A)))):.3g}), "
                "so DAQP's 'optimal' would not be reliable; use backend='osqp' (the sparse QP) or a shorter "
                "horizon N")

    def _prediction_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, Gamma)`` with ``(x_1, ..., x_N) = Phi x_0 + Gamma U`` (the model rolled out)."""
        A, B, N, n, m = self.A, self.B, self.N, self.n, self.m
        powers = [np.eye(n)]
        for _ in range(N):
            powers.append(A @ powers[-1])
        Gamma = np.zeros((N * n, N * m))
        for i in range(N):
            for j in range(i + 1):
                Gamma[i * n:(i + 1) * n, j * m:(j + 1) * m] = powers[i - j] @ B
        return np.vstack(powers[1:]), Gamma

    def condensed(self) -> CondensedQP:
        """The OCP condensed onto the inputs (:class:`CondensedQP`), built from the same data.

        Examples
        --------
        >>> cq = QPLinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=1, P=[[1.0]]).condensed()
        >>> cq.H.tolist(), cq.F.tolist(), cq.Y.tolist()    # (x + u)^2 + u^2 + x^2
        ([[4.0]], [[2.0]], [[2.0]])
        """
        N, n, m = self.N, self.n, self.m
        Phi, Gamma = self._prediction_matrices()
        Qbar = np.kron(np.eye(N), self.Q)
        Qbar[-n:, -n:] = self.P
        Rbar = np.kron(np.eye(N), self.R)
        H = 2.0 * (Gamma.T @ Qbar @ Gamma + Rbar)
        G, E, lo, hi = [np.zeros((0, N * m))], [np.zeros((0, n))], [np.zeros(0)], [np.zeros(0)]
        if self._x_box is not None:
            G.append(Gamma)
            E.append(-Phi)
            lo.append(np.tile(self._x_box[0], N))
            hi.append(np.tile(self._x_box[1], N))
        if self._polytope is not None:
            Hf, h = self._polytope
            G.append(Hf @ Gamma[-n:])
            E.append(-Hf @ Phi[-n:])
            lo.append(np.full(h.size, -np.inf))
            hi.append(h)
        return CondensedQP(H=(H + H.T) / 2, F=2.0 * Gamma.T @ Qbar @ Phi, Y=self.Q + Phi.T @ Qbar @ Phi,
                           u_lower=None if self._u_box is None else np.tile(self._u_box[0], N),
                           u_upper=None if self._u_box is None else np.tile(self._u_box[1], N),
                           G=np.vstack(G), E=np.vstack(E), g_lower=np.concatenate(lo), g_upper=np.concatenate(hi))

    # ------------------------------------------------------------------ solve

    def _lam_g(self, y: np.ndarray) -> np.ndarray:
        """OSQP's ``y`` in :attr:`constraint_layout`: each box row's ``y`` split into the
        (non-negative) multipliers of its lower (``max(-y, 0)``) and upper (``max(y, 0)``) side."""
        nx = self._nx
        out = np.empty(nx + self._ineq_rows.size)
        out[:nx] = y[:nx]
        np.maximum(y[self._ineq_rows] * self._ineq_signs, 0.0, out=out[nx:])
        return out

    def solve(self, x, *, k: int | None = None) -> Solution:
        """Solve the OCP (2.34) at the state ``x`` (warm-started from the previous solve).

        Parameters
        ----------
        x : (n,) array_like
            The measured state (finite).
        k : int, optional
            The current step (recorded in the solution and in error messages).

        Returns
        -------
        Solution
            ``status`` is OSQP's (``"solved"``) or DAQP's (``"optimal"``; the
            names of DAQP's exit flags are in ``linear_qp.DAQP_STATUS``);
            ``cost`` is ``V_N^*(x)`` (OSQP's objective at the polished solution;
            DAQP's plus ``x' Y x``); ``gradient = dV_N^*/dx`` is minus
            the multiplier of ``x_0 = x``; ``lam_g`` is in the layout of
            :attr:`constraint_layout`, which is :class:`LinearMPC`'s (equality
            multipliers with cvxpy's sign, inequality multipliers ``>= 0``);
            ``solve_time`` is the wall-clock time of the data update and the
            solve; ``iterations`` OSQP's ADMM iterations or DAQP's active-set
            iterations.

        Raises
        ------
        ValueError, TypeError
            A bad ``x`` (shape, non-finite, or ``|x_i| > settings.max_state``) or ``k``.
        SolveError
            If the solution violates ``x_0 = x``, a bound or the terminal set by more
            than ``settings.bound_tol`` (status ``"constraint violation"``: e.g. a
            refused OSQP data update, which would otherwise leave the previous
            state's solution); with DAQP, if the KKT residual exceeds
            ``settings.kkt_tol`` (status ``"KKT residual"``); if OSQP's status
            is not ``solved`` (primal infeasible: ``x`` is outside ``X_N``;
            maximum iterations; ``solved inaccurate`` unless
            ``settings.accept_inaccurate``), or DAQP's exit flag is not 1
            (``optimal``; ``infeasible``: ``x`` is outside ``X_N``; ``iteration
            limit``, ...). The next solve after a failure starts cold.
        """
        if not (type(x) is np.ndarray and x.dtype.char == "d" and x.shape == (self.n,)
                and x @ x <= self._max_state_sq):  # the fast check of an (n,) float array; else validate
            x = self._check_scale(check_state(x, self.n))
        k = check_step(k)
        if self.backend == "daqp":
            return self._solve_daqp(x, k)
        n = self.n
        self._l[:n] = x
        self._u[:n] = x
        t0 = time.perf_counter()
        self.solver.update(l=self._l, u=self._u)
        res = self.solver.solve(raise_error=False)
        elapsed = time.perf_counter() - t0
        info = res.info
        ok = info.status_val == _SOLVED or (self.settings.accept_inaccurate and info.status_val == _INACCURATE)
        if not ok:
            x = x.copy()
            if info.status_val in _INFEASIBLE:
                detail = " (the state is outside the feasible set X_N)"
            elif info.status_val == _INACCURATE:
                detail = " from OSQP, refused (settings.accept_inaccurate=False)"
            else:
                detail = " from OSQP"
            raise solve_error("MPC (OSQP)", x, k, str(info.status), detail, iterations=int(info.iter))
        z, y = res.x, res.y
        self._check_feasible("MPC (OSQP)", x, k, str(info.status), z, int(info.iter))
        return Solution(
            inputs=z[self._nx:].reshape(self.N, self.m).copy(),
            states=z[: self._nx].reshape(self.N + 1, n).copy(),
            cost=float(info.obj_val),
            status=str(info.status),
            iterations=int(info.iter),
            solve_time=elapsed,
            k=k,
            lam_g=self._lam_g(y),
            gradient=-y[:n].copy(),
        )

    def _check_scale(self, x: np.ndarray) -> np.ndarray:
        """``x`` if ``|x_i| <= settings.max_state``, else ``ValueError`` naming ``x`` and the limit."""
        big = float(np.max(np.abs(x), initial=0.0))
        if big > self.settings.max_state:
            raise ValueError(
                f"x = {np.array2string(x, precision=3)} has |x_i| up to {big:.3g} > settings.max_state = "
                f"{self.settings.max_state:.1e}: at this scale the QP is not meaningful in double precision "
                "(OSQP treats bounds beyond 1e30 as infinite and refuses the update); rescale the model, or "
                "raise QPSettings(max_state=...) if such states are real")
        return x

    def _check_feasible(self, label: str, x, k, status: str, z: np.ndarray, iterations: int) -> None:
        """``SolveError`` unless ``l <= C z <= u`` within ``settings.bound_tol`` (``x_0 = x`` included).

        Every row of the sparse QP is checked in one product: the initial condition
        (relative to ``max(1, |x|_inf)``), the dynamics, the boxes and the
        terminal set (relative to ``max(1, |lower|, |upper|)`` of the row), as
        :func:`~etmpc.control.base.check_feasible` does for :class:`LinearMPC`.
        """
        l, u, n = self._l, self._u, self.n
        cz = self._feas_C @ z
        inv = self._feas_inv_scale
        inv[:n] = 1.0 / max(1.0, float(np.abs(x).max()))
        rel = np.maximum(l - cz, cz - u)
        rel *= inv
        worst = float(rel.max())
        if not worst <= self.settings.bound_tol:  # NaN included
            worst = worst if math.isfinite(worst) else math.inf
            self._daqp_reset = True  # the next DAQP solve starts cold
            row = int(np.argmax(rel)) if math.isfinite(worst) else 0
            where = "a finite solution (the solver returned NaN or inf)" if not math.isfinite(worst) else \
                self._row_name(row, cz[row] < l[row])
            raise solve_error(
                label, np.array(x, dtype=float), k, "constraint violation",
                f": the solver reported '{status}' but {where} is violated by {worst:.3g} (relative to the "
                f"bound's scale) > settings.bound_tol = {self.settings.bound_tol:.3g}; tighten the solver's "
                "tolerances or raise bound_tol", iterations=iterations)

    def _row_name(self, row: int, lower: bool) -> str:
        """The constraint of row ``row`` of :attr:`qp` ``.C``, in :attr:`constraint_layout`'s words."""
        n, m, nx = self.n, self.m, self._nx
        if row < n:
            return f"x_0 = x (entry {row})"
        if row < nx:
            return f"dynamics[j={row // n - 1}, {row % n}]"
        for box in self._split:
            if box.start <= row < box.stop:
                q = row - box.start
                name, size, first = ("u", m, 0) if box.stop - box.start == m * self.N and \
                    self._u_box is not None and box.start == nx else ("x", n, 1)
                return f"{name}_{'lower' if lower else 'upper'}[j={q // size + first}, {q % size}]"
        return f"terminal_set[{row - self._terminal_rows.start}]"

    def _kkt_residual(self, z: np.ndarray, y: np.ndarray) -> float:
        """Relative stationarity residual ``|P z + C' y|_inf / max_i (|P| |z| + |C'| |y|)_i`` of the sparse QP."""
        w = np.concatenate([z, y])
        r = float(np.abs(self._kkt_M @ w).max())      # w is never empty (x_0 = x has n >= 1 rows)
        scale = float((self._kkt_absM @ np.abs(w)).max())
        return 0.0 if r == 0.0 else (r / scale if scale > 0 and math.isfinite(r) else math.inf)

    def _solve_daqp(self, x: np.ndarray, k: int | None) -> Solution:
        """:meth:`solve` with DAQP on the condensed QP (``x`` already validated)."""
        ub0, lb0, Ex = self._daqp_bounds
        ex = Ex @ x
        np.add(ub0, ex, out=self._daqp_upper)
        np.add(lb0, ex, out=self._daqp_lower)
        f = self.condensed_qp.F @ x
        t0 = time.perf_counter()
        if not self._daqp_cold.size:  # no constraints at all: only the linear term changes
            self.solver.update(f=f)
        elif self._daqp_reset or not self.settings.warm_start:
            self.solver.update(f=f, bupper=self._daqp_upper, blower=self._daqp_lower, sense=self._daqp_cold)
        else:  # DAQP keeps the previous active set (its warm start)
            self.solver.update(f=f, bupper=self._daqp_upper, blower=self._daqp_lower)
        U, fval, flag, info = self.solver.solve()
        elapsed = time.perf_counter() - t0
        if flag != 1:
            x = x.copy()
            self._daqp_reset = True
            status = DAQP_STATUS.get(flag, f"exit flag {flag}")
            detail = " (the state is outside the feasible set X_N)" if flag == -1 else f" from DAQP (exit flag {flag})"
            raise solve_error("MPC (DAQP)", x, k, status, detail, iterations=int(info["iterations"]))
        self._daqp_reset = False
        lam = info["lam"]
        nx = self._nx
        out = self._daqp_map @ np.concatenate([x, U, lam[self._daqp_first:]])
        y = np.concatenate([out[nx:], lam])
        z = np.concatenate([out[:nx], U])
        residual = self._kkt_residual(z, y)
        if not residual <= self.settings.kkt_tol:
            self._daqp_reset = True
            raise solve_error(
                "MPC (DAQP)", x.copy(), k, "KKT residual",
                f": DAQP reported 'optimal' but the relative KKT residual of the solution is {residual:.2e} > "
                f"settings.kkt_tol = {self.settings.kkt_tol:.1e} (the condensed QP is ill-conditioned); use "
                "backend='osqp' or a shorter horizon N", iterations=int(info["iterations"]))
        self._l[:self.n] = x
        self._u[:self.n] = x
        self._check_feasible("MPC (DAQP)", x, k, DAQP_STATUS[1], z, int(info["iterations"]))
        return Solution(
            inputs=U.reshape(self.N, self.m),
            states=out[:nx].reshape(self.N + 1, self.n),
            cost=float(fval + x @ self._daqp_Y @ x),
            status=DAQP_STATUS[1],
            iterations=int(info["iterations"]),
            solve_time=elapsed,
            k=k,
            lam_g=self._lam_g(y),
            gradient=-out[nx:nx + self.n],
        )
