"""Perturbed results over many seeds, in parallel, with failures counted.

A perturbed closed loop depends on its disturbance draw; one seed is an
anecdote. :func:`run_seeds` runs ``run(seed) -> {metric: value}`` for every
seed (joblib, in parallel as far as the machine allows) and
:class:`SeedSummary` reports each metric as a median with ``[min, max]``.
A run that raises one of :data:`etmpc.errors.RUN_FAILURES` (a solver failure,
a state leaving the constraint set that the run reports by raising, ...),
returns a NaN metric, or that ``failed_if`` flags is **counted and shown**,
never dropped: its metrics do not enter the statistics, and the summary says
how many of the seeds failed and why (the exception's class, its ``status``
and the first line of its message). A programming error in ``run``
(``TypeError``, ``AttributeError``, ``NameError``, ...) is raised, not counted.

Runs in worker processes survive their neighbours: a worker that dies (a
segmentation fault, the memory killer) or a run that exceeds ``timeout``
costs that run only, recorded as a failure with the reason; the runs that
finished are kept.

Progress: a tqdm bar in interactive use (a terminal; ``progress=True`` forces
it, e.g. in Jupyter), none under the book build or nbval (``progress=None``
shows it only when standard error is a terminal; the environment variable
``ETMPC_PROGRESS=0``/``1`` overrides).
"""

from __future__ import annotations

import os
import re
import sys
import time
from collections import deque
from dataclasses import dataclass
from numbers import Real
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .._validation import nonnegative_int, positive_int, positive_scalar
from ..errors import RUN_FAILURES, is_run_failure

__all__ = ["SeedRun", "SeedSummary", "run_seeds", "split_schemes"]


@dataclass(frozen=True)
class SeedRun:
    """One seed's outcome: its metrics, or why it failed.

    Attributes
    ----------
    seed : int
    metrics : mapping
        What ``run(seed)`` returned (``{}`` if it raised).
    failure : str
        ``""``, or why the run failed: ``"SolveError (infeasible): <first line of the message>"``,
        ``"nan metric 'cost'"``, ``"timeout: ..."``, ``"worker crashed: ..."`` or the ``failed_if`` reason.
    kind : str
        The failure without its message (``"SolveError (infeasible)"``), by which
        :meth:`SeedSummary.failure_text` groups the seeds; ``""`` means ``failure``.
    """

    seed: int
    metrics: Mapping[str, Any]
    failure: str = ""
    kind: str = ""

    @property
    def ok(self) -> bool:
        return not self.failure

    @property
    def reason(self) -> str:
        """The grouping key of the failure: :attr:`kind`, or :attr:`failure` without one."""
        return self.kind or self.failure


