"""Parameter sweeps over seeds, on this machine or on a dask cluster, as one tidy table.

A sweep runs ``run(**params, seed=seed) -> {metric: value}`` for every point
of a grid (the cartesian product of the values of each parameter: a trigger
threshold ``sigma``, a disturbance bound, a horizon ``N``, ...) and every seed,
and returns a :class:`pandas.DataFrame` with one row per run::

    <parameters...> | seed | <metrics...> | failure

:func:`summarise_sweep` gives each grid point's metrics as median ``[min, max]``
over its seeds and :func:`sweep_failure_text` lists the failed runs. It is
:func:`~etmpc.analysis.run_seeds` with a grid, and follows its rules:

* **Seeds.** Every grid point gets the same seeds (common random numbers: two
  values of ``sigma`` are compared on the same disturbance draws); ``run``
  seeds its own generator from ``seed``, so a run is reproducible alone.
* **Failures counted and shown, never dropped.** A run that raises one of
  :data:`etmpc.errors.RUN_FAILURES` (a solver failure, a state leaving the
  constraint set that the run reports by raising, ...), returns a NaN metric,
  takes longer than ``timeout``, dies with its worker, or that ``failed_if``
  flags keeps its row: ``failure`` says why (``"SolveError (infeasible):
  <first line of the message>"``, ``"nan metric 'cost'"``), and it is left out
  of the statistics of :func:`summarise_sweep`, which counts it. A
  programming error in ``run`` (``TypeError``, ``NameError``, ...) stops the
  sweep.
* **Progress.** A tqdm bar in interactive use (``progress=None`` shows it only
  when standard error is a terminal; ``progress=True`` forces it, e.g. in
  Jupyter; the environment variable ``ETMPC_PROGRESS=0``/``1`` overrides).

Where the runs go is an argument, never a code change: ``backend="serial"``
(this process), ``"joblib"`` (worker processes of this machine, the default),
or a dask.distributed cluster when ``address=`` (a scheduler address) or
``client=`` (a :class:`distributed.Client`) is given. The table is the same,
row for row and bit for bit, whichever backend ran it (a run depends only on
its parameters and its seed). pandas, joblib and dask are imported only when a
sweep runs, so ``import etmpc`` stays light.
"""

from __future__ import annotations

import inspect
import itertools
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from .._validation import check_callable, check_choice, positive_int, positive_scalar
from .seeds import SeedRun, _one, _run_jobs, _seed_list, _show_progress, short_message

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client

__all__ = ["run_sweep", "summarise_sweep", "sweep_failure_text"]

BACKENDS = ("serial", "joblib", "dask")
"""The values of ``backend`` (``None`` chooses one, see :func:`run_sweep`)."""

_RESERVED = ("seed", "failure")


@dataclass(frozen=True)
class _Point:
    """``run`` at one grid point, as ``run(seed)`` for :func:`etmpc.analysis.seeds._one`
    (picklable when ``run`` is: it travels to worker processes)."""

    run: Callable[..., Mapping[str, Any]]
    params: Mapping[str, Any]

    def __call__(self, seed: int) -> Mapping[str, Any]:
        return self.run(**self.params, seed=seed)


def _grid_values(grid: Any) -> dict[str, list]:
    """``{name: [values]}`` of a grid, checked (see :func:`run_sweep`)."""
    if not isinstance(grid, Mapping):
        raise TypeError(f"grid must be a mapping of parameter name -> values, e.g. "
                        f"{{'sigma': [0.1, 0.2]}}, got {type(grid).__name__}")
    out: dict[str, list] = {}
    for name, values in grid.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise TypeError(f"grid keys must be parameter names (identifiers, passed as run(name=...)), "
                            f"got {name!r}")
        if name in _RESERVED:
            hint = "give the seeds as seeds=..." if name == "seed" else "rename the parameter"
            raise ValueError(f"grid must not have a parameter named {name!r} (a column of the table): {hint}")
        if isinstance(values, (str, bytes, Mapping, set, frozenset)) or not hasattr(values, "__iter__"):
            kind = "has no order; use a list" if isinstance(values, (set, frozenset)) else \
                f"is not a sequence of values; write [{values!r}] for a single value"
            raise TypeError(f"grid[{name!r}] must be a sequence of values, got {type(values).__name__}, which {kind}")
        vals = list(values)
        if not vals:
            raise ValueError(f"grid[{name!r}] is empty: give at least one value, or drop the parameter")
        try:
            repeated = len(set(vals)) != len(vals)
        except TypeError:  # unhashable values (arrays): not checked
            repeated = False
        if repeated:
            raise ValueError(f"grid[{name!r}] has repeated values {vals!r}: each grid point must be run once; "
                             f"add seeds instead")
        out[name] = vals
    return out


