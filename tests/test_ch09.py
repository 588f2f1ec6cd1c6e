"""Chapter 9: the gradient-based NMPC (9.9)-(9.13), the compliant wall (9.1), kinematics (9.14)-(9.15),
the parallel scheme's example and its bad inputs."""

import casadi as ca
import numpy as np
import pytest

from etmpc.control.gradient import GradientMPC, equilibrium_control, shift_matrices
from etmpc.errors import SolveError
from etmpc.examples.compliant import make_compliant
from etmpc.models import ManipulatorParams, rk4
from etmpc.models.compliant import (CompliantWall, arm_jacobian, contact_dynamics, end_effector,
                                    inverse_kinematics, static_torque)
from etmpc.simulate import simulate
from etmpc.triggering import PeriodicTrigger


def test_wall_force_switches():
    w = CompliantWall(1.8, 1000.0)
    assert np.allclose(w.force([1.85, 0.3]), [50.0, 0.0])      # (9.1) in contact: f_cor
    assert np.allclose(w.force([1.79, 0.3]), 0.0)              # free motion
    assert np.allclose(w.K_f, [[1000.0, 0.0], [0.0, 0.0]])     # (9.16)


def test_kinematics_match_thesis_convention():
    robot = ManipulatorParams()
    q = np.array([1.3, 0.7])
    th = np.array([q[0] - np.pi / 2, q[1]])                    # thesis angles from x_0
    k = [np.cos(th[0]) + np.cos(th.sum()), np.sin(th[0]) + np.sin(th.sum())]   # (9.15)
    assert np.allclose(end_effector(q, robot), k)
    s1, s12, c1, c12 = np.sin(th[0]), np.sin(th.sum()), np.cos(th[0]), np.cos(th.sum())
    J914 = np.array([[-s1 - s12, -s12], [c1 + c12, c12]])      # (9.14)
    assert np.allclose(arm_jacobian(q, robot), J914)
    qs = ca.SX.sym("q", 2)
    Jad = ca.Function("J", [qs], [ca.jacobian(end_effector(qs, robot), qs)])(q)
    assert np.allclose(np.array(Jad), J914)
    for elbow in ("positive", "negative"):
        assert np.allclose(end_effector(inverse_kinematics([1.85, 0.5], robot, elbow), robot), [1.85, 0.5])


def test_static_torque_is_equilibrium():
    robot, wall = ManipulatorParams(), CompliantWall()
    fc = contact_dynamics(robot, wall)
    q = inverse_kinematics([1.86, 0.5], robot)
    tau = static_torque(fc, q)
    assert np.allclose(fc(np.r_[q, 0, 0], tau), 0.0, atol=1e-10)
    f = rk4(fc, 5e-3)
    assert np.allclose(f(np.r_[q, 0, 0], tau), np.r_[q, 0, 0], atol=1e-12)
    assert np.allclose(equilibrium_control(f, np.r_[q, 0, 0], 2, u0=tau + 1.0), tau, atol=1e-7)


def test_shift_matrices_913():
    G, F = shift_matrices(2, 3)
    v = np.arange(6.0)
    assert np.allclose(G @ v + F @ [9.0, 8.0], [2, 3, 4, 5, 9, 8])


def test_gradient_end_point_jacobian_against_finite_differences():
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * ca.sin(x[0]) + 0.1 * u[0])  # noqa: E731
    mpc = GradientMPC(f, 2, 1, 3)
    x, U = np.array([0.3, -0.2]), np.array([[0.1], [0.4], [-0.3]])
    phi, J = mpc.end_point(x, U)
    eps = 1e-6
    fd = np.column_stack([(mpc.end_point(x, U + eps * e.reshape(3, 1))[0]
                           - mpc.end_point(x, U - eps * e.reshape(3, 1))[0]) / (2 * eps) for e in np.eye(3)])
    assert np.allclose(J, fd, atol=1e-7)
    assert np.allclose(phi, mpc.predict(x, U)[-1])


@pytest.mark.parametrize("direction", ["newton", "transpose"])
def test_gradient_step_decreases_error_and_drives_to_target(direction):
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0])  # noqa: E731
    mpc = GradientMPC(f, 2, 1, 4, beta0=0.5 if direction == "newton" else 5.0, direction=direction)
    x_star = np.array([1.0, 0.0])
    rec = mpc.solve([0.0, 0.0], x_star, k=0)
    assert np.linalg.norm(rec.error_after) < np.linalg.norm(rec.error_before)
    res = simulate(lambda x, u: np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]]),
                   mpc.controller(lambda x, k: x_star), PeriodicTrigger(1), [0.0, 0.0], 200)
    # the Newton step converges fast; steepest descent slowly (the error still shrinks)
    assert np.linalg.norm(res.x[-1] - x_star) < (1e-3 if direction == "newton" else 0.05)


