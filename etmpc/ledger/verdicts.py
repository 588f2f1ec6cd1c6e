"""Statuses and the verdicts they come from (statuses are computed, never typed).

:class:`Printed` keeps a thesis number as printed (``0.2930`` keeps four
decimals); :class:`Verdict` is the outcome of a check; :func:`compare_number`,
:func:`claim`, :func:`conditional`, :func:`exact`, :func:`not_given` and
:func:`readings_verdict` build one from what was checked (the only way to get one),
and :func:`status_of` computes a status again from the recorded check.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CHECK_KINDS", "COUNTED_EVIDENCE", "EVIDENCE_KINDS", "STATUSES", "STATUS_MEANINGS", "Printed", "Verdict",
           "bound_check", "claim", "compare_number", "conditional", "evidence_kind_problem", "exact", "not_given",
           "readings_verdict", "robust_claim", "status_of", "used_as_printed"]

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
    "used-as-printed": "a value typed from the thesis and used as printed: an input of the book, not a result "
                       "(never 'reproduced', not counted)",
    "conservative": "a stated bound or constant that holds (the check could have failed) but is looser than the "
                    "sharp value; the note gives the factor",
    "depends-on-choices": "a closed-loop verdict that holds for some of the book's declared choices and readings "
                          "and not for others; the note gives the fraction and the choice that decides it",
    "control-failed": "no verdict: the book's own control failed (our corrected formula, or the independent "
                      "computation the check relies on, did not pass the same check), so the check cannot be "
                      "trusted; a defect of the book, which its tests refuse",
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


EVIDENCE_KINDS = {
    "input": "a value typed from the thesis: an input of the book, never 'reproduced', not counted",
    "identity": "holds by construction or by algebra whatever the thesis says: shown, not counted as evidence",
    "derivation": "a printed formula or constant against our derivation or a direct computation from the stated "
                  "assumptions: it could have failed",
    "sample-in-hypothesis": "samples drawn only where the statement's hypotheses hold (samples outside them are "
                            "reported apart, never as failures of the statement)",
    "experiment": "a closed-loop run (or many)",
}
"""What kind of evidence a recorded check is (``check["evidence_kind"]``)."""

COUNTED_EVIDENCE = ("derivation", "sample-in-hypothesis", "experiment")
"""The kinds that could have failed: only they can make a status ``reproduced``, ``differs`` or
``reading-dependent``, and only entries of these kinds are counted in the ledger's summary."""

_NEEDS_EVIDENCE = ("reproduced", "differs", "reading-dependent", "conservative", "depends-on-choices")


def evidence_kind_problem(kind: Any, status: str) -> str | None:
    """Why an evidence kind cannot stand with a status, or None.

    >>> evidence_kind_problem("identity", "reproduced")  # doctest: +ELLIPSIS
    "status 'reproduced' needs a check that could have failed; a check of kind 'identity' cannot (..."
    >>> evidence_kind_problem("experiment", "reproduced") is None
    True
    """
    if kind not in EVIDENCE_KINDS:
        return f"evidence_kind must be one of {', '.join(EVIDENCE_KINDS)}, got {kind!r}"
    if status == "used-as-printed" and kind != "input":
        return f"status 'used-as-printed' goes with the evidence kind 'input' only, got {kind!r}"
    if status in _NEEDS_EVIDENCE and kind not in COUNTED_EVIDENCE:
        return (f"status {status!r} needs a check that could have failed; a check of kind {kind!r} cannot "
                f"({EVIDENCE_KINDS[kind]})")
    return None


_BUILDER = object()
"""Module-private token: only the builders below construct a :class:`Verdict`."""

CHECK_KINDS = ("number", "claim", "exact", "conditional", "not-given", "readings", "robust", "bound", "input")
"""The kinds of check a :class:`Verdict` records (``Verdict.check["kind"]``)."""


