"""The heavy sweeps of Chapter 4's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

See :mod:`etmpc.examples.sweeps`: each ``run`` is a module-level function that calls
the example's own functions (no copy of their logic).

==================  ==============================================================  ============================
name                the sweep                                                       page
==================  ==============================================================  ============================
``ch04_readings``   Example 4.4: the event-triggered run (4.24) under each coupling  ``ch04_event_based_nmpc_
                    term of the rule and each rotation of the targets                cooperating_agents``
``ch04_savings``    Example 4.4: event-triggered (exact term, and as printed) and   ``ch04_event_based_nmpc_
                    periodic runs per perturbed seed, and their ratios              cooperating_agents``
==================  ==============================================================  ============================
"""

from __future__ import annotations

import functools
from typing import Any, Mapping, Sequence

from ..analysis.artifacts import SweepSpec
from .agents_ch04 import reading_metrics, run_readings, savings_metrics
from .sweeps_ch08 import readings_from_sweep

__all__ = ["CH04_BOUNDS", "CH04_TARGET_OFFSETS", "SPECS", "ch04_reading_run", "ch04_readings", "ch04_savings_run"]

CH04_BOUNDS = ("lipschitz", "exact")
"""The coupling term of the rule (4.24): ``L_qw e_w`` as printed (4.16), or the exact difference."""

CH04_TARGET_OFFSETS = (20.0, 0.0, 40.0)
"""Rotations of the targets [deg]: the one chosen on the page, exactly opposite, and twice it."""

_READINGS_SEED = 0
"""The one seed of ``ch04_readings``: a label only, the readings run from the chosen starts."""


def ch04_reading_run(bound: str, target_offset: float, seed: int) -> dict:
    """The event-triggered closed loop of Example 4.4 under ``make_team(bound=..., target_offset=...)``
    from the chosen starts: :func:`~etmpc.examples.agents_ch04.reading_metrics` (metrics, shortest
    interval, settling step).

    Parameters
    ----------
    seed : int
        Must be 0, the sweep's one seed: the run draws nothing.

    Raises
    ------
    RuntimeError
        The run failed (``reading_metrics`` returned ``{"error": ...}``): the message is that error,
        so the sweep records the run as failed with it.
    """
    if seed != _READINGS_SEED:
        raise ValueError(f"seed must be {_READINGS_SEED}: the readings run from the chosen starts "
                         f"(one run per reading), got seed={seed!r}")
    out = reading_metrics((("bound", bound), ("target_offset", target_offset)))
    if "error" in out:
        raise RuntimeError(f"reading not run: {out['error']}")
    return out


def ch04_readings(configs: Sequence[Mapping[str, Any]], *, n_jobs: int = 2) -> dict:
    """The readings of the page (``bound``, ``target_offset``) as
    :func:`~etmpc.examples.agents_ch04.run_readings` returns them: from the file of ``ch04_readings`` when
    ``configs`` are its grid points, else run here on ``n_jobs`` processes
    (:func:`~etmpc.examples.sweeps_ch08.readings_from_sweep`)."""
    return readings_from_sweep(_named("ch04_readings"), configs, functools.partial(run_readings, n_jobs=n_jobs))


def ch04_savings_run(case: str, seed: int, overrides: tuple = ()) -> dict:
    """One perturbed seed of Example 4.4, ``case = "perturbed"``: the event-triggered run with the exact
    coupling term, the rule as printed (``also="lipschitz"``) and the periodic run from the same starts
    (:func:`~etmpc.examples.agents_ch04.savings_metrics`), with ``make_team(**dict(overrides))``."""
    if case != "perturbed":
        raise ValueError(f"case must be 'perturbed', got {case!r}")
    return savings_metrics(seed, **{"bound": "exact", **dict(overrides)}, also="lipschitz")


_PAGE = "book/ch04_event_based_nmpc_cooperating_agents.ipynb"

SPECS: tuple[SweepSpec, ...] = (
    SweepSpec("ch04_readings", ch04_reading_run,
              {"bound": list(CH04_BOUNDS), "target_offset": list(CH04_TARGET_OFFSETS)}, seeds=(_READINGS_SEED,),
              headline={"bound": "lipschitz", "target_offset": 20.0}, page=_PAGE),
    SweepSpec("ch04_savings", ch04_savings_run, {"case": ["perturbed"]}, seeds=20,
              headline={"case": "perturbed"}, page=_PAGE),
)
"""This chapter's sweeps."""


def _named(name: str) -> SweepSpec:
    return {spec.name: spec for spec in SPECS}[name]
