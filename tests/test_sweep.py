"""Tests of etmpc.analysis.sweep: grids over seeds, the same table on every backend."""

from __future__ import annotations

import ast
from pathlib import Path

import distributed
import numpy as np
import pandas as pd
import pytest

from etmpc import QPLinearMPC, RelativeErrorTrigger, SolveError, run_seeds, simulate, uniform_ball
from etmpc.analysis.sweep import run_sweep, summarise_sweep, sweep_failure_text

# ------------------------------------------------------------ runs (importable by workers)

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q, R = np.eye(2), np.eye(1)


def closed_loop(sigma, N, gamma, seed):
    """A real etmpc loop: the double integrator under QPLinearMPC and the event rule (2.16),
    perturbed by a disturbance of bound ``gamma`` drawn from ``seed``."""
    mpc = QPLinearMPC(A, B, Q, R, N, u_bounds=([-1.0], [1.0]))
    r = simulate(mpc.step, mpc.controller(), RelativeErrorTrigger(sigma), [1.0, -0.5], 30,
                 disturbance=uniform_ball(gamma, 2), seed=seed)
    return {"solves": r.n_evaluations, "cost": r.stage_cost(Q, R),
            "final": float(np.linalg.norm(r.x[-1]))}


LOOP_GRID = {"sigma": [0.1, 0.4], "N": [5, 10], "gamma": [0.01]}


def analytic(a, b, seed):
    """Cheap, seeded, and failing at one point (as a solver would)."""
    if a == 2 and seed == 1:
        raise SolveError("no solution", status="infeasible")
    rng = np.random.default_rng(seed)
    return {"y": a * b + float(rng.normal()), "n": a + seed}


ANALYTIC_GRID = {"a": [1, 2, 3], "b": [0.5, -1.0]}


def big_n(m):
    return "n too big" if m["n"] >= 5 else None


# ------------------------------------------------------------------------ the cluster


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes; the client is not the default one."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as lc:
        with distributed.Client(lc, set_as_default=False) as client:
            yield client


# ---------------------------------------------------------------- backends agree


def test_closed_loop_sweep_identical_on_every_backend(cluster):
    serial = run_sweep(closed_loop, LOOP_GRID, seeds=3, backend="serial")
    joblib_ = run_sweep(closed_loop, LOOP_GRID, seeds=3, n_jobs=2)
    on_client = run_sweep(closed_loop, LOOP_GRID, seeds=3, client=cluster)
    on_address = run_sweep(closed_loop, LOOP_GRID, seeds=3, address=cluster.scheduler.address)
    assert list(serial.columns) == ["sigma", "N", "gamma", "seed", "solves", "cost", "final", "failure"]
    assert len(serial) == 2 * 2 * 1 * 3 and (serial["failure"] == "").all()
    for other in (joblib_, on_client, on_address):
        pd.testing.assert_frame_equal(other, serial, check_exact=True)
        assert other.equals(serial)
    # a sanity check: the loops ran, and the grid point changes the result
    assert (serial["solves"] <= 30).all() and serial["solves"].nunique() > 1


def test_failures_are_rows_on_every_backend(cluster, capsys, monkeypatch):
    monkeypatch.delenv("ETMPC_PROGRESS", raising=False)
    kw = dict(seeds=[0, 1, 2], failed_if=big_n)
    serial = run_sweep(analytic, ANALYTIC_GRID, **kw, backend="serial")
    assert capsys.readouterr().err == ""                           # no bar unless asked
    for backend in ({"backend": "joblib", "n_jobs": 2}, {"client": cluster}):
        other = run_sweep(analytic, ANALYTIC_GRID, **kw, **backend, progress=True)
        assert "sweep" in capsys.readouterr().err                   # the bar of that backend
        pd.testing.assert_frame_equal(other, serial, check_exact=True)
    assert sweep_failure_text(serial).startswith("4 of 18 runs failed")


def pick(value, k, seed):
    return {"got": repr(value[k]) if isinstance(value, tuple) else repr(value), "twice": 2 * seed}


def test_any_parameter_value_travels_to_the_cluster(cluster):
    # a tuple whose first item is callable is a task in a dask graph: it must stay a value
    grid = {"value": [(abs, -1), (3, 4), "text", None], "k": [0, 1]}
    serial = run_sweep(pick, grid, seeds=1, backend="serial")
    assert serial.loc[0, "value"] == (abs, -1) and serial.loc[0, "got"] == "<built-in function abs>"
    assert list(serial["got"][1:]) == ["-1", "3", "4", "'text'", "'text'", "None", "None"]
    pd.testing.assert_frame_equal(run_sweep(pick, grid, seeds=1, client=cluster), serial, check_exact=True)


# ----------------------------------------------------------------- the table itself


