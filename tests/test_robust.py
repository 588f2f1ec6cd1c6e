"""robust_verdict (issue 22): verdicts over the declared choices, seeds and failures."""

from __future__ import annotations

import pytest

from etmpc.analysis.robust import Choice, robust_verdict, choices_table
from etmpc.errors import SolveError

GAIN = Choice("gain", 1.0, "chosen", (0.5, 2.0), "the thesis gives none; a factor 2 either way")
HORIZON = Choice("horizon", 10, "chosen", (5, 20), "the thesis gives none; half and twice")
SIGMA = Choice("sigma", 0.98, "printed", (), "Section 2.6")


def test_a_verdict_that_holds_everywhere_holds():
    rv = robust_verdict(lambda seed, gain, horizon, sigma: True, [GAIN, HORIZON, SIGMA], seeds=range(3), n_joint=8)
    assert rv.status == "holds" and rv.fraction == 1.0 and rv.failed == 0
    assert rv.deciding is None


def test_a_verdict_that_fails_everywhere_fails():
    rv = robust_verdict(lambda seed, gain: False, [GAIN], seeds=[0], n_joint=4)
    assert rv.status == "fails" and rv.fraction == 0.0


def test_a_verdict_true_only_at_the_default_depends_on_the_deciding_choice():
    rv = robust_verdict(lambda seed, gain, horizon: gain == 1.0, [GAIN, HORIZON], seeds=range(2), n_joint=12)
    assert rv.status == "depends-on-choices" and 0 < rv.fraction < 1
    assert rv.deciding == "gain"
    eff = {e.name: e for e in rv.effects}
    assert eff["gain"].one_at_a_time == (1.0, 0.0, 0.0)
    assert eff["horizon"].one_at_a_time == (1.0, 1.0, 1.0)
    assert eff["gain"].main_effect == 1.0 and eff["horizon"].main_effect < 1.0
    assert "depends-on-choices" in rv.summary() and "gain" in rv.to_text()


def test_seeds_enter_the_fraction():
    rv = robust_verdict(lambda seed, gain: seed % 2 == 0, [GAIN], seeds=range(20), n_joint=0)
    assert rv.status == "depends-on-choices" and rv.fraction == 0.5 and rv.evaluated == 60


def test_run_failures_are_counted_and_bugs_raised():
    def holds(seed, gain):
        if gain == 2.0:
            raise SolveError("infeasible")
        return True
    rv = robust_verdict(holds, [GAIN], seeds=range(4), n_joint=0, morris_trajectories=0)
    assert rv.status == "holds" and rv.failed == 4 and rv.evaluated == 8
    assert all("SolveError" in f for f in rv.failures)
    with pytest.raises(NameError):
        robust_verdict(lambda seed, gain: undefined_name, [GAIN], seeds=[0])  # noqa: F821


def test_the_joint_sample_is_seeded():
    calls = []
    def holds(seed, gain, horizon):
        calls.append((gain, horizon))
        return gain * horizon < 15
    a = robust_verdict(holds, [GAIN, HORIZON], seeds=[0], n_joint=6, sample_seed=3)
    b = robust_verdict(holds, [GAIN, HORIZON], seeds=[0], n_joint=6, sample_seed=3)
    assert a == b


