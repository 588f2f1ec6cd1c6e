"""The :class:`Ledger` a chapter notebook records its results in, and its entries."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .files import (EVIDENCE_KINDS_PENDING, _atomic_write, _dumps, _id_problem, _thesis_json, find_ledger_dir,
                    load_thesis_entries)
from .verdicts import EVIDENCE_KINDS, STATUSES, Printed, Verdict, compare_number, evidence_kind_problem, not_given

if TYPE_CHECKING:
    from ..report import ResultsTable

__all__ = ["Ledger", "LedgerEntry"]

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
    check : dict or None
        What was checked (:attr:`Verdict.check`), written to ``chNN.json`` so that
        :func:`~etmpc.ledger.validate_ledger` computes the status again.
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
    check: dict | None = field(default=None, repr=False)


class Ledger:
    """Collect one chapter's results and write ``chNN.json``.

    Parameters
    ----------
    chapter : int
        The thesis chapter the notebook reproduces.
    ledger_dir : path-like, optional
        The ledger folder (holding ``thesis/chNN.yaml``); found with :func:`find_ledger_dir` by default.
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
        """The file :meth:`write` writes: ``chNN.json`` in the ledger folder."""
        return self.dir / f"ch{self.chapter:02d}.json"

    def thesis_value(self, id: str) -> Any:
        """The printed thesis value of an entry (a :class:`Printed` for numbers)."""
        try:
            return self._thesis[id]["thesis"]
        except KeyError:
            raise KeyError(f"{id!r} is not a chapter-{self.chapter} entry of "
                           f"thesis/ch{self.chapter:02d}.yaml") from None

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
        evidence_kind: str | None = None,
    ) -> LedgerEntry:
        """Record what the book computed for one entry; the status comes from ``verdict``.

        Parameters
        ----------
        id : str
            The entry's id in ``thesis/chNN.yaml``. An id not listed there is a result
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
        status : None
            Refused: a status is computed from a ``verdict``, never typed (kept in
            the signature so that an old call fails with this explanation).
        evidence_kind : str
            What kind of evidence the check is, one of :data:`EVIDENCE_KINDS`:
            ``input`` (a value typed from the thesis), ``identity`` (holds by
            construction), ``derivation``, ``sample-in-hypothesis`` or
            ``experiment``. Stored in the check. Required, except in the chapters of
            :data:`~etmpc.ledger.files.EVIDENCE_KINDS_PENDING`. A ``reproduced``,
            ``differs`` or ``reading-dependent`` status needs a kind that could have
            failed (:data:`COUNTED_EVIDENCE`).

        Returns
        -------
        LedgerEntry
        """
        if not isinstance(id, str) or not id.startswith(f"ch{self.chapter:02d}."):
            raise ValueError(f"id {id!r} must start with 'ch{self.chapter:02d}.'")
        problem = _id_problem(id, self.chapter)
        if problem:
            raise ValueError(problem)
        if id in self._entries and not replace:
            raise ValueError(f"{id!r} is already recorded; pass replace=True to overwrite it")
        if status is not None:
            raise TypeError(f"{id!r}: status= is not accepted; a status is computed from the check that was made: "
                            "pass verdict=compare_number(...), claim(...), conditional(...), exact(...) or "
                            "not_given(...)")
        if verdict is not None and not isinstance(verdict, Verdict):
            raise TypeError(f"verdict must be a Verdict (etmpc.ledger.compare_number, claim, ...), "
                            f"got {type(verdict).__name__}")
        if id in self._thesis:
            spec = self._thesis[id]
            if claim is not None or source is not None:
                raise ValueError(f"{id!r}: claim and source come from thesis/chNN.yaml; do not pass them")
            claim, source, thesis = spec["claim"], spec["source"], spec["thesis"]
            if verdict is None:
                if isinstance(thesis, Printed) and _is_number(ours):
                    verdict = compare_number(thesis, ours)
                else:
                    raise ValueError(f"{id!r}: pass a verdict (only numbers are compared automatically)")
            if verdict.status == "not-given-in-thesis":
                raise ValueError(f"{id!r} is in thesis/chNN.yaml: the thesis gives it, so it cannot be not-given")
        else:
            if claim is None or source is None:
                raise ValueError(
                    f"{id!r} is not in thesis/ch{self.chapter:02d}.yaml: add it there, "
                    "or pass claim= and source= for a result the thesis does not give"
                )
            thesis = None
            verdict = verdict or not_given("")
            if verdict.status != "not-given-in-thesis":
                raise ValueError(f"{id!r}: a result with no thesis value has status 'not-given-in-thesis'")
        check = dict(verdict.check)
        if evidence_kind is not None:
            problem = evidence_kind_problem(evidence_kind, verdict.status)
            if problem:
                raise ValueError(f"{id!r}: {problem}")
            check["evidence_kind"] = evidence_kind
        elif self.chapter not in EVIDENCE_KINDS_PENDING:
            raise ValueError(f"{id!r}: pass evidence_kind=, one of {', '.join(EVIDENCE_KINDS)} (what kind of "
                             "evidence the check is)")
        _check_json(id, ours)
        text = " ".join(p for p in (note.strip(), verdict.evidence.strip()) if p)
        if verdict.status != "reproduced" and not text:
            raise ValueError(f"{id!r}: status {verdict.status!r} needs a note saying what was checked")
        entry = LedgerEntry(id, self.chapter, claim, source, _thesis_json(thesis), ours, verdict.status, text,
                            verdict.reading, check)
        self._entries[id] = entry
        return entry

    @property
    def entries(self) -> tuple[LedgerEntry, ...]:
        """Recorded entries, thesis entries first in file order, then extras."""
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

    def table(self, width: int = 90) -> "ResultsTable":
        """The recorded entries as a table (id, status, evidence kind, ours), for the end of a chapter page.

        ``ours`` is shortened to ``width`` characters (the ledger page has it whole).
        """
        from ..report import ResultsTable

        def short(value: Any) -> str:
            text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
            return text if len(text) <= width else text[:width - 3] + "..."

        return ResultsTable(("entry", "status", "evidence", "ours"),
                            [(e.id, e.status, (e.check or {}).get("evidence_kind") or "not declared yet",
                              short(e.ours)) for e in self.entries])

    def status_table(self) -> "ResultsTable":
        """Counts per status of the recorded entries, inputs and identities apart (the box atop a page).

        Entries whose evidence kind is ``input`` or ``identity`` are not evidence and are
        counted in rows of their own, as on the ledger page.
        """
        from ..report import ResultsTable

        kind = lambda e: (e.check or {}).get("evidence_kind")  # noqa: E731
        counted = [e for e in self._entries.values() if kind(e) not in ("input", "identity")]
        rows = [(s, str(sum(e.status == s for e in counted))) for s in STATUSES
                if any(e.status == s for e in counted)]
        for label, k in (("inputs (not counted)", "input"), ("identities (not counted)", "identity")):
            n = sum(kind(e) == k for e in self._entries.values())
            if n:
                rows.append((label, str(n)))
        return ResultsTable(("status", "entries"), rows)

    def summary(self) -> dict[str, int]:
        """Counts per status of the recorded entries."""
        counts = {s: 0 for s in STATUSES}
        for e in self._entries.values():
            counts[e.status] += 1
        return {k: v for k, v in counts.items() if v}


def _row(entry: LedgerEntry) -> dict:
    row = asdict(entry)
    for key in ("reading", "check"):
        if row[key] is None:
            del row[key]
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
