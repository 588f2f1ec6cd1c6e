"""Runs of the examples in worker processes: perturbed runs over seeds, readings of a rule.

CasADi solvers do not pickle, so a worker process builds the example itself,
once (:func:`example`, cached per process), from its name and overrides. The
module-level functions here are what :func:`etmpc.analysis.run_seeds` and
:func:`reading_runs` send to the workers:

* :func:`perturbed_metrics` ``(seed, name, gamma=...)``: the periodic and the
  event-triggered closed loop from the same seeded disturbance; OCP solves,
  cost ratio, the smallest constraint margin. Pass it to ``run_seeds`` as a
  ``functools.partial``; :func:`left_X` is its ``failed_if``.
* :func:`reading_runs` ``(name, axes)``: the event-triggered run under every
  reading of a grid of :class:`~etmpc.analysis.Axis` (each example's
  ``reading_config`` turns a reading into the run's effective parameters; equal
  ones are run once), in parallel; :meth:`ReadingRuns.evaluate` is the
  ``evaluate`` of :func:`~etmpc.analysis.explore_readings`.
* :func:`first_unit_interval`, :func:`solve_fraction`, :func:`far_near_rates`:
  what the claims of Section 3.6 are about, from a run's :class:`RunSummary`.
"""

from __future__ import annotations

import functools
import itertools
import os
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import RUN_FAILURES, is_run_failure
from ._common import Case
from .design import event_and_periodic

__all__ = ["ReadingRuns", "RunSummary", "example", "far_near_rates", "finished_runs", "first_unit_interval",
           "left_X", "perturbed_metrics", "reading_runs", "run_summary", "solve_fraction"]

#: A constraint margin below ``-MARGIN_TOL`` counts as leaving ``X`` (solver accuracy).
MARGIN_TOL = 1e-9


def _makers() -> dict[str, Callable[..., Any]]:
    from .arm import make_arm
    from .pendulums import make_pendulums
    from .pwa import make_pwa
    from .vehicle import make_vehicle

    return {"arm": make_arm, "vehicle": make_vehicle, "pendulums": make_pendulums, "pwa": make_pwa}


@functools.lru_cache(maxsize=None)
def _built(name: str, overrides: tuple) -> Any:
    makers = _makers()
    if name not in makers:
        raise ValueError(f"unknown example {name!r}; the examples are {sorted(makers)}")
    return makers[name](**dict(overrides))


def example(name: str, **overrides: Any) -> Any:
    """``make_<name>(**overrides)``, built once per process (cached on the name and the overrides).

    Examples
    --------
    >>> example("pwa") is example("pwa")
    True
    """
    return _built(name, tuple(sorted(overrides.items())))