def _check_signature(run: Callable, names: Sequence[str]) -> None:
    """TypeError now, not one failed row per run, when ``run`` cannot take the grid's keywords."""
    try:
        sig = inspect.signature(run)
    except (TypeError, ValueError):  # a builtin without a signature: the runs will tell
        return
    try:
        sig.bind(**dict.fromkeys(names), seed=0)
    except TypeError as exc:
        call = ", ".join([*(f"{n}=..." for n in names), "seed=..."])
        raise TypeError(f"run must accept every grid parameter and seed as keyword arguments, "
                        f"run({call}): {exc}") from None


def _backend(backend: str | None, address: Any, client: Any, n_jobs: int | None) -> str:
    check_choice("backend", backend, (None, *BACKENDS))
    if address is not None and client is not None:
        raise ValueError("give address or client, not both: address= connects a new Client to that "
                         "scheduler, client= uses a Client you made")
    if address is not None and not isinstance(address, str):
        raise TypeError(f"address must be a scheduler address str (e.g. 'tcp://10.0.0.1:8786'), got "
                        f"{type(address).__name__}; pass a Client as client=")
    remote = address is not None or client is not None
    if backend is None:
        backend = "dask" if remote else ("serial" if n_jobs == 1 else "joblib")
    if backend != "dask" and remote:
        raise ValueError(f"backend={backend!r} runs on this machine, but a dask "
                         f"{'address' if address is not None else 'client'} was given: "
                         f"use backend='dask' (or None), or drop {'address' if address is not None else 'client'}")
    if backend == "dask" and n_jobs is not None:
        raise ValueError("n_jobs is for the joblib backend; a dask cluster's parallelism is set by its "
                         "workers: drop n_jobs")
    if backend == "serial" and n_jobs not in (None, 1):
        raise ValueError(f"backend='serial' runs in this process, got n_jobs={n_jobs!r}: drop n_jobs, "
                         f"or use backend='joblib'")
    return backend


def _import_distributed():
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - distributed is pinned in requirements.txt
        raise ImportError("the dask backend needs dask.distributed: pip install the pins of "
                          "requirements.txt (dask, distributed)") from exc
    return distributed


def _one_point(i: int, seed: int, payload: tuple) -> SeedRun:
    """:func:`etmpc.analysis.seeds._one` at grid point ``i`` (a dask task)."""
    run, points, failed_if = payload
    return _one(_Point(run, points[i]), seed, failed_if)


def _run_dask(client: Client, run: Callable, points: Sequence[Mapping[str, Any]], jobs: Sequence[tuple[int, int]],
              failed_if: Callable | None, show: bool) -> list[SeedRun]:
    """The SeedRuns of ``jobs = [(point index, seed)]`` on a dask cluster, in the order of ``jobs``.

    ``run``, the grid points and ``failed_if`` are scattered once, as one opaque
    object (a closure of a notebook travels by value, with what it holds; a
    parameter value is never read as a dask task); a task carries two ints.
    """
    distributed = _import_distributed()
    [payload] = client.scatter([(run, list(points), failed_if)], hash=False)
    futures = client.map(_one_point, [i for i, _ in jobs], [s for _, s in jobs], payload=payload,
                         key="etmpc-sweep", pure=False)
    try:
        if show:
            from tqdm.auto import tqdm

            done = distributed.as_completed(futures, loop=client.loop)
            for _ in tqdm(done, total=len(futures), desc="sweep"):
                pass
        return [_dask_run(fut, seed) for fut, (_, seed) in zip(futures, jobs)]
    except BaseException:
        client.cancel(futures)  # an interrupted sweep leaves no work behind on the cluster
        raise
    finally:
        client.cancel([payload])


def _dask_run(future: Any, seed: int) -> SeedRun:
    """A dask future's SeedRun, waiting for it. A task lost with its worker (``KilledWorker``, a cancelled
    or "already forgotten" future) is a failure of that run only; a programming error of ``run`` is raised."""
    from concurrent.futures import CancelledError

    try:
        return future.result()
    except CancelledError as exc:
        why = f"{type(exc).__name__}: {short_message(exc)}"
    except Exception as exc:
        if type(exc).__name__ != "KilledWorker":
            raise
        why = f"{type(exc).__name__}: {short_message(exc)}"
    return SeedRun(seed, {}, f"worker crashed: {why}", "worker crashed")


