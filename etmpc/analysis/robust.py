"""Verdicts over the book's own choices (issue 22): does a verdict survive every declared choice?

A closed-loop verdict ("the event trigger saves no solves", "the rule updates at
every step") is computed under values the thesis does not print: a horizon, a
gain, a disturbance law, a solver tolerance. Such a value is a :class:`Choice`
with a declared set of plausible alternatives and the reason for them.
:func:`robust_verdict` evaluates the verdict

* one at a time over each choice's alternatives (the others at their default);
* on a space-filling joint sample of all choices (a seeded Latin hypercube,
  :class:`scipy.stats.qmc.LatinHypercube`);
* on the trajectories of a Morris screen (SALib's ``morris`` sampler and
  analyser, seeded), which gives each choice's mean absolute elementary effect
  ``mu*`` on the hold fraction;
* on every seed of ``seeds`` at each point,

and reports the fraction of the evaluated points where it holds, the axes that
decide it (the largest main effects: the spread of the hold fraction across an
axis's alternatives in the joint sample), and the runs that failed (counted, not
dropped). Its :attr:`RobustVerdict.status` is computed:

* ``holds``: the verdict holds at every evaluated point;
* ``fails``: it fails at every point;
* ``depends-on-choices``: otherwise, with the fraction and the deciding axis.

A verdict that holds only at the default is therefore reported as depending on
the choices, naming the axis that decides it.
"""

from __future__ import annotations

import functools
import math
import textwrap
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy.stats import qmc

from ..errors import RUN_FAILURES, is_run_failure
from .seeds import failure_kind, failure_reason

__all__ = ["SOURCES", "Choice", "ChoiceEffect", "RobustDesign", "RobustVerdict", "as_mapping", "choices_table",
           "robust_design", "robust_from_sweep", "robust_sweep_spec", "robust_verdict", "robust_verdict_from",
           "robust_verdict_from_records"]

SOURCES = ("printed", "reading", "chosen")
"""Where a value comes from: printed in the thesis, a reading of printed text, or chosen by us."""


@dataclass(frozen=True)
class Choice:
    """One value a verdict depends on, with its source and its declared alternatives.

    Parameters
    ----------
    name : str
        The keyword under which the value is passed to the verdict function.
    default : Any
        The value the page uses.
    source : {"printed", "reading", "chosen"}
        ``printed``: the thesis prints it (``where`` says where; no alternatives);
        ``reading``: a reading of printed text (the other readings are the
        alternatives); ``chosen``: the thesis leaves it open (the alternatives are
        the plausible range).
    alternatives : sequence
        The other plausible values (not including ``default``). Empty only for a
        printed value.
    why : str
        Why these alternatives (for ``chosen`` and ``reading``), or the thesis
        location (for ``printed``).
    """

    name: str
    default: Any
    source: str
    alternatives: tuple = ()
    why: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"Choice name must be a Python identifier (it is a keyword), got {self.name!r}")
        if self.source not in SOURCES:
            raise ValueError(f"Choice {self.name!r}: source must be one of {SOURCES}, got {self.source!r}")
        object.__setattr__(self, "alternatives", tuple(self.alternatives))
        if not self.why.strip():
            raise ValueError(f"Choice {self.name!r}: say why (the thesis location of a printed value, or why "
                             "these alternatives)")
        if self.source == "printed" and self.alternatives:
            raise ValueError(f"Choice {self.name!r}: a printed value has no alternatives (declare a reading "
                             "with source='reading' instead)")
        if self.source != "printed" and not self.alternatives:
            raise ValueError(f"Choice {self.name!r}: a {self.source} value must declare its plausible "
                             "alternatives (alternatives=...)")
        if any(_same(self.default, a) for a in self.alternatives):
            raise ValueError(f"Choice {self.name!r}: the default {self.default!r} is also listed as an alternative")

    @property
    def values(self) -> tuple:
        """The default first, then the alternatives."""
        return (self.default, *self.alternatives)


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b))) and np.shape(a) == np.shape(b)
    except (TypeError, ValueError):
        return a is b


