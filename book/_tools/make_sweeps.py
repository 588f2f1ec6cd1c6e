"""`make sweeps` / `make reproduce`: compute the book's heavy sweeps and write book/results/sweeps/<name>.json.

    python book/_tools/make_sweeps.py [--only NAME ...] [--backend serial|joblib|dask] [--n-jobs N]
                                      [--address ADDR] [--reproduce] [--out FOLDER]

Every sweep of etmpc.examples.sweeps.SWEEPS (or those named by --only) is run with
etmpc.analysis.run_sweep and written with its provenance (etmpc.analysis.artifacts). The
runs go to joblib workers of this machine by default; to a dask cluster when a scheduler
address is given (--address, or the environment variable ETMPC_DASK_ADDRESS); --backend dask
without an address starts a LocalCluster of --n-jobs (default 2) single-threaded worker
processes. One line per sweep: its runs, failures and wall time.

--reproduce (`make reproduce`) also records the total wall time, per backend and worker count,
in book/results/sweeps/_reproduce.json (read by the computational record page); runs with
--n-jobs 1 and --n-jobs 2 give the scaling from one to two local workers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO / "book" / "results" / "sweeps"
ADDRESS_ENV = "ETMPC_DASK_ADDRESS"
REPRODUCE_FILE = "_reproduce.json"


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", action="extend", metavar="NAME", default=None,
                        help="compute only these sweeps")
    parser.add_argument("--backend", choices=("serial", "joblib", "dask"), default=None,
                        help="where the runs go (default: dask if an address is given, else joblib)")
    parser.add_argument("--n-jobs", type=int, default=None, metavar="N",
                        help="joblib workers (default all cores), or the LocalCluster's workers for --backend dask")
    parser.add_argument("--address", default=os.environ.get(ADDRESS_ENV) or None,
                        help=f"a dask scheduler's address (default: ${ADDRESS_ENV})")
    parser.add_argument("--reproduce", action="store_true",
                        help=f"record the total wall time in <out>/{REPRODUCE_FILE}")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help=f"the folder of the files (default {DEFAULT_OUT})")
    args = parser.parse_args(argv)
    if args.n_jobs is not None and args.n_jobs < 1:
        parser.error(f"--n-jobs must be a positive integer, got {args.n_jobs}")
    if args.address and args.backend not in (None, "dask"):
        parser.error(f"--backend {args.backend} runs on this machine, but a dask address is given "
                     f"({args.address!r}, from --address or ${ADDRESS_ENV}): use --backend dask, or unset it")
    if args.address and args.n_jobs is not None:
        parser.error("--n-jobs is not for a dask cluster named by an address (its workers decide): drop it")
    return args


def _selected(only: list[str] | None) -> list:
    from etmpc.examples.sweeps import SWEEPS

    if not only:
        return list(SWEEPS.values())
    unknown = [n for n in only if n not in SWEEPS]
    if unknown:
        raise SystemExit(f"unknown sweep(s) {unknown}: the sweeps are {sorted(SWEEPS)}")
    return [SWEEPS[n] for n in only]


def _record_reproduce(out: Path, key: str, total: float, walls: dict[str, float], volatile: dict) -> Path:
    """Merge this run's wall times into <out>/_reproduce.json (one entry per backend and worker count).

    An entry that timed another set of sweeps is dropped: its total does not compare with this one.
    """
    from etmpc.analysis.artifacts import _dumps

    path = out / REPRODUCE_FILE
    data = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    runs = data.setdefault("runs", {})
    for other in [k for k, v in runs.items() if set(v.get("sweeps", {})) != set(walls)]:
        del runs[other]
    runs[key] = {"total_wall_time_s": round(total, 3), "sweeps": {k: round(v, 3) for k, v in walls.items()},
                 "git_commit": volatile.get("git_commit"), "git_clean": volatile.get("git_clean"),
                 "machine": volatile.get("machine"), "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    path.write_text(_dumps(data), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    from etmpc.analysis.artifacts import compute_sweep, write_artifact

    specs = _selected(args.only)
    backend = args.backend or ("dask" if args.address else "joblib")
    cluster = client = None
    if backend == "dask" and not args.address:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=args.n_jobs or 2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    where = (f"dask at {args.address}" if args.address else
             f"dask LocalCluster of {args.n_jobs or 2} workers" if backend == "dask" else
             "serial" if backend == "serial" else f"joblib, {args.n_jobs or os.cpu_count()} workers")
    print(f"{len(specs)} sweep(s) on {where} -> {args.out}", flush=True)
    walls: dict[str, float] = {}
    last: dict = {}
    t0 = time.perf_counter()
    try:
        for spec in specs:
            n_jobs = None if backend == "dask" else (1 if backend == "serial" else args.n_jobs)
            art = compute_sweep(spec, backend=backend, n_jobs=n_jobs, address=args.address, client=client)
            path = write_artifact(art, args.out)
            walls[spec.name] = art.volatile["wall_time_s"]
            last = dict(art.volatile)
            shown = path.relative_to(REPO) if path.is_relative_to(REPO) else path
            print(f"{spec.name}: {len(art.records)} runs, {art.n_failed} failed, "
                  f"{art.volatile['wall_time_s']:.1f} s -> {shown}", flush=True)
    finally:
        if client is not None:
            client.close()
            cluster.close()
    total = time.perf_counter() - t0
    print(f"all sweeps: {total:.1f} s", flush=True)
    if args.reproduce:
        workers = "cluster" if args.address else (args.n_jobs or (2 if backend == "dask" else os.cpu_count()))
        key = f"{backend} n_jobs={1 if backend == 'serial' else workers}"
        path = _record_reproduce(args.out, key, total, walls, last)
        print(f"wall time recorded in {path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
