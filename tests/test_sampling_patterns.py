"""Inter-event patterns of the LTI event and self triggers (etmpc.analysis.sampling_patterns).

Checked against direct computation: homogeneity of the rules, the closed loop
of etmpc.simulate, theory.k_star / theory.k_double_star, and the cycle
matrices; and the bad inputs.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.signal import cont2discrete  # noqa: E402

from etmpc import linalg, models, theory  # noqa: E402
from etmpc.analysis import sampling_patterns as sp  # noqa: E402
from etmpc.plotting.patterns import plot_direction_map, plot_pattern_histogram, plot_pattern_sweep  # noqa: E402
from etmpc.simulate import simulate  # noqa: E402
from etmpc.control import state_feedback  # noqa: E402
from etmpc.triggering import RelativeErrorTrigger, lti_self_trigger  # noqa: E402


def _loop(A, B, Q, R, sigma):
    lqr = linalg.dlqr(A, B, Q, R)
    Acl = A + B @ lqr.K
    Qt = lqr.P - Acl.T @ lqr.P @ Acl
    mu = theory.event_threshold(theory.lti_iss_gains(A, B, lqr.K, lqr.P, Qt), sigma)
    return lqr.K, mu


def _oscillator(lag=None):
    """The notebook's oscillator: omega = 2 rad/s, zeta = 0.1, h = 0.3 s (optionally an actuator lag)."""
    w, z, h = 2.0, 0.1, 0.3
    if lag is None:
        Ac = np.array([[0.0, 1.0], [-w**2, -2 * z * w]])
        Bc = np.array([[0.0], [1.0]])
    else:
        Ac = np.array([[0.0, 1.0, 0.0], [-w**2, -2 * z * w, 1.0], [0.0, 0.0, -1 / lag]])
        Bc = np.array([[0.0], [0.0], [1 / lag]])
    n = Ac.shape[0]
    A, B, *_ = cont2discrete((Ac, Bc, np.eye(n), np.zeros((n, 1))), h, method="zoh")
    return A, B


@pytest.fixture(scope="module")
def ex240():
    ex = models.example_2_40()
    K, mu = _loop(ex.A, ex.B, ex.Q, ex.R, ex.sigma)
    return ex.A, ex.B, K, mu


@pytest.fixture(scope="module")
def osc():
    A, B = _oscillator()
    K, mu = _loop(A, B, np.eye(2), 0.1 * np.eye(1), 0.98)
    return A, B, K, mu


@pytest.fixture(scope="module")
def osc3():
    A, B = _oscillator(lag=0.2)
    K, mu = _loop(A, B, np.eye(3), np.eye(1), 0.98)
    return A, B, K, mu


def test_mu_of_ch02_example(ex240):
    assert round(ex240[3], 4) == 0.3568   # the corrected mu of the Chapter 2 page


@pytest.mark.parametrize("name", ["ex240", "osc", "osc3"])
@pytest.mark.parametrize("rule", ["event", "self"])
def test_homogeneity(name, rule, request):
    A, B, K, mu = request.getfixturevalue(name)
    S = np.random.default_rng(0).normal(size=(200, A.shape[0]))
    h = sp.check_homogeneity(A, B, K, mu, S, [-3.0, 1e-3, 1e4, -2.5e-5], rule=rule)
    assert h.n_pairs == 800
    assert h.n_time_mismatch == 0
    assert h.max_direction_gap < 1e-12
    assert h.max_growth_gap < 1e-12