def test_newton_step_linear_model_contracts_by_one_minus_beta():
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0])  # noqa: E731
    mpc = GradientMPC(f, 2, 1, 3, beta0=0.25, direction="newton")
    rec = mpc.solve([0.2, 0.1], [1.0, 0.0], u_star=[0.0])
    assert np.allclose(rec.error_after, 0.75 * rec.error_before)
    assert rec.beta == 0.25 and rec.halvings == 0


def test_shift_uses_equilibrium_control():
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * (u[0] - 1.0))  # noqa: E731 - u* = 1
    mpc = GradientMPC(f, 2, 1, 3, direction="newton")
    rec = mpc.solve([0.0, 0.0], [1.0, 0.0], k=0)
    assert np.allclose(rec.u_star, [1.0])
    v = mpc.control_vector
    mpc.solve([0.0, 0.0], [1.0, 0.0], k=1)
    assert np.allclose(mpc.history[-1].solution.inputs.shape, (3, 1))
    # before the second update the vector was [v2, v3, u*]
    phi0 = mpc.predict([0.0, 0.0], np.vstack([v[1:], [[1.0]]]))[-1] - [1.0, 0.0]
    assert np.allclose(mpc.history[-1].error_before, phi0)


def test_singular_control_raises_or_is_recorded():
    f = lambda x, u: ca.vertcat(x[0] + u[0], x[1])  # noqa: E731 - x[1] unreachable: rank 1 < n = 2
    with pytest.raises(SolveError, match="singular control"):
        GradientMPC(f, 2, 1, 3).solve([0.0, 0.0], [1.0, 1.0], u_star=[0.0])
    mpc = GradientMPC(f, 2, 1, 3, on_singular="record")
    rec = mpc.solve([0.0, 0.0], [1.0, 1.0], u_star=[0.0])
    assert rec.solution.status == "singular_control" and mpc.events[0].kind == "singular_control"
    assert rec.beta == 0.0


def test_saturation_projects_every_input():
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * u[0])  # noqa: E731
    mpc = GradientMPC(f, 2, 1, 3, direction="newton", beta0=1.0, u_bounds=(-0.5, 0.5))
    rec = mpc.solve([0.0, 0.0], [10.0, 0.0], u_star=[0.0])
    assert np.all(np.abs(rec.solution.inputs) <= 0.5 + 1e-12)


def test_example_f_cor_and_contact_runs():
    ex = make_compliant(steps=40)
    assert np.allclose(ex.f_cor, [50.0, 0.0])
    run = ex.run("gradient")
    assert run.contact_step is not None and run.force[run.contact_step - 1, 0] == 0.0
    assert run.force[-1, 0] > 0


# ------------------------------------------------------------------ bad input

def test_bad_desired_position_outside_workspace():
    with pytest.raises(ValueError, match="p_desired .*outside the arm's workspace"):
        make_compliant(p_desired=(2.5, 0.5))


def test_bad_wall_behind_base():
    with pytest.raises(ValueError, match="behind the arm's base"):
        make_compliant(p_e=-0.5)


@pytest.mark.parametrize("M", [0, -3])
def test_bad_horizon(M):
    f = lambda x, u: x + u  # noqa: E731
    with pytest.raises(ValueError, match="M"):
        GradientMPC(f, 1, 1, M)
    with pytest.raises(ValueError, match="M"):
        make_compliant(M=M)


@pytest.mark.parametrize("tau", [0.0, -40.0])
def test_bad_torque_limit(tau):
    with pytest.raises(ValueError, match="tau_max"):
        make_compliant(tau_max=tau)
    ex = make_compliant(steps=2)
    with pytest.raises(ValueError, match="tau_max"):
        ex.run("pd", tau_max=tau)
    with pytest.raises(ValueError, match="torque limit|u_bounds"):
        GradientMPC(lambda x, u: x + u, 1, 1, 2, u_bounds=(-tau, tau))


def test_bad_other_inputs():
    with pytest.raises(ValueError, match="k_f"):
        CompliantWall(1.8, 0.0)
    with pytest.raises(ValueError, match="direction"):
        GradientMPC(lambda x, u: x + u, 1, 1, 2, direction="gauss")
    with pytest.raises(ValueError, match="scheme"):
        make_compliant(steps=2).run("lqr")
    with pytest.raises(TypeError, match="unknown parameter"):
        make_compliant(horizon=5)


def test_no_decrease_is_recorded_not_stepped_through():
    f = lambda x, u: x + u  # noqa: E731 - every input pushes towards the target
    mpc = GradientMPC(f, 1, 1, 3, direction="newton", u_bounds=(-0.5, 0.5),
                      initial_guess=np.full((3, 1), 0.5), max_recompute=1)
    rec = mpc.solve([0.0], [10.0], u_star=[0.0])   # already saturated towards the target
    assert rec.solution.status == "no_decrease" and mpc.events[-1].kind == "no_decrease"
    assert rec.recomputes == 1 and rec.beta == 0.0
    assert np.allclose(rec.error_after, rec.error_before)


