"""The sweep of Chapter 2's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

``ch02_thm2_choices``: Theorem 2's example over its declared choices
(:data:`~etmpc.examples.theorem2.THM2_CHOICES`), every point of the robust
design, 3 sampling seeds each; read by ``book/ch02_event_triggered_discrete_time.ipynb``.
"""

from __future__ import annotations

from ..analysis import RobustVerdict, robust_design, robust_from_sweep, robust_sweep_spec
from .theorem2 import THM2_CHOICES, theorem2_metrics

__all__ = ["SPECS", "THM2_DESIGN", "THM2_POINTS", "THM2_SEEDS", "ch02_thm2_run", "theorem2_robust"]

THM2_DESIGN = {"n_joint": 12, "morris_trajectories": 3, "sample_seed": 0}
"""The robust design of Theorem 2's choices: 12 Latin-hypercube points and 3 Morris trajectories, seed 0."""

THM2_SEEDS = 3
"""Sampling seeds of the constant estimates at every point (the runs are otherwise deterministic)."""


def ch02_thm2_run(point: int, seed: int) -> dict:
    """One point of ``robust_design(THM2_CHOICES, **THM2_DESIGN)`` from one sampling seed."""
    return theorem2_metrics(seed, **robust_design(THM2_CHOICES, **THM2_DESIGN).values(point))


THM2_POINTS = 50
"""``len(robust_design(THM2_CHOICES, **THM2_DESIGN).points)`` (checked by the tests and when read)."""

THM2_SPEC = robust_sweep_spec("ch02_thm2_choices", ch02_thm2_run, THM2_POINTS, seeds=THM2_SEEDS,
                              metrics=("rearranged stabilises", "rearranged solves", "printed stabilises",
                                       "log10 theta"),
                              page="book/ch02_event_triggered_discrete_time.ipynb")
"""Theorem 2's example at every point of its robust design."""

SPECS = (THM2_SPEC,)
"""This chapter's sweeps."""


def theorem2_robust(metric: str = "rearranged stabilises", claim: str = "", folder=None) -> RobustVerdict:
    """The robust verdict of ``"rearranged stabilises"`` or ``"printed stabilises"`` from the sweep's file."""
    if metric not in ("rearranged stabilises", "printed stabilises"):
        raise ValueError(f"metric must be 'rearranged stabilises' or 'printed stabilises', got {metric!r}")
    return robust_from_sweep(THM2_SPEC, THM2_CHOICES, THM2_DESIGN, metric, claim=claim, folder=folder)
