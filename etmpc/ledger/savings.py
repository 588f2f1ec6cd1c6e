"""The savings of the thesis, chapter by chapter: ``book/results/chNN.json``.

The thesis's point is computation saved. Each chapter notebook records its
closed-loop comparisons here, one row per (example, scheme), each against a
baseline that solves more often (periodic, every step, unless the row says
otherwise), from the same seeds: OCP solves, controller CPU time, messages
where agents talk, the closed-loop cost ratio against the baseline, and the
failures. Every quantity over seeds is kept as ``[median, min, max]``. The
book's savings page renders all files (``book/_ext/savings_table.py``).

>>> s = Savings(9, results_dir="/tmp/my_results")            # doctest: +SKIP
>>> s.add("example", "event-triggered", steps=100, solves=[30, 34], cost_ratio=[1.01, 1.02],
...       baseline_solves=[100, 100])                          # doctest: +SKIP
>>> s.write()                                                 # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .files import _atomic_write, find_ledger_dir, stable_floats, thesis_files

__all__ = ["SAVINGS_KEYS", "Savings", "SavingsPoint", "SavingsRow", "load_savings", "results_dir", "savings_points",
           "validate_savings"]

SAVINGS_KEYS = ("chapter", "example", "scheme", "baseline", "seeds", "steps", "solves", "baseline_solves",
                "cost_ratio", "cpu_time", "messages", "baseline_messages", "failures", "note")


def results_dir(ledger_dir: str | os.PathLike[str] | None = None) -> Path:
    """``book/results``: beside the ledger folder (``book/ledger``).

    Parameters
    ----------
    ledger_dir : path-like, optional
        A ledger folder, holding ``thesis/chNN.yaml``; found with
        :func:`find_ledger_dir` (inside the repository) by default.

    Raises
    ------
    ValueError
        If ``ledger_dir`` is not a ledger folder: its sibling ``results`` would be
        a folder nobody named (``"/tmp"`` would give ``/results``).
    FileNotFoundError
        If no ledger folder is found (``ledger_dir`` not given).
    """
    if ledger_dir is None:
        folder = find_ledger_dir()
    else:
        folder = Path(ledger_dir).resolve()
        if not thesis_files(folder) or folder.parent == folder:
            raise ValueError(
                f"ledger_dir={str(ledger_dir)!r} is not a ledger folder (it holds no thesis/chNN.yaml), so the "
                f"results folder beside it ({folder.parent / 'results'}) is not one you named; pass the book's "
                "ledger folder (book/ledger), or results_dir= for the folder the file goes to")
    return folder.parent / "results"


def _spread(name: str, values: Sequence[float] | None, *, integer: bool = False) -> list[float] | None:
    """``[median, min, max]`` of the finite values (None if ``values`` is None)."""
    if values is None:
        return None
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty sequence of finite numbers (one per seed), got {values!r}")
    out = [float(np.median(arr)), float(arr.min()), float(arr.max())]
    return [round(v, 6) if not integer else round(v, 1) for v in out]


@dataclass(frozen=True)
class SavingsRow:
    """One comparison: a scheme against its baseline on one example, over seeds.

    Attributes
    ----------
    chapter : int
    example, scheme, baseline : str
    seeds : int
        Runs the spreads are over (the seeds whose run finished; 1 for a nominal run).
    steps : int
        Length of each run (the number of solves of a solve-every-step baseline).
    solves, baseline_solves : list of float
        OCP solves per run, ``[median, min, max]``.
    cost_ratio : list of float
        Closed-loop cost of the scheme over that of the baseline, per seed, ``[median, min, max]``.
    cpu_time : list of float or None
        Controller CPU seconds per run (information only: the machine is shared).
    messages, baseline_messages : list of float or None
        Messages sent per run, where agents talk.
    failures : int
        Seeds whose run failed (counted, not dropped; not in the spreads).
    note : str
    """

    chapter: int
    example: str
    scheme: str
    baseline: str
    seeds: int
    steps: int
    solves: list
    baseline_solves: list
    cost_ratio: list
    cpu_time: list | None
    messages: list | None
    baseline_messages: list | None
    failures: int
    note: str

    @property
    def saved(self) -> float:
        """Median fraction of the baseline's solves saved, ``1 - solves/baseline_solves`` at the medians."""
        return 1.0 - self.solves[0] / self.baseline_solves[0]