@pytest.mark.parametrize("name", ["ex240", "osc", "osc3"])
@pytest.mark.parametrize("rule", ["event", "self"])
def test_sequences_match_the_closed_loop(name, rule, request):
    """The sequences from a direction are the inter-event times of etmpc.simulate's loop."""
    A, B, K, mu = request.getfixturevalue(name)
    D = sp.sphere_directions(8, A.shape[0], seed=1)
    seq = sp.event_sequences(A, B, K, mu, D, n_events=40, rule=rule)
    make = RelativeErrorTrigger(mu) if rule == "event" else lti_self_trigger(A, B, K, mu)
    for i, d in enumerate(D):
        run = simulate(lambda x, u: A @ x + B @ u, state_feedback(K), make, d, 40)
        gaps = run.inter_event_times
        assert gaps.size >= 10
        np.testing.assert_array_equal(gaps, seq.times[i, :gaps.size])
        # the direction at each event is the simulated state's
        for j, k in enumerate(run.trigger_instants[: gaps.size + 1]):
            x = run.x[k]
            np.testing.assert_allclose(x / np.linalg.norm(x), seq.directions[i, j], atol=1e-9)


def test_times_match_k_star_and_k_double_star(osc):
    A, B, K, mu = osc
    D = sp.angle_directions(90)
    C = theory.self_trigger_matrix(A, B, K)
    t_ev = sp.inter_event_times(A, B, K, mu, D, rule="event")
    t_st = sp.inter_event_times(A, B, K, mu, D, rule="self")
    assert [theory.k_star(A, B, K, d, mu) for d in D] == t_ev.tolist()
    assert [theory.k_double_star(C, d, mu) for d in D] == t_st.tolist()
    np.testing.assert_array_equal(t_ev, t_st)
    assert len(set(t_ev.tolist())) > 1   # the time depends on the direction


def test_held_input_maps_are_2_18():
    ex = models.example_2_40()
    K = linalg.dlqr(ex.A, ex.B, ex.Q, ex.R).K
    M = sp.held_input_maps(ex.A, ex.B, K, 6)
    x = np.array([0.3, -0.7])
    for k in range(1, 7):
        np.testing.assert_allclose(M[k - 1] @ x, theory.state_closed_form(ex.A, ex.B, K, x, k), rtol=1e-12)


def test_example_2_40_is_every_step(ex240):
    A, B, K, mu = ex240
    s = sp.survey_patterns(A, B, K, mu, sp.angle_directions(72), n_events=30, window=15, max_period=5)
    assert s.basins() == {"1": 1.0}
    (c,) = s.cycles
    lam = np.sort(np.abs(np.linalg.eigvals(A + B @ K)))
    assert c.confirmed and c.pattern == (1,)
    assert c.eigenvalue == pytest.approx(lam[-1], rel=1e-9)   # the slow eigenvector of A + BK
    assert c.multiplier < 1e-12


def test_scalar_loop_pattern():
    s = sp.survey_patterns([[1.1]], [[1.0]], [[-0.2]], 0.4943, [[1.0], [-2.0]], n_events=12, window=9,
                           max_period=3)
    assert s.labels == ("3", "3")
    (c,) = s.cycles
    assert c.eigenvalue == pytest.approx(1.1**3 - 0.2 * (1 + 1.1 + 1.21), rel=1e-12)


def test_cycles_of_the_oscillator(osc):
    A, B, K, mu = osc
    s = sp.survey_patterns(A, B, K, mu, sp.angle_directions(120), n_events=200, window=100, max_period=30)
    assert s.cycles, "the oscillator has at least one periodic pattern"
    for c in s.cycles:
        assert c.confirmed
        # v is an eigenvector of the cycle matrix M_kp ... M_k1
        M = sp.held_input_maps(A, B, K, max(c.pattern))
        Pi = np.eye(2)
        for k in c.pattern:
            Pi = M[k - 1] @ Pi
        np.testing.assert_allclose(Pi @ c.direction, c.eigenvalue * c.direction, atol=1e-12)
        # and the closed loop from v repeats the pattern
        run = simulate(lambda x, u: A @ x + B @ u, state_feedback(K), RelativeErrorTrigger(mu), c.direction,
                       3 * c.steps + 1)
        assert tuple(run.inter_event_times[: 3 * len(c.pattern)]) == c.pattern * 3
    attracting = [c for c in s.cycles if c.multiplier < 1]
    on = np.array([lab == attracting[0].label for lab in s.labels])
    assert np.all(s.cycle_gap[on] < 1e-6)


