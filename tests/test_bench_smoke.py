"""Smoke test of the benchmark runner (benchmarks/run.py --quick): the JSON schema, not the timings."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
MODULES = ("run", "_common", "linear_mpc", "nmpc_solvers", "scaling")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """Run the runner once, in this process (the imports are shared), on the quick config."""
    out = tmp_path_factory.mktemp("bench")
    saved_path = list(sys.path)
    saved = {m: sys.modules.pop(m) for m in MODULES if m in sys.modules}
    sys.path.insert(0, str(BENCH))
    try:
        import run

        paths = run.main(["--quick", "--no-peers", "--out", str(out)])
    finally:  # leave no benchmark module importable by name behind
        sys.path[:] = saved_path
        for m in MODULES:
            sys.modules.pop(m, None)
        sys.modules.update(saved)
    return out, paths


def figures(obj):
    """Every ``{"median", "min", "max", "values"}`` dict inside ``obj``."""
    if isinstance(obj, dict):
        if "median" in obj and "values" in obj:
            yield obj
        else:
            for v in obj.values():
                yield from figures(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from figures(v)


def test_one_file_per_benchmark(written):
    out, paths = written
    assert sorted(p.name for p in paths) == ["linear_mpc.json", "nmpc_solvers.json", "scaling.json"]
    assert all(p.parent == out and p.is_file() for p in paths)


@pytest.mark.parametrize("name", ["linear_mpc", "nmpc_solvers", "scaling"])
def test_schema(written, name):
    out, _ = written
    data = json.loads((out / f"{name}.json").read_text())
    assert data["schema"] == 1 and data["name"] == name and data["description"]
    meta = data["meta"]
    assert set(meta) >= {"date_utc", "git_commit", "git_dirty", "machine", "packages", "note"}
    assert set(meta["machine"]) >= {"platform", "python", "cpu_count", "cpu_model"}
    assert isinstance(meta["machine"]["cpu_count"], int) and meta["machine"]["cpu_model"]
    assert set(meta["packages"]) >= {"etmpc", "numpy", "casadi", "cvxpy", "osqp", "daqp", "control"}
    assert "noisy" in meta["note"] or "indicative" in meta["note"]
    assert data["config"]["quick"] is True and data["config"]["repeats"] >= 2
    assert data["runtime_seconds"] >= 0
    found = list(figures(data["results"]))
    assert found, "no figure in the results"
    for f in found:
        assert set(f) == {"median", "min", "max", "values"}
        if f["values"]:
            assert f["min"] <= f["median"] <= f["max"]
    assert data["tables"]
    for t in data["tables"]:
        assert t["title"] and t["columns"] and t["rows"]
        assert all(len(row) == len(t["columns"]) for row in t["rows"])
        assert all(v is None or isinstance(v, (str, int, float)) for row in t["rows"] for v in row)


def test_the_figures_each_benchmark_promises(written):
    out, _ = written
    lin = json.loads((out / "linear_mpc.json").read_text())["results"]
    for problem in lin:
        cases = set(problem["figures"]["seconds_per_solve"])
        assert {"cvxpy (LinearMPC)", "fast path OSQP", "bare OSQP"} <= cases
        assert "overhead_fast_osqp_over_bare_osqp" in problem["figures"]
        if "bare DAQP" in cases:
            assert "overhead_fast_daqp_over_bare_daqp" in problem["figures"] and "fast path DAQP" in cases
    nmpc = json.loads((out / "nmpc_solvers.json").read_text())["results"]
    for problem in nmpc:
        f = problem["figures"]
        assert "bare ipopt" in f["seconds_per_solve"] and "ipopt" in f["overhead_etmpc_over_bare"]
        assert "auto" in f["overhead_etmpc_over_bare"]   # against bare sqpmethod, auto's first solver
        assert f["default_over_fastest_bare"]["etmpc auto"]["median"] > 0   # the default setting
        d = problem["default_setting"]
        assert d["case"] == "etmpc auto"
        assert set(d["fastest_bare_per_repeat"]) <= {"bare ipopt", "bare sqpmethod", "bare fatrop"}
    scaling = json.loads((out / "scaling.json").read_text())["results"]
    assert set(scaling) == {"horizon", "agents", "failures_all_repeats"}
    for key in ("horizon", "agents"):
        for r in scaling[key].values():
            assert len(r["sizes"]) >= 2 and set(r["exponent"]) == {"median", "min", "max", "values"}