def run_sweep(run: Callable[..., Mapping[str, Any]], grid: Mapping[str, Sequence[Any]],
              seeds: int | Sequence[int] = 20, *, first_seed: int = 0,
              backend: str | None = None, address: str | None = None, client: Client | None = None,
              n_jobs: int | None = None,
              failed_if: Callable[[Mapping[str, Any]], str | None] | None = None,
              progress: bool | None = None, timeout: float | None = None) -> pd.DataFrame:
    """Run ``run(**params, seed=seed)`` over a grid and seeds; one row per run.

    Parameters
    ----------
    run : callable
        ``run(**params, seed=seed) -> {metric: value}``, with one keyword per
        grid parameter. It builds what it needs itself (a worker process gets
        a pickled copy; CasADi solvers do not travel well: build them inside
        ``run``, or define ``run`` in an importable module).
    grid : mapping of str to sequence
        ``{parameter: values}``, e.g. ``{"sigma": [0.1, 0.3], "N": [5, 10]}``;
        every combination is run (in the order of the grid, the last
        parameter changing fastest). Values must be non-empty and distinct;
        ``{}`` is one point without parameters (:func:`run_seeds` as a table).
    seeds : int or sequence of int
        A count (``first_seed, first_seed + 1, ...``; at least 20 for a result
        in the book) or the seeds themselves, the same for every grid point.
    first_seed : int
        The first seed when ``seeds`` is a count.
    backend : {None, "serial", "joblib", "dask"}
        Where the runs go. ``None``: ``"dask"`` if ``address`` or ``client`` is
        given, else ``"serial"`` if ``n_jobs == 1``, else ``"joblib"``.
        ``"dask"`` without ``address`` or ``client`` uses the current
        :func:`distributed.default_client`.
    address : str, optional
        A dask scheduler's address (``"tcp://host:8786"``): a
        :class:`distributed.Client` is connected for the sweep and closed after.
        **It trusts that cluster completely** (so does ``client``): ``run``, the
        grid and every result travel as pickles (cloudpickle), the scheduler and
        its workers run whatever code they are sent, and this process unpickles
        whatever they send back, which can run code here. Connect only to a
        scheduler you control, on a network others cannot reach or over TLS
        (``tls://`` with a :class:`distributed.security.Security`); never to an
        address taken from an untrusted notebook, configuration file or
        environment variable.
    client : distributed.Client, optional
        A client of your own (e.g. of a :class:`distributed.LocalCluster`);
        left open. Not together with ``address``.
    n_jobs : int, optional
        joblib worker processes; default all cores (``os.cpu_count()``). 1 runs
        in this process. Not with the dask backend (its workers decide).
    failed_if : callable, optional
        ``failed_if(metrics) -> reason or None``: flags a run that returned but
        failed (e.g. a constraint violation); its row keeps the metrics and
        gets the reason.
    progress : bool, optional
        See the module docstring.
    timeout : float, optional
        Seconds a run may take (``None``: no limit); a run that takes longer is
        stopped and its row gets ``"timeout: no result within <timeout> s"``.
        The runs then go to worker processes (also with ``backend="serial"``:
        a hung run can only be stopped by ending its process). Not with the
        dask backend (a dask task cannot be stopped from outside).

    Returns
    -------
    pandas.DataFrame
        One row per (grid point, seed), grid point major, seed minor: the
        parameter columns, ``seed``, the metrics (in the order they first
        appear; NaN in the row of a run that raised) and ``failure`` (``""``,
        or why the run failed: the exception's class, ``status`` and the
        first line of its message, ``"nan metric '<name>'"``, a timeout, a
        crashed worker, or the ``failed_if`` reason).

    Raises
    ------
    TypeError
        ``run`` not callable or not accepting the grid's keywords and
        ``seed``; ``grid`` not a mapping, or a value that is not a sequence;
        ``address`` not a str; ``client`` not a :class:`distributed.Client`.
    ValueError
        An empty or repeated grid value, a parameter named ``seed`` or
        ``failure``, bad seeds, an unknown backend, ``address`` with
        ``client``, a backend contradicting them or ``n_jobs``, a ``timeout``
        with dask, a metric named like a column.
    Exception
        An exception raised by ``failed_if``, or by ``run`` outside
        :data:`etmpc.errors.RUN_FAILURES` (a programming error), stops the
        sweep. A worker that dies costs only the runs it kills (their rows
        say ``"worker crashed: ..."``).

    Notes
    -----
    On a cluster the workers need etmpc and the pins of ``requirements.txt``
    (the same versions as here: a table is compared bit for bit), and must
    import the module that defines ``run`` if it is defined in one; a
    function defined in a notebook or script travels by value (cloudpickle).
    ``run`` and the grid are sent to the cluster once; a task carries the
    index of its grid point and its seed. Bit-identical tables need runs whose arithmetic does not depend on
    the number of threads: small problems like the thesis examples are
    single-threaded in BLAS anyway; for large ones set
    ``OMP_NUM_THREADS=1`` (dask's nanny sets it for its workers, joblib sets
    ``cpu_count() // n_jobs``).

    See Also
    --------
    run_seeds : the same for one grid point, as a :class:`SeedSummary`.

    Examples
    --------
    >>> def run(a, b, seed):
    ...     if a == 2 and seed == 1:
    ...         raise ZeroDivisionError
    ...     return {"y": a * b + seed}
    >>> df = run_sweep(run, {"a": [1, 2], "b": [10]}, seeds=2, backend="serial")
    >>> df[["a", "b", "seed", "y"]]
       a   b  seed     y
    0  1  10     0  10.0
    1  1  10     1  11.0
    2  2  10     0  20.0
    3  2  10     1   NaN
    >>> sweep_failure_text(df)
    '1 of 4 runs failed: ZeroDivisionError (a=2, b=10, seed 1)'

    The same table from joblib workers (``n_jobs=2``), or from a dask cluster
    (``address="tcp://scheduler:8786"``): only the argument changes.
    """
    check_callable("run", run)
    values = _grid_values(grid)
    seed_list = _seed_list(seeds, first_seed)
    if n_jobs is not None:
        n_jobs = positive_int("n_jobs", n_jobs)
    backend = _backend(backend, address, client, n_jobs)
    check_callable("failed_if", failed_if, required=False)
    names = list(values)
    _check_signature(run, names)
    show = _show_progress(progress)
    if timeout is not None:
        timeout = positive_scalar("timeout", timeout)
        if backend == "dask":
            raise ValueError("timeout is for the serial and joblib backends: a dask task cannot be stopped "
                             "from outside; drop timeout, or bound the run inside run itself")

    points = [dict(zip(names, combo)) for combo in itertools.product(*values.values())]
    jobs = [(i, s) for i in range(len(points)) for s in seed_list]
    if backend == "dask":
        distributed = _import_distributed()
        if client is not None and not isinstance(client, distributed.Client):
            raise TypeError(f"client must be a distributed.Client, got {type(client).__name__}; "
                            f"pass a scheduler address as address=")
        if address is not None:
            with distributed.Client(address) as own:
                runs = _run_dask(own, run, points, jobs, failed_if, show)
        else:
            if client is None:
                try:
                    client = distributed.default_client()
                except ValueError:
                    raise ValueError("backend='dask' needs a cluster: pass client= or address=, or make a "
                                     "distributed.Client first") from None
            runs = _run_dask(client, run, points, jobs, failed_if, show)
    else:
        workers = 1 if backend == "serial" else ((os.cpu_count() or 1) if n_jobs is None else n_jobs)
        runs = _run_jobs([(_Point(run, points[i]), s) for i, s in jobs], failed_if, n_jobs=workers,
                         show=show, desc="sweep", timeout=timeout)
    return _table(names, [points[i] for i, _ in jobs], runs)


