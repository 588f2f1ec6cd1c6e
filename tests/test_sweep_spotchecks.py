"""Every sweep file of book/results/sweeps: up to date with the code, and a seeded spot check bit for bit.

For each ``<name>.json`` (written by ``make sweeps``): :func:`etmpc.examples.sweeps.load_sweep` must accept it
(the etmpc source, the sweep's code, the grid and the seeds are those of now), and
:func:`~etmpc.examples.sweeps.spot_check` runs the headline point's first seed and 3 seeded random
(grid point, seed) pairs again in this process and compares them with the file bit for bit.
"""

from pathlib import Path

import pytest

from etmpc.examples.sweeps import SWEEPS, load_sweep, spot_check

SWEEPS_DIR = Path(__file__).resolve().parents[1] / "book" / "results" / "sweeps"
FILES = sorted(p for p in SWEEPS_DIR.glob("*.json") if not p.name.startswith("_")) if SWEEPS_DIR.is_dir() else []


def test_every_file_is_a_registered_sweep():
    unknown = [p.name for p in FILES if p.stem not in SWEEPS]
    assert not unknown, (f"{unknown} in {SWEEPS_DIR} are not in etmpc.examples.sweeps.SWEEPS: "
                         f"delete them or register them")


@pytest.mark.skipif(not FILES, reason=f"no sweep file in {SWEEPS_DIR} yet: `make sweeps` writes them")
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_spot_check(path):
    artifact = load_sweep(path.stem, SWEEPS_DIR)    # raises StaleSweepError, naming `make sweeps`, if out of date
    report = spot_check(path.stem, n=3, seed=0, folder=SWEEPS_DIR)
    assert len(report.checks) == min(4, len(artifact.records))
    assert report.ok, report.text()


def test_every_registered_sweep_has_a_file():
    if not FILES:
        pytest.skip(f"no sweep file in {SWEEPS_DIR} yet: `make sweeps` writes them")
    missing = [name for name in SWEEPS if not (SWEEPS_DIR / f"{name}.json").is_file()]
    assert not missing, f"no file for the sweep(s) {missing}: run `make sweeps` (book/_tools/make_sweeps.py --only ...)"
