"""Chapter 3, Section 3.4: decentralized event-triggered NMPC on two coupled pendulums.

The thesis gives no decentralized example; this one is constructed
(:class:`etmpc.models.CoupledPendulums`). :func:`make_pendulums` assembles, from
:class:`PendulumsParameters`, each agent's local model ``f_s`` (3.33), cost,
terminal ingredients, Lipschitz constants (certified intervals; the rule takes
their upper ends) and ``L_{Z_{s,j}}`` ((3.15) form and (3.36) as printed), and
runs both agents, each with its own NMPC and rule and
no information exchange (:func:`etmpc.simulate.simulate_decentralized`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..analysis import CertifiedBound, TerminalIngredients, jacobian_lipschitz, terminal_ingredients
from ..control import NMPCSettings, NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import CoupledPendulums, linearize, state_jacobian
from ..simulate import Agent, DecentralizedResult, simulate_decentralized
from ..theory import L_Z_sequence
from ..triggering import CostDecreaseTrigger
from ._certified import Interval, L_Z_intervals, certified_lipschitz, constants_text, quadratic_gradient_bound
from ._common import Case, check_case, cost_decrease_rule
from ._params import SAMPLED_LIPSCHITZ, assembles, normalise, parameter, parameters

__all__ = ["PendulumsExample", "PendulumsParameters", "make_pendulums"]

_NONE = "chosen here (Section 3.4 has no example)"


@parameters
class PendulumsParameters:
    """The parameters of the decentralized example (Section 3.4); each with its value and its source."""

    plant: CoupledPendulums = parameter(
        CoupledPendulums(), "The two pendulums, their coupling, step dt and input bound |u_s| <= u_max.",
        f"{_NONE}; see etmpc.models.CoupledPendulums")
    q_weights: tuple = parameter(
        (1.0, 0.1), "Diagonal of Q_s (each agent).", f"{_NONE}: the angle weighs ten times the angular rate")
    r_weight: float = parameter(0.1, "R_s (each agent).", f"{_NONE}: as Example 1's R")
    N: int = parameter(10, "Horizon N_s of each agent.", f"{_NONE}: Example 1's printed N = 10")
    sigma: float = parameter(0.98, "sigma of the rule (3.36).", f"{_NONE}: as for Example 1")
    x_max: tuple = parameter(
        (np.pi, 2 * np.pi), "The box |theta_s| <= x_max_0, |omega_s| <= x_max_1 where L_f and L_c are taken.",
        f"{_NONE}: half a turn and 2 pi rad/s contain the runs")
    x0: tuple = parameter(
        (0.6, 0.0, -0.4, 0.0), "Initial state [theta_1, omega_1, theta_2, omega_2].",
        f"{_NONE}: the pendulums start apart, so that the spring acts from the start")
    steps: int = parameter(100, "Simulated steps (of plant.dt).", f"{_NONE}: 5 s, enough to settle")
    terminal_samples: int = parameter(
        1000, "States sampled in X_f^n to start the search for alpha and alpha_v (terminal ingredients).",
        "chosen here: as for Example 1 (the input box level is exact, (3.6) and alpha_v are maximised)")
    lipschitz_samples: int = parameter(
        2000, "Samples of X x U for the sampled L_f (printed for comparison only).",
        SAMPLED_LIPSCHITZ)

    def __post_init__(self) -> None:
        if not isinstance(self.plant, CoupledPendulums):
            raise TypeError(f"plant must be a CoupledPendulums, got {type(self.plant).__name__}")
        normalise(self, positive=("r_weight",), integers=("N", "steps", "terminal_samples", "lipschitz_samples"),
                  vectors={"q_weights": 2, "x_max": 2, "x0": 4})


@dataclass(frozen=True)
class PendulumsExample:
    """The decentralized example, assembled by :func:`make_pendulums`.

    Attributes
    ----------
    params : PendulumsParameters
    plant : CoupledPendulums
    f_s : callable
        The local nominal model (3.33) both agents use.
    Q, R : ndarray
    stage : QuadraticStageCost
    A, B : ndarray
        Linearisation of ``f_s`` at the origin.
    term : TerminalIngredients
    V : QuadraticTerminalCost
        ``x'Px`` as cost and terminal set ``V <= alpha_v``.
    x0 : (4,) ndarray
    L_f_bound : CertifiedBound
        ``[lower, upper]`` of ``L_f`` of ``f_s`` in ``x`` on the ``x_max`` box times ``U``.
    L_f_sampled : float
        The sampled ``sup ||df_s/dx||`` there (for comparison only).
    L_f, L_c : float
        The upper ends of ``L_f`` and of ``L_c`` (``L_s`` in ``x`` on the ``x_max`` box).
    constants : mapping of str to Interval
        Every constant of a guarantee as ``[lower, upper]`` with its method.
    L_Z, L_Z_printed : tuple of float
        ``L_{Z_{s,j}}``, ``j = 0..N-1``: the (3.15) form used by the rule, and
        (3.36) as printed.
    rule : CostDecreaseTrigger
        (3.36) with the (3.15) form of ``L_{Z_{s,j}}``, for each agent (:meth:`event_rule`).
    """

    params: PendulumsParameters
    plant: CoupledPendulums
    f_s: Any
    Q: np.ndarray
    R: np.ndarray
    stage: QuadraticStageCost
    A: np.ndarray
    B: np.ndarray
    term: TerminalIngredients
    V: QuadraticTerminalCost
    x0: np.ndarray
    L_f_bound: CertifiedBound
    L_f_sampled: float
    L_f: float
    L_c: float
    constants: Mapping[str, Interval]
    L_Z: tuple
    L_Z_printed: tuple
    rule: CostDecreaseTrigger

    def constants_text(self, spec: str = ".4g") -> str:
        """:attr:`constants`, one per line: name, ``[lower, upper]``, method."""
        return constants_text(self.constants, spec)

    def event_rule(self, **options: Any) -> CostDecreaseTrigger:
        """(3.36) with the (3.15) form of ``L_{Z_{s,j}}`` and ``delta_i <= N - 1``; ``options``: ``max_interval``
        (``"N - 1"``, ``None`` or an int) and those of :class:`~etmpc.triggering.CostDecreaseTrigger`."""
        return cost_decrease_rule(self.term.L_V, self.L_f, self.L_c, self.params.N, self.stage.lower,
                                  self.params.sigma, **options)

    def local_mpc(self) -> NonlinearMPC:
        """A fresh NMPC (3.35) for one agent, on its own model ``f_s``."""
        u_max = self.plant.u_max
        return NonlinearMPC(self.f_s, 2, 1, self.params.N, self.stage, self.V, u_bounds=(-u_max, u_max),
                            terminal_set=self.V, terminal_level=self.term.alpha_v,
                            settings=NMPCSettings(solver="ipopt"))

    def cost(self, result: DecentralizedResult) -> float:
        """``sum_s sum_k L_s`` over both agents."""
        return sum(a.stage_cost(self.Q, self.R) for a in result.agents)

    def run(self, rule: Any, case: Case = Case(), *, steps: int | None = None) -> DecentralizedResult:
        """Both agents, each with a fresh NMPC and ``rule`` (shared: rules keep no state of their own).

        The coupling is the disturbance of each agent; ``case`` must be nominal.
        """
        check_case(case, tightened=False, perturbed=False)
        steps = self.params.steps if steps is None else steps
        agents = [Agent(self.local_mpc().controller(), rule, (0, 1)),
                  Agent(self.local_mpc().controller(), rule, (2, 3))]
        return simulate_decentralized(self.plant.plant(), agents, self.x0, steps)


@assembles(PendulumsParameters)
def make_pendulums(p: PendulumsParameters) -> PendulumsExample:
    """Assemble the decentralized example from :class:`PendulumsParameters` (defaults) with ``overrides``."""
    plant = p.plant
    f_s = plant.local()
    Q, R = np.diag(p.q_weights), np.array([[p.r_weight]])
    stage = QuadraticStageCost(Q, R)
    A, B = linearize(f_s, 2, 1)
    term = terminal_ingredients(f_s, A, B, Q, R, stage, u_bound=plant.u_max, n_samples=p.terminal_samples, seed=0,
                                optimise=True)
    x_max = np.array(p.x_max)
    u_max = np.array([plant.u_max])
    sampled = jacobian_lipschitz(state_jacobian(f_s, 2, 1), np.r_[-x_max, -u_max], np.r_[x_max, u_max],
                                 n_samples=p.lipschitz_samples).value
    L_f_bound, L_f_int = certified_lipschitz(f_s, 2, 1, x_max, -u_max, u_max, ratio=1.01)
    L_c_int = quadratic_gradient_bound(Q, x_max, 1, "L_s in x on the x_max box, ")
    L_V_int = Interval.exact(term.L_V, "2 sqrt(alpha lambda_max(P)): attained on the boundary of X_f^n")
    L_Z_int = L_Z_intervals(L_V_int, L_f_int, L_c_int, p.N)
    constants = {"L_f": L_f_int, "L_c": L_c_int, "L_V": L_V_int, "L_Zs,0": L_Z_int[0],
                 f"L_Zs,{p.N - 1}": L_Z_int[-1]}
    L_f, L_c = L_f_int.upper, L_c_int.upper
    L_Z = L_Z_sequence(term.L_V, L_f, L_c, p.N)
    ex = PendulumsExample(
        params=p, plant=plant, f_s=f_s, Q=Q, R=R, stage=stage, A=A, B=B, term=term,
        V=QuadraticTerminalCost(term.P), x0=np.array(p.x0), L_f_bound=L_f_bound, L_f_sampled=sampled, L_f=L_f,
        L_c=L_c, constants=constants,
        L_Z=L_Z, L_Z_printed=L_Z_sequence(term.L_V, L_f, L_c, p.N, form="printed"),
        rule=None,
    )
    return dataclasses.replace(ex, rule=ex.event_rule())
