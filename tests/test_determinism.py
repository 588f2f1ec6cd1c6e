"""Same bytes wherever a run ran: the thread pinning of etmpc._determinism, and real
closed loops that give bit-identical metrics in this process, in joblib workers and on a
dask LocalCluster (issue 21: the assignment of runs to processes must not matter)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from etmpc._determinism import THREAD_VARIABLES, pin_threads, pinned_threads, thread_info
from etmpc.analysis import run_seeds


def _worker_threads(_seed: int) -> dict:
    """What a worker process computes with (module level: it travels to joblib and dask workers)."""
    import etmpc  # noqa: F401 - importing etmpc pins the threads
    from etmpc._determinism import thread_info

    return {"threads": max(d["num_threads"] for d in thread_info()),
            "omp": float(os.environ.get("OMP_NUM_THREADS", "nan"))}


def test_import_pins_every_blas_to_one_thread():
    assert pinned_threads() == 1
    assert all(os.environ[v] == "1" for v in THREAD_VARIABLES)
    info = thread_info()
    assert info, "no BLAS library found by threadpoolctl"
    assert all(d["num_threads"] == 1 for d in info), info


def test_workers_compute_with_the_same_thread_count():
    s = run_seeds(_worker_threads, [0, 1, 2], n_jobs=2)
    assert all(r.ok for r in s.runs), s.failure_text()
    assert {r.metrics["threads"] for r in s.runs} == {1}
    assert {r.metrics["omp"] for r in s.runs} == {1.0}


def test_bad_thread_setting_names_the_variable():
    code = "import etmpc"
    env = dict(os.environ, ETMPC_THREADS="two")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0
    assert "ETMPC_THREADS" in out.stderr and "positive integer" in out.stderr
    with pytest.raises(ValueError, match="positive integer"):
        pin_threads(0)


def test_etmpc_threads_overrides_the_default():
    code = ("import etmpc; from etmpc._determinism import thread_info; "
            "print(max(d['num_threads'] for d in thread_info()))")
    env = dict(os.environ, ETMPC_THREADS="2")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "2"
    pin_threads()   # this process keeps its default
    assert max(d["num_threads"] for d in thread_info()) == 1


def _bytes(summary) -> str:
    """The runs as the JSON the book writes (floats as repr: exact)."""
    rows = [{"seed": r.seed, "failure": r.failure,
             "metrics": {k: (float(v) if isinstance(v, (float, np.floating)) else v)
                         for k, v in sorted(r.metrics.items())}} for r in summary.runs]
    return json.dumps(rows, sort_keys=True)


def _ca_two_schemes(seed: int) -> dict:
    """Chapter 6's Chen-Allgower NMPC (CasADi), two schemes, one seed."""
    from etmpc.examples.chen_allgower import ca_all_metrics

    return ca_all_metrics(seed, schemes=("time-triggered", "(6.19) derived"))


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    try:
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=None, silence_logs=40)
    except Exception as exc:  # noqa: BLE001 - no cluster on this machine: the test says why it skipped
        pytest.skip(f"a dask LocalCluster could not start: {exc}")
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.mark.parametrize("run", [_ca_two_schemes], ids=["chen-allgower-casadi"])
def test_closed_loops_are_bit_identical_across_processes(run, dask_client):
    from etmpc.analysis import run_sweep

    seeds = [0, 1, 2]
    serial = _bytes(run_seeds(run, seeds, n_jobs=1))
    assert _bytes(run_seeds(run, seeds, n_jobs=2)) == serial

    def as_table(**kw):
        return run_sweep(_Grid(run), {"one": [0]}, seeds, progress=False, **kw)

    joblib_t = as_table(backend="joblib", n_jobs=2)
    dask_t = as_table(client=dask_client)
    serial_t = as_table(backend="serial")
    assert serial_t.to_json(double_precision=15) == joblib_t.to_json(double_precision=15)
    assert serial_t.to_json(double_precision=15) == dask_t.to_json(double_precision=15)
    # exact: every float, bit for bit
    for col in serial_t.columns:
        if serial_t[col].dtype.kind == "f":
            a, b, c = (t[col].to_numpy() for t in (serial_t, joblib_t, dask_t))
            assert np.array_equal(a, b, equal_nan=True) and np.array_equal(a, c, equal_nan=True), col


class _Grid:
    """``run(seed)`` as ``run(one=..., seed=...)`` for run_sweep (picklable)."""

    def __init__(self, run):
        self.run = run

    def __call__(self, *, one: int, seed: int) -> dict:
        return self.run(seed)

