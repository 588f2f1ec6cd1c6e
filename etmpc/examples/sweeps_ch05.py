"""The heavy sweeps of Chapter 5's page, declared once (merged into :data:`etmpc.examples.sweeps.SWEEPS`).

See :mod:`etmpc.examples.sweeps`: each ``run`` is a module-level function that calls
the example's own functions (no copy of their logic).
"""

from __future__ import annotations

from ..analysis.artifacts import SweepSpec

__all__ = ["SPECS"]

SPECS: tuple[SweepSpec, ...] = ()
"""This chapter's sweeps."""