def test_shift_by_elapsed_steps_and_cost_grows_with_horizon():
    f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * (u[0] - 1.0))  # noqa: E731 - u* = 1
    mpc = GradientMPC(f, 2, 1, 3, direction="newton")
    mpc.solve([0.0, 0.0], [1.0, 0.0], k=0)
    rec = mpc.solve([0.2, 0.0], [1.0, 0.0], k=3)        # three steps later: the vector is all u*
    expected = mpc.predict([0.2, 0.0], np.ones((3, 1)))[-1] - [1.0, 0.0]
    assert np.allclose(rec.error_before, expected)
    ops = [GradientMPC(f, 2, 1, M).instructions for M in (2, 4, 8)]
    assert ops[0] < ops[1] < ops[2]


def test_force_plots_return_labelled_figures():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from etmpc.plotting.force import (plot_arm_wall, plot_contact_force, plot_force_scheme,
                                      plot_position_contact, plot_prediction_errors)
    ex = make_compliant(steps=12)
    run = ex.run("gradient")
    figs = [plot_position_contact(run, ex.params.p_desired, p_e=ex.params.p_e), plot_prediction_errors(run),
            plot_contact_force([run], ["gradient"], 60.0), plot_force_scheme(),
            plot_arm_wall(ex.robot, ex.q_init, ex.q_desired, 1.8, ex.params.p_init, ex.params.p_desired)]
    for fig in figs[:3]:
        ax = fig.axes[-1]
        assert ax.get_xlabel().startswith("step k") and "[" in ax.get_ylabel()
    with pytest.raises(ValueError, match="one label per run"):
        plot_contact_force([run], [], 60.0)
    for fig in figs:
        plt.close(fig)


# ------------------------------------------------------------------ the page's headline verdicts (issue 24)

def test_headline_contact_step_and_force_peaks():
    """The contact step (7 with the Newton step, the same for the three walls: the thesis prints 9) and the
    impact peaks, growing with stiffness, above f_d (the 'no impact effects' verdict: an overshoot)."""
    ex = make_compliant()
    runs = {kf: ex.run("gradient", k_f=kf) for kf in (900.0, 1000.0, 1100.0)}
    assert {r.contact_step for r in runs.values()} == {7}
    peaks = [runs[kf].peak_force for kf in (900.0, 1000.0, 1100.0)]
    assert peaks == pytest.approx([70.5, 73.0, 75.4], abs=0.1)
    assert runs[1000.0].overshoot(60.0) > 0.05 * 60.0
    for r in runs.values():
        assert abs(r.force[-1, 0] - 60.0) < 0.01 * 60.0


def test_headline_transpose_step_fails():
    """(9.11) as printed (the transpose of the end-point Jacobian) does not control the arm: the force loop's
    reference leaves the workspace at step 97; the Newton step the text names does not fail."""
    ex = make_compliant()
    with pytest.raises(ValueError, match="at step 97 the force loop's reference left the workspace"):
        ex.run("gradient", direction="transpose")
    tr = ex.run("gradient", direction="transpose", steps=97)
    rel = tr.error_decrease / (tr.predicted_error + tr.error_decrease)
    assert float(np.max(rel)) < 1e-3     # an update removes under 0.1 % of ||e_M||
    assert ex.run("gradient", steps=97).contact_step == 7


def test_integrator_held_until_contact_removes_the_free_motion_windup():
    """Issue 24, Chapter 9 item 1: the overshoot at the impact is mostly the force integrator winding up
    during free motion. Held until contact, the integral part of the reference is 0 at contact and the
    overshoot falls from about 13 N to about 3 N; as printed it has wound up about 13 mm."""
    printed = make_compliant().run("gradient", steps=120)
    held = make_compliant(integrator="contact").run("gradient", steps=120)
    assert printed.windup() == pytest.approx(0.0126, abs=1e-4)
    assert held.windup() == 0.0
    assert printed.overshoot(60.0) == pytest.approx(13.0, abs=0.1)
    assert held.overshoot(60.0) == pytest.approx(3.0, abs=0.1)
    assert np.all(held.integral_term[:held.contact_step] == 0.0)


def test_impact_verdict_function_and_bad_integrator():
    from etmpc.examples.compliant import IMPACT_CHOICES, impact_within

    assert [c.name for c in IMPACT_CHOICES] == ["K_F", "T_force", "threshold"]
    kw = dict(K_F=2e-4, T_force=0.2)
    assert impact_within(0, threshold=0.05, **kw) is False          # 13 N > 3 N
    assert impact_within(0, threshold=0.25, **kw) is True           # 13 N < 15 N
    with pytest.raises(ValueError, match="integrator"):
        make_compliant(integrator="sometimes")
