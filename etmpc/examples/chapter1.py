"""Chapter 1's example (Algorithms 1 and 2) over the book's choices: the declared values and one run.

Chapter 1 gives no example: the page runs the plant of Section 2.5
(:func:`etmpc.models.stable_constrained_example`) under Algorithm 1 (a solve at
every step) and Algorithm 2 (the relative rule ``||e|| <= mu_1 ||x||``), with a
bounded disturbance. Every value the verdict "Algorithm 2 solves fewer OCPs while
still stabilising" depends on is declared here (:data:`CH1_CHOICES`), and
:func:`algorithms_metrics` runs one point from one disturbance seed.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import models
from ..analysis import Choice
from ..control import lyapunov_terminal_mpc
from ..simulate import simulate, uniform_box
from ..triggering import PeriodicTrigger, RelativeErrorTrigger

__all__ = ["CH1_CHOICES", "algorithms_metrics"]

CH1_CHOICES = (
    Choice("mu_1", 0.1, "chosen", (0.03, 0.3), "Algorithm 2's threshold is not printed; a factor 3 either way"),
    Choice("w_max", 0.05, "chosen", (0.01, 0.2), "the disturbance bound |w_i| <= w_max; none is printed"),
    Choice("steps", 60, "chosen", (30, 120), "simulated steps; half and twice"),
    Choice("tail", 20, "chosen", (10, 30), "the last steps over which 'still stabilising' is judged"),
    Choice("factor", 2.0, "chosen", (1.5, 3.0),
           "'the same neighbourhood': Algorithm 2's largest ||x|| over the tail within this factor of Algorithm 1's"),
)
"""Every value of Chapter 1's example that the thesis leaves open (the plant is Section 2.5's, also chosen)."""


@functools.lru_cache(maxsize=1)
def _plant():
    ex = models.stable_constrained_example()
    return ex, lyapunov_terminal_mpc(ex.A, ex.B, ex.Q, ex.R, ex.N, ex.u_max)


def algorithms_metrics(seed: int, *, mu_1: float, w_max: float, steps: int, tail: int, factor: float) -> dict:
    """Algorithms 1 and 2 from the disturbance seed ``seed`` (the same realisation for both).

    Returns
    -------
    dict
        ``holds`` (1.0 or 0.0): Algorithm 2 solved fewer OCPs and its largest
        ``||x||`` over the last ``tail`` steps is within ``factor`` of Algorithm 1's;
        ``saved`` (solves saved) and ``tail ratio`` (Algorithm 2's tail over
        Algorithm 1's).
    """
    ex, mpc = _plant()
    disturbance = uniform_box(float(w_max), 2)
    runs = [simulate(ex.step, mpc.controller("sequence"), trig, ex.x0, int(steps), disturbance=disturbance,
                     seed=int(seed)) for trig in (PeriodicTrigger(1), RelativeErrorTrigger(float(mu_1)))]
    if not np.array_equal(runs[0].w, runs[1].w):
        raise AssertionError("the two algorithms saw different disturbances")
    tails = [float(np.linalg.norm(r.x[-int(tail):], axis=1).max()) for r in runs]
    saved = runs[0].n_evaluations - runs[1].n_evaluations
    return {"holds": float(saved > 0 and tails[1] <= float(factor) * tails[0]), "saved": float(saved),
            "tail ratio": tails[1] / tails[0]}
