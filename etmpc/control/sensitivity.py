"""Parametric sensitivity of a solved OCP: ``d u* / d x0`` and ``d X* / d x0`` (Chapters 5 and 9).

At a solution ``w*`` of an OCP with multipliers ``lam`` that satisfies LICQ,
strict complementarity and the second-order sufficient conditions, the active
set stays the same near ``x0`` and ``w*(x0)`` is differentiable (Fiacco's
theorem). Differentiating the KKT conditions with the active constraints
``c_A(w, p) = 0`` held gives the linear system

.. math::

    \\begin{bmatrix} \\nabla^2_{ww} \\mathcal L & \\nabla_w c_A^\\top \\\\
                     \\nabla_w c_A & 0 \\end{bmatrix}
    \\begin{bmatrix} \\mathrm d w / \\mathrm d p \\\\ \\mathrm d \\lambda_A / \\mathrm d p \\end{bmatrix}
    = - \\begin{bmatrix} \\nabla^2_{wp} \\mathcal L \\\\ \\nabla_p c_A \\end{bmatrix},

the discrete-time neighbouring-extremal equations (5.28)-(5.34) of Section 5.7
in one block: ``dU_dx0[0]`` is the gain ``K*(k)`` of (5.7) at ``j = 0``. The
active set is read from the multipliers *and* the slacks (a constraint is active
when its multiplier exceeds ``active_tol`` relative to the largest and its slack
is below ``bound_tol``; where the two disagree, :class:`~etmpc.errors.DegenerateSolutionError`
is raised rather than a gain computed on a guessed active set); a constraint at its
bound with a zero multiplier is *weakly* active, and there the derivative is
only one-sided: :attr:`Sensitivity.weakly_active` names them, so that a caller
can see when the result is only valid locally or not at all.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .._validation import positive_scalar
from ..errors import DegenerateSolutionError
from .base import Solution
from .linear import LinearMPC
from .nonlinear import NonlinearMPC

__all__ = ["NeighbouringExtremal", "Sensitivity", "StageSensitivity", "neighbouring_extremal", "solution_sensitivity"]


@dataclass(frozen=True)
class Sensitivity:
    """First-order sensitivity of an optimal solution to the initial state ``x0``.

    Attributes
    ----------
    dU_dx0 : (N, m, n) ndarray
        ``d u*_j / d x0``.
    dX_dx0 : (N+1, n, n) ndarray
        ``d x*_j / d x0`` (``dX_dx0[0]`` is the identity).
    active : tuple of str
        The inequality constraints and bounds held at their bound (nonzero
        multiplier), e.g. ``"u_bounds[j=0, 0]"``: the active set the derivative assumes.
    weakly_active : tuple of str
        Constraints at their bound with a (near) zero multiplier: where these
        exist, ``w*(x0)`` has a kink and the derivative holds on one side only.
    """

    dU_dx0: np.ndarray
    dX_dx0: np.ndarray
    active: tuple[str, ...]
    weakly_active: tuple[str, ...]

    @property
    def du0_dx0(self) -> np.ndarray:
        """``d u*_0 / d x0``, shape ``(m, n)``: the gain of the first input (``K*(k)`` of (5.7))."""
        return self.dU_dx0[0]

    def correction(self, dx) -> np.ndarray:
        """First-order correction ``du_j = (d u*_j / d x0) dx`` of the inputs, shape ``(N, m)`` (5.7)."""
        return self.dU_dx0 @ np.asarray(dx, dtype=float).reshape(-1)


@dataclass(frozen=True)
class _KKTData:
    """The pieces of the KKT system of one solved OCP (internal).

    ``J_in`` rows are the inequalities and bounds; ``sign_in`` makes
    ``sign_in * (J_in dw)`` the first-order change of their slack (positive =
    feasible side); ``dyn_rows[j]`` are the rows of ``J_eq`` of the dynamics
    ``x_j - f(x_{j-1}, u_{j-1}) = 0`` (``j = 1..N``) and ``init_rows`` those of
    ``x_0 - x = 0``; ``L_wx0``, ``C_eq_x0`` and ``C_in_x0`` the derivatives of the
    Lagrangian gradient and of the constraints in ``x0``.
    """

    H: np.ndarray
    J_eq: np.ndarray
    J_in: np.ndarray
    lam_in: np.ndarray
    slack_in: np.ndarray
    sign_in: np.ndarray
    labels: tuple[str, ...]
    L_wx0: np.ndarray
    C_eq_x0: np.ndarray
    C_in_x0: np.ndarray
    dyn_rows: tuple[np.ndarray, ...]
    idx_U: np.ndarray
    idx_X: np.ndarray


def _active_sets(data: _KKTData, active_tol: float, bound_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the strongly active and the weakly active inequalities; raise where slack and multiplier disagree.

    A constraint is *strongly active* only if its multiplier says so (``|lam| >
    active_tol * max(1, largest |lam|)``) **and** its slack does (``slack <=
    bound_tol``); *inactive* if neither; *weakly active* if it sits at its bound
    with a negligible multiplier. The fourth case, a multiplier on a constraint
    away from its bound, violates complementarity: the solution is not accurate
    enough to tell the active set (an interior-point solver leaves ``lam ~ mu /
    slack`` on inactive bounds), and no gain is computed from a guess.

    Raises
    ------
    DegenerateSolutionError
        Naming the constraints whose slack and multiplier disagree.
    """
    lam_in = np.abs(np.asarray(data.lam_in, dtype=float))
    slack = np.asarray(data.slack_in, dtype=float)
    has_multiplier = lam_in > active_tol * max(1.0, float(lam_in.max(initial=0.0)))
    tight = slack <= bound_tol
    conflict = has_multiplier & ~tight
    if conflict.any():
        idx = np.flatnonzero(conflict)
        detail = ", ".join(f"{data.labels[i]} (slack {slack[i]:.2g}, multiplier {lam_in[i]:.2g})" for i in idx[:5])
        raise DegenerateSolutionError(
            f"slack and multiplier disagree for {detail}{' ...' if idx.size > 5 else ''}: a multiplier above "
            f"active_tol = {active_tol:.1g} (relative) on a constraint {bound_tol:.1g} or more away from its bound "
            "violates complementarity, so the active set, hence the gain, cannot be trusted; re-solve the OCP "
            "with tighter solver tolerances (LinearMPC: e.g. solver_options={'tol_gap_abs': 1e-12, "
            "'tol_gap_rel': 1e-12, 'tol_feas': 1e-12} for Clarabel) or raise active_tol",
            constraints=_labels_of(data, conflict))
    return has_multiplier & tight, ~has_multiplier & tight