def test_table_layout_order_and_seeds():
    df = run_sweep(analytic, ANALYTIC_GRID, seeds=2, first_seed=4, backend="serial")
    assert list(df.columns) == ["a", "b", "seed", "y", "n", "failure"]
    # grid point major (last parameter fastest), seed minor
    assert list(zip(df["a"], df["b"], df["seed"])) == [
        (a, b, s) for a in (1, 2, 3) for b in (0.5, -1.0) for s in (4, 5)]
    # common random numbers: every grid point sees the same draws of a seed
    noise = df["y"] - df["a"] * df["b"]
    assert np.allclose(noise[df["seed"] == 4], noise.iloc[0])
    assert df.index.equals(pd.RangeIndex(len(df)))


def test_failures_counted_and_shown_never_dropped():
    df = run_sweep(analytic, ANALYTIC_GRID, seeds=3, backend="serial", failed_if=big_n)
    assert len(df) == 3 * 2 * 3                                   # every run has its row
    raised = df[df["failure"] == "SolveError (infeasible): no solution"]   # class, status, message
    assert list(zip(raised["a"], raised["b"], raised["seed"])) == [(2, 0.5, 1), (2, -1.0, 1)]
    assert raised[["y", "n"]].isna().all().all()                  # a run that raised has no metrics
    flagged = df[df["failure"] == "n too big"]
    assert (flagged["n"] >= 5).all() and len(flagged) == 2        # flagged runs keep their metrics
    text = sweep_failure_text(df)
    assert text.startswith("4 of 18 runs failed: ")
    assert "SolveError (infeasible): no solution (a=2, b=0.5, seed 1; a=2, b=-1.0, seed 1)" in text
    assert "n too big (a=3, b=0.5, seed 2; a=3, b=-1.0, seed 2)" in text
    s = summarise_sweep(df)
    assert list(s["runs"]) == [3] * 6 and list(s["failed"]) == [0, 0, 1, 1, 1, 1]
    row = s[(s["a"] == 3) & (s["b"] == 0.5)].iloc[0]
    assert (row["n min"], row["n median"], row["n max"]) == (3.0, 3.5, 4.0)  # seed 2 left out


def test_a_point_whose_runs_all_fail_has_nan_statistics():
    df = run_sweep(analytic, {"a": [1, 2], "b": [1.0]}, seeds=[1], backend="serial")
    assert sweep_failure_text(df) == "1 of 2 runs failed: SolveError (infeasible): no solution (a=2, b=1.0, seed 1)"
    s = summarise_sweep(df, spec=".3g")
    assert list(s["failed"]) == [0, 1] and s.loc[1, "y"] == "nan [nan, nan]"
    assert np.isnan(summarise_sweep(df).loc[1, "n median"])


def test_empty_grid_is_run_seeds_as_a_table():
    def run(seed):
        return analytic(2, 1.0, seed)

    df = run_sweep(run, {}, seeds=5, backend="serial")
    assert list(df.columns) == ["seed", "y", "n", "failure"]
    seeds = run_seeds(run, 5, n_jobs=1)
    s = summarise_sweep(df)
    for m in ("y", "n"):
        assert tuple(s.loc[0, [f"{m} median", f"{m} min", f"{m} max"]]) == seeds.stat(m)
    assert summarise_sweep(df, spec=".3g").loc[0, "y"] == seeds.fmt("y")
    assert sweep_failure_text(df) == "1 of 5 runs failed: SolveError (infeasible): no solution (seed 1)"


def test_deterministic_and_seed_dependent():
    a = run_sweep(closed_loop, LOOP_GRID, seeds=2, backend="serial")
    b = run_sweep(closed_loop, LOOP_GRID, seeds=2, backend="serial")
    c = run_sweep(closed_loop, LOOP_GRID, seeds=2, first_seed=2, backend="serial")
    assert a.equals(b)
    assert not np.array_equal(a["cost"], c["cost"])


def test_summary_metrics_and_spec():
    df = run_sweep(analytic, ANALYTIC_GRID, seeds=3, backend="serial")
    s = summarise_sweep(df, ["n"], spec=".2g")
    assert list(s.columns) == ["a", "b", "runs", "failed", "n"]
    assert s.loc[0, "n"] == "2 [1, 3]"
    with pytest.raises(ValueError, match=r"\['z'\] are not metrics"):
        summarise_sweep(df, ["z"])
    with pytest.raises(ValueError, match="table of run_sweep"):
        summarise_sweep(df.drop(columns="failure"))
    with pytest.raises(TypeError, match="DataFrame"):
        sweep_failure_text({"seed": [0]})


def test_progress_is_quiet_unless_asked(capsys, monkeypatch):
    monkeypatch.delenv("ETMPC_PROGRESS", raising=False)
    run_sweep(analytic, {"a": [1], "b": [1.0]}, seeds=2, backend="serial")
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("ETMPC_PROGRESS", "1")
    run_sweep(analytic, {"a": [1], "b": [1.0]}, seeds=2, backend="serial", progress=False)
    assert "sweep" in capsys.readouterr().err
    monkeypatch.setenv("ETMPC_PROGRESS", "0")
    run_sweep(analytic, {"a": [1], "b": [1.0]}, seeds=2, backend="serial", progress=True)
    assert capsys.readouterr().err == ""


