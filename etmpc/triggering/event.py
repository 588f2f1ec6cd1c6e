"""Event-triggered rules of Chapter 2: the relative error (2.16)/(2.39) and the Lyapunov line (2.32).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validation import check_callable, positive_scalar
from .base import not_nan

__all__ = ["LyapunovLineTrigger", "RelativeErrorTrigger"]


@dataclass(frozen=True)
class RelativeErrorTrigger:
    """Event-triggered rule (2.16): update when ``||e|| <= mu ||x||`` is violated.

    The rule needs no time: it is checked at every step of the discrete loop and
    continuously (between the grid points too) in the sample-and-hold loop.

    Parameters
    ----------
    mu : float
        Positive constant, e.g. :func:`etmpc.theory.event_threshold`. For the
        squared form (2.39), ``||e||^2 <= Theta ||x||^2``, use
        ``mu = sqrt(Theta)`` (:meth:`from_theta`).

    Examples
    --------
    >>> rule = RelativeErrorTrigger(0.5)
    >>> rule.check(None, 1, np.array([3.0, 4.0]), np.array([2.6, 0.0]), 1.0)
    (True, 2.5)
    """

    mu: float
    name: str = "event-triggered"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", positive_scalar("mu", self.mu))

    @classmethod
    def from_theta(cls, theta: float, name: str = "event-triggered") -> "RelativeErrorTrigger":
        """Rule for (2.39): ``||e||^2 <= Theta ||x||^2``."""
        return cls(float(np.sqrt(positive_scalar("Theta", theta))), name)

    def update(self, x_i: np.ndarray, plan: Any) -> None:
        return None

    def check(self, state: None, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        threshold = not_nan(self, "threshold mu ||x||", self.mu * float(np.linalg.norm(x)), j)
        return not_nan(self, "||e||", np.linalg.norm(e), j) > threshold, threshold


@dataclass(frozen=True)
class LyapunovLineTrigger:
    """Rule (2.32): update when ``W(x(k))`` exceeds ``(1 - xi (k - k_i)) W(x(k_i))``.

    Strict comparison, as in the other rules: at the origin (``W = 0``) nothing fires.
    The line is in steps ``j = k - k_i`` (in the sample-and-hold loop, periods
    ``beta``: the line is then constant over each period).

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
        check_callable("W", self.W)
        object.__setattr__(self, "xi", positive_scalar("xi", self.xi))

    def update(self, x_i: np.ndarray, plan: Any) -> float:
        return float(self.W(x_i))

    def check(self, state: float, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        line = not_nan(self, "the line (1 - xi j) W(x(k_i))", (1 - self.xi * j) * state, j)
        return not_nan(self, "W(x)", self.W(x), j) > line, line