def _solve_kkt(data: _KKTData, strong: np.ndarray, L_wp: np.ndarray, C_eq: np.ndarray,
               C_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(dw/dp, d lam_A/dp)`` of the KKT system with the strongly active inequalities held."""
    A = np.vstack([data.J_eq, data.J_in[strong]])
    C = np.vstack([C_eq, C_in[strong]])
    nw, r = data.H.shape[0], A.shape[0]
    M = np.block([[data.H, A.T], [A, np.zeros((r, r))]])
    try:
        # symmetric indefinite (LDL') solve; LAPACK's condition estimate turns a
        # numerically singular matrix into a LinAlgWarning, raised here
        with warnings.catch_warnings():
            warnings.simplefilter("error", scipy.linalg.LinAlgWarning)
            sol = scipy.linalg.solve(M, -np.vstack([L_wp, C]), assume_a="sym")
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning) as exc:
        names = tuple(data.labels[i] for i in np.flatnonzero(strong))
        raise DegenerateSolutionError(
            "the KKT matrix of this solution is singular: LICQ or the second-order sufficient conditions "
            f"fail with the active set {list(names)}; the solution is not differentiable in x0 here",
            constraints=names) from exc
    n_eq = data.J_eq.shape[0]
    return sol[:nw], sol[nw + n_eq:]


def _labels_of(data: _KKTData, mask: np.ndarray) -> tuple[str, ...]:
    return tuple(data.labels[i] for i in np.flatnonzero(mask))


def _nonlinear(mpc: NonlinearMPC, sol: Solution) -> _KKTData:
    ocp = mpc.transcription
    if sol.lam_g is None or sol.lam_x is None or sol.parameters is None:
        raise ValueError("solution must come from NonlinearMPC.solve (it needs lam_g, lam_x and parameters)")
    w = ocp.initial_point(sol.states, sol.inputs)
    values = ocp.kkt_functions()(w, sol.parameters, sol.lam_g)
    H, J_g, L_wp, G_p, g = (np.asarray(v, dtype=float) for v in values)
    g = g.reshape(-1)
    eq = ocp.equality
    ineq = np.flatnonzero(~eq)
    bounded = np.flatnonzero(np.isfinite(ocp.lbx) | np.isfinite(ocp.ubx))
    eye = np.eye(w.size)
    lower_g = g[ineq] - ocp.lbg[ineq] <= ocp.ubg[ineq] - g[ineq]
    slack_g = np.minimum(g[ineq] - ocp.lbg[ineq], ocp.ubg[ineq] - g[ineq])
    lower_x = w[bounded] - ocp.lbx[bounded] <= ocp.ubx[bounded] - w[bounded]
    slack_x = np.minimum(w[bounded] - ocp.lbx[bounded], ocp.ubx[bounded] - w[bounded])
    side = np.where(lower_x, "lower", "upper")
    labels = [ocp.label(i) for i in ineq] + [f"{ocp.bound_label(i)} {s}" for i, s in zip(bounded, side)]
    eq_rows = np.flatnonzero(eq)
    where = {int(r): q for q, r in enumerate(eq_rows)}
    dyn_rows = tuple(np.array([where[r] for r in range(*ocp.block("dynamics", j - 1).indices(g.size))])
                     for j in range(1, ocp.N + 1))
    return _KKTData(
        H=H, J_eq=J_g[eq], J_in=np.vstack([J_g[ineq], eye[bounded]]),
        lam_in=np.concatenate([sol.lam_g[ineq], sol.lam_x[bounded]]),
        slack_in=np.concatenate([slack_g, slack_x]),
        sign_in=np.concatenate([np.where(lower_g, 1.0, -1.0), np.where(lower_x, 1.0, -1.0)]),
        labels=tuple(labels), L_wx0=L_wp[:, ocp.p_x0], C_eq_x0=G_p[eq][:, ocp.p_x0],
        C_in_x0=np.vstack([G_p[ineq], np.zeros((bounded.size, G_p.shape[1]))])[:, ocp.p_x0],
        dyn_rows=dyn_rows, idx_U=ocp.idx_U, idx_X=ocp.idx_X)


def _linear(mpc: LinearMPC, sol: Solution) -> _KKTData:
    """The QP (2.34) with ``w = [x_0; ..; x_N; u_0; ..; u_{N-1}]``."""
    if sol.lam_g is None:
        raise ValueError("solution must come from LinearMPC.solve with a solver that returns dual values")
    n, m, N = mpc.n, mpc.m, mpc.N
    nx = n * (N + 1)
    idx_X = np.arange(nx).reshape(N + 1, n)
    idx_U = nx + np.arange(m * N).reshape(N, m)
    nw = nx + m * N
    w = np.concatenate([sol.states.reshape(-1), sol.inputs.reshape(-1)])
    H = np.zeros((nw, nw))
    for j in range(N):
        H[np.ix_(idx_X[j], idx_X[j])] = 2 * mpc.Q
        H[np.ix_(idx_U[j], idx_U[j])] = 2 * mpc.R
    H[np.ix_(idx_X[N], idx_X[N])] = 2 * mpc.P
    J_eq = np.zeros((n * (N + 1), nw))
    C_eq = np.zeros((n * (N + 1), n))
    J_eq[np.ix_(range(n), idx_X[0])] = np.eye(n)  # x_0 - x0 = 0
    C_eq[:n] = -np.eye(n)
    for j in range(N):  # x_{j+1} - A x_j - B u_j = 0
        rows = range(n * (j + 1), n * (j + 2))
        J_eq[np.ix_(rows, idx_X[j + 1])] = np.eye(n)
        J_eq[np.ix_(rows, idx_X[j])] = -mpc.A
        J_eq[np.ix_(rows, idx_U[j])] = -mpc.B
    rows_J, lam, slack, sign, labels = [], [], [], [], []
    eye = np.eye(nw)
    for name, start, stop in mpc.constraint_layout:
        dual = sol.lam_g[start:stop]
        if name in ("u_lower", "u_upper", "x_lower", "x_upper"):
            box = mpc._u_box if name[0] == "u" else mpc._x_box
            idx = (idx_U if name[0] == "u" else idx_X[1:]).reshape(-1)  # column-major = stage by stage
            bound = np.tile(box[0] if name.endswith("lower") else box[1], N)
            rows_J.append(eye[idx])
            slack.append(np.abs(w[idx] - bound))
            sign.append(np.full(idx.size, 1.0 if name.endswith("lower") else -1.0))
            first = 0 if name[0] == "u" else 1
            size = m if name[0] == "u" else n
            labels += [f"{name[0]}_bounds[j={q // size + first}, {q % size}] {name[2:]}"
                       for q in range(idx.size)]
        elif name == "terminal_set":
            Hf, hf = mpc._polytope
            J = np.zeros((hf.size, nw))
            J[:, idx_X[N]] = Hf
            rows_J.append(J)
            slack.append(hf - Hf @ sol.states[N])
            sign.append(-np.ones(hf.size))
            labels += [f"terminal_set[{r}]" for r in range(hf.size)]
        elif name == "terminal_level":
            Pf, xN = mpc._ellipsoid, sol.states[N]
            H[np.ix_(idx_X[N], idx_X[N])] += 2 * float(dual[0]) * Pf
            J = np.zeros((1, nw))
            J[0, idx_X[N]] = 2 * Pf @ xN
            rows_J.append(J)
            slack.append(np.array([abs(float(mpc._level_p.value) - xN @ Pf @ xN)]))
            sign.append(-np.ones(1))
            labels.append("terminal_level")
        else:
            continue
        lam.append(dual)
    J_in = np.vstack(rows_J) if rows_J else np.zeros((0, nw))
    cat = lambda parts: np.concatenate(parts) if parts else np.zeros(0)  # noqa: E731
    dyn_rows = tuple(np.arange(n * j, n * (j + 1)) for j in range(1, N + 1))
    # cvxpy's duals are >= 0 for g(w) <= 0; in L = f + mu' (J_in w) a lower bound
    # (sign +1) has mu = -lambda and an upper one mu = +lambda
    return _KKTData(H=H, J_eq=J_eq, J_in=J_in, lam_in=-cat(sign) * cat(lam), slack_in=cat(slack), sign_in=cat(sign),
                    labels=tuple(labels), L_wx0=np.zeros((nw, n)), C_eq_x0=C_eq,
                    C_in_x0=np.zeros((J_in.shape[0], n)), dyn_rows=dyn_rows, idx_U=idx_U, idx_X=idx_X)


def _kkt_data(mpc, solution: Solution) -> _KKTData:
    if not isinstance(mpc, (NonlinearMPC, LinearMPC)):
        raise TypeError(f"mpc must be a NonlinearMPC or a LinearMPC, got {type(mpc).__name__}")
    if not isinstance(solution, Solution):
        raise TypeError(f"solution must be a Solution, got {type(solution).__name__}")
    if solution.inputs.shape != (mpc.N, mpc.m) or solution.states.shape != (mpc.N + 1, mpc.n):
        raise ValueError(f"solution does not belong to mpc: inputs {solution.inputs.shape} and states "
                         f"{solution.states.shape}, expected ({mpc.N}, {mpc.m}) and ({mpc.N + 1}, {mpc.n})")
    return (_nonlinear if isinstance(mpc, NonlinearMPC) else _linear)(mpc, solution)


def solution_sensitivity(mpc, solution: Solution, *, active_tol: float = 1e-6,
                         bound_tol: float = 1e-6) -> Sensitivity:
    """``d u*/d x0`` and ``d X*/d x0`` of a solved OCP, from its KKT system at the solution.

    Parameters
    ----------
    mpc : NonlinearMPC or LinearMPC
        The controller that produced ``solution``.
    solution : Solution
        From ``mpc.solve``; its multipliers fix the active set.
    active_tol : float
        An inequality (or bound) is active when ``|multiplier| > active_tol *
        max(1, largest |multiplier|)`` and its slack is at most ``bound_tol``.
    bound_tol : float
        A constraint is at its bound when its slack is at most this: with a
        negligible multiplier it is reported as weakly active; with a multiplier
        above ``active_tol`` but a larger slack, slack and multiplier disagree and
        :class:`~etmpc.errors.DegenerateSolutionError` is raised.

    Returns
    -------
    Sensitivity

    Raises
    ------
    TypeError
        If ``mpc`` is neither a ``NonlinearMPC`` nor a ``LinearMPC`` (a PWA MILP
        is piecewise affine in ``x0``; it has no KKT system).
    ValueError
        If ``solution`` lacks the multipliers.
    DegenerateSolutionError
        (a ``ValueError``) If the KKT matrix is singular (LICQ or second-order
        sufficiency fails), or a constraint has a multiplier above ``active_tol``
        but a slack above ``bound_tol`` (near a bound, an interior-point solution
        at default tolerances: ``u0 = -0.99735`` with a multiplier ``1.5e-6`` on
        ``u >= -1`` used to give the gain 0 where finite differences give
        ``[-2.65, -3.44]``): the active set is not known, so no gain is returned.

    Notes
    -----
    ``NonlinearMPC``: the Hessian of the Lagrangian and the constraint Jacobians
    come from CasADi (:meth:`MultipleShootingOCP.kkt_functions`) at the primal
    solution and ``lam_g``; active bounds come from ``lam_x``. The parameters other
    than ``x0`` (margins, level) are held at the values of ``solution``.
    ``LinearMPC``: the QP (2.34) has constant matrices; only the active set, read
    from cvxpy's dual values, depends on the solution. Without active constraints
    ``dU_dx0[0]`` is the finite-horizon LQ gain of the Riccati recursion from the
    terminal weight ``P``.

    Examples
    --------
    >>> from etmpc.control import LinearMPC
    >>> mpc = LinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=1, P=[[1.0]])
    >>> s = solution_sensitivity(mpc, mpc.solve([1.0]))
    >>> round(float(s.du0_dx0[0, 0]), 6), s.active            # u = -x/2
    (-0.5, ())
    """
    active_tol = positive_scalar("active_tol", active_tol)
    bound_tol = positive_scalar("bound_tol", bound_tol, allow_zero=True)
    data = _kkt_data(mpc, solution)
    strong, weak = _active_sets(data, active_tol, bound_tol)
    dw, _ = _solve_kkt(data, strong, data.L_wx0, data.C_eq_x0, data.C_in_x0)
    return Sensitivity(dU_dx0=dw[data.idx_U], dX_dx0=dw[data.idx_X], active=_labels_of(data, strong),
                       weakly_active=_labels_of(data, weak))


# ---------------------------------------------------------------- Chapter 5: K*(k+j)


@dataclass(frozen=True)
class StageSensitivity:
    """First-order behaviour of the tail OCP from stage ``j`` under a deviation ``dx`` of ``x_j``.

    Attributes
    ----------
    stage : int
        ``j``.
    gain : (m, n) ndarray
        ``K*(k+j)`` of (5.7)/(5.54): ``du_j = gain dx``.
    dW : (n_tail, n) ndarray
        Derivative of the tail's decision variables (``x_j..x_N``, ``u_j..u_{N-1}``) in ``dx``.
    active, inactive : tuple of str
        The tail's strongly active and inactive inequalities (labels).
    lam_active : (n_A,) ndarray
        Their multipliers at the solution; ``dlam_active`` (n_A, n) their derivative.
    slack_inactive : (n_I,) ndarray
        Slack of the inactive ones; ``dslack_inactive`` (n_I, n) its derivative.
    """

    stage: int
    gain: np.ndarray
    dW: np.ndarray
    active: tuple[str, ...]
    inactive: tuple[str, ...]
    lam_active: np.ndarray
    dlam_active: np.ndarray
    slack_inactive: np.ndarray
    dslack_inactive: np.ndarray

    def active_set_change(self, dx, *, tol: float = 0.0) -> tuple[str, ...]:
        """Constraints whose status the first-order solution ``w* + dW dx`` changes.

        An inactive constraint whose predicted slack falls below ``-tol`` would be
        violated (it becomes active); an active one whose predicted multiplier
        changes sign would leave the active set. In either case the gain is not
        valid for ``dx`` and must not be extrapolated: the OCP has to be solved.
        """
        dx = np.asarray(dx, dtype=float).reshape(-1)
        s = self.slack_inactive + self.dslack_inactive @ dx
        lam = self.lam_active + self.dlam_active @ dx
        hit = [self.inactive[i] for i in np.flatnonzero(s < -tol)]
        left = [self.active[i] for i in np.flatnonzero(self.lam_active * lam < 0)]
        return tuple(hit + left)


@dataclass(frozen=True)
class NeighbouringExtremal:
    """The neighbouring-extremal feedback ``du(k+j) = K*(k+j) dx(k+j)`` along one optimal solution.

    Attributes
    ----------
    stages : tuple of StageSensitivity
        Stage ``j = 0..N-1``.
    active, weakly_active : tuple of str
        The active set of the solution (all stages), and the weakly active
        constraints (empty: a degenerate solution raises).
    """

    stages: tuple[StageSensitivity, ...]
    active: tuple[str, ...]
    weakly_active: tuple[str, ...]

    @property
    def gains(self) -> np.ndarray:
        """``K*(k+j)``, ``j = 0..N-1``, shape ``(N, m, n)``."""
        return np.array([st.gain for st in self.stages])

    def correction(self, j: int, dx) -> np.ndarray:
        """``du(k+j) = K*(k+j) dx`` (5.7)."""
        return self.stages[j].gain @ np.asarray(dx, dtype=float).reshape(-1)


def neighbouring_extremal(mpc, solution: Solution, *, active_tol: float = 1e-6,
                          bound_tol: float = 1e-6, degenerate_tol: float = 1e-3) -> NeighbouringExtremal:
    """The gains ``K*(k+j)`` of (5.7), (5.54) from the KKT system of a solved OCP, with their validity data.

    ``K*(k+j)`` is the derivative of the optimal input ``u_j`` in a deviation of
    the state ``x_j`` from the optimal prediction, the earlier inputs being applied
    as planned (the "present deviation dx(k)" of (5.53)). By the principle of
    optimality the tail of the solution from stage ``j`` solves the OCP over
    stages ``j..N`` from ``x_j``; its KKT system with the active constraints held
    as equalities (the perturbation equations (5.28)-(5.34), with the state
    constraints of later stages included), differentiated in ``x_j``, gives
    ``K*(k+j)`` and the first-order tail ``dW``. This is the backward sweep
    (5.35)-(5.54) solved in one linear system per stage.

    Parameters
    ----------
    mpc : NonlinearMPC or LinearMPC
        The controller that produced ``solution``.
    solution : Solution
        From ``mpc.solve``; its multipliers fix the active set.
    active_tol, bound_tol : float
        As for :func:`solution_sensitivity`.
    degenerate_tol : float
        A constraint whose slack is below ``degenerate_tol`` *and* whose
        multiplier is below ``degenerate_tol * max(1, largest |multiplier|)`` is
        near-degenerate (an interior-point solver approaches a weakly active
        bound with both small, as ``sqrt`` of its barrier parameter), and is
        treated as weakly active.

    Returns
    -------
    NeighbouringExtremal

    Raises
    ------
    DegenerateSolutionError
        If a constraint is weakly active (at its bound with a zero multiplier: the
        solution has a kink in ``x_j`` and no gain exists), its slack and
        multiplier disagree (see :func:`solution_sensitivity`), or a tail's KKT
        matrix is singular. No gain is returned at a degenerate point.
    TypeError, ValueError
        As for :func:`solution_sensitivity`.

    Examples
    --------
    >>> from etmpc.control import LinearMPC
    >>> mpc = LinearMPC([[1.0]], [[1.0]], [[1.0]], [[1.0]], N=2, P=[[1.0]])
    >>> ne = neighbouring_extremal(mpc, mpc.solve([1.0]))
    >>> [round(float(g), 4) for g in ne.gains.ravel()]   # LQ gains for 2 and 1 steps to go
    [-0.6, -0.5]
    """
    active_tol = positive_scalar("active_tol", active_tol)
    bound_tol = positive_scalar("bound_tol", bound_tol, allow_zero=True)
    degenerate_tol = positive_scalar("degenerate_tol", degenerate_tol)
    data = _kkt_data(mpc, solution)
    strong, weak = _active_sets(data, active_tol, bound_tol)
    lam = np.abs(np.asarray(data.lam_in, dtype=float))
    weak |= (np.asarray(data.slack_in) <= degenerate_tol) & (
        lam <= degenerate_tol * max(1.0, float(lam.max(initial=0.0))))
    if weak.any():
        names = _labels_of(data, weak)
        raise DegenerateSolutionError(
            f"weakly active constraints {list(names)} (at their bound with a zero multiplier): the optimal "
            "solution is not differentiable in the state here, so K* does not exist; solve the OCP at the "
            "perturbed state instead, or move away from the degenerate point", constraints=names)
    N, n = data.idx_X.shape[0] - 1, data.idx_X.shape[1]
    nw = data.H.shape[0]
    support = [np.flatnonzero(np.abs(row) > 0) for row in data.J_in]
    stages = []
    for j in range(N):
        tail = np.concatenate([data.idx_X[j:].ravel(), data.idx_U[j:].ravel()])
        in_tail = np.zeros(nw, dtype=bool)
        in_tail[tail] = True
        x_j = np.zeros(nw, dtype=bool)
        x_j[data.idx_X[j]] = True
        keep = np.array([sup.size > 0 and in_tail[sup].all() and not x_j[sup].all() for sup in support],
                        dtype=bool)
        dyn = np.concatenate(data.dyn_rows[j:])
        J_eq = np.vstack([np.eye(nw)[data.idx_X[j]], data.J_eq[dyn]])[:, tail]
        C_eq = np.vstack([-np.eye(n), np.zeros((dyn.size, n))])
        sub = _KKTData(
            H=data.H[np.ix_(tail, tail)], J_eq=J_eq, J_in=data.J_in[keep][:, tail],
            lam_in=data.lam_in[keep], slack_in=data.slack_in[keep], sign_in=data.sign_in[keep],
            labels=tuple(lab for lab, k in zip(data.labels, keep) if k), L_wx0=np.zeros((tail.size, n)),
            C_eq_x0=C_eq, C_in_x0=np.zeros((int(keep.sum()), n)), dyn_rows=(), idx_U=data.idx_U,
            idx_X=data.idx_X)
        act = strong[keep]
        dW, dlam = _solve_kkt(sub, act, sub.L_wx0, sub.C_eq_x0, sub.C_in_x0)
        pos = {int(v): q for q, v in enumerate(tail)}
        gain = dW[[pos[int(v)] for v in data.idx_U[j]]]
        ina = ~act
        stages.append(StageSensitivity(
            stage=j, gain=gain, dW=dW, active=_labels_of(sub, act), inactive=_labels_of(sub, ina),
            lam_active=np.asarray(sub.lam_in[act], dtype=float), dlam_active=dlam,
            slack_inactive=np.asarray(sub.slack_in[ina], dtype=float),
            dslack_inactive=sub.sign_in[ina][:, None] * (sub.J_in[ina] @ dW)))
    return NeighbouringExtremal(stages=tuple(stages), active=_labels_of(data, strong), weakly_active=())