def _table(names: list[str], params: list[Mapping[str, Any]], runs: list[SeedRun]) -> pd.DataFrame:
    import pandas as pd

    metrics: dict[Any, None] = {}
    for r in runs:
        metrics.update(dict.fromkeys(r.metrics))
    clash = [m for m in metrics if m in names or m in _RESERVED]
    if clash:
        raise ValueError(f"run returned metrics named like columns of the table ({', '.join(map(repr, clash))}: "
                         f"grid parameters, 'seed', 'failure'): rename them in run")
    rows = [{**p, "seed": r.seed, **r.metrics, "failure": r.failure} for p, r in zip(params, runs)]
    return pd.DataFrame.from_records(rows, columns=[*names, "seed", *metrics, "failure"])


def _layout(df: Any) -> tuple[list, list]:
    """``(parameter columns, metric columns)`` of a table of :func:`run_sweep`."""
    import pandas as pd

    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a DataFrame of run_sweep, got {type(df).__name__}")
    cols = list(df.columns)
    if "seed" not in cols or "failure" not in cols or cols.index("seed") > cols.index("failure"):
        raise ValueError("df must be a table of run_sweep: columns <parameters>, seed, <metrics>, failure")
    i, j = cols.index("seed"), cols.index("failure")
    return cols[:i], cols[i + 1:j]


