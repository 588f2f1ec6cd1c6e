"""Chapter 3, Example 1 (Section 3.6.1): the two-link manipulator under event-triggered NMPC.

:func:`make_arm` assembles, from :class:`ArmParameters`, everything the page
uses: the RK4 model of (3.44), the quadratic cost, the terminal ingredients of
Assumptions 3-5, the Lipschitz constants as certified intervals, the constants
``L_{Z_m}`` (3.15), (3.11) and (3.12), three NMPCs (one for the runs, one for
verification solves, one with the tightening ``X_j = X ~ B_j``) and the rule
(3.29) with (3.11).

The Lipschitz constant ``L_f`` of the RK4 model on ``X x U`` is certified from
below only: multi-start local maximisation gives a lower bound, and interval
arithmetic gives no finite upper bound within the budget (the dependency
problem through the inverse mass matrix). The rule and the checks therefore
take the **certified lower bound** (:attr:`ArmExample.L_f`), and only
conclusions that are monotone in ``L_f`` are drawn from them: ``L_{Z_m}``
grows with ``L_f`` (so the rule computed here fires no more often than one with
the true constant, at ``j = 1``), the bounds (3.11)-(3.12) decrease with it (so
the values here are upper bounds of the certified ones).

Examples
--------
>>> from etmpc.examples import make_arm
>>> ex = make_arm()                    # the defaults; make_arm(N=12) changes one
>>> ex.params.N, len(ex.L_Z), ex.params.x0 == (ex.x0[0], 0.0, 0.0, 0.0)
(10, 10, True)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..analysis import (CertifiedBound, LipschitzEstimate, TerminalIngredients, jacobian_lipschitz,
                        lipschitz_margin, terminal_ingredients)
from ..control import NMPCSettings, NonlinearMPC, QuadraticStageCost, QuadraticTerminalCost
from ..models import ManipulatorParams, linearize, manipulator_dynamics, rk4, state_jacobian
from ..simulate import ClosedLoopResult, uniform_box
from ..theory import L_Z_sequence, ball_radii, disturbance_bounds_312, feasibility_error_bounds
from ..triggering import CostDecreaseTrigger
from ._certified import (Interval, L_Z_intervals, bound_intervals, certified_lipschitz, constants_text,
                         quadratic_gradient_bound, radius_intervals)
from ._common import Case, check_case, closed_loop, cost_decrease_rule, lipschitz_choice
from ._params import ANY_SEED, SAMPLED_LIPSCHITZ, assembles, normalise, parameter, parameters

__all__ = ["ArmExample", "ArmParameters", "make_arm"]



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
        1000, "States sampled in X_f^n (half on its boundary) to start the search for alpha and alpha_v.",
        "chosen here: the box levels of X and U are exact; (3.6) and alpha_v are maximised from the best "
        "samples (multi-start local search, optimise=True); 1000 keeps them stable to 3 digits")
    terminal_seed: int = parameter(0, "Seed of those samples.", ANY_SEED)
    lipschitz_samples: int = parameter(
        3000, "Samples of X x U for the sampled L_f (printed for comparison only).",
        SAMPLED_LIPSCHITZ)
    lipschitz_seed: int = parameter(0, "Seed of those samples.", ANY_SEED)
    lipschitz_boxes: int = parameter(
        20000, "Budget (sub-boxes) of the interval-arithmetic upper bound of L_f.",
        "chosen here: a few seconds; checked once with ten times more (200000 boxes, about 20 s): no "
        "finite bound either (the interval enclosure through the inverse mass matrix of (3.44) stays "
        "unbounded on the sub-boxes that remain)")
    seed: int = parameter(7, "Seed of the disturbance of the representative perturbed runs.", ANY_SEED)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, ManipulatorParams):
            raise TypeError(f"robot must be a ManipulatorParams, got {type(self.robot).__name__}")
        normalise(self, positive=("dt", "r_weight", "kappa"),
                  integers=("N", "steps", "terminal_samples", "lipschitz_samples", "lipschitz_boxes"),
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
        ``h = Kx``, ``V = x'Px``, ``alpha``, ``alpha_v``, ``L_V`` (Assumptions 3-5): ``alpha``
        capped at the exact level where ``X_f^n`` leaves ``X`` or ``K X_f^n`` leaves ``U``,
        (3.6) and ``alpha_v`` maximised over ``X_f^n`` (``term.optimisation``).
    V_f : QuadraticTerminalCost
        ``V`` as a cost and as the terminal set ``V(x_N) <= alpha_v``.
    box : (lo, hi)
        ``X x U`` as a box in ``z = [x; u]``, where ``L_f`` is taken.
    lipschitz : LipschitzEstimate
        The sampled ``sup ||df/dx||`` on ``box`` (for comparison only).
    L_f_bound : CertifiedBound
        The certified ``[lower, upper]`` of ``L_f`` (``upper = inf`` within the budget).
    L_f : float
        ``L_f_bound.lower``: the value the rule and the checks take (see the module docstring).
    L_c, L_cu : float
        Lipschitz constants of ``L`` in ``x`` on ``X`` and in ``u`` on ``U`` (certified, exact for
        the quadratic cost on the boxes; the upper ends).
    constants : mapping of str to Interval
        Every constant of a guarantee as ``[lower, upper]`` with its method.
    L_Z : tuple of float
        ``L_{Z_m}``, ``m = 0..N-1`` (3.15), with :attr:`L_f`.
    feasibility_311, gamma_312 : tuple of float
        The bounds (3.11) on ``e`` and (3.12) on ``gamma``, ``m = 0..N-1``, with
        :attr:`L_f` (upper bounds of the certified ones).
    mpc_run, mpc_check, mpc_tight : NonlinearMPC
        For the runs, for verification solves (its own warm start), and with the
        tightening margins as a parameter.
    rule : CostDecreaseTrigger
        (3.29a)-(3.29b) with (3.11) and ``delta_i <= N - 1``, the book's reading
        (:meth:`event_rule` with the defaults).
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
    L_f_bound: CertifiedBound
    L_f: float
    L_c: float
    L_cu: float
    constants: Mapping[str, Interval]
    L_Z: tuple
    feasibility_311: tuple
    gamma_312: tuple
    mpc_run: NonlinearMPC
    mpc_check: NonlinearMPC
    mpc_tight: NonlinearMPC
    rule: CostDecreaseTrigger

    @property
    def gamma_max(self) -> float:
        """The largest ``gamma`` that (3.12) allows for every ``m``, with :attr:`L_f` (an upper bound)."""
        return min(self.gamma_312)

    def constants_text(self, spec: str = ".4g") -> str:
        """:attr:`constants`, one per line: name, ``[lower, upper]``, method."""
        return constants_text(self.constants, spec)

    def lipschitz_value(self, which: Any = "lower") -> float:
        """``L_f`` of a reading: ``"lower"`` (the default), ``"sampled"``, ``"upper"`` (``inf``: raises) or a number."""
        return lipschitz_choice(which, self.constants["L_f"], self.lipschitz.value)

    def gamma_312_for(self, L_f: Any = "lower") -> float:
        """``min_m`` of (3.12) with this ``L_f`` (:meth:`lipschitz_value`)."""
        t = self.term
        return min(disturbance_bounds_312(t.alpha, t.alpha_v, t.L_V, self.lipschitz_value(L_f), self.params.N))

    def event_rule(self, L_f: Any = "lower", *, feasibility: bool = True, **options: Any) -> CostDecreaseTrigger:
        """(3.29a)-(3.29b) (and (3.11) if ``feasibility``) with ``L_f`` (:meth:`lipschitz_value`).

        ``options``: ``max_interval`` (default ``"N - 1"``: ``delta_i <= N - 1`` as in
        Section 3.2; ``None``: only the plan's ``N`` inputs limit it; or an int)
        and those of :class:`~etmpc.triggering.CostDecreaseTrigger` (``form``, ``states``).
        """
        t, N = self.term, self.params.N
        feas = (lambda L: feasibility_error_bounds(t.alpha, t.alpha_v, t.L_V, L, N)) if feasibility else None
        return cost_decrease_rule(t.L_V, self.lipschitz_value(L_f), self.L_c, N, self.stage.lower,
                                  self.params.sigma, feasibility=feas, **options)

    def margins(self, gamma: float, L_f: Any = "lower") -> np.ndarray:
        """Margins ``(8, N)`` of ``X_j = X ~ B_j`` (Lemma 1 radii; each row of ``g`` is 1-Lipschitz).

        With the lower bound of ``L_f`` the radii are lower bounds of the certified ones.
        """
        radii = ball_radii(self.lipschitz_value(L_f), gamma, self.params.N)
        return np.tile([lipschitz_margin(1.0, r) for r in radii], (8, 1))

    def disturbance(self, gamma: float):
        """``w`` uniform in the box ``|w_i| <= gamma/2``, so ``||w|| <= gamma``."""
        return uniform_box(gamma / 2, 4)

    def cost(self, result: ClosedLoopResult) -> float:
        """``sum_k L(x(k), u(k))`` over the run."""
        return result.stage_cost(self.Q, self.R)

    def excursion(self, result: ClosedLoopResult) -> float:
        """Largest ``|x_i| - x_max_i`` along a run, 0 if it stayed in ``X``."""
        return max(0.0, float(np.max(np.abs(result.x) - self.x_max)))

    def constraint_margin(self, result: ClosedLoopResult) -> float:
        """``min_k min_i (x_max_i - |x_i(k)|)`` (< 0: the run left ``X``)."""
        return float(np.min(self.x_max - np.abs(result.x)))

    def distance(self, result: ClosedLoopResult) -> np.ndarray:
        """``||x(k) - x_d||`` along a run (``x_d = 0``)."""
        return np.linalg.norm(result.x, axis=1)

    def cost_split_residual(self, result: ClosedLoopResult, states: str = "predicted") -> float:
        """How far the split of ``J*_N(k_i)`` behind (3.17)/(3.22) is from an identity, at ``states``.

        The proof of Lemma 3 writes ``J*_N(k_i) = sum_{l<=m} L(z_l, u*_l) +
        sum_{l>m} L(x^_l, u*_l) + V(x^_N)`` and removes the first sum. With
        ``z_l = x^(k_i+l | k_i)`` (``"predicted"``) this is the definition of the
        cost (the residual is the solver's accuracy); with the measured
        ``z_l = x_{k_i+l}`` (``"measured"``, as (3.15) and (3.29a) print) it is
        not. Returns ``max |J*_N(k_i) - split|`` over the intervals of ``result``
        and ``m = 0..j-1`` within each (``j`` the interval's length).
        """
        if states not in ("predicted", "measured"):
            raise ValueError(f"states must be 'predicted' or 'measured', got {states!r}")
        ks = list(result.trigger_instants) + [result.steps]
        worst = 0.0
        for plan, k_i, k_next in zip(result.plans, ks[:-1], ks[1:]):
            xh, U = np.asarray(plan.reference), np.asarray(plan.inputs)
            costs = [float(self.stage(xh[l], U[l])) for l in range(len(U))]
            tail = float(self.V_f(xh[len(U)]))
            for m in range(min(k_next - k_i, len(U))):
                z = xh if states == "predicted" else result.x[k_i:]
                split = sum(float(self.stage(z[l], U[l])) for l in range(m + 1)) + sum(costs[m + 1:]) + tail
                worst = max(worst, abs(plan.cost - split))
        return worst

    def run(self, rule: Any, case: Case, *, steps: int | None = None, seed: int | None = None,
            L_f: Any = "lower") -> ClosedLoopResult:
        """The closed loop from ``x0`` under ``rule`` in ``case`` (each run starts cold).

        A tightened case solves ``mpc_tight`` with :meth:`margins` for ``case.gamma``
        and ``L_f``; ``seed`` defaults to ``params.seed``.
        """
        check_case(case)
        steps = self.params.steps if steps is None else steps
        solver = self.mpc_tight if case.tightened else self.mpc_run
        solver.reset()
        ctrl = solver.controller(margins=self.margins(case.gamma, L_f)) if case.tightened else solver.controller()
        return closed_loop(solver.step, ctrl, rule, self.x0, steps, case, self.disturbance,
                           self.params.seed if seed is None else seed)

    def reading_config(self, case: str = "gamma = 1e-3", L_f: Any = "lower", form: str = "corrected",
                       states: str = "predicted", feasibility: bool = True) -> tuple:
        """The effective parameters of one reading of the rule (for :func:`etmpc.examples.reading_runs`).

        ``case``: ``"gamma = 1e-3"``, ``"gamma_312/2"`` (tightened, (3.12) with
        this ``L_f``) or ``"nominal"``.
        """
        L = self.lipschitz_value(L_f)
        cases = {"gamma = 1e-3": (1e-3, False), "nominal": (None, False),
                 "gamma_312/2": (self.gamma_312_for(L) / 2, True)}
        if case not in cases:
            raise ValueError(f"case must be one of {list(cases)}, got {case!r}")
        gamma, tightened = cases[case]
        return (("gamma", gamma), ("tightened", tightened), ("L_f", L),
                ("rule", (("L_f", L), ("feasibility", bool(feasibility)), ("form", form), ("states", states))))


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
    term = terminal_ingredients(f, A, B, Q, R, stage, x_bound=x_max, u_bound=robot.tau_max, kappa=p.kappa,
                                n_samples=p.terminal_samples, seed=p.terminal_seed, optimise=True)
    tau = np.full(2, robot.tau_max)
    box = (np.r_[-x_max, -tau], np.r_[x_max, tau])
    lip = jacobian_lipschitz(state_jacobian(f, 4, 2), *box, n_samples=p.lipschitz_samples, seed=p.lipschitz_seed)
    L_f_bound, L_f_int = certified_lipschitz(f, 4, 2, x_max, -tau, tau, max_boxes=p.lipschitz_boxes)
    N = p.N
    L_c_int = quadratic_gradient_bound(Q, x_max, 2, "L(x, u) in x on X, ")
    L_cu_int = quadratic_gradient_bound(R, tau, 4, "L(x, u) in u on U, ")
    L_V_int = Interval.exact(term.L_V, "2 sqrt(alpha lambda_max(P)): attained on the boundary of X_f^n "
                                       "(for the alpha of the terminal ingredients)")
    L_Z_int = L_Z_intervals(L_V_int, L_f_int, L_c_int, N)
    feas_int = bound_intervals("3.11", term.alpha, term.alpha_v, L_V_int, L_f_int, N)
    gam_int = bound_intervals("3.12", term.alpha, term.alpha_v, L_V_int, L_f_int, N)
    rad_int = radius_intervals(L_f_int, 1.0, N)
    constants = {
        "L_f": L_f_int, "L_c": L_c_int, "L_cu": L_cu_int, "L_V": L_V_int,
        "L_Z0": L_Z_int[0], f"L_Z{N - 1}": L_Z_int[-1],
        "(3.11) e bound, m = 0": feas_int[0], f"(3.11) e bound, m = {N - 1}": feas_int[-1],
        "(3.12) gamma bound, min over m": Interval(min(g.lower for g in gam_int), min(g.upper for g in gam_int),
                                                   gam_int[0].method),
        f"radius of B_{N} per unit gamma": rad_int[-1],
    }
    L_f, L_c = L_f_int.lower, L_c_int.upper
    ab = (term.alpha, term.alpha_v, term.L_V, L_f, N)
    V_f = QuadraticTerminalCost(term.P)
    ex = ArmExample(
        params=p, robot=robot, f=f, x0=np.array(p.x0), x_max=x_max, Q=Q, R=R, stage=stage, A=A, B=B,
        term=term, V_f=V_f, box=box, lipschitz=lip, L_f_bound=L_f_bound, L_f=L_f, L_c=L_c, L_cu=L_cu_int.upper,
        constants=constants, L_Z=L_Z_sequence(term.L_V, L_f, L_c, N), feasibility_311=feasibility_error_bounds(*ab),
        gamma_312=disturbance_bounds_312(*ab),
        mpc_run=_nmpc(f, p, stage, V_f, term, x_max, False), mpc_check=_nmpc(f, p, stage, V_f, term, x_max, False),
        mpc_tight=_nmpc(f, p, stage, V_f, term, x_max, True), rule=None)
    return dataclasses.replace(ex, rule=ex.event_rule())