@dataclass(frozen=True)
class SeedSummary:
    """The runs of :func:`run_seeds`.

    Attributes
    ----------
    runs : tuple of SeedRun
        In seed order.
    """

    runs: tuple

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(r.seed for r in self.runs)

    @property
    def failures(self) -> tuple[SeedRun, ...]:
        return tuple(r for r in self.runs if not r.ok)

    @property
    def n_failed(self) -> int:
        return len(self.failures)

    def values(self, metric: str) -> np.ndarray:
        """The metric over the runs that did not fail."""
        vals = [r.metrics[metric] for r in self.runs if r.ok]
        return np.asarray(vals, dtype=float)

    def stat(self, metric: str) -> tuple[float, float, float]:
        """``(median, min, max)`` of a metric over the successful runs (nan if none)."""
        v = self.values(metric)
        if v.size == 0:
            return (float("nan"),) * 3
        return float(np.median(v)), float(v.min()), float(v.max())

    def fmt(self, metric: str, spec: str = ".3g") -> str:
        """``"median [min, max]"`` of a metric, rounded with ``spec``."""
        med, lo, hi = self.stat(metric)
        return f"{med:{spec}} [{lo:{spec}}, {hi:{spec}}]"

    def failure_text(self, *, messages: bool = False) -> str:
        """``"k of n seeds failed"``, with the reasons grouped.

        Seeds are grouped by :attr:`SeedRun.reason` (class and status of an
        exception, or the ``failed_if`` reason). By default only the reasons are
        shown: an exception's message names a state to six digits, which is not
        what a printed summary should depend on. ``messages=True`` adds, for a
        group whose failures do not all read as their reason, the message of its
        first seed (every message is kept in :attr:`SeedRun.failure`).
        """
        n = len(self.runs)
        if not self.failures:
            return f"0 of {n} seeds failed"
        groups: dict[str, list[SeedRun]] = {}
        for r in self.failures:
            groups.setdefault(r.reason, []).append(r)
        parts = []
        for reason, runs in groups.items():
            seeds = ", ".join(str(r.seed) for r in runs)
            first = runs[0]
            if not messages:
                parts.append(f"{reason} (seeds {seeds})")
            elif all(r.failure == first.failure for r in runs):
                parts.append(f"{first.failure} (seeds {seeds})")
            else:
                message = first.failure[len(reason) + 2:] if first.failure.startswith(reason + ": ") else \
                    first.failure
                parts.append(f"{reason} (seeds {seeds}; seed {first.seed}: {message})")
        return f"{self.n_failed} of {n} seeds failed: " + "; ".join(parts)

    def to_text(self, metrics: Sequence[str] | None = None, spec: str = ".3g") -> str:
        """One line per metric (median [min, max]) and the failures."""
        if metrics is None:
            ok = [r for r in self.runs if r.ok]
            metrics = list(ok[0].metrics) if ok else []
        lines = [f"{m}: {self.fmt(m, spec)}" for m in metrics]
        lines.append(self.failure_text())
        return "\n".join(lines)


_MESSAGE_CHARS = 100
"""Characters of an exception's message kept in a failure string (its first line, truncated)."""

_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")


def short_message(exc: BaseException, limit: int = _MESSAGE_CHARS) -> str:
    """The first line of ``str(exc)``, at most ``limit`` characters, without memory addresses.

    Failure strings are printed in the book: they must read the same on every
    run (no ``at 0x7f...``, no timings: the messages of etmpc carry none).

    Examples
    --------
    >>> short_message(ValueError("bad plant <function f at 0x7f3a2c>\\nsecond line"))
    'bad plant <function f>'
    >>> len(short_message(RuntimeError("x" * 500)))
    100
    """
    lines = str(exc).strip().splitlines()
    text = _ADDRESS.sub("", lines[0].strip()) if lines else ""
    return text if len(text) <= limit else text[: limit - 1] + "\u2026"


def _failure_kind(exc: BaseException) -> str:
    """The exception's class, with its ``status`` if it has one (``"SolveError (infeasible)"``)."""
    status = getattr(exc, "status", None)
    return type(exc).__name__ + (f" ({status})" if status else "")


_KIND = re.compile(r"^([A-Za-z_]\w*(?: \((?:[^()]|\([^()]*\))*\))?)(?:: |$)")


def failure_kind(failure: str) -> str:
    """The kind of a stored failure string (as :func:`failure_reason` made it): ``"<class> (<status>)"``,
    or ``""`` for a reason of ``failed_if`` (which is its own kind), for tables that keep only the string.

    Examples
    --------
    >>> failure_kind("SolveError (event: infeasible): NMPC OCP not solved at x = [1.0], k = 3")
    'SolveError (event: infeasible)'
    >>> failure_kind("left X (periodic and event)"), failure_kind("")
    ('', '')
    """
    m = _KIND.match(failure or "")
    return m.group(1) if m else ""


def failure_reason(exc: BaseException) -> tuple[str, str]:
    """``(failure, kind)`` of a run that raised ``exc``: ``"<kind>: <first line of the message>"`` and
    ``"<class> (<status>)"`` (the message is left out when empty or the same as the status).

    Examples
    --------
    >>> from etmpc.errors import SolveError
    >>> failure_reason(SolveError("NMPC OCP not solved at x = [1.0], k = 3", status="infeasible"))
    ('SolveError (infeasible): NMPC OCP not solved at x = [1.0], k = 3', 'SolveError (infeasible)')
    >>> failure_reason(ZeroDivisionError())
    ('ZeroDivisionError', 'ZeroDivisionError')
    """
    kind = _failure_kind(exc)
    message = short_message(exc)
    if not message or message == str(getattr(exc, "status", None) or ""):
        return kind, kind
    return f"{kind}: {message}", kind