def test_sweep_and_plots(osc, osc3):
    A, B, K, mu = osc
    sw = sp.sweep_patterns(A, B, K, [0.5 * mu, mu], sp.angle_directions(36), n_events=60, window=30,
                           max_period=10)
    assert sw.n_patterns.shape == (2,) and sw.periodic_fractions.shape == (2,)
    s2 = sw.surveys[1]
    A3, B3, K3, mu3 = osc3
    s3 = sp.survey_patterns(A3, B3, K3, mu3, sp.sphere_directions(50, 3, seed=0), n_events=60, window=30,
                            max_period=10)
    for fig in (plot_direction_map(s2), plot_pattern_histogram(s3), plot_pattern_sweep(sw, marks={"mu": mu})):
        assert isinstance(fig, plt.Figure)
        plt.close(fig)
    with pytest.raises(ValueError, match="2-D"):
        plot_direction_map(s3)
    with pytest.raises(TypeError, match="survey"):
        plot_pattern_histogram("not a survey")


def test_directions_are_deterministic():
    np.testing.assert_array_equal(sp.sphere_directions(5, 3, seed=4), sp.sphere_directions(5, 3, seed=4))
    D = sp.sphere_directions(100, 4, seed=0)
    np.testing.assert_allclose(np.linalg.norm(D, axis=1), 1.0)
    G = sp.angle_directions(8)
    assert G.shape == (8, 2)


# ----------------------------------------------------------------------------- bad input


def test_zero_state_is_refused(osc):
    A, B, K, mu = osc
    with pytest.raises(ValueError, match="zero rows \\[1\\].*no direction"):
        sp.inter_event_times(A, B, K, mu, [[1.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="directions has zero rows"):
        sp.event_sequences(A, B, K, mu, np.zeros(2))


def test_bad_matrices():
    with pytest.raises(ValueError, match="A must be square"):
        sp.inter_event_times(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 3)), 0.5, [1.0, 0.0])
    with pytest.raises(ValueError, match="B must have shape"):
        sp.inter_event_times(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), 0.5, [1.0, 0.0])
    with pytest.raises(ValueError, match="K must have shape"):
        sp.inter_event_times(np.eye(2), np.ones((2, 1)), np.ones((2, 2)), 0.5, [1.0, 0.0])
    with pytest.raises(ValueError, match="states must be a state of 2 entries"):
        sp.inter_event_times(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0.5, [1.0, 0.0, 2.0])


@pytest.mark.parametrize("mu", [0.0, -0.3, float("inf"), float("nan")])
def test_bad_mu(osc, mu):
    A, B, K, _ = osc
    with pytest.raises(ValueError, match="mu"):
        sp.inter_event_times(A, B, K, mu, [1.0, 0.0])
    with pytest.raises(ValueError, match="mu"):
        sp.survey_patterns(A, B, K, mu, [1.0, 0.0])


def test_bad_options(osc):
    A, B, K, mu = osc
    with pytest.raises(TypeError, match="mu"):
        sp.inter_event_times(A, B, K, "0.5", [1.0, 0.0])
    with pytest.raises(ValueError, match="rule must be one of"):
        sp.inter_event_times(A, B, K, mu, [1.0, 0.0], rule="periodic")
    with pytest.raises(ValueError, match="k_max must be a positive integer"):
        sp.inter_event_times(A, B, K, mu, [1.0, 0.0], k_max=0)
    with pytest.raises(ValueError, match="window must be at most n_events"):
        sp.survey_patterns(A, B, K, mu, [1.0, 0.0], n_events=10, window=20)
    with pytest.raises(ValueError, match="max_period must be at most window // 3"):
        sp.survey_patterns(A, B, K, mu, [1.0, 0.0], n_events=30, window=30, max_period=11)
    with pytest.raises(ValueError, match="scales must be nonzero"):
        sp.check_homogeneity(A, B, K, mu, [[1.0, 0.0]], [1.0, 0.0])
    with pytest.raises(ValueError, match="seed"):
        sp.sphere_directions(3, 2, seed=-1)
    with pytest.raises(ValueError, match="mus"):
        sp.sweep_patterns(A, B, K, [0.3, -0.1], [1.0, 0.0])


