"""The book's heavy sweeps, declared once: :data:`SWEEPS` (name -> :class:`~etmpc.analysis.artifacts.SweepSpec`).

``make sweeps`` (``book/_tools/make_sweeps.py``) computes every sweep of
:data:`SWEEPS` and writes ``book/results/sweeps/<name>.json``; a notebook reads
its sweep with :func:`load_sweep` (which fails when the file is older than
the code), and ``make test`` re-runs a few of its runs (:func:`spot_check`,
``tests/test_sweep_spotchecks.py``).

Each ``run`` here is a module-level function (workers import it by name) that
calls the example's own functions: no copy of their logic.

==================  ====================================================  =======================================
name                the sweep                                             page
==================  ====================================================  =======================================
``ch07_schemes``    Section 7.4: the four schemes over perturbed seeds    ``ch07_self_triggered_nonholonomic``
==================  ====================================================  =======================================
"""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np

from ..analysis.artifacts import SpotCheckReport, SweepArtifact, SweepSpec, check_sweep, read_sweep
from ..errors import SolveError
from .vehicle_ct import VEHICLE_CT_SCHEMES, vehicle_ct_metrics

__all__ = ["SWEEPS", "ch07_scheme_run", "left_X", "load_sweep", "spot_check"]


def ch07_scheme_run(scheme: str, seed: int) -> dict:
    """One seed's closed loop of one scheme of Section 7.4 (a name of
    :data:`~etmpc.examples.vehicle_ct.VEHICLE_CT_SCHEMES`): solves, cost, final
    distance to ``E_f``, smallest constraint margin, fallbacks of (7.23)
    (:func:`~etmpc.examples.vehicle_ct.vehicle_ct_metrics`)."""
    if scheme not in VEHICLE_CT_SCHEMES:
        raise ValueError(f"scheme must be one of {list(VEHICLE_CT_SCHEMES)}, got {scheme!r}")
    kind, constants = VEHICLE_CT_SCHEMES[scheme]
    return vehicle_ct_metrics(seed, scheme=kind, constants=constants)


def left_X(metrics: Mapping[str, Any]) -> str | None:
    """``"left X"`` when the run's smallest constraint margin is negative (it left the constraint set)."""
    return "left X" if metrics["margin"] < 0 else None


SWEEPS: dict[str, SweepSpec] = {
    spec.name: spec for spec in (
        SweepSpec("ch07_schemes", ch07_scheme_run, {"scheme": list(VEHICLE_CT_SCHEMES)}, seeds=3,
                  headline={"scheme": "self-triggered"},
                  metrics=("solves", "cost", "final distance", "margin", "fallbacks"), failed_if=left_X,
                  page="book/ch07_self_triggered_nonholonomic.ipynb"),
    )
}
"""The book's sweeps, by name (the file name under ``book/results/sweeps``)."""


def _registered(name: str | SweepSpec) -> SweepSpec:
    if isinstance(name, SweepSpec):
        return name
    if not isinstance(name, str):
        raise TypeError(f"name must be the name of a sweep (str), got {type(name).__name__}")
    if name not in SWEEPS:
        raise KeyError(f"no sweep named {name!r} in etmpc.examples.sweeps.SWEEPS; the sweeps are {sorted(SWEEPS)}")
    return SWEEPS[name]


def load_sweep(name: str | SweepSpec, folder: str | os.PathLike[str] | None = None) -> SweepArtifact:
    """The file of the book's sweep ``name`` (``book/results/sweeps/<name>.json``), checked against the code
    running now: :func:`~etmpc.analysis.artifacts.read_sweep` of ``SWEEPS[name]``.

    Raises
    ------
    KeyError
        No such sweep in :data:`SWEEPS`.
    FileNotFoundError, etmpc.analysis.artifacts.StaleSweepError
        No file, or one computed with other code: run ``make sweeps``.
    """
    return read_sweep(_registered(name), folder)


def spot_check(name: str | SweepSpec, n: int = 3, seed: int = 0,
               folder: str | os.PathLike[str] | None = None) -> SpotCheckReport:
    """Re-run the headline point's first seed and ``n`` seeded random runs of the book's sweep ``name`` and
    compare them with its file bit for bit: :func:`~etmpc.analysis.artifacts.check_sweep` of ``SWEEPS[name]``."""
    return check_sweep(_registered(name), n, seed, folder)


def _demo(a: int, seed: int, b: float = 0.5) -> dict:
    """A cheap synthetic run for the tests of :mod:`etmpc.analysis.artifacts` (module-level: dask workers import
    it): a small linear solve on a seeded draw, so that the metrics use every bit of a float; ``a = 3`` at odd
    seeds raises a :class:`~etmpc.errors.SolveError` and ``b < 0`` gives a NaN metric."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((4, 4)) + a * np.eye(4)
    x = np.linalg.solve(M, rng.standard_normal(4) * b)
    if a == 3 and seed % 2:
        raise SolveError(f"demo: not solved at a = {a}, seed {seed}", status="infeasible")
    return {"norm": float(np.linalg.norm(x)), "count": int(a * 10 + seed),
            "root": float(np.sqrt(b)) if b >= 0 else float("nan")}
