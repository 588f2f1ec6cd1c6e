"""Chapter 3, Example 2 (Section 3.6.2): the underwater vehicle (unicycle) with camera constraints.

:func:`make_vehicle` assembles, from :class:`VehicleParameters`, the unicycle
kinematics, the camera/range constraints ``g(x) >= 0``, the quadratic cost with
the terminal cost ``V = terminal_factor x'Qx`` (no terminal set: the
linearisation at ``x_d`` is not controllable, see the page), the NMPC, the same
NMPC with a terminal set ``V(x_N) <= c`` (to find the smallest feasible ``c``),
the Lipschitz constants as certified intervals, ``L_{Z_m}`` (3.15) and the rule
(3.29). The rule takes the certified **upper** bound of ``L_f`` (finite here).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..analysis import CertifiedBound, jacobian_lipschitz
from ..control import NMPCSettings, NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import camera_range_constraints, state_jacobian, unicycle_step
from ..simulate import ClosedLoopResult, uniform_disk
from ..theory import L_Z_sequence
from ..triggering import CostDecreaseTrigger
from ._certified import Interval, L_Z_intervals, certified_lipschitz, constants_text, radius_intervals
from ._common import Case, check_case, closed_loop, cost_decrease_rule, lipschitz_choice
from ._params import ANY_SEED, SAMPLED_LIPSCHITZ, assembles, normalise, parameter, parameters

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
        "chosen here (not printed): x_d = 0 satisfies the cone only if y_T <= 0; -0.5 gives a margin. "
        "Chapter 7 (7.3) defines y_T as the half-width of the target (y_T > 0), with which x_d = 0 "
        "is outside X: the page runs y_T = +0.5 too")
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
        3000, "Samples of X x U for the sampled L_f (printed for comparison only).",
        SAMPLED_LIPSCHITZ)
    seed: int = parameter(11, "Seed of the disturbance of the representative perturbed runs.",
                          ANY_SEED)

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
    mpc_terminal : NonlinearMPC
        The same OCP with the terminal set ``V(x_N) <= c`` (``c`` per solve, ``terminal_level=``).
    w_step : float
        The per-step disturbance bound ``w_max dt`` on ``(chi, y)``.
    L_f_bound : CertifiedBound
        ``[lower, upper]`` of ``L_f`` on ``|chi|, |y| <= R_max``, ``|theta| <= pi``,
        ``|v|, |omega| <= u_norm_max``.
    L_f_sampled : float
        The sampled ``sup ||df/dx||`` there (for comparison only).
    L_f, L_V, L_c : float
        The upper ends (what the rule takes); ``L_V``, ``L_c`` on the ball
        ``||x|| <= ||(R_max, pi)||``, which contains ``S = {||(chi, y)|| <= R_max, |theta| <= pi}``.
    constants : mapping of str to Interval
        Every constant of a guarantee as ``[lower, upper]`` with its method.
    L_Z : tuple of float
        ``L_{Z_m}``, ``m = 0..N-1`` (3.15).
    rule : CostDecreaseTrigger
        (3.29a)-(3.29b) with ``delta_i <= N - 1``, the book's reading (:meth:`event_rule` with the
        defaults).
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
    mpc_terminal: NonlinearMPC
    w_step: float
    L_f_bound: CertifiedBound
    L_f_sampled: float
    L_f: float
    L_V: float
    L_c: float
    constants: Mapping[str, Interval]
    L_Z: tuple
    rule: CostDecreaseTrigger

    def constants_text(self, spec: str = ".4g") -> str:
        """:attr:`constants`, one per line: name, ``[lower, upper]``, method."""
        return constants_text(self.constants, spec)

    def lipschitz_value(self, which: Any = "upper") -> float:
        """``L_f`` of a reading: ``"upper"`` (the default), ``"lower"``, ``"sampled"`` or a number."""
        return lipschitz_choice(which, self.constants["L_f"], self.L_f_sampled)

    def event_rule(self, L_f: Any = "upper", **options: Any) -> CostDecreaseTrigger:
        """(3.29a)-(3.29b) with ``L_f`` (:meth:`lipschitz_value`); ``options``: ``max_interval``
        (default ``"N - 1"``, ``None`` or an int) and those of
        :class:`~etmpc.triggering.CostDecreaseTrigger` (``form``, ``states``)."""
        return cost_decrease_rule(self.L_V, self.lipschitz_value(L_f), self.L_c, self.params.N, self.stage.lower,
                                  self.params.sigma, **options)

    def radii(self, gamma: float) -> tuple[Interval, ...]:
        """The radii of ``B_j``, ``j = 1..N``, for ``||w|| <= gamma`` per step, as intervals."""
        return radius_intervals(self.constants["L_f"], gamma, self.params.N)

    def disturbance(self, gamma: float):
        """``w`` uniform in the disk ``||(w_chi, w_y)|| <= gamma``, ``w_theta = 0`` (as printed)."""
        return uniform_disk(gamma, dims=(0, 1), n=3)

    def cost(self, result: ClosedLoopResult) -> float:
        """``sum_k L(x(k), u(k))`` over the run."""
        return result.stage_cost(self.Q, self.R)

    def min_constraint(self, result: ClosedLoopResult) -> float:
        """``min_k min_i g_i(x(k))`` along a run (< 0: the run left X)."""
        return min(float(np.min(self.camera_range(x))) for x in result.x)

    def constraint_margin(self, result: ClosedLoopResult) -> float:
        """:meth:`min_constraint` (< 0: the run left ``X``)."""
        return self.min_constraint(result)

    def distance(self, result: ClosedLoopResult) -> np.ndarray:
        """``||(chi, y)||`` along a run: the distance to the target."""
        return np.linalg.norm(result.x[:, :2], axis=1)

    def run(self, rule: Any, case: Case, *, steps: int | None = None, seed: int | None = None) -> ClosedLoopResult:
        """The closed loop from ``x0`` under ``rule`` in ``case`` (each run starts cold; ``seed``
        defaults to ``params.seed``)."""
        check_case(case, tightened=False)   # the tightening empties the view cone near x_d
        steps = self.params.steps if steps is None else steps
        self.mpc.reset()
        return closed_loop(self.mpc.step, self.mpc.controller(), rule, self.x0, steps, case, self.disturbance,
                           self.params.seed if seed is None else seed)

    def solve_with_terminal_set(self, level: float):
        """The OCP from ``x0`` with the terminal set ``V(x_N) <= level`` (cold start; raises
        :class:`~etmpc.errors.SolveError` if infeasible)."""
        self.mpc_terminal.reset()
        return self.mpc_terminal.solve(self.x0, terminal_level=level)

    def reading_config(self, w: float = 0.7, unit: str = "per step", L_f: Any = "upper",
                       form: str = "corrected", states: str = "predicted") -> tuple:
        """The effective parameters of one reading (for :func:`etmpc.examples.reading_runs`).

        ``w`` is the printed bound ``||w|| <= w`` read ``"per step"`` or ``"per second"``
        (a velocity: ``w dt`` per step).
        """
        scale = {"per step": 1.0, "per second": self.params.dt}
        if unit not in scale:
            raise ValueError(f"unit must be one of {list(scale)}, got {unit!r}")
        if not w >= 0:
            raise ValueError(f"a disturbance bound must be >= 0, got {w!r}")
        L = self.lipschitz_value(L_f)
        gamma = float(f"{float(w) * scale[unit]:.12g}")   # 0.7 m/s * 0.1 s and 0.07 per step: one run
        return (("gamma", gamma if gamma > 0 else None), ("tightened", False),
                ("rule", (("L_f", L), ("form", form), ("states", states))))


def _ocp(f, p: VehicleParameters, stage, V, g, terminal: bool) -> NonlinearMPC:
    import casadi as ca

    u2 = p.u_norm_max**2
    extra = dict(terminal_set=V, terminal_level=1.0) if terminal else {}
    return NonlinearMPC(f, 3, 2, p.N, stage, V, input_constraints=lambda u: ca.sumsqr(u) - u2,
                        state_constraints=g, settings=NMPCSettings(solver="ipopt", max_iter=p.max_iter), **extra)


@assembles(VehicleParameters)
def make_vehicle(p: VehicleParameters) -> VehicleExample:
    """Assemble Example 2 from :class:`VehicleParameters` (defaults) with ``overrides``."""
    f = unicycle_step(p.dt)
    g = camera_range_constraints(p.angle_of_view, p.r_max, p.y_T)
    Q, R = np.diag(p.q_weights), np.diag(p.r_weights)
    stage, V = QuadraticStageCost(Q, R), QuadraticTerminalCost(p.terminal_factor * Q)
    um = np.full(2, p.u_norm_max)
    x_box = np.array([p.r_max, p.r_max, np.pi])
    sampled = jacobian_lipschitz(state_jacobian(f, 3, 2), np.r_[-x_box, -um], np.r_[x_box, um],
                                 n_samples=p.lipschitz_samples).value
    L_f_bound, L_f_int = certified_lipschitz(f, 3, 2, x_box, -um, um)
    rad = float(np.linalg.norm([p.r_max, np.pi]))
    # on S = {||(chi, y)|| <= R_max, |theta| <= pi}: ||2Mx|| is largest at (0, R_max, pi) for diagonal M
    # with its largest entry on y (Q = diag(3, 4, 0.05)); S lies in the ball ||x|| <= rad (Lemma 10's form)
    x_star = np.array([0.0, p.r_max, np.pi])
    how = "lower: ||2Mx|| at (0, R_max, pi) in S; upper: 2 lambda_max(M) ||(R_max, pi)|| (ball containing S)"
    L_V_int = Interval(float(np.linalg.norm(2 * V.P @ x_star)), V.lipschitz_on_ball(rad), how.replace("M", "P"))
    L_c_int = Interval(float(np.linalg.norm(2 * Q @ x_star)), stage.lipschitz_x(rad), how.replace("M", "Q"))
    L_Z_int = L_Z_intervals(L_V_int, L_f_int, L_c_int, p.N)
    rad_int = radius_intervals(L_f_int, p.w_max * p.dt, p.N)
    constants = {"L_f": L_f_int, "L_V": L_V_int, "L_c": L_c_int, "L_Z0": L_Z_int[0],
                 f"L_Z{p.N - 1}": L_Z_int[-1], f"radius of B_{p.N}, gamma = w_max dt": rad_int[-1]}
    L_f, L_V, L_c = L_f_int.upper, L_V_int.upper, L_c_int.upper
    ex = VehicleExample(
        params=p, f=f, camera_range=g, x0=np.array(p.x0), Q=Q, R=R, stage=stage, V=V,
        mpc=_ocp(f, p, stage, V, g, False), mpc_terminal=_ocp(f, p, stage, V, g, True),
        w_step=p.w_max * p.dt, L_f_bound=L_f_bound, L_f_sampled=sampled, L_f=L_f, L_V=L_V, L_c=L_c,
        constants=constants, L_Z=L_Z_sequence(L_V, L_f, L_c, p.N), rule=None)
    return dataclasses.replace(ex, rule=ex.event_rule())
