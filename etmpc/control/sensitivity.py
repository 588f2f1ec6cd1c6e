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
active set is read from the multipliers (a constraint is active when its
multiplier exceeds ``active_tol`` relative to the largest); a constraint at its
bound with a zero multiplier is *weakly* active, and there the derivative is
only one-sided: :attr:`Sensitivity.weakly_active` names them, so that a caller
can see when the result is only valid locally or not at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import positive_scalar
from .base import Solution
from .linear import LinearMPC
from .nonlinear import NonlinearMPC

__all__ = ["Sensitivity", "solution_sensitivity"]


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


def _kkt(H, L_wp, J_eq, C_eq, J_in, C_in, lam_in, slack_in, labels, *, active_tol, bound_tol):
    """``dw/dp`` of the KKT system with the strongly active inequalities held; labels of (weakly) active."""
    lam_in = np.abs(np.asarray(lam_in, dtype=float))
    strong = lam_in > active_tol * max(1.0, float(lam_in.max(initial=0.0)))
    weak = ~strong & (np.asarray(slack_in) <= bound_tol)
    A = np.vstack([J_eq, J_in[strong]])
    C = np.vstack([C_eq, C_in[strong]])
    nw, r = H.shape[0], A.shape[0]
    M = np.block([[H, A.T], [A, np.zeros((r, r))]])
    if np.linalg.matrix_rank(M) < nw + r:
        names = [labels[i] for i in np.flatnonzero(strong)]
        raise ValueError(
            "the KKT matrix of this solution is singular: LICQ or the second-order sufficient conditions "
            f"fail with the active set {names}; the solution is not differentiable in x0 here"
        )
    dw = np.linalg.solve(M, -np.vstack([L_wp, C]))[:nw]
    pick = lambda mask: tuple(labels[i] for i in np.flatnonzero(mask))  # noqa: E731
    return dw, pick(strong), pick(weak)


def _nonlinear(mpc: NonlinearMPC, sol: Solution, active_tol: float, bound_tol: float):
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
    slack_g = np.minimum(g[ineq] - ocp.lbg[ineq], ocp.ubg[ineq] - g[ineq])
    slack_x = np.minimum(w[bounded] - ocp.lbx[bounded], ocp.ubx[bounded] - w[bounded])
    side = np.where(w[bounded] - ocp.lbx[bounded] <= ocp.ubx[bounded] - w[bounded], "lower", "upper")
    labels = [ocp.label(i) for i in ineq] + [f"{ocp.bound_label(i)} {s}" for i, s in zip(bounded, side)]
    dw, active, weak = _kkt(
        H, L_wp, J_g[eq], G_p[eq],
        np.vstack([J_g[ineq], eye[bounded]]), np.vstack([G_p[ineq], np.zeros((bounded.size, G_p.shape[1]))]),
        np.concatenate([sol.lam_g[ineq], sol.lam_x[bounded]]), np.concatenate([slack_g, slack_x]), labels,
        active_tol=active_tol, bound_tol=bound_tol,
    )
    dw = dw[:, ocp.p_x0]
    return dw[ocp.idx_U], dw[ocp.idx_X], active, weak


def _linear(mpc: LinearMPC, sol: Solution, active_tol: float, bound_tol: float):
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
    rows_J, lam, slack, labels = [], [], [], []
    eye = np.eye(nw)
    for name, start, stop in mpc.constraint_layout:
        dual = sol.lam_g[start:stop]
        if name in ("u_lower", "u_upper", "x_lower", "x_upper"):
            box = mpc._u_box if name[0] == "u" else mpc._x_box
            idx = (idx_U if name[0] == "u" else idx_X[1:]).reshape(-1)  # column-major = stage by stage
            bound = np.tile(box[0] if name.endswith("lower") else box[1], N)
            rows_J.append(eye[idx])
            slack.append(np.abs(w[idx] - bound))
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
            labels += [f"terminal_set[{r}]" for r in range(hf.size)]
        elif name == "terminal_level":
            Pf, xN = mpc._ellipsoid, sol.states[N]
            H[np.ix_(idx_X[N], idx_X[N])] += 2 * float(dual[0]) * Pf
            J = np.zeros((1, nw))
            J[0, idx_X[N]] = 2 * Pf @ xN
            rows_J.append(J)
            slack.append(np.array([abs(float(mpc._level_p.value) - xN @ Pf @ xN)]))
            labels.append("terminal_level")
        else:
            continue
        lam.append(dual)
    J_in = np.vstack(rows_J) if rows_J else np.zeros((0, nw))
    cat = lambda parts: np.concatenate(parts) if parts else np.zeros(0)  # noqa: E731
    dw, active, weak = _kkt(H, np.zeros((nw, n)), J_eq, C_eq, J_in, np.zeros((J_in.shape[0], n)), cat(lam),
                            cat(slack), labels, active_tol=active_tol, bound_tol=bound_tol)
    return dw[idx_U], dw[idx_X], active, weak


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
        max(1, largest |multiplier|)``.
    bound_tol : float
        An inactive constraint closer than this to its bound is reported as
        weakly active.

    Returns
    -------
    Sensitivity

    Raises
    ------
    TypeError
        If ``mpc`` is neither a ``NonlinearMPC`` nor a ``LinearMPC`` (a PWA MILP
        is piecewise affine in ``x0``; it has no KKT system).
    ValueError
        If ``solution`` lacks the multipliers, or the KKT matrix is singular
        (LICQ or second-order sufficiency fails).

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
    if not isinstance(mpc, (NonlinearMPC, LinearMPC)):
        raise TypeError(f"mpc must be a NonlinearMPC or a LinearMPC, got {type(mpc).__name__}")
    if not isinstance(solution, Solution):
        raise TypeError(f"solution must be a Solution, got {type(solution).__name__}")
    if solution.inputs.shape != (mpc.N, mpc.m) or solution.states.shape != (mpc.N + 1, mpc.n):
        raise ValueError(f"solution does not belong to mpc: inputs {solution.inputs.shape} and states "
                         f"{solution.states.shape}, expected ({mpc.N}, {mpc.m}) and ({mpc.N + 1}, {mpc.n})")
    fn = _nonlinear if isinstance(mpc, NonlinearMPC) else _linear
    parts = fn(mpc, solution, active_tol, bound_tol)
    return Sensitivity(dU_dx0=parts[0], dX_dx0=parts[1], active=parts[2], weakly_active=parts[3])
