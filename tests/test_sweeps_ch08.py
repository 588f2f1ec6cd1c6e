"""Chapter 8's sweeps (etmpc.examples.sweeps_ch08): registered, and the readings read from the file or run live."""

import pytest

from etmpc.examples import sweeps_ch08
from etmpc.examples.sweeps import SWEEPS, load_sweep

CONFIGS = [dict(coupling=c, omega_bar=w, graph=g) for c in sweeps_ch08.CH08_COUPLINGS
           for w in sweeps_ch08.CH08_OMEGA_BARS for g in sweeps_ch08.CH08_GRAPHS]


def test_registered():
    assert {"ch08_readings", "ch08_savings"} <= set(SWEEPS)
    assert SWEEPS["ch08_readings"].n_runs == 12 and SWEEPS["ch08_savings"].seeds == tuple(range(20))


def test_reading_run_refuses_another_seed():
    with pytest.raises(ValueError, match="seed must be 0"):
        sweeps_ch08.ch08_reading_run("absolute", 0.1, "complete", seed=1)


def test_savings_run_refuses_another_case():
    with pytest.raises(ValueError, match="case must be 'perturbed'"):
        sweeps_ch08.ch08_savings_run("literal", seed=0)


def test_readings_of_the_page_come_from_the_file():
    def live(configs):
        raise AssertionError("the registered readings must be read from the file")

    got = sweeps_ch08.readings_from_sweep(SWEEPS["ch08_readings"], list(reversed(CONFIGS)), live)
    records = {tuple(sorted(r["params"].items())): r["metrics"] for r in load_sweep("ch08_readings").records}
    assert list(got) == [tuple(sorted(c.items())) for c in reversed(CONFIGS)]
    assert got == records


def test_other_readings_run_live():
    calls = []
    other = CONFIGS[:3]
    out = sweeps_ch08.readings_from_sweep(SWEEPS["ch08_readings"], other, lambda c: calls.append(c) or {"live": True})
    assert out == {"live": True} and calls == [other]
    assert sweeps_ch08.readings_from_sweep(SWEEPS["ch08_readings"], CONFIGS + [CONFIGS[0]], lambda c: "live") == "live"
