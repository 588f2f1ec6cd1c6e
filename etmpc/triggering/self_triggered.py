"""Self-triggered rules: the next instant is predicted at ``k_i`` from ``x(k_i)`` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validation import check_callable, positive_int
from ..theory.ch02 import k_double_star, self_trigger_matrix

__all__ = ["SelfTrigger", "lti_self_trigger", "self_trigger_margin"]


@dataclass(frozen=True)
class SelfTrigger:
    """Self-triggered rule: at ``k_i`` predict the next instant from ``x(k_i)`` only.

    Parameters
    ----------
    schedule : callable
        ``schedule(x_i) -> int | None``: steps until the next evaluation, an
        integer >= 1 (``None``: no violation predicted within the search
        horizon). Anything else (``2.7``, ``"3"``, ``0``) raises at the instant
        it is returned, naming ``schedule``.
    max_interval : int, optional
        Used when ``schedule`` returns ``None``; if also ``None`` the plan is
        held until it runs out.

    Examples
    --------
    >>> rule = SelfTrigger(lambda x_i: 3)
    >>> state = rule.update(np.zeros(2), None)
    >>> [rule.check(state, j, None, None, float(j))[0] for j in (1, 2, 3)]
    [False, False, True]
    """

    schedule: Callable[[np.ndarray], int | None]
    max_interval: int | None = None
    name: str = "self-triggered"

    def __post_init__(self) -> None:
        check_callable("schedule", self.schedule)
        if self.max_interval is not None:
            object.__setattr__(self, "max_interval", positive_int("max_interval", self.max_interval))

    def update(self, x_i: np.ndarray, plan: Any) -> int | None:
        k_next = self.schedule(np.asarray(x_i, dtype=float))
        if k_next is None:
            return self.max_interval
        try:
            return positive_int("schedule(x_i)", k_next)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{exc}: the schedule must return the steps to the next instant, an integer "
                            ">= 1, or None") from None

    def check(self, state: int | None, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        # x, e and tau are deliberately unused: a self-trigger needs no monitoring.
        return (state is not None and j >= state), float("nan")


def lti_self_trigger(A, B, K, mu: float, *, k_max: int = 1000) -> SelfTrigger:
    """The self-trigger of Section 2.3.2: next instant k** of (2.24) with ``C`` of (2.22)."""
    C = self_trigger_matrix(A, B, K)
    return SelfTrigger(lambda x_i: k_double_star(C, x_i, mu, k_max=k_max))


def self_trigger_margin(x: np.ndarray, e: np.ndarray, mu: float) -> np.ndarray:
    """``D = ||y||^2 - (1 + mu^2) ||I~ y||^2 = ||e||^2 - mu^2 ||x||^2`` of (2.43), per step.

    Parameters
    ----------
    x, e : (T, n) arrays
        States and errors along a run.
    """
    x = np.atleast_2d(x)
    e = np.atleast_2d(e)
    if x.shape != e.shape:
        raise ValueError(f"x and e must have the same shape, got {x.shape} and {e.shape}")
    y2 = np.sum(x**2, axis=1) + np.sum(e**2, axis=1)
    return y2 - (1 + mu**2) * np.sum(x**2, axis=1)