@dataclass(frozen=True)
class Verdict:
    """The outcome of a check, from which the status of an entry follows.

    Not built by hand: ``Verdict("reproduced")`` raises. Use the builder of the
    check that was made (:func:`compare_number`, :func:`claim`, :func:`conditional`,
    :func:`exact`, :func:`not_given`, :func:`readings_verdict`); the status is
    computed from the recorded :attr:`check` (:func:`status_of`), and
    :func:`~etmpc.ledger.validate_ledger` computes it again from the ``check``
    stored in ``chNN.json``.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`, ``status_of(check)``.
    evidence : str
        What was checked, with the computed numbers (goes into the note).
    reading : dict or None
        For ``reading-dependent`` and readings-explored entries: the best
        reading, its value, hits, tries and the chance estimate.
    check : dict
        What was checked, enough to compute the status again: ``{"kind": ...}``
        and the inputs of the decision (see :func:`status_of`).

    Examples
    --------
    >>> claim(True, "held in 20 runs").check
    {'kind': 'claim', 'holds': True}
    >>> Verdict("reproduced")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: a Verdict is computed from a check, not typed: use compare_number, claim, ...
    """

    status: str
    evidence: str = ""
    reading: dict | None = None
    check: dict | None = None
    _token: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self._token is not _BUILDER:
            raise TypeError("a Verdict is computed from a check, not typed: use compare_number, claim, conditional, "
                            "exact, not_given or readings_verdict (etmpc.ledger)")
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")
        derived = status_of(self.check)
        if derived != self.status:
            raise ValueError(f"status {self.status!r} does not follow from the check {self.check!r} "
                             f"(it gives {derived!r})")


def _verdict(check: dict, evidence: str, reading: dict | None = None) -> Verdict:
    """The one constructor of :class:`Verdict`: the status is computed from ``check``."""
    return Verdict(status_of(check), evidence, reading, dict(check), _token=_BUILDER)


def _number_ok(printed: Printed, x: float, rtol: float | None, atol: float | None) -> bool:
    """Whether ``x`` reproduces ``printed``: in its rounding window, or within ``atol + rtol |printed|``."""
    if rtol is None and atol is None:
        lo, hi = printed.window()
        return lo <= x <= hi + 1e-15 * max(1.0, abs(hi))
    return abs(x - float(printed)) <= (atol or 0.0) + (rtol or 0.0) * abs(float(printed))


def _flag(check: dict, key: str, *, optional: bool = False) -> bool | None:
    value = check.get(key)
    if optional and value is None:
        return None
    if not isinstance(value, bool):
        raise ValueError(f"check {check.get('kind')!r}: {key} must be true or false, got {value!r}")
    return value


def _finite(check: dict, key: str, *, optional: bool = False) -> float | None:
    value = check.get(key)
    if optional and value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"check {check.get('kind')!r}: {key} must be a finite number, got {value!r}")
    return float(value)


def status_of(check: Any) -> str:
    """The status that a recorded check gives (the rule of its builder).

    ``check["kind"]`` is one of :data:`CHECK_KINDS`:

    * ``number`` (:func:`compare_number`): ``printed`` (text), ``value``, ``rtol``, ``atol``;
    * ``claim`` (:func:`claim`) and ``exact`` (:func:`exact`): ``holds``;
    * ``conditional`` (:func:`conditional`): ``hypothesis_met``, ``conclusion_holds``, ``exact``;
    * ``not-given`` (:func:`not_given`);
    * ``readings`` (:func:`readings_verdict`): ``numeric``, ``literal_hit``, ``hits``, ``chance``,
      ``chance_threshold``;
    * ``input`` (:func:`used_as_printed`): no inputs; status ``used-as-printed``;
    * ``bound`` (:func:`bound_check`): ``valid``, ``looseness`` (stated bound over the sharp value),
      ``tight_rtol``;
    * ``robust`` (:func:`robust_claim`): ``fraction`` (of the runs over the declared choices in which the
      thesis's claim holds), ``evaluated``, ``failed``.

    Any kind but ``not-given``, ``input`` and ``readings`` may carry ``control``
    (true or false): whether the book's own control passed the check (for a
    printed formula found wrong, that our corrected one passes the same
    comparison). ``control`` false gives ``control-failed`` whatever the rest says:
    a check whose reference fails is not evidence (issue 22, part 6).

    Raises
    ------
    ValueError
        For a check that is not a mapping, of an unknown kind, or with a missing or mistyped input.

    Examples
    --------
    >>> status_of({"kind": "number", "printed": "0.2930", "value": 0.2934, "rtol": None, "atol": None})
    'differs'
    >>> status_of({"kind": "conditional", "hypothesis_met": False, "conclusion_holds": None, "exact": False})
    'hypothesis-not-met'
    """
    if not isinstance(check, dict) or check.get("kind") not in CHECK_KINDS:
        kind = check.get("kind") if isinstance(check, dict) else check
        raise ValueError(f"check must be a mapping with kind one of {CHECK_KINDS}, got {kind!r}")
    kind = check["kind"]
    if "control" in check:
        if kind in ("not-given", "input", "readings"):
            raise ValueError(f"check {kind!r} takes no control")
        if not _flag(check, "control"):
            return "control-failed"
    if kind == "number":
        printed = check.get("printed")
        if not isinstance(printed, str):
            raise ValueError(f"check 'number': printed must be the printed text, got {printed!r}")
        ok = _number_ok(Printed(printed), _finite(check, "value"), _finite(check, "rtol", optional=True),
                        _finite(check, "atol", optional=True))
        return "reproduced" if ok else "differs"
    if kind == "claim":
        return "qualitative-match" if _flag(check, "holds") else "qualitative-mismatch"
    if kind == "exact":
        return "reproduced" if _flag(check, "holds") else "differs"
    if kind == "conditional":
        exact_ = _flag(check, "exact")
        if not _flag(check, "hypothesis_met"):
            return "hypothesis-not-met"
        holds = _flag(check, "conclusion_holds", optional=True)
        if holds is None:
            raise ValueError("check 'conditional': conclusion_holds must be true or false when the hypothesis is met")
        if exact_:
            return "reproduced" if holds else "differs"
        return "qualitative-match" if holds else "qualitative-mismatch"
    if kind == "not-given":
        return "not-given-in-thesis"
    if kind == "input":
        return "used-as-printed"
    if kind == "robust":
        return _robust_status(check)
    if kind == "bound":
        return _bound_status(check)
    return _readings_status(check)