@dataclass(frozen=True)
class ChoiceEffect:
    """How much one choice decides the verdict.

    Attributes
    ----------
    name : str
    one_at_a_time : tuple of float or None
        The hold fraction (over seeds) at each of the choice's values, the others
        at their defaults (None where every run failed).
    main_effect : float
        In the joint sample: the largest minus the smallest hold fraction across
        the choice's values (0 when it changes nothing there).
    morris_mu_star : float or None
        The Morris screen's mean absolute elementary effect of the choice on the
        hold fraction (SALib), per unit of the choice's [0, 1] scale; None without
        a screen.
    """

    name: str
    one_at_a_time: tuple
    main_effect: float
    morris_mu_star: float | None = None


@dataclass(frozen=True)
class RobustVerdict:
    """What :func:`robust_verdict` found.

    Attributes
    ----------
    claim : str
    status : {"holds", "fails", "depends-on-choices"}
    fraction : float
        The fraction of evaluated (point, seed) runs, failures left out, where the
        verdict holds.
    evaluated : int
        Runs that gave a verdict.
    failed : int
        Runs that raised a run failure (:data:`etmpc.errors.RUN_FAILURES`).
    effects : tuple of ChoiceEffect
    failures : tuple of str
        Each failed run: ``"point <p>, seed <s>: <failure>"``, the failure as
        :func:`~etmpc.analysis.seeds.failure_reason` writes it (or the reason of a
        sweep's ``failed_if``).
    exceptions : tuple of (str, int, int)
        Where the outcome goes against the majority: the point's values (as
        text), the runs there that do, and the runs there that gave a verdict.
    notes : tuple of str
        What the summary left out (a Morris screen with a point of failed runs only).
    """

    claim: str
    status: str
    fraction: float
    evaluated: int
    failed: int
    effects: tuple
    failures: tuple = ()
    exceptions: tuple = ()
    notes: tuple = ()

    @property
    def deciding(self) -> str | None:
        """The choice with the largest main effect, ties broken by the Morris ``mu*`` (None if no choice
        changes the verdict); when several tie on both, the first of :attr:`deciding_choices`."""
        tied = self.deciding_choices
        return tied[0] if tied else None

    @property
    def deciding_choices(self) -> tuple[str, ...]:
        """Every choice with the largest main effect and, among those, the largest Morris ``mu*`` (to 1e-9):
        one name when a single choice decides, several when they tie (empty if none changes the verdict)."""
        def key(e):
            return (e.main_effect, e.morris_mu_star or 0.0)

        best = max(self.effects, key=key, default=None)
        if best is None or best.main_effect <= 0:
            return ()
        return tuple(e.name for e in self.effects if all(math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
                                                         for a, b in zip(key(e), key(best))))

    def summary(self) -> str:
        """One sentence with the status, the fraction, the deciding axis (or the tied ones) and the failures."""
        tied = self.deciding_choices
        decide = ("" if not tied else f"; deciding choice: {tied[0]}" if len(tied) == 1 else
                  f"; no single deciding choice (tied: {', '.join(tied)})")
        return (f"{self.claim}: {self.status} (holds in {self.fraction:.0%} of {self.evaluated} runs over the "
                f"declared choices{decide}; {self.failed} runs failed)")

    def to_text(self) -> str:
        """A compact table: each choice's hold fraction one at a time, and its main effect."""
        lines = [textwrap.fill(self.summary(), width=79, subsequent_indent="  "),
                 f"  {'choice':<16} {'main effect':>11} {'Morris mu*':>10}  one at a time (default first)"]
        for e in self.effects:
            oat = ", ".join("failed" if f is None else f"{f:.0%}" for f in e.one_at_a_time)
            mu = "-" if e.morris_mu_star is None else f"{e.morris_mu_star:.2f}"
            lines.append(f"  {e.name:<16} {e.main_effect:>11.2f} {mu:>10}  {oat}")
        lines.extend(f"  {n}" for n in self.notes)
        if self.failures:
            kinds: dict[str, int] = {}
            for f in self.failures:
                failure = f.split(": ", 1)[1]     # after "point <p>, seed <s>"
                kind = failure_kind(failure) or failure    # a failed_if reason is its own kind
                kinds[kind] = kinds.get(kind, 0) + 1
            lines.append("  failed runs: " + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())))
        if self.exceptions:
            against = "holds" if self.fraction < 0.5 else "fails"
            lines.append(f"  where the claim {against} ({len(self.exceptions)} of the design's points):")
            for values, n, of in self.exceptions[:6]:
                lines.append(textwrap.fill(f"{values}: {n} of {of} runs", width=79, initial_indent="    ",
                                           subsequent_indent="      "))
            if len(self.exceptions) > 6:
                lines.append(f"    ... and {len(self.exceptions) - 6} more")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class RobustDesign:
    """The points at which :func:`robust_verdict` evaluates a verdict (deterministic given its seed).

    Attributes
    ----------
    choices : tuple of Choice
    points : tuple of tuple of int
        Distinct points, each the index of a value of every choice
        (``choices[k].values[i]``): the default first, then one at a time, then
        the Latin hypercube, then the Morris trajectories.
    oat : tuple of tuple of int
        ``oat[k][i]``: the point (an index into ``points``) of choice ``k`` at its
        value ``i``, the others at their defaults.
    joint : tuple of int
        The points of the Latin hypercube.
    morris_X : numpy.ndarray or None
        The Morris sample on [0, 1] (SALib), one row per entry of ``morris_points``.
    morris_points : tuple of int
    morris_names : tuple of str
        The choices the Morris screen varies (those with alternatives).
    """

    choices: tuple
    points: tuple
    oat: tuple
    joint: tuple
    morris_X: Any
    morris_points: tuple
    morris_names: tuple

    def values(self, point: int) -> dict[str, Any]:
        """The keyword values of one point."""
        check_point = int(point)
        if not 0 <= check_point < len(self.points):
            raise IndexError(f"point must be in [0, {len(self.points)}), got {point!r}")
        return {c.name: c.values[i] for c, i in zip(self.choices, self.points[check_point])}


