"""Small helpers shared by the chapter modules of :mod:`etmpc.theory` (internal).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

__all__ = []


Form = Literal["printed", "corrected"]


def _geom(L: float, j: int) -> float:
    """``(L^j - 1)/(L - 1) = sum_{i<j} L^i``; the limit ``j`` only at ``L == 1`` exactly.

    Computed as ``expm1(j log L) / (L - 1)`` so that ``L`` near 1 loses no accuracy.
    """
    if j < 0:
        raise ValueError(f"j must be >= 0, got {j}")
    if L <= 0:
        raise ValueError(f"need L > 0, got {L}")
    if L == 1.0:
        return float(j)
    return float(math.expm1(j * math.log(L)) / (L - 1))


def _check_form(form: str) -> None:
    if form not in ("printed", "corrected"):
        raise ValueError(f"form must be 'printed' or 'corrected', got {form!r}")


def _check_lipschitz(**constants: float) -> None:
    for name, value in constants.items():
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite Lipschitz constant, got {value!r}")
