"""Statuses and the verdicts they come from (statuses are computed, never typed).

:class:`Printed` keeps a thesis number as printed (``0.2930`` keeps four
decimals); :class:`Verdict` is the outcome of a check; :func:`compare_number`,
:func:`claim`, :func:`conditional`, :func:`exact` and :func:`not_given` build
one from what was checked.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["STATUSES", "STATUS_MEANINGS", "Printed", "Verdict", "claim", "compare_number", "conditional", "exact",
           "not_given"]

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
    if not isinstance(holds, (bool, np.bool_)):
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