def _bound_status(check: dict) -> str:
    if not _flag(check, "valid"):
        return "differs"
    looseness, rtol = _finite(check, "looseness"), _finite(check, "tight_rtol")
    if looseness < 1.0 - rtol or rtol < 0:
        raise ValueError(f"check 'bound': a valid bound is at least the sharp value (looseness >= 1), got "
                         f"{looseness!r} with tight_rtol {rtol!r}")
    return "reproduced" if looseness <= 1.0 + rtol else "conservative"


def _robust_status(check: dict) -> str:
    fraction = _finite(check, "fraction")
    for key in ("evaluated", "failed"):
        n = check.get(key)
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"check 'robust': {key} must be a nonnegative int, got {n!r}")
    if check["evaluated"] < 1 or not 0.0 <= fraction <= 1.0:
        raise ValueError(f"check 'robust': fraction {fraction!r} of {check['evaluated']} runs is not a fraction")
    if fraction == 1.0:
        return "qualitative-match"
    if fraction == 0.0:
        return "qualitative-mismatch"
    return "depends-on-choices"


def _readings_status(check: dict) -> str:
    numeric = _flag(check, "numeric")
    hits = check.get("hits")
    if isinstance(hits, bool) or not isinstance(hits, int) or hits < 0:
        raise ValueError(f"check 'readings': hits must be a nonnegative int, got {hits!r}")
    literal = _flag(check, "literal_hit")
    if literal and hits < 1:
        raise ValueError("check 'readings': a literal hit is a hit, so hits must be at least 1")
    chance = _finite(check, "chance", optional=True)
    threshold = _finite(check, "chance_threshold")
    match, miss = ("reproduced", "differs") if numeric else ("qualitative-match", "qualitative-mismatch")
    if literal:
        return match
    if hits and chance is not None and chance < threshold:
        return "reading-dependent"
    return miss


