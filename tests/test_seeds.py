"""Tests of etmpc.analysis.seeds: perturbed results over seeds, failures counted."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import SolveError, run_seeds


def _run(seed):
    if seed == 3:
        raise SolveError("infeasible", status="infeasible")
    rng = np.random.default_rng(seed)
    return {"solves": int(rng.integers(5, 10)), "ratio": 1.0 + 0.01 * seed}


def test_statistics_and_failures_sequential():
    s = run_seeds(_run, 6, n_jobs=1)
    assert s.seeds == (0, 1, 2, 3, 4, 5)
    assert s.n_failed == 1 and "SolveError (infeasible) (seeds 3)" in s.failure_text()
    med, lo, hi = s.stat("ratio")
    assert (lo, hi) == (1.0, 1.05) and med == pytest.approx(1.02)
    assert s.values("ratio").size == 5                      # the failed seed is not in the statistics
    assert "ratio: " in s.to_text() and "1 of 6 seeds failed" in s.to_text()


def test_parallel_equals_sequential():
    a = run_seeds(_run, 8, n_jobs=1)
    b = run_seeds(_run, 8, n_jobs=2)
    assert a == b


def test_failed_if_flags_a_returned_run():
    s = run_seeds(lambda k: {"g_min": -0.1 if k == 2 else 0.2}, 4, n_jobs=1,
                  failed_if=lambda m: "left X" if m["g_min"] < 0 else None)
    assert s.failure_text() == "1 of 4 seeds failed: left X (seeds 2)"


def test_progress_is_quiet_unless_asked(capsys, monkeypatch):
    monkeypatch.delenv("ETMPC_PROGRESS", raising=False)
    run_seeds(lambda k: {"x": k}, 3, n_jobs=1)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("ETMPC_PROGRESS", "1")
    run_seeds(lambda k: {"x": k}, 3, n_jobs=1)
    assert "seeds" in capsys.readouterr().err


def test_bad_arguments():
    with pytest.raises(TypeError, match="run"):
        run_seeds(3, 2)
    with pytest.raises(ValueError, match="distinct"):
        run_seeds(_run, [1, 1])
    with pytest.raises(ValueError, match="seeds"):
        run_seeds(_run, 0)
    with pytest.raises(ValueError, match="empty"):
        run_seeds(_run, [])
