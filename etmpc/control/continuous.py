"""Continuous-time NMPC: the OCP (6.4a)-(6.4e) / (7.7a)-(7.7e) with a continuous horizon ``T_p``.

.. math::

    \\min_{\\tilde u(\\cdot)} \\int_{t_i}^{t_i + T_p} F(\\tilde x, \\tilde u)\\,d\\tau + E(\\tilde x(t_i + T_p))
    \\quad\\text{s.t.}\\quad \\dot{\\tilde x} = f(\\tilde x, \\tilde u),\\; \\tilde x(t_i) = x(t_i),\\;
    \\tilde u \\in U,\\; \\tilde x(t) \\in X_{t - t_i},\\; \\tilde x(t_i + T_p) \\in E_f.

Transcription (direct multiple shooting): the input is piecewise constant on
the grid ``t_i + j beta``, ``j = 0..N-1``, ``N = T_p / beta`` (``beta`` is the
smallest triggering period, Assumption 20, so every admissible update time is a
grid point of the previous plan, as in :func:`etmpc.simulate.simulate_continuous`).
On each interval the state and the running cost are integrated together,
``[x; q]' = [f(x, u); F(x, u)]``, by ``substeps`` classical RK4 steps, so the
shooting map is ``x_{j+1} = Phi_beta(x_j, u_j)`` and the stage cost of the NLP
is ``int_{t_j}^{t_{j+1}} F dtau`` (to RK4 accuracy). The NLP is the one of
:class:`~etmpc.control.NonlinearMPC` (built once, parameters: the state, the
tightening margins, the terminal level), which this class wraps.

Path constraints: ``X_{t - t_i} = X ~ B_{gamma(t - t_i)}`` (the Pontryagin
difference with the ball of radius ``gamma``, Lemma 9 / (6.5)) at the shooting
nodes ``t_i + j beta``, ``j = 1..N``. The constraint functions must be written as
*signed distances* (each row 1-Lipschitz in the perturbed coordinates) so that
``X ~ B_r = {g(x) >= r}`` row by row; the margins are then ``gamma(j beta)``.
Between nodes the constraints are not enforced (a sampled path constraint:
stated, not hidden).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..errors import SolveError
from .._validation import as_vector, check_callable, positive_int, positive_scalar
from ._casadi_options import NMPCSettings
from .base import Controller, Solution, as_controller
from .nonlinear import NonlinearMPC

__all__ = ["ContinuousNMPC", "horizon_steps", "rk4_cost_flow"]


def horizon_steps(T_p: float, beta: float, *, rtol: float = 1e-9) -> int:
    """``N = T_p / beta``, checked: ``T_p > beta`` and ``T_p`` a multiple of ``beta``.

    Raises
    ------
    ValueError
        If ``T_p <= beta`` (Assumption 20 needs ``beta <= delta_i < T_p``) or if
        ``T_p / beta`` is not an integer (to relative ``rtol``).

    Examples
    --------
    >>> horizon_steps(2.0, 0.1)
    20
    >>> horizon_steps(0.25, 0.1)  # doctest: +NORMALIZE_WHITESPACE
    Traceback (most recent call last):
    ...
    ValueError: T_p = 0.25 must be a multiple of beta = 0.1 (the input is piecewise constant on the grid of beta):
        T_p / beta = 2.5; choose T_p = 0.2 or 0.3
    """
    T_p, beta = positive_scalar("T_p", T_p), positive_scalar("beta", beta)
    if T_p <= beta:
        raise ValueError(f"T_p = {T_p:g} must be larger than beta = {beta:g} (Assumption 20: "
                         "beta <= t_{i+1} - t_i < T_p); increase T_p or decrease beta")
    ratio = T_p / beta
    N = int(round(ratio))
    if abs(ratio - N) > rtol * ratio:
        lo, hi = math.floor(ratio) * beta, math.ceil(ratio) * beta
        raise ValueError(f"T_p = {T_p:g} must be a multiple of beta = {beta:g} (the input is piecewise "
                         f"constant on the grid of beta): T_p / beta = {ratio:.6g}; choose T_p = {lo:.6g} "
                         f"or {hi:.6g}")
    return N


def rk4_cost_flow(f: Callable, cost: Callable | None, dt: float, substeps: int = 4):
    """``(x, u) -> (x(dt), int_0^dt cost)`` for ``x' = f(x, u)``, ``u`` held, by ``substeps`` RK4 steps.

    Works on NumPy arrays and CasADi symbols (``f`` and ``cost`` written for both).

    Examples
    --------
    ``x' = u`` with ``F = x^2``: from ``x = 0`` under ``u = 1`` over 1 s, ``x = 1`` and ``int t^2 = 1/3``:

    >>> flow = rk4_cost_flow(lambda x, u: u + 0 * x, lambda x, u: x[0] ** 2, 1.0, 2)
    >>> x1, q = flow(np.array([0.0]), np.array([1.0]))
    >>> float(x1[0]), round(float(q), 12)
    (1.0, 0.333333333333)
    """
    check_callable("f", f)
    check_callable("cost", cost, required=False)
    dt = positive_scalar("dt", dt)
    substeps = positive_int("substeps", substeps)
    h = dt / substeps

    def flow(x, u):
        q = 0.0
        for _ in range(substeps):
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            k4 = f(x + h * k3, u)
            if cost is not None:
                c1 = cost(x, u)
                c2 = cost(x + h / 2 * k1, u)
                c3 = cost(x + h / 2 * k2, u)
                c4 = cost(x + h * k3, u)
                q = q + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x, q

    return flow


class ContinuousNMPC:
    """The continuous-time OCP (7.7a)-(7.7e), transcribed by multiple shooting with RK4.

    Parameters
    ----------
    f : callable
        The nominal vector field ``f(x, u)`` of (7.1)/(6.1), written for NumPy and
        CasADi (``etmpc.models.integrate._ops`` arithmetic).
    n, m : int
        State and input dimensions.
    T_p : float
        Prediction horizon [s]; a multiple of ``beta`` and larger than it.
    beta : float
        Grid period [s]: the input is piecewise constant on it.
    stage_cost : callable
        ``F(x, u)`` (a scalar), integrated over each interval with the state.
    terminal_cost : callable, optional
        ``E(x)``.
    substeps : int
        RK4 steps per period ``beta``.
    u_bounds, input_constraints
        ``U`` as for :class:`~etmpc.control.NonlinearMPC` (a box and ``c(u) <= 0``).
    state_constraints : callable, optional
        ``g(x) >= 0`` as signed distances (see the module docstring), imposed at
        ``t_i + j beta``, ``j = 1..N``.
    tightening : callable, optional
        ``gamma(t)``: the radius of ``B_{t - t_i}`` (Lemma 9, (6.5)); the margins of
        ``g`` at node ``j`` are ``gamma(j beta)``. ``None``: ``X`` itself.
    terminal_set : callable, optional
        ``s(x)``: ``E_f = {s(x) <= terminal_level}`` (7.7e), e.g. ``E`` with level ``alpha_Ef``.
    terminal_level : float, optional
        Required with ``terminal_set``.
    settings : NMPCSettings, optional
    retry_cold : bool
        Retry a failed warm-started solve once from the cold guess (see :meth:`solve`).

    Attributes
    ----------
    N : int
        ``T_p / beta``.
    mpc : NonlinearMPC
        The NLP and its solver.
    node_times : (N + 1,) ndarray
        ``j beta``.
    margins : (n_g, N) ndarray or None
        ``gamma(j beta)`` per row.

    Examples
    --------
    >>> import casadi as ca
    >>> ct = ContinuousNMPC(lambda x, u: u + 0 * x, 1, 1, 0.5, 0.1,
    ...                     stage_cost=lambda x, u: x[0] ** 2 + u[0] ** 2,
    ...                     terminal_cost=lambda x: 10 * x[0] ** 2)
    >>> ct.N, bool(ct.solve([1.0]).inputs[0, 0] < 0)
    (5, True)
    >>> ContinuousNMPC(lambda x, u: u + 0 * x, 1, 1, 0.1, 0.1,  # doctest: +NORMALIZE_WHITESPACE
    ...                stage_cost=lambda x, u: x[0] ** 2)
    Traceback (most recent call last):
    ...
    ValueError: T_p = 0.1 must be larger than beta = 0.1 (Assumption 20: beta <= t_{i+1} - t_i < T_p);
        increase T_p or decrease beta
    """

    def __init__(self, f: Callable, n: int, m: int, T_p: float, beta: float, stage_cost: Callable,
                 terminal_cost: Callable | None = None, *, substeps: int = 4, u_bounds=None,
                 input_constraints: Callable | None = None, state_constraints: Callable | None = None,
                 tightening: Callable[[float], float] | None = None, terminal_set: Callable | None = None,
                 terminal_level: float | None = None, settings: NMPCSettings | None = None,
                 retry_cold: bool = True) -> None:
        check_callable("f", f)
        check_callable("stage_cost", stage_cost)
        check_callable("tightening", tightening, required=False)
        self.N = horizon_steps(T_p, beta)
        self.T_p, self.beta = float(T_p), float(beta)
        self.n, self.m = positive_int("n", n), positive_int("m", m)
        self.substeps = positive_int("substeps", substeps)
        self.f_ct = f
        self.stage_ct = stage_cost
        flow = rk4_cost_flow(f, stage_cost, self.beta, self.substeps)
        self._flow = flow
        self.node_times = self.beta * np.arange(self.N + 1)
        if tightening is not None and state_constraints is None:
            raise ValueError("tightening needs state_constraints (the margins tighten g(x) >= gamma(t))")
        margins = None
        if tightening is not None:
            radii = np.array([float(tightening(t)) for t in self.node_times[1:]])
            if not np.all(np.isfinite(radii)) or np.any(radii < 0):
                raise ValueError(f"tightening(t) must be finite and >= 0 at the nodes, got {radii.tolist()}")
            self.radii = radii
        else:
            self.radii = None
        self.mpc = NonlinearMPC(
            lambda x, u: flow(x, u)[0], self.n, self.m, self.N, lambda x, u: flow(x, u)[1], terminal_cost,
            u_bounds=u_bounds, input_constraints=input_constraints, state_constraints=state_constraints,
            tightening=False if tightening is None else True, terminal_set=terminal_set,
            terminal_level=terminal_level, settings=settings)
        if self.radii is not None:
            margins = np.tile(self.radii, (self.mpc.n_g, 1))
            self.mpc.set_tightening(margins)
        self.margins = margins
        if not isinstance(retry_cold, (bool, np.bool_)):
            raise TypeError(f"retry_cold must be a bool, got {retry_cold!r}")
        self.retry_cold = bool(retry_cold)
        self.retries: list = []

    # ------------------------------------------------------------ the OCP

    def solve(self, x, *, k: int | None = None, **kwargs) -> Solution:
        """Solve (7.7a)-(7.7e) at ``x`` (see :meth:`NonlinearMPC.solve` for ``kwargs``).

        With ``retry_cold`` (default) a warm-started solve that fails is retried
        once from the cold guess (zero inputs, ``x`` held): after a long open-loop
        interval the shifted previous plan can be a poor starting point from which
        the solver reports local infeasibility. Each retry is recorded in
        :attr:`retries` (the step ``k``); a second failure raises.
        """
        try:
            return self.mpc.solve(x, k=k, **kwargs)
        except SolveError as first:
            if not self.retry_cold or "initial_guess" in kwargs:
                raise
            self.retries.append(k)
            try:
                return self.mpc.solve(x, k=k, initial_guess=np.zeros((self.N, self.m)), **kwargs)
            except SolveError as second:
                second.add_note(f"retried from the cold guess after: {first}")
                raise second

    def step(self, x, u) -> np.ndarray:
        """The shooting map ``Phi_beta(x, u)``: the nominal state after one period under ``u`` held."""
        return self.mpc.step(x, u)

    def predict(self, x, inputs) -> np.ndarray:
        """The nominal states at the nodes along ``inputs`` (``(L, m)``) from ``x``, in one call
        (:meth:`NonlinearMPC.predict`: the same numbers as a rollout of :meth:`step`)."""
        return self.mpc.predict(x, inputs)

    def reset(self) -> None:
        """Forget the warm start and the record of retries."""
        self.mpc.reset()
        self.retries = []

    def controller(self, **solve_kwargs) -> Controller:
        """``controller(x, k) -> Plan`` for :func:`etmpc.simulate.simulate_continuous`: the
        optimal inputs, held on the grid of ``beta``, applied open loop (7.11); the reference
        is the nominal prediction at the nodes."""
        return as_controller(self, **solve_kwargs)

    # ------------------------------------------------------------ predictions

    def predict_dense(self, x, inputs, substeps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(times, states)`` of the nominal prediction ``x^(t_i + s)`` on a fine grid.

        ``substeps`` RK4 steps per period (default :attr:`substeps`); the times
        are relative to ``t_i``.
        """
        x = as_vector("x", x, self.n)
        inputs = np.asarray(inputs, dtype=float).reshape(-1, self.m)
        M = self.substeps if substeps is None else positive_int("substeps", substeps)
        flow = rk4_cost_flow(self.f_ct, None, self.beta / M, 1)
        states = [x]
        for u in inputs:
            for _ in range(M):
                states.append(np.asarray(flow(states[-1], u)[0], dtype=float).reshape(-1))
        times = self.beta / M * np.arange(len(states))
        return times, np.array(states)
