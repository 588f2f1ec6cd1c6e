"""The heavy sweeps of Chapter 5's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

See :mod:`etmpc.examples.sweeps`: each ``run`` is a module-level function that calls
the example's own functions (no copy of their logic).

=====================  ==========================================================  ===================================
name                   the sweep                                                   page
=====================  ==========================================================  ===================================
``ch05_seeds``         Section 5.5: both schemes under the rule (5.27a)-(5.27c)    ``ch05_aperiodic_mpc_perturbation``
                       and re-solving every ``N``, over perturbed seeds
``ch05_gamma_sigma``   beyond the thesis: solves saved and cost lost over the      ``ch05_aperiodic_mpc_perturbation``
                       disturbance bound ``gamma`` (and ``sigma``), over seeds
=====================  ==========================================================  ===================================

:func:`gamma_sigma_summaries` reads ``ch05_gamma_sigma`` when the page asks
for the registered grid, and computes the sweep live when a reader changed the
bounds, the ``sigma`` values, the seed count or the example's parameters.
"""

from __future__ import annotations

import functools
from typing import Sequence

from ..analysis.artifacts import SweepSpec, seed_summaries, spec_summaries
from .aperiodic import SCHEMES, seed_metrics, sweep_metrics

__all__ = ["CH05_GAMMAS", "CH05_SIGMAS", "SPECS", "ch05_gamma_run", "ch05_seed_run", "gamma_sigma_summaries"]

CH05_CASE = "Section 5.5"
"""The one grid point of ``ch05_seeds``: the example of Section 5.5 as the page builds it."""

CH05_GAMMAS = (0.003, 0.01, 0.03, 0.1)
"""The disturbance bounds ``gamma`` of the sweep ``ch05_gamma_sigma``."""

CH05_SIGMAS = (0.5, 0.99)
"""The values of ``sigma`` of (5.27a) at each ``gamma`` of ``ch05_gamma_sigma``."""

CH05_SWEEP_STEPS = 40
"""Steps of each run of ``ch05_gamma_sigma`` (the default of :func:`~etmpc.examples.aperiodic.sweep_metrics`)."""


def ch05_seed_run(case: str, seed: int, overrides: tuple = ()) -> dict:
    """Both schemes of Section 5.5 from one seed, under the rule (5.27a)-(5.27c) and re-solving every ``N``, and
    the baseline (a solve at every step): :func:`~etmpc.examples.aperiodic.seed_metrics`, from fresh examples
    (every solve of the run warm-started within the run only). ``case``: ``"Section 5.5"`` (the only one)."""
    if case != CH05_CASE:
        raise ValueError(f"case must be {CH05_CASE!r}, got {case!r}")
    return seed_metrics(seed, overrides=tuple(overrides))


def ch05_gamma_run(gamma: float, seed: int, sigmas: Sequence[float] = CH05_SIGMAS, overrides: tuple = ()) -> dict:
    """One seed at the disturbance bound ``gamma``: for each ``sigma`` of ``sigmas`` and scheme, the fraction of
    OCP solves saved and the cost ratio against a solve at every step
    (:func:`~etmpc.examples.aperiodic.sweep_metrics`, ``CH05_SWEEP_STEPS`` steps)."""
    return sweep_metrics(seed, gamma=gamma, sigmas=tuple(sigmas), steps=CH05_SWEEP_STEPS, overrides=tuple(overrides))


def _seed_metric_names() -> tuple[str, ...]:
    per = [f"{scheme}, {rule}: {metric}" for scheme in SCHEMES for rule in ("rule", "every N")
           for metric in ("solves", "cost", "final", "mean error", "degenerate")]
    return ("baseline: cost", "baseline: solves", *per)


def _gamma_metric_names(sigmas: Sequence[float]) -> tuple[str, ...]:
    return tuple(f"{scheme}, sigma={sigma:g}: {what}" for sigma in sigmas for scheme in SCHEMES
                 for what in ("saved", "cost ratio"))


SEEDS_SPEC = SweepSpec("ch05_seeds", ch05_seed_run, {"case": [CH05_CASE]}, seeds=20, headline={"case": CH05_CASE},
                       metrics=_seed_metric_names(), page="book/ch05_aperiodic_mpc_perturbation.ipynb")
"""Section 5.5 over 20 perturbed seeds (one run: the five closed loops of :func:`ch05_seed_run`)."""

GAMMA_SIGMA_SPEC = SweepSpec("ch05_gamma_sigma", ch05_gamma_run, {"gamma": list(CH05_GAMMAS)}, seeds=20,
                             headline={"gamma": 0.03}, metrics=_gamma_metric_names(CH05_SIGMAS),
                             page="book/ch05_aperiodic_mpc_perturbation.ipynb")
"""The sweep beyond the thesis: ``gamma`` of :data:`CH05_GAMMAS`, each with the ``sigma`` of :data:`CH05_SIGMAS`."""

SPECS: tuple[SweepSpec, ...] = (SEEDS_SPEC, GAMMA_SIGMA_SPEC)
"""This chapter's sweeps."""


def gamma_sigma_summaries(gammas: Sequence[float], sigmas: Sequence[float], seeds: int, *,
                          overrides: tuple = (), n_jobs: int | None = None) -> dict:
    """The sweep beyond the thesis as one :class:`~etmpc.analysis.SeedSummary` per ``gamma``.

    From the file of ``ch05_gamma_sigma`` (checked against the code) when
    ``gammas`` and ``sigmas`` are :data:`CH05_GAMMAS` and :data:`CH05_SIGMAS`
    (:func:`etmpc.analysis.artifacts.spec_summaries`, which also computes it live
    for other ``seeds`` or ``overrides``); computed live, by the same
    :func:`ch05_gamma_run`, for other ``gammas`` or ``sigmas``.

    Parameters
    ----------
    gammas : sequence of float
        Disturbance bounds (the grid).
    sigmas : sequence of float
        The values of ``sigma`` of (5.27a) run at each bound.
    seeds : int
        Seeds ``0 .. seeds - 1`` at each bound.
    overrides : tuple of (name, value)
        Parameters of the example (:class:`~etmpc.examples.aperiodic.AperiodicParameters`).
    n_jobs : int, optional
        Worker processes of a live sweep (default all cores).

    Returns
    -------
    dict
        ``{gamma: SeedSummary}`` with the metrics ``"<scheme>, sigma=<sigma>: saved"`` and ``"...: cost ratio"``;
        each ``gamma``'s seeds are independent of the others' (a failure counts only where it happened).
    """
    from ..analysis import run_sweep

    gammas, sigmas = tuple(float(g) for g in gammas), tuple(float(s) for s in sigmas)
    if not gammas or not sigmas:
        raise ValueError(f"gammas and sigmas must not be empty, got gammas={gammas!r}, sigmas={sigmas!r}")
    if gammas == CH05_GAMMAS and sigmas == CH05_SIGMAS:
        return spec_summaries(GAMMA_SIGMA_SPEC, "gamma", seeds=seeds, overrides=overrides, n_jobs=n_jobs)
    run = functools.partial(ch05_gamma_run, sigmas=sigmas, overrides=tuple(overrides))
    table = run_sweep(run, {"gamma": list(gammas)}, list(range(int(seeds))), n_jobs=n_jobs)
    return seed_summaries(table, "gamma", together=False)