def _nan_metric(metrics: Mapping[str, Any]) -> str | None:
    """``"nan metric 'x'"`` for the first real-valued metric that is NaN, else ``None``."""
    for name, value in metrics.items():
        if isinstance(value, (Real, np.number)) and not isinstance(value, (bool, np.bool_)) and value != value:
            return f"nan metric {name!r}"
    return None


def _one(run: Callable[[int], Mapping[str, Any]], seed: int,
         failed_if: Callable[[Mapping[str, Any]], str | None] | None) -> SeedRun:
    """``run(seed)`` as a :class:`SeedRun`: a failure of :data:`~etmpc.errors.RUN_FAILURES` or a NaN
    metric is recorded; anything else (a programming error) is raised."""
    try:
        metrics = dict(run(seed))
    except RUN_FAILURES as exc:
        if not is_run_failure(exc):
            raise
        failure, kind = failure_reason(exc)
        return SeedRun(seed, {}, failure, kind)
    reason = _nan_metric(metrics) or (failed_if(metrics) if failed_if is not None else None)
    return SeedRun(seed, metrics, reason or "")


def _show_progress(progress: bool | None) -> bool:
    env = os.environ.get("ETMPC_PROGRESS")
    if env in ("0", "1"):
        return env == "1"
    if progress is not None:
        return bool(progress)
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def run_seeds(run: Callable[[int], Mapping[str, Any]], seeds: int | Sequence[int] = 20, *,
              first_seed: int = 0, n_jobs: int | None = None,
              failed_if: Callable[[Mapping[str, Any]], str | None] | None = None,
              progress: bool | None = None, timeout: float | None = None) -> SeedSummary:
    """Run ``run(seed)`` for every seed, in parallel, and summarise.

    Parameters
    ----------
    run : callable
        ``run(seed) -> {metric: number}``. It builds what it needs itself (a
        worker process gets a pickled copy; CasADi solvers do not travel well:
        build them inside ``run`` or in an importable function).
    seeds : int or sequence of int
        A count (``first_seed, first_seed + 1, ...``; at least 20 for a result
        in the book) or the seeds themselves.
    n_jobs : int, optional
        Worker processes; default all cores (``os.cpu_count()``). 1 runs in this
        process.
    failed_if : callable, optional
        ``failed_if(metrics) -> reason or None``: flags a run that returned but
        failed (e.g. a constraint violation); it is counted as a failure. (A
        NaN metric is a failure before ``failed_if`` is asked.)
    progress : bool, optional
        See the module docstring.
    timeout : float, optional
        Seconds a run may take (``None``: no limit). A run that takes longer
        is stopped and recorded as the failure ``"timeout: no result within
        <timeout> s"``. With a timeout the runs go to worker processes even
        when ``n_jobs == 1`` (a hung run can only be stopped by ending its
        process); the other runs are not affected.

    Returns
    -------
    SeedSummary

    Raises
    ------
    Exception
        What ``run`` raises outside :data:`etmpc.errors.RUN_FAILURES` (a
        programming error), or what ``failed_if`` raises: the sweep stops.

    Notes
    -----
    A worker process that dies takes the runs it was running with it: those
    are run again one at a time in a fresh process, so that only the run that
    kills its worker is recorded, as ``"worker crashed: ..."``; the runs that
    finished are kept.

    See Also
    --------
    etmpc.analysis.sweep.run_sweep : the same over a grid of parameters, as a table, on
        this machine or on a dask cluster.

    Examples
    --------
    >>> s = run_seeds(lambda k: {"x": k}, 5, n_jobs=1, failed_if=lambda m: "odd" if m["x"] % 2 else None)
    >>> s.fmt("x"), s.failure_text()
    ('2 [0, 4]', '2 of 5 seeds failed: odd (seeds 1, 3)')
    """
    if not callable(run):
        raise TypeError(f"run must be callable, got {type(run).__name__}")
    seed_list = _seed_list(seeds, first_seed)
    n_jobs = (os.cpu_count() or 1) if n_jobs is None else positive_int("n_jobs", n_jobs)
    timeout = None if timeout is None else positive_scalar("timeout", timeout)
    runs = _run_jobs([(run, s) for s in seed_list], failed_if, n_jobs=n_jobs,
                     show=_show_progress(progress), desc="seeds", timeout=timeout)
    return SeedSummary(tuple(runs))