def compare_number(thesis: Any, ours: float, *, rtol: float | None = None, atol: float | None = None,
                   control: bool | None = None) -> Verdict:
    """Compare a computed number with a printed one.

    Without a tolerance, ``ours`` reproduces ``thesis`` when it lies in the
    printed rounding window (:meth:`Printed.window`); with ``rtol``/``atol``,
    when ``|ours - thesis| <= atol + rtol |thesis|``. ``control``: whether ``ours``
    passed an independent check (see :func:`exact`).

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
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if tol is not None and not (math.isfinite(float(tol)) and float(tol) >= 0):
            raise ValueError(f"{name} must be a finite nonnegative number or None, got {tol!r}")
    rtol = None if rtol is None else float(rtol)
    atol = None if atol is None else float(atol)
    if rtol is None and atol is None:
        lo, hi = p.window()
        how = f"printed {p.text} covers [{lo:.{p.decimals + 1}f}, {hi:.{p.decimals + 1}f}]"
    else:
        tol = (atol or 0.0) + (rtol or 0.0) * abs(float(p))
        how = f"tolerance {tol:.3g}"
    rel = abs(x - float(p)) / abs(float(p)) if float(p) != 0 else float("inf")
    evidence = f"ours {x:.6g} vs printed {p.text} ({how}; relative difference {rel:.2%})"
    return _verdict(_with_control({"kind": "number", "printed": p.text, "value": x, "rtol": rtol, "atol": atol},
                                  control), evidence)


def _bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool, got {type(value).__name__}")
    return bool(value)


def _with_control(check: dict, control: bool | None) -> dict:
    """``check`` with ``control`` recorded (None: no control was made)."""
    if control is not None:
        check["control"] = _bool("control", control)
    return check


def claim(holds: bool, evidence: str, *, control: bool | None = None) -> Verdict:
    """A claim without a number: ``qualitative-match`` if it ``holds``, else ``qualitative-mismatch``.

    ``control``: whether the book's own reference passed the same test (see :func:`exact`)."""
    return _verdict(_with_control({"kind": "claim", "holds": _bool("holds", holds)}, control), evidence)


def conditional(hypothesis_met: bool, conclusion_holds: bool | None, evidence: str, *,
                exact: bool = False, control: bool | None = None) -> Verdict:
    """A conditional statement "if H then C" tested on an example.

    If the example does not meet ``H``, the statement says nothing about it:
    ``hypothesis-not-met``. Otherwise the conclusion is judged: ``reproduced``
    (``exact=True``, a statement checked exactly) or ``qualitative-match``, and
    the mismatch counterparts. ``control``: whether the computation that decided
    the hypothesis passed an independent check (see :func:`exact`).
    """
    met = bool(hypothesis_met)
    if met and conclusion_holds is None:
        raise ValueError("conclusion_holds must be a bool when the hypothesis is met")
    holds = None if not met or conclusion_holds is None else bool(conclusion_holds)
    return _verdict(_with_control({"kind": "conditional", "hypothesis_met": met, "conclusion_holds": holds,
                                   "exact": bool(exact)}, control), evidence)


def not_given(evidence: str) -> Verdict:
    """A value the thesis uses but does not print."""
    return _verdict({"kind": "not-given"}, evidence)


def exact(holds: bool, evidence: str, *, control: bool | None = None) -> Verdict:
    """A statement checked exactly (a formula, an identity): ``reproduced`` or ``differs``.

    ``control`` is the positive control of the check: whether *our* formula (the
    corrected one, or the independent computation) passes the same comparison. A
    ``differs`` on a printed formula says nothing if the comparison would also
    reject a right formula; with ``control=False`` the status is
    ``control-failed`` (no verdict). ``None``: no control made.

    >>> exact(False, "printed form vs simulation", control=True).status
    'differs'
    >>> exact(False, "printed form vs simulation", control=False).status
    'control-failed'
    """
    return _verdict(_with_control({"kind": "exact", "holds": bool(holds)}, control), evidence)


def used_as_printed(evidence: str = "") -> Verdict:
    """A value typed from the thesis and used as printed: status ``used-as-printed``.

    Such a value is an input of the book, not a result, so it is never
    ``reproduced``; record it with ``evidence_kind="input"`` (the only kind it takes).

    >>> used_as_printed("the wall at p_e = 1.8 m").status
    'used-as-printed'
    """
    return _verdict({"kind": "input"}, evidence)


