"""Chapter 3, Section 3.5: event-triggered MPC for a PWA system (a constructed example).

The thesis gives no PWA example; this one is the benchmark of Bemporad and
Morari (1999) (:func:`etmpc.models.bemporad_morari_pwa`) with the norm costs of
Section 3.5, so that the OCP is a MILP. :func:`make_pwa` assembles, from
:class:`PWAParameters`, the constants of (3.40)-(3.43), the MPC, the same MPC
with the tightening ``X_i = union_j (Omega_j ~ B_i)``, and the rule (3.43).
The constants are exact: induced norms of constant matrices (the model is
piecewise linear), so no Lipschitz constant has to be estimated.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .._validation import check_choice
from ..control import PWAMPC
from ..models import PWAExample, bemporad_morari_pwa
from ..simulate import ClosedLoopResult, uniform_box
from ..theory import PWATriggerConstants, pwa_trigger_constants, tightening_radii
from ..triggering import CostDecreaseTrigger, pwa_trigger
from ._certified import Interval, constants_text
from ._common import Case, check_case, closed_loop, max_interval_of
from ._params import ANY_SEED, assembles, normalise, parameter, parameters

__all__ = ["PWABenchmarkExample", "PWAParameters", "make_pwa"]

_NO_EXAMPLE = "chosen here (Section 3.5 has no example)"


@parameters
class PWAParameters:
    """The parameters of the PWA example (Section 3.5); each with its value and its source."""

    q_weight: float = parameter(1.0, "Q = q_weight I in ||Qx||.", f"{_NO_EXAMPLE}: unit weights")
    r_weight: float = parameter(1.0, "R = [[r_weight]] in ||Ru||.", f"{_NO_EXAMPLE}: unit weights")
    p_weight: float = parameter(
        10.0, "P = p_weight I in the terminal cost ||Px||.",
        f"{_NO_EXAMPLE}: a terminal weight well above Q stands in for the terminal ingredients, "
        "which are not established here")
    N: int = parameter(5, "Horizon.", f"{_NO_EXAMPLE}: short, so the MILP stays small (2^(N-1) mode sequences)")
    norm: float = parameter(
        np.inf, "The cost norm p (1 or inf).", "Section 3.5 (norm costs make the OCP a MILP); inf chosen here")
    sigma: float = parameter(0.98, "sigma of the rule (3.43).", f"{_NO_EXAMPLE}: as for Example 1")
    x0: tuple = parameter(
        (-5.0, 5.0), "Initial state.", f"{_NO_EXAMPLE}: far from the origin, inside |x_i| <= 10")
    steps: int = parameter(40, "Simulated steps.", f"{_NO_EXAMPLE}: the nominal run reaches the origin in less")
    w_max: float = parameter(
        0.005, "Disturbance uniform in the box |w_i| <= w_max.",
        f"{_NO_EXAMPLE}: small against the state, so that the rule, not the disturbance, is what is seen")
    seed: int = parameter(3, "Seed of the disturbance of the representative perturbed runs.",
                          ANY_SEED)
    tightening_gamma: float = parameter(
        0.01, "gamma of the tightened MPC (radii gamma sum eta^p of B_i).",
        "chosen here: to show that the tightening of Section 3.5 empties a neighbourhood of the origin")

    def __post_init__(self) -> None:
        normalise(self, positive=("q_weight", "r_weight", "p_weight", "w_max", "tightening_gamma"),
                  integers=("N", "steps"), seeds=("seed",), vectors={"x0": 2})
        check_choice("norm", self.norm, (1, np.inf))


@dataclass(frozen=True)
class PWABenchmarkExample:
    """The PWA example, assembled by :func:`make_pwa`.

    Attributes
    ----------
    params : PWAParameters
    benchmark : PWAExample
        The system and its boxes ``|u| <= 1``, ``|x_i| <= 10``.
    Q, R, P : ndarray
    x0 : (2,) ndarray
    constants : PWATriggerConstants
        ``eta``, ``xi``, ``||Q||``, ``q``, ``L_j^{linear}`` of (3.40)-(3.43).
    intervals : mapping of str to Interval
        The same, as exact intervals with their methods (for the page's table).
    mpc, mpc_tight : PWAMPC
        Untightened, and tightened for ``tightening_gamma``.
    rule : CostDecreaseTrigger
        (3.43) with ``delta_i <= N - 1`` (:meth:`event_rule`).
    """

    params: PWAParameters
    benchmark: PWAExample
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    x0: np.ndarray
    constants: PWATriggerConstants
    intervals: Mapping[str, Interval]
    mpc: PWAMPC
    mpc_tight: PWAMPC
    rule: CostDecreaseTrigger

    def event_rule(self, *, max_interval: Any = "N - 1", **options: Any) -> CostDecreaseTrigger:
        """(3.43) (:func:`etmpc.triggering.pwa_trigger`) with ``delta_i <= max_interval``
        (default ``N - 1``); ``options`` go to the rule (``form``, ``states``)."""
        return pwa_trigger(self.constants, self.params.sigma,
                           max_interval=max_interval_of(max_interval, self.params.N), **options)

    def constants_text(self, spec: str = ".4g") -> str:
        """:attr:`intervals`, one per line: name, value, method."""
        return constants_text(self.intervals, spec)

    def disturbance(self, gamma: float):
        """``w`` uniform in the box ``|w_i| <= gamma``."""
        return uniform_box(gamma, 2)

    def cost(self, result: ClosedLoopResult) -> float:
        """``sum_k x'Qx + u'Ru`` over the run (quadratic, for comparison; the OCP uses norms)."""
        return result.stage_cost(self.Q, self.R)

    def constraint_margin(self, result: ClosedLoopResult) -> float:
        """``min_k min_i (10 - |x_i(k)|)`` (< 0: the run left the box ``|x_i| <= 10``)."""
        return float(np.min(self.benchmark.x_bounds[1] - np.abs(result.x)))

    def distance(self, result: ClosedLoopResult) -> np.ndarray:
        """``||x(k)||`` along a run."""
        return np.linalg.norm(result.x, axis=1)

    def run(self, rule: Any, case: Case, *, steps: int | None = None, seed: int | None = None) -> ClosedLoopResult:
        """The closed loop from ``x0`` under ``rule`` in ``case``, with the untightened MPC.

        (The tightening makes a neighbourhood of the origin infeasible here; solve
        ``mpc_tight`` directly to see it.) ``seed`` defaults to ``params.seed``.
        """
        check_case(case, tightened=False)
        steps = self.params.steps if steps is None else steps
        return closed_loop(self.benchmark.system.step, self.mpc.controller(), rule, self.x0, steps, case,
                           self.disturbance, self.params.seed if seed is None else seed)


@assembles(PWAParameters)
def make_pwa(p: PWAParameters) -> PWABenchmarkExample:
    """Assemble the PWA example from :class:`PWAParameters` (defaults) with ``overrides``."""
    bm = bemporad_morari_pwa()
    Q, R, P = p.q_weight * np.eye(2), np.array([[p.r_weight]]), p.p_weight * np.eye(2)
    c = pwa_trigger_constants(bm.system, Q, P, p.N, norm=p.norm)
    common = dict(P=P, norm=p.norm, u_bounds=bm.u_bounds, x_bounds=bm.x_bounds)
    norms = "exact: induced 2 -> p norm of a constant matrix"
    intervals = {"eta = max ||A_j||_2": Interval.exact(c.eta, norms), "xi = ||P||": Interval.exact(c.xi, norms),
                 "||Q||": Interval.exact(c.Q_norm, norms),
                 "q (||Qx|| >= q ||x||)": Interval.exact(c.q, "sigma_min(Q) / sqrt(rows): a valid q, not the largest"),
                 "L_0^linear": Interval.exact(float(c.L_linear[0]), "exact: (3.43) from eta, xi, ||Q||"),
                 f"L_{p.N - 1}^linear": Interval.exact(float(c.L_linear[-1]), "exact: (3.43) from eta, xi, ||Q||")}
    ex = PWABenchmarkExample(
        params=p, benchmark=bm, Q=Q, R=R, P=P, x0=np.array(p.x0), constants=c, intervals=intervals,
        mpc=PWAMPC(bm.system, Q, R, p.N, **common),
        mpc_tight=PWAMPC(bm.system, Q, R, p.N, **common, tightening=tightening_radii(p.tightening_gamma, c.eta, p.N)),
        rule=None,
    )
    return dataclasses.replace(ex, rule=ex.event_rule())
