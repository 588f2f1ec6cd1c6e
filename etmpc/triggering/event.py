"""Event-triggered rules of Chapter 2: the relative error (2.16)/(2.39) and the Lyapunov line (2.32).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

__all__ = ["LyapunovLineTrigger", "RelativeErrorTrigger"]


@dataclass(frozen=True)
class RelativeErrorTrigger:
    """Event-triggered rule (2.16): update when ``||e|| <= mu ||x||`` is violated.

    Parameters
    ----------
    mu : float
        Positive constant, e.g. :func:`etmpc.theory.event_threshold`. For the
        squared form (2.39), ``||e||^2 <= Theta ||x||^2``, use
        ``mu = sqrt(Theta)`` (:meth:`from_theta`).
    """

    mu: float
    name: str = "event-triggered"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mu) and self.mu > 0):
            raise ValueError(f"mu must be a positive finite number, got {self.mu!r}")

    @classmethod
    def from_theta(cls, theta: float, name: str = "event-triggered") -> "RelativeErrorTrigger":
        """Rule for (2.39): ``||e||^2 <= Theta ||x||^2``."""
        if not (np.isfinite(theta) and theta > 0):
            raise ValueError(f"Theta must be a positive finite number, got {theta!r}")
        return cls(float(np.sqrt(theta)), name)

    def update(self, x_i: np.ndarray, plan: Any) -> None:
        return None

    def check(self, state: None, j: int, x: np.ndarray, e: np.ndarray) -> tuple[bool, float]:
        threshold = self.mu * float(np.linalg.norm(x))
        return float(np.linalg.norm(e)) > threshold, threshold


@dataclass(frozen=True)
class LyapunovLineTrigger:
    """Rule (2.32): update when ``W(x(k))`` exceeds ``(1 - xi (k - k_i)) W(x(k_i))``.

    Strict comparison, as in the other rules: at the origin (``W = 0``) nothing fires.

    Parameters
    ----------
    W : callable
        The function of Assumption 1, ``W(x) >= 0``.
    xi : float
        Slope of the line, ``xi > 0``.
    """

    W: Callable[[np.ndarray], float]
    xi: float
    name: str = "event-triggered (2.32)"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.xi) and self.xi > 0):
            raise ValueError(f"xi must be positive, got {self.xi!r}")

    def update(self, x_i: np.ndarray, plan: Any) -> float:
        return float(self.W(x_i))

    def check(self, state: float, j: int, x: np.ndarray, e: np.ndarray) -> tuple[bool, float]:
        line = (1 - self.xi * j) * state
        return float(self.W(x)) > line, line
