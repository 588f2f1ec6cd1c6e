"""Sweeps as files (etmpc.analysis.artifacts) on a cheap synthetic sweep (etmpc.examples.sweeps._demo)."""

import json
import math

import pandas as pd
import pytest

from etmpc.analysis import artifacts
from etmpc.analysis.artifacts import (StaleSweepError, SweepArtifact, SweepSpec, check_sweep, compute_sweep,
                                      read_sweep, seed_summaries, write_artifact)
from etmpc.examples.sweeps import SWEEPS, _demo, ch07_scheme_run, left_X, load_sweep, spot_check

DEMO = SweepSpec("demo", _demo, {"a": [1, 3], "b": [0.5, -1.0]}, seeds=3, headline={"a": 1, "b": 0.5},
                 metrics=("norm", "count", "root"))


@pytest.fixture(scope="module")
def serial():
    return compute_sweep(DEMO, backend="serial")


def test_round_trip(serial, tmp_path):
    path = write_artifact(serial, tmp_path)
    assert path == tmp_path / "demo.json"
    back = read_sweep(DEMO, tmp_path)
    pd.testing.assert_frame_equal(back.table, serial.table)
    assert back.content == serial.content and back.volatile == serial.volatile
    assert path.read_bytes() == back.to_bytes()        # written deterministically: reading and writing again
    assert back.provenance["seeds"] == [0, 1, 2] and back.provenance["backend"] == "serial"
    assert "records" not in back.provenance


def test_failures_kept_with_their_messages(serial):
    table = serial.table
    failed = table[table["failure"] != ""]
    assert serial.n_failed == len(failed) == 7
    assert set(failed["failure"]) == {"nan metric 'root'", "SolveError (infeasible): demo: not solved at a = 3, seed 1"}
    # a failed run keeps its finite metrics only: no NaN is written
    rec = serial.records[3]
    assert rec["failure"] == "nan metric 'root'" and set(rec["metrics"]) == {"norm", "count"}


def test_floats_round_trip_exactly(serial, tmp_path):
    write_artifact(serial, tmp_path)
    text = (tmp_path / "demo.json").read_text()
    norm = serial.table["norm"].iloc[0]
    assert repr(float(norm)) in text
    assert json.loads(text)["content"]["records"][0]["metrics"]["norm"].hex() == float(norm).hex()


def test_nan_refused(tmp_path):
    art = SweepArtifact("demo", {"format": 1, "records": [{"metrics": {"x": math.nan}}]}, {})
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        write_artifact(art, tmp_path)
    assert not (tmp_path / "demo.json").exists()
    with pytest.raises(ValueError, match="NaN and infinities are not written"):
        artifacts._plain(float("inf"), "metric 'x'")


def test_nan_in_a_run_that_did_not_fail_is_refused():
    df = pd.DataFrame({"a": [1], "seed": [0], "x": [math.nan], "failure": [""]})
    with pytest.raises(ValueError, match="metric 'x'.*NaN"):
        artifacts._records(df, ["a"], ["x"])


def _edit(tmp_path, **changes):
    path = tmp_path / "demo.json"
    data = json.loads(path.read_text())
    data["content"].update(changes)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize("key, what", [("etmpc_source_sha256", "the etmpc source has changed"),
                                       ("sweep_code_sha256", "the sweep's code has changed")])
def test_hash_mismatch_fails(serial, tmp_path, key, what):
    write_artifact(serial, tmp_path)
    _edit(tmp_path, **{key: "0" * 64})
    with pytest.raises(StaleSweepError, match=rf"{what} \(sha256 000000000000\.\.\. in the file.*`make sweeps`"):
        read_sweep(DEMO, tmp_path)


def test_grid_or_seeds_other_than_the_spec_fail(serial, tmp_path):
    write_artifact(serial, tmp_path)
    other = SweepSpec("demo", _demo, {"a": [1, 3], "b": [0.5, -1.0]}, seeds=4, headline={"a": 1, "b": 0.5})
    with pytest.raises(StaleSweepError, match=r"the seeds differ \(file \[0, 1, 2\], spec \[0, 1, 2, 3\]\)"):
        read_sweep(other, tmp_path)
    other = SweepSpec("demo", _demo, {"a": [1, 2], "b": [0.5, -1.0]}, seeds=3, headline={"a": 1, "b": 0.5})
    with pytest.raises(StaleSweepError, match="the grid differs"):
        read_sweep(other, tmp_path)


def test_missing_file_names_make_sweeps(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"make sweeps.*--only demo"):
        read_sweep(DEMO, tmp_path)


