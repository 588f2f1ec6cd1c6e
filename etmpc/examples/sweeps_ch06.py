"""The heavy sweeps of Chapter 6's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

See :mod:`etmpc.examples.sweeps`: each ``run`` is a module-level function that calls
the example's own functions (no copy of their logic).

=================  =================================================================  ================================
name               the sweep                                                          page
=================  =================================================================  ================================
``ch06_schemes``   Chen-Allgoewer benchmark: periodic, (6.19) derived and Gronwall,   ``ch06_event_based_nmpc_
                   (3.29) at the sampling instants, over perturbed seeds              continuous_time``
=================  =================================================================  ================================
"""

from __future__ import annotations

from typing import Any, Mapping

from ..analysis.artifacts import SweepSpec
from .chen_allgower import CA_SCHEMES, ca_all_metrics

__all__ = ["CH06_SCHEMES", "SPECS", "ch06_scheme_run", "left_X_margin"]

CH06_SCHEMES = ("time-triggered", "(6.19) derived", "(6.19) gronwall", "(3.29) at sampling instants")
"""The schemes of the page's table over seeds (Section 6.3; the printed (6.19) is periodic updating)."""

_METRICS = ("solves", "cost", "final E/alpha_Ef", "margin", "J decrease", "(6.20) holds", "J decrease outside E_f",
            "longest interval")


def ch06_scheme_run(scheme: str, seed: int, overrides: tuple = ()) -> dict:
    """One seed's closed loop of one scheme of the Chen-Allgoewer benchmark (a name of
    :data:`~etmpc.examples.chen_allgower.CA_SCHEMES`): solves, cost, final ``E/alpha_Ef``, smallest margin of
    ``X``, the fractions of Theorem 8 ((6.20)), longest inter-event time
    (:func:`~etmpc.examples.chen_allgower.ca_all_metrics` of that scheme alone)."""
    if scheme not in CA_SCHEMES:
        raise ValueError(f"scheme must be one of {list(CA_SCHEMES)}, got {scheme!r}")
    both = ca_all_metrics(seed, overrides=tuple(overrides), schemes=(scheme,))
    return {key.split("|", 1)[1]: value for key, value in both.items()}


def left_X_margin(metrics: Mapping[str, Any]) -> str | None:
    """``"left X"`` when the run's smallest margin of ``X`` is negative (as
    :func:`~etmpc.examples.chen_allgower.split_ca` flags a scheme's run)."""
    return "left X" if metrics["margin"] < 0 else None


SPECS: tuple[SweepSpec, ...] = (
    SweepSpec("ch06_schemes", ch06_scheme_run, {"scheme": list(CH06_SCHEMES)}, seeds=20,
              headline={"scheme": "(6.19) derived"}, metrics=_METRICS, failed_if=left_X_margin,
              page="book/ch06_event_based_nmpc_continuous_time.ipynb"),
)
"""This chapter's sweeps."""
