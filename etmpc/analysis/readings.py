"""The readings explorer: evaluate a claim of the thesis under every plausible reading.

A printed value that the book does not reproduce may be the thesis's error or
the book's misreading. Before a ledger entry says "differs", the plausible
readings of the claim are declared as a grid of :class:`Axis` (formula variants,
which norm, ``Q`` or ``Q~``, DARE or Lyapunov ``P``, the gain sign, units,
measured or predicted states, and **extraction errors in the printed data**:
the text was extracted from a PDF, so a printed number or matrix may have lost
or gained characters), and the claim is evaluated under each combination
(:func:`explore_readings`).

The :class:`ReadingsReport` says which readings reproduce the printed value,
which come closest, and how many hits chance alone would give: a hit among a
thousand tries is evidence only if that expectation is well below one. Its
:meth:`ReadingsReport.verdict` is what the ledger records:

* the literal reading (the first option of every axis) reproduces: ``reproduced``;
* another reading reproduces and chance is small: ``reading-dependent``
  ("reproduces under reading X, not under the printed data");
* otherwise ``differs`` (or ``qualitative-mismatch`` for a claim without a
  number), naming the closest reading, and saying when hits are explained by
  chance.

Chance estimate (numbers): the distinct values tried are treated as if spread
log-uniformly over the decades they span (at least one decade, the printed
value included); the probability that one lands in the printed rounding window
``[p - h, p + h]`` is ``log10((p + h)/(p - h)) / span``, and the expected number of
chance hits is that times the number of distinct values. For a claim with
discrete outcomes, the caller states the probability ``p_single`` that one
reading matches by chance (and says why on the page).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import RUN_FAILURES, is_run_failure
from ..ledger import Printed, Verdict, readings_verdict

__all__ = ["DISTINCT_RTOL", "Axis", "AxisEffect", "DepartureCount", "Reading", "ReadingsReport", "distinct_values",
           "explore_readings"]


@dataclass(frozen=True)
class Axis:
    """One dimension of the readings grid.

    Parameters
    ----------
    name : str
        The keyword under which the option's value is passed to the evaluator.
    options : mapping or sequence of (label, value)
        The readings along this axis; **the first one is the literal reading**
        (the text as printed).
    """

    name: str
    options: tuple

    def __init__(self, name: str, options: Mapping[str, Any] | Sequence[tuple[str, Any]]):
        items = tuple(options.items()) if isinstance(options, Mapping) else tuple(options)
        if not items:
            raise ValueError(f"axis {name!r} needs at least one option (the literal reading first)")
        labels = [str(label) for label, _ in items]
        if len(set(labels)) != len(labels):
            raise ValueError(f"axis {name!r} has repeated labels: {labels}")
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "options", tuple((str(label), value) for label, value in items))

    @property
    def literal(self) -> str:
        """The label of the literal reading."""
        return self.options[0][0]


# ---------------------------------------------------------------- the grid


@dataclass(frozen=True)
class Reading:
    """One point of the grid and what the claim evaluates to there.

    Attributes
    ----------
    choice : tuple of (axis, label)
        The option taken on every axis.
    value : Any
        The evaluated value (``None`` if the evaluation raised).
    hit : bool
        Whether it reproduces the printed value or claim.
    distance : float
        Relative distance to the printed number (or the caller's distance).
    error : str
        The exception message where the evaluation raised, else ``""``.
    """

    choice: tuple
    value: Any
    hit: bool
    distance: float
    error: str = ""

    def departures(self, axes: Sequence[Axis]) -> tuple[tuple[str, str], ...]:
        """The non-literal choices of this reading."""
        literal = {a.name: a.literal for a in axes}
        return tuple((n, lab) for n, lab in self.choice if literal[n] != lab)

    def label(self, axes: Sequence[Axis]) -> str:
        dep = self.departures(axes)
        return "literal (as printed)" if not dep else "; ".join(f"{n}: {lab}" for n, lab in dep)


@dataclass(frozen=True)
class DepartureCount:
    """The readings that depart from the text in exactly ``departures`` places.

    ``chance`` is the expected number of chance hits among them alone (the
    module docstring's estimate over their distinct values), or None where it
    is unknown.
    """

    departures: int
    tried: int
    failed: int
    distinct: int
    hits: int
    chance: float | None


@dataclass(frozen=True)
class AxisEffect:
    """How much one axis of the grid changes the outcome.

    Attributes
    ----------
    axis : str
    options : int
        Options on the axis.
    alone : int
        Distinct outcomes (a failure counts as one) when only this axis varies,
        every other at its literal reading (one at a time).
    lines : int
        Lines of the grid along this axis (one per choice of the other axes).
    changed : int
        Lines along which the outcome changes (to :data:`DISTINCT_RTOL`).
    """

    axis: str
    options: int
    alone: int
    lines: int
    changed: int

    @property
    def inert(self) -> bool:
        """The axis changes the outcome nowhere in the grid."""
        return self.changed == 0

    @property
    def fraction(self) -> float:
        return self.changed / self.lines if self.lines else 0.0


@dataclass(frozen=True)
class ReadingsReport:
    """What :func:`explore_readings` found.

    Attributes
    ----------
    claim : str
    printed : str
        The printed value or claim.
    axes : tuple of Axis
    readings : tuple of Reading
        Every grid point, in grid order (the literal reading first).
    n_distinct : int
        Distinct values among the readings (to :data:`DISTINCT_RTOL`).
    chance : float or None
        Expected number of hits from chance alone (see the module docstring).
    numeric : bool
        Whether the claim is a number.
    chance_threshold : float
        Chance below which a non-literal hit is evidence.
    by_departures : tuple of DepartureCount
        The readings by number of departures from the text (0 is the literal
        reading; 2 are the pairs), each with its own chance estimate.
    effects : tuple of AxisEffect
        Each axis's effect on the outcome: one at a time, and over the grid
        (an axis that changes nothing is reported as such).
    fmt : callable or None
        How a reading's value is printed (default: floats to 4 significant digits).
    """

    claim: str
    printed: str
    axes: tuple
    readings: tuple
    n_distinct: int
    chance: float | None
    numeric: bool
    chance_threshold: float = 0.1
    by_departures: tuple = ()
    effects: tuple = ()
    fmt: Callable[[Any], str] | None = field(default=None, repr=False, compare=False)

    @property
    def literal(self) -> Reading:
        return self.readings[0]

    @property
    def hits(self) -> tuple[Reading, ...]:
        return tuple(r for r in self.readings if r.hit)

    @property
    def failed(self) -> tuple[Reading, ...]:
        """Readings whose evaluation raised (counted, not dropped)."""
        return tuple(r for r in self.readings if r.error)

    def closest(self, n: int = 5) -> tuple[Reading, ...]:
        """The ``n`` readings nearest the printed value, hits and fewest departures first."""
        ok = [r for r in self.readings if not r.error]
        return tuple(sorted(ok, key=lambda r: (not r.hit, r.distance, len(r.departures(self.axes))))[:n])

    @property
    def best(self) -> Reading:
        """The hit with the fewest departures from the literal reading, else the closest reading."""
        if self.hits:
            return min(self.hits, key=lambda r: (len(r.departures(self.axes)), r.distance))
        return self.closest(1)[0]

    def _fmt(self, value: Any) -> str:
        if self.fmt is not None:
            return self.fmt(value)
        if isinstance(value, (float, np.floating)):
            return f"{float(value):.4g}"
        return str(value)

    def summary(self) -> str:
        """One sentence: hits, tries, chance."""
        chance = "n/a" if self.chance is None else f"{self.chance:.2g}"
        return (f"{len(self.hits)} of {len(self.readings)} readings reproduce {self.printed!s} "
                f"({self.n_distinct} distinct values{self._to_tol}, {len(self.failed)} failed; "
                f"chance alone: {chance})")

    @property
    def _to_tol(self) -> str:
        return f" to {DISTINCT_RTOL:.0e}" if self.numeric else ""

    def verdict(self) -> Verdict:
        """The ledger verdict (see the module docstring), with the best reading attached."""
        best = self.best
        label = best.label(self.axes)
        reading = {"best": label, "value": _jsonable(best.value), "hits": len(self.hits),
                   "tried": len(self.readings), "distinct": self.n_distinct,
                   "chance": None if self.chance is None else float(f"{self.chance:.2g}"),
                   "summary": self.summary()}
        if self.literal.hit:
            evidence = f"The literal reading reproduces {self.printed}. {self.summary()}."
        elif self.hits and self.chance is not None and self.chance < self.chance_threshold:
            evidence = (f"Reproduces under the reading '{label}' ({self._fmt(best.value)}), not under the "
                        f"printed data (literal: {self._fmt(self.literal.value)}). {self.summary()}.")
        elif self.hits:
            evidence = (f"The literal reading gives {self._fmt(self.literal.value)}. {self.summary()}: "
                        f"so many hits are what chance gives, so they are not evidence.")
        else:
            gap = f", {best.distance:.1%} away" if self.numeric and np.isfinite(best.distance) else ""
            evidence = (f"The literal reading gives {self._fmt(self.literal.value)}; no reading reproduces "
                        f"{self.printed}; closest: '{label}' ({self._fmt(best.value)}{gap}). {self.summary()}.")
        return readings_verdict(numeric=self.numeric, literal_hit=self.literal.hit, hits=len(self.hits),
                                chance=self.chance, chance_threshold=self.chance_threshold, evidence=evidence,
                                reading=reading)

    def departures_text(self) -> str:
        """A table by number of departures from the text: tries, hits, chance alone."""
        lines = [f"{'departures':>10} {'readings':>9} {'failed':>7} {'distinct':>9} {'hits':>5} {'chance':>8}"]
        for row in self.by_departures:
            chance = "n/a" if row.chance is None else f"{row.chance:.2g}"
            lines.append(f"{row.departures:>10} {row.tried:>9} {row.failed:>7} {row.distinct:>9} "
                         f"{row.hits:>5} {chance:>8}")
        return "\n".join(lines)

    def effects_text(self) -> str:
        """A table per axis: distinct outcomes one at a time, lines of the grid it changes."""
        lines = [f"{'axis':<12} {'options':>7} {'alone':>6} {'changes':>16}  effect"]
        for e in self.effects:
            lines.append(f"{e.axis:<12} {e.options:>7} {e.alone:>6} {e.changed:>7} of {e.lines:<6}  "
                         f"{'changes nothing' if e.inert else f'{e.fraction:.0%} of lines'}")
        return "\n".join(lines)

    @property
    def inert_axes(self) -> tuple[str, ...]:
        """The axes that change the outcome nowhere in the grid."""
        return tuple(e.axis for e in self.effects if e.inert)

    def to_text(self, top: int = 6) -> str:
        """A compact table: the literal reading, then the closest ``top`` readings."""
        rows = [self.literal] + [r for r in self.closest(top) if r is not self.literal]
        lines = [f"readings of {self.claim!r}: printed {self.printed}",
                 f"{'':2}{'value':>10}  {'hit':3}  reading"]
        for r in rows:
            value = "fails" if r.error else self._fmt(r.value)
            lines.append(f"{'':2}{value:>10}  {'yes' if r.hit else 'no':3}  {r.label(self.axes)}")
        lines.append("  " + self.summary())
        return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, (np.floating, float)):
        return float(f"{float(value):.6g}")
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    return str(value) if value is not None else None


DISTINCT_RTOL = 1e-9
"""Two values of readings closer than this (relative) count as one (:func:`distinct_values`)."""


def distinct_values(values: Sequence[float], rtol: float = DISTINCT_RTOL) -> list[float]:
    """The distinct values among ``values``, to the relative tolerance ``rtol``: one per cluster.

    Sorted values are chained into one cluster while each is within
    ``rtol * max(|a|, |b|)`` of the previous one; each cluster is represented by
    its smallest member. Two evaluations of one formula that differ in their
    last bits (another CPU's BLAS kernel, another evaluation order) thus count
    once, and the count does not depend on rounding (a fixed number of
    significant digits would: two values on either side of a rounding boundary
    count twice). Non-finite values count once each kind.

    Examples
    --------
    >>> distinct_values([0.1 + 0.2, 0.3, 0.31, float("inf")])
    [0.3, 0.31, inf]
    >>> len(distinct_values([1.0, 1.0 + 5e-10, 1.0 + 1e-9, 1.0 + 1.5e-9]))   # a chain is one cluster
    1
    """
    if not rtol >= 0:
        raise ValueError(f"rtol must be >= 0, got {rtol!r}")
    vals = [float(v) for v in values]
    ids = _cluster_ids(vals, rtol)
    smallest: dict[int, float] = {}
    for v, i in zip(vals, ids):
        if i >= 0:
            smallest[i] = min(smallest.get(i, v), v)
    out = [smallest[i] for i in sorted(smallest)]
    out += sorted({v for v, i in zip(vals, ids) if i in (-3, -4)})
    if -2 in ids:
        out.append(float("nan"))
    return out


def _cluster_ids(values: Sequence[float], rtol: float = DISTINCT_RTOL) -> list[int]:
    """The cluster of each value: sorted values chained while each is within ``rtol * max(|a|, |b|)`` of
    the previous one, numbered 0, 1, ... in increasing order; NaN is -2, +inf -3, -inf -4."""
    order = sorted(range(len(values)), key=lambda i: (not math.isfinite(values[i]), values[i]
                                                      if not math.isnan(values[i]) else 0.0))
    ids = [0] * len(values)
    cluster, prev = -1, math.nan
    for i in order:
        v = float(values[i])
        if math.isnan(v):
            ids[i] = -2
            continue
        if not math.isfinite(v):
            ids[i] = -3 if v > 0 else -4
            continue
        if cluster < 0 or v - prev > rtol * max(abs(v), abs(prev)):
            cluster += 1
        ids[i] = cluster
        prev = v
    return ids


def _axis_effects(axes: Sequence[Axis], outcome: list[int]) -> tuple[AxisEffect, ...]:
    """:class:`AxisEffect` of every axis, from the outcome ids of the grid (in product order)."""
    grid = np.asarray(outcome).reshape([len(a.options) for a in axes])
    effects = []
    for k, axis in enumerate(axes):
        lines = np.moveaxis(grid, k, -1).reshape(-1, len(axis.options))
        changed = int(np.sum(np.any(lines != lines[:, :1], axis=1)))
        alone = len(set(grid[tuple(slice(None) if j == k else 0 for j in range(len(axes)))].tolist()))
        effects.append(AxisEffect(axis.name, len(axis.options), alone, lines.shape[0], changed))
    return tuple(effects)


def _chance_numeric(values: list[float], printed: Printed) -> float:
    lo, hi = printed.window()
    mags = [abs(v) for v in values + [float(printed)] if np.isfinite(v) and v != 0]
    if lo <= 0 <= hi or not mags:
        return float(len(values))  # a window around zero: no scale to judge against
    span = max(1.0, math.log10(max(mags)) - math.log10(min(mags)))
    p = math.log10(abs(hi) / abs(lo)) / span if lo > 0 else math.log10(abs(lo) / abs(hi)) / span
    return len(values) * abs(p)


def explore_readings(
    evaluate: Callable[..., Any],
    axes: Sequence[Axis],
    printed: Printed | str | float,
    *,
    claim: str = "",
    matches: Callable[[Any], bool] | None = None,
    distance: Callable[[Any], float] | None = None,
    p_single: float | None = None,
    chance_threshold: float = 0.1,
    fmt: Callable[[Any], str] | None = None,
) -> ReadingsReport:
    """Evaluate ``evaluate(**{axis.name: option value})`` over the whole grid.

    Parameters
    ----------
    evaluate : callable
        Returns the claim's value under one reading. An exception of
        :data:`etmpc.errors.RUN_FAILURES` (a solver failure, a value a step
        refuses, a non-finite value) is recorded as a failed reading (counted,
        not dropped); a programming error (``TypeError``, ``NameError``, ...)
        is raised.
    axes : sequence of Axis
        The first option of every axis is the literal reading.
    printed : Printed, float or str
        The printed value. A number (a :class:`~etmpc.ledger.Printed` keeps its
        printed precision) is matched by its rounding window; anything else needs
        ``matches``.
    claim : str
        Words for the table's title.
    matches : callable, optional
        ``matches(value) -> bool`` for a claim that is not a number.
    distance : callable, optional
        ``distance(value) -> float`` to rank non-numeric readings (default 0 for
        a hit, 1 otherwise).
    p_single : float, optional
        For a non-numeric claim: the probability that one reading matches by
        chance (state why on the page); the chance estimate is then
        ``p_single * n_distinct``. Without it the chance is unknown (``None``)
        and a non-literal hit is not taken as evidence.
    chance_threshold : float
        Expected chance hits below which a non-literal hit counts as evidence.
    fmt : callable, optional
        ``fmt(value) -> str`` for the tables and notes (e.g. :func:`etmpc.fmt_small`
        for an error that may sit at rounding level, which must not be printed).

    Returns
    -------
    ReadingsReport
    """
    axes = tuple(axes)
    if not axes or not all(isinstance(a, Axis) for a in axes):
        raise TypeError("axes must be a non-empty sequence of Axis")
    if len({a.name for a in axes}) != len(axes):
        raise ValueError("axis names must be distinct")
    if not callable(evaluate):
        raise TypeError(f"evaluate must be callable, got {type(evaluate).__name__}")
    numeric = matches is None
    if numeric:
        if isinstance(printed, str) and not isinstance(printed, Printed):
            printed = Printed(printed)
        elif not isinstance(printed, Printed):
            printed = Printed(np.format_float_positional(float(printed), trim="-"))
        lo, hi = printed.window()
        p = float(printed)
        matches = lambda v: bool(lo <= float(v) <= hi)  # noqa: E731
        distance = distance or (lambda v: abs(float(v) - p) / abs(p) if p else abs(float(v)))
        text = printed.text
    else:
        distance = distance or (lambda v: 0.0 if matches(v) else 1.0)
        text = str(printed)
    if p_single is not None and not (0.0 <= p_single <= 1.0):
        raise ValueError(f"p_single must be a probability, got {p_single!r}")
    readings = []
    for combo in itertools.product(*[a.options for a in axes]):
        kwargs = {a.name: value for a, (_, value) in zip(axes, combo)}
        choice = tuple((a.name, label) for a, (label, _) in zip(axes, combo))
        try:
            value = evaluate(**kwargs)
            if numeric and not np.isfinite(float(value)):
                raise FloatingPointError(f"non-finite value {value!r}")
            readings.append(Reading(choice, value, bool(matches(value)), float(distance(value))))
        except RUN_FAILURES as exc:   # a failed reading is reported, not dropped; a bug is raised
            if not is_run_failure(exc):
                raise
            readings.append(Reading(choice, None, False, float("inf"), f"{type(exc).__name__}: {exc}"))
    values = [r.value for r in readings if not r.error]
    if not values:
        raise RuntimeError(f"every reading failed (a bug in evaluate?); the first: {readings[0].error}")

    def distinct_and_chance(vals: list) -> tuple[int, float | None]:
        if not vals:
            return 0, (0.0 if numeric or p_single is not None else None)
        if numeric:
            distinct = distinct_values([float(v) for v in vals])
            return len(distinct), _chance_numeric(distinct, printed)
        n = len({repr(v) for v in vals})
        return n, (None if p_single is None else p_single * n)

    n_distinct, chance = distinct_and_chance(values)
    by_k: dict[int, list[Reading]] = {}
    for r in readings:
        by_k.setdefault(len(r.departures(axes)), []).append(r)
    counts = []
    for k in sorted(by_k):
        rs = by_k[k]
        d, c = distinct_and_chance([r.value for r in rs if not r.error])
        counts.append(DepartureCount(k, len(rs), sum(bool(r.error) for r in rs), d, sum(r.hit for r in rs), c))
    if numeric:
        ids = _cluster_ids([float(r.value) if not r.error else math.nan for r in readings])
        outcome = [i if not r.error else -1 for i, r in zip(ids, readings)]
    else:
        keys: dict[str, int] = {}
        outcome = [keys.setdefault(repr(r.value), len(keys)) if not r.error else -1 for r in readings]
    if fmt is not None and not callable(fmt):
        raise TypeError(f"fmt must be callable (value -> str), got {type(fmt).__name__}")
    return ReadingsReport(claim, text, axes, tuple(readings), n_distinct, chance, numeric, chance_threshold,
                          tuple(counts), _axis_effects(axes, outcome), fmt)