class Savings:
    """Collect one chapter's comparisons and write ``book/results/chNN.json``.

    Parameters
    ----------
    chapter : int
    ledger_dir : path-like, optional
        The ledger folder (``book/ledger``, holding ``thesis/chNN.yaml``); the file
        goes to ``../results`` (:func:`results_dir`). Found inside the repository by
        default.
    results_dir : path-like, optional
        The folder the file goes to, instead (created by :meth:`write` if needed).
        Not together with ``ledger_dir``.

    Nothing is written outside the repository or a folder the caller named: a
    ``ledger_dir`` that is not a ledger folder raises (:func:`results_dir`) when the
    path is first needed, so rows can still be collected with any ``ledger_dir``.
    """

    def __init__(self, chapter: int, ledger_dir: str | os.PathLike[str] | None = None, *,
                 results_dir: str | os.PathLike[str] | None = None) -> None:
        if isinstance(chapter, bool) or not isinstance(chapter, int) or chapter < 1:
            raise ValueError(f"chapter must be a positive int, got {chapter!r}")
        if ledger_dir is not None and results_dir is not None:
            raise ValueError("pass ledger_dir (the file goes beside it, to ../results) or results_dir, not both")
        self.chapter = chapter
        self._ledger_dir = ledger_dir
        self._results_dir = results_dir
        self._rows: dict[tuple[str, str], SavingsRow] = {}

    @property
    def dir(self) -> Path:
        """``book/results`` (or ``results_dir``), looked up when first needed (:meth:`write`), not at
        construction: rows can be collected and summarised outside the repository."""
        if self._results_dir is not None:
            return Path(self._results_dir)
        return results_dir(self._ledger_dir)

    @property
    def path(self) -> Path:
        return self.dir / f"ch{self.chapter:02d}.json"

    def add(self, example: str, scheme: str, *, steps: int, solves: Sequence[float],
            cost_ratio: Sequence[float], baseline_solves: Sequence[float] | None = None,
            baseline: str = "periodic (a solve at every step)", cpu_time: Sequence[float] | None = None,
            messages: Sequence[float] | None = None, baseline_messages: Sequence[float] | None = None,
            failures: int = 0, note: str = "") -> SavingsRow:
        """Add one comparison (per-seed values; their spreads are stored).

        ``baseline_solves`` defaults to ``steps`` per seed (a solve at every step).
        A pair ``(example, scheme)`` is added once.
        """
        for name, text in (("example", example), ("scheme", scheme), ("baseline", baseline)):
            if not isinstance(text, str) or not text.strip():
                raise ValueError(f"{name} must be a non-empty string")
        if (example, scheme) in self._rows:
            raise ValueError(f"({example!r}, {scheme!r}) is already recorded")
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ValueError(f"steps must be a positive int, got {steps!r}")
        if isinstance(failures, bool) or not isinstance(failures, (int, np.integer)) or failures < 0:
            raise ValueError(f"failures must be a nonnegative int, got {failures!r}")
        n = len(np.asarray(solves, dtype=float).reshape(-1))
        if len(np.asarray(cost_ratio, dtype=float).reshape(-1)) != n:
            raise ValueError("solves and cost_ratio need one value per seed each (the same seeds)")
        base = [steps] * n if baseline_solves is None else baseline_solves
        row = SavingsRow(
            chapter=self.chapter, example=example, scheme=scheme, baseline=baseline, seeds=n, steps=int(steps),
            solves=_spread("solves", solves, integer=True), baseline_solves=_spread("baseline_solves", base,
                                                                                  integer=True),
            cost_ratio=_spread("cost_ratio", cost_ratio), cpu_time=_spread("cpu_time", cpu_time),
            messages=_spread("messages", messages, integer=True),
            baseline_messages=_spread("baseline_messages", baseline_messages, integer=True),
            failures=int(failures), note=str(note))
        self._rows[(example, scheme)] = row
        return row

    @property
    def rows(self) -> tuple[SavingsRow, ...]:
        return tuple(self._rows.values())

    def write(self) -> Path:
        """Write ``chNN.json`` atomically (rows in the order added; cpu_time left out: it is not reproducible)."""
        if not self._rows:
            raise ValueError(f"chapter {self.chapter}: no comparison added")
        self.dir.mkdir(parents=True, exist_ok=True)
        rows = []
        for r in self._rows.values():
            d = asdict(r)
            d["cpu_time"] = None   # wall-clock numbers would make the file differ on every run
            rows.append(d)
        _atomic_write(self.path, json.dumps(stable_floats(rows), indent=1, sort_keys=True,
                                             ensure_ascii=False) + "\n")
        return self.path


def load_savings(folder: str | os.PathLike[str]) -> list[SavingsRow]:
    """Every row of ``folder/ch*.json``, in chapter order (see :func:`validate_savings` for the checks)."""
    rows, problems = validate_savings(folder)
    if problems:
        raise ValueError("the savings files are invalid:\n  " + "\n  ".join(problems))
    return rows


