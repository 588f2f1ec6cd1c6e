"""Tests of etmpc.examples.readings_ch02: the readings grids of Section 2.6 and the threshold sweep."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import dlqr, dlyap, models, simulate, state_feedback, theory, RelativeErrorTrigger
from etmpc.examples import readings_ch02 as rd
from etmpc.ledger import Printed

EX = models.example_2_40()
LQR = dlqr(EX.A, EX.B, EX.Q, EX.R)
ACL = EX.A + EX.B @ LQR.K
QT = LQR.P - ACL.T @ LQR.P @ ACL
GAINS = theory.lti_iss_gains(EX.A, EX.B, LQR.K, LQR.P, QT)
MU = theory.event_threshold(GAINS, EX.sigma)
MU_PRINTED = Printed("0.2934")


# ---------------------------------------------------------------- the data


def test_printed_data_is_the_example():
    d = rd.printed_data()
    for name in ("A", "B", "Q", "R", "x0"):
        np.testing.assert_array_equal(getattr(d, name), getattr(EX, name))
    assert d.sigma == EX.sigma
    np.testing.assert_allclose(d.step(EX.x0, np.ones(2)), EX.step(EX.x0, np.ones(2)))


def test_data_misprints_one_field_at_a_time():
    printed = rd.printed_data()
    v = rd.data_misprints(data=printed)
    assert list(v)[0] == "as printed" and v["as printed"] is printed
    for label, d in list(v.items())[1:]:
        field = label.split(":")[0]
        changed = [n for n in ("A", "B", "Q", "R", "sigma", "x0")
                   if not np.array_equal(getattr(d, n), getattr(printed, n))]
        assert changed == [field], label
    # the structural misprints of the printed weights, under their own label
    np.testing.assert_array_equal(v["R: ones read as identity"].R, 0.01 * np.eye(2))
    np.testing.assert_array_equal(v["Q: identity read as ones"].Q, 0.001 * np.ones((2, 2)))
    # weights stay symmetric (only the symmetric part enters x'Qx); values are not repeated
    for d in v.values():
        np.testing.assert_array_equal(d.Q, d.Q.T)
        np.testing.assert_array_equal(d.R, d.R.T)
    assert "sigma: digit 2 ('9') lost" in v and v["sigma: digit 2 ('9') lost"].sigma == 0.8
    assert not any(k.startswith("x0") for k in v)
    x0v = rd.data_misprints(("x0",))
    assert len(x0v) > 5 and all(d.x0.shape == (2,) for d in x0v.values())
    with pytest.raises(ValueError, match="field"):
        rd.data_misprints(("K",))


# ---------------------------------------------------------------- mu


def test_mu_formulas_agree_with_theory():
    # the literal formula is (2.16) as printed, the second the corrected one of etmpc.theory
    assert rd.mu_of() == pytest.approx(theory.event_threshold(GAINS, EX.sigma, "printed"), rel=1e-12)
    assert rd.mu_of(formula="with the square root of (2.8)") == pytest.approx(MU, rel=1e-12)
    assert list(rd.MU_FORMULAS)[0] == "(2.16) as printed, exponent -1"
    with pytest.raises(ValueError, match="formula"):
        rd.mu_of(formula="typo")


def test_explore_mu_on_the_printed_data():
    rep = rd.explore_mu(MU_PRINTED, data={"as printed": rd.printed_data()})
    assert len(rep.readings) == len(rd.MU_FORMULAS) * 4 * 4 * 2 * 2   # norm, eigenvalue, P, sign
    assert rep.literal.value == pytest.approx(theory.event_threshold(GAINS, EX.sigma, "printed"))
    # the reading with the root (all else literal) is our mu
    root = [r for r in rep.readings
            if dict(r.choice)["formula"] == "with the square root of (2.8)" and len(r.departures(rep.axes)) == 1]
    assert len(root) == 1 and root[0].value == pytest.approx(MU)
    # the Lyapunov P of (2.14) with the LQR weight Q: as a direct computation
    lyap = [r for r in rep.readings if r.departures(rep.axes) == (("P", "Lyapunov (2.14) with the LQR weight Q"),)]
    P_q = theory.lti_iss_gains(EX.A, EX.B, LQR.K, dlyap(ACL, EX.Q), EX.Q)
    assert lyap[0].value == pytest.approx(theory.event_threshold(P_q, EX.sigma, "printed"), rel=1e-9)
    assert not rep.hits
    v = rep.verdict()
    assert v.status == "differs" and "no reading reproduces 0.2934" in v.evidence
    # the flipped gain makes A + BK unstable: (2.14) has no solution, counted as failed
    assert rep.failed and all(dict(r.choice)["sign"].startswith("flipped") for r in rep.failed)


def test_the_pair_that_reproduces_mu_is_in_the_grid():
    """Issue 22: R = 0.01 I (ones read as identity) with the largest eigenvalue of Q~ gives 0.2934."""
    rep = rd.explore_mu(MU_PRINTED)
    best = rep.best
    assert best.departures(rep.axes) == (("data", "R: ones read as identity"), ("eigenvalue", "max of Q~ (2.42)"))
    assert round(best.value, 4) == 0.2934
    pairs = {r.departures: r for r in rep.by_departures}[2]
    assert pairs.hits == 1 and pairs.chance < rep.chance
    assert rep.verdict().status == ("reading-dependent" if rep.chance < rep.chance_threshold else "differs")


def test_failure_causes_counts_without_numbers():
    rep = rd.explore_mu(MU_PRINTED, data={"as printed": rd.printed_data()})
    causes = rd.failure_causes(rep)
    assert sum(n for _, n in causes) <= len(rep.failed)
    assert all("#" in c or not any(ch.isdigit() for ch in c) for c, _ in causes)


# ---------------------------------------------------------------- the pattern


def test_pattern_judgement():
    assert rd.Pattern((3, 3, 3), False).every(3)
    assert not rd.Pattern((3,), False).every(3)            # one gap is not periodic
    assert not rd.Pattern((1, 3, 3), False).every(3)
    assert not rd.Pattern((3, 3, 3), True).every(3)         # a diverging run never matches
    assert str(rd.Pattern((3, 3), False)) == "every 3 (2 gaps)"
    assert str(rd.Pattern((), True)) == "no update after k = 0, diverges"
    assert str(rd.Pattern((3, 1) * 4, False)) == "3,1,3,1,3,1,..."


def test_pattern_of_marks_divergence():
    ok = simulate(EX.step, state_feedback(LQR.K), RelativeErrorTrigger(MU), EX.x0, 30)
    held = simulate(EX.step, state_feedback(LQR.K), RelativeErrorTrigger(1.5), EX.x0, 30)
    assert rd.pattern_of(ok) == rd.Pattern((1,) * 29, False)
    assert held.n_evaluations == 1 and rd.pattern_of(held) == rd.Pattern((), True)


def test_explore_pattern_literal_updates_every_step():
    rep = rd.explore_pattern(MU_PRINTED, steps=30, data={"as printed": rd.printed_data()})
    assert rep.literal.value == rd.Pattern((1,) * 29, False)
    assert len(rep.readings) == 3 * 2 * 2
    assert dict(rep.literal.choice)["mu"] == "printed 0.2934"
    assert rep.verdict().status == "qualitative-mismatch"
    assert rep.chance == pytest.approx(0.1 * rep.n_distinct)


# ---------------------------------------------------------------- Propositions 1 and 2


@pytest.mark.parametrize("which", ["event", "self"])
def test_hypothesis_not_met_on_the_printed_data(which):
    rep = rd.explore_hypothesis(MU_PRINTED, which, data={"as printed": rd.printed_data()})
    assert rep.literal.value.sup_ratio == float("inf")       # A + BK is singular
    assert not rep.literal.hit and not rep.hits
    v = rd.hypothesis_verdict(rep, "evidence", conclusion_holds=False)
    assert v.status == "hypothesis-not-met"
    assert "No reading meets it" in v.evidence and v.reading["tried"] == 3


def test_hypothesis_verdict_judges_the_conclusion_when_met():
    # the slow loop of tests/test_theory.py: a mu above the supremum meets the hypothesis
    A, B = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.005], [0.1]])
    K = dlqr(A, B, np.eye(2), np.eye(1)).K
    _, hi = theory.first_step_error_ratio_range(A, B, K)
    d = rd.PrintedData(A, B, np.eye(2), np.eye(1), 0.5, np.array([1.0, 0.0]))
    rep = rd.explore_hypothesis(1.01 * hi, data={"slow": d})
    assert rep.literal.hit and repr(rep.literal.value) == "Hypothesis(met=True)"
    assert rd.hypothesis_verdict(rep, "ev", conclusion_holds=True).status == "qualitative-match"
    assert rd.hypothesis_verdict(rep, "ev", conclusion_holds=False).status == "qualitative-mismatch"


# ---------------------------------------------------------------- the sweep


def test_sweep_marks_diverging_runs():
    # the defect fixed: a threshold never reached again holds u = K x(0), the unstable plant
    # diverges, and that is not a long inter-event time
    sweep = rd.threshold_sweep([0.3, 1.1, 1.5], steps=60)
    np.testing.assert_array_equal(sweep.diverged, [False, False, True])
    assert sweep.mean_inter_event[2] == 60.0 and np.isnan(sweep.converging_mean[2])
    assert sweep.mean_inter_event[0] == 1.0 and sweep.mean_inter_event[1] == 2.0
    assert sweep.first_mu_reaching(3) is None            # it used to be 1.3, a diverging run
    assert sweep.first_mu_reaching(2) == 1.1
    assert sweep.final_norms[2] > np.linalg.norm(EX.x0)
