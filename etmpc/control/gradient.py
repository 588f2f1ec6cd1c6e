"""The gradient-based predictive controller of Section 9.3 ([WJ03], [Yoo02]).

It does not solve an optimal control problem: at every step it moves the
control vector over the horizon (9.9), ``u_{k,M} = [u_1(k) .. u_M(k)]``, so
that the predicted end-point error (9.10)

.. math::

    e_M(k) = \\phi_M(x(k), \\underline u_{k,M}) - x^*(k)

decreases, with the step (9.11)

.. math::

    \\underline v_{k,M} = \\underline u_{k,M} - \\beta_k D(x(k), \\underline u_{k,M})\\, e_M(k),

applies ``u_k = p_1 v_{k,M}`` and shifts (9.12)-(9.13):
``u_{k+1,M} = G v_{k,M} + F u^*(k)`` with the equilibrium control
``f(x^*, u^*) = x^*``.

``D`` is the transpose of the end-point Jacobian ``nabla_u phi_M`` as (9.11)
prints it (``direction="transpose"``: a steepest-descent step on
``||e_M||^2 / 2``), or its Moore-Penrose pseudo-inverse
(``direction="newton"``: the Newton step of [Son95] that the text names and
whose full-rank assumption it states, ``(nabla phi_M)^dagger``). Both are
offered; the Jacobian comes from CasADi's algorithmic differentiation.

``beta_k`` follows the Armijo rule as Section 9.3 describes it: starting at
``beta_0``, it is halved until the prediction error decreases; if ``beta``
falls below ``beta_min`` the variation is *recomputed* (read here: the end
point and its Jacobian are re-evaluated at the last trial point and the
halving restarts from ``beta_0`` there, at most ``max_recompute`` times). If no
trial decreases the error the vector is left as it was and the event is
recorded (status ``"no_decrease"``), never stepped through silently.

Singular control: when ``nabla_u phi_M`` loses rank (its smallest singular
value relative to the largest below ``singular_tol``) the step is not taken:
``on_singular="raise"`` (default) raises :class:`~etmpc.errors.SolveError`
with status ``"singular_control"``; ``"record"`` keeps the vector, records the
event in ``GradientMPC.events`` and marks the plan's status. A non-finite end
point or Jacobian (the model overflowing along the inputs) raises
:class:`~etmpc.errors.SolveError` with status ``"non_finite"``; inside
:func:`etmpc.simulate.simulate` it carries the partial result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from .._validation import (as_vector, box_bounds, check_callable, check_choice, nonnegative_int, positive_int,
                           positive_scalar)
from ..errors import SolveError
from .base import Plan, Solution, check_state, check_step, rollout

__all__ = ["GradientEvent", "GradientMPC", "GradientStep", "equilibrium_control", "shift_matrices"]


def shift_matrices(m: int, M: int) -> tuple[np.ndarray, np.ndarray]:
    """``(G, F)`` of (9.13): ``u_{k+1,M} = G v_{k,M} + F u^*``.

    ``G`` (``mM x mM``) moves the blocks ``v_2 .. v_M`` up by one and zeroes the last;
    ``F`` (``mM x m``) puts ``u^*`` in the last block. (9.13) prints ``F`` as
    ``mM x Mm``; its block form ``[0; I_m]`` is ``mM x m``, the size used here.

    Examples
    --------
    >>> G, F = shift_matrices(1, 3)
    >>> (G @ [1.0, 2.0, 3.0] + F @ [9.0]).tolist()
    [2.0, 3.0, 9.0]
    """
    m, M = positive_int("m", m), positive_int("M", M)
    G = np.zeros((m * M, m * M))
    G[: m * (M - 1), m:] = np.eye(m * (M - 1))
    F = np.zeros((m * M, m))
    F[m * (M - 1):, :] = np.eye(m)
    return G, F


def _equilibrium_solver(f: Callable, n: int, m: int):
    """``solve(x_star, u0) -> u*`` for ``f(x*, u*) = x*`` (Gauss-Newton), built once for ``f``."""
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u", m)
    r = ca.vec(f(x, u)) - x
    R = ca.Function("R", [x, u], [r, ca.jacobian(r, u)])

    def solve(x_star: np.ndarray, u0, tol: float = 1e-9, max_iter: int = 50) -> np.ndarray:
        uk = np.zeros(m) if u0 is None else np.asarray(u0, dtype=float).reshape(m)
        res = np.inf
        for _ in range(max_iter):
            rv, Jv = (np.asarray(a, dtype=float) for a in R(x_star, uk))
            rv = rv.reshape(-1)
            res = float(np.linalg.norm(rv))
            if res <= tol * max(1.0, float(np.linalg.norm(x_star))):
                return uk
            uk = uk - np.linalg.lstsq(Jv, rv, rcond=None)[0]
        raise ValueError(f"x_star = {np.round(x_star, 6).tolist()} is not an equilibrium of the model: "
                         f"min_u ||f(x*, u) - x*|| stays at {res:.3g} (the shift (9.12) needs f(x*, u*) = x*)")

    return solve


def equilibrium_control(f: Callable, x_star, m: int, *, u0=None, tol: float = 1e-9, max_iter: int = 50) -> np.ndarray:
    """``u*`` with ``f(x*, u*) = x*`` (Section 9.3, below (9.12)), by Gauss-Newton on CasADi's Jacobian.

    Raises ``ValueError`` if no such ``u*`` is found (``x*`` is not an
    equilibrium of the model for any input): the residual is reported.

    Examples
    --------
    >>> equilibrium_control(lambda x, u: 0.5 * x + u, [2.0], 1).tolist()
    [1.0]
    """
    x_star = as_vector("x_star", x_star)
    m = positive_int("m", m)
    u0 = None if u0 is None else as_vector("u0", u0, m)
    return _equilibrium_solver(f, x_star.size, m)(x_star, u0, tol, positive_int("max_iter", max_iter))


@dataclass(frozen=True)
class GradientEvent:
    """A step where (9.11) was not taken: ``kind`` is ``"singular_control"`` or ``"no_decrease"``."""

    k: int | None
    kind: str
    detail: str


@dataclass(frozen=True)
class GradientStep:
    """One update (9.11) with its Armijo search.

    Attributes
    ----------
    solution : Solution
        The library's solution type: ``inputs`` = ``v_{k,M}`` (``M x m``),
        ``states`` = ``phi`` along it (``M + 1`` states), ``cost`` = ``||e_M||^2 / 2``
        after the update, ``status``, ``iterations`` = trial points evaluated,
        ``parameters`` = ``x^*(k)``.
    error_before, error_after : (n,) ndarray
        ``e_M(k)`` with ``u_{k,M}`` and with ``v_{k,M}`` (9.10).
    beta : float
        The accepted ``beta_k`` (0 if no step was taken).
    halvings, recomputes : int
        Halvings of ``beta`` and recomputations of the variation.
    sigma_min, sigma_max : float
        Extreme singular values of ``nabla_u phi_M`` at ``u_{k,M}``.
    u_star : (m,) ndarray
        The equilibrium control used in the shift.
    """

    solution: Solution
    error_before: np.ndarray
    error_after: np.ndarray
    beta: float
    halvings: int
    recomputes: int
    sigma_min: float
    sigma_max: float
    u_star: np.ndarray


class GradientMPC:
    """The gradient-based NMPC (9.9)-(9.13) for ``x(k+1) = f(x(k), u(k))``.

    Parameters
    ----------
    f : callable
        The discrete-time model (9.8), called once on CasADi symbols.
    n, m : int
        State and input dimensions.
    M : int
        Prediction horizon (>= 1).
    beta0 : float
        Initial Armijo step ``beta_0`` (Section 9.4.2: 0.1), > 0.
    beta_min : float
        Smallest step before the variation is recomputed, in ``(0, beta0]``.
    max_recompute : int
        Recomputations of the variation per step (>= 0).
    direction : {"transpose", "newton"}
        ``D = (nabla phi_M)^T`` as (9.11) prints, or ``(nabla phi_M)^dagger`` (Newton).
    u_bounds : (lower, upper), optional
        Saturation limits (Section 9.4.3): every trial ``v`` is projected on the
        box (documented, not silent: the projection is part of the step).
    singular_tol : float
        ``sigma_min / sigma_max`` below which the control is singular.
    on_singular : {"raise", "record"}
    initial_guess : (M, m) array_like or "random" or None
        ``u_{0,M}``: zeros (None, the "zero vectors" of Section 9.3), a given
        array, or ``"random"``: uniform in ``[-guess_scale, guess_scale]`` from
        ``seed`` (Section 9.4.2 "chosen randomly").
    seed : int
    guess_scale : float
    """

    def __init__(self, f: Callable, n: int, m: int, M: int, *, beta0: float = 0.1, beta_min: float = 1e-4,
                 max_recompute: int = 2, direction: str = "transpose", u_bounds: tuple | None = None,
                 singular_tol: float = 1e-9, on_singular: str = "raise", initial_guess=None, seed: int = 0,
                 guess_scale: float = 1.0) -> None:
        check_callable("f", f)
        self.n, self.m = positive_int("n", n), positive_int("m", m)
        self.M = positive_int("M", M)
        self.beta0 = positive_scalar("beta0", beta0)
        self.beta_min = positive_scalar("beta_min", beta_min)
        if self.beta_min > self.beta0:
            raise ValueError(f"beta_min must be <= beta0 = {self.beta0}, got {self.beta_min}")
        self.max_recompute = nonnegative_int("max_recompute", max_recompute)
        self.direction = check_choice("direction", direction, ("transpose", "newton"))
        self.u_box = box_bounds("u_bounds", u_bounds, self.m)
        if self.u_box is not None and np.any(self.u_box[1] - self.u_box[0] <= 0):
            raise ValueError("u_bounds: every upper limit must exceed its lower limit (a torque limit must be > 0)")
        self.singular_tol = positive_scalar("singular_tol", singular_tol)
        self.on_singular = check_choice("on_singular", on_singular, ("raise", "record"))
        self.seed = nonnegative_int("seed", seed)
        self.guess_scale = positive_scalar("guess_scale", guess_scale)
        self._guess_spec = initial_guess
        self._check_guess(initial_guess)
        x = ca.SX.sym("x", self.n)
        U = ca.SX.sym("U", self.m * self.M)
        step_x, xs = x, [x]
        for j in range(self.M):
            step_x = ca.vec(f(step_x, U[j * self.m:(j + 1) * self.m]))
            xs.append(step_x)
        self._phi = ca.Function("phi", [x, U], [step_x, ca.jacobian(step_x, U)])
        self._traj = ca.Function("traj", [x, U], [ca.horzcat(*xs)])
        uu = ca.SX.sym("u", self.m)
        self._f = ca.Function("f", [x, uu], [ca.vec(f(x, uu))])
        self._equilibrium = _equilibrium_solver(f, self.n, self.m)
        self.G, self.F = shift_matrices(self.m, self.M)
        self.reset()

    # ------------------------------------------------------------ state

    def _check_guess(self, g) -> None:
        if g is None or (isinstance(g, str) and g == "random"):
            return
        if isinstance(g, str):
            raise ValueError(f"initial_guess must be None, 'random' or an ({self.M}, {self.m}) array, got {g!r}")
        arr = np.asarray(g, dtype=float)
        if arr.shape != (self.M, self.m) or not np.all(np.isfinite(arr)):
            raise ValueError(f"initial_guess must be a finite ({self.M}, {self.m}) array, got shape {arr.shape}")

    def reset(self) -> None:
        """Back to ``u_{0,M}`` (the initial guess); forget the history."""
        g = self._guess_spec
        if g is None:
            u = np.zeros((self.M, self.m))
        elif isinstance(g, str):
            rng = np.random.default_rng(self.seed)
            u = rng.uniform(-self.guess_scale, self.guess_scale, (self.M, self.m))
        else:
            u = np.array(g, dtype=float)
        self._u = self._project(u.reshape(-1))
        self._k_last: int | None = None
        self._u_star_last: np.ndarray | None = None
        self.history: list[GradientStep] = []
        self.events: list[GradientEvent] = []

    @property
    def instructions(self) -> int:
        """Elementary operations of one evaluation of ``(phi_M, nabla_u phi_M)`` (CasADi's
        ``n_instructions``): a machine-independent measure of the cost of an update, which
        grows with ``M``."""
        return int(self._phi.n_instructions())

    @property
    def control_vector(self) -> np.ndarray:
        """The current ``u_{k,M}`` as ``(M, m)``."""
        return self._u.reshape(self.M, self.m).copy()

    def _project(self, u: np.ndarray) -> np.ndarray:
        if self.u_box is None:
            return u
        lo, hi = (np.tile(b, self.M) for b in self.u_box)
        return np.clip(u, lo, hi)

    def step(self, x, u) -> np.ndarray:
        """The model ``f(x, u)`` numerically."""
        return np.asarray(self._f(np.asarray(x, float), np.asarray(u, float))).reshape(-1)

    def end_point(self, x, inputs) -> tuple[np.ndarray, np.ndarray]:
        """``(phi_M(x, u), nabla_u phi_M(x, u))`` for ``inputs`` ``(M, m)`` (CasADi AD)."""
        x = check_state(x, self.n)
        U = np.asarray(inputs, dtype=float).reshape(-1)
        if U.size != self.M * self.m:
            raise ValueError(f"inputs must have {self.M} x {self.m} entries, got {U.size}")
        e, J = self._phi(x, U)
        return np.asarray(e, dtype=float).reshape(-1), np.asarray(J, dtype=float)

    # ------------------------------------------------------------ one update

    def _direction(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        if self.direction == "transpose":
            return J.T @ e
        return np.linalg.pinv(J) @ e

    def solve(self, x, x_star, *, u_star=None, k: int | None = None) -> GradientStep:
        """One update (9.10)-(9.11) at the measured ``x`` towards ``x^*(k)``, then the shift (9.12).

        Parameters
        ----------
        x : (n,) array_like
            Measured state ``x(k)``.
        x_star : (n,) array_like
            Desired state ``x^*(k)``.
        u_star : (m,) array_like, optional
            Equilibrium control at ``x^*`` (default: :func:`equilibrium_control`).
        k : int, optional
            Current step: the vector is shifted ``k - k_prev`` times since the last call
            (once if unknown).

        Returns
        -------
        GradientStep
        """
        x = check_state(x, self.n)
        x_star = as_vector("x_star", x_star, self.n)
        k = check_step(k)
        t0 = time.perf_counter()
        if u_star is None:
            u_star = self._equilibrium(x_star, self._u_star_last)
        u_star = as_vector("u_star", u_star, self.m)
        if self._k_last is not None:   # the shift (9.12)-(9.13) for the steps elapsed
            shifts = 1 if k is None else max(k - self._k_last, 0)
            for _ in range(min(shifts, self.M)):
                self._u = self._project(self.G @ self._u + self.F @ self._u_star_last)
        U = self._u.copy()
        phi, J = self._phi(x, U)
        phi, J = np.asarray(phi, float).reshape(-1), np.asarray(J, float)
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(J))):   # else the SVD raises LinAlgError
            raise SolveError(f"gradient NMPC: the predicted end point phi_M or its Jacobian is not finite at "
                             f"x = {np.round(x, 6).tolist()}, k = {k} (the model overflows along u_(k,M))",
                             x=x, k=k, status="non_finite")
        e0 = phi - x_star
        svals = np.linalg.svd(J, compute_uv=False)
        s_max = float(svals[0]) if svals.size else 0.0
        s_min = float(svals[-1]) if svals.size >= self.n else 0.0
        status, halvings, recomputes, evals, beta_acc = "decreased", 0, 0, 0, 0.0
        best_U, best_e = U, e0
        if s_max == 0.0 or s_min / s_max < self.singular_tol:
            detail = (f"singular control at k = {k}: nabla_u phi_M has sigma_min/sigma_max = "
                      f"{(s_min / s_max if s_max else 0.0):.3g} < {self.singular_tol:g} (rank < n = {self.n})")
            if self.on_singular == "raise":
                raise SolveError(f"gradient NMPC: {detail}; the Newton step (9.11) is not defined", x=x, k=k,
                                 status="singular_control")
            self.events.append(GradientEvent(k, "singular_control", detail))
            status = "singular_control"
        else:
            Uc, ec, Jc = U, e0, J
            for r in range(self.max_recompute + 1):
                d = self._direction(Jc, ec)
                beta, found = self.beta0, False
                while beta >= self.beta_min:
                    V = self._project(Uc - beta * d)
                    eV = np.asarray(self._phi(x, V)[0], float).reshape(-1) - x_star
                    evals += 1
                    if np.linalg.norm(eV) < np.linalg.norm(best_e):
                        best_U, best_e, beta_acc, found = V, eV, beta, True
                        break
                    beta /= 2
                    halvings += 1
                if found:
                    break
                if r == self.max_recompute:
                    break
                recomputes += 1   # re-linearise at the last trial point
                Uc = V
                phi_c, Jc = self._phi(x, Uc)
                ec = np.asarray(phi_c, float).reshape(-1) - x_star
                Jc = np.asarray(Jc, float)
            if best_U is U:
                status = "no_decrease"
                self.events.append(GradientEvent(k, "no_decrease", (
                    f"no trial of the Armijo rule decreased ||e_M|| = {np.linalg.norm(e0):.3g} at k = {k} "
                    f"({halvings} halvings, {recomputes} recomputations); u_(k,M) kept")))
        self._u = best_U
        if k is None:   # unknown step: count calls
            k_now = 0 if self._k_last is None else self._k_last + 1
        else:
            k_now = k
        self._k_last, self._u_star_last = k_now, u_star
        inputs = best_U.reshape(self.M, self.m)
        states = np.asarray(self._traj(x, best_U), float).T
        sol = Solution(inputs=inputs, states=states, cost=0.5 * float(best_e @ best_e), status=status,
                       success=status == "decreased", iterations=evals, solve_time=time.perf_counter() - t0, k=k,
                       parameters=x_star.copy())
        rec = GradientStep(solution=sol, error_before=e0, error_after=best_e, beta=beta_acc, halvings=halvings,
                           recomputes=recomputes, sigma_min=s_min, sigma_max=s_max, u_star=u_star)
        self.history.append(rec)
        return rec

    def plan(self, x, x_star, *, u_star=None, k: int | None = None) -> Plan:
        """:meth:`solve` as the loop's :class:`~etmpc.control.Plan`: ``v_{k,M}`` and its predicted states."""
        rec = self.solve(x, x_star, u_star=u_star, k=k)
        s = rec.solution
        return Plan(inputs=s.inputs, reference=s.states, hold=False, cost=s.cost, status=s.status)

    def controller(self, target: Callable[[np.ndarray, int], np.ndarray]):
        """``controller(x, k) -> Plan`` for :func:`etmpc.simulate.simulate` with ``x^*(k) = target(x, k)``.

        Use it with ``PeriodicTrigger(1)``: the first input is applied, the vector
        shifted and updated again at the next step (Section 9.3).
        """
        check_callable("target", target)

        def controller(x: np.ndarray, k: int) -> Plan:
            return self.plan(x, target(x, k), k=k)

        return controller

    def predict(self, x, inputs) -> np.ndarray:
        """States along ``inputs`` from ``x`` (the model, step by step)."""
        return rollout(self.step, x, inputs)
