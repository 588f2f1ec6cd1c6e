"""Small helpers shared by the chapter modules of :mod:`etmpc.theory` (internal).
"""

from __future__ import annotations

import math
from typing import Literal

from .._validation import nonnegative_int, positive_scalar

__all__ = []


Form = Literal["printed", "corrected"]

FORMS = ("printed", "corrected")
"""The values of every ``form=`` argument (checked with :func:`etmpc._validation.check_choice`)."""


def _geom(L: float, j: int) -> float:
    """``(L^j - 1)/(L - 1) = sum_{i<j} L^i``; the limit ``j`` only at ``L == 1`` exactly.

    Computed as ``expm1(j log L) / (L - 1)`` so that ``L`` near 1 loses no accuracy.
    """
    j = nonnegative_int("j", j)
    L = positive_scalar("L", L)
    if L == 1.0:
        return float(j)
    return float(math.expm1(j * math.log(L)) / (L - 1))
