"""Chapter 3, Example 2 (Section 3.6.2): the underwater vehicle (unicycle) with camera constraints.

:func:`make_vehicle` assembles, from :class:`VehicleParameters`, the unicycle
kinematics, the camera/range constraints ``g(x) >= 0``, the quadratic cost with
the terminal cost ``V = terminal_factor x'Qx`` (no terminal set: the
linearisation at ``x_d`` is not controllable, see the page), the NMPC, the
Lipschitz constants and ``L_{Z_m}`` (3.15), and the rule (3.29).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import jacobian_lipschitz
from ..control import NMPCSettings, NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import camera_range_constraints, state_jacobian, unicycle_step
from ..simulate import ClosedLoopResult, uniform_disk
from ..theory import L_Z_sequence
from ..triggering import CostDecreaseTrigger
from ._common import Case, check_case, closed_loop
from ._params import assembles, normalise, parameter, parameters

__all__ = ["VehicleExample", "VehicleParameters", "make_vehicle"]

_PRINTED = "printed, Section 3.6.2"


@parameters
class VehicleParameters:
    """The parameters of Example 2 (Section 3.6.2); each with its value and its source."""

    dt: float = parameter(0.1, "Sampling time [s].", _PRINTED)
    N: int = parameter(20, "Prediction horizon.", _PRINTED)
    steps: int = parameter(
        150, "Simulated steps.", "chosen here (not printed): 15 s, the vehicle reaches x_d in less")
    sigma: float = parameter(
        0.9, "sigma of the rule (3.29).",
        "read from Section 3.6.2: 'the constant v taken equal to 0.9' (the symbol is garbled; sigma is "
        "the only free constant of the rule)")
    angle_of_view: float = parameter(
        np.pi / 3, "Angle of view a of the camera [rad].",
        "chosen here (not printed): 60 degrees, a plain camera; the target is in view from x0")
    r_max: float = parameter(
        10.0, "Range R_max [m].", "chosen here (not printed): x0 is 7.3 m from the target, inside the range")
    y_T: float = parameter(
        -0.5, "Margin y_T of the view-cone constraints [m].",
        "chosen here (not printed): x_d = 0 satisfies the cone only if y_T <= 0; -0.5 gives a margin")
    x0: tuple = parameter((-7.0, 2.0, -np.pi / 6), "Initial state [chi, y, theta].", f"{_PRINTED} (x_d = 0)")
    q_weights: tuple = parameter((3.0, 4.0, 0.05), "Diagonal of Q.", _PRINTED)
    r_weights: tuple = parameter((0.9, 1.0), "Diagonal of R.", _PRINTED)
    terminal_factor: float = parameter(
        10.0, "Terminal cost V(x) = terminal_factor x'Qx (no terminal set).",
        "chosen here: no LQR terminal controller exists (the linearisation at x_d is uncontrollable), "
        "so V is a weight on x_N only")
    u_norm_max: float = parameter(2.0, "Input bound ||u|| = sqrt(v^2 + omega^2) <= u_norm_max.", _PRINTED)
    w_max: float = parameter(
        0.7, "Disturbance bound ||w|| <= w_max, read as a velocity [m/s]: w_max dt per step on (chi, y).",
        "printed ||w|| <= 0.7, read as a velocity: 0.7 m per step is 3.5 times the input's reach")
    max_iter: int = parameter(
        300, "IPOPT iteration limit.", "chosen here: a failing solve stops early instead of after 3000 iterations")
    lipschitz_samples: int = parameter(
        3000, "Samples of X x U for the sampled L_f.",
        "chosen here: the sampled sup of ||df/dx|| no longer grows with more samples")
    seed: int = parameter(11, "Seed of the disturbance of the perturbed runs.",
                          "chosen here: any fixed seed; it makes the run reproducible")

    def __post_init__(self) -> None:
        normalise(self, positive=("dt", "r_max", "terminal_factor", "u_norm_max", "w_max"),
                  integers=("N", "steps", "max_iter", "lipschitz_samples"), seeds=("seed",),
                  reals=("angle_of_view", "y_T"), vectors={"x0": 3, "q_weights": 3, "r_weights": 2})
        if not 0 < self.angle_of_view < np.pi:
            raise ValueError(f"angle_of_view must lie in (0, pi), got {self.angle_of_view!r}")


@dataclass(frozen=True)
class VehicleExample:
    """Example 2, assembled by :func:`make_vehicle`.

    Attributes
    ----------
    params : VehicleParameters
    f : callable
        The unicycle kinematics (nominal part), step ``dt``.
    camera_range : callable
        ``g(x) >= 0``: the two view-cone rows and the range row (numpy and CasADi).
    x0 : (3,) ndarray
    Q, R : ndarray
    stage : QuadraticStageCost
    V : QuadraticTerminalCost
        ``terminal_factor Q``.
    mpc : NonlinearMPC
        The OCP with ``||u|| <= u_norm_max`` and ``g(x_j) >= 0``, ``j = 1..N``.
    w_step : float
        The per-step disturbance bound ``w_max dt`` on ``(chi, y)``.
    L_f, L_V, L_c : float
        ``L_f`` sampled on ``|chi|, |y| <= R_max``, ``|theta| <= pi``,
        ``|v|, |omega| <= u_norm_max``; ``L_V``, ``L_c`` on the ball
        ``||x|| <= ||(R_max, pi)||``.
    L_Z : tuple of float
        ``L_{Z_m}``, ``m = 0..N-1`` (3.15).
    rule : CostDecreaseTrigger
        (3.29a)-(3.29b).
    """

    params: VehicleParameters
    f: Any
    camera_range: Any
    x0: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    stage: QuadraticStageCost
    V: QuadraticTerminalCost
    mpc: NonlinearMPC
    w_step: float
    L_f: float
    L_V: float
    L_c: float
    L_Z: tuple
    rule: CostDecreaseTrigger

    def disturbance(self, gamma: float):
        """``w`` uniform in the disk ``||(w_chi, w_y)|| <= gamma``, ``w_theta = 0`` (as printed)."""
        return uniform_disk(gamma, dims=(0, 1), n=3)

    def min_constraint(self, result: ClosedLoopResult) -> float:
        """``min_k min_i g_i(x(k))`` along a run (< 0: the run left X)."""
        return min(float(np.min(self.camera_range(x))) for x in result.x)

    def run(self, rule: Any, case: Case, *, steps: int | None = None) -> ClosedLoopResult:
        """The closed loop from ``x0`` under ``rule`` in ``case`` (each run starts cold)."""
        check_case(case, tightened=False)   # the tightening empties the view cone near x_d
        steps = self.params.steps if steps is None else steps
        self.mpc.reset()
        return closed_loop(self.mpc.step, self.mpc.controller(), rule, self.x0, steps, case, self.disturbance,
                           self.params.seed)


@assembles(VehicleParameters)
def make_vehicle(p: VehicleParameters) -> VehicleExample:
    """Assemble Example 2 from :class:`VehicleParameters` (defaults) with ``overrides``."""
    import casadi as ca

    f = unicycle_step(p.dt)
    g = camera_range_constraints(p.angle_of_view, p.r_max, p.y_T)
    Q, R = np.diag(p.q_weights), np.diag(p.r_weights)
    stage, V = QuadraticStageCost(Q, R), QuadraticTerminalCost(p.terminal_factor * Q)
    u2 = p.u_norm_max**2
    mpc = NonlinearMPC(f, 3, 2, p.N, stage, V, input_constraints=lambda u: ca.sumsqr(u) - u2,
                       state_constraints=g, settings=NMPCSettings(solver="ipopt", max_iter=p.max_iter))
    um = p.u_norm_max
    lo, hi = np.r_[-p.r_max, -p.r_max, -np.pi, -um, -um], np.r_[p.r_max, p.r_max, np.pi, um, um]
    L_f = jacobian_lipschitz(state_jacobian(f, 3, 2), lo, hi, n_samples=p.lipschitz_samples).value
    rad = float(np.linalg.norm([p.r_max, np.pi]))
    L_V, L_c = V.lipschitz_on_ball(rad), stage.lipschitz_x(rad)
    L_Z = L_Z_sequence(L_V, L_f, L_c, p.N)
    return VehicleExample(
        params=p, f=f, camera_range=g, x0=np.array(p.x0), Q=Q, R=R, stage=stage, V=V, mpc=mpc,
        w_step=p.w_max * p.dt, L_f=L_f, L_V=L_V, L_c=L_c, L_Z=L_Z,
        rule=CostDecreaseTrigger(L_Z, stage.lower, p.sigma),
    )
