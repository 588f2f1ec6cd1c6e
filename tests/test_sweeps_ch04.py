"""Chapter 4's sweeps (etmpc.examples.sweeps_ch04): registered, and the readings read from the file or run live."""

import pytest

from etmpc.examples import sweeps_ch04
from etmpc.examples.sweeps import SWEEPS, load_sweep
from etmpc.examples.sweeps_ch08 import readings_from_sweep

CONFIGS = [dict(bound=b, target_offset=o) for b in ("lipschitz", "exact") for o in (20.0, 0.0, 40.0)]


def test_registered():
    assert {"ch04_readings", "ch04_savings"} <= set(SWEEPS)
    assert SWEEPS["ch04_readings"].n_runs == 6 and SWEEPS["ch04_savings"].seeds == tuple(range(20))


def test_reading_run_refuses_another_seed():
    with pytest.raises(ValueError, match="seed must be 0"):
        sweeps_ch04.ch04_reading_run("exact", 20.0, seed=2)


def test_savings_run_refuses_another_case():
    with pytest.raises(ValueError, match="case must be 'perturbed'"):
        sweeps_ch04.ch04_savings_run("chosen", seed=0)


def test_readings_of_the_page_come_from_the_file():
    got = sweeps_ch04.ch04_readings(CONFIGS)
    records = {tuple(sorted(r["params"].items())): r["metrics"] for r in load_sweep("ch04_readings").records}
    assert got == records and list(got) == [tuple(sorted(c.items())) for c in CONFIGS]


def test_other_readings_run_live():
    out = readings_from_sweep(SWEEPS["ch04_readings"], CONFIGS[:2], lambda c: {"live": len(c)})
    assert out == {"live": 2}
