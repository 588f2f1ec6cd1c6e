"""Chapter 9, Section 9.4: the two-link arm against a compliant wall, parallel force/position control.

The scheme of Fig. 9-1, assembled from :class:`CompliantParameters`:

* the environment (9.1), (9.16): :class:`~etmpc.models.CompliantWall`;
  the plant's wall has stiffness ``k_f`` (1000 N/m nominal, 900 and 1100 perturbed),
  the prediction model's always the modelled ``k_f = 1000`` N/m (Section 9.4.2);
* the force loop (9.2)-(9.4): ``Delta f = f_d - f`` from the *measured* force,
  ``p_c = K_F Delta f + K_I int Delta f``, ``p_r = p_c + p_d``;
* the position loop in joint space: ``x^*(k) = [q_r, 0]`` with ``q_r`` the
  inverse kinematics of ``p_r`` and ``u^*(k)`` the torque that holds the model
  at rest there (gravity and, in contact, ``J^T K_f (p - p_e)``), given to one of
  three position laws:

  - ``"gradient"``: :class:`~etmpc.control.GradientMPC` (9.9)-(9.13);
  - ``"pd"``: PD with gravity compensation, ``tau = J^T (K_P (p_r - p) - K_D p') + g(q)``;
  - ``"nmpc"``: :class:`~etmpc.control.NonlinearMPC` (IPOPT) on the same model and
    horizon, tracking ``x^*`` (the reference as constant extra states).

Every run goes through the one loop :func:`etmpc.simulate.simulate` with
``PeriodicTrigger(1)`` (time-triggered, one update per step).

The arm's parameters are not printed ("as in [LK97]"): the arm of Chapter 3
(:class:`~etmpc.models.ManipulatorParams`, unit masses at the tips of unit links)
is used; its reach, 2 m, covers ``p_desired`` (1.916 m from the base).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import casadi as ca
import numpy as np

from .._validation import check_choice, positive_scalar
from ..analysis.robust import Choice
from ..control import NMPCSettings, NonlinearMPC, Plan
from ..control.gradient import GradientMPC
from ..models import ManipulatorParams, manipulator_dynamics, rk4
from ..models.compliant import (CompliantWall, arm_jacobian, check_reachable, contact_dynamics, end_effector,
                                inverse_kinematics, static_torque, workspace_radii)
from ..simulate import ClosedLoopResult, simulate
from ..triggering import PeriodicTrigger
from ._params import ANY_SEED, assembles, normalise, parameter, parameters

__all__ = ["IMPACT_CHOICES", "CompliantExample", "CompliantParameters", "ForceRun", "ParallelLoop", "PDGravity",
           "contact_requirement", "impact_within", "make_compliant"]

SCHEMES = ("gradient", "pd", "nmpc")
INTEGRATORS = ("always", "contact")
"""When the force integral of (9.3) accumulates (:attr:`CompliantParameters.integrator`)."""


@parameters
class CompliantParameters:
    """The parameters of the example of Section 9.4; each with its value and its source."""

    robot: ManipulatorParams = parameter(
        ManipulatorParams(), "Masses, link lengths, gravity; tau_max is not used here (see tau_max below).",
        "chosen here: Section 9.4.1 takes them 'as in [LK97]' without printing them; the arm of Chapter 3 "
        "(reach 2 m > |p_desired| = 1.916 m)")
    p_e: float = parameter(1.8, "Undeformed wall position along x_0 [m].", "printed, Section 9.4.1")
    k_f: float = parameter(1000.0, "Modelled wall stiffness k_f [N/m] (the NMPC's model).",
                           "printed, (9.16) and Section 9.4.2")
    p_init: tuple = parameter((1.75, 0.7), "Initial end-effector position [m] (at rest).",
                              "printed, Section 9.4.1 (at rest: chosen here, not printed)")
    p_desired: tuple = parameter((1.85, 0.5), "Desired position p_d [m].", "printed, Section 9.4.1")
    f_desired: tuple = parameter((60.0, 0.0), "Desired force f_d [N].", "printed, Section 9.4.1")
    M: int = parameter(5, "Prediction horizon.", "printed, Section 9.4.2")
    dt: float = parameter(5e-3, "Step size [s].", "printed, Section 9.4.2")
    beta0: float = parameter(0.1, "Initial Armijo step beta_0.", "printed, Section 9.4.2")
    beta_min: float = parameter(1e-4, "Smallest beta before the variation is recomputed.",
                                "chosen here (not printed): ten halvings of beta_0 reach it")
    direction: str = parameter(
        "newton", "Step direction of (9.11): 'newton' (pseudo-inverse) or 'transpose' (as printed).",
        "chosen here: (9.11) prints the transpose, the text calls it a Newton step and assumes "
        "(nabla phi)^dagger of full rank; both are run on the page")
    seed: int = parameter(0, "Seed of the random initial guess u_(0,M).", ANY_SEED)
    guess_scale: float = parameter(
        1.0, "The random initial guess is uniform in [-guess_scale, guess_scale] N m.",
        "chosen here (the thesis says 'randomly'): small against the gravity torques")
    K_F: float = parameter(
        2e-4, "Proportional force gain K_F = K_F I [m/N] of (9.3).",
        "chosen here (not printed): 60 N of force error moves the reference by 12 mm")
    T_force: float = parameter(
        0.2, "Time constant [s] of the force loop if the position loop were perfect; K_I follows.",
        "chosen here (not printed): K_I = (1 + k_f K_F) / (k_f T_force), from f = k_f (p_r - p_e) "
        "with p_r of (9.3)-(9.4)")
    integrator: str = parameter(
        "always", "When the force integral xi of (9.3) accumulates: 'always' (from k = 0, during free motion "
        "too) or 'contact' (held at 0 until the sensor measures a contact force).",
        "reading: (9.3) integrates Delta f = f_d - f from the start, so during free motion it winds up on "
        "Delta f = f_d; 'contact' is a practitioner's anti-windup (integrate only in contact), not in the "
        "thesis; both are run on the page")
    steps: int = parameter(240, "Simulated steps (1.2 s).", "chosen here: 6 force time constants")
    elbow: str = parameter("positive", "Elbow branch of the inverse kinematics (q2 > 0 or < 0).",
                           "chosen here: the branch with link 1 near the horizontal at p_init")
    substeps: int = parameter(10, "RK4 substeps per dt in the plant (the model uses one).",
                              "chosen here: resolves the contact switch within a step")
    tau_max: float = parameter(
        40.0, "Torque limit |tau_i| <= tau_max [N m] of the comparison (Section 9.4.3).",
        "chosen here (not printed): the limit of the Chapter 3 arm")
    pd_kp: float = parameter(2500.0, "PD stiffness K_P [N/m] (Cartesian).",
                             "chosen here: omega_n = 50 rad/s for a 1 kg effective mass")
    pd_kd: float = parameter(100.0, "PD damping K_D [N s/m].", "chosen here: critical for 1 kg")
    nmpc_q: tuple = parameter((1.0, 1.0, 1e-2, 1e-2), "Diagonal of Q on x - x* (standard NMPC).",
                              "chosen here: like the gradient scheme's ||e||, velocities less")
    nmpc_r: float = parameter(1e-6, "R = nmpc_r I on u - u* (standard NMPC).",
                              "chosen here: torque cheap (1 N m ~ 1e-3 rad)")
    nmpc_terminal: float = parameter(100.0, "Terminal weight P = nmpc_terminal Q.",
                                     "chosen here: the end point dominates, as in (9.10)")

    def __post_init__(self) -> None:
        if not isinstance(self.robot, ManipulatorParams):
            raise TypeError(f"robot must be a ManipulatorParams, got {type(self.robot).__name__}")
        normalise(self, positive=("k_f", "dt", "beta0", "beta_min", "guess_scale", "K_F", "T_force", "pd_kp",
                                  "pd_kd", "nmpc_r", "nmpc_terminal"),
                  integers=("M", "steps", "substeps"), seeds=("seed",), reals=("p_e",),
                  vectors={"p_init": 2, "p_desired": 2, "f_desired": 2, "nmpc_q": 4}, sigma=False)
        if not (isinstance(self.tau_max, (int, float)) and np.isfinite(self.tau_max) and self.tau_max > 0):
            raise ValueError(f"tau_max must be a finite torque limit > 0 N m, got {self.tau_max!r}")
        object.__setattr__(self, "tau_max", float(self.tau_max))
        check_choice("direction", self.direction, ("newton", "transpose"))
        check_choice("integrator", self.integrator, INTEGRATORS)
        check_choice("elbow", self.elbow, ("positive", "negative"))
        if self.p_e <= 0:
            raise ValueError(f"p_e = {self.p_e} m puts the wall behind the arm's base (x_0 <= 0); the wall "
                             "must be in front of it, 0 < p_e < l1 + l2")
        r_out = workspace_radii(self.robot)[1]
        if self.p_e >= r_out:
            raise ValueError(f"p_e = {self.p_e} m is beyond the arm's reach {r_out} m: the wall cannot be touched")
        check_reachable("p_desired", self.p_desired, self.robot)
        check_reachable("p_init", self.p_init, self.robot)
        if self.p_init[0] >= self.p_e:
            raise ValueError(f"p_init = {list(self.p_init)} is already inside the wall (x >= p_e = {self.p_e})")

    @property
    def K_I(self) -> float:
        """``K_I = (1 + k_f K_F) / (k_f T_force)`` [m/(N s)]."""
        return (1 + self.k_f * self.K_F) / (self.k_f * self.T_force)


class PDGravity:
    """PD with gravity compensation in Cartesian space (Section 9.4.3), saturated at ``tau_max``.

    ``tau = sat(J(q)^T (K_P (p_r - p) - K_D J(q) q') + g(q))``, ``g`` from
    :func:`~etmpc.models.static_torque` of the free arm.
    """

    def __init__(self, robot: ManipulatorParams, kp: float, kd: float, tau_max: float | None):
        self.robot, self.kp, self.kd = robot, positive_scalar("kp", kp), positive_scalar("kd", kd)
        self.tau_max = None if tau_max is None else positive_scalar("tau_max", tau_max)
        self._free = manipulator_dynamics(robot)

    def __call__(self, x, x_star, u_star, p_r, k) -> Plan:
        q, dq = x[:2], x[2:]
        J = arm_jacobian(q, self.robot)
        p = end_effector(q, self.robot)
        tau = J.T @ (self.kp * (p_r - p) - self.kd * (J @ dq)) + static_torque(self._free, q)
        if self.tau_max is not None:
            tau = np.clip(tau, -self.tau_max, self.tau_max)
        return Plan(inputs=tau[None, :], reference=x_star[None, :], status="pd")


class ParallelLoop:
    """The parallel force/position scheme of Fig. 9-1 as a loop controller ``(x, k) -> Plan``.

    At step ``k``: the force ``f(k)`` is measured (``sensor``), ``Delta f = f_d - f``
    (9.2), ``p_c = K_F Delta f + K_I xi`` with ``xi = sum dt Delta f`` before ``k``
    (9.3), ``p_r = p_c + p_d`` (9.4), ``x^* = [q_r, 0]``; the position law returns
    the plan. With ``integrator="contact"`` the sum only runs over the steps whose
    measured force is nonzero (anti-windup; ``"always"``: every step, as printed).
    A ``p_r`` outside the workspace raises ``ValueError`` (no clipping).
    ``log`` keeps ``(f, p_r, K_I xi, x^*, u^*, e_M)`` per step.
    """

    def __init__(self, position: Callable, p: CompliantParameters, model_fc: Callable, sensor: Callable):
        self.position, self.p, self.model_fc, self.sensor = position, p, model_fc, sensor
        self.reset()

    def reset(self) -> None:
        self.xi = np.zeros(2)
        self.log: list[dict] = []
        if hasattr(self.position, "reset"):
            self.position.reset()

    def __call__(self, x: np.ndarray, k: int) -> Plan:
        p = self.p
        f = np.asarray(self.sensor(x), dtype=float)
        df = np.asarray(p.f_desired) - f
        p_i = p.K_I * self.xi
        p_c = p.K_F * df + p_i
        if p.integrator == "always" or np.any(f != 0.0):
            self.xi = self.xi + p.dt * df
        p_r = np.asarray(p.p_desired) + p_c
        try:
            check_reachable("p_r", p_r, p.robot)
        except ValueError as exc:
            raise ValueError(f"at step {k} the force loop's reference left the workspace: {exc}") from None
        q_r = inverse_kinematics(p_r, p.robot, p.elbow)
        x_star = np.r_[q_r, 0.0, 0.0]
        u_star = static_torque(self.model_fc, q_r)
        plan = self.position(x, x_star, u_star, p_r, k)
        e_pred = np.asarray(plan.reference[-1]) - x_star
        self.log.append(dict(f=f, p_r=p_r, p_i=p_i, x_star=x_star, u_star=u_star, e_pred=e_pred))
        return plan


@dataclass(frozen=True)
class ForceRun:
    """One run of the scheme.

    Attributes
    ----------
    scheme : str
        ``"gradient"``, ``"pd"`` or ``"nmpc"``.
    k_f : float
        The plant's wall stiffness [N/m].
    tau_max : float or None
        The torque limit of the run (``None``: unconstrained).
    result : ClosedLoopResult
    p : (T+1, 2) ndarray
        End-effector position.
    force : (T+1, 2) ndarray
        The contact force (9.1) on the plant.
    p_r, x_star : (T, 2), (T, 4) ndarray
        Reference position (9.4) and desired state per step.
    integral_term : (T, 2) ndarray
        The integral part ``K_I xi(k)`` [m] of ``p_c`` (9.3) per step (its value at
        the contact step is how far the integrator wound up in free motion).
    predicted_error, actual_error : (T,) ndarray
        ``||e_M(k)||`` (9.10) after the update (the plan's end point against
        ``x^*(k)``) and ``||x(k) - x^*(k)||``.
    contact_step : int or None
        First ``k`` with ``p_x(k) > p_e`` (``x(0)`` is step 0).
    events : tuple
        Singular-control / no-decrease events of the gradient scheme.
    sigma_ratio : float
        Gradient scheme: the smallest ``sigma_min / sigma_max`` of ``nabla_u phi_M``
        along the run (how far from singular control it stayed); NaN otherwise.
    error_decrease : (T,) ndarray or None
        Gradient scheme: ``||e_M||`` before minus after each update (9.11), i.e. what
        the step itself removed; ``None`` otherwise.
    """

    scheme: str
    k_f: float
    tau_max: float | None
    result: ClosedLoopResult
    p: np.ndarray
    force: np.ndarray
    p_r: np.ndarray
    x_star: np.ndarray
    predicted_error: np.ndarray
    actual_error: np.ndarray
    contact_step: int | None
    integral_term: np.ndarray | None = None
    events: tuple = ()
    sigma_ratio: float = float("nan")
    error_decrease: np.ndarray | None = None

    @property
    def t(self) -> np.ndarray:
        return self.result.t

    @property
    def peak_force(self) -> float:
        return float(np.max(self.force[:, 0]))

    @property
    def tau_peak(self) -> float:
        return float(np.max(np.abs(self.result.u)))

    def overshoot(self, f_d: float) -> float:
        """``max f_x - f_d`` [N] (0 if the force never exceeds ``f_d``)."""
        return max(0.0, self.peak_force - float(f_d))

    def contact_speed(self) -> float:
        """``|p'|`` [m/s] at the contact step (from ``J q'``), NaN without contact."""
        if self.contact_step is None:
            return float("nan")
        x = self.result.x[self.contact_step]
        return float(np.linalg.norm(arm_jacobian(x[:2]) @ x[2:]))

    def force_peaks(self, tol: float = 1e-6) -> int:
        """Strict local maxima of ``f_x`` after contact (1: a single impact peak, no oscillation)."""
        if self.contact_step is None:
            return 0
        f = self.force[self.contact_step:, 0]
        d = np.diff(f)
        return int(np.sum((d[:-1] > tol) & (d[1:] < -tol)))

    def windup(self) -> float:
        """``K_I xi_x`` [m] at the contact step: the integral part of the reference shift that free motion
        accumulated (0 with ``integrator="contact"``); NaN without contact."""
        if self.contact_step is None or self.integral_term is None:
            return float("nan")
        return float(self.integral_term[min(self.contact_step, len(self.integral_term) - 1), 0])

    def tracking_error(self, p_desired) -> float:
        """RMS of ``p_y - p_d,y`` [m] over the run (the unconstrained direction)."""
        return float(np.sqrt(np.mean((self.p[:, 1] - float(p_desired[1])) ** 2)))


@dataclass(frozen=True)
class CompliantExample:
    """The example of Section 9.4, assembled by :func:`make_compliant`.

    Attributes
    ----------
    params : CompliantParameters
    robot : ManipulatorParams
    wall : CompliantWall
        The modelled wall (``k_f`` of the parameters).
    model_fc : callable
        The prediction model's continuous dynamics (9.6) with the modelled wall.
    f_model : callable
        Its RK4 step of ``dt`` (NumPy and CasADi).
    q_init, q_desired : (2,) ndarray
        Inverse kinematics of ``p_init`` and ``p_desired``.
    x0 : (4,) ndarray
        ``[q_init, 0, 0]``.
    f_cor : (2,) ndarray
        ``K_f (p_desired - p_e)`` (9.1): the force the desired position corresponds to.
    """

    params: CompliantParameters
    robot: ManipulatorParams
    wall: CompliantWall
    model_fc: Any
    f_model: Any
    q_init: np.ndarray
    q_desired: np.ndarray
    x0: np.ndarray
    f_cor: np.ndarray

    def plant(self, k_f: float | None = None):
        """The plant ``x+ = plant(x, tau)``: ``substeps`` RK4 steps of (9.6) with a wall of stiffness ``k_f``."""
        p = self.params
        wall = CompliantWall(p.p_e, p.k_f if k_f is None else k_f)
        sub = rk4(contact_dynamics(self.robot, wall), p.dt / p.substeps)

        def plant(x, u):
            for _ in range(p.substeps):
                x = sub(x, u)
            return x

        return plant, wall

    def gradient_mpc(self, tau_max: float | None = None, **options: Any) -> GradientMPC:
        """The position NMPC (9.9)-(9.13) on the modelled plant; ``options`` override the parameters'."""
        p = self.params
        kw = dict(beta0=p.beta0, beta_min=p.beta_min, direction=p.direction, initial_guess="random", seed=p.seed,
                  guess_scale=p.guess_scale)
        kw.update(options)
        bounds = None if tau_max is None else (-tau_max, tau_max)
        return GradientMPC(self.f_model, 4, 2, p.M, u_bounds=bounds, **kw)

    def standard_nmpc(self, tau_max: float | None = None) -> NonlinearMPC:
        """:class:`~etmpc.control.NonlinearMPC` (IPOPT) on the same model and horizon, tracking ``x^*`` with ``u^*``.

        The state is ``z = [x, x^*, u^*]`` (the reference held constant over the
        horizon): ``L = (x - x^*)'Q(x - x^*) + (u - u^*)'R(u - u^*)``,
        ``V = (x - x^*)' P (x - x^*)``.
        """
        p = self.params
        f = self.f_model
        Q = np.diag(p.nmpc_q)
        R = p.nmpc_r * np.eye(2)
        P = p.nmpc_terminal * Q

        def fa(z, u):
            return ca.vertcat(f(z[:4], u), z[4:])

        def stage(z, u):
            d, du = z[:4] - z[4:8], u - z[8:10]
            return ca.bilin(Q, d, d) + ca.bilin(R, du, du)

        def term(z):
            d = z[:4] - z[4:8]
            return ca.bilin(P, d, d)

        bounds = None if tau_max is None else (-tau_max, tau_max)
        return NonlinearMPC(fa, 10, 2, p.M, stage, term, u_bounds=bounds, settings=NMPCSettings(solver="ipopt"))

    def position_law(self, scheme: str, tau_max: float | None = None, **options: Any) -> Callable:
        """The position law of ``scheme`` as ``law(x, x*, u*, p_r, k) -> Plan`` (with ``reset``)."""
        check_choice("scheme", scheme, SCHEMES)
        if tau_max is not None:
            tau_max = positive_scalar("tau_max", tau_max)
        p = self.params
        if scheme == "pd":
            return PDGravity(self.robot, p.pd_kp, p.pd_kd, tau_max)
        if scheme == "gradient":
            mpc = self.gradient_mpc(tau_max, **options)

            def law(x, x_star, u_star, p_r, k):
                return mpc.plan(x, x_star, u_star=u_star, k=k)

            law.reset, law.mpc = mpc.reset, mpc
            return law
        nm = self.standard_nmpc(tau_max)

        def law(x, x_star, u_star, p_r, k):
            sol = nm.solve(np.r_[x, x_star, u_star], k=k)
            return Plan(inputs=sol.inputs, reference=sol.states[:, :4], cost=sol.cost, status=sol.status)

        law.reset, law.mpc = nm.reset, nm
        return law

    def run(self, scheme: str = "gradient", k_f: float | None = None, tau_max: float | None = None, *,
            steps: int | None = None, **options: Any) -> ForceRun:
        """One closed loop from ``x0`` (at rest at ``p_init``) under the parallel scheme."""
        p = self.params
        plant, wall = self.plant(k_f)
        law = self.position_law(scheme, tau_max, **options)
        sensor = lambda x: wall.force(end_effector(x[:2], self.robot))  # noqa: E731 - the measured force
        loop = ParallelLoop(law, p, self.model_fc, sensor)
        res = simulate(plant, loop, PeriodicTrigger(1), self.x0, p.steps if steps is None else steps, dt=p.dt)
        P = np.array([end_effector(x[:2], self.robot) for x in res.x])
        F = np.array([wall.force(q) for q in P])
        xs = np.array([r["x_star"] for r in loop.log])
        inside = np.nonzero(P[:, 0] > p.p_e)[0]
        mpc = getattr(law, "mpc", None)
        events = tuple(getattr(mpc, "events", ()))
        hist = getattr(mpc, "history", None)
        ratio = min(h.sigma_min / h.sigma_max for h in hist) if hist else float("nan")
        dec = (np.array([np.linalg.norm(h.error_before) - np.linalg.norm(h.error_after) for h in hist])
               if hist else None)
        return ForceRun(
            scheme=scheme, k_f=wall.k_f, tau_max=tau_max, result=res, p=P, force=F,
            p_r=np.array([r["p_r"] for r in loop.log]), x_star=xs,
            predicted_error=np.array([np.linalg.norm(r["e_pred"]) for r in loop.log]),
            actual_error=np.linalg.norm(res.x[:-1] - xs, axis=1),
            contact_step=int(inside[0]) if inside.size else None,
            integral_term=np.array([r["p_i"] for r in loop.log]), events=events,
            sigma_ratio=float(ratio), error_decrease=dec)


@assembles(CompliantParameters)
def make_compliant(p: CompliantParameters) -> CompliantExample:
    """Assemble the example of Section 9.4 from :class:`CompliantParameters` (defaults) with ``overrides``."""
    robot = p.robot
    wall = CompliantWall(p.p_e, p.k_f)
    fc = contact_dynamics(robot, wall)
    q_init = inverse_kinematics(p.p_init, robot, p.elbow)
    q_d = inverse_kinematics(p.p_desired, robot, p.elbow)
    f_cor = wall.K_f @ (np.asarray(p.p_desired) - np.array([p.p_e, 0.0]))
    return CompliantExample(params=p, robot=robot, wall=wall, model_fc=fc, f_model=rk4(fc, p.dt), q_init=q_init,
                            q_desired=q_d, x0=np.r_[q_init, 0.0, 0.0], f_cor=f_cor)


def contact_requirement(ex: CompliantExample, K: int, *, tau_max: float | None = None) -> dict:
    """What touching the wall at step ``K`` requires, from rest at ``p_init`` (free-motion model, RK4 of ``dt``).

    Solves ``min t`` s.t. ``|tau_i(j)| <= t``, ``p_x(K) >= p_e`` (IPOPT): the smallest
    peak torque that reaches the wall within ``K`` steps; and, if ``tau_max`` is
    given, whether that is within the limit. Returns the peak torque [N m], the
    end-effector speed at step ``K`` [m/s] and the mean acceleration
    ``2 d / (K dt)^2`` [m/s^2] over the distance ``d = p_e - p_x(0)`` along ``x_0``.
    """
    p = ex.params
    f = rk4(manipulator_dynamics(ex.robot), p.dt)
    opti = ca.Opti()
    U = opti.variable(2, K)
    t = opti.variable()
    x = ca.DM(ex.x0)
    for j in range(K):
        x = f(x, U[:, j])
        opti.subject_to(opti.bounded(-t, U[:, j], t))
    pK = end_effector(x[:2], ex.robot)
    opti.subject_to(pK[0] >= p.p_e)
    opti.minimize(t)
    opti.set_initial(t, 100.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    t0 = time.perf_counter()
    sol = opti.solve()
    Uv = np.atleast_2d(sol.value(U)).reshape(2, K)
    xs = [ex.x0]
    for j in range(K):
        xs.append(np.asarray(f(xs[-1], Uv[:, j]), dtype=float).reshape(-1))
    xK = xs[-1]
    d = p.p_e - p.p_init[0]
    out = dict(K=K, peak_torque=float(sol.value(t)),
               speed=float(np.linalg.norm(arm_jacobian(xK[:2], ex.robot) @ xK[2:])),
               mean_acceleration=2 * d / (K * p.dt) ** 2, seconds=time.perf_counter() - t0)
    if tau_max is not None:
        out["within_limit"] = bool(out["peak_torque"] <= tau_max)
    return out


IMPACT_CHOICES = (
    Choice("K_F", 2e-4, "chosen", (1e-4, 4e-4),
           "not printed ((9.3) gives no value): half and double the page's 12 mm per 60 N"),
    Choice("T_force", 0.2, "chosen", (0.1, 0.4),
           "not printed (K_I of (9.3) is not given): half and double the force loop's time constant"),
    Choice("threshold", 0.05, "chosen", (0.02, 0.10),
           "'no impact effects' (Section 9.4.2) gives no tolerance: an overshoot of f_d below 2, 5 or 10 %"),
)
"""What the verdict on "no impact effects" (Section 9.4.2) depends on and the thesis leaves open."""


def impact_within(seed: int, *, K_F: float, T_force: float, threshold: float, integrator: str = "always",
                  steps: int = 120, **overrides: Any) -> bool:
    """Whether the gradient scheme's force overshoot at the impact is below ``threshold f_d`` (nominal wall).

    The verdict function of "no impact effects" over :data:`IMPACT_CHOICES`
    (for :func:`etmpc.analysis.robust_verdict`): one run of
    ``make_compliant(K_F=..., T_force=..., integrator=..., seed=seed, **overrides)``
    under the gradient scheme (9.9)-(9.13), ``steps`` steps (the impact peak comes
    before step 60 for these gains), without a torque limit, as in Section 9.4.2.
    """
    ex = make_compliant(**{**overrides, "K_F": K_F, "T_force": T_force, "integrator": integrator, "seed": seed})
    f_d = float(ex.params.f_desired[0])
    return bool(ex.run("gradient", steps=steps).overshoot(f_d) < float(threshold) * f_d)