def test_code_hash_covers_the_run_and_its_module():
    h = artifacts.sweep_code_hash(DEMO)
    assert len(h) == 64 and h == artifacts.sweep_code_hash(DEMO)
    other = SweepSpec("demo", ch07_scheme_run, {"scheme": ["time-triggered"]}, seeds=1,
                      headline={"scheme": "time-triggered"})
    assert artifacts.sweep_code_hash(other) != h


def test_source_hash_changes_with_a_file(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    h = artifacts.etmpc_source_hash(pkg)
    (pkg / "sub" / "b.py").write_text("y = 3\n")
    assert artifacts.etmpc_source_hash(pkg) != h
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    assert artifacts.etmpc_source_hash(pkg) == h


def test_spot_check_same_and_different(serial, tmp_path):
    write_artifact(serial, tmp_path)
    rep = check_sweep(DEMO, n=3, seed=0, folder=tmp_path)
    assert rep.ok and len(rep.checks) == 4, rep.text()
    assert rep.checks[0].params == {"a": 1, "b": 0.5} and rep.checks[0].seed == 0      # the headline first
    assert check_sweep(DEMO, n=3, seed=0, folder=tmp_path).checks == rep.checks           # seeded
    # one bit off in a checked run: found, and named
    path = tmp_path / "demo.json"
    data = json.loads(path.read_text())
    rec = data["content"]["records"][0]
    rec["metrics"]["norm"] = math.nextafter(rec["metrics"]["norm"], 1.0)
    path.write_text(json.dumps(data))
    bad = check_sweep(DEMO, n=0, folder=tmp_path)
    assert not bad.ok and len(bad.checks) == 1
    assert "norm = " in bad.text() and "in the file" in bad.text()


def test_spot_check_compares_failures(serial, tmp_path):
    write_artifact(serial, tmp_path)
    path = tmp_path / "demo.json"
    data = json.loads(path.read_text())
    for rec in data["content"]["records"]:
        if rec["failure"].startswith("SolveError"):
            rec["failure"] = "SolveError (infeasible): another message"
    path.write_text(json.dumps(data))
    rep = check_sweep(DEMO, n=20, folder=tmp_path)       # every run
    assert len(rep.checks) == 12 and sum(not c.same for c in rep.checks) == 2
    assert "another message" in rep.text()


def test_seed_summaries_fail_a_seed_together():
    df = compute_sweep(SweepSpec("demo", _demo, {"a": [1, 3]}, seeds=3, headline={"a": 1}), backend="serial").table
    s = seed_summaries(df.drop(columns=["root"]), "a")
    assert list(s) == [1, 3]
    assert s[1].seeds == s[3].seeds == (0, 1, 2)
    assert s[3].failures[0].failure.startswith("SolveError") and s[3].n_failed == 1
    assert s[1].failures[0].failure == "3: SolveError (infeasible): demo: not solved at a = 3, seed 1"
    assert len(s[1].values("norm")) == len(s[3].values("norm")) == 2
    alone = seed_summaries(df, "a", together=False)
    assert alone[1].n_failed == 0


def test_spec_checks():
    with pytest.raises(ValueError, match="headline must be a point of the grid"):
        SweepSpec("x", _demo, {"a": [1]}, seeds=2, headline={"a": 2})
    with pytest.raises(ValueError, match="module-level function"):
        SweepSpec("x", lambda a, seed: {}, {"a": [1]}, seeds=2, headline={"a": 1})
    with pytest.raises(TypeError, match=r"grid\['a'\] must be a list of values, got str"):
        SweepSpec("x", _demo, {"a": "12"}, seeds=2, headline={"a": "1"})
    with pytest.raises(ValueError, match="name must be"):
        SweepSpec("../x", _demo, {"a": [1]}, seeds=2, headline={"a": 1})
    with pytest.raises(ValueError, match="metrics"):
        compute_sweep(SweepSpec("x", _demo, {"a": [1], "b": [1.0]}, seeds=1, headline={"a": 1, "b": 1.0},
                                metrics=("norm",)), backend="serial")


def test_registry():
    spec = SWEEPS["ch07_schemes"]
    assert spec.run is ch07_scheme_run and spec.failed_if is left_X
    assert spec.grid_dict == {"scheme": ["time-triggered", "event-triggered", "self-triggered",
                                         "self-triggered, sharp"]}
    assert spec.seeds == tuple(range(20)) and spec.n_runs == 80   # a perturbed result: >= 20 seeds
    assert left_X({"margin": -0.1}) == "left X" and left_X({"margin": 0.0}) is None


def _content_bytes(art, source_changed):
    """The content's bytes; without the etmpc source hash if another process edited etmpc during the test."""
    if not source_changed:
        return art.content_bytes()
    return artifacts._dumps({k: v for k, v in art.content.items() if k != "etmpc_source_sha256"}).encode()


def test_same_content_on_every_backend():
    """Byte-identical content whichever backend and worker count computed it (issue 21): serial, joblib with
    n_jobs=2, a dask LocalCluster of 2 single-threaded worker processes."""
    before = artifacts.etmpc_source_hash()
    serial = compute_sweep(DEMO, backend="serial")
    joblib2 = compute_sweep(DEMO, backend="joblib", n_jobs=2)
    assert joblib2.volatile["backend"] == "joblib" and joblib2.volatile["n_jobs"] == 2
    try:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None)
    except Exception as exc:  # noqa: BLE001 - any reason the cluster cannot start (sandbox, ports)
        pytest.skip(f"a dask LocalCluster could not start here: {type(exc).__name__}: {exc}")
    try:
        with Client(cluster) as client:
            dask = compute_sweep(DEMO, client=client)
    finally:
        cluster.close()
    assert dask.volatile["backend"] == "dask"
    changed = artifacts.etmpc_source_hash() != before     # a shared working tree: never in CI
    assert _content_bytes(joblib2, changed) == _content_bytes(serial, changed)
    assert _content_bytes(dask, changed) == _content_bytes(serial, changed)


