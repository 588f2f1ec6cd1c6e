"""Nonlinear MPC with CasADi, built once and re-solved with parameters.

The optimal control problem (3.5a)-(3.5b) of Chapter 3, in multiple-shooting
form (decision variables ``X = [x_0 .. x_N]`` and ``U = [u_0 .. u_{N-1}]``):

.. math::

    J_N^*(x) = \\min_{X, U} \\sum_{j=0}^{N-1} L(x_j, u_j) + V(x_N)
    \\quad \\text{s.t.}\\quad x_0 = x,\\; x_{j+1} = f(x_j, u_j),\\;
    u_j \\in \\mathbb U,\\; x_j \\in \\mathscr X_j \\;(j = 1..N),\\;
    x_N \\in \\mathscr X_f.

* ``U`` is a box ``lo <= u <= hi`` intersected with ``{u : c(u) <= 0}``
  (e.g. ``c(u) = ||u||^2 - 4`` for the bound ``||u|| <= 2`` of Example 2, Section 3.6.2);
* ``X_j = {x : g(x) >= margin_j}`` elementwise; with ``tightening=True`` the
  margins are a CasADi parameter of shape ``(n_g, N)`` (column ``j - 1`` for step
  ``j``), so the Pontryagin tightening ``X_j = X ~ B_j`` of (3.5b) can change from
  one solve to the next without rebuilding the problem. For a half-space
  ``X = {a'x <= b}`` and the ball ``B_j`` of radius ``r_j`` the tightened set is
  ``g(x) = b - a'x >= ||a|| r_j``. (3.5b) lists ``X_j`` for ``j = 1..N-1`` and
  ``X_f`` at ``N``; ``g`` is also imposed at ``j = N`` (with the margins of column
  ``N``), which is stricter than (3.5b) unless ``X_f`` lies inside the tightened
  ``X_N`` (the thesis assumes only ``X_f subset X``); pass a zero last column of
  the margins to impose ``X`` itself at ``N``;
* ``X_f = {x : s(x) <= level}``, the level (``alpha_v`` of Assumption 5) being a
  parameter too.

The terminal cost sits on ``x_N`` (``X[:, N]``), as in :mod:`etmpc.control.linear`.
The variables are stored stage by stage (``x_0, u_0, x_1, u_1, .., x_N``) and the
constraints likewise (for each stage the shooting gap ``x_{j+1} - f(x_j, u_j)``
first, then the stage's path constraints), which is the layout the
structure-exploiting solver ``fatrop`` detects automatically.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from .._validation import box_bounds, positive_int
from ..errors import SolveError
from ._casadi_options import _IPOPT_OK, NMPCSettings, _solver_options
from .base import Plan

__all__ = ["NMPCSolution", "NonlinearMPC"]


@dataclass(frozen=True)
class NMPCSolution:
    """Solution of one OCP (3.5a)-(3.5b).

    Attributes
    ----------
    inputs : (N, m) ndarray
        Optimal ``u*(k|k), ..., u*(k+N-1|k)``.
    states : (N+1, n) ndarray
        Predicted ``x~(k|k) = x, ..., x~(k+N|k)``.
    cost : float
        ``J_N^*(x)``.
    status : str
        Solver status (ipopt's ``return_status``, e.g. ``"Solve_Succeeded"``).
    success : bool
        Whether the solver reported success.
    iterations : int
        Solver iterations.
    solve_time : float
        Wall-clock seconds of the solver call (the solver's ``t_wall_total`` if it
        reports one, else measured around the call); for information only.
    k : int or None
        The step passed to :meth:`NonlinearMPC.solve`.
    """

    inputs: np.ndarray
    states: np.ndarray
    cost: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    k: int | None = None


def _as_expr(name: str, value, sym, rows: int | None = None):
    """``value`` (what a user callable returned) as a CasADi column of type ``sym``."""
    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.dtype == object):
        value = ca.vertcat(*[v for v in np.asarray(value, dtype=object).ravel()]) if len(value) else sym(0, 1)
    try:
        expr = sym(value) if not isinstance(value, sym) else value
    except Exception as exc:  # noqa: BLE001 - re-raised with the argument's name
        raise ValueError(f"{name} must return a CasADi expression, got {type(value).__name__}: {exc}") from exc
    if expr.shape[1] != 1 and expr.shape[0] == 1:
        expr = expr.T
    if expr.shape[1] != 1:
        raise ValueError(f"{name} must return a vector, got shape {expr.shape}")
    if rows is not None and expr.shape[0] != rows:
        raise ValueError(f"{name} must return {rows} entr{'y' if rows == 1 else 'ies'}, got shape {expr.shape}")
    return expr


class NonlinearMPC:
    """Nonlinear MPC of (3.5a)-(3.5b), built once as a CasADi ``nlpsol``.

    Multiple shooting: decision variables ``X`` (``n x N+1``) and ``U``
    (``m x N``) with ``X[:, 0] == x`` (a parameter) and
    ``X[:, j+1] == f(X[:, j], U[:, j])``. The state, the constraint margins and the
    terminal level are parameters, so :meth:`solve` never rebuilds the problem.

    Parameters
    ----------
    f : callable
        Discrete-time nominal model ``x+ = f(x, u)`` (2.1), called once on CasADi
        symbols (``x`` an ``(n, 1)`` and ``u`` an ``(m, 1)`` SX, or MX if ``f``
        needs it); return a length-``n`` vector (use ``ca.vertcat``).
    n, m : int
        State and input dimensions.
    N : int
        Horizon.
    stage_cost : callable
        ``L(x, u)``, a scalar CasADi expression.
    terminal_cost : callable, optional
        ``V(x)``, a scalar; zero if omitted.
    u_bounds : (lower, upper), optional
        Box ``lower <= u_j <= upper`` (scalars broadcast; ``+-inf`` allowed).
    input_constraints : callable, optional
        ``c(u)``, a vector; ``c(u_j) <= 0`` is enforced for ``j = 0..N-1``
        (e.g. ``lambda u: ca.sumsqr(u) - 4`` for ``||u|| <= 2``).
    state_constraints : callable, optional
        ``g(x)``, a vector of ``n_g`` entries; ``g(x_j) >= margin_j`` is enforced
        elementwise for ``j = 1..N`` (``x_0`` is the measured state and is not
        constrained). Without ``tightening`` the margins are zero.
    tightening : bool
        If True, the margins are a parameter of shape ``(n_g, N)`` (column
        ``j - 1`` for step ``j``) given per solve (default zeros): the
        time-varying tightening ``X_j = X ~ B_j`` of (3.5b). Needs
        ``state_constraints``.
    terminal_set : callable, optional
        ``s(x)``, a scalar; ``s(x_N) <= level`` is enforced (``X_f`` of (3.5b),
        e.g. ``V(x) <= alpha_v`` of Assumption 5).
    terminal_level : float, optional
        Default ``level`` of ``terminal_set`` (a parameter: :meth:`solve` may
        override it). Required with ``terminal_set``.
    settings : NMPCSettings, optional
        Solver, options, warm start, iteration limit.

    Attributes
    ----------
    n, m, N : int
    n_g : int
        Number of state-constraint entries (0 without ``state_constraints``).
    symbolic : str
        ``"SX"`` or ``"MX"``: the CasADi symbol type the problem was built with
        (SX unless a callable fails on SX).

    Examples
    --------
    >>> import casadi as ca
    >>> mpc = NonlinearMPC(lambda x, u: x + u, 1, 1, 1,
    ...                    stage_cost=lambda x, u: x**2 + u**2,
    ...                    terminal_cost=lambda x: x**2)
    >>> round(float(mpc.solve([2.0]).inputs[0, 0]), 6)
    -1.0
    """

    def __init__(
        self,
        f: Callable,
        n: int,
        m: int,
        N: int,
        stage_cost: Callable,
        terminal_cost: Callable | None = None,
        *,
        u_bounds: tuple | None = None,
        input_constraints: Callable | None = None,
        state_constraints: Callable | None = None,
        tightening: bool = False,
        terminal_set: Callable | None = None,
        terminal_level: float | None = None,
        settings: NMPCSettings | None = None,
    ) -> None:
        self.n = n = positive_int("n", n)
        self.m = m = positive_int("m", m)
        self.N = N = positive_int("N", N)
        for name, fn, required in (
            ("f", f, True),
            ("stage_cost", stage_cost, True),
            ("terminal_cost", terminal_cost, False),
            ("input_constraints", input_constraints, False),
            ("state_constraints", state_constraints, False),
            ("terminal_set", terminal_set, False),
        ):
            if (required or fn is not None) and not callable(fn):
                raise ValueError(f"{name} must be callable, got {type(fn).__name__}")
        if settings is None:
            settings = NMPCSettings()
        if not isinstance(settings, NMPCSettings):
            raise ValueError(f"settings must be an NMPCSettings, got {type(settings).__name__}")
        self.settings = settings
        if not isinstance(tightening, (bool, np.bool_)):
            raise ValueError(f"tightening must be a bool, got {tightening!r}")
        if tightening and state_constraints is None:
            raise ValueError("tightening=True needs state_constraints (the margins tighten g(x) >= margin)")
        self.tightening = bool(tightening)
        if terminal_set is not None:
            if terminal_level is None:
                raise ValueError("terminal_level is required with terminal_set (s(x_N) <= terminal_level)")
            self._level_default = self._check_level("terminal_level", terminal_level)
        elif terminal_level is not None:
            raise ValueError("terminal_level given without terminal_set")
        else:
            self._level_default = None
        self._u_box = box_bounds("u_bounds", u_bounds, m)
        self._fns = dict(
            f=f, stage_cost=stage_cost, terminal_cost=terminal_cost,
            input_constraints=input_constraints, state_constraints=state_constraints,
            terminal_set=terminal_set,
        )
        try:
            self._build(ca.SX)
            self.symbolic = "SX"
        except Exception:  # noqa: BLE001 - some models only trace with MX; errors re-raise below
            self._build(ca.MX)
            self.symbolic = "MX"
        self._last: NMPCSolution | None = None
        self._k_last: int | None = None

    # ------------------------------------------------------------ building

    def _build(self, sym) -> None:
        n, m, N = self.n, self.m, self.N
        fns = self._fns
        xs, us = sym.sym("x", n), sym.sym("u", m)
        fx = _as_expr("f", fns["f"](xs, us), sym, n)
        L = _as_expr("stage_cost", fns["stage_cost"](xs, us), sym, 1)
        V = _as_expr("terminal_cost", fns["terminal_cost"](xs), sym, 1) if fns["terminal_cost"] else sym(1, 1)
        F = ca.Function("f", [xs, us], [fx], ["x", "u"], ["x_next"])
        Lf = ca.Function("L", [xs, us], [L])
        Vf = ca.Function("V", [xs], [V])
        cf = gf = sf = None
        n_c = n_g = 0
        if fns["input_constraints"] is not None:
            c = _as_expr("input_constraints", fns["input_constraints"](us), sym)
            n_c = c.shape[0]
            cf = ca.Function("c", [us], [c])
        if fns["state_constraints"] is not None:
            g = _as_expr("state_constraints", fns["state_constraints"](xs), sym)
            n_g = g.shape[0]
            gf = ca.Function("g", [xs], [g])
        if fns["terminal_set"] is not None:
            s = _as_expr("terminal_set", fns["terminal_set"](xs), sym, 1)
            sf = ca.Function("s", [xs], [s])
        if self.tightening and n_g == 0:
            raise ValueError("tightening=True but state_constraints returned no entries")

        # parameters: p = [x0 (n); margins (n_g*N, column-major, if tightening); level (1, if terminal set)]
        n_marg = n_g * N if self.tightening else 0
        n_p = n + n_marg + (1 if sf is not None else 0)
        p = sym.sym("p", n_p)
        x0 = p[:n]
        margins = ca.reshape(p[n:n + n_marg], n_g, N) if self.tightening else None
        level = p[n + n_marg] if sf is not None else None

        X = [sym.sym(f"X_{j}", n) for j in range(N + 1)]
        U = [sym.sym(f"U_{j}", m) for j in range(N)]
        w: list = []
        g_all: list = []
        lbg: list = []
        ubg: list = []
        cost = 0

        def add(expr, lo, hi):
            g_all.append(expr)
            lbg.extend(np.broadcast_to(lo, (expr.shape[0],)).tolist())
            ubg.extend(np.broadcast_to(hi, (expr.shape[0],)).tolist())

        def state_con(j):  # g(x_j) >= margin_j, j = 1..N
            if gf is not None:
                gx = gf(X[j])
                add(gx - margins[:, j - 1] if margins is not None else gx, 0.0, np.inf)

        for j in range(N):  # stage by stage: the shooting gap, then the path constraints
            w += [X[j], U[j]]
            add(X[j + 1] - F(X[j], U[j]), 0.0, 0.0)
            if j == 0:
                add(X[0] - x0, 0.0, 0.0)
            else:
                state_con(j)
            if cf is not None:
                add(cf(U[j]), -np.inf, 0.0)
            cost += Lf(X[j], U[j])
        w.append(X[N])
        state_con(N)
        if sf is not None:
            add(sf(X[N]) - level, -np.inf, 0.0)
        cost += Vf(X[N])

        stride = n + m
        self._idx_X = np.array([[j * stride + i for i in range(n)] for j in range(N + 1)])
        self._idx_U = np.array([[j * stride + n + i for i in range(m)] for j in range(N)])
        n_w = N * stride + n
        lbx = np.full(n_w, -np.inf)
        ubx = np.full(n_w, np.inf)
        if self._u_box is not None:
            lbx[self._idx_U] = self._u_box[0]
            ubx[self._idx_U] = self._u_box[1]
        self._lbx, self._ubx = lbx, ubx
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        self.n_g, self.n_c, self._n_marg = n_g, n_c, n_marg
        self._F = F
        nlp = {"x": ca.vertcat(*w), "p": p, "f": cost, "g": ca.vertcat(*g_all)}
        opts = _solver_options(self.settings, (self._lbg == self._ubg).tolist())
        try:
            self._solver = ca.nlpsol("nmpc", self.settings.solver, nlp, opts)
        except RuntimeError as exc:
            raise ValueError(
                f"settings.solver_options rejected by CasADi's {self.settings.solver!r} (or the problem "
                f"does not fit it): {exc}"
            ) from exc

    # ------------------------------------------------------------ solving

    @staticmethod
    def _check_level(name: str, level) -> float:
        try:
            value = float(level)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a real number, got {level!r}") from exc
        if not np.isfinite(value):
            raise ValueError(f"{name} must be finite, got {level!r}")
        return value

    def _propagate(self, x: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        states = np.empty((self.N + 1, self.n))
        states[0] = x
        for j in range(self.N):
            states[j + 1] = np.asarray(self._F(states[j], inputs[j])).reshape(-1)
        return states

    def _shifted(self, prev: NMPCSolution, shift: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Previous solution shifted by ``shift`` steps; the tail repeats the last input."""
        N = self.N
        U, X = prev.inputs, prev.states
        u_last = U[-1]
        inputs = np.vstack([U[shift:], np.repeat(u_last[None, :], shift, axis=0)])
        states = np.empty_like(X)
        states[: N + 1 - shift] = X[shift:]
        for j in range(N + 1 - shift, N + 1):
            nxt = np.asarray(self._F(states[j - 1], u_last)).reshape(-1)
            states[j] = nxt if np.all(np.isfinite(nxt)) else states[j - 1]
        states[0] = x
        return inputs, states

    def _guess(self, x: np.ndarray, k: int | None, initial_guess) -> tuple[np.ndarray, np.ndarray]:
        N, n, m = self.N, self.n, self.m
        if initial_guess is not None:
            if isinstance(initial_guess, NMPCSolution):
                inputs, states = initial_guess.inputs, initial_guess.states
            elif isinstance(initial_guess, tuple) and len(initial_guess) == 2:
                inputs, states = initial_guess
            else:
                inputs, states = initial_guess, None
            try:
                inputs = np.asarray(inputs, dtype=float).reshape(N, m)
                states = None if states is None else np.asarray(states, dtype=float).reshape(N + 1, n)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"initial_guess must be an NMPCSolution, inputs of shape ({N}, {m}) or a tuple "
                    f"(inputs ({N}, {m}), states ({N + 1}, {n}) or None): {exc}"
                ) from exc
            if states is None:
                states = self._propagate(x, inputs)
            if not (np.all(np.isfinite(inputs)) and np.all(np.isfinite(states))):
                raise ValueError("initial_guess has non-finite entries")
            return inputs, states
        if self.settings.warm_start and self._last is not None:
            if k is not None and self._k_last is not None:
                shift = int(np.clip(k - self._k_last, 0, N))
            else:
                shift = 1
            return self._shifted(self._last, shift, x)
        u0 = np.zeros(m) if self._u_box is None else np.clip(0.0, *self._u_box)
        return np.tile(u0, (N, 1)), np.tile(x, (N + 1, 1))

    def solve(self, x, *, k: int | None = None, margins=None, terminal_level=None, initial_guess=None) -> NMPCSolution:
        """Solve the OCP (3.5a)-(3.5b) at the state ``x``.

        Parameters
        ----------
        x : (n,) array_like
            Measured state ``x_k``.
        k : int, optional
            Current step; used for the warm-start shift and in error messages.
        margins : array_like, optional
            Tightening margins, shape ``(n_g, N)`` (column ``j - 1`` for step ``j``);
            a scalar or an ``(n_g, 1)`` column broadcasts. Default zeros. Only with
            ``tightening=True``.
        terminal_level : float, optional
            Level of the terminal set; default the constructor's.
        initial_guess : NMPCSolution, (N, m) inputs, or tuple (inputs, states)
            Starting point; states ``None`` or omitted are simulated with ``f``
            from ``x``. Takes precedence over the warm start.

        Returns
        -------
        NMPCSolution

        Notes
        -----
        Initial point: ``initial_guess`` if given; else, with
        ``settings.warm_start`` and a previous successful solution, that solution
        shifted by ``shift = k - k_prev`` steps clamped to ``[0, N]`` (``1`` if
        either ``k`` is unknown), the tail filled by repeating the last input and
        propagating ``f``, and ``x_0`` replaced by ``x`` (the candidate sequence
        ``u_F bar`` of Section 3.3.2); else ``x`` repeated and zero inputs
        (clipped into ``u_bounds``).

        Raises
        ------
        ValueError
            Bad ``x`` (shape, non-finite), ``k``, ``margins``, ``terminal_level``
            or ``initial_guess``.
        SolveError
            If the solver does not report success (ipopt: ``return_status`` other
            than ``Solve_Succeeded`` / ``Solved_To_Acceptable_Level``); the message
            names the state, ``k`` and the status.
        """
        x_in = x
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.shape != (self.n,):
            raise ValueError(f"x must have shape ({self.n},), got {np.shape(x_in)}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"x must be finite, got {x.tolist()}")
        if k is not None:
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
                raise ValueError(f"k must be an integer or None, got {k!r}")
            k = int(k)
        parts = [x]
        if self.tightening:
            if margins is None:
                marg = np.zeros((self.n_g, self.N))
            else:
                try:
                    marg = np.broadcast_to(np.asarray(margins, dtype=float), (self.n_g, self.N))
                except ValueError as exc:
                    raise ValueError(
                        f"margins must have shape ({self.n_g}, {self.N}) (n_g, N) or broadcast to it, "
                        f"got {np.shape(margins)}"
                    ) from exc
                if not np.all(np.isfinite(marg)):
                    raise ValueError("margins must be finite")
            parts.append(marg.reshape(-1, order="F"))  # CasADi reshape is column-major
        elif margins is not None:
            raise ValueError("margins given but the MPC was built with tightening=False")
        if self._level_default is not None:
            level = self._level_default if terminal_level is None else self._check_level("terminal_level", terminal_level)
            parts.append(np.array([level]))
        elif terminal_level is not None:
            raise ValueError("terminal_level given but the MPC has no terminal_set")
        p = np.concatenate(parts)

        inputs0, states0 = self._guess(x, k, initial_guess)
        w0 = np.empty(self._lbx.size)
        w0[self._idx_X] = states0
        w0[self._idx_U] = inputs0

        t0 = time.perf_counter()
        try:
            res = self._solver(x0=w0, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        except RuntimeError as exc:
            raise SolveError(
                f"NMPC solver {self.settings.solver} raised at x = {np.round(x, 6).tolist()}, k = {k}: {exc}",
                x=x, k=k, status="exception",
            ) from exc
        elapsed = time.perf_counter() - t0
        stats = self._solver.stats()
        raw = stats.get("return_status", "unknown")
        status = raw if isinstance(raw, str) else f"{stats.get('unified_return_status', 'unknown')} (code {raw})"
        if self.settings.solver == "ipopt":
            success = status in _IPOPT_OK
        else:
            success = bool(stats.get("success", False))
        iterations = int(stats.get("iter_count", -1))
        if not success:
            raise SolveError(
                f"NMPC OCP not solved at x = {np.round(x, 6).tolist()}, k = {k}: "
                f"{self.settings.solver} status '{status}' after {iterations} iterations",
                x=x, k=k, status=status, iterations=iterations,
            )
        wopt = np.asarray(res["x"]).reshape(-1)
        sol = NMPCSolution(
            inputs=wopt[self._idx_U].copy(),
            states=wopt[self._idx_X].copy(),
            cost=float(res["f"]),
            status=status,
            success=True,
            iterations=iterations,
            solve_time=float(stats.get("t_wall_total", elapsed)),
            k=k,
        )
        self._last, self._k_last = sol, k
        return sol

    @property
    def last_solution(self) -> NMPCSolution | None:
        """The latest successful solution (the warm-start source), or ``None``."""
        return self._last

    def reset(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._last, self._k_last = None, None

    def feedback(self, x, k: int | None = None) -> np.ndarray:
        """The receding-horizon law ``kappa_N(x) = u*(k|k)``."""
        return self.solve(x, k=k).inputs[0]

    def step(self, x, u) -> np.ndarray:
        """The nominal model ``f(x, u)`` evaluated numerically (the same arithmetic as the OCP's)."""
        return np.asarray(self._F(np.asarray(x, float), np.asarray(u, float))).reshape(-1)

    def predict(self, x, inputs) -> np.ndarray:
        """``x^(k+j|k)``, ``j = 0..N``: forward integration of the nominal model (1.1) from ``x``."""
        return self._propagate(np.asarray(x, float).reshape(-1), np.asarray(inputs, float))

    def controller(self, reference: str = "rollout", *, margins=None,
                   terminal_level=None) -> Callable[[np.ndarray, int], Plan]:
        """Adapter for :func:`etmpc.simulate.simulate` (Algorithm 2).

        The whole optimal sequence of (3.5a)-(3.5b) runs open loop and the error
        (3.4) is measured against the predicted states. The step ``k`` is passed on
        to :meth:`solve` (warm-start shift, error messages), and so are ``margins``
        (the tightening ``X_j = X ~ B_j`` as constraint margins, see :meth:`solve`)
        and ``terminal_level``; ``None`` keeps the defaults.

        Parameters
        ----------
        reference : {"rollout", "solver"}
            ``"rollout"`` (default): the predicted states are the forward
            integration of the nominal model with the optimal inputs (:meth:`predict`),
            as Chapter 1 defines ``x^``; a nominal plant simulated with :meth:`step`
            then has exactly zero error. ``"solver"``: the solver's state variables,
            which satisfy the dynamics only to the solver's tolerance (with the large
            ``L_{Z_m}`` of Chapter 3 that residual alone can trigger updates).
        """
        if reference not in ("rollout", "solver"):
            raise ValueError(f"reference must be 'rollout' or 'solver', got {reference!r}")

        def controller(x: np.ndarray, k: int) -> Plan:
            sol = self.solve(x, k=k, margins=margins, terminal_level=terminal_level)
            ref = self._propagate(np.asarray(x, float), sol.inputs) if reference == "rollout" else sol.states
            return Plan(inputs=sol.inputs, reference=ref, hold=False, cost=sol.cost)

        return controller
