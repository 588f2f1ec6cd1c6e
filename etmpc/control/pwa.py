"""MPC for piecewise-affine (PWA) systems: Section 3.5 of the thesis, as a MILP.

The OCP is (3.5a)-(3.5b) with the norm costs of Section 3.5,

.. math::

    J_N(x, u_F) = \\sum_{i=0}^{N-1} \\big(\\|Q x_i\\|_p + \\|R u_i\\|_p\\big) + \\|P x_N\\|_p,
    \\qquad p \\in \\{1, \\infty\\},

subject to the PWA dynamics (3.37) (:class:`etmpc.models.PWASystem`), ``u_i in U``
(a box), ``x_i in X_i = union_j (Omega_j ~ B_i)`` for ``i = 1..N-1`` (the
tightening of Section 3.5, ``B_i`` a Euclidean ball of radius ``r_i``), ``x_i in
X`` (a box) for ``i = 1..N`` and ``x_N in X_f = {x : H_f x <= h_f}``. Norm costs
make it a mixed-integer *linear* programme: the mode of each predicted state is
a binary ``delta[j, i]`` (``sum_j delta[j, i] = 1``) and the dynamics and region
membership are written with big-M constraints (Bemporad & Morari 1999), the
constants computed from the state and input boxes. HiGHS solves it.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np

from .._validation import as_matrix, box_bounds, positive_int, positive_scalar
from ..models.pwa import PWASystem
from ..theory.ch03 import cost_norm_order
from .base import (Controller, Solution, as_controller, check_feasible, check_state, check_step, polyhedron,
                   rollout)
from .linear import LinearMPCSettings, resolve_settings, solve_cvxpy
from .._lazy import LazyModule

cp = LazyModule("cvxpy")   # imported at its first use (0.8 s): most processes never build a QP

__all__ = ["PWAMPC", "PWAMPCSettings"]


_HIGHS_BANNER_DONE = False


_HIGHS_DEFAULTS = {"mip_feasibility_tolerance": 1e-9, "threads": 1}


def _consume_highs_banner() -> None:
    """HiGHS prints its copyright banner (to fd 1) once per process, at the first
    ``highspy.Highs()``, before any option can switch it off; cvxpy's ``verbose=False``
    cannot reach it. Construct that first instance with fd 1 pointed at /dev/null."""
    global _HIGHS_BANNER_DONE
    if _HIGHS_BANNER_DONE:
        return
    try:
        import highspy
    except ImportError:  # cvxpy will report the missing solver
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no fd 1: nothing to protect
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    _HIGHS_BANNER_DONE = True


def _cp_norm(expr, p: float):
    return cp.norm1(expr) if p == 1 else cp.norm_inf(expr)


@dataclass(frozen=True)
class PWAMPCSettings(LinearMPCSettings):
    """Solver settings of :class:`PWAMPC`: those of :class:`~etmpc.control.LinearMPCSettings`
    with the MILP solver ``"HIGHS"`` as default.

    For HiGHS the default ``mip_feasibility_tolerance`` is ``1e-9`` (HiGHS's own is
    ``1e-6``) and ``threads`` is ``1``: the book's MILPs are small and the seeds
    already run in parallel processes, where HiGHS's own thread pool only
    competes for the same cores (27 % faster per closed loop, measured on the
    Section 3.5 benchmark, with identical solutions). An entry of
    ``solver_options`` overrides either.
    """

    solver: str = "HIGHS"


def _radii(N: int, radii) -> np.ndarray:
    """The radii ``r_1..r_{N-1}`` of a ``tightening`` argument (``None``/``False``/``True``: zeros)."""
    if radii is None or isinstance(radii, (bool, np.bool_)):
        return np.zeros(N - 1)
    r = np.asarray(radii, dtype=float).reshape(-1)
    if r.shape != (N - 1,):
        raise ValueError(f"tightening needs N-1 = {N - 1} radii (i = 1..N-1), got shape {r.shape}")
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ValueError(f"tightening radii must be finite and >= 0, got {r.tolist()}")
    return r


class PWAMPC:
    """MPC (3.5a)-(3.5b) for a PWA system with 1- or inf-norm costs, as a MILP.

    Built once with ``cp.Parameter`` for the state (DPP).

    Parameters
    ----------
    system : PWASystem
        The model (3.37).
    Q : (q, n) array_like
        Stage weight in ``||Q x||_p`` (Section 3.5: ``Q in R^{q x n}``).
    R : (r, m) array_like
        Stage weight in ``||R u||_p``.
    N : int
        Horizon.
    P : (p, n) array_like, optional
        Terminal weight in ``||P x_N||_p`` (zero if omitted).
    norm : {1, inf}
        The norm ``p`` of the costs.
    u_bounds, x_bounds : (lower, upper)
        Input box ``U`` and state box ``X`` (scalars broadcast). Both are required
        and finite: the big-M constants are computed from them.
    terminal_set : (H_f, h_f), optional
        ``H_f x_N <= h_f`` (a polyhedron: an ellipsoid would not keep the MILP linear).
    tightening : (N-1,) array_like or bool, optional
        Radii ``r_i`` of the Euclidean balls ``B_i``, ``i = 1..N-1``
        (:func:`tightening_radii`); ``None``, ``False`` or ``True`` start from zero
        radii. A ``cp.Parameter``: change it with :meth:`set_tightening` without
        rebuilding.
    boundary_eps : float
        Margin that makes a region's rows on a shared facet of a lower-index
        region strict in the MILP (``a'x <= b - eps ||a||``), matching the
        tie rule of :meth:`PWASystem.mode`; it must exceed the solver's
        feasibility tolerance (``mip_feasibility_tolerance``, see ``solver_options``) and
        ``system.tol``. It excludes the strip ``-eps < a'x - b < 0`` from the
        predictions ``x_1..x_{N-1}``.
    solver : str
        A cvxpy MILP solver (default ``"HIGHS"``).
    solver_options : dict, optional
        Passed to ``problem.solve``; solvers are quiet unless ``verbose=True`` is given.
        For HiGHS the default ``mip_feasibility_tolerance`` is ``1e-9`` (HiGHS's own
        is ``1e-6``); an entry here overrides it.
    settings : PWAMPCSettings, optional
        Solver, options and ``accept_inaccurate`` in one object (instead of
        ``solver``/``solver_options``).

    Attributes
    ----------
    system : PWASystem
    Q, R, P : ndarray
    N, n, m, s : int
    p : float
        The norm (1 or inf).
    tightening : (N-1,) ndarray
        The current radii.
    u_bounds, x_bounds, terminal_set, boundary_eps, solver, solver_options, settings
        As given (validated).
    problem : cvxpy.Problem

    Notes
    -----
    *Formulation.* ``x_0 = x`` is given, so its mode ``sigma = system.mode(x)`` is
    known and ``x_1 = (A_sigma x + c_sigma) + B_sigma u_0`` enters as two parameters.
    For ``i = 1..N-1`` the binaries ``delta[j, i]``, ``sum_j delta[j, i] = 1``, pick
    the mode; with ``f_j = A_j x_i + B_j u_i + c_j`` and auxiliary ``z_{j,i}``,

    * ``mlo_j delta <= z_{j,i} <= Mhi_j delta``,
      ``f_j - Mhi_j (1 - delta) <= z_{j,i} <= f_j - mlo_j (1 - delta)``,
      ``x_{i+1} = sum_j z_{j,i}``;
    * ``G_j x_i <= (g_j - r_i ||G_j||_row - eps_j) delta + Gmax_j (1 - delta)``,

    where ``G_j x <= g_j`` is ``Omega_j cap X`` (the rows of ``H_j`` and of the
    box), ``||G_j||_row`` the Euclidean norms of its rows (the Pontryagin difference
    of a polyhedron and the ball ``B_i`` subtracts ``r_i ||row||_2``), so
    ``delta[j, i] = 1`` forces ``x_i in Omega_j ~ B_i`` and ``x_i in X_i`` of
    Section 3.5 follows. The constants are valid because ``x_i in X`` and
    ``u_i in U`` are imposed as hard constraints: ``Mhi_j``/``mlo_j`` are the
    row-wise max/min of ``f_j`` over ``X x U`` and ``Gmax_j`` the row-wise max of
    ``G_j x`` over ``X`` (exact for boxes: centre term plus ``|row| . half-width``).
    The tightening ``r_i`` is a parameter multiplying a binary, which keeps
    the problem DPP. ``x_N`` is constrained to ``X`` (untightened) and ``X_f``.

    The tightened union excludes the ``r_i``-neighbourhood of every region
    boundary, including boundaries through the origin (as in the benchmark):
    with ``r_i > 0`` the origin is not in ``X_i`` there.
    """

    def __init__(self, system: PWASystem, Q, R, N: int, P=None, norm=1, u_bounds: tuple | None = None,
                 x_bounds: tuple | None = None, terminal_set=None, tightening=None,
                 boundary_eps: float = 1e-5, solver: str = "HIGHS", solver_options: dict | None = None, *,
                 settings: PWAMPCSettings | None = None) -> None:
        if not isinstance(system, PWASystem):
            raise TypeError(f"system must be a PWASystem, got {type(system).__name__}")
        self.system = sysm = system
        n, m, s = sysm.n, sysm.m, sysm.s
        self.Q = as_matrix("Q", Q, (None, n))
        self.R = as_matrix("R", R, (None, m))
        self.P = np.zeros((1, n)) if P is None else as_matrix("P", P, (None, n))
        self.norm, self.p = norm, cost_norm_order(norm)
        self.N = N = positive_int("N", N)
        ub = box_bounds("u_bounds", u_bounds, m, finite=True)
        xb = box_bounds("x_bounds", x_bounds, n, finite=True)
        if ub is None or xb is None:
            raise ValueError("PWAMPC needs u_bounds and x_bounds: the big-M constants are computed from them")
        self.u_bounds, self.x_bounds, self.terminal_set = u_bounds, x_bounds, terminal_set
        self.boundary_eps = positive_scalar("boundary_eps", boundary_eps, allow_zero=True)
        self.settings = resolve_settings(PWAMPCSettings, settings, solver, solver_options)
        self.solver, self.solver_options = self.settings.solver, self.settings.solver_options
        self.n, self.m, self.s = n, m, s
        self._ub, self._xb = ub, xb
        self._build()
        self.set_tightening(tightening)
        if self.solver == "HIGHS" and not self.solver_options.get("verbose", False):
            _consume_highs_banner()

    def _build(self) -> None:
        sysm, n, m, s, N, p = self.system, self.n, self.m, self.s, self.N, self.p
        Q, R, P, ub, xb = self.Q, self.R, self.P, self._ub, self._xb

        # ---- big-M constants from the boxes
        cx, rx = (xb[0] + xb[1]) / 2, (xb[1] - xb[0]) / 2
        cu, ru = (ub[0] + ub[1]) / 2, (ub[1] - ub[0]) / 2
        f_mid = np.einsum("jkl,l->jk", sysm.A, cx) + np.einsum("jkl,l->jk", sysm.B, cu) + sysm.c
        f_rad = np.abs(sysm.A) @ rx + np.abs(sysm.B) @ ru  # (s, n)
        self._M_hi, self._M_lo = f_mid + f_rad, f_mid - f_rad
        eye = np.eye(n)
        open_rows = sysm.shared_facets()
        G, g, Gmax, Gnrm = [], [], [], []
        for j in range(s):
            Gj = np.vstack([sysm.H[j], eye, -eye])
            eps = self.boundary_eps * np.linalg.norm(sysm.H[j], axis=1) * open_rows[j]
            gj = np.concatenate([sysm.h[j] - eps, xb[1], -xb[0]])
            G.append(Gj)
            g.append(gj)
            Gmax.append(Gj @ cx + np.abs(Gj) @ rx)
            Gnrm.append(np.linalg.norm(Gj, axis=1))
        self._G, self._g, self._Gmax = G, g, Gmax

        # ---- the problem
        self._y0 = cp.Parameter(n, name="A_sigma_x0_plus_c")  # A_sigma x + c_sigma
        self._B0 = cp.Parameter((n, m), name="B_sigma")
        # x_1 .. x_N in X and u_0 .. u_{N-1} in U as variable bounds (hard; the
        # big-M constants rely on them; finite bounds also keep cvxpy's bound
        # propagation for norm_inf free of inf * 0)
        X = cp.Variable((n, N), name="X",
                        bounds=[np.repeat(xb[0][:, None], N, 1), np.repeat(xb[1][:, None], N, 1)])
        U = cp.Variable((m, N), name="U",
                        bounds=[np.repeat(ub[0][:, None], N, 1), np.repeat(ub[1][:, None], N, 1)])
        cons = [X[:, 0] == self._y0 + self._B0 @ U[:, 0]]
        cost = _cp_norm(R @ U[:, 0], p)  # ||Q x_0||_p is a constant, added in solve()
        self._delta = None
        self._r = None
        if N > 1:
            delta = cp.Variable((s, N - 1), boolean=True, name="delta")
            self._r = cp.Parameter(N - 1, nonneg=True, name="r")
            Z = [cp.Variable((n, N - 1), name=f"z{j}") for j in range(s)]
            cons.append(cp.sum(delta, axis=0) == 1)
            for i in range(1, N):
                xi, ui, col = X[:, i - 1], U[:, i], i - 1
                cost += _cp_norm(Q @ xi, p) + _cp_norm(R @ ui, p)
                for j in range(s):
                    d = delta[j, col]
                    z = Z[j][:, col]
                    f = sysm.A[j] @ xi + sysm.B[j] @ ui + sysm.c[j]
                    Mh, Ml = self._M_hi[j], self._M_lo[j]
                    cons += [z <= Mh * d, z >= Ml * d, z <= f - Ml * (1 - d), z >= f - Mh * (1 - d)]
                    # region j tightened by B_i (r_i ||row||_2) when selected; vacuous otherwise
                    cons.append(G[j] @ xi <= g[j] * d + Gmax[j] * (1 - d) - (self._r[col] * Gnrm[j]) * d)
                cons.append(X[:, i] == sum(Z[j][:, col] for j in range(s)))
            self._delta = delta
        cost += _cp_norm(P @ X[:, N - 1], p)  # terminal cost on x_N
        if self.terminal_set is not None:
            Hf, hf = polyhedron("terminal_set", self.terminal_set, n)
            cons.append(Hf @ X[:, N - 1] <= hf)
        self._X, self._U = X, U
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():
            raise RuntimeError("internal error: the PWA MPC problem is not DPP")

    def set_tightening(self, radii) -> None:
        """Set the radii ``r_1..r_{N-1}`` of ``B_i`` (``None``/``False``/``True``: zeros)."""
        r = _radii(self.N, radii)
        self.tightening = r
        if self._r is not None:
            self._r.value = r

    def solve(self, x, *, k: int | None = None) -> Solution:
        """Solve the OCP (3.5a)-(3.5b) of Section 3.5 at the state ``x``.

        Returns
        -------
        Solution
            With ``modes`` (the mode of each predicted state) and ``states`` the
            MILP's values; ``cost`` includes the constant ``||Q x||_p``.

        Raises
        ------
        ValueError
            If ``x`` has the wrong shape, is not finite, or lies in no region (from
            :meth:`PWASystem.mode`); a bad ``k``.
        SolveError
            If the status is not optimal (infeasible, solver error, and
            ``optimal_inaccurate`` unless ``settings.accept_inaccurate``), or if
            the solution violates a box or the terminal set by more than
            ``settings.bound_tol`` (status ``"constraint violation"``); the
            message names the state, ``k`` and the status.
        """
        x = check_state(x, self.n)
        k = check_step(k)
        sysm = self.system
        sigma = sysm.mode(x)
        self._y0.value = sysm.A[sigma] @ x + sysm.c[sigma]
        self._B0.value = sysm.B[sigma]
        defaults = _HIGHS_DEFAULTS if self.solver == "HIGHS" else {}
        opts = {"verbose": False, **defaults, **self.solver_options}
        status, elapsed, iterations = solve_cvxpy(self.problem, self._U, self.settings, opts,
                                                  label="PWA MPC", x=x, k=k)
        modes = np.empty(self.N, dtype=int)
        modes[0] = sigma
        if self._delta is not None:
            modes[1:] = np.argmax(np.asarray(self._delta.value), axis=0)
        states = np.vstack([x[None, :], np.asarray(self._X.value).T])
        inputs = np.asarray(self._U.value).T.copy()
        polytope = None if self.terminal_set is None else polyhedron("terminal_set", self.terminal_set, self.n)
        check_feasible("PWA MPC", x, k, status, inputs, states, tol=self.settings.bound_tol, iterations=iterations,
                       u_box=self._ub, x_box=self._xb, polytope=polytope)
        cost = float(self.problem.value) + float(np.linalg.norm(self.Q @ x, self.p))
        return Solution(
            inputs=inputs, states=states, cost=cost, status=status,
            iterations=iterations, solve_time=elapsed, k=k, modes=modes,
        )

    def step(self, x, u) -> np.ndarray:
        """The PWA model (3.37), :meth:`PWASystem.step`."""
        return self.system.step(x, u)

    def cost_of(self, x, inputs) -> float:
        """``J_N(x, u_F)`` of (3.5a) along the model's rollout (constraints not checked)."""
        U = np.asarray(inputs, dtype=float).reshape(self.N, self.m)
        X = rollout(self.step, x, U)
        p = self.p
        J = sum(np.linalg.norm(self.Q @ X[i], p) + np.linalg.norm(self.R @ U[i], p) for i in range(self.N))
        return float(J + np.linalg.norm(self.P @ X[self.N], p))

    def feedback(self, x, k: int | None = None) -> np.ndarray:
        """The receding-horizon law ``kappa_N(x) = u*(0; x)``."""
        return self.solve(x, k=k).inputs[0]

    def controller(self) -> Controller:
        """Adapter for :func:`etmpc.simulate.simulate`: the optimal sequence runs open loop.

        The reference is the forward simulation of the PWA model (:meth:`step`)
        from ``x`` under the optimal inputs, i.e. the nominal ``x^(k+j|k)`` the
        error (3.39) is measured against (:func:`~etmpc.control.as_controller`
        with ``reference="rollout"``).
        """
        return as_controller(self, reference="rollout")
