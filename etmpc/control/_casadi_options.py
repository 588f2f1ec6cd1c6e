"""Solver settings of the CasADi NMPC and their merge into ``nlpsol`` options (internal).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .._validation import check_choice, positive_int, positive_scalar

__all__ = ["NMPCSettings", "auto_chain", "available_solvers"]


_SOLVERS = ("ipopt", "sqpmethod", "fatrop", "auto")


_IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def available_solvers() -> tuple[str, ...]:
    """The solvers of :class:`NMPCSettings` this CasADi build provides."""
    return tuple(s for s in _SOLVERS if s == "auto" or ca.has_nlpsol(s))


def auto_chain() -> tuple[str, ...]:
    """The solvers ``solver="auto"`` tries, in order: ``sqpmethod`` (SQP with ``qrqp``), then
    ipopt as the fallback.

    fatrop is faster still on long horizons, but it is not in the chain: on Chapter 3's
    vehicle OCP (``examples.example("vehicle")``, disturbance seed 2, the solve at
    ``k = 100``, where ipopt stops at its iteration limit) CasADi 3.8's fatrop did not
    return within 500 s, and a solver that does not return cannot fall back (CasADi
    issue 3857 reports a similar freeze, when a constraint evaluates to infinity). Choose
    ``solver="fatrop"`` explicitly where it is known to terminate.
    """
    return ("sqpmethod", "ipopt")


@dataclass(frozen=True)
class NMPCSettings:
    """Solver settings of :class:`NonlinearMPC`.

    Attributes
    ----------
    solver : str
        CasADi NLP solver: ``"ipopt"`` (interior point),
        ``"sqpmethod"`` (SQP with the QP solver ``"qrqp"`` unless
        ``solver_options`` sets ``"qpsol"``) or ``"fatrop"`` (structure-exploiting
        interior point, if this CasADi build has it; see :func:`available_solvers`),
        or ``"auto"`` (the default): sqpmethod first and, when it fails, ipopt from
        the same initial point (:func:`auto_chain` says why fatrop is not in the
        chain); a solve that fell back says so in its
        :attr:`~etmpc.control.Solution.status` ("ipopt: Solve_Succeeded, fallback after
        sqpmethod: ...").
        The book's examples with non-convex OCPs set ``solver="ipopt"``: their
        printed results were computed with it, and the local solution an NLP solver
        ends in is part of a result (on Chapter 3's perturbed vehicle, sqpmethod
        alone and ipopt fail at different seeds; Chapter 7's unicycle ends in other
        local solutions). Chapter 5's example, a strictly convex QP with a unique
        optimum, uses ``"auto"``, and so does Chapter 6's, whose printed results were
        checked to be the same with ipopt alone.
        ``max_iter`` applies to both; option groups of one solver
        (``"ipopt.tol"``, ``"fatrop.max_iter"``, ``"sqpmethod.max_iter"``) go to that
        solver only.
    solver_options : dict
        Options passed to ``casadi.nlpsol``, merged (recursively, dotted keys such
        as ``"ipopt.tol"`` allowed) over quiet defaults: ``print_time=False`` and
        ``ipopt.print_level=0``, ``ipopt.sb="yes"`` for ipopt;
        ``print_header/print_iteration/print_status=False`` and quiet
        ``qpsol_options`` for sqpmethod; ``fatrop.print_level=0`` for fatrop.
    warm_start : bool
        If True, each solve starts from the previous solution shifted by the steps
        elapsed since it (see :meth:`NonlinearMPC.solve`).
    warm_start_dual : bool
        If True (needs ``warm_start``), the multipliers ``lam_g``/``lam_x`` of the
        previous solution, shifted like the primal guess
        (:meth:`MultipleShootingOCP.dual_shift`), are the initial multipliers too
        (``lam_g0``/``lam_x0``; those of a :class:`~etmpc.control.Solution` given
        as ``initial_guess`` are used unshifted); ipopt then runs with
        ``warm_start_init_point="yes"`` (a second ipopt instance, built on first
        use; its ``warm_start_*`` options may be set in ``solver_options``) and
        sqpmethod takes them as its initial multipliers; fatrop receives them too,
        but CasADi 3.8's fatrop interface starts from its own (its iterations were
        measured unchanged). A solve without a previous solution starts with
        ipopt's usual initialisation. Default False: a different starting point
        changes the iterates, so the solutions match the cold-dual ones only to
        the solver's tolerance.
    max_iter : int or None
        Iteration limit of the solver (``ipopt.max_iter``, ``max_iter`` or
        ``fatrop.max_iter``); ``None`` keeps the solver's default. It overrides
        an iteration limit in ``solver_options``.
    accept_inaccurate : bool
        Whether ipopt's ``Solved_To_Acceptable_Level`` (its counterpart of cvxpy's
        ``optimal_inaccurate``: the ``acceptable_tol`` criteria met, not ``tol``)
        counts as success. Default True, unlike
        :class:`~etmpc.control.LinearMPCSettings`: ipopt's acceptable level is a
        documented termination test with its own tolerances, and the runs of
        Chapter 3 were made with it accepted. The other solvers report success or
        not.
    verify_tol : float
        fatrop only: a solve that fatrop does not flag as successful is accepted
        when its primal and relative dual KKT residuals are below this and its
        complementarity below ``1e-4`` (ipopt's default ``compl_inf_tol``; see
        :meth:`MultipleShootingOCP.kkt_residuals`): fatrop returns nonzero codes
        at converged points. The status then says "KKT verified".

    Examples
    --------
    >>> NMPCSettings(solver="sqpmethod", max_iter=50).max_iter
    50
    """

    solver: str = "auto"
    solver_options: dict = field(default_factory=dict)
    warm_start: bool = True
    warm_start_dual: bool = False
    max_iter: int | None = None
    accept_inaccurate: bool = True
    verify_tol: float = 1e-6

    def __post_init__(self) -> None:
        if not isinstance(self.solver, str):
            raise TypeError(f"solver must be a str, one of {_SOLVERS}, got {type(self.solver).__name__}")
        check_choice("solver", self.solver, _SOLVERS)
        if self.solver != "auto" and not ca.has_nlpsol(self.solver):
            raise ValueError(
                f"solver {self.solver!r} is not available in this CasADi build "
                f"(available: {available_solvers()})"
            )
        if not isinstance(self.solver_options, dict):
            raise TypeError(f"solver_options must be a dict, got {type(self.solver_options).__name__}")
        for name in ("warm_start", "warm_start_dual", "accept_inaccurate"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if self.warm_start_dual and not self.warm_start:
            raise ValueError("warm_start_dual=True needs warm_start=True (the multipliers are shifted "
                             "with the primal guess); set both or neither")
        if self.max_iter is not None:
            positive_int("max_iter", self.max_iter)
        positive_scalar("verify_tol", self.verify_tol)


def _solver_status(settings: NMPCSettings, stats: dict) -> tuple[str, bool, int]:
    """``(status, success, iterations)`` from ``solver.stats()``; ipopt's acceptable level
    counts as success only with ``settings.accept_inaccurate``."""
    raw = stats.get("return_status", "unknown")
    status = raw if isinstance(raw, str) else f"{stats.get('unified_return_status', 'unknown')} (code {raw})"
    if settings.solver == "ipopt":
        success = status in (_IPOPT_OK if settings.accept_inaccurate else _IPOPT_OK[:1])
    else:
        success = bool(stats.get("success", False))
    return status, success, int(stats.get("iter_count", -1))


def _nest(options: dict) -> dict:
    """Turn dotted keys (``"ipopt.tol"``) into nested dicts."""
    out: dict = {}
    for key, value in options.items():
        if isinstance(value, dict):
            value = _nest(value)
        if isinstance(key, str) and "." in key:
            head, tail = key.split(".", 1)
            value = _nest({tail: value})
            key = head
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


_SOLVER_GROUPS = frozenset({"ipopt", "fatrop", "sqpmethod"})   # option groups that belong to one solver


def _solver_options(settings: NMPCSettings, equality: list[bool], *, chain: bool = False,
                    warm_dual: bool = False) -> dict:
    """The ``nlpsol`` options for ``settings.solver``; with ``chain`` (one solver of ``"auto"``) the
    option groups of the other solvers (``"ipopt.*"``, ``"fatrop.*"``, ``"sqpmethod.*"``) are left
    out (sqpmethod's own group is unwrapped to its top-level options); with
    ``warm_dual`` ipopt gets ``warm_start_init_point="yes"`` (under the user's options)."""
    user = _nest(settings.solver_options)
    if chain:
        user = {key: v for key, v in user.items() if key not in _SOLVER_GROUPS or key == settings.solver}
    common = {"print_time": False, "record_time": True, "error_on_fail": False}
    if settings.solver == "ipopt":
        opts = _merge(common, {"ipopt": {"print_level": 0, "sb": "yes"}})
        if warm_dual:
            opts = _merge(opts, {"ipopt": {"warm_start_init_point": "yes"}})
        opts = _merge(opts, user)
        if settings.max_iter is not None:
            opts = _merge(opts, {"ipopt": {"max_iter": int(settings.max_iter)}})
    elif settings.solver == "sqpmethod":
        user = _merge({k: v for k, v in user.items() if k != "sqpmethod"}, user.get("sqpmethod", {}))
        qpsol = user.get("qpsol", "qrqp")
        qp_quiet: dict = {"print_time": False, "error_on_fail": False}
        if qpsol == "qrqp":
            qp_quiet.update(print_iter=False, print_header=False, print_info=False)
        elif qpsol == "osqp":
            qp_quiet.update(osqp={"verbose": False})
        elif qpsol == "qpoases":
            qp_quiet.update(printLevel="none")
        opts = _merge(common, {
            "qpsol": qpsol,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "qpsol_options": qp_quiet,
        })
        opts = _merge(opts, user)
        if settings.max_iter is not None:
            opts["max_iter"] = int(settings.max_iter)
    else:  # fatrop
        opts = _merge(common, {"structure_detection": "auto", "equality": equality,
                               "fatrop": {"print_level": 0}})
        opts = _merge(opts, user)
        if settings.max_iter is not None:
            opts = _merge(opts, {"fatrop": {"max_iter": int(settings.max_iter)}})
    return opts