@pytest.mark.parametrize("kwargs, message", [
    (dict(name="gain", default=1.0, source="guessed", alternatives=(2.0,), why="w"), "source must be one of"),
    (dict(name="gain", default=1.0, source="chosen", alternatives=(), why="w"), "plausible alternatives"),
    (dict(name="gain", default=1.0, source="chosen", alternatives=(2.0,), why=" "), "say why"),
    (dict(name="sigma", default=0.98, source="printed", alternatives=(0.9,), why="2.6"), "no alternatives"),
    (dict(name="gain", default=1.0, source="chosen", alternatives=(1.0, 2.0), why="w"), "also listed"),
    (dict(name="a gain", default=1.0, source="chosen", alternatives=(2.0,), why="w"), "identifier"),
])
def test_a_choice_declares_its_source_and_alternatives(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Choice(**kwargs)


def test_bad_arguments_name_the_argument():
    with pytest.raises(ValueError, match="seeds"):
        robust_verdict(lambda seed, gain: True, [GAIN], seeds=[])
    with pytest.raises(ValueError, match="n_joint"):
        robust_verdict(lambda seed, gain: True, [GAIN], n_joint=-1)
    with pytest.raises(TypeError, match="must return a bool"):
        robust_verdict(lambda seed, gain: 1.0, [GAIN], seeds=[0])
    with pytest.raises(ValueError, match="distinct"):
        robust_verdict(lambda seed, gain: True, [GAIN, GAIN], seeds=[0])


def test_the_choices_table_lists_every_source():
    text = choices_table([GAIN, SIGMA])
    assert "chosen" in text and "printed" in text and "Section 2.6" in text


def test_the_morris_screen_ranks_the_deciding_choice_first():
    rv = robust_verdict(lambda seed, gain, horizon: gain == 1.0, [GAIN, HORIZON], seeds=[0], n_joint=0,
                        morris_trajectories=6, sample_seed=1)
    eff = {e.name: e for e in rv.effects}
    assert eff["gain"].morris_mu_star > 0 and eff["horizon"].morris_mu_star == 0
    assert "Morris" in rv.to_text()


def test_the_ledger_status_follows_the_fraction():
    from etmpc.ledger import robust_claim, status_of
    for f, status in ((lambda seed, gain: True, "qualitative-match"),
                      (lambda seed, gain: False, "qualitative-mismatch"),
                      (lambda seed, gain: gain > 0.7, "depends-on-choices")):
        v = robust_claim(robust_verdict(f, [GAIN], seeds=[0, 1], n_joint=4))
        assert v.status == status == status_of(v.check)
    with pytest.raises(TypeError, match="RobustVerdict"):
        robust_claim(0.5)
    with pytest.raises(ValueError, match="not a fraction"):
        status_of({"kind": "robust", "fraction": 1.5, "evaluated": 3, "failed": 0})


def test_a_design_evaluated_elsewhere_gives_the_same_verdict():
    """A sweep file supplies outcomes[point, seed]; the summary equals the live one."""
    from etmpc.analysis import robust_design, robust_verdict_from

    def holds(seed, gain, horizon):
        return gain * horizon < 15 or seed == 1
    live = robust_verdict(holds, [GAIN, HORIZON], seeds=[0, 1], n_joint=5, morris_trajectories=3, sample_seed=2)
    design = robust_design([GAIN, HORIZON], n_joint=5, morris_trajectories=3, sample_seed=2)
    table = {(p, s): holds(s, **design.values(p)) for p in range(len(design.points)) for s in (0, 1)}
    assert robust_verdict_from(design, [0, 1], table) == live
    assert design.points[0] == (0, 0) and len(set(design.points)) == len(design.points)
    with pytest.raises(ValueError, match="does not match the design"):
        robust_verdict_from(design, [0, 1, 2], table)
    with pytest.raises(IndexError, match="point"):
        design.values(len(design.points))


def test_a_robust_sweep_declares_its_point_count():
    from etmpc.analysis import robust_sweep_spec
    from etmpc.examples.sweeps_ch01 import ch01_alg2_run

    spec = robust_sweep_spec("demo_points", ch01_alg2_run, 3, seeds=2, metrics=("holds",), page="p")
    assert spec.grid == (("point", (0, 1, 2)),) and spec.headline == {"point": 0}
    with pytest.raises(ValueError, match="n_points"):
        robust_sweep_spec("demo_points", ch01_alg2_run, 0, seeds=2, metrics=("holds",), page="p")


def test_tied_choices_are_named_together_not_one_of_them():
    """When two choices decide the verdict only jointly, with the same effects, the summary names both
    (issue 24, Chapter 9: 'deciding choice: K_F' where K_F and T_force tie)."""
    a = Choice("a", 0, "chosen", (1,), "either")
    b = Choice("b", 0, "chosen", (1,), "either")
    rv = robust_verdict(lambda seed, a, b: bool(a and b), [a, b], seeds=[0], n_joint=8, morris_trajectories=4)
    assert rv.status == "depends-on-choices"
    assert rv.deciding_choices == ("a", "b")
    assert "no single deciding choice (tied: a, b)" in rv.summary()
    single = robust_verdict(lambda seed, gain, horizon: gain == 1.0, [GAIN, HORIZON], seeds=[0], n_joint=12)
    assert single.deciding_choices == ("gain",) and "deciding choice: gain" in single.summary()