def robust_design(choices: Sequence[Choice], *, n_joint: int = 16, morris_trajectories: int = 4,
                  sample_seed: int = 0) -> RobustDesign:
    """The evaluation points of :func:`robust_verdict` (see there for the parameters).

    A sweep artifact runs ``design.values(point)`` for ``point`` in
    ``range(len(design.points))`` and every seed (:func:`robust_sweep_spec`);
    :func:`robust_verdict_from` summarises the outcomes. The design is computed
    once per process for the same arguments.
    """
    choices = tuple(choices)
    if not choices or not all(isinstance(c, Choice) for c in choices):
        raise TypeError("choices must be a non-empty sequence of Choice")
    try:
        hash(choices)
    except TypeError:   # an unhashable value among the choices: no cache
        return _robust_design(choices, n_joint, morris_trajectories, sample_seed)
    return _cached_design(choices, n_joint, morris_trajectories, sample_seed)


def _robust_design(choices: tuple, n_joint: int, morris_trajectories: int, sample_seed: int) -> RobustDesign:
    names = [c.name for c in choices]
    if len(set(names)) != len(names) or "seed" in names:
        raise ValueError(f"choice names must be distinct and not 'seed', got {names}")
    for name, value in (("n_joint", n_joint), ("morris_trajectories", morris_trajectories)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be a nonnegative int, got {value!r}")
    points: list[tuple] = []
    where: dict[tuple, int] = {}

    def add(idx: tuple) -> int:
        if idx not in where:
            where[idx] = len(points)
            points.append(idx)
        return where[idx]

    def index_of(u: Sequence[float]) -> tuple:
        return tuple(min(int(math.floor(x * len(c.values))), len(c.values) - 1) for x, c in zip(u, choices))

    default = tuple(0 for _ in choices)
    add(default)
    oat = tuple(tuple(add(default[:k] + (i,) + default[k + 1:]) for i in range(len(c.values)))
                for k, c in enumerate(choices))
    joint: tuple = ()
    if n_joint:
        unit = qmc.LatinHypercube(d=len(choices), seed=sample_seed).random(int(n_joint))
        joint = tuple(add(index_of(u)) for u in unit)
    varying = [k for k, c in enumerate(choices) if len(c.values) > 1]
    morris_X, morris_points = None, ()
    if morris_trajectories and varying:
        from SALib.sample import morris as morris_sample

        problem = {"num_vars": len(varying), "names": [choices[k].name for k in varying],
                   "bounds": [[0.0, 1.0]] * len(varying)}
        morris_X = morris_sample.sample(problem, int(morris_trajectories), num_levels=4, seed=sample_seed)
        rows = []
        for row in morris_X:
            u = [0.0] * len(choices)
            for k, x in zip(varying, row):
                u[k] = float(x)
            rows.append(add(index_of(u)))
        morris_points = tuple(rows)
    return RobustDesign(choices, tuple(points), oat, joint, morris_X, morris_points,
                        tuple(choices[k].name for k in varying))


_cached_design = functools.lru_cache(maxsize=64)(_robust_design)


def robust_sweep_spec(name: str, run: Callable[..., Mapping[str, Any]], n_points: int, *, seeds: int,
                      metrics: Sequence[str], page: str, failed_if: Callable | None = None) -> Any:
    """The :class:`~etmpc.analysis.artifacts.SweepSpec` of a robust design: one grid parameter
    ``point`` (``0 .. n_points - 1``, the index into ``robust_design(choices, **design).points``),
    headline point 0 (the defaults). ``run(point, seed)`` is a module-level function that
    evaluates one point.

    ``n_points`` is given, not computed, so that declaring a sweep does not import SALib (and
    pandas) when etmpc is imported; :func:`robust_from_sweep` refuses a file whose points do not
    match the design, and the book's tests check every registered count.
    """
    from .artifacts import SweepSpec

    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 1:
        raise ValueError(f"n_points must be a positive int (len(robust_design(...).points)), got {n_points!r}")
    return SweepSpec(name, run, {"point": list(range(int(n_points)))}, seeds=seeds, headline={"point": 0},
                     metrics=tuple(metrics), failed_if=failed_if, page=page)


def robust_from_sweep(spec: Any, choices: Sequence[Choice], design: Mapping[str, int], metric: str, *,
                      claim: str = "", folder: Any = None) -> RobustVerdict:
    """The robust verdict of ``metric`` from the file of a :func:`robust_sweep_spec` sweep (checked
    against the code running now: :func:`~etmpc.analysis.artifacts.read_sweep`)."""
    from .artifacts import read_sweep

    art = read_sweep(spec, folder)
    design_ = robust_design(choices, **design)
    n_points = len(spec.grid[0][1]) if spec.grid and spec.grid[0][0] == "point" else None
    if n_points != len(design_.points):
        raise ValueError(f"sweep {spec.name!r} has {n_points} points, the design {len(design_.points)}: "
                         "the count in its robust_sweep_spec is out of date")
    return robust_verdict_from_records(design_, art.seeds, art.records, metric, claim=claim or metric)


def robust_verdict(
    holds: Callable[..., bool],
    choices: Sequence[Choice],
    *,
    seeds: Sequence[int] = tuple(range(20)),
    n_joint: int = 16,
    morris_trajectories: int = 4,
    sample_seed: int = 0,
    claim: str = "",
) -> RobustVerdict:
    """Evaluate ``holds(seed=s, **values)`` over the declared choices and seeds.

    Parameters
    ----------
    holds : callable
        ``holds(seed=..., **{choice.name: value}) -> bool``: whether the verdict
        holds in that run. A run failure (:data:`~etmpc.errors.RUN_FAILURES`) is
        counted as failed; a programming error is raised.
    choices : sequence of Choice
        Every value the verdict depends on. Printed values take part with their
        one value, so the declaration is complete.
    seeds : sequence of int
        The seeds of every point (at least one; 20 or more for a perturbed result).
    n_joint : int
        Points of the seeded Latin hypercube over all choices (0 for none).
    morris_trajectories : int
        Trajectories of the Morris screen (0 for none; needs a choice with
        alternatives). Each has one point more than there are varied choices.
    sample_seed : int
        The seed of the Latin hypercube and of the Morris screen.
    claim : str
        Words for the summary.

    Returns
    -------
    RobustVerdict

    Examples
    --------
    >>> c = [Choice("gain", 1.0, "chosen", (0.5, 2.0), "the thesis gives none; x2 either way")]
    >>> robust_verdict(lambda seed, gain: gain < 1.5, c, seeds=[0], n_joint=4).status
    'depends-on-choices'
    """
    if not callable(holds):
        raise TypeError(f"holds must be callable, got {type(holds).__name__}")
    design = robust_design(choices, n_joint=n_joint, morris_trajectories=morris_trajectories,
                           sample_seed=sample_seed)
    seeds = _seeds(seeds)
    outcomes: dict[tuple[int, int], bool | None] = {}
    failures: list[str] = []
    for p in range(len(design.points)):
        values = design.values(p)
        for s in seeds:
            try:
                result = holds(seed=s, **values)
            except RUN_FAILURES as exc:
                if not is_run_failure(exc):
                    raise
                outcomes[p, s] = None
                failures.append(f"point {p}, seed {s}: {failure_reason(exc)[0]}")
                continue
            if not isinstance(result, (bool, np.bool_)):
                raise TypeError(f"holds must return a bool, got {type(result).__name__} ({result!r})")
            outcomes[p, s] = bool(result)
    return robust_verdict_from(design, seeds, outcomes, claim=claim, failures=failures)


def _seeds(seeds: Sequence[int]) -> tuple[int, ...]:
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {seeds}")
    return seeds


def robust_verdict_from(design: RobustDesign, seeds: Sequence[int], outcomes: Mapping[tuple[int, int], Any], *,
                        claim: str = "", failures: Sequence[str] = ()) -> RobustVerdict:
    """Summarise the outcomes of a :class:`RobustDesign`: ``outcomes[point, seed]`` is True,
    False or None (the run failed), for every point and seed (a sweep artifact's table)."""
    seeds = _seeds(seeds)
    missing = [(p, s) for p in range(len(design.points)) for s in seeds if (p, s) not in outcomes]
    if missing:
        raise ValueError(f"outcomes lack {len(missing)} (point, seed) pairs, the first {missing[0]}: "
                         "the sweep does not match the design")
    for key in ((p, s) for p in range(len(design.points)) for s in seeds):
        if outcomes[key] is not None and not isinstance(outcomes[key], (bool, np.bool_)):
            raise TypeError(f"outcomes[{key}] must be True, False or None, got {outcomes[key]!r}")
    notes = []
    at = {p: [None if outcomes[p, s] is None else bool(outcomes[p, s]) for s in seeds]
          for p in range(len(design.points))}
    mu_star: list | None = None
    if design.morris_X is not None:
        from SALib.analyze import morris as morris_analyze

        Y = np.asarray([np.nan if _fraction(at[p]) is None else _fraction(at[p]) for p in design.morris_points])
        if np.all(np.isfinite(Y)):
            problem = {"num_vars": len(design.morris_names), "names": list(design.morris_names),
                       "bounds": [[0.0, 1.0]] * len(design.morris_names)}
            res = morris_analyze.analyze(problem, design.morris_X, Y, num_levels=4, seed=0)
            by_name = dict(zip(design.morris_names, (float(v) for v in res["mu_star"])))
            mu_star = [by_name.get(c.name, 0.0) for c in design.choices]
        else:
            notes.append("Morris screen left out: a point of it had only failed runs")
    effects = []
    for k, c in enumerate(design.choices):
        one_at_a_time = tuple(_fraction(at[p]) for p in design.oat[k])
        by_value: dict[int, list] = {}
        for p in (*design.joint, *design.oat[k]):
            by_value.setdefault(design.points[p][k], []).extend(at[p])
        fr = [f for f in (_fraction(v) for v in by_value.values()) if f is not None]
        effects.append(ChoiceEffect(c.name, one_at_a_time, float(max(fr) - min(fr)) if fr else 0.0,
                                    None if mu_star is None else mu_star[k]))
    all_outcomes = [o for v in at.values() for o in v]
    ok = [o for o in all_outcomes if o is not None]
    if not ok:
        raise RuntimeError(f"every run failed; the first: {failures[0] if failures else '?'}")
    fraction = sum(ok) / len(ok)
    status = "holds" if fraction == 1.0 else "fails" if fraction == 0.0 else "depends-on-choices"
    minority = fraction < 0.5
    exceptions = []
    for p in range(len(design.points)):
        got = [o for o in at[p] if o is not None]
        n = sum(o == minority for o in got)
        if n:
            text = ", ".join(f"{c.name} = {_text(v)}" for c, v in zip(design.choices, design.values(p).values()))
            exceptions.append((text, n, len(got)))
    return RobustVerdict(claim, status, fraction, len(ok), len(all_outcomes) - len(ok), tuple(effects),
                         tuple(failures), tuple(exceptions), tuple(notes))


def robust_verdict_from_records(design: RobustDesign, seeds: Sequence[int], records: Sequence[Mapping], metric: str,
                                *, claim: str = "") -> RobustVerdict:
    """:func:`robust_verdict_from` of a sweep artifact's records over ``point`` (the design's index).

    ``metric`` is 1.0 where the claim holds and 0.0 where it does not; a failed run,
    or one without a finite value of ``metric``, counts as failed.
    """
    outcomes: dict[tuple[int, int], bool | None] = {}
    failures = []
    for rec in records:
        value = rec["metrics"].get(metric)
        ok = not rec.get("failure") and isinstance(value, (int, float)) and math.isfinite(value)
        if rec.get("failure"):
            failures.append(f"point {rec['params']['point']}, seed {rec['seed']}: {rec['failure']}")
        if ok and value not in (0.0, 1.0):
            raise ValueError(f"metric {metric!r} must be 1.0 (holds) or 0.0 (does not), got {value!r}")
        outcomes[int(rec["params"]["point"]), int(rec["seed"])] = (value == 1.0) if ok else None
    return robust_verdict_from(design, seeds, outcomes, claim=claim or metric, failures=failures)


def _fraction(outcomes: Sequence) -> float | None:
    ok = [o for o in outcomes if o is not None]
    return sum(ok) / len(ok) if ok else None


def _text(value: Any) -> str:
    """A value for a table: floats to 6 significant digits, tuples of them, anything else as its repr."""
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_text(v) for v in value) + ")"
    return repr(value)


def choices_table(choices: Sequence[Choice]) -> str:
    """Every declared value with its source, its alternatives and why (plain text)."""
    lines = []
    for c in choices:
        alts = ", ".join(_text(a) for a in c.alternatives) or "none"
        lines.append(textwrap.fill(f"{c.name} ({c.source}): {_text(c.default)}; alternatives {alts}", width=79,
                                   subsequent_indent="    "))
        lines.append(textwrap.fill(c.why, width=79, initial_indent="    ", subsequent_indent="    "))
    return "\n".join(lines)


def as_mapping(choices: Sequence[Choice]) -> Mapping[str, Any]:
    """The defaults of ``choices`` as keyword arguments."""
    return {c.name: c.default for c in choices}
