"""A "schemes x cases" runner: every trigger scheme on every case, as a tidy table.

A chapter compares trigger schemes (time-triggered, event-triggered, ...) on
several cases (nominal, perturbed, ...). :func:`run_grid` runs each pair once,
in a stated order, through a ``run(rule, case)`` callable the example provides,
and returns a :class:`GridResult`: the results keyed by ``(case, scheme)`` and
one :class:`GridRow` per run (OCP solves, cost, cost ratio to a baseline scheme
of the same case, final ``||x||``, any extra metrics). A run that fails is kept
as a row with its error, not dropped. No pandas: the rows are frozen records and
:meth:`GridResult.to_text` prints them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Iterator

import numpy as np

from .._validation import check_callable, check_choice
from ..errors import SolveError

__all__ = ["GridResult", "GridRow", "run_grid"]

Key = tuple[str, str]


@dataclass(frozen=True)
class GridRow:
    """One run of a grid: a case under a scheme.

    Attributes
    ----------
    case, scheme : str
        The labels the grid was given.
    n_evaluations : int or None
        Controller evaluations (OCP solves); ``None`` if the run failed.
    cost : float or None
        ``cost(result)``; ``None`` without a ``cost`` callable or if the run failed.
    cost_ratio : float or None
        ``cost / cost of the baseline scheme on the same case``; ``None`` when
        either is missing (no ``cost``, no baseline, a failed run).
    final_norm : float or None
        ``||x(T)||`` (Euclidean) of the last state; ``None`` if the run failed.
    metrics : mapping of str to object
        The extra metrics, by name (read-only); also ``row[name]``.
    error : str or None
        ``"ExceptionType: message"`` if the run failed, else ``None``.
    """

    case: str
    scheme: str
    n_evaluations: int | None
    cost: float | None
    cost_ratio: float | None
    final_norm: float | None
    metrics: Mapping[str, Any] = field(default_factory=dict)
    error: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "metrics", MappingProxyType(dict(self.metrics)))

    @property
    def ok(self) -> bool:
        """True if the run finished."""
        return self.error is None

    def __getitem__(self, name: str) -> Any:
        """The extra metric ``name``."""
        if name not in self.metrics:
            raise KeyError(f"no metric {name!r}; the grid has {list(self.metrics)}")
        return self.metrics[name]


@dataclass(frozen=True, eq=False)
class GridResult(Mapping):
    """The runs of :func:`run_grid`: a read-only mapping ``(case, scheme) -> result``.

    Only finished runs are keys; a failed run is in :attr:`rows` (with its
    ``error``) and in :attr:`failures`, and ``grid[key]`` raises ``KeyError``
    naming the error.

    Attributes
    ----------
    rows : tuple of GridRow
        One row per run, in the order the runs were made.
    cases, schemes : tuple of str
        The labels, in the order given.
    baseline : str or None
        The scheme the cost ratios refer to.
    results : mapping
        ``(case, scheme) -> result`` of the finished runs, in run order.
    failures : mapping
        ``(case, scheme) -> exception`` of the failed runs.
    """

    rows: tuple[GridRow, ...]
    cases: tuple[str, ...]
    schemes: tuple[str, ...]
    baseline: str | None
    results: Mapping[Key, Any]
    failures: Mapping[Key, BaseException]

    def __getitem__(self, key: Key) -> Any:
        if key in self.results:
            return self.results[key]
        if key in self.failures:
            exc = self.failures[key]
            raise KeyError(f"run {key} failed: {type(exc).__name__}: {exc}")
        raise KeyError(f"no run {key!r}; keys are (case, scheme) with cases {list(self.cases)} "
                       f"and schemes {list(self.schemes)}")

    def __iter__(self) -> Iterator[Key]:
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    def for_case(self, case: str) -> dict[str, Any]:
        """``scheme -> result`` of the finished runs of one case (scheme order)."""
        if case not in self.cases:
            raise KeyError(f"no case {case!r}; the cases are {list(self.cases)}")
        return {s: self.results[(case, s)] for s in self.schemes if (case, s) in self.results}

    def row(self, case: str, scheme: str) -> GridRow:
        """The row of ``(case, scheme)`` (also for a failed run)."""
        for r in self.rows:
            if (r.case, r.scheme) == (case, scheme):
                return r
        raise KeyError(f"no run ({case!r}, {scheme!r})")

    def to_text(self, spec: str = ".4g") -> str:
        """The rows as a fixed-width text table (numbers formatted with ``spec``).

        Columns: case, scheme, solves, cost, ratio (to the baseline), final
        ``||x||``, the metrics, and an error column if any run failed.
        """
        metric_names = list(dict.fromkeys(n for r in self.rows for n in r.metrics))
        head = ["case", "scheme", "solves", "cost", "ratio", "final ||x||", *metric_names]
        failed = any(not r.ok for r in self.rows)
        if failed:
            head.append("error")

        def cell(v: Any) -> str:
            if v is None:
                return "-"
            if isinstance(v, (bool, np.bool_)):
                return str(bool(v))
            if isinstance(v, (int, np.integer)):
                return str(int(v))
            if isinstance(v, (float, np.floating)):
                return format(float(v), spec)
            return str(v)

        body = []
        for r in self.rows:
            line = [r.case, r.scheme, r.n_evaluations, r.cost, r.cost_ratio, r.final_norm,
                    *(r.metrics.get(n) for n in metric_names)]
            body.append([cell(v) for v in line] + ([r.error or ""] if failed else []))
        widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
        text_cols = {0, 1, len(head) - 1} if failed else {0, 1}

        def fmt(cells: list[str]) -> str:
            out = [c.ljust(w) if i in text_cols else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))]
            return "  ".join(out).rstrip()

        lines = [fmt(head), "  ".join("-" * w for w in widths)] + [fmt(b) for b in body]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_text()


def _as_factory(name: str, scheme: Any) -> Callable[[], Any]:
    """A rule (``update`` and ``check``) is used as it is; any other callable is a factory."""
    if hasattr(scheme, "check") and hasattr(scheme, "update"):
        return lambda: scheme
    if callable(scheme):
        return scheme
    raise TypeError(f"scheme {name!r} must be a trigger rule (with update/check) or a zero-argument "
                    f"callable returning one, got {type(scheme).__name__}")


def _labels(name: str, mapping: Mapping[str, Any]) -> tuple[str, ...]:
    if not isinstance(mapping, Mapping) or not mapping:
        raise ValueError(f"{name} must be a non-empty dict label -> value, got {mapping!r}")
    labels = tuple(mapping)
    bad = [lab for lab in labels if not isinstance(lab, str)]
    if bad:
        raise TypeError(f"{name} labels must be strings, got {bad!r}")
    return labels


def run_grid(
    schemes: Mapping[str, Any],
    cases: Mapping[str, Any],
    run: Callable[[Any, Any], Any],
    *,
    baseline: str | None = None,
    cost: Callable[[Any], float] | None = None,
    metrics: Mapping[str, Callable[[Any], Any]] | None = None,
    order: str = "case",
    catch: tuple[type[BaseException], ...] = (SolveError, FloatingPointError),
) -> GridResult:
    """Run every scheme on every case: ``result = run(rule, case)``.

    Parameters
    ----------
    schemes : dict of str to rule or callable
        Label -> a trigger rule (an object with ``update`` and ``check``, used as
        it is: the rules of :mod:`etmpc.triggering` keep their per-interval state
        in what ``update`` returns, so one object serves every run) or a
        zero-argument factory called once per run (for a rule that keeps state).
    cases : dict of str to object
        Label -> whatever ``run`` needs to know about the case (a disturbance
        level, an initial state, a small dataclass).
    run : callable
        ``run(rule, case) -> result``; the result needs ``x`` (states, the last
        row is ``x(T)``) and ``n_evaluations``, as :class:`ClosedLoopResult` and
        :class:`DecentralizedResult` have.
    baseline : str, optional
        The scheme the cost ratios refer to; default the first scheme.
    cost : callable, optional
        ``cost(result) -> float`` (e.g. ``lambda r: r.stage_cost(Q, R)``).
    metrics : dict of str to callable, optional
        Extra columns, ``name -> metric(result)``.
    order : {"case", "scheme"}
        The outer loop: ``"case"`` runs every scheme on the first case, then on
        the next; ``"scheme"`` runs the first scheme on every case first. Runs
        that share a warm-started solver depend on this order, and the rows
        come in it.
    catch : tuple of exception types
        Failures recorded as a row with ``error`` instead of raised (default: an
        OCP not solved, a state that became non-finite). Anything else raises.

    Returns
    -------
    GridResult

    Examples
    --------
    >>> import numpy as np
    >>> from etmpc import PeriodicTrigger, simulate, state_feedback
    >>> A, B, K = np.array([[1.1]]), np.array([[1.0]]), np.array([[-0.6]])
    >>> plant = lambda x, u: A @ x + B @ u
    >>> grid = run_grid({"every step": PeriodicTrigger(1), "every 2nd": PeriodicTrigger(2)},
    ...                 {"x0 = 1": np.array([1.0])},
    ...                 lambda rule, x0: simulate(plant, state_feedback(K), rule, x0, 10),
    ...                 cost=lambda r: r.stage_cost(np.eye(1), np.eye(1)))
    >>> [(r.scheme, r.n_evaluations) for r in grid.rows]
    [('every step', 10), ('every 2nd', 5)]
    >>> grid.row("x0 = 1", "every step").cost_ratio
    1.0
    """
    scheme_labels = _labels("schemes", schemes)
    case_labels = _labels("cases", cases)
    factories = {s: _as_factory(s, schemes[s]) for s in scheme_labels}
    check_callable("run", run)
    check_callable("cost", cost, required=False)
    metrics = dict(metrics or {})
    for name, fn in metrics.items():
        check_callable(f"metrics[{name!r}]", fn)
    order = check_choice("order", order, ("case", "scheme"))
    baseline = scheme_labels[0] if baseline is None else check_choice("baseline", baseline, scheme_labels)
    if not (isinstance(catch, tuple) and all(isinstance(c, type) and issubclass(c, BaseException) for c in catch)):
        raise TypeError(f"catch must be a tuple of exception types, got {catch!r}")

    if order == "case":
        keys = [(c, s) for c in case_labels for s in scheme_labels]
    else:
        keys = [(c, s) for s in scheme_labels for c in case_labels]
    results: dict[Key, Any] = {}
    failures: dict[Key, BaseException] = {}
    for c, s in keys:
        try:
            results[(c, s)] = run(factories[s](), cases[c])
        except catch as exc:  # reported in the row, not dropped
            failures[(c, s)] = exc

    costs = {key: (None if cost is None else float(cost(r))) for key, r in results.items()}
    rows = []
    for key in keys:
        c, s = key
        if key in failures:
            exc = failures[key]
            rows.append(GridRow(c, s, None, None, None, None, error=f"{type(exc).__name__}: {exc}"))
            continue
        r = results[key]
        J, J_base = costs[key], costs.get((c, baseline))
        ratio = None if J is None or J_base is None or J_base == 0 else J / J_base
        rows.append(GridRow(
            c, s, int(r.n_evaluations), J, ratio, float(np.linalg.norm(np.asarray(r.x)[-1])),
            {name: fn(r) for name, fn in metrics.items()},
        ))
    return GridResult(rows=tuple(rows), cases=case_labels, schemes=scheme_labels, baseline=baseline,
                      results=MappingProxyType(results), failures=MappingProxyType(failures))
