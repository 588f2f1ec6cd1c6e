"""Independent checks of the neighbouring-extremal gains ``K*(k+j)`` (Chapter 5, (5.7), (5.54)).

:func:`~etmpc.control.neighbouring_extremal` computes ``K*(k+j)`` from the KKT
system of a solved OCP. Two independent computations of the same derivative,
both on the *same* NLP (``mpc.transcription.nlp``) that the controller solves:

* :func:`casadi_gains`: CasADi's own parametric sensitivities of ``nlpsol``
  (``jac:x:p``: in ``x0`` for ``j = 0``; for ``j >= 1`` in a parameter ``dx``
  added to the shooting gap, ``x_j - f(x_{j-1}, u_{j-1}) = dx``, with ``u_0..u_{j-1}`` fixed
  at their optimal values through ``lbx = ubx``: a deviation of ``x_j`` with
  the earlier inputs applied as planned). CasADi treats every nonzero multiplier
  as active unless ``min_lam`` is set; an interior-point solver returns tiny
  nonzero multipliers for inactive constraints, so ``min_lam`` is passed
  (without it CasADi's derivative of an example with one inactive constraint is
  wrong; see the tests);
* :func:`finite_difference_gains`: central differences of re-solved NLPs, the
  same shooting gap moved by ``+-h``, solved to a tight tolerance.

Both hold where the active set does not change within ``+-h``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .._validation import positive_scalar
from .base import Solution
from .nonlinear import NonlinearMPC

__all__ = ["casadi_gains", "finite_difference_gains"]

_QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


def _check(mpc, solution) -> None:
    if not isinstance(mpc, NonlinearMPC):
        raise TypeError(f"mpc must be a NonlinearMPC (its CasADi NLP is differentiated), got {type(mpc).__name__}")
    if not isinstance(solution, Solution) or solution.parameters is None:
        raise ValueError("solution must come from mpc.solve (it needs the parameters it was solved with)")


def _bounds(mpc: NonlinearMPC, solution: Solution, j: int):
    """``lbx, ubx`` with ``u_0..u_{j-1}`` fixed at the solution, and the rows of the stage-``j`` gap."""
    ocp = mpc.transcription
    lbx, ubx = ocp.lbx.copy(), ocp.ubx.copy()
    for i in range(j):
        lbx[ocp.idx_U[i]] = ubx[ocp.idx_U[i]] = solution.inputs[i]
    rows = ocp.block("dynamics", j - 1) if j >= 1 else None
    return lbx, ubx, rows


def casadi_gains(mpc: NonlinearMPC, solution: Solution, *, min_lam: float = 1e-6,
                 tol: float = 1e-12) -> np.ndarray:
    """``K*(k+j)``, ``j = 0..N-1``, from CasADi's parametric sensitivities of the controller's NLP.

    Parameters
    ----------
    mpc : NonlinearMPC
    solution : Solution
        From ``mpc.solve``.
    min_lam : float
        CasADi's ``min_lam``: multipliers below it count as inactive.
    tol : float
        IPOPT's tolerance for the re-solves the sensitivities are taken at.

    Returns
    -------
    (N, m, n) ndarray
    """
    _check(mpc, solution)
    min_lam = positive_scalar("min_lam", min_lam)
    tol = positive_scalar("tol", tol)
    ocp = mpc.transcription
    n, w = mpc.n, ocp.nlp["x"]
    w_opt = ocp.initial_point(solution.states, solution.inputs)
    gains = np.empty((mpc.N, mpc.m, mpc.n))
    for j in range(mpc.N):
        if j == 0:
            nlp, keep, p_val, p_cols = ocp.nlp, np.arange(w_opt.size), solution.parameters, ocp.p_x0
        else:
            # the tail NLP: u_0..u_{j-1} substituted by their optimal values (as
            # parameters c) and the shooting gap of stage j moved by a parameter dx,
            # x_j - f(x_{j-1}, u_{j-1}) = dx
            rows = ocp.block("dynamics", j - 1)
            d = ocp.sym.sym("dx", n)
            fixed = np.concatenate([ocp.idx_U[i] for i in range(j)])
            keep = np.setdiff1d(np.arange(w_opt.size), fixed)
            c = ocp.sym.sym("c", fixed.size)
            shift = ca.vertcat(*[d[i - rows.start] if rows.start <= i < rows.stop else 0
                                 for i in range(ocp.lbg.size)])
            sub = lambda e, fixed=fixed, c=c: ca.substitute(e, w[fixed.tolist()], c)  # noqa: E731
            nlp = {"x": w[keep.tolist()], "p": ca.vertcat(ocp.nlp["p"], d, c),
                   "f": sub(ocp.nlp["f"]), "g": sub(ocp.nlp["g"] - shift)}
            n_p = solution.parameters.size
            p_val = np.concatenate([solution.parameters, np.zeros(n), w_opt[fixed]])
            p_cols = slice(n_p, n_p + n)
        solver = ca.nlpsol("ne_check", "ipopt", nlp, {**_QUIET, "min_lam": min_lam, "ipopt.tol": tol})
        sens = solver.factory("ne_sens", solver.name_in(), ["jac:x:p"])
        args = dict(x0=w_opt[keep], p=p_val, lbx=ocp.lbx[keep], ubx=ocp.ubx[keep], lbg=ocp.lbg, ubg=ocp.ubg)
        r = solver(**args)
        if not solver.stats()["success"]:
            raise RuntimeError(f"re-solve for CasADi's sensitivities failed at stage {j}: "
                               f"{solver.stats()['return_status']}")
        dw = np.asarray(sens(**args, lam_x0=r["lam_x"], lam_g0=r["lam_g"])["jac_x_p"])[:, p_cols]
        pos = {int(v): q for q, v in enumerate(keep)}
        gains[j] = dw[[pos[int(v)] for v in ocp.idx_U[j]]]
    return gains


def finite_difference_gains(mpc: NonlinearMPC, solution: Solution, *, h: float = 1e-5,
                            tol: float = 1e-12) -> np.ndarray:
    """``K*(k+j)``, ``j = 0..N-1``, by central differences of re-solved NLPs (step ``h`` in ``x_j``).

    Returns
    -------
    (N, m, n) ndarray
    """
    _check(mpc, solution)
    h = positive_scalar("h", h)
    tol = positive_scalar("tol", tol)
    ocp = mpc.transcription
    solver = ca.nlpsol("ne_fd", "ipopt", ocp.nlp, {**_QUIET, "ipopt.tol": tol})
    w0 = ocp.initial_point(solution.states, solution.inputs)
    gains = np.empty((mpc.N, mpc.m, mpc.n))
    for j in range(mpc.N):
        lbx, ubx, rows = _bounds(mpc, solution, j)
        cols = []
        for i in range(mpc.n):
            u = []
            for s in (+1.0, -1.0):
                p, lbg, ubg = solution.parameters.copy(), ocp.lbg.copy(), ocp.ubg.copy()
                if j == 0:
                    p[ocp.p_x0.start + i] += s * h
                else:
                    lbg[rows.start + i] += s * h
                    ubg[rows.start + i] += s * h
                r = solver(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                if not solver.stats()["success"]:
                    raise RuntimeError(f"finite-difference re-solve failed at stage {j}, state {i}: "
                                       f"{solver.stats()['return_status']}")
                u.append(np.asarray(r["x"]).reshape(-1)[ocp.idx_U[j]])
            cols.append((u[0] - u[1]) / (2 * h))
        gains[j] = np.column_stack(cols)
    return gains