def validate_savings(folder: str | os.PathLike[str]) -> tuple[list[SavingsRow], list[str]]:
    """Read and check ``folder/chNN.json``: keys and their types, chapter matching the file, spreads
    ``[median, min, max]`` of finite numbers, a positive baseline. Each problem names the file and the row."""
    folder = Path(folder)
    rows: list[SavingsRow] = []
    problems: list[str] = []
    for path in sorted(folder.glob("ch*.json")):
        m = re.fullmatch(r"ch(\d+)\.json", path.name)
        if m is None:
            problems.append(f"{path.name}: savings files are named chNN.json (a chapter number)")
            continue
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            problems.append(f"{path.name}: not valid JSON ({exc})")
            continue
        if not isinstance(data, list) or not data:
            problems.append(f"{path.name}: must hold a non-empty list of rows")
            continue
        for d in data:
            where = f"{path.name}: row {d.get('example', '?')}/{d.get('scheme', '?')}" if isinstance(d, dict) \
                else f"{path.name}: {d!r}"
            if not isinstance(d, dict) or set(d) != set(SAVINGS_KEYS):
                problems.append(f"{where}: keys must be {sorted(SAVINGS_KEYS)}")
                continue
            row_problems = _savings_row_problems(d, int(m.group(1)))
            problems.extend(f"{where}: {p}" for p in row_problems)
            if not row_problems:
                rows.append(SavingsRow(**d))
    return rows, problems


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _savings_row_problems(d: dict, chapter: int) -> list[str]:
    out = []
    if not _is_int(d["chapter"]) or d["chapter"] != chapter:
        out.append(f"chapter {d['chapter']!r} does not match the file")
    for key in ("example", "scheme", "baseline", "note"):
        if not isinstance(d[key], str):
            out.append(f"{key} must be a string, got {d[key]!r}")
    for key, least in (("seeds", 1), ("steps", 1), ("failures", 0)):
        if not _is_int(d[key]) or d[key] < least:
            out.append(f"{key} must be an int of at least {least}, got {d[key]!r}")
    for key in ("solves", "baseline_solves", "cost_ratio", "cpu_time", "messages", "baseline_messages"):
        v = d[key]
        if v is None and key in ("cpu_time", "messages", "baseline_messages"):
            continue
        numbers = isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
        if not (numbers and v[1] <= v[0] <= v[2]):
            out.append(f"{key} must be [median, min, max] of finite numbers, got {v!r}")
    if not out and d["baseline_solves"][0] <= 0:
        out.append(f"baseline_solves must be positive (the saving divides by it), got {d['baseline_solves']!r}")
    return out


@dataclass(frozen=True)
class SavingsPoint:
    """One row of the savings as a point: saved fraction and cost ratio, each ``(median, min, max)``.

    ``saved`` is ``1 - solves / baseline_solves`` per seed statistic: the
    median uses the medians; the range pairs the fewest solves with the
    largest saving (the baseline's median, since it is the same every seed in
    the thesis's examples). ``cost_ratio`` is the row's, unchanged.
    """

    chapter: int
    example: str
    scheme: str
    saved: tuple[float, float, float]
    cost_ratio: tuple[float, float, float]
    seeds: int
    failures: int

    @property
    def label(self) -> str:
        return f"{self.example}: {self.scheme}"


def _check_rows(rows: Sequence[SavingsRow]) -> list[SavingsRow]:
    rows = list(rows)
    if not rows:
        raise ValueError("rows must hold at least one SavingsRow (etmpc.ledger.load_savings)")
    for r in rows:
        if not isinstance(r, SavingsRow):
            raise TypeError(f"rows must be SavingsRow objects (etmpc.ledger.load_savings), got {type(r).__name__}")
    return rows


def savings_points(rows: Sequence[SavingsRow]) -> list[SavingsPoint]:
    """The numbers behind :func:`plot_savings`: one point per row, in the rows' order."""
    out = []
    for r in _check_rows(rows):
        base = r.baseline_solves[0]
        saved = (1.0 - r.solves[0] / base, 1.0 - r.solves[2] / base, 1.0 - r.solves[1] / base)
        out.append(SavingsPoint(chapter=r.chapter, example=r.example, scheme=r.scheme,
                                saved=tuple(float(v) for v in saved),
                                cost_ratio=tuple(float(v) for v in r.cost_ratio),
                                seeds=int(r.seeds), failures=int(r.failures)))
    return out
