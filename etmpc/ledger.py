"""The reproduction ledger: what the thesis states, what the book computes.

The thesis's numbers and claims are typed by hand, once, in
``book/ledger/thesis.yaml`` (with their source: chapter, equation, figure or
page). A chapter notebook records what it computed for those entries with
:meth:`Ledger.record` and writes ``book/ledger/chNN.json`` with
:meth:`Ledger.write`. The book's ledger page renders every ``chNN.json``; the
build and ``tests/test_ledger.py`` validate them with :func:`validate_ledger`.

Statuses are **computed, never typed**: :meth:`Ledger.record` takes the check
that was made, as a :class:`Verdict`, and the status comes from it.

* a number against a printed number is compared automatically, at the printed
  precision (the printed text is kept, so ``0.2930`` keeps its four decimals) or
  within a stated tolerance (:func:`compare_number`);
* a claim without a number is a boolean with its evidence (:func:`claim`);
* a conditional statement whose hypothesis the example does not meet is not a
  mismatch of the thesis (:func:`conditional`);
* a value that reproduces only under a non-literal reading of the text comes
  from :meth:`etmpc.analysis.ReadingsReport.verdict` (status
  ``reading-dependent``);
* a value the thesis does not print (:func:`not_given`).

Example
-------
>>> ledger = Ledger(chapter=2)                          # doctest: +SKIP
>>> ledger.record("ch02.mu", ours=0.3568,
...               note="(2.16) as printed gives 0.1273")  # doctest: +SKIP
>>> ledger.write()                                      # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "STATUSES",
    "Ledger",
    "LedgerEntry",
    "Printed",
    "Verdict",
    "claim",
    "compare_number",
    "conditional",
    "exact",
    "find_ledger_dir",
    "load_thesis_entries",
    "not_given",
    "validate_ledger",
]

#: The allowed values of ``status``, with what each one means.
STATUS_MEANINGS = {
    "reproduced": "our value agrees with the printed one at its printed precision (or the stated tolerance)",
    "differs": "our value differs under every reading tried; the note says by how much",
    "reading-dependent": "our value agrees only under a non-literal reading of the text or the printed data; "
                         "the note names the reading and the chance of such a hit",
    "qualitative-match": "a claim without a number holds in our runs",
    "qualitative-mismatch": "a claim without a number does not hold in our runs",
    "hypothesis-not-met": "a conditional statement whose hypothesis the example does not meet "
                          "(not a mismatch of the thesis)",
    "not-given-in-thesis": "a value the thesis uses but does not print; the note says what was chosen",
}
STATUSES = tuple(STATUS_MEANINGS)

#: Keys that every entry of ``chNN.json`` carries (``reading`` is optional).
ENTRY_KEYS = ("id", "chapter", "claim", "source", "thesis", "ours", "status", "note")

THESIS_FILE = "thesis.yaml"


# ---------------------------------------------------------------- printed values


class Printed(float):
    """A number as the thesis printed it: a ``float`` that keeps its printed text.

    ``Printed("0.2930")`` equals ``0.293`` as a float, but :attr:`decimals` is 4,
    so ``0.2934`` does not count as reproducing it.

    Examples
    --------
    >>> p = Printed("0.2930")
    >>> p.text, p.decimals, float(p)
    ('0.2930', 4, 0.293)
    """

    text: str

    def __new__(cls, text: str):
        text = str(text).strip()
        if not re.fullmatch(r"[-+]?\d+(\.\d*)?", text):
            raise ValueError(f"a printed thesis number must be in fixed-point notation, got {text!r}")
        obj = super().__new__(cls, float(text))
        obj.text = text
        return obj

    @property
    def decimals(self) -> int:
        """Decimals as printed (trailing zeros count)."""
        return len(self.text.split(".")[1]) if "." in self.text else 0

    def window(self) -> tuple[float, float]:
        """The values that print as :attr:`text`: ``[value - h, value + h]``, ``h = 0.5 * 10^-decimals``."""
        h = 0.5 * 10.0 ** (-self.decimals)
        return float(self) - h, float(self) + h

    def __repr__(self) -> str:
        return f"Printed({self.text!r})"


class _ThesisLoader(yaml.SafeLoader):
    """YAML loader that reads numbers as :class:`Printed`, keeping their text."""


def _printed_constructor(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> Printed:
    return Printed(loader.construct_scalar(node))


_ThesisLoader.add_constructor("tag:yaml.org,2002:float", _printed_constructor)
_ThesisLoader.add_constructor("tag:yaml.org,2002:int", _printed_constructor)


def _thesis_json(value: Any) -> Any:
    """The thesis value as it goes to JSON: printed numbers as their printed text."""
    return value.text if isinstance(value, Printed) else value


# ---------------------------------------------------------------- verdicts


@dataclass(frozen=True)
class Verdict:
    """The outcome of a check, from which the status of an entry follows.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.
    evidence : str
        What was checked, with the computed numbers (goes into the note).
    reading : dict or None
        For ``reading-dependent`` and readings-explored entries: the best
        reading, its value, hits, tries and the chance estimate.
    """

    status: str
    evidence: str = ""
    reading: dict | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")


def compare_number(thesis: Any, ours: float, *, rtol: float | None = None, atol: float | None = None) -> Verdict:
    """Compare a computed number with a printed one.

    Without a tolerance, ``ours`` reproduces ``thesis`` when it lies in the
    printed rounding window (:meth:`Printed.window`); with ``rtol``/``atol``,
    when ``|ours - thesis| <= atol + rtol |thesis|``.

    Examples
    --------
    >>> compare_number(Printed("0.2930"), 0.29304).status
    'reproduced'
    >>> compare_number(Printed("0.2930"), 0.2934).status
    'differs'
    """
    p = thesis if isinstance(thesis, Printed) else Printed(repr(float(thesis)))
    x = float(ours)
    if not math.isfinite(x):
        raise ValueError(f"ours must be finite, got {ours!r}")
    if rtol is None and atol is None:
        lo, hi = p.window()
        ok = lo <= x <= hi + 1e-15 * max(1.0, abs(hi))
        how = f"printed {p.text} covers [{lo:.{p.decimals + 1}f}, {hi:.{p.decimals + 1}f}]"
    else:
        tol = (atol or 0.0) + (rtol or 0.0) * abs(float(p))
        ok = abs(x - float(p)) <= tol
        how = f"tolerance {tol:.3g}"
    rel = abs(x - float(p)) / abs(float(p)) if float(p) != 0 else float("inf")
    evidence = f"ours {x:.6g} vs printed {p.text} ({how}; relative difference {rel:.2%})"
    return Verdict("reproduced" if ok else "differs", evidence)


def claim(holds: bool, evidence: str) -> Verdict:
    """A claim without a number: ``qualitative-match`` if it ``holds``, else ``qualitative-mismatch``."""
    if not isinstance(holds, (bool, type(None))) and type(holds).__name__ != "bool_":
        raise TypeError(f"holds must be a bool, got {type(holds).__name__}")
    return Verdict("qualitative-match" if bool(holds) else "qualitative-mismatch", evidence)


def conditional(hypothesis_met: bool, conclusion_holds: bool | None, evidence: str, *,
                exact: bool = False) -> Verdict:
    """A conditional statement "if H then C" tested on an example.

    If the example does not meet ``H``, the statement says nothing about it:
    ``hypothesis-not-met``. Otherwise the conclusion is judged: ``reproduced``
    (``exact=True``, a statement checked exactly) or ``qualitative-match``, and
    the mismatch counterparts.
    """
    if not bool(hypothesis_met):
        return Verdict("hypothesis-not-met", evidence)
    if conclusion_holds is None:
        raise ValueError("conclusion_holds must be a bool when the hypothesis is met")
    if exact:
        return Verdict("reproduced" if conclusion_holds else "differs", evidence)
    return claim(bool(conclusion_holds), evidence)


def not_given(evidence: str) -> Verdict:
    """A value the thesis uses but does not print."""
    return Verdict("not-given-in-thesis", evidence)


def exact(holds: bool, evidence: str) -> Verdict:
    """A statement checked exactly (a formula, an identity): ``reproduced`` or ``differs``."""
    return Verdict("reproduced" if bool(holds) else "differs", evidence)



# ---------------------------------------------------------------- files


@dataclass(frozen=True)
class LedgerEntry:
    """One row of the ledger.

    Attributes
    ----------
    id : str
        Stable identifier, ``"chNN.name"``.
    chapter : int
        Thesis chapter.
    claim : str
        What the thesis says, in words.
    source : str
        Where it says it (equation, figure, page).
    thesis : Any
        The value as printed (printed numbers as their text, a string, or ``None``).
    ours : Any
        What the book computed (JSON-serialisable, rounded on purpose).
    status : str
        One of :data:`STATUSES`, computed from the check.
    note : str
        How the comparison was made; required when ``status`` is not ``reproduced``.
    reading : dict or None
        The best reading and the chance estimate, for entries explored with
        :func:`etmpc.analysis.explore_readings`.
    """

    id: str
    chapter: int
    claim: str
    source: str
    thesis: Any
    ours: Any
    status: str
    note: str
    reading: dict | None = field(default=None)


def find_ledger_dir(start: str | os.PathLike[str] | None = None) -> Path:
    """Find ``book/ledger`` by walking up from ``start`` (default: the working directory).

    The environment variable ``ETMPC_LEDGER_DIR`` overrides the search. A notebook
    runs with its own folder (``book/``) as working directory, both in the book
    build and under nbval, so the search finds ``book/ledger`` from there.

    Raises
    ------
    FileNotFoundError
        If no folder holding ``thesis.yaml`` is found.
    """
    override = os.environ.get("ETMPC_LEDGER_DIR")
    if override:
        path = Path(override)
        if not (path / THESIS_FILE).is_file():
            raise FileNotFoundError(f"ETMPC_LEDGER_DIR={override!r} holds no {THESIS_FILE}")
        return path
    here = Path(start if start is not None else Path.cwd()).resolve()
    for folder in (here, *here.parents):
        for candidate in (folder / "ledger", folder / "book" / "ledger"):
            if (candidate / THESIS_FILE).is_file():
                return candidate
    raise FileNotFoundError(
        f"no book/ledger/{THESIS_FILE} above {here}; run from inside the repository "
        "or set ETMPC_LEDGER_DIR"
    )


def load_thesis_entries(ledger_dir: str | os.PathLike[str] | None = None) -> list[dict[str, Any]]:
    """Load the hand-typed thesis entries from ``thesis.yaml``.

    Numbers are read as :class:`Printed` (their printed text is kept).

    Returns
    -------
    list of dict
        Each with ``id``, ``chapter``, ``claim``, ``source``, ``thesis``.

    Raises
    ------
    ValueError
        Naming the file and the entry, for a malformed file or entry.
    """
    folder = Path(ledger_dir) if ledger_dir is not None else find_ledger_dir()
    path = folder / THESIS_FILE
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.load(fh, Loader=_ThesisLoader) or []
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, list):
        raise ValueError(f"{path} must hold a list of entries")
    seen: set[str] = set()
    for item in data:
        if not isinstance(item, dict):
            raise ValueError(f"{path}: every entry must be a mapping, got {item!r}")
        missing = {"id", "chapter", "claim", "source", "thesis"} - set(item)
        if missing:
            raise ValueError(f"{path}: thesis entry {item.get('id', item)!r} lacks {sorted(missing)}")
        item["chapter"] = int(item["chapter"])
        if item["id"] in seen:
            raise ValueError(f"{path}: thesis entry id {item['id']!r} appears twice")
        seen.add(item["id"])
    return data


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then ``os.replace`` it."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _dumps(rows: list[dict]) -> str:
    return json.dumps(rows, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


class Ledger:
    """Collect one chapter's results and write ``chNN.json``.

    Parameters
    ----------
    chapter : int
        The thesis chapter the notebook reproduces.
    ledger_dir : path-like, optional
        Where ``thesis.yaml`` lives; found with :func:`find_ledger_dir` by default.
    """

    def __init__(self, chapter: int, ledger_dir: str | os.PathLike[str] | None = None) -> None:
        if isinstance(chapter, bool) or not isinstance(chapter, int) or chapter < 1:
            raise ValueError(f"chapter must be a positive int, got {chapter!r}")
        self.chapter = chapter
        self.dir = Path(ledger_dir) if ledger_dir is not None else find_ledger_dir()
        self._thesis = {e["id"]: e for e in load_thesis_entries(self.dir) if e["chapter"] == chapter}
        self._entries: dict[str, LedgerEntry] = {}

    @property
    def path(self) -> Path:
        """The file :meth:`write` writes: ``chNN.json`` beside ``thesis.yaml``."""
        return self.dir / f"ch{self.chapter:02d}.json"

    def thesis_value(self, id: str) -> Any:
        """The printed thesis value of an entry (a :class:`Printed` for numbers)."""
        try:
            return self._thesis[id]["thesis"]
        except KeyError:
            raise KeyError(f"{id!r} is not a chapter-{self.chapter} entry of thesis.yaml") from None

    def record(
        self,
        id: str,
        ours: Any,
        verdict: Verdict | None = None,
        note: str = "",
        *,
        claim: str | None = None,
        source: str | None = None,
        replace: bool = False,
        status: str | None = None,
    ) -> LedgerEntry:
        """Record what the book computed for one entry; the status comes from ``verdict``.

        Parameters
        ----------
        id : str
            The entry's id in ``thesis.yaml``. An id not listed there is a result
            the thesis does not give: pass ``claim`` and ``source``; its verdict
            must be :func:`not_given` (the default for such an id).
        ours : Any
            The computed value, JSON-serialisable and rounded on purpose.
        verdict : Verdict, optional
            The check that was made (:func:`compare_number`, :func:`claim`,
            :func:`conditional`, :func:`exact`, :func:`not_given`, or a readings
            report's :meth:`~etmpc.analysis.ReadingsReport.verdict`). If omitted,
            a numeric ``ours`` is compared with a numeric thesis value at the
            printed precision; anything else needs a verdict.
        note : str
            How the comparison was made, in words (built from computed values).
            The verdict's evidence is appended. Required unless the status is
            ``reproduced``.
        replace : bool
            Recording an id twice raises unless ``replace=True``.
        status : str, optional
            Transitional: a typed status, accepted only until every notebook
            passes a computed ``verdict``; it is turned into ``Verdict(status)``.
            Do not use it in new code.

        Returns
        -------
        LedgerEntry
        """
        if not isinstance(id, str) or not id.startswith(f"ch{self.chapter:02d}."):
            raise ValueError(f"id {id!r} must start with 'ch{self.chapter:02d}.'")
        if id in self._entries and not replace:
            raise ValueError(f"{id!r} is already recorded; pass replace=True to overwrite it")
        if status is not None:
            if verdict is not None:
                raise ValueError(f"{id!r}: pass a verdict or a status, not both")
            verdict = Verdict(status)
        if verdict is not None and not isinstance(verdict, Verdict):
            raise TypeError(f"verdict must be a Verdict (etmpc.ledger.compare_number, claim, ...), "
                            f"got {type(verdict).__name__}")
        if id in self._thesis:
            spec = self._thesis[id]
            if claim is not None or source is not None:
                raise ValueError(f"{id!r}: claim and source come from thesis.yaml; do not pass them")
            claim, source, thesis = spec["claim"], spec["source"], spec["thesis"]
            if verdict is None:
                if isinstance(thesis, Printed) and _is_number(ours):
                    verdict = compare_number(thesis, ours)
                else:
                    raise ValueError(f"{id!r}: pass a verdict (only numbers are compared automatically)")
            if verdict.status == "not-given-in-thesis":
                raise ValueError(f"{id!r} is in thesis.yaml: the thesis gives it, so it cannot be not-given")
        else:
            if claim is None or source is None:
                raise ValueError(
                    f"{id!r} is not in thesis.yaml for chapter {self.chapter}: add it there, "
                    "or pass claim= and source= for a result the thesis does not give"
                )
            thesis = None
            verdict = verdict or not_given("")
            if verdict.status != "not-given-in-thesis":
                raise ValueError(f"{id!r}: a result with no thesis value has status 'not-given-in-thesis'")
        _check_json(id, ours)
        text = " ".join(p for p in (note.strip(), verdict.evidence.strip()) if p)
        if verdict.status != "reproduced" and not text:
            raise ValueError(f"{id!r}: status {verdict.status!r} needs a note saying what was checked")
        entry = LedgerEntry(id, self.chapter, claim, source, _thesis_json(thesis), ours, verdict.status, text,
                            verdict.reading)
        self._entries[id] = entry
        return entry

    @property
    def entries(self) -> tuple[LedgerEntry, ...]:
        """Recorded entries, thesis entries first in ``thesis.yaml`` order, then extras."""
        order = list(self._thesis) + sorted(set(self._entries) - set(self._thesis))
        return tuple(self._entries[i] for i in order if i in self._entries)

    def missing(self) -> list[str]:
        """Ids of thesis entries of this chapter that have no result yet."""
        return [i for i in self._thesis if i not in self._entries]

    def write(self) -> Path:
        """Write ``chNN.json`` atomically (deterministic: fixed order, sorted keys, trailing newline).

        Raises
        ------
        ValueError
            If a thesis entry of the chapter has no result.
        """
        missing = self.missing()
        if missing:
            raise ValueError(f"chapter {self.chapter}: no result recorded for {missing}")
        rows = [_row(e) for e in self.entries]
        _atomic_write(self.path, _dumps(rows))
        return self.path

    def summary(self) -> dict[str, int]:
        """Counts per status of the recorded entries."""
        counts = {s: 0 for s in STATUSES}
        for e in self._entries.values():
            counts[e.status] += 1
        return {k: v for k, v in counts.items() if v}


def _row(entry: LedgerEntry) -> dict:
    row = asdict(entry)
    if row["reading"] is None:
        del row["reading"]
    return row


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_json(id: str, value: Any) -> None:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{id!r}: ours must be JSON-serialisable and finite (convert numpy values with "
            f"float()/round()/tolist()): {exc}"
        ) from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{id!r}: ours is not finite")


# ---------------------------------------------------------------- validation


def validate_ledger(ledger_dir: str | os.PathLike[str] | None = None) -> tuple[list[dict], list[str]]:
    """Read and validate ``thesis.yaml`` and every ``chNN.json`` of a ledger folder.

    Checks, each problem naming the file and the entry: valid JSON, a list of
    entries with the keys of :data:`ENTRY_KEYS`, a known status, a note where the
    status is not ``reproduced``, the chapter and id prefix of the file, ids unique
    across files, the thesis side equal to ``thesis.yaml``, ``not-given-in-thesis``
    exactly for ids absent from it, every ``thesis.yaml`` entry with a result, the
    file in :meth:`Ledger.write`'s format.

    Returns
    -------
    entries : list of dict
        All entries, in file order.
    problems : list of str
        Empty if the ledger is valid.
    """
    folder = Path(ledger_dir) if ledger_dir is not None else find_ledger_dir()
    problems: list[str] = []
    try:
        thesis = {e["id"]: e for e in load_thesis_entries(folder)}
    except (OSError, ValueError) as exc:
        return [], [str(exc)]
    entries: list[dict] = []
    seen: dict[str, str] = {}
    for path in sorted(folder.glob("ch*.json")):
        name = path.name
        try:
            text = path.read_text(encoding="utf-8")
            rows = json.loads(text)
        except (OSError, ValueError) as exc:
            problems.append(f"{name}: not valid JSON ({exc}); re-run its notebook")
            continue
        if not isinstance(rows, list) or not rows:
            problems.append(f"{name}: must hold a non-empty list of entries")
            continue
        if text != _dumps(rows):
            problems.append(f"{name}: not in the format Ledger.write produces (edited by hand?)")
        m = re.fullmatch(r"ch(\d+)\.json", name)
        chapter = int(m.group(1)) if m else None
        for e in rows:
            where = f"{name}: entry {e.get('id', '?') if isinstance(e, dict) else e!r}"
            if not isinstance(e, dict) or not set(ENTRY_KEYS) <= set(e):
                missing = sorted(set(ENTRY_KEYS) - set(e)) if isinstance(e, dict) else ENTRY_KEYS
                problems.append(f"{where}: missing keys {missing}")
                continue
            entries.append(e)
            if e["status"] not in STATUSES:
                problems.append(f"{where}: unknown status {e['status']!r} (allowed: {', '.join(STATUSES)})")
            if e["chapter"] != chapter or not str(e["id"]).startswith(f"ch{chapter:02d}."):
                problems.append(f"{where}: chapter {e['chapter']!r} does not match the file")
            if e["status"] != "reproduced" and not str(e.get("note", "")).strip():
                problems.append(f"{where}: status {e['status']} without a note")
            if e["id"] in seen:
                problems.append(f"{where}: id also in {seen[e['id']]}")
            seen[e["id"]] = name
            spec = thesis.get(e["id"])
            if spec is None:
                if e["status"] != "not-given-in-thesis" or e["thesis"] is not None:
                    problems.append(f"{where}: not in thesis.yaml, so it must be not-given-in-thesis with "
                                    "thesis null")
            else:
                for key in ("claim", "source", "chapter"):
                    if e[key] != spec[key]:
                        problems.append(f"{where}: {key} differs from thesis.yaml")
                if e["thesis"] != _thesis_json(spec["thesis"]):
                    problems.append(f"{where}: thesis value {e['thesis']!r} differs from thesis.yaml "
                                    f"({_thesis_json(spec['thesis'])!r})")
    chapters_with_files = {int(p.stem[2:]) for p in folder.glob("ch*.json") if p.stem[2:].isdigit()}
    for tid, spec in thesis.items():
        if tid not in seen:
            hint = "" if spec["chapter"] in chapters_with_files else f" (no ch{spec['chapter']:02d}.json at all)"
            problems.append(f"{THESIS_FILE}: entry {tid} has no result{hint}; its notebook must record it")
    return entries, problems