def perturbed_metrics(seed: int, name: str, *, gamma: float, tightened: bool = False, overrides: tuple = (),
                      rule: tuple = (), steps: int | None = None) -> dict[str, float]:
    """The periodic and the event-triggered run of example ``name`` from one seed.

    An event-triggered run that re-solved at every step *is* the periodic run
    (the same evaluations at the same states, from the same cold start and
    disturbance draws), so the periodic scheme is run only when the event run
    skipped a step.

    Parameters
    ----------
    seed : int
        Seed of the disturbance (the same for both schemes).
    name : str
        ``"arm"``, ``"vehicle"`` or ``"pwa"``.
    gamma : float
        The disturbance level of :class:`~etmpc.examples.Case`.
    tightened : bool
        The tightened OCP (the arm only).
    overrides : tuple of (name, value)
        Parameters of the example (``make_<name>(**dict(overrides))``).
    rule : tuple of (name, value)
        Options of the event rule (``ex.event_rule(**dict(rule))``).
    steps : int, optional
        Default the example's.

    Returns
    -------
    dict
        ``event solves``, ``periodic solves``, ``cost ratio`` (event / periodic),
        ``margin`` (the smallest constraint margin of the two runs, ``< 0``: left
        ``X``), ``event margin``, ``periodic margin``, and of the event run the
        ``final distance`` to ``x_d`` and the ``tail distance`` (its largest value
        over the last third of the run).
    """
    ex = example(name, **dict(overrides))
    case = Case(gamma, tightened=tightened)
    # the periodic run is made only when the event run skipped a step (else it is the periodic run)
    ev, per = event_and_periodic(lambda r: ex.run(r, case, steps=steps, seed=seed), ex.event_rule(**dict(rule)))
    m_per, m_ev = ex.constraint_margin(per), ex.constraint_margin(ev)
    d = np.asarray(ex.distance(ev))
    return {"event solves": ev.n_evaluations, "periodic solves": per.n_evaluations,
            "cost ratio": ex.cost(ev) / ex.cost(per), "margin": min(m_per, m_ev), "event margin": m_ev,
            "periodic margin": m_per, "final distance": float(d[-1]),
            "tail distance": float(d[(2 * (d.size - 1)) // 3:].max())}


def left_X(metrics: Mapping[str, float]) -> str | None:
    """``failed_if`` for :func:`perturbed_metrics`: which run left ``X`` (margin ``< -MARGIN_TOL``), or ``None``."""
    left = [s for s in ("periodic", "event") if metrics[f"{s} margin"] < -MARGIN_TOL]
    return f"left X ({' and '.join(left)})" if left else None


# ---------------------------------------------------------------- readings


@dataclass(frozen=True)
class RunSummary:
    """What a claim about one event-triggered run needs.

    Attributes
    ----------
    steps : int
    n_evaluations : int
    instants : tuple of int
        The triggering instants ``k_0, k_1, ...``.
    distance : tuple of float
        ``||x(k) - x_d||`` for ``k = 0..steps`` (the example's ``distance``).
    margin : float
        The smallest constraint margin (``< 0``: the run left ``X``).
    """

    steps: int
    n_evaluations: int
    instants: tuple
    distance: tuple
    margin: float


def run_summary(name: str, overrides: tuple, config: tuple, seed: int | None, steps: int | None) -> RunSummary:
    """The event-triggered run of example ``name`` under one reading's effective parameters ``config``
    (``ex.reading_config(...)``); a failure raises."""
    ex = example(name, **dict(overrides))
    c = dict(config)
    extra = {"L_f": c["L_f"]} if c.get("tightened") else {}
    r = ex.run(ex.event_rule(**dict(c["rule"])), Case(c["gamma"], tightened=c["tightened"]), steps=steps,
               seed=seed, **extra)
    return RunSummary(r.steps, int(r.n_evaluations), tuple(int(k) for k in r.trigger_instants),
                      tuple(float(d) for d in ex.distance(r)), float(ex.constraint_margin(r)))


def _summary(name: str, overrides: tuple, config: tuple, seed: int | None, steps: int | None) -> RunSummary | str:
    """One reading's event-triggered run (in a worker); a failure comes back as its message."""
    try:
        return run_summary(name, overrides, config, seed, steps)
    except RUN_FAILURES as exc:   # a failed reading is reported, not dropped; a bug is raised
        if not is_run_failure(exc):
            raise
        return f"{type(exc).__name__}: {exc}"


@dataclass(frozen=True)
class ReadingRuns:
    """The runs of :func:`reading_runs`, by reading.

    Attributes
    ----------
    axes : tuple of Axis
    configs : mapping
        Reading (the tuple of its option labels, in axis order) -> effective
        parameters, or the message of why the reading has none.
    summaries : mapping
        Effective parameters -> :class:`RunSummary`, or the failure message.
    inferred : mapping
        Effective parameters whose run was not made -> the parameters of the run
        it equals (see :func:`reading_runs`).
    """

    axes: tuple
    configs: Mapping[tuple, Any]
    summaries: Mapping[tuple, Any]
    inferred: Mapping[tuple, tuple]

    @property
    def n_runs(self) -> int:
        """Distinct effective parameters (readings with equal ones share one)."""
        return len(self.summaries)

    @property
    def n_made(self) -> int:
        """Runs actually made (:attr:`n_runs` less the :attr:`inferred` ones)."""
        return len(self.summaries) - len(self.inferred)

    def summary(self, **reading: Any) -> RunSummary:
        """The run of one reading (keywords: axis name -> option *value*); raises if it failed."""
        labels = []
        for a in self.axes:
            match = [lab for lab, v in a.options if _same(v, reading[a.name])]
            labels.append(match[0])
        config = self.configs[tuple(labels)]
        if isinstance(config, str):
            raise ValueError(config)
        out = self.summaries[config]
        if isinstance(out, str):
            raise RuntimeError(out)
        return out

    def evaluate(self, metric: Callable[..., Any], **kwargs: Any) -> Callable[..., Any]:
        """``evaluate(**reading) -> metric(summary, **kwargs)`` for :func:`~etmpc.analysis.explore_readings`.

        Keywords of the reading that are not axes of the runs are passed to
        ``metric`` (e.g. where "near the target" begins).
        """
        names = {a.name for a in self.axes}

        def evaluate(**reading: Any) -> Any:
            run = self.summary(**{k: v for k, v in reading.items() if k in names})
            return metric(run, **kwargs, **{k: v for k, v in reading.items() if k not in names})

        return evaluate


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b) and type(a) is type(b)
    except (TypeError, ValueError):   # arrays and the like compare elementwise
        return a is b


#: Options of the rule that it consults only at ``j >= 2`` (``m >= 1``).
_LATE = ("form", "states")


def _early(config: tuple) -> tuple:
    """``config`` without the rule options that matter only at ``j >= 2``."""
    return tuple((k, tuple(o for o in v if o[0] not in _LATE) if k == "rule" else v) for k, v in config)


def _every_step(out: Any) -> bool:
    return isinstance(out, RunSummary) and len(out.instants) == out.steps


def reading_runs(name: str, axes: Sequence[Any], *, overrides: tuple = (), seed: int | None = None,
                 steps: int | None = None, n_jobs: int | None = None) -> ReadingRuns:
    """The event-triggered run of example ``name`` under every reading of ``axes``, in parallel.

    Each reading (one option per axis) becomes the effective parameters of a run
    by ``ex.reading_config(**{axis.name: value})`` (in this process; a reading
    it refuses is recorded with the reason); equal parameters are run once, in
    worker processes (joblib; ``n_jobs`` default all cores), each building the
    example once.

    One more saving, exact: the form of (3.29b) and the states of the sums
    (3.29a) enter the rule only at ``j >= 2`` (at ``j = 1`` the sum is
    ``Lbar(||x_{k_i}||)`` for both and (3.29b) is not checked). So the runs that
    differ only in those options are made for one of them first; where that run
    re-solved at every step (every check at ``j = 1``), the others are the same
    run step by step and are not made again (:attr:`ReadingRuns.inferred`).

    Parameters
    ----------
    name : str
        ``"arm"`` or ``"vehicle"``.
    axes : sequence of Axis
        Their names are keywords of the example's ``reading_config``.
    overrides : tuple of (name, value)
        Parameters of the example.
    seed : int, optional
        The disturbance seed (default the example's representative seed).
    steps : int, optional
    n_jobs : int, optional

    Returns
    -------
    ReadingRuns
    """
    from joblib import Parallel, delayed

    axes = tuple(axes)
    ex = example(name, **dict(overrides))
    configs: dict[tuple, Any] = {}
    for combo in itertools.product(*[a.options for a in axes]):
        labels = tuple(lab for lab, _ in combo)
        try:
            configs[labels] = ex.reading_config(**{a.name: v for a, (_, v) in zip(axes, combo)})
        except (TypeError, ValueError) as exc:
            configs[labels] = f"{type(exc).__name__}: {exc}"
    unique = list(dict.fromkeys(c for c in configs.values() if not isinstance(c, str)))
    n_jobs = (os.cpu_count() or 1) if n_jobs is None else n_jobs

    def run_all(batch: list) -> dict:
        if n_jobs == 1 or len(batch) <= 1:
            outs = [_summary(name, overrides, c, seed, steps) for c in batch]
        else:
            outs = Parallel(n_jobs=n_jobs)(delayed(_summary)(name, overrides, c, seed, steps) for c in batch)
        return dict(zip(batch, outs))

    first = {}
    for c in unique:
        first.setdefault(_early(c), c)
    summaries = run_all(list(first.values()))
    inferred = {c: first[_early(c)] for c in unique if c not in summaries and _every_step(summaries[first[_early(c)]])}
    summaries.update(run_all([c for c in unique if c not in summaries and c not in inferred]))
    summaries.update({c: summaries[rep] for c, rep in inferred.items()})
    return ReadingRuns(axes, configs, {c: summaries[c] for c in unique}, inferred)


def first_unit_interval(run: RunSummary) -> int:
    """The first triggering instant followed by another one step later (``steps`` if none).

    Until then every inter-calculation time is ``> 1``.
    """
    k = np.asarray(run.instants)
    ones = k[:-1][np.diff(k) == 1]
    return int(ones[0]) if ones.size else int(run.steps)


def solve_fraction(run: RunSummary) -> float:
    """OCP solves per step (``1``: as many as the periodic scheme)."""
    return run.n_evaluations / run.steps


def far_near_rates(run: RunSummary, near: float = 0.5) -> tuple[float, float]:
    """OCP solves per step while far from the target and while near it.

    ``near`` is where "near" begins, as a fraction of the initial distance
    (``distance(k) <= near * distance(0)``); each step ``k = 0..steps-1`` counts
    in the region of ``distance(k)``. ``nan`` for a region with no step.
    """
    d = np.asarray(run.distance[:-1])
    fired = np.zeros(run.steps, dtype=bool)
    fired[list(run.instants)] = True
    is_near = d <= near * d[0]
    rate = [float(fired[m].mean()) if m.any() else float("nan") for m in (~is_near, is_near)]
    return rate[0], rate[1]


def finished_runs(summary: Any) -> Any:
    """The runs of a :class:`~etmpc.analysis.SeedSummary` that finished, failed or not by ``failed_if``.

    ``run_seeds(..., failed_if=left_X)`` counts a run that left ``X`` as a
    failure and leaves its metrics out of the statistics; this summary keeps
    them in (a run that raised, e.g. a solver failure, has no metrics and stays
    a failure), so that a claim about every run that finished can be judged.
    """
    from ..analysis import SeedRun, SeedSummary

    return SeedSummary(tuple(SeedRun(r.seed, r.metrics, "" if r.metrics else r.failure) for r in summary.runs))
