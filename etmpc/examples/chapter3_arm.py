"""Example 1 of Chapter 3 (the arm) over the book's choices: the declared values and one run.

Section 3.6.1 says that with the rule (3.29) the inter-calculation time drops to
one step only at about step 80. The page judges this on runs that rest on readings
of the rule and of "about", declared in :data:`ARM_CHOICES`;
:func:`arm_claim_metrics` runs one point from one disturbance seed. A run that
leaves ``X`` counts as failed (:func:`arm_left_X`), not as a verdict. The plant's
chosen parameters (:class:`~etmpc.examples.ArmParameters`: ``dt``, ``sigma``, the
weights, ``kappa``) are not varied here: each change rebuilds the example's
certified constants.
"""

from __future__ import annotations

from ..analysis import Choice
from .runs import MARGIN_TOL, example, first_unit_interval, run_summary

__all__ = ["ARM_CHOICES", "arm_claim_metrics", "arm_left_X"]

ARM_CHOICES = (
    Choice("case", "gamma = 1e-3", "reading", ("gamma_312/2", "nominal"),
           "the disturbance of Fig. 3-4 is not printed: 1e-3 (untightened), half the bound (3.12) allows "
           "(tightened), or none"),
    Choice("L_f", "lower", "reading", ("sampled", "upper"),
           "the L_f of (3.29): the certified lower bound (no finite upper bound could be certified), the "
           "sampled value, or the certified upper bound"),
    Choice("form", "corrected", "reading", ("printed",), "(3.29b) with l* = m (the proof) or as printed"),
    Choice("states", "predicted", "reading", ("measured",),
           "the sums of (3.29a) at the predicted states (the proof) or the measured ones (as printed)"),
    Choice("feasibility", True, "reading", (False,), "the rule with the feasibility check (3.11) or without"),
    Choice("window", (60, 100), "reading", ((70, 90), (50, 110)),
           "'at about step 80': the steps that count as about 80"),
)
"""The values of Example 1 that the thesis does not print, or prints in words the book reads."""


def arm_claim_metrics(seed: int, *, case: str, L_f: str, form: str, states: str, feasibility: bool,
                      window) -> dict:
    """The event-triggered run of Example 1 at one point, from the disturbance seed ``seed``.

    Returns
    -------
    dict
        ``about step 80`` (1.0: the first inter-calculation time of one step starts
        inside ``window``); ``first unit interval`` (its step; ``steps`` if none);
        ``margin`` (the smallest constraint margin, ``< 0``: the run left ``X``).
    """
    overrides = ()
    ex = example("arm")
    config = ex.reading_config(case=case, L_f=L_f, form=form, states=states, feasibility=bool(feasibility))
    run = run_summary("arm", overrides, config, int(seed), None)   # a solver failure raises
    k = first_unit_interval(run)
    lo, hi = window
    return {"about step 80": float(lo <= k <= hi), "first unit interval": float(k), "margin": float(run.margin)}


def arm_left_X(metrics) -> str | None:
    """``failed_if``: the run left ``X`` (margin below ``-MARGIN_TOL``)."""
    return "left X" if metrics["margin"] < -MARGIN_TOL else None