def test_no_event_is_reported():
    # a stable plant whose held input keeps ||e|| / ||x|| below a large mu: no event ever
    s = sp.survey_patterns([[0.5]], [[1.0]], [[0.1]], 10.0, [[1.0]], n_events=6, window=6, max_period=2,
                           k_max=50)
    assert s.labels == ("no event",)
    assert s.sequences.times[0, 0] == sp.NO_EVENT


def test_deadbeat_reaches_origin():
    # A + BK = 0: every direction reaches the origin in one step
    s = sp.event_sequences([[0.5, 0.0], [0.0, 0.5]], np.eye(2), -0.5 * np.eye(2), 0.3, [[1.0, 2.0]], n_events=4)
    assert s.stopped == ("origin reached",)
    assert s.times[0].tolist() == [1, 0, 0, 0]


def test_window_decay_is_the_cycle_rate(osc):
    A, B, K, mu = osc
    s = sp.survey_patterns(A, B, K, mu, sp.angle_directions(60), n_events=200, window=100, max_period=30)
    for c in s.cycles:
        on = np.array([lab == c.label for lab in s.labels])
        np.testing.assert_allclose(s.window_decay()[on], c.decay_per_step, rtol=1e-6)
        np.testing.assert_allclose(s.window_means()[on], c.mean_time, rtol=1e-12)
    s1 = sp.survey_patterns([[1.1]], [[1.0]], [[-0.2]], 0.4943, [[1.0]], n_events=12, window=9, max_period=3)
    assert s1.window_decay()[0] == pytest.approx(abs(s1.cycles[0].eigenvalue) ** (1 / 3), rel=1e-12)


def test_repeating_but_not_converged_is_its_own_label(osc):
    """Issue 24, Chapter 10 item 2: a window whose times repeat while the direction has not reached the
    cycle is labelled 'repeats, not converged', apart from 'no cycle' (no period at all); both are
    non-periodic."""
    A, B, K, mu = osc
    D = sp.angle_directions(120)
    kw = dict(n_events=200, window=100, max_period=30)
    loose = sp.survey_patterns(A, B, K, mu, D, **kw)
    strict = sp.survey_patterns(A, B, K, mu, D, gap_tol=1e-300, **kw)
    assert sp.NON_PERIODIC == (sp.NO_CYCLE, sp.NOT_CONVERGED)
    moved = [a for a, b in zip(loose.labels, strict.labels) if a != b]
    assert moved and all(b == sp.NOT_CONVERGED for a, b in zip(loose.labels, strict.labels) if a != b)
    assert sp.NO_CYCLE not in {b for a, b in zip(loose.labels, strict.labels) if a != b}
    assert strict.periodic_fraction < loose.periodic_fraction


def test_non_periodic_fraction_is_the_two_non_periodic_basins(osc):
    A, B, K, mu = osc
    s = sp.survey_patterns(A, B, K, mu, sp.angle_directions(120), n_events=200, window=100, max_period=30,
                           gap_tol=1e-300)
    basins = s.basins()
    assert s.non_periodic_fraction == pytest.approx(sum(basins.get(k, 0.0) for k in sp.NON_PERIODIC))
    assert s.non_periodic_fraction > 0
    assert s.non_periodic().sum() == round(s.non_periodic_fraction * len(s.labels))
