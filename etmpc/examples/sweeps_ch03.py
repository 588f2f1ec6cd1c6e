"""The robust sweeps of Chapter 3's page (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

``ch03_arm_choices``: Example 1 (the arm) over the readings of its claim
(:data:`~etmpc.examples.chapter3_arm.ARM_CHOICES`), every point of the robust design,
20 disturbance seeds each.

``ch03_vehicle_choices``: Example 2 (the vehicle) over its declared choices and
readings (:data:`~etmpc.examples.chapter3_vehicle.VEHICLE_CHOICES`), every point
of the robust design, 20 disturbance seeds each; read by
``book/ch03_event_based_nmpc_discrete_time.ipynb``. (The other Chapter 3 sweeps,
the perturbed seeds, are declared in :mod:`etmpc.examples.sweeps`.)
"""

from __future__ import annotations

from ..analysis import RobustVerdict, robust_design, robust_from_sweep, robust_sweep_spec
from .chapter3_arm import ARM_CHOICES, arm_claim_metrics, arm_left_X
from .chapter3_vehicle import VEHICLE_CHOICES, vehicle_claim_metrics, vehicle_left_X

__all__ = ["ARM_DESIGN", "ARM_POINTS", "ARM_SEEDS", "SPECS", "VEHICLE_DESIGN", "VEHICLE_POINTS", "VEHICLE_SEEDS",
           "arm_robust", "ch03_arm_choice_run", "ch03_vehicle_choice_run", "vehicle_robust"]

VEHICLE_DESIGN = {"n_joint": 8, "morris_trajectories": 2, "sample_seed": 0}
"""The robust design: 8 Latin-hypercube points and 2 Morris trajectories, seed 0."""

VEHICLE_SEEDS = 20
"""Disturbance seeds at every point (a perturbed result: at least 20)."""


def ch03_vehicle_choice_run(point: int, seed: int) -> dict:
    """One point of ``robust_design(VEHICLE_CHOICES, **VEHICLE_DESIGN)`` from one disturbance seed."""
    return vehicle_claim_metrics(seed, **robust_design(VEHICLE_CHOICES, **VEHICLE_DESIGN).values(point))


VEHICLE_POINTS = 48
"""``len(robust_design(VEHICLE_CHOICES, **VEHICLE_DESIGN).points)`` (checked by the tests and when read)."""

VEHICLE_SPEC = robust_sweep_spec("ch03_vehicle_choices", ch03_vehicle_choice_run, VEHICLE_POINTS,
                                 seeds=VEHICLE_SEEDS, metrics=("fewer solves", "scarce far", "solves", "margin"),
                                 failed_if=vehicle_left_X, page="book/ch03_event_based_nmpc_discrete_time.ipynb")
"""Example 2 at every point of its robust design."""

ARM_DESIGN = {"n_joint": 8, "morris_trajectories": 2, "sample_seed": 0}
"""The robust design of the arm's readings: 8 Latin-hypercube points and 2 Morris trajectories, seed 0."""

ARM_SEEDS = 20
"""Disturbance seeds at every point (a perturbed result: at least 20)."""

ARM_POINTS = 31
"""``len(robust_design(ARM_CHOICES, **ARM_DESIGN).points)`` (checked by the tests and when read)."""


def ch03_arm_choice_run(point: int, seed: int) -> dict:
    """One point of ``robust_design(ARM_CHOICES, **ARM_DESIGN)`` from one disturbance seed."""
    return arm_claim_metrics(seed, **robust_design(ARM_CHOICES, **ARM_DESIGN).values(point))


ARM_SPEC = robust_sweep_spec("ch03_arm_choices", ch03_arm_choice_run, ARM_POINTS, seeds=ARM_SEEDS,
                             metrics=("about step 80", "first unit interval", "margin"), failed_if=arm_left_X,
                             page="book/ch03_event_based_nmpc_discrete_time.ipynb")
"""Example 1 at every point of its robust design."""

SPECS = (ARM_SPEC, VEHICLE_SPEC)
"""This chapter's robust sweeps."""


def arm_robust(claim: str = "Example 1: first unit interval at about step 80", folder=None) -> RobustVerdict:
    """The robust verdict of "about step 80" from the sweep's file (a run that left ``X`` counts as failed)."""
    return robust_from_sweep(ARM_SPEC, ARM_CHOICES, ARM_DESIGN, "about step 80", claim=claim, folder=folder)


def vehicle_robust(metric: str, claim: str = "", folder=None) -> RobustVerdict:
    """The robust verdict of ``"fewer solves"`` or ``"scarce far"`` from the sweep's file (a run that
    left ``X`` counts as failed)."""
    if metric not in ("fewer solves", "scarce far"):
        raise ValueError(f"metric must be 'fewer solves' or 'scarce far', got {metric!r}")
    return robust_from_sweep(VEHICLE_SPEC, VEHICLE_CHOICES, VEHICLE_DESIGN, metric, claim=claim, folder=folder)