def _seed_list(seeds: int | Sequence[int], first_seed: int = 0) -> list[int]:
    """The seeds of a count (``first_seed, first_seed + 1, ...``) or of a sequence (checked:
    non-negative integers, distinct, not empty)."""
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        return list(range(nonnegative_int("first_seed", first_seed),
                          first_seed + positive_int("seeds", seeds)))
    seed_list = [nonnegative_int("seed", s) for s in seeds]
    if not seed_list:
        raise ValueError("seeds must not be empty")
    if len(set(seed_list)) != len(seed_list):
        raise ValueError("seeds must be distinct")
    return seed_list


def _run_jobs(jobs: Sequence[tuple[Callable[[int], Mapping[str, Any]], int]],
             failed_if: Callable[[Mapping[str, Any]], str | None] | None, *,
             n_jobs: int, show: bool, desc: str, timeout: float | None = None) -> list[SeedRun]:
    """``[SeedRun of run(seed) for (run, seed) in jobs]``, in the order of ``jobs``.

    In this process when ``n_jobs == 1`` or there is one job (and no
    ``timeout``), else in ``n_jobs`` joblib worker processes; a tqdm bar
    labelled ``desc`` when ``show``. If a worker dies, the runs that finished
    are kept and the others go to :func:`_resilient_runs`; with a ``timeout``
    every run goes there.
    """
    bar = None
    if show:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc=desc)
    try:
        if timeout is None and (n_jobs == 1 or len(jobs) == 1):
            out = []
            for run, s in jobs:
                out.append(_one(run, s, failed_if))
                _tick(bar)
            return out
        done: list[SeedRun] = []
        if timeout is None:
            from joblib import Parallel, delayed
            from joblib.externals.loky.process_executor import BrokenProcessPool

            par = Parallel(n_jobs=n_jobs, return_as="generator")   # results in the order of the jobs
            try:
                for r in par(delayed(_one)(run, s, failed_if) for run, s in jobs):
                    done.append(r)
                    _tick(bar)
                return done
            except BrokenProcessPool:   # a worker died (TerminatedWorkerError): keep what finished
                pass
        rest = _resilient_runs(jobs[len(done):], failed_if, n_jobs=n_jobs, timeout=timeout, bar=bar)
        return done + rest
    finally:
        if bar is not None:
            bar.close()


def _tick(bar: Any) -> None:
    if bar is not None:
        bar.update(1)


def _crash_failure(exc: BaseException) -> str:
    return f"worker crashed: {type(exc).__name__}: {short_message(exc)}"


def _warm() -> None:
    """A worker's first task: import etmpc, so that a run's timeout does not count the start-up."""
    import etmpc  # noqa: F401


def _executor(width: int):
    """A fresh loky pool of ``width`` started workers (not joblib's shared, reusable one)."""
    from joblib.externals.loky import ProcessPoolExecutor

    try:   # the thread limits joblib gives its workers (cpu_count() // n_jobs)
        from joblib._parallel_backends import LokyBackend

        env = LokyBackend()._prepare_worker_env(n_jobs=width)
    except Exception:  # noqa: BLE001 - a private joblib helper: without it, the workers' defaults
        env = None
    executor = ProcessPoolExecutor(max_workers=width, env=env)
    for fut in [executor.submit(_warm) for _ in range(width)]:
        fut.result()
    return executor


