"""Theorem 2 (Section 2.5) over the book's choices: the example's declared values and one run.

Section 2.5 gives no example, so every value of the page's example
(:func:`etmpc.models.stable_constrained_example`) is chosen by the book. They are
declared here as :class:`~etmpc.analysis.Choice` with their plausible
alternatives (:data:`THM2_CHOICES`). :func:`theorem2_metrics` runs one point:

* the constants of (2.36)-(2.37) estimated by sampling (``seed`` is the
  sampling seed: the estimates are the only random part);
* ``Theta`` of (2.38) rearranged (:func:`etmpc.theory.maximize_theta`) and of
  (2.39) as printed (:func:`etmpc.theory.theta_printed`);
* the held-first-input MPC under each trigger, for ``steps`` steps.

Its metrics say whether the loop is stabilising in the sense the page checks:
``V_N*`` decreases at every step while ``V_N* > 1e-9 V_N*(x0)``, and
``||x(T)|| < 1e-3 ||x0||``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import models, theory
from ..analysis import Choice, estimate_mpc_iss_constants
from ..control import lyapunov_terminal_mpc
from ..simulate import simulate
from ..triggering import RelativeErrorTrigger

__all__ = ["THM2_CHOICES", "THM2_CONVERGED", "THM2_STEPS", "THM2_V_TOL", "theorem2_metrics"]

THM2_STEPS = 80
"""Simulated steps of every run (the page's ``T5``)."""

THM2_V_TOL = 1e-9
"""``V_N*`` is checked while ``V_N*(x(k)) > THM2_V_TOL V_N*(x0)`` (below it, solver noise)."""

THM2_CONVERGED = 1e-3
"""``||x(T)|| / ||x0||`` below this counts as converged (the page's ``CONVERGED``)."""

THM2_CHOICES = (
    Choice("N", 10, "chosen", (5, 20), "Section 2.5 gives no example; half and twice the page's horizon"),
    Choice("R", 1.0, "chosen", (0.1, 10.0), "input weight (Q = I); a decade either way"),
    Choice("sigma", 0.5, "chosen", (0.2, 0.9), "(2.39) needs 0 < sigma < 1; the midpoint and both sides"),
    Choice("x0_scale", 1.0, "chosen", (0.5, 2.0), "x0 = [5, -5] saturates |u| <= 1; half and twice"),
    Choice("damping", 0.985, "chosen", (0.95, 0.995),
           "spectral radius of the open-loop stable A (Theorem 2 needs |eig| < 1)"),
    Choice("radius", 8.0, "chosen", (4.0, 16.0), "half-width of the box in which the constants are sampled"),
    Choice("n_samples", 200, "chosen", (100, 400), "states sampled for the constant estimates"),
)
"""Every value of the Section 2.5 example: all chosen (the thesis gives no example)."""


def _stabilising(mpc, run, x0_norm: float) -> bool:
    Vs = np.array([mpc.solve(x).cost for x in run.x[:-1]])
    live = Vs[:-1] > THM2_V_TOL * Vs[0]
    decreasing = bool(np.all(np.diff(Vs)[live] < 0))
    return decreasing and float(np.linalg.norm(run.x[-1])) < THM2_CONVERGED * x0_norm


def theorem2_metrics(seed: int, *, N: int, R: float, sigma: float, x0_scale: float, damping: float,
                     radius: float, n_samples: int) -> dict:
    """One point of :data:`THM2_CHOICES` from the sampling seed ``seed``: is each trigger stabilising?

    Returns
    -------
    dict
        ``rearranged stabilises`` and ``printed stabilises`` (1.0 or 0.0): Theorem 2's
        claim with (2.38) rearranged and with (2.39) as printed; ``rearranged solves``
        (OCP solves in ``THM2_STEPS`` steps) and ``log10 theta`` (the rearranged Theta).
    """
    base = models.stable_constrained_example()
    A = base.A * (float(damping) / 0.985)
    ex = dataclasses.replace(base, A=A, R=float(R) * np.eye(1), x0=float(x0_scale) * base.x0, sigma=float(sigma),
                             N=int(N))
    mpc = lyapunov_terminal_mpc(ex.A, ex.B, ex.Q, ex.R, ex.N, ex.u_max)
    cst = estimate_mpc_iss_constants(mpc, radius=float(radius), n_samples=int(n_samples), seed=int(seed))
    consts = (cst.C_q, cst.L_tilde, cst.C_A, cst.C_B)
    eps, theta = theory.maximize_theta(*consts, ex.sigma, "thesis")
    theta_printed = theory.theta_printed(*consts, eps, ex.sigma)
    x0_norm = float(np.linalg.norm(ex.x0))
    out = {}
    for label, th in (("rearranged", theta), ("printed", theta_printed)):
        run = simulate(ex.step, mpc.controller("hold-first"), RelativeErrorTrigger.from_theta(th), ex.x0, THM2_STEPS)
        out[f"{label} stabilises"] = float(_stabilising(mpc, run, x0_norm))
        if label == "rearranged":
            out["rearranged solves"] = float(run.n_evaluations)
    out["log10 theta"] = float(np.log10(theta))
    return out
