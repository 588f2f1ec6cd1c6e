"""Chapter 3, Example 1 (Section 3.6.1): the two-link manipulator under event-triggered NMPC.

:func:`make_arm` assembles, from :class:`ArmParameters`, everything the page
uses: the RK4 model of (3.44), the quadratic cost, the terminal ingredients of
Assumptions 3-5, the Lipschitz constants, the constants ``L_{Z_m}`` (3.15),
(3.11) and (3.12), three NMPCs (one for the runs, one for verification solves,
one with the tightening ``X_j = X ~ B_j``) and the rule (3.29) with (3.11).

Examples
--------
>>> from etmpc.examples import make_arm
>>> ex = make_arm()                    # the defaults; make_arm(N=12) changes one
>>> ex.params.N, len(ex.L_Z), ex.params.x0 == (ex.x0[0], 0.0, 0.0, 0.0)
(10, 10, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import (LipschitzEstimate, TerminalIngredients, jacobian_lipschitz, lipschitz_margin,
                        terminal_ingredients)
from ..control import NMPCSettings, NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import ManipulatorParams, linearize, manipulator_dynamics, rk4, state_jacobian
from ..simulate import ClosedLoopResult, uniform_box
from ..theory import L_Z_sequence, ball_radii, disturbance_bounds_312, feasibility_error_bounds
from ..triggering import CostDecreaseTrigger
from ._common import Case, check_case, closed_loop
from ._params import assembles, normalise, parameter, parameters

__all__ = ["ArmExample", "ArmParameters", "make_arm"]

_SEED = "chosen here: any fixed seed; it makes the run reproducible"


@parameters
class ArmParameters:
    """The parameters of Example 1 (Section 3.6.1); each with its value and its source."""

    robot: ManipulatorParams = parameter(
        ManipulatorParams(), "Masses, link lengths, gravity and the torque bound |tau_i| <= tau_max.",
        "chosen here: Section 3.6.1 takes them 'as in [LK97]' without printing them; "
        "see etmpc.models.ManipulatorParams")
    dt: float = parameter(
        0.1, "Sampling time of the RK4 discretisation [s].",
        "chosen here (not printed): dt = 0.05 s makes the OCP infeasible from x0, a 0.5 s horizon "
        "cannot reach X_f")
    N: int = parameter(10, "Prediction horizon.", "printed, Section 3.6.1")
    steps: int = parameter(
        150, "Simulated steps.",
        "chosen here (not printed): 15 s, well past the step 80 after which Section 3.6.1 calls the "
        "arm converged")
    sigma: float = parameter(
        0.98, "sigma of the rule (3.29a)-(3.29b), in (0, 1).",
        "chosen here (Chapter 3 prints none): the value of Chapter 2's example (2.40)")
    x0: tuple = parameter((np.pi / 2, 0.0, 0.0, 0.0), "Initial state [q1, q2, dq1, dq2].",
                          "printed, Section 3.6.1 (x_d = 0)")
    q_weights: tuple = parameter(
        (10.0, 10.0, 1.0, 1.0), "Diagonal of Q in L(x, u) = x'Qx + u'Ru.",
        "chosen here (no weights printed): the joint angles, the regulated output, weigh ten times "
        "the velocities")
    r_weight: float = parameter(
        0.1, "R = r_weight I.",
        "chosen here (no weight printed): torque cheap against Q, so that the bound tau_max shapes the input")
    x_max: tuple = parameter(
        (np.pi, np.pi, np.pi, np.pi), "The state set X = {|x_i| <= x_max_i} (|q_i| <= pi rad, |dq_i| <= pi rad/s).",
        "chosen here (no X printed): half a turn per joint and pi rad/s; x0 lies inside")
    kappa: float = parameter(
        2.0, "Terminal weight: (A+BK)'P(A+BK) - P = -kappa (Q + K'RK), kappa > 1.",
        "chosen here: kappa > 1 leaves a margin for the nonlinearity (etmpc.analysis.terminal_ingredients)")
    terminal_samples: int = parameter(
        1000, "States sampled in X_f^n to fix alpha and alpha_v (half on its boundary).",
        "chosen here: alpha and alpha_v are sampled estimates; 1000 keeps them stable to 3 digits")
    terminal_seed: int = parameter(0, "Seed of those samples.", _SEED)
    lipschitz_samples: int = parameter(
        3000, "Samples of X x U for the sampled L_f.",
        "chosen here: the sampled sup of ||df/dx|| no longer grows with more samples")
    lipschitz_seed: int = parameter(0, "Seed of those samples.", _SEED)
    seed: int = parameter(7, "Seed of the disturbance of the perturbed runs.", _SEED)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, ManipulatorParams):
            raise TypeError(f"robot must be a ManipulatorParams, got {type(self.robot).__name__}")
        normalise(self, positive=("dt", "r_weight", "kappa"),
                  integers=("N", "steps", "terminal_samples", "lipschitz_samples"),
                  seeds=("terminal_seed", "lipschitz_seed", "seed"), vectors={"x0": 4, "q_weights": 4, "x_max": 4})
        if self.kappa <= 1 or min(self.q_weights) <= 0 or min(self.x_max) <= 0:
            raise ValueError("need kappa > 1, q_weights > 0 and x_max > 0")


@dataclass(frozen=True)
class ArmExample:
    """Example 1, assembled by :func:`make_arm`.

    Attributes
    ----------
    params : ArmParameters
    robot : ManipulatorParams
    f : callable
        ``x+ = f(x, u)``: RK4 of (3.44) with step ``dt`` (numpy and CasADi).
    x0, x_max : (4,) ndarray
    Q, R : ndarray
        Weights of ``L(x, u) = x'Qx + u'Ru``.
    stage : QuadraticStageCost
    A, B : ndarray
        Linearisation at the origin.
    term : TerminalIngredients
        ``h = Kx``, ``V = x'Px``, ``alpha``, ``alpha_v``, ``L_V`` (Assumptions 3-5).
    V_f : QuadraticTerminalCost
        ``V`` as a cost and as the terminal set ``V(x_N) <= alpha_v``.
    box : (lo, hi)
        ``X x U`` as a box in ``z = [x; u]``, where ``L_f`` is sampled.
    lipschitz : LipschitzEstimate
        The sampled ``sup ||df/dx||`` on ``box``; ``L_f = lipschitz.value``.
    L_f, L_c, L_cu : float
        Lipschitz constants of ``f`` in ``x``, of ``L`` in ``x`` on ``X`` and in ``u`` on ``U``.
    L_Z : tuple of float
        ``L_{Z_m}``, ``m = 0..N-1`` (3.15).
    feasibility_311, gamma_312 : tuple of float
        The bounds (3.11) on ``e`` and (3.12) on ``gamma``, ``m = 0..N-1``.
    mpc_run, mpc_check, mpc_tight : NonlinearMPC
        For the runs, for verification solves (its own warm start), and with the
        tightening margins as a parameter.
    rule : CostDecreaseTrigger
        (3.29a)-(3.29b) with (3.11).
    """

    params: ArmParameters
    robot: ManipulatorParams
    f: Any
    x0: np.ndarray
    x_max: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    stage: QuadraticStageCost
    A: np.ndarray
    B: np.ndarray
    term: TerminalIngredients
    V_f: QuadraticTerminalCost
    box: tuple
    lipschitz: LipschitzEstimate
    L_f: float
    L_c: float
    L_cu: float
    L_Z: tuple
    feasibility_311: tuple
    gamma_312: tuple
    mpc_run: NonlinearMPC
    mpc_check: NonlinearMPC
    mpc_tight: NonlinearMPC
    rule: CostDecreaseTrigger

    @property
    def gamma_max(self) -> float:
        """The largest ``gamma`` that (3.12) allows for every ``m``."""
        return min(self.gamma_312)

    def margins(self, gamma: float) -> np.ndarray:
        """Margins ``(8, N)`` of ``X_j = X ~ B_j`` (Lemma 1 radii; each row of ``g`` is 1-Lipschitz)."""
        radii = ball_radii(self.L_f, gamma, self.params.N)
        return np.tile([lipschitz_margin(1.0, r) for r in radii], (8, 1))

    def disturbance(self, gamma: float):
        """``w`` uniform in the box ``|w_i| <= gamma/2``, so ``||w|| <= gamma``."""
        return uniform_box(gamma / 2, 4)

    def excursion(self, result: ClosedLoopResult) -> float:
        """Largest ``|x_i| - x_max_i`` along a run, 0 if it stayed in ``X``."""
        return max(0.0, float(np.max(np.abs(result.x) - self.x_max)))

    def run(self, rule: Any, case: Case, *, steps: int | None = None) -> ClosedLoopResult:
        """The closed loop from ``x0`` under ``rule`` in ``case`` (each run starts cold).

        A tightened case solves ``mpc_tight`` with :meth:`margins` for ``case.gamma``.
        """
        check_case(case)
        steps = self.params.steps if steps is None else steps
        solver = self.mpc_tight if case.tightened else self.mpc_run
        solver.reset()
        ctrl = solver.controller(margins=self.margins(case.gamma)) if case.tightened else solver.controller()
        return closed_loop(solver.step, ctrl, rule, self.x0, steps, case, self.disturbance, self.params.seed)


def _nmpc(f, p: ArmParameters, stage, V_f, term: TerminalIngredients, x_max: np.ndarray,
          tightening: bool) -> NonlinearMPC:
    import casadi as ca

    def box(x):  # x in X  <=>  g(x) >= 0 (8 rows, each 1-Lipschitz)
        return ca.vertcat(x_max - x, x_max + x)

    tau = p.robot.tau_max
    return NonlinearMPC(f, 4, 2, p.N, stage, V_f, u_bounds=(-tau, tau), state_constraints=box,
                        tightening=tightening, terminal_set=V_f, terminal_level=term.alpha_v,
                        settings=NMPCSettings(solver="ipopt"))


@assembles(ArmParameters)
def make_arm(p: ArmParameters) -> ArmExample:
    """Assemble Example 1 from :class:`ArmParameters` (defaults) with ``overrides``."""
    robot = p.robot
    x_max = np.array(p.x_max)
    f = rk4(manipulator_dynamics(robot), p.dt)
    Q, R = np.diag(p.q_weights), p.r_weight * np.eye(2)
    stage = QuadraticStageCost(Q, R)
    A, B = linearize(f, 4, 2)
    term = terminal_ingredients(
        f, A, B, Q, R, stage, u_ok=lambda u: bool(np.all(np.abs(u) <= robot.tau_max)),
        x_ok=lambda x: bool(np.all(np.abs(x) <= x_max)), kappa=p.kappa, n_samples=p.terminal_samples,
        seed=p.terminal_seed)
    tau = [robot.tau_max] * 2
    box = (np.r_[-x_max, -robot.tau_max, -robot.tau_max], np.r_[x_max, robot.tau_max, robot.tau_max])
    lip = jacobian_lipschitz(state_jacobian(f, 4, 2), *box, n_samples=p.lipschitz_samples, seed=p.lipschitz_seed)
    L_f, N = lip.value, p.N
    L_c = stage.lipschitz_x(np.linalg.norm(x_max))
    ab = (term.alpha, term.alpha_v, term.L_V, L_f, N)
    feas = feasibility_error_bounds(*ab)
    L_Z = L_Z_sequence(term.L_V, L_f, L_c, N)
    V_f = QuadraticTerminalCost(term.P)
    return ArmExample(
        params=p, robot=robot, f=f, x0=np.array(p.x0), x_max=x_max, Q=Q, R=R, stage=stage, A=A, B=B,
        term=term, V_f=V_f, box=box, lipschitz=lip, L_f=L_f, L_c=L_c, L_cu=stage.lipschitz_u(np.linalg.norm(tau)),
        L_Z=L_Z, feasibility_311=feas, gamma_312=disturbance_bounds_312(*ab),
        mpc_run=_nmpc(f, p, stage, V_f, term, x_max, False), mpc_check=_nmpc(f, p, stage, V_f, term, x_max, False),
        mpc_tight=_nmpc(f, p, stage, V_f, term, x_max, True),
        rule=CostDecreaseTrigger(L_Z, stage.lower, p.sigma, feasibility=feas),
    )