def _resilient_runs(jobs: Sequence[tuple[Callable, int]], failed_if: Callable | None, *, n_jobs: int,
                    timeout: float | None, bar: Any = None) -> list[SeedRun]:
    """The SeedRuns of ``jobs`` in worker processes, so that one run cannot lose the others.

    At most ``n_jobs`` runs are in flight, each started when submitted, so its
    deadline is ``timeout`` after its submission; a run past it is recorded
    as ``"timeout: ..."`` and the workers are restarted (the runs that were in
    flight with it are run again). A worker that dies breaks the pool: the runs
    in flight then are run again one at a time, where a crash names its run
    (``"worker crashed: ..."``).
    """
    from joblib.externals.loky.process_executor import BrokenProcessPool

    results: dict[int, SeedRun] = {}

    def batch(indices: Sequence[int], width: int, isolated: bool) -> list[int]:
        """Run ``indices``; returns those in flight when a worker died (unless ``isolated``)."""
        queue, running, suspects = deque(indices), {}, []
        executor = _executor(width)
        while queue or running:
            while queue and len(running) < width:
                i = queue.popleft()
                run, seed = jobs[i]
                running[executor.submit(_one, run, seed, failed_if)] = (i, time.monotonic(), executor)
            wait_for = None if timeout is None else \
                max(0.0, min(t0 for _, t0, _ in running.values()) + timeout - time.monotonic())
            finished, _ = _wait(list(running), wait_for)
            for fut in finished:
                i, _, pool = running.pop(fut)
                try:
                    results[i] = fut.result()
                    _tick(bar)
                except BrokenProcessPool as exc:   # the pool is broken: a fresh one for what follows
                    if isolated:
                        results[i] = SeedRun(jobs[i][1], {}, _crash_failure(exc), "worker crashed")
                        _tick(bar)
                    else:
                        suspects.append(i)
                    if pool is executor:   # the first of its futures to fail
                        executor.shutdown(wait=False, kill_workers=True)
                        executor = _executor(width)
            if timeout is not None:
                now = time.monotonic()
                late = [f for f, (_, t0, _) in running.items() if now - t0 >= timeout]
                if late:
                    for fut in late:
                        i, _, _ = running.pop(fut)
                        results[i] = SeedRun(jobs[i][1], {}, f"timeout: no result within {timeout:g} s",
                                             "timeout")
                        _tick(bar)
                    queue.extendleft(sorted((i for i, _, _ in running.values()), reverse=True))   # run again
                    running = {}
                    executor.shutdown(wait=True, kill_workers=True)
                    executor = _executor(width)
        executor.shutdown(wait=True)
        return suspects

    suspects = batch(range(len(jobs)), n_jobs, isolated=n_jobs == 1)
    if suspects:
        batch(sorted(suspects), 1, isolated=True)
    return [results[i] for i in range(len(jobs))]


def _wait(futures: list, timeout: float | None):
    from concurrent.futures import FIRST_COMPLETED, wait

    return wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)


def split_schemes(summary: SeedSummary, schemes, *, first: Mapping | None = None,
                  failed_if: Callable[[Mapping[str, Any]], str | None] | None = None) -> dict[str, SeedSummary]:
    """One :class:`SeedSummary` per scheme from runs whose metrics are keyed ``"<scheme>|<metric>"``.

    For :func:`run_seeds` jobs that run every scheme of a seed at once (the same
    disturbance draws for all): ``summary`` holds such runs; each scheme gets the
    runs' metrics of its prefix, a run's failure counting for every scheme.
    ``first``: optional ``{scheme: (seed, metrics)}`` of runs made elsewhere (a
    representative run), put in front. ``failed_if(metrics) -> reason or None``
    flags a scheme's run as failed (e.g. it left the constraint set).
    """
    out = {}
    for name in schemes:
        runs = []
        if first is not None and name in first:
            seed, metrics = first[name]
            runs.append(SeedRun(seed, metrics, _nan_metric(metrics) or
                                ((failed_if(metrics) or "") if failed_if else "")))
        for r in summary.runs:
            metrics = {k.split("|", 1)[1]: v for k, v in r.metrics.items() if k.startswith(name + "|")}
            flag = (failed_if(metrics) or "") if (failed_if and metrics) else ""
            runs.append(SeedRun(r.seed, metrics, r.failure or flag, r.kind if r.failure else ""))
        out[name] = SeedSummary(tuple(runs))
    return out
