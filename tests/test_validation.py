"""Tests of etmpc._validation and of the argument checks that go through it.

The rule: a wrong *kind* raises ``TypeError``, a wrong *value* ``ValueError``,
and the message names the argument.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from etmpc import _validation as v
from etmpc import analysis, models, theory
from etmpc.models import CoupledPendulums, LTIExample, ManipulatorParams, PWASystem

# ------------------------------------------------------------------ the helpers


@pytest.mark.parametrize("helper", [v.as_matrix, v.as_vector, v.as_array, v.square_matrix])
def test_array_helpers_refuse_complex_empty_and_strings(helper):
    good = [[1.0, 2.0], [3.0, 4.0]]
    assert helper("M", good).dtype == float
    with pytest.raises(ValueError, match="^M must be real, got a complex array"):
        helper("M", np.array(good) + 1j)
    with pytest.raises(ValueError, match="^M must be real"):
        helper("M", np.array(good) + 0j)  # complex dtype with zero imaginary part: still refused
    with pytest.raises(ValueError, match="^M must not be empty"):
        helper("M", np.zeros((0, 0)))
    with pytest.raises(TypeError, match="^M must be an array of real numbers"):
        helper("M", [["a", "b"], ["c", "d"]])
    with pytest.raises(TypeError, match="^M must be an array of real numbers"):
        helper("M", [[1.0, None], [1.0, 2.0]])
    with pytest.raises(ValueError, match="^M must be real"):
        helper("M", np.array([[1.0, 1j], [2.0, 3.0]], dtype=object))  # complex inside an object array
    with pytest.raises(ValueError, match="^M"):
        helper("M", [[1.0, np.nan], [3.0, 4.0]])


def test_no_complex_warning_is_emitted(recwarn):
    with pytest.raises(ValueError):
        v.as_vector("x", [1 + 2j])
    assert not [w for w in recwarn if issubclass(w.category, np.exceptions.ComplexWarning)]


def test_as_array_options():
    assert v.as_array("A", np.zeros((2, 1, 1)), 3).shape == (2, 1, 1)
    with pytest.raises(ValueError, match="A must have 3 dimensions"):
        v.as_array("A", np.zeros((2, 2)), 3)
    assert v.as_array("k", [], 1, allow_empty=True).size == 0
    assert np.isnan(v.as_array("y", [np.nan, 1.0], finite=False)[0])


def test_square_matrix_and_lti_matrices():
    with pytest.raises(ValueError, match="P must be square"):
        v.square_matrix("P", np.ones((2, 3)))
    with pytest.raises(ValueError, match=r"P must have shape \(3, 3\)"):
        v.square_matrix("P", np.eye(2), 3)
    A, B, K = v.lti_matrices([[1.0]], [[2.0]], [[-0.5]])
    assert A.shape == B.shape == K.shape == (1, 1)
    with pytest.raises(ValueError, match="K must have shape"):
        v.lti_matrices(np.eye(2), np.ones((2, 1)), np.ones((2, 2)))


@pytest.mark.parametrize("bad,exc", [("3", TypeError), (None, TypeError), (True, ValueError),
                                     (3.0, ValueError), (0, ValueError), (-2, ValueError)])
def test_positive_int(bad, exc):
    assert v.positive_int("N", 3) == 3 and v.positive_int("N", np.int64(3)) == 3
    with pytest.raises(exc, match="N must be a positive integer"):
        v.positive_int("N", bad)


def test_nonnegative_int_and_int_in_range():
    assert v.nonnegative_int("k", 0) == 0
    with pytest.raises(ValueError, match="k must be a non-negative integer"):
        v.nonnegative_int("k", -1)
    assert v.int_in_range("m", np.int32(2), 0, 2) == 2
    with pytest.raises(ValueError, match=r"m must lie in 0\.\.N-1 = 0\.\.2, got 3"):
        v.int_in_range("m", 3, 0, 2, what="0..N-1")
    with pytest.raises(ValueError, match=r"m must lie in 0\.\.2, got -1"):
        v.int_in_range("m", -1, 0, 2)
    with pytest.raises(ValueError, match="m must be an integer"):
        v.int_in_range("m", 1.0, 0, 2)
    with pytest.raises(TypeError, match="m must be an integer"):
        v.int_in_range("m", "1", 0, 2)


@pytest.mark.parametrize("bad,exc", [("0.1", TypeError), (True, TypeError), ([0.1], TypeError),
                                     (0.1 + 0j, TypeError), (np.array(1j), TypeError),
                                     (float("nan"), ValueError), (float("inf"), ValueError)])
def test_real_scalar_kinds_and_values(bad, exc):
    assert v.real_scalar("x", np.float32(0.5)) == 0.5 and v.real_scalar("x", np.array(2.0)) == 2.0
    with pytest.raises(exc, match="^x must"):
        v.real_scalar("x", bad)


def test_positive_scalar_and_scalar_in():
    assert v.positive_scalar("r", 0.0, allow_zero=True) == 0.0
    with pytest.raises(ValueError, match="r must be positive"):
        v.positive_scalar("r", 0.0)
    with pytest.raises(ValueError, match="r must be >= 0"):
        v.positive_scalar("r", -1.0, allow_zero=True)
    assert v.scalar_in("f", 1.0, 0.0, 1.0) == 1.0
    with pytest.raises(ValueError, match=r"f must lie in \[0, 1\], got 1.5"):
        v.scalar_in("f", 1.5, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"f must lie in \(0, 1\) \(why\)"):
        v.scalar_in("f", 0.0, 0.0, 1.0, open_low=True, open_high=True, why=" (why)")
    with pytest.raises(TypeError):
        v.scalar_in("f", "0.5", 0.0, 1.0)


def test_check_sigma_choice_callable_instance():
    assert v.check_sigma(0.5) == 0.5
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(ValueError, match="sigma"):
            v.check_sigma(bad)
    assert v.check_choice("form", "printed", ("printed", "corrected")) == "printed"
    with pytest.raises(ValueError, match=r"form must be one of \('printed', 'corrected'\), got 'x'"):
        v.check_choice("form", "x", ("printed", "corrected"))
    assert v.check_callable("f", None, required=False) is None
    with pytest.raises(TypeError, match="f must be callable, got int"):
        v.check_callable("f", 3)
    with pytest.raises(TypeError, match="p must be a ManipulatorParams, got dict"):
        v.check_instance("p", {}, ManipulatorParams)
    with pytest.raises(TypeError, match="p must be a int or float, got str"):
        v.check_instance("p", "x", (int, float))


def test_check_fields_on_a_frozen_dataclass():
    @dataclass(frozen=True)
    class Arm:
        mass: float = 1.0
        g: float = 9.81

        def __post_init__(self):
            v.check_fields(self, positive=("mass",), nonnegative=("g",))

    arm = Arm(np.float64(2.0), 0)
    assert type(arm.mass) is float and arm.g == 0.0
    with pytest.raises(ValueError, match="Arm.mass must be positive"):
        Arm(0.0)
    with pytest.raises(ValueError, match="Arm.g must be >= 0"):
        Arm(1.0, -1.0)
    with pytest.raises(TypeError, match="Arm.mass must be a real number"):
        Arm("1")


def test_check_box_and_box_bounds():
    lo, hi = v.check_box([0, -1], [1, 1])
    assert lo.tolist() == [0.0, -1.0]
    with pytest.raises(ValueError, match="same shape"):
        v.check_box([0, 0], [1])
    with pytest.raises(ValueError, match="need lo <= hi"):
        v.check_box([2.0], [1.0])
    with pytest.raises(ValueError, match="lo must be finite"):
        v.check_box([-np.inf], [1.0])
    assert v.check_box([-np.inf], [1.0], finite=False)[0][0] == -np.inf
    with pytest.raises(ValueError, match="NaN"):
        v.check_box([np.nan], [1.0], finite=False)
    with pytest.raises(ValueError, match="lo must be real"):
        v.check_box([1j], [1.0])
    assert v.box_bounds("u_bounds", None, 2) is None
    with pytest.raises(ValueError, match="u_bounds: lower bound above upper bound"):
        v.box_bounds("u_bounds", (1.0, -1.0), 2)
    with pytest.raises(ValueError, match="u_bounds must be finite"):
        v.box_bounds("u_bounds", (-np.inf, 1.0), 1, finite=True)


# ------------------------------------------------------------------ the models


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan"), float("inf")])
def test_dt_must_be_finite_and_positive(dt):
    for factory in (lambda d: models.rk4(lambda x, u: -x, d), models.unicycle_step,
                    lambda d: CoupledPendulums(dt=d)):
        with pytest.raises(ValueError, match="dt must be"):
            factory(dt)


def test_dt_of_the_wrong_kind_is_a_type_error():
    with pytest.raises(TypeError, match="dt must be a real number"):
        models.rk4(lambda x, u: -x, "0.1")
    with pytest.raises(TypeError, match="dt must be a real number"):
        models.unicycle_step(None)
    with pytest.raises(TypeError, match="fc must be callable"):
        models.rk4(np.eye(2), 0.1)


@pytest.mark.parametrize("field,bad", [("m1", 0.0), ("m2", -1.0), ("l1", np.inf), ("l2", np.nan),
                                       ("g", -9.81), ("tau_max", 0.0)])
def test_manipulator_params_are_validated(field, bad):
    with pytest.raises(ValueError, match=rf"ManipulatorParams\.{field} must be"):
        ManipulatorParams(**{field: bad})
    assert ManipulatorParams(g=0.0).g == 0.0  # no gravity is allowed
    with pytest.raises(TypeError, match="p must be a ManipulatorParams"):
        models.manipulator_dynamics({"m1": 1.0})


@pytest.mark.parametrize("field,bad", [("length", 0.0), ("u_max", -1.0), ("g", -1.0), ("damping", -0.1),
                                       ("kappa", np.nan)])
def test_coupled_pendulums_are_validated(field, bad):
    with pytest.raises(ValueError, match=rf"CoupledPendulums\.{field} must be"):
        CoupledPendulums(**{field: bad})
    with pytest.raises(ValueError, match=r"x must have shape \(4,\)"):
        CoupledPendulums().plant()(np.zeros(3), np.zeros(2))


@pytest.mark.parametrize("args,exc,match", [
    ((0.0, 10.0, 0.0), ValueError, "angle_of_view must lie in"),
    ((np.pi, 10.0, 0.0), ValueError, "angle_of_view must lie in"),
    ((1.0, 0.0, 0.0), ValueError, "r_max must be positive"),
    ((1.0, np.inf, 0.0), ValueError, "r_max must be finite"),
    ((1.0, 10.0, np.nan), ValueError, "y_T must be finite"),
    ((1.0, 10.0, "0"), TypeError, "y_T must be a real number"),
])
def test_camera_constraints_are_validated(args, exc, match):
    with pytest.raises(exc, match=match):
        models.camera_range_constraints(*args)


def test_linearize_and_state_jacobian_validate():
    f = lambda x, u: x + u  # noqa: E731
    with pytest.raises(ValueError, match=r"x_eq must have shape \(2,\)"):
        models.linearize(f, 2, 2, x_eq=[0.0])
    with pytest.raises(ValueError, match="n must be a positive integer"):
        models.state_jacobian(f, 0, 1)


S = models.bemporad_morari_pwa().system


@pytest.mark.parametrize("kw,exc,match", [
    (dict(A=S.A + 0j), ValueError, "A must be real"),
    (dict(A=np.full((2, 2, 2), np.nan)), ValueError, "A has non-finite"),
    (dict(A=np.zeros((0, 2, 2))), ValueError, "A must not be empty"),
    (dict(B=np.full(S.B.shape, np.inf)), ValueError, "B has non-finite"),
    (dict(c=[[np.nan, 0.0], [0.0, 0.0]]), ValueError, "c has non-finite"),
    (dict(h=[np.zeros(1), [np.inf]]), ValueError, r"h\[1\] must be finite"),
    (dict(H=[S.H[0], [[1j, 0.0]]]), ValueError, r"H\[1\] must be real"),
    (dict(H=[S.H[0], [[0.0, 0.0]]]), ValueError, r"H\[1\] has a zero row"),
    (dict(tol=-1e-9), ValueError, "tol must be >= 0"),
    (dict(tol="1e-9"), TypeError, "tol must be a real number"),
])
def test_pwa_system_is_validated(kw, exc, match):
    args = dict(A=S.A, B=S.B, H=S.H, h=S.h)
    args.update(kw)
    with pytest.raises(exc, match=match):
        PWASystem(**args)


def test_pwa_system_step_refuses_complex_and_non_finite():
    with pytest.raises(ValueError, match="x must be real"):
        S.step([1j, 0.0], [0.0])
    with pytest.raises(ValueError, match="u must be finite"):
        S.step([1.0, 0.0], [np.nan])
    assert S.rollout([1.0, 0.0], np.zeros((0, 1))).shape == (1, 2)


def test_lti_example_is_validated():
    ex = models.example_2_40()
    fields = dict(A=ex.A, B=ex.B, Q=ex.Q, R=ex.R, x0=ex.x0)
    assert LTIExample(**fields).sigma is None
    for kw, match in [(dict(Q=np.eye(3)), "Q must have shape"), (dict(R=-ex.R), "R must be positive semidefinite"),
                      (dict(x0=[1.0]), "x0 must have shape"), (dict(sigma=1.0), "sigma"),
                      (dict(u_max=0.0), "u_max must be positive"), (dict(N=0), "N must be a positive integer")]:
        with pytest.raises(ValueError, match=match):
            LTIExample(**{**fields, **kw})


# ------------------------------------------------------------------ theory and analysis

EX = models.example_2_40()


@pytest.mark.parametrize("call,exc,match", [
    (lambda: theory.event_threshold({"alpha": 1.0}, 0.5), TypeError, "gains must be a ISSGains"),
    (lambda: theory.k_star(EX.A, EX.B, np.zeros((2, 2)), EX.x0, "0.3"), TypeError, "mu must be a real number"),
    (lambda: theory.k_star(EX.A, EX.B, np.zeros((2, 2)), EX.x0, np.inf), ValueError, "mu must be finite"),
    (lambda: theory.k_star(EX.A, EX.B, np.zeros((2, 2)), EX.x0, 0.3, k_max=0), ValueError, "k_max"),
    (lambda: theory.state_closed_form(EX.A, EX.B, np.zeros((2, 2)), [1j, 0.0], 2), ValueError, "x_i must be real"),
    (lambda: theory.state_closed_form(EX.A, EX.B, np.zeros((2, 2)), EX.x0, 2.0), ValueError, "k must be"),
    (lambda: theory.error_closed_form(EX.A, EX.B, np.zeros((2, 2)), [1.0], 2), ValueError, "x_i must have shape"),
    (lambda: theory.lti_iss_gains(EX.A, EX.B, np.zeros((2, 2)), np.eye(2), np.eye(2), norm=3), ValueError, "norm"),
    (lambda: theory.lyapunov_bound((0.1, 0.2, 0.3, 0.4), 1), TypeError, "c must be a Assumption1Constants"),
    (lambda: theory.error_bound(np.nan, 1), ValueError, "L must be finite"),
    (lambda: theory.k_triple_star(theory.assumption1_lti([[1.1]], [[1.0]], [[-0.9]], [[1.0]]), 0.0),
     ValueError, "xi must be positive"),
    (lambda: theory.theta_rederived(2.0, 0.0, 1.0, 1.0, 0.5, 0.5), ValueError, "L_tilde must be positive"),
    (lambda: theory.maximize_theta(2.0, 1.0, 1.0, 1.0, 0.5, "loose"), ValueError, "gain must be one of"),
    (lambda: theory.prediction_error_bound(1.5, 2.0, 0.1), ValueError, "j must be"),
    (lambda: theory.prediction_error_bound("1.5", 2, 0.1), TypeError, "L_f must be a real number"),
    (lambda: theory.feasibility_error_bound(1.0, 0.5, np.inf, 1.5, 3, 0), ValueError, "L_V must be finite"),
    (lambda: theory.feasibility_error_bound(1.0, -0.5, 1.0, 1.5, 3, 0), ValueError, "alpha_v must be >= 0"),
    (lambda: theory.L_Z(1.0, 1.5, -1.0, 3, 0), ValueError, "L_c must be >= 0"),
    (lambda: theory.L_Z(1.0, 1.0, 1.0, 3, 0, form="printed"), ValueError, "L_f - 1"),
    (lambda: theory.L_Z(1.0, 1.5, 1.0, 0, 0), ValueError, "N must be a positive integer"),
    (lambda: theory.tightening_radii(-0.1, 1.2, 3), ValueError, "gamma must be >= 0"),
    (lambda: theory.pwa_trigger_constants(S.A, np.eye(2), np.eye(2), 3), TypeError, "system must be a PWASystem"),
])
def test_theory_argument_checks(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


@pytest.mark.parametrize("call,exc,match", [
    (lambda: analysis.box_minus_ball([0.0, 0.0], [1.0], 0.1), ValueError, "same shape"),
    (lambda: analysis.box_minus_ball([0j], [1.0], 0.1), ValueError, "lo must be real"),
    (lambda: analysis.box_minus_box([0.0], [1.0], [0.0, 0.0], [0.1, 0.1]), ValueError, "dimension"),
    (lambda: analysis.polytope_minus_ball([[1.0 + 1j]], [1.0], 0.1), ValueError, "H must be real"),
    (lambda: analysis.ball_minus_ball("1", 0.1), TypeError, "R must be a real number"),
    (lambda: analysis.lipschitz_margin([1j], 0.1), ValueError, "L_g must be real"),
    (lambda: analysis.sample_box([0.0], [1.0], -1), ValueError, "n must be a non-negative integer"),
    (lambda: analysis.sample_box([0.0], [np.inf], 3), ValueError, "hi must be finite"),
    (lambda: analysis.jacobian_lipschitz(lambda z: z, [0.0], [1.0], n_samples=0), ValueError, "n_samples"),
    (lambda: analysis.jacobian_lipschitz(None, [0.0], [1.0]), TypeError, "jac must be callable"),
    (lambda: analysis.pairwise_lipschitz(lambda z: z, [0.0], [1.0], scale=0.0), ValueError, "scale must be positive"),
    (lambda: analysis.sample_ellipsoid(-np.eye(2), 1.0, 5), ValueError, "P must be positive definite"),
    (lambda: analysis.sample_ellipsoid(np.eye(2), 1.0, 5, boundary_fraction=1.5), ValueError, "boundary_fraction"),
    (lambda: analysis.check_terminal(None, lambda x, u: x, lambda x, u: 0.0), TypeError, "ti must be a"),
    (lambda: analysis.feasible_sequence(lambda x, u: x, lambda x: 0 * x, lambda x, u: 0.0, lambda x: 0.0,
                                        np.zeros(3), np.zeros(1), 0), ValueError, "optimal_inputs must be a 2-D"),
    (lambda: analysis.feasible_sequence(lambda x, u: x, 3, lambda x, u: 0.0, lambda x: 0.0,
                                        np.zeros((3, 1)), np.zeros(1), 0), TypeError, "h must be callable"),
    (lambda: analysis.feasible_sequence(lambda x, u: x, lambda x: 0 * x, lambda x, u: 0.0, lambda x: 0.0,
                                        np.zeros((3, 1)), [1j], 0), ValueError, "x must be real"),
])
def test_analysis_argument_checks(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_terminal_ingredients_argument_checks():
    A, B = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]])
    f = lambda x, u: A @ x + B @ u  # noqa: E731
    stage = lambda x, u: float(x @ x + u @ u)  # noqa: E731
    with pytest.raises(ValueError, match=r"kappa must lie in \(1, inf\)"):
        analysis.terminal_ingredients(f, A, B, np.eye(2), np.eye(1), stage, kappa=1.0)
    with pytest.raises(TypeError, match="stage must be callable"):
        analysis.terminal_ingredients(f, A, B, np.eye(2), np.eye(1), None)
    with pytest.raises(ValueError, match="A must be real"):
        analysis.terminal_ingredients(f, A + 0j, B, np.eye(2), np.eye(1), stage)
    with pytest.raises(ValueError, match="alpha_max must be positive"):
        analysis.terminal_ingredients(f, A, B, np.eye(2), np.eye(1), stage, alpha_max=0.0)