def bound_check(valid: bool, looseness: float, evidence: str, *, tight_rtol: float = 0.01,
                control: bool | None = None) -> Verdict:
    """A stated bound or constant against the sharp value: ``reproduced``, ``conservative`` or ``differs``.

    Parameters
    ----------
    valid : bool
        Whether the stated bound holds (it is at least the sharp value, or the
        inequality holds on every check made).
    looseness : float
        The stated bound over the sharp one (its largest ratio over the checks), >= 1
        for a valid bound. Finite.
    evidence : str
        What was checked, with the computed numbers.
    tight_rtol : float
        A valid bound within ``1 + tight_rtol`` of the sharp value is ``reproduced``;
        a looser one is ``conservative`` (it holds, but the guarantee built on it is
        weaker than it need be). An invalid bound ``differs``.
    control : bool or None
        Whether the sharp value itself passed an independent check (see :func:`exact`).

    Examples
    --------
    >>> bound_check(True, 1.41, "sqrt(2) v_bar against v_bar").status
    'conservative'
    >>> bound_check(True, 1.0, "the closed form").status
    'reproduced'
    >>> bound_check(False, 0.5, "exceeded twofold").status
    'differs'
    """
    looseness = float(looseness)
    if not math.isfinite(looseness):
        raise ValueError(f"looseness must be finite (the stated bound over the sharp value), got {looseness!r}")
    if not (isinstance(tight_rtol, (int, float)) and 0 <= tight_rtol < 1):
        raise ValueError(f"tight_rtol must be in [0, 1), got {tight_rtol!r}")
    if valid and looseness < 1.0 - tight_rtol:
        raise ValueError(f"a valid bound is at least the sharp value: looseness must be >= 1, got {looseness!r}")
    return _verdict(_with_control({"kind": "bound", "valid": bool(valid), "looseness": looseness,
                                   "tight_rtol": float(tight_rtol)}, control), evidence)


def robust_claim(robust: Any, evidence: str = "") -> Verdict:
    """The verdict of a claim tested over the declared choices (:func:`etmpc.analysis.robust_verdict`).

    ``robust`` is a :class:`~etmpc.analysis.RobustVerdict` whose ``holds`` function said
    whether *the thesis's claim* holds in a run: ``qualitative-match`` if it holds in
    every run over the declared choices, ``qualitative-mismatch`` if in none (a
    negative verdict that holds across the whole declared space), and otherwise
    ``depends-on-choices``.

    Examples
    --------
    >>> from etmpc.analysis import Choice, robust_verdict
    >>> c = [Choice("steps", 30, "chosen", (20, 60), "run length; the thesis shows none")]
    >>> robust_claim(robust_verdict(lambda seed, steps: steps < 50, c, seeds=[0], n_joint=0)).status
    'depends-on-choices'
    """
    for attr in ("fraction", "evaluated", "failed", "summary"):
        if not hasattr(robust, attr):
            raise TypeError("robust must be a RobustVerdict (etmpc.analysis.robust_verdict), "
                            f"got {type(robust).__name__}")
    check = {"kind": "robust", "fraction": float(robust.fraction), "evaluated": int(robust.evaluated),
             "failed": int(robust.failed)}
    text = " ".join(t for t in (robust.summary() + ".", evidence.strip()) if t)
    return _verdict(check, text)


def readings_verdict(*, numeric: bool, literal_hit: bool, hits: int, chance: float | None, evidence: str,
                     reading: dict | None = None, chance_threshold: float = 0.1) -> Verdict:
    """The verdict of a claim explored under readings (:meth:`etmpc.analysis.ReadingsReport.verdict`).

    ``reproduced``/``qualitative-match`` if the literal reading hits; ``reading-dependent`` if only
    other readings hit and the chance of so many hits is below ``chance_threshold``; otherwise
    ``differs``/``qualitative-mismatch`` (numeric claim or not).

    Examples
    --------
    >>> readings_verdict(numeric=True, literal_hit=False, hits=2, chance=0.01, evidence="e").status
    'reading-dependent'
    >>> readings_verdict(numeric=False, literal_hit=False, hits=2, chance=7.9, evidence="e").status
    'qualitative-mismatch'
    """
    if isinstance(hits, bool) or not isinstance(hits, (int, np.integer)) or hits < 0:
        raise ValueError(f"hits must be a nonnegative int, got {hits!r}")
    if chance is not None and not (math.isfinite(float(chance)) and float(chance) >= 0):
        raise ValueError(f"chance must be a finite nonnegative number or None (unknown), got {chance!r}")
    check = {"kind": "readings", "numeric": _bool("numeric", numeric), "literal_hit": _bool("literal_hit", literal_hit),
             "hits": int(hits), "chance": None if chance is None else float(chance),
             "chance_threshold": float(chance_threshold)}
    return _verdict(check, evidence, reading)
