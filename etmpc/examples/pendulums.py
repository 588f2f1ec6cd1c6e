"""Chapter 3, Section 3.4: decentralized event-triggered NMPC on two coupled pendulums.

The thesis gives no decentralized example; this one is constructed
(:class:`etmpc.models.CoupledPendulums`). :func:`make_pendulums` assembles, from
:class:`PendulumsParameters`, each agent's local model ``f_s`` (3.33), cost,
terminal ingredients, Lipschitz constants and ``L_{Z_{s,j}}`` ((3.15) form and
(3.36) as printed), and runs both agents, each with its own NMPC and rule and
no information exchange (:func:`etmpc.simulate.simulate_decentralized`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import TerminalIngredients, jacobian_lipschitz, terminal_ingredients
from ..control import NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import CoupledPendulums, linearize, state_jacobian
from ..simulate import Agent, DecentralizedResult, simulate_decentralized
from ..theory import L_Z_sequence
from ..triggering import CostDecreaseTrigger
from ._common import Case, check_case
from ._params import assembles, normalise, parameter, parameters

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
        1000, "States sampled in X_f^n (terminal ingredients).", "chosen here: as for Example 1")
    lipschitz_samples: int = parameter(
        2000, "Samples of X x U for the sampled L_f.",
        "chosen here: the sampled sup of ||df/dx|| no longer grows with more samples")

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
    L_f, L_c : float
        Of ``f_s`` in ``x`` (sampled) and of ``L_s`` on the ``x_max`` box.
    L_Z, L_Z_printed : tuple of float
        ``L_{Z_{s,j}}``, ``j = 0..N-1``: the (3.15) form used by the rule, and
        (3.36) as printed.
    rule : CostDecreaseTrigger
        (3.36) with the (3.15) form of ``L_{Z_{s,j}}``, for each agent.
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
    L_f: float
    L_c: float
    L_Z: tuple
    L_Z_printed: tuple
    rule: CostDecreaseTrigger

    def local_mpc(self) -> NonlinearMPC:
        """A fresh NMPC (3.35) for one agent, on its own model ``f_s``."""
        u_max = self.plant.u_max
        return NonlinearMPC(self.f_s, 2, 1, self.params.N, self.stage, self.V, u_bounds=(-u_max, u_max),
                            terminal_set=self.V, terminal_level=self.term.alpha_v)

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
    term = terminal_ingredients(f_s, A, B, Q, R, stage, u_ok=lambda u: bool(np.all(np.abs(u) <= plant.u_max)),
                                n_samples=p.terminal_samples, seed=0)
    x_max = np.array(p.x_max)
    L_f = jacobian_lipschitz(state_jacobian(f_s, 2, 1), np.r_[-x_max, -plant.u_max], np.r_[x_max, plant.u_max],
                             n_samples=p.lipschitz_samples).value
    L_c = stage.lipschitz_x(np.linalg.norm(x_max))
    L_Z = L_Z_sequence(term.L_V, L_f, L_c, p.N)
    return PendulumsExample(
        params=p, plant=plant, f_s=f_s, Q=Q, R=R, stage=stage, A=A, B=B, term=term,
        V=QuadraticTerminalCost(term.P), x0=np.array(p.x0), L_f=L_f, L_c=L_c,
        L_Z=L_Z, L_Z_printed=L_Z_sequence(term.L_V, L_f, L_c, p.N, form="printed"),
        rule=CostDecreaseTrigger(L_Z, stage.lower, p.sigma),
    )
