"""Tests of etmpc.linalg: dare / dlyap / dlqr wrappers, validation, sign convention."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from etmpc import _validation, linalg, models
from etmpc import dare, dlqr, dlyap, python_control_dlqr, spectral_radius


def dare_residual(A, B, Q, R, P):
    G = R + B.T @ P @ B
    return A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A) + Q - P


def scalar_dare(a, b, q, r):
    """Positive root of b^2 p^2 + (r(1 - a^2) - q b^2) p - q r = 0, the scalar DARE.

    From p = a^2 p - a^2 b^2 p^2 / (r + b^2 p) + q multiplied by (r + b^2 p).
    Evaluated in the cancellation-free form of the quadratic formula.
    """
    beta = r * (1 - a * a) - q * b * b
    disc = math.sqrt(beta * beta + 4 * b * b * q * r)
    if beta <= 0:
        return (-beta + disc) / (2 * b * b)
    return 2 * q * r / (beta + disc)


def random_system(rng, n, m):
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    Mq = rng.normal(size=(n, n))
    Mr = rng.normal(size=(m, m))
    Q = Mq @ Mq.T + 0.1 * np.eye(n)
    R = Mr @ Mr.T + 0.1 * np.eye(m)
    return A, B, Q, R


# --------------------------------------------------------------------------- dare


def test_dare_golden_ratio():
    P = dare([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    assert P.shape == (1, 1)
    assert P[0, 0] == pytest.approx((1 + math.sqrt(5)) / 2, rel=1e-12)


def test_dare_scalar_hand_example():
    # a = 2, b = 1, q = 1, r = 1: p^2 + (1 - 4 - 1) p - 1 = 0 -> p = 2 + sqrt(5)
    P = dare([[2.0]], [[1.0]], [[1.0]], [[1.0]])
    assert P[0, 0] == pytest.approx(2 + math.sqrt(5), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-2.5, 2.5),
    b=st.one_of(st.floats(-3.0, -0.2), st.floats(0.2, 3.0)),
    q=st.floats(0.05, 10.0),
    r=st.floats(0.05, 10.0),
)
def test_dare_scalar_closed_form_property(a, b, q, r):
    P = dare([[a]], [[b]], [[q]], [[r]])
    p = scalar_dare(a, b, q, r)
    assert p > 0
    assert P[0, 0] == pytest.approx(p, rel=1e-8)
    sol = dlqr([[a]], [[b]], [[q]], [[r]])
    assert sol.K[0, 0] == pytest.approx(-b * p * a / (r + b * b * p), rel=1e-7, abs=1e-12)
    assert abs(a + b * sol.K[0, 0]) < 1


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n,m", [(2, 1), (3, 2), (4, 1)])
def test_dare_residual_random(seed, n, m):
    rng = np.random.default_rng(seed)
    A, B, Q, R = random_system(rng, n, m)
    P = dare(A, B, Q, R)
    np.testing.assert_allclose(P, P.T, atol=0)
    assert np.linalg.eigvalsh(P).min() > 0
    res = dare_residual(A, B, Q, R, P)
    assert np.linalg.norm(res) <= 1e-8 * max(1.0, np.linalg.norm(P))
    np.testing.assert_allclose(P, scipy.linalg.solve_discrete_are(A, B, Q, R), rtol=1e-9, atol=1e-12)


def test_dare_thesis_form_below_2_41():
    # P = A'P(A + BK) + Q, the form printed below (2.41)
    ex = models.example_2_40()
    sol = dlqr(ex.A, ex.B, ex.Q, ex.R)
    np.testing.assert_allclose(sol.P, ex.A.T @ sol.P @ (ex.A + ex.B @ sol.K) + ex.Q, atol=1e-12)


# -------------------------------------------------------------------------- dlyap


@pytest.mark.parametrize("seed", range(5))
def test_dlyap_residual_and_scipy(seed):
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.normal(size=(n, n))
    A *= 0.9 / spectral_radius(A)
    M = rng.normal(size=(n, n))
    Q = M @ M.T + np.eye(n)
    P = dlyap(A, Q)
    np.testing.assert_allclose(A.T @ P @ A - P + Q, 0, atol=1e-9 * np.linalg.norm(P))
    np.testing.assert_allclose(P, P.T, atol=0)
    # scipy's convention is A X A' - X + Q = 0, so dlyap(A) = solve_discrete_lyapunov(A')
    np.testing.assert_allclose(P, scipy.linalg.solve_discrete_lyapunov(A.T, Q), rtol=1e-10)
    assert np.linalg.eigvalsh(P).min() > 0


def test_dlyap_scalar():
    # a^2 p - p = -q -> p = q / (1 - a^2)
    P = dlyap([[0.5]], [[3.0]])
    assert P[0, 0] == pytest.approx(3.0 / 0.75)


def test_dlyap_non_symmetric_A_uses_transpose_convention():
    # A'PA - P = -Q, not APA' - P = -Q: the two differ for non-normal A
    A = np.array([[0.5, 0.4], [0.0, 0.3]])
    Q = np.eye(2)
    P = dlyap(A, Q)
    np.testing.assert_allclose(A.T @ P @ A - P + Q, 0, atol=1e-12)
    assert np.linalg.norm(A @ P @ A.T - P + Q) > 1e-3


@pytest.mark.parametrize("rho", [1.0, 1.2])
def test_dlyap_rejects_non_schur(rho):
    with pytest.raises(ValueError, match="Schur"):
        dlyap(np.diag([0.5, rho]), np.eye(2))


def test_dlyap_rejects_bad_Q():
    with pytest.raises(ValueError, match="Q"):
        dlyap(0.5 * np.eye(2), np.eye(3))
    with pytest.raises(ValueError, match="Q must be symmetric"):
        dlyap(0.5 * np.eye(2), [[1.0, 0.2], [0.0, 1.0]])
    with pytest.raises(ValueError, match="Q has non-finite"):
        dlyap(0.5 * np.eye(2), [[1.0, 0.0], [0.0, np.inf]])


def test_dlyap_non_square_A_raises_value_error():
    with pytest.raises(ValueError):
        dlyap(np.full((2, 3), 0.1), np.eye(2))


def test_dlyap_non_square_A_message_names_A():
    with pytest.raises(ValueError, match=r"\bA\b"):
        dlyap(np.full((2, 3), 0.1), np.eye(2))


# --------------------------------------------------------------------------- dlqr


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n,m", [(2, 1), (3, 2)])
def test_dlqr_sign_convention_and_formula(seed, n, m):
    rng = np.random.default_rng(100 + seed)
    A, B, Q, R = random_system(rng, n, m)
    sol = dlqr(A, B, Q, R)
    K_formula = -np.linalg.solve(R + B.T @ sol.P @ B, B.T @ sol.P @ A)
    np.testing.assert_allclose(sol.K, K_formula, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sol.K, python_control_dlqr(A, B, Q, R), rtol=1e-7, atol=1e-9)
    import control

    K_pc, _, _ = control.dlqr(A, B, Q, R)
    np.testing.assert_allclose(sol.K, -K_pc, rtol=1e-7, atol=1e-9)  # u = Kx vs u = -K_pc x
    assert spectral_radius(A + B @ sol.K) < 1
    np.testing.assert_allclose(np.sort_complex(sol.closed_loop_eigenvalues),
                               np.sort_complex(np.linalg.eigvals(A + B @ sol.K)), atol=1e-12)


def test_dlqr_scalar_sign():
    # A = B = Q = R = 1: K = -P/(1+P) < 0 for u = Kx
    sol = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    p = (1 + math.sqrt(5)) / 2
    assert sol.K[0, 0] == pytest.approx(-p / (1 + p))
    assert sol.K[0, 0] < 0


def test_dlqr_thesis_example_singular_R():
    ex = models.example_2_40()
    assert np.linalg.matrix_rank(ex.R) == 1  # singular, as printed
    sol = dlqr(ex.A, ex.B, ex.Q, ex.R)
    G = ex.R + ex.B.T @ sol.P @ ex.B
    assert np.linalg.eigvalsh(G).min() > 0
    assert spectral_radius(ex.A) > 1  # open-loop unstable
    assert spectral_radius(ex.A + ex.B @ sol.K) < 1
    res = dare_residual(ex.A, ex.B, ex.Q, ex.R, sol.P)
    assert np.linalg.norm(res) <= 1e-10
    np.testing.assert_allclose(sol.K, python_control_dlqr(ex.A, ex.B, ex.Q, ex.R), rtol=1e-6, atol=1e-9)
    assert np.linalg.eigvalsh(sol.P).min() > 0


# --------------------------------------------------------------------- validation

GOOD = dict(A=np.eye(2) * 1.1, B=np.eye(2), Q=np.eye(2), R=np.eye(2))


@pytest.mark.parametrize("func", [dare, dlqr])
@pytest.mark.parametrize("name,bad", [
    ("B", np.ones((3, 2))),
    ("Q", np.eye(3)),
    ("R", np.eye(3)),
    ("B", np.ones(2)),          # 1-D
    ("Q", np.ones((2, 2, 1))),  # 3-D
])
def test_wrong_shapes_name_the_argument(func, name, bad):
    kw = dict(GOOD)
    kw[name] = bad
    with pytest.raises(ValueError, match=rf"^{name} "):
        func(**kw)


@pytest.mark.parametrize("func", [dare, dlqr])
def test_non_square_A(func):
    with pytest.raises(ValueError, match="A must be square"):
        func(np.ones((2, 3)), np.ones((2, 1)), np.eye(2), np.eye(1))


@pytest.mark.parametrize("func", [dare, dlqr])
def test_indefinite_Q(func):
    with pytest.raises(ValueError, match="Q") as info:
        func(np.eye(2), np.eye(2), np.diag([1.0, -1.0]), np.eye(2))
    assert "indefinite" in str(info.value) or "semidefinite" in str(info.value)


@pytest.mark.parametrize("func", [dare, dlqr])
def test_indefinite_R(func):
    with pytest.raises(ValueError, match="R"):
        func(np.eye(2), np.eye(2), np.eye(2), np.diag([1.0, -0.5]))


@pytest.mark.parametrize("func", [dare, dlqr])
def test_non_symmetric_Q(func):
    with pytest.raises(ValueError, match="Q must be symmetric"):
        func(np.eye(2), np.eye(2), [[1.0, 0.5], [0.0, 1.0]], np.eye(2))


@pytest.mark.parametrize("func", [dare, dlqr])
def test_not_stabilizable(func):
    with pytest.raises(ValueError, match="stabilizable"):
        func(np.diag([2.0, 0.5]), [[0.0], [1.0]], np.eye(2), np.eye(1))


DI_A = np.array([[1.0, 0.1], [0.0, 1.0]])
DI_B = np.array([[0.005], [0.1]])
DI_Q_NO_POSITION = np.diag([0.0, 1.0])  # (Q, A) not detectable: the position mode at 1 is unweighted


def test_dlqr_refuses_undetectable_unit_circle_mode():
    # no stabilizing DARE solution exists; dlqr at least refuses (currently via ResidualError)
    with pytest.raises((ValueError, linalg.ResidualError), match="Schur|detectab"):
        dlqr(DI_A, DI_B, DI_Q_NO_POSITION, np.eye(1))


def test_dare_raises_when_no_stabilizing_solution():
    with pytest.raises(ValueError):
        dare(DI_A, DI_B, DI_Q_NO_POSITION, np.eye(1))


def test_stabilizable_but_not_controllable_is_accepted():
    # the uncontrollable mode 0.5 is stable: stabilizable, so the solve must work
    sol = dlqr(np.diag([0.5, 2.0]), [[0.0], [1.0]], np.eye(2), np.eye(1))
    assert spectral_radius(np.diag([0.5, 2.0]) + np.array([[0.0], [1.0]]) @ sol.K) < 1


@pytest.mark.parametrize("func", [dare, dlqr])
@pytest.mark.parametrize("name", ["A", "B", "Q", "R"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite(func, name, bad):
    kw = {k: v.copy() for k, v in GOOD.items()}
    kw[name][0, 0] = bad
    with pytest.raises(ValueError, match=rf"{name} has non-finite"):
        func(**kw)


def test_as_matrix_shape_message():
    with pytest.raises(ValueError, match="foo must have shape"):
        _validation.as_matrix("foo", np.eye(2), (3, None))
    with pytest.raises(ValueError, match="foo must be a 2-D matrix"):
        _validation.as_matrix("foo", [1.0, 2.0])
    out = _validation.as_matrix("foo", [[1, 2]], (1, None))
    assert out.dtype == float and out.shape == (1, 2)


def test_check_psd():
    _validation.check_psd("M", np.diag([1.0, 0.0]))
    with pytest.raises(ValueError, match="positive definite"):
        _validation.check_psd("M", np.diag([1.0, 0.0]), definite=True)
    with pytest.raises(ValueError, match="M must be square"):
        _validation.check_psd("M", np.ones((2, 3)))


def test_check_psd_is_scale_invariant():
    with pytest.raises(ValueError, match="indefinite"):
        _validation.check_psd("Q", 1e-13 * np.diag([1.0, -1.0]))


def test_spectral_radius():
    assert spectral_radius(np.array([[0.0, 1.0], [-1.0, 0.0]])) == pytest.approx(1.0)
    assert spectral_radius(np.diag([0.3, -0.7])) == pytest.approx(0.7)


# ------------------------------------------------------------ R + B'PB > 0 before the solve


def _no_scipy(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("scipy.linalg.solve_discrete_are must not be called")

    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", boom)


@pytest.mark.parametrize("func", [dare, dlqr])
def test_R_plus_BPB_singular_for_every_P_is_refused_before_scipy(func, monkeypatch):
    # two identical, unweighted inputs: v = (1, -1) has R v = 0 and B v = 0, so (R + B'PB) v = 0 for every P
    _no_scipy(monkeypatch)
    B = np.array([[1.0, 1.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match=r"^R \+ B'PB must be positive definite.*for every P"):
        func(0.5 * np.eye(2), B, np.eye(2), np.zeros((2, 2)))


@pytest.mark.parametrize("func", [dare, dlqr])
def test_R_plus_BPB_not_guaranteed_and_singular_names_it(func):
    # R = 0 and Q = 0 with a stable A: P = 0, so R + B'PB = 0. scipy's "Reordering of (A, B) failed"
    # is only the cause; the message leads with the condition
    with pytest.raises(ValueError, match=r"^R \+ B'PB must be positive definite") as info:
        func(0.5 * np.eye(2), np.eye(2), np.zeros((2, 2)), np.zeros((2, 2)))
    assert "R + B'QB" in str(info.value)


def test_singular_R_guaranteed_by_R_plus_BQB():
    # R = 0, B invertible, Q > 0: the dead-beat gain K = -B^-1 A, and P = Q
    A = np.array([[1.2, 0.3], [0.0, 0.8]])
    sol = dlqr(A, np.eye(2), np.diag([2.0, 1.0]), np.zeros((2, 2)))
    np.testing.assert_allclose(sol.P, np.diag([2.0, 1.0]), atol=1e-12)
    np.testing.assert_allclose(sol.K, -A, atol=1e-12)


def test_singular_R_not_guaranteed_but_R_plus_BPB_positive_is_solved():
    # R = 0 and B'QB = 0 (u moves x2, Q weighs x1 only), yet P22 >= 1 > 0: x1+ = x1 + x2 costs
    A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    Q, R = np.diag([1.0, 0.0]), np.zeros((1, 1))
    sol = dlqr(A, B, Q, R)
    np.testing.assert_allclose(sol.P, [[2.0, 1.0], [1.0, 1.0]], atol=1e-9)
    np.testing.assert_allclose(sol.K, [[-1.0, -2.0]], atol=1e-9)
    assert spectral_radius(A + B @ sol.K) < 1e-6   # dead-beat
    assert np.linalg.norm(dare_residual(A, B, Q, R, sol.P)) < 1e-9


# ---------------------------------------------------------- scaling: no underflow, no overflow

UA = np.array([[1.1, 0.2], [0.0, 0.9]])   # unstable
SA = np.diag([0.5, 0.3])                  # stable
B1 = np.array([[1.0], [0.5]])


@pytest.mark.parametrize("A", [UA, SA], ids=["unstable", "stable"])
@pytest.mark.parametrize("c", [1e-300, 1e-200, 1e-100, 1e100, 1e200, 1e300])
def test_dare_is_homogeneous_in_Q_and_R(A, c):
    P1 = dare(A, B1, np.eye(2), np.eye(1))
    P = dare(A, B1, c * np.eye(2), c * np.eye(1))
    np.testing.assert_allclose(P / c, P1, rtol=1e-10)
    np.testing.assert_allclose(dlqr(A, B1, c * np.eye(2), c * np.eye(1)).K, dlqr(A, B1, np.eye(2), np.eye(1)).K,
                               rtol=1e-8, atol=1e-12)


def test_dare_tiny_Q_stable_plant_is_not_zero():
    # Q = 1e-200 I, R = 1: K ~ 0 and P ~ 1e-200 dlyap(A, I); scipy alone returns P = 0 here
    P = dare(SA, B1, 1e-200 * np.eye(2), np.eye(1))
    np.testing.assert_allclose(P / 1e-200, dlyap(SA, np.eye(2)), rtol=1e-10)


def test_dare_tiny_Q_unstable_plant_is_the_Q_to_zero_limit():
    # Q -> 0 with an unstable plant: the least-control-energy solution (the one for Q = 0)
    P = dare(UA, B1, 1e-200 * np.eye(2), np.eye(1))
    np.testing.assert_allclose(P, dare(UA, B1, np.zeros((2, 2)), np.eye(1)), rtol=1e-10)


@pytest.mark.parametrize("c", [1.0, 1e-200, 1e200])
def test_dare_wrong_solution_is_caught_at_any_scale(c, monkeypatch):
    # a solver that returns P = 0 (what scipy does for tiny data) must not pass the residual check
    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", lambda *a, **k: np.zeros((2, 2)))
    with pytest.raises(linalg.ResidualError, match="dare residual"):
        dare(SA, B1, c * np.eye(2), c * np.eye(1))


@pytest.mark.parametrize("c", [1e-300, 1e-200, 2.0**-700, 1e200, 1e300])
def test_dlyap_is_homogeneous_in_Q(c):
    A = np.array([[0.5, 0.1], [0.0, 0.3]])
    np.testing.assert_allclose(dlyap(A, c * np.eye(2)) / c, dlyap(A, np.eye(2)), rtol=1e-13)


def test_dlyap_wrong_solution_is_caught_at_any_scale(monkeypatch):
    monkeypatch.setattr(scipy.linalg, "solve_discrete_lyapunov", lambda a, q: np.zeros_like(q))
    with pytest.raises(linalg.ResidualError, match="dlyap residual"):
        dlyap(0.5 * np.eye(2), 1e-200 * np.eye(2))


def test_relative_residual_cannot_underflow_or_overflow():
    tiny, huge = 1e-200 * np.ones((2, 2)), 1e200 * np.ones((2, 2))
    assert np.linalg.norm(tiny) == 0.0  # the naive norm underflows
    assert linalg.relative_residual(tiny, tiny) == pytest.approx(1.0)
    assert linalg.relative_residual(1e-10 * huge, huge) == pytest.approx(1e-10)
    assert linalg.relative_residual(np.full((2, 2), np.nan), np.eye(2)) == math.inf
    assert linalg.relative_residual(np.array([[3e-200, 4e-200]]), np.zeros((1, 2))) == pytest.approx(5e-200)


# --------------------------------------------------------------- complex, empty, other kinds


@pytest.mark.parametrize("func", [dare, dlqr, python_control_dlqr])
@pytest.mark.parametrize("name", ["A", "B", "Q", "R"])
def test_complex_matrices_are_refused(func, name):
    kw = {k: v.astype(complex) if k == name else v for k, v in GOOD.items()}
    with pytest.raises(ValueError, match=rf"^{name} must be real"):
        func(**kw)


@pytest.mark.parametrize("func", [dare, dlqr])
def test_empty_matrices_are_refused(func):
    with pytest.raises(ValueError, match="A must not be empty"):
        func(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 0)), np.eye(1))


def test_dlyap_complex_and_string_arguments():
    with pytest.raises(ValueError, match="A must be real"):
        dlyap(0.5j * np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match="Q must be real"):
        dlyap(0.5 * np.eye(2), np.eye(2) + 0j)
    with pytest.raises(TypeError, match="Q must be an array of real numbers"):
        dlyap(0.5 * np.eye(2), "identity")


def test_spectral_radius_and_check_stabilizable_validate():
    with pytest.raises(ValueError, match="M must be square"):
        spectral_radius(np.ones((2, 3)))
    with pytest.raises(ValueError, match="M must be real"):
        spectral_radius([[1j]])
    linalg.check_stabilizable([[2.0]], [[1.0]])  # lists are fine
    with pytest.raises(ValueError, match="B must have shape"):
        linalg.check_stabilizable(np.eye(2), np.ones((3, 1)))
