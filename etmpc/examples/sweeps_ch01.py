"""The sweep of Chapter 1's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

``ch01_alg2_choices``: Algorithms 1 and 2 over the declared choices
(:data:`~etmpc.examples.chapter1.CH1_CHOICES`), every point of the robust design, 20
disturbance seeds each; read by ``book/ch01_overview.ipynb``.
"""

from __future__ import annotations

from ..analysis import RobustVerdict, robust_design, robust_from_sweep, robust_sweep_spec
from .chapter1 import CH1_CHOICES, algorithms_metrics

__all__ = ["CH1_DESIGN", "CH1_POINTS", "CH1_SEEDS", "SPECS", "algorithms_robust", "ch01_alg2_run"]

CH1_DESIGN = {"n_joint": 8, "morris_trajectories": 2, "sample_seed": 0}
"""The robust design: 8 Latin-hypercube points and 2 Morris trajectories, seed 0."""

CH1_SEEDS = 20
"""Disturbance seeds at every point (a perturbed result: at least 20)."""


def ch01_alg2_run(point: int, seed: int) -> dict:
    """One point of ``robust_design(CH1_CHOICES, **CH1_DESIGN)`` from one disturbance seed."""
    return algorithms_metrics(seed, **robust_design(CH1_CHOICES, **CH1_DESIGN).values(point))


CH1_POINTS = 31
"""``len(robust_design(CH1_CHOICES, **CH1_DESIGN).points)`` (checked by the tests and when read)."""

CH1_SPEC = robust_sweep_spec("ch01_alg2_choices", ch01_alg2_run, CH1_POINTS, seeds=CH1_SEEDS,
                             metrics=("holds", "saved", "tail ratio"), page="book/ch01_overview.ipynb")
"""Chapter 1's example at every point of its robust design."""

SPECS = (CH1_SPEC,)
"""This chapter's sweeps."""


def algorithms_robust(claim: str = "Algorithm 2: fewer solves, still stabilising", folder=None) -> RobustVerdict:
    """The robust verdict of "Algorithm 2 solves fewer OCPs while still stabilising" from the sweep's file."""
    return robust_from_sweep(CH1_SPEC, CH1_CHOICES, CH1_DESIGN, "holds", claim=claim, folder=folder)
