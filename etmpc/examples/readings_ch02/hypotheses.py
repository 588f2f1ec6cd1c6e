"""Readings of the hypotheses of Propositions 1-2, failure causes, and the threshold sweep.
"""

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ... import theory
from ..._validation import check_choice
from ...analysis import Axis, ReadingsReport, explore_readings
from ...ledger import Verdict, conditional
from ._data import PrintedData, _Loops, data_misprints, printed_data
from .mu_pattern import _held_run, _mu_axis, _mu_reading, pattern_of

__all__ = ["Hypothesis", "Sweep", "explore_hypothesis", "failure_causes", "hypothesis_verdict", "threshold_sweep"]


# ---------------------------------------------------------------- Propositions 1 and 2


@dataclass(frozen=True, repr=False)
class Hypothesis:
    """The hypothesis ``k* > 1`` for all ``k_i``: met iff ``sup_x(k_i) ||e(k_i+1)|| / ||x(k_i+1)|| <= mu``."""

    mu: float
    sup_ratio: float

    @property
    def met(self) -> bool:
        return bool(self.sup_ratio <= self.mu)

    def __str__(self) -> str:
        return f"sup {self.sup_ratio:.3g} {'<=' if self.met else '>'} mu {self.mu:.4g}"

    def __repr__(self) -> str:
        # the outcome is yes or no: readings count as distinct by it (the chance estimate)
        return f"Hypothesis(met={self.met})"


def explore_hypothesis(mu_printed: float, which: str = "event", *, data: dict[str, PrintedData] | None = None,
                       p_single: float = 0.5) -> ReadingsReport:
    """Readings of the hypothesis of Proposition 1 (``"event"``) or 2 (``"self"``): data x mu.

    ``"event"``: ``k* > 1`` of (2.21) for all ``k_i``, from the one-step closed
    forms (:func:`etmpc.theory.first_step_error_ratio_range`). ``"self"``:
    ``k** > 1`` of (2.24) for all ``k_i``, from ``C`` of (2.22)
    (:func:`etmpc.theory.self_trigger_first_step_range`). ``mu`` as in
    :func:`explore_pattern`. ``p_single = 0.5``: a yes/no outcome with no prior
    either way (readings are distinct by the outcome, so chance is at most 1:
    a hit of this explorer is never evidence by itself).
    """
    check_choice("which", which, ("event", "self"))
    data = data if data is not None else data_misprints()
    loops = _Loops(data)
    axes = (Axis("data", {k: k for k in data}), _mu_axis(mu_printed))

    def evaluate(data, mu):
        lp = loops.loop(data)
        if which == "event":
            _, hi = theory.first_step_error_ratio_range(lp.data.A, lp.data.B, lp.K)
        else:
            _, hi = theory.self_trigger_first_step_range(theory.self_trigger_matrix(lp.data.A, lp.data.B, lp.K))
        return Hypothesis(_mu_reading(loops, data, mu), hi)

    name = "k* > 1 (2.21)" if which == "event" else "k** > 1 (2.24)"
    return explore_readings(evaluate, axes, f"{name} for all k_i", claim=f"hypothesis of Proposition "
                            f"{1 if which == 'event' else 2}", matches=lambda h: h.met,
                            distance=lambda h: 0.0 if h.met else float(min(h.sup_ratio / h.mu, 1e300)),
                            p_single=p_single)


def hypothesis_verdict(report: ReadingsReport, evidence: str, conclusion_holds: bool | None = None, *,
                       control: bool | None = None) -> Verdict:
    """The verdict of a conditional proposition from the readings of its hypothesis.

    If the literal reading meets the hypothesis, the conclusion is judged
    (:func:`etmpc.ledger.conditional`); otherwise the status is
    ``hypothesis-not-met``, and the evidence says whether any other reading
    meets it. The readings summary is attached either way. ``control``: whether
    the computation that decides the hypothesis passed an independent check
    (:func:`etmpc.ledger.conditional`).
    """
    rv = report.verdict()
    if report.literal.hit:
        return dataclasses.replace(conditional(True, conclusion_holds, evidence, control=control),
                                   reading=rv.reading)
    others = (f"No reading meets it ({report.summary()})." if not report.hits else
              f"Only non-literal readings meet it, best '{rv.reading['best']}' ({report.summary()}).")
    return dataclasses.replace(conditional(False, None, f"{evidence} {others}", control=control),
                               reading=rv.reading)


def failure_causes(report: ReadingsReport, top: int = 4) -> list[tuple[str, int]]:
    """The ``top`` commonest causes of the failed readings, numbers in the messages replaced by ``#``.

    Examples
    --------
    >>> rep = explore_readings(lambda x: 1 / x if x else 1 / 0, [Axis("x", {"a": 1.0, "b": 0.0})], "1.0")
    >>> failure_causes(rep)
    [('ZeroDivisionError: division by zero', 1)]
    """
    counts = Counter(re.sub(r"-?\d[\d.e+-]*", "#", r.error)[:80] for r in report.failed)
    return counts.most_common(top)


# ---------------------------------------------------------------- the threshold sweep


@dataclass(frozen=True, eq=False)
class Sweep:
    """The event-triggered loop for a range of thresholds.

    Attributes
    ----------
    mus : ndarray
    mean_inter_event : ndarray
        ``steps / updates`` (a run that never updates again counts one update).
    diverged : ndarray of bool
        ``||x(T)|| > ||x(0)||``: such a run's long "inter-event time" is the
        loop running open with a held input, not a saving.
    final_norms : ndarray
    """

    mus: np.ndarray
    mean_inter_event: np.ndarray
    diverged: np.ndarray
    final_norms: np.ndarray

    @property
    def converging_mean(self) -> np.ndarray:
        """:attr:`mean_inter_event` with ``nan`` where the run diverged (a gap in the curve)."""
        return np.where(self.diverged, np.nan, self.mean_inter_event)

    def first_mu_reaching(self, mean: float) -> float | None:
        """The smallest ``mu`` of a converging run whose mean inter-event time is at least ``mean``."""
        ok = ~self.diverged & (self.mean_inter_event >= mean)
        return float(self.mus[ok][0]) if ok.any() else None


def threshold_sweep(mus, *, steps: int = 60, data: PrintedData | None = None) -> Sweep:
    """Run the LQR loop of (2.40) with the event trigger ``||e|| <= mu ||x||`` for each ``mu``."""
    lp = _Loops({"d": data if data is not None else printed_data()}).loop("d")
    mus = np.asarray(mus, dtype=float)
    runs = [_held_run(lp, float(m), steps) for m in mus]
    pats = [pattern_of(r) for r in runs]
    return Sweep(mus, np.array([steps / r.n_evaluations for r in runs]), np.array([p.diverged for p in pats]),
                 np.array([float(np.linalg.norm(r.x[-1])) for r in runs]))
