"""The heavy sweeps of Chapter 8's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

See :mod:`etmpc.examples.sweeps`: each ``run`` is a module-level function that calls
the example's own functions (no copy of their logic).

==================  ==============================================================  ============================
name                the sweep                                                       page
==================  ==============================================================  ============================
``ch08_readings``   Section 8.5: the self-triggered run (8.18) under every reading  ``ch08_self_triggered_
                    of the coupling, of ``omega_bar`` and of the graph              cooperating_agents``
``ch08_savings``    Section 8.5: self-triggered and periodic runs per perturbed     ``ch08_self_triggered_
                    seed, and their ratios (solves, messages, cost)                 cooperating_agents``
==================  ==============================================================  ============================
"""

from __future__ import annotations

import functools
import itertools
from typing import Any, Callable, Mapping, Sequence

from ..analysis.artifacts import SweepSpec, read_sweep
from .agents import make_agents, run_readings, savings_metrics

__all__ = ["CH08_COUPLINGS", "CH08_GRAPHS", "CH08_OMEGA_BARS", "SPECS", "ch08_reading_run", "ch08_readings",
           "ch08_savings_run", "readings_from_sweep"]

CH08_COUPLINGS = ("absolute", "error", "min-distance")
"""The readings of the coupling ``(w - x + d)'Q(w - x + d)`` of (8.4a) (``AgentsParameters.coupling``)."""

CH08_OMEGA_BARS = (0.1, 1.0)
"""``omega_bar`` as printed (``u_bar = [10, 0.1]``) and ten times it."""

CH08_GRAPHS = ("complete", "chain")
"""Who neighbours whom (``AgentsParameters.graph``)."""

_READINGS_SEED = 0
"""The one seed of ``ch08_readings``: a label only, the readings run from the printed initial states."""


def ch08_reading_run(coupling: str, omega_bar: float, graph: str, seed: int) -> dict:
    """The self-triggered closed loop of Section 8.5 under one reading (``make_agents(coupling=...,
    omega_bar=..., graph=...)``), from the printed initial states: its
    :meth:`~etmpc.examples.agents.AgentsExample.metrics`, as
    :func:`~etmpc.examples.agents.reading_metrics` computes them (a failed solve is raised, and
    recorded by the sweep as the run's failure).

    Parameters
    ----------
    seed : int
        Must be 0, the sweep's one seed: the run draws nothing (the printed ``x0^i``).
    """
    if seed != _READINGS_SEED:
        raise ValueError(f"seed must be {_READINGS_SEED}: the readings run from the printed initial states "
                         f"(one run per reading), got seed={seed!r}")
    ex = make_agents(coupling=coupling, omega_bar=omega_bar, graph=graph)
    return ex.metrics(ex.run("self-triggered"))


def ch08_savings_run(case: str, seed: int, overrides: tuple = ()) -> dict:
    """One perturbed seed of Section 8.5, ``case = "perturbed"``: the self-triggered and the periodic run
    from the same initial states and their ratios (:func:`~etmpc.examples.agents.savings_metrics`), with
    ``make_agents(**dict(overrides))``."""
    if case != "perturbed":
        raise ValueError(f"case must be 'perturbed', got {case!r}")
    return savings_metrics(seed, **dict(overrides))


def _key(config: Mapping[str, Any]) -> tuple:
    """The key of a reading as the examples' ``run_readings`` return it: ``tuple(sorted(config.items()))``."""
    return tuple(sorted(dict(config).items()))


def _points(spec: SweepSpec) -> list[dict]:
    """The grid points of ``spec``."""
    grid = spec.grid_dict
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def readings_from_sweep(spec: SweepSpec, configs: Sequence[Mapping[str, Any]],
                        live: Callable[[Sequence[Mapping[str, Any]]], dict]) -> dict:
    """Readings of an example (one run per configuration, one seed) as its ``run_readings`` returns them:
    ``{tuple(sorted(config.items())): metrics}``, a failed reading as ``{"error": "<failure>"}``.

    From the file of the sweep ``spec`` (checked against the code,
    :func:`~etmpc.analysis.artifacts.read_sweep`) when ``configs`` are its grid points (in any order);
    otherwise (a reader changed the readings) ``live(configs)`` computes them here.
    """
    keys = [_key(c) for c in configs]
    if len(set(keys)) != len(keys) or set(keys) != {_key(p) for p in _points(spec)}:
        return live(configs)
    found = {_key(r["params"]): dict(r["metrics"]) if not r["failure"] else {"error": r["failure"]}
             for r in read_sweep(spec).records}
    return {k: found[k] for k in keys}


def ch08_readings(configs: Sequence[Mapping[str, Any]], *, n_jobs: int = 2) -> dict:
    """The readings of the page (``coupling``, ``omega_bar``, ``graph``) as
    :func:`~etmpc.examples.agents.run_readings` returns them: from the file of ``ch08_readings`` when
    ``configs`` are its grid points, else run here on ``n_jobs`` processes (:func:`readings_from_sweep`)."""
    return readings_from_sweep(_named("ch08_readings"), configs, functools.partial(run_readings, n_jobs=n_jobs))


_SAVINGS = ("solves_ratio", "messages_ratio", "cost_ratio", "st_solves", "tt_solves", "st_messages",
            "tt_messages", "st_min_distance", "tt_min_distance", "st_worst_final_error", "tt_worst_final_error")

_PAGE = "book/ch08_self_triggered_cooperating_agents.ipynb"

SPECS: tuple[SweepSpec, ...] = (
    SweepSpec("ch08_readings", ch08_reading_run,
              {"coupling": list(CH08_COUPLINGS), "omega_bar": list(CH08_OMEGA_BARS), "graph": list(CH08_GRAPHS)},
              seeds=(_READINGS_SEED,), headline={"coupling": "absolute", "omega_bar": 0.1, "graph": "complete"},
              metrics=("solves", "messages", "cost", "min_distance", "worst_final_error", "converged",
                       "collision_free"), page=_PAGE),
    SweepSpec("ch08_savings", ch08_savings_run, {"case": ["perturbed"]}, seeds=20, headline={"case": "perturbed"},
              metrics=_SAVINGS, page=_PAGE),
)
"""This chapter's sweeps."""


def _named(name: str) -> SweepSpec:
    return {spec.name: spec for spec in SPECS}[name]