def test_pandas_joblib_and_dask_are_imported_lazily():
    """``import etmpc`` stays light: the sweep module imports them only inside the functions
    that run a sweep (a static check; a subprocess importing etmpc would cost seconds)."""
    import etmpc.analysis.sweep as sweep

    tree = ast.parse(Path(sweep.__file__).read_text())
    top = []
    for node in tree.body:  # module level only; `if TYPE_CHECKING:` blocks are annotations
        if isinstance(node, ast.Import):
            top += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            top.append(node.module)
    heavy = {"pandas", "joblib", "dask", "distributed", "tqdm"}
    assert not {name.split(".")[0] for name in top} & heavy, top


# ------------------------------------------------------------------------ bad input


@pytest.mark.parametrize("grid, exc, match", [
    ([("a", [1])], TypeError, "grid must be a mapping"),
    ({"a": []}, ValueError, r"grid\['a'\] is empty"),
    ({"a": 1}, TypeError, r"grid\['a'\] must be a sequence.*write \[1\]"),
    ({"a": "abc"}, TypeError, r"grid\['a'\] must be a sequence"),
    ({"a": {1, 2}}, TypeError, "has no order; use a list"),
    ({"a": [1, 1]}, ValueError, "repeated values"),
    ({"seed": [1]}, ValueError, "seeds=..."),
    ({"failure": [1]}, ValueError, "failure"),
    ({1: [1]}, TypeError, "parameter names"),
])
def test_bad_grid(grid, exc, match):
    with pytest.raises(exc, match=match):
        run_sweep(lambda seed, **kw: {}, grid, seeds=1, backend="serial")


def test_bad_arguments():
    grid = {"a": [1]}
    ok = lambda a, seed: {"y": a}  # noqa: E731
    with pytest.raises(TypeError, match="run must be callable"):
        run_sweep(3, grid)
    with pytest.raises(TypeError, match=r"run must accept every grid parameter.*run\(a=\.\.\., seed=\.\.\.\)"):
        run_sweep(lambda x, seed: {}, grid, seeds=1)
    with pytest.raises(ValueError, match="backend must be one of"):
        run_sweep(ok, grid, seeds=1, backend="ray")
    with pytest.raises(ValueError, match="address or client, not both"):
        run_sweep(ok, grid, seeds=1, address="tcp://127.0.0.1:1", client=object())
    with pytest.raises(TypeError, match="address must be a scheduler address str"):
        run_sweep(ok, grid, seeds=1, address=8786)
    with pytest.raises(ValueError, match=r"backend='joblib' runs on this machine.*drop address"):
        run_sweep(ok, grid, seeds=1, backend="joblib", address="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="n_jobs is for the joblib backend"):
        run_sweep(ok, grid, seeds=1, backend="dask", n_jobs=2)
    with pytest.raises(ValueError, match="backend='serial' runs in this process"):
        run_sweep(ok, grid, seeds=1, backend="serial", n_jobs=2)
    with pytest.raises(ValueError, match="n_jobs"):
        run_sweep(ok, grid, seeds=1, n_jobs=0)
    with pytest.raises(ValueError, match="distinct"):
        run_sweep(ok, grid, seeds=[1, 1])
    with pytest.raises(TypeError, match="failed_if must be callable"):
        run_sweep(ok, grid, seeds=1, failed_if="x")
    with pytest.raises(TypeError, match="client must be a distributed.Client"):
        run_sweep(ok, grid, seeds=1, client=object())
    with pytest.raises(ValueError, match="metrics named like columns.*'a'"):
        run_sweep(lambda a, seed: {"a": a}, grid, seeds=1, backend="serial")


def test_dask_backend_without_a_cluster_says_how(cluster):
    run = lambda a, seed: {"y": a + seed}  # noqa: E731 - travels by value
    # the fixture's client is not the default one, so there is none to fall back on
    with pytest.raises(ValueError, match="backend='dask' needs a cluster: pass client= or address="):
        run_sweep(run, {"a": [1]}, seeds=1, backend="dask")
    with distributed.Client(cluster.scheduler.address):                # now the default client
        on_default = run_sweep(run, {"a": [1, 2]}, seeds=2, backend="dask")
    assert on_default.equals(run_sweep(run, {"a": [1, 2]}, seeds=2, backend="serial"))


def test_every_perturbed_sweep_has_at_least_20_seeds():
    """A perturbed result comes over at least 20 seeds (the developers' guide); a sweep at one
    representative seed (the readings) is not a perturbed result."""
    from etmpc.examples.sweeps import SWEEPS
    not_perturbed = {   # seeds that are not disturbances, with the reason
        "ch02_thm2_choices": "sampling seeds of the constant estimates; the LTI runs are deterministic",
    }
    for name, spec in SWEEPS.items():
        if len(spec.seeds) > 1 and name not in not_perturbed:
            assert len(spec.seeds) >= 20, f"{name}: {len(spec.seeds)} seeds"
