"""The sweeps of Chapters 5 and 6 (etmpc.examples.sweeps_ch05, sweeps_ch06): registered, runs that name their
bad arguments, and declared metrics that are those the runs return."""

import pytest

from etmpc.examples import sweeps_ch05, sweeps_ch06
from etmpc.examples.sweeps import SWEEPS


@pytest.mark.parametrize("name", ["ch05_seeds", "ch05_gamma_sigma", "ch06_schemes"])
def test_registered(name):
    spec = SWEEPS[name]
    assert spec.page.startswith("book/ch0")
    assert spec.metrics


def test_grids_are_those_of_the_pages():
    assert SWEEPS["ch05_gamma_sigma"].grid_dict == {"gamma": [0.003, 0.01, 0.03, 0.1]}
    assert SWEEPS["ch05_gamma_sigma"].seeds == tuple(range(20))
    assert SWEEPS["ch05_seeds"].seeds == tuple(range(20))
    assert SWEEPS["ch06_schemes"].grid_dict == {"scheme": list(sweeps_ch06.CH06_SCHEMES)}
    assert SWEEPS["ch06_schemes"].seeds == tuple(range(20))


def test_bad_case_and_scheme_are_named():
    with pytest.raises(ValueError, match="case must be"):
        sweeps_ch05.ch05_seed_run("Section 5.6", 0)
    with pytest.raises(ValueError, match="scheme must be one of"):
        sweeps_ch06.ch06_scheme_run("every step", 0)
    with pytest.raises(ValueError, match="must not be empty"):
        sweeps_ch05.gamma_sigma_summaries((), (0.5,), 1)


def test_left_X_margin():
    assert sweeps_ch06.left_X_margin({"margin": -1e-9}) == "left X"
    assert sweeps_ch06.left_X_margin({"margin": 0.0}) is None


def test_ch06_run_is_the_scheme_of_ca_all_metrics():
    from etmpc.examples.chen_allgower import ca_all_metrics

    got = sweeps_ch06.ch06_scheme_run("(6.19) derived", 1)
    both = ca_all_metrics(1, schemes=("(6.19) derived",))
    assert tuple(got) == SWEEPS["ch06_schemes"].metrics
    assert got == {k.split("|", 1)[1]: v for k, v in both.items()}


def test_ch05_run_does_not_depend_on_the_runs_before():
    # the examples of etmpc.examples.aperiodic are cached with their MPC's warm start: a run after another one in
    # the same worker must still give the bits of a run in a fresh process (what the spot checks compare)
    first = sweeps_ch05.ch05_gamma_run(0.01, 4)
    sweeps_ch05.ch05_gamma_run(0.01, 3)
    again = sweeps_ch05.ch05_gamma_run(0.01, 4)
    assert tuple(first) == SWEEPS["ch05_gamma_sigma"].metrics
    assert {k: v.hex() for k, v in again.items()} == {k: v.hex() for k, v in first.items()}