def _groups(df: pd.DataFrame, names: list) -> list[tuple[dict, pd.DataFrame]]:
    """``[(point, its rows)]`` in the order of the table."""
    if not names:
        return [({}, df)]
    keys = names[0] if len(names) == 1 else names
    out = []
    for key, rows in df.groupby(keys, sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        out.append((dict(zip(names, key)), rows))
    return out


def summarise_sweep(df: pd.DataFrame, metrics: Sequence[str] | None = None, *,
                    spec: str | None = None) -> pd.DataFrame:
    """Each grid point's metrics as median, min and max over its successful runs.

    Parameters
    ----------
    df : pandas.DataFrame
        A table of :func:`run_sweep`.
    metrics : sequence of str, optional
        The metrics to summarise; default all.
    spec : str, optional
        ``None``: numbers, three columns ``"<metric> median"``, ``"... min"``,
        ``"... max"`` per metric. A format spec (``".3g"``): one text column
        per metric, ``"median [min, max]"`` (as :meth:`SeedSummary.fmt`).

    Returns
    -------
    pandas.DataFrame
        One row per grid point (in the order of the sweep): the parameters,
        ``runs`` (seeds run), ``failed`` (runs with a failure, not in the
        statistics; NaN statistics if all failed), then the statistics.

    Examples
    --------
    >>> df = run_sweep(lambda a, seed: {"y": a + seed}, {"a": [0, 10]}, seeds=3, backend="serial",
    ...                failed_if=lambda m: "big" if m["y"] == 12 else None)
    >>> summarise_sweep(df, spec=".3g")
        a  runs  failed              y
    0   0     3       0       1 [0, 2]
    1  10     3       1  10.5 [10, 11]
    """
    names, all_metrics = _layout(df)
    import pandas as pd

    if metrics is None:
        metrics = all_metrics
    else:
        metrics = list(metrics)
        unknown = [m for m in metrics if m not in all_metrics]
        if unknown:
            raise ValueError(f"metrics {unknown!r} are not metrics of df; they are {all_metrics!r}")
    rows = []
    for point, sub in _groups(df, names):
        ok = sub[sub["failure"] == ""]
        row = {**point, "runs": len(sub), "failed": len(sub) - len(ok)}
        for m in metrics:
            v = np.asarray(ok[m], dtype=float)
            med, lo, hi = (float(np.median(v)), float(v.min()), float(v.max())) if v.size else (np.nan,) * 3
            if spec is None:
                row.update({f"{m} median": med, f"{m} min": lo, f"{m} max": hi})
            else:
                row[m] = f"{med:{spec}} [{lo:{spec}}, {hi:{spec}}]"
        rows.append(row)
    return pd.DataFrame(rows)


def sweep_failure_text(df: pd.DataFrame) -> str:
    """``"k of n runs failed"``, with the reasons grouped and each failed run named.

    Examples
    --------
    >>> df = run_sweep(lambda a, seed: {"y": 1 / (a - seed)}, {"a": [0, 1]}, seeds=2, backend="serial")
    >>> sweep_failure_text(df)
    '2 of 4 runs failed: ZeroDivisionError: division by zero (a=0, seed 0; a=1, seed 1)'
    """
    names, _ = _layout(df)
    failed = df[df["failure"] != ""]
    n = len(df)
    if failed.empty:
        return f"0 of {n} runs failed"
    reasons: dict[str, list[str]] = {}
    for _, row in failed.iterrows():
        where = ", ".join([*(f"{k}={row[k]!s}" for k in names), f"seed {row['seed']}"])
        reasons.setdefault(row["failure"], []).append(where)
    parts = [f"{reason} ({'; '.join(runs)})" for reason, runs in reasons.items()]
    return f"{len(failed)} of {n} runs failed: " + "; ".join(parts)
