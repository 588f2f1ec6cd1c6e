"""Example 2 of Chapter 3 (the vehicle) over the book's choices: the declared values and one run.

The page's verdicts on Example 2, "the event trigger reduces the OCP solves" and
"updates are scarcer far from the target and more frequent near it", are judged
on runs whose parameters are partly printed (Section 3.6.2: ``dt``, ``N``, ``Q``,
``R``, ``x0``, the input bound) and partly chosen or read by the book. The
chosen and read values are declared in :data:`VEHICLE_CHOICES`;
:func:`vehicle_claim_metrics` runs one point from one disturbance seed. A run
that leaves ``X`` is outside the setting of the claims and counts as failed
(:func:`vehicle_left_X`), not as a verdict.
"""

from __future__ import annotations

import numpy as np

from ..analysis import Choice
from .runs import MARGIN_TOL, example, far_near_rates, run_summary

__all__ = ["VEHICLE_CHOICES", "vehicle_claim_metrics", "vehicle_left_X"]

VEHICLE_CHOICES = (
    Choice("unit", "per second", "reading", ("per step",),
           "the printed ||w|| <= 0.7 read as a velocity (0.07 m per step, the page's reading) or per step"),
    Choice("L_f", "upper", "reading", ("lower", "sampled"),
           "the L_f of (3.29): the certified upper bound, its lower bound, or the sampled value"),
    Choice("form", "corrected", "reading", ("printed",), "(3.29b) with l* = m (the proof) or as printed"),
    Choice("states", "predicted", "reading", ("measured",),
           "the sums of (3.29a) at the predicted states (the proof) or the measured ones (as printed)"),
    Choice("y_T", -0.5, "chosen", (0.0, 0.5), "the view-cone margin is not printed; 0.5 is Chapter 7's reading"),
    Choice("angle_of_view", float(np.pi / 3), "chosen", (float(np.pi / 4), float(np.pi / 2)),
           "the camera's angle of view is not printed; 45 and 90 degrees"),
    Choice("r_max", 10.0, "chosen", (8.0, 15.0), "the camera's range is not printed; x0 is 7.3 m away"),
    Choice("terminal_factor", 10.0, "chosen", (3.0, 30.0), "the terminal weight V = c x'Qx; a factor 3 either way"),
    Choice("steps", 150, "chosen", (100, 200), "simulated steps; the run length is not printed"),
    Choice("near", 0.5, "chosen", (0.25, 0.75),
           "where 'near the target' begins, as a fraction of the initial distance"),
)
"""The values of Example 2 that the thesis does not print, or prints in words the book reads."""


def vehicle_claim_metrics(seed: int, *, unit: str, L_f: str, form: str, states: str, y_T: float,
                          angle_of_view: float, r_max: float, terminal_factor: float, steps: int,
                          near: float) -> dict:
    """The event-triggered run of Example 2 at one point, from the disturbance seed ``seed``.

    Returns
    -------
    dict
        ``fewer solves`` (1.0: fewer OCP solves than steps, the periodic scheme's
        count); ``scarce far`` (1.0: solves per step lower far from the target than
        near it; 0.0 also when the run never comes near); ``solves``; ``margin``
        (the smallest constraint margin, ``< 0``: the run left ``X``).
    """
    overrides = (("angle_of_view", float(angle_of_view)), ("r_max", float(r_max)),
                 ("terminal_factor", float(terminal_factor)), ("y_T", float(y_T)))
    ex = example("vehicle", **dict(overrides))
    config = ex.reading_config(w=ex.params.w_max, unit=unit, L_f=L_f, form=form, states=states)
    run = run_summary("vehicle", overrides, config, int(seed), int(steps))   # a solver failure raises
    far, near_rate = far_near_rates(run, float(near))
    scarce = bool(np.isfinite(far) and np.isfinite(near_rate) and far < near_rate)
    return {"fewer solves": float(run.n_evaluations < run.steps), "scarce far": float(scarce),
            "solves": float(run.n_evaluations), "margin": float(run.margin)}


def vehicle_left_X(metrics) -> str | None:
    """``failed_if``: the run left ``X`` (margin below ``-MARGIN_TOL``)."""
    return "left X" if metrics["margin"] < -MARGIN_TOL else None