def test_by_name(tmp_path):
    with pytest.raises(KeyError, match="no sweep named 'nope'.*ch07_schemes"):
        load_sweep("nope", tmp_path)
    with pytest.raises(FileNotFoundError, match=r"no sweep file .*ch07_schemes\.json.*make sweeps"):
        load_sweep("ch07_schemes", tmp_path)
    with pytest.raises(FileNotFoundError, match="make sweeps"):
        spot_check("ch07_schemes", folder=tmp_path)
    with pytest.raises(TypeError, match="spec must be a SweepSpec.*etmpc.examples.sweeps.load_sweep"):
        read_sweep("ch07_schemes", tmp_path)


def test_the_reproduce_record_keeps_only_runs_of_the_same_sweeps(tmp_path):
    """A timing of another set of sweeps is dropped: totals of different sets do not compare."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "book" / "_tools" / "make_sweeps.py"
    spec = importlib.util.spec_from_file_location("make_sweeps_under_test", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    tool._record_reproduce(tmp_path, "joblib n_jobs=1", 10.0, {"a": 4.0, "b": 6.0}, {})
    tool._record_reproduce(tmp_path, "joblib n_jobs=2", 6.0, {"a": 2.5, "b": 3.5}, {})
    runs = json.loads((tmp_path / "_reproduce.json").read_text())["runs"]
    assert set(runs) == {"joblib n_jobs=1", "joblib n_jobs=2"}
    tool._record_reproduce(tmp_path, "joblib n_jobs=2", 7.0, {"a": 2.5, "b": 3.5, "c": 1.0}, {})
    runs = json.loads((tmp_path / "_reproduce.json").read_text())["runs"]
    assert set(runs) == {"joblib n_jobs=2"} and runs["joblib n_jobs=2"]["total_wall_time_s"] == 7.0


def test_metrics_agree_bit_for_bit_or_to_a_tolerance_but_counts_exactly():
    from etmpc.analysis.artifacts import CROSS_CPU_RTOL, metrics_agree

    a = {"cost": 17610.468313271904, "solves": 262, "margin": 0.0028969543985087054}
    b = {"cost": 17610.468313269084, "solves": 262, "margin": 0.002896954346126225}   # Sandybridge vs Haswell
    assert not metrics_agree(a, b) and metrics_agree(a, b, CROSS_CPU_RTOL) and metrics_agree(a, dict(a))
    assert not metrics_agree(a, {**b, "solves": 263}, CROSS_CPU_RTOL)          # a count never to a tolerance
    assert not metrics_agree(a, {**b, "cost": 17611.0}, CROSS_CPU_RTOL)
    assert not metrics_agree(a, {"cost": a["cost"]}, CROSS_CPU_RTOL)            # the same metrics


def test_a_spot_check_on_another_kernel_says_it_used_the_tolerance(serial, tmp_path, monkeypatch):
    from etmpc.analysis import artifacts as art

    write_artifact(serial, tmp_path)
    monkeypatch.setattr(art, "_blas_kernels", lambda machine: ["Haswell"] if machine else ["Sandybridge"])
    monkeypatch.setattr(art, "_machine", lambda: {})
    report = check_sweep(DEMO, n=2, seed=0, folder=tmp_path)
    assert report.ok and "rtol" in report.note and "to a tolerance" in report.text()
