"""The one controller interface: the :class:`Plan` a controller hands to the loop,
the :class:`Solution` of one optimal control problem, and the :class:`Controller`
protocol with one adapter, :func:`as_controller`, from any MPC object to it.

Every MPC class of :mod:`etmpc.control` (``LinearMPC``, ``NonlinearMPC``,
``PWAMPC``) returns a :class:`Solution` from ``solve(x, *, k=None)`` and raises
:class:`etmpc.errors.SolveError` (naming ``x``, ``k`` and the solver status) when
the OCP is not solved. The helpers shared by the three classes live here too:
the state and step checks, the one rollout of a model along an input sequence
(:func:`rollout`) and the parsing of a polyhedral terminal set ``(H, h)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from .._validation import as_matrix, as_vector, check_callable, check_choice, nonnegative_int
from ..errors import SolveError

__all__ = ["BOUND_TOL", "Controller", "Plan", "Solution", "as_controller", "rollout"]

#: Default tolerance on the constraints of a solution marked optimal (``bound_tol`` of
#: :class:`~etmpc.control.LinearMPCSettings` and :class:`~etmpc.control.QPSettings`): a bound ``b``
#: may be exceeded by at most ``BOUND_TOL * max(1, |b|)``. Clarabel and polished OSQP stay below
#: ``1e-9`` on the book's problems; SCS (``1e-5``) and unpolished OSQP at cvxpy's ``eps = 1e-5``
#: can exceed it, and are then refused rather than returned as optimal.
BOUND_TOL = 1e-6


@dataclass(frozen=True)
class Plan:
    """What a controller returns at a triggering instant ``k_i``.

    Attributes
    ----------
    inputs : (L, m) ndarray
        ``u(k_i), ..., u(k_i + L - 1)``.
    reference : (L or L+1, n) ndarray
        States the error is measured against: ``e(k_i + j) = reference[j] - x(k_i + j)``.
    hold : bool
        If True the last input and reference are held once the plan runs out
        (zero-order hold, e.g. ``u = Kx(k_i)`` with ``L = 1``); if False, running
        out of the plan forces a new evaluation.
    cost : float or None
        Optimal cost of the evaluation, if the controller has one.
    status : str or None
        The solver's status of the evaluation (:attr:`Solution.status`), if the
        controller solved an OCP.
    gains : (L, m, n) ndarray or None
        Feedback on the deviation from the reference between updates: the input
        applied at ``k_i + j`` is ``inputs[j] + gains[j] (x - reference[j])``
        (the neighbouring-extremal correction ``u* + K* dx`` of (5.7), (5.11) and
        Algorithm 3). ``None`` (default): the inputs run open loop.
    sensitivity : object or None
        Where the gains come from (a :class:`~etmpc.control.NeighbouringExtremal`),
        for rules that check their validity along the interval; ``None`` otherwise.
    """

    inputs: np.ndarray
    reference: np.ndarray
    hold: bool = False
    cost: float | None = None
    status: str | None = None
    gains: np.ndarray | None = None
    sensitivity: Any = None

    def __post_init__(self) -> None:
        u = np.asarray(self.inputs, dtype=float)
        r = np.asarray(self.reference, dtype=float)
        if u.ndim != 2 or r.ndim != 2:
            raise ValueError(
                f"inputs and reference must be 2-D (steps x dimension), got shapes {u.shape} and {r.shape}; "
                "wrap a single step as x[None, :]"
            )
        if u.size == 0:
            raise ValueError("a plan needs at least one input")
        if r.size == 0:
            raise ValueError("a plan needs at least one reference state")
        if not self.hold and r.shape[0] < u.shape[0]:
            raise ValueError(
                f"a non-hold plan needs a reference state for every input: {u.shape[0]} inputs, "
                f"{r.shape[0]} reference states"
            )
        if self.status is not None and not isinstance(self.status, str):
            raise TypeError(f"status must be a str or None, got {type(self.status).__name__}")
        if self.gains is not None:
            G = np.asarray(self.gains, dtype=float)
            if G.shape != (u.shape[0], u.shape[1], r.shape[1]):
                raise ValueError(f"gains must have shape (L, m, n) = {(u.shape[0], u.shape[1], r.shape[1])} "
                                 f"(one m x n gain per input), got {G.shape}")
            if not np.all(np.isfinite(G)):
                raise ValueError("gains must be finite")
            object.__setattr__(self, "gains", G)
        object.__setattr__(self, "inputs", u)
        object.__setattr__(self, "reference", r)

    @property
    def length(self) -> int | None:
        """Steps the plan covers; ``None`` if held indefinitely."""
        return None if self.hold else self.inputs.shape[0]

    def input_at(self, j: int, e: np.ndarray | None = None) -> np.ndarray:
        """Input at ``k_i + j``; with :attr:`gains`, corrected by the error ``e = reference[j] - x``.

        ``inputs[j] - gains[j] e``, i.e. ``u*_j + K*_j (x - x^_j)``. A plan with
        gains needs ``e``.
        """
        i = min(j, self.inputs.shape[0] - 1) if self.hold else j
        if self.gains is None:
            return self.inputs[i]
        if e is None:
            raise ValueError("this plan has feedback gains: pass the error e = reference[j] - x")
        return self.inputs[i] - self.gains[i] @ np.asarray(e, dtype=float).reshape(-1)

    def reference_at(self, j: int) -> np.ndarray:
        """Reference state at ``k_i + j``."""
        return self.reference[min(j, self.reference.shape[0] - 1)]


@dataclass(frozen=True)
class Solution:
    """Solution of one optimal control problem: (2.34), (3.5a)-(3.5b) or Section 3.5's MILP.

    Attributes
    ----------
    inputs : (N, m) ndarray
        Optimal ``u*(k|k), ..., u*(k+N-1|k)``.
    states : (N+1, n) ndarray
        The solver's predicted ``x^(k|k) = x, ..., x^(k+N|k)``.
    cost : float
        The optimal cost ``V_N^*(x)`` / ``J_N^*(x)``.
    status : str
        The solver's status (cvxpy's ``"optimal"``, ipopt's ``"Solve_Succeeded"``, ...).
    success : bool
        Whether the solver reported success (always True: a failure raises
        :class:`~etmpc.errors.SolveError`; kept for the record).
    iterations : int or None
        Solver iterations, where the solver reports them.
    solve_time : float
        Wall-clock seconds of the solver call (information only).
    k : int or None
        The step passed to ``solve``.
    lam_g, lam_x : ndarray or None
        Multipliers of the constraints ``g`` and of the variable bounds
        (``NonlinearMPC``: CasADi's ``lam_g``/``lam_x``, in the layout of
        :class:`~etmpc.control.transcription.MultipleShootingOCP`; ``LinearMPC``:
        ``lam_g`` holds cvxpy's dual values, see :meth:`LinearMPC.solve`).
    gradient : (n,) ndarray or None
        ``dV_N^*/dx`` from the multiplier of the constraint ``x_0 = x``
        (``LinearMPC`` and ``NonlinearMPC``).
    modes : (N,) int ndarray or None
        Mode of ``x^(k+i|k)``, ``i = 0..N-1`` (``PWAMPC``).
    parameters : ndarray or None
        The parameter vector the OCP was solved with (``NonlinearMPC``: ``x``,
        the margins and the terminal level), for :func:`solution_sensitivity`.
    """

    inputs: np.ndarray
    states: np.ndarray
    cost: float
    status: str
    success: bool = True
    iterations: int | None = None
    solve_time: float = 0.0
    k: int | None = None
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    gradient: np.ndarray | None = None
    modes: np.ndarray | None = None
    parameters: np.ndarray | None = None


class Controller(Protocol):
    """A controller: ``controller(x, k) -> Plan``."""

    def __call__(self, x: np.ndarray, k: int) -> Plan: ...


# ------------------------------------------------------------------ shared helpers


def check_state(x, n: int) -> np.ndarray:
    """``x`` as a finite ``(n,)`` float array (TypeError/ValueError naming ``x`` otherwise)."""
    return as_vector("x", x, n)


def check_step(k) -> int | None:
    """``k`` as a non-negative ``int``, or ``None``."""
    return None if k is None else nonnegative_int("k", k)


def solve_error(label: str, x: np.ndarray, k: int | None, status: str, detail: str = "", *,
                iterations: int | None = None) -> SolveError:
    """The one :class:`SolveError` of the MPC classes: it names ``x``, ``k`` and the status.

    ``detail`` ends the message (after ``status '...'``), so ``str(err).split(': ')[-1]``
    is ``"status '<status>'<detail>"``.
    """
    return SolveError(
        f"{label} OCP not solved at x = {np.round(x, 6).tolist()}, k = {k}: status '{status}'{detail}",
        x=x, k=k, status=status, iterations=iterations,
    )


def constraint_violation(x: np.ndarray, inputs: np.ndarray, states: np.ndarray, *, u_box=None, x_box=None,
                         polytope=None, ellipsoid=None) -> tuple[str, float]:
    """The most violated constraint of a solution of (2.34) and its violation relative to the bound's scale.

    The constraints are ``x_0 = x`` (relative to ``max(1, |x_i|)``), the input box
    ``lower <= u_j <= upper`` and the state box on ``x_1..x_N`` (relative to
    ``max(1, |bound|)``), the polyhedral terminal set ``H x_N <= h`` (relative to
    ``max(1, |h_i|, |H_i| |x_N|)``) and the ellipsoid ``x_N' P_f x_N <= level``
    given as ``(P_f, level)`` (relative to ``max(1, level)``). A non-finite input
    or state counts as an infinite violation.

    Returns
    -------
    (label, violation) : (str, float)
        ``("", 0.0)`` if nothing is violated; otherwise e.g. ``("u_upper[j=3, 0]", 3.5e-06)``.

    Examples
    --------
    >>> constraint_violation(np.zeros(1), np.array([[1.0000035]]), np.zeros((2, 1)),
    ...                      u_box=(np.array([-1.0]), np.array([1.0])))
    ('u_upper[j=0, 0]', 3.5...e-06)
    """
    inputs, states = np.asarray(inputs, dtype=float), np.asarray(states, dtype=float)
    if not (np.all(np.isfinite(inputs)) and np.all(np.isfinite(states))):
        return "a finite solution (the solver returned NaN or inf)", math.inf
    found = [("", 0.0)]

    def add(name: str, values: np.ndarray, limit: np.ndarray, sign: float, scale: np.ndarray,
            first: int = 0) -> None:
        rel = np.maximum(sign * (values - limit), 0.0) / scale   # (rows, cols); only the worst gets a label
        if rel.size:
            q = int(np.argmax(rel))
            cols = values.shape[1]
            label = f"{name}[j={q // cols + first}, {q % cols}]" if first >= 0 else f"{name} (entry {q})"
            found.append((label, float(rel.reshape(-1)[q])))

    add("x_0 = x", states[:1], x[None, :], 1.0, np.maximum(1.0, np.abs(x)), -1)
    add("x_0 = x", states[:1], x[None, :], -1.0, np.maximum(1.0, np.abs(x)), -1)
    for name, box, values, first in (("u", u_box, inputs, 0), ("x", x_box, states[1:], 1)):
        if box is not None:
            lo, hi = (np.asarray(b, dtype=float) for b in box)
            with np.errstate(invalid="ignore"):  # an infinite bound is never violated
                add(f"{name}_lower", values, lo[None, :], -1.0, np.maximum(1.0, np.abs(lo)), first)
                add(f"{name}_upper", values, hi[None, :], 1.0, np.maximum(1.0, np.abs(hi)), first)
    xN = states[-1]
    if polytope is not None:
        H, h = polytope
        scale = np.maximum(np.maximum(1.0, np.abs(h)), np.abs(H) @ np.abs(xN))
        rel = np.maximum(H @ xN - h, 0.0) / scale
        if rel.size:
            r = int(np.argmax(rel))
            found.append((f"terminal_set[{r}]", float(rel[r])))
    if ellipsoid is not None:
        Pf, level = ellipsoid
        found.append(("terminal_level", max(float(xN @ Pf @ xN) - level, 0.0) / max(1.0, level)))
    label, worst = max(found, key=lambda item: item[1])
    return (label, worst) if worst > 0.0 else ("", 0.0)


def check_feasible(label: str, x: np.ndarray, k: int | None, status: str, inputs, states, *, tol: float,
                   iterations: int | None = None, **constraints) -> None:
    """Raise :class:`SolveError` unless a solution marked optimal satisfies its constraints within ``tol``.

    ``constraints`` are those of :func:`constraint_violation`. The error's
    status is ``"constraint violation"`` and its message names the constraint,
    the violation, the solver's own status and ``tol`` (``settings.bound_tol``).
    Nothing is clipped: within ``tol`` the solution is returned as the solver
    gave it.
    """
    where, worst = constraint_violation(x, inputs, states, **constraints)
    if worst > tol:
        raise solve_error(
            label, np.array(x, dtype=float), k, "constraint violation",
            f": the solver reported '{status}' but {where} is violated by {worst:.3g} (relative to the "
            f"bound's scale) > settings.bound_tol = {tol:.3g}; tighten the solver's tolerances or raise "
            "bound_tol", iterations=iterations)


def polyhedron(name: str, value, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate a polyhedron ``{x : H x <= h}`` given as ``(H, h)`` in ``R^n``.

    Raises
    ------
    TypeError
        If ``value`` is not a pair.
    ValueError
        Naming ``name``, for a wrong shape or non-finite entries.

    Examples
    --------
    >>> H, h = polyhedron("terminal_set", (np.eye(2), [1.0, 1.0]), 2)
    >>> h.tolist()
    [1.0, 1.0]
    """
    if not (isinstance(value, (tuple, list)) and len(value) == 2):
        raise TypeError(f"{name} must be a pair (H, h) for H x <= h, got {type(value).__name__}")
    H = as_matrix(f"{name} H", value[0], (None, n))
    h = as_vector(f"{name} h", value[1])
    if h.size != H.shape[0]:
        raise ValueError(f"{name}: H has {H.shape[0]} rows but h has {h.size} entries")
    return H, h


def rollout(step: Callable, x0, inputs, *, hold_nonfinite: bool = False) -> np.ndarray:
    """States ``x_0 = x0, x_{j+1} = step(x_j, u_j)`` under ``inputs`` (the nominal ``x^(k+j|k)``).

    Parameters
    ----------
    step : callable
        ``step(x, u) -> x+`` on float arrays.
    x0 : (n,) array_like
    inputs : (L, m) array_like
    hold_nonfinite : bool
        If True a non-finite successor is replaced by its predecessor (used to
        continue a warm-start guess past a model blow-up).

    Returns
    -------
    (L+1, n) ndarray

    Examples
    --------
    >>> rollout(lambda x, u: 0.5 * x + u, [2.0], [[0.0], [1.0]]).ravel().tolist()
    [2.0, 1.0, 1.5]
    """
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    inputs = np.asarray(inputs, dtype=float)
    states = np.empty((inputs.shape[0] + 1, x0.size))
    states[0] = x0
    for j in range(inputs.shape[0]):
        nxt = np.asarray(step(states[j], inputs[j]), dtype=float).reshape(-1)
        states[j + 1] = states[j] if hold_nonfinite and not np.all(np.isfinite(nxt)) else nxt
    return states


def as_controller(mpc: Any, *, reference: str = "rollout", hold_first: bool = False,
                  **solve_kwargs) -> Controller:
    """The loop's :class:`Controller` (``controller(x, k) -> Plan``) from any MPC object.

    At each evaluation ``mpc.solve(x, k=k, **solve_kwargs)`` is called and its
    :class:`Solution` becomes a :class:`Plan` that carries the cost and the status.

    Parameters
    ----------
    mpc : object
        Anything with ``solve(x, *, k=None, ...) -> Solution`` (and, for
        ``reference="rollout"``, ``step(x, u)``): ``LinearMPC``,
        ``NonlinearMPC``, ``PWAMPC``. If it also has ``predict(x, inputs)``, that
        gives the rollout in one call (``NonlinearMPC.predict``: the same
        numbers as :func:`rollout` of ``step``, bit for bit).
    reference : {"rollout", "solver"}
        The states the error (3.4) is measured against. ``"rollout"``: the
        model ``mpc.step`` integrated from ``x`` with the optimal inputs (the
        nominal ``x^(k+j|k)`` of Chapter 1; a nominal plant then has exactly zero
        error). ``"solver"``: the solver's predicted states, which satisfy the
        dynamics only to the solver's tolerance.
    hold_first : bool
        If True, only ``kappa_N(x(k_i)) = u*(k_i|k_i)`` is held and the error is
        ``e = x(k_i) - x(k)``, as in (2.6) and (2.35) of Section 2.5; ``reference``
        is then not used. If False, the whole optimal sequence runs open loop
        (Algorithm 2).
    **solve_kwargs
        Passed to every ``mpc.solve`` (e.g. ``margins``, ``terminal_level``).

    Examples
    --------
    >>> from etmpc.control import LinearMPC
    >>> mpc = LinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=2, P=[[1.0]])
    >>> plan = as_controller(mpc, hold_first=True)(np.array([1.0]), 0)
    >>> plan.hold, plan.status
    (True, 'optimal')
    """
    check_choice("reference", reference, ("rollout", "solver"))
    if not isinstance(hold_first, (bool, np.bool_)):
        raise TypeError(f"hold_first must be a bool, got {hold_first!r}")
    check_callable("mpc.solve", getattr(mpc, "solve", None))
    if reference == "rollout" and not hold_first:
        check_callable("mpc.step (needed for reference='rollout')", getattr(mpc, "step", None))
    predict = getattr(mpc, "predict", None)
    if not callable(predict):
        def predict(x, inputs):
            return rollout(mpc.step, x, inputs)

    def controller(x: np.ndarray, k: int) -> Plan:
        sol = mpc.solve(x, k=k, **solve_kwargs)
        if hold_first:
            return Plan(inputs=sol.inputs[:1], reference=x[None, :], hold=True, cost=sol.cost,
                        status=sol.status)
        ref = sol.states if reference == "solver" else predict(x, sol.inputs)
        return Plan(inputs=sol.inputs, reference=ref, hold=False, cost=sol.cost, status=sol.status)

    return controller
