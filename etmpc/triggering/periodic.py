"""Time-triggered rule: every ``period`` steps (Algorithm 1 with ``period = 1``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import positive_int

__all__ = ["PeriodicTrigger"]


@dataclass(frozen=True)
class PeriodicTrigger:
    """Time-triggered rule: a new evaluation every ``period`` steps.

    In the sample-and-hold loop (:func:`etmpc.simulate.simulate_continuous`) a
    step is one period ``beta``, so ``PeriodicTrigger(p)`` samples every ``p beta``.

    Parameters
    ----------
    period : int
        Steps between evaluations (>= 1). ``period=1`` is classic MPC (Algorithm 1).

    Examples
    --------
    >>> rule = PeriodicTrigger(3)
    >>> [rule.check(None, j, None, None, float(j))[0] for j in (1, 2, 3)]
    [False, False, True]
    """

    period: int = 1
    name: str = "time-triggered"

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", positive_int("period", self.period))

    def update(self, x_i: np.ndarray, plan: Any) -> None:
        return None

    def check(self, state: None, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        return j >= self.period, float("nan")
