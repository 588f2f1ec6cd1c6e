"""The :class:`TriggerRule` protocol that every rule of :mod:`etmpc.triggering` follows.

It stands beside :class:`etmpc.control.Controller`: the loops of
:mod:`etmpc.simulate` know a controller only as ``controller(x, k) -> Plan`` and
a rule only through the two methods below, so one loop serves Algorithms 1-3
and every chapter.
"""

from __future__ import annotations

import inspect
from typing import Any, Protocol

import numpy as np

__all__ = ["TriggerRule", "as_rule", "not_nan"]


class TriggerRule(Protocol):
    """When to evaluate the controller again: ``update`` at an instant, ``check`` in between.

    ``update(x_i, plan) -> state``
        Called at every triggering instant ``t_i`` (step ``k_i``) with the
        measured state and the controller's new :class:`~etmpc.control.Plan`;
        returns the rule's memory for the interval that starts (``None`` for a
        memoryless rule).
    ``check(state, j, x, e, tau) -> (violated, threshold)``
        Called after the instant with the measured state ``x``, the error ``e``
        against the plan's reference, the step ``j >= 1`` since the instant and
        the elapsed time ``tau = t - t_i``. In the discrete loop ``tau = j dt``;
        in the sample-and-hold loop of :func:`etmpc.simulate.simulate_continuous`
        ``j`` counts the periods ``beta`` since ``t_i`` (``j = floor(tau / beta)``)
        and ``tau`` is continuous. ``violated`` triggers a new evaluation;
        ``threshold`` is logged (``nan`` if the rule has none).

    ``check`` may keep per-interval memory in ``state`` (the discrete loop calls
    it once per ``j``, in order); the continuous loop calls it on copies between
    grid points, so that such memory advances once per ``j`` there too.
    """

    name: str

    def update(self, x_i: np.ndarray, plan: Any) -> Any: ...

    def check(self, state: Any, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]: ...


def rule_name(rule: Any) -> str:
    """The rule's ``name`` attribute, or its class name."""
    return str(getattr(rule, "name", type(rule).__name__))


def not_nan(rule: Any, quantity: str, value: Any, j: int | None = None) -> float:
    """``float(value)``, or ``FloatingPointError`` naming the rule and the quantity if it is NaN.

    For the quantities a rule computes at run time (its threshold, an error
    norm, a stage-cost bound): a NaN compares false with everything, so
    ``check`` would return ``(False, nan)`` and the rule would never fire
    again while the state grows. Infinite values pass (some thresholds are
    ``inf`` by design).

    Examples
    --------
    >>> from etmpc.triggering import RelativeErrorTrigger
    >>> not_nan(RelativeErrorTrigger(0.5), "threshold", 2.5, j=1)
    2.5
    >>> not_nan(RelativeErrorTrigger(0.5), "threshold", float("nan"), j=3)
    Traceback (most recent call last):
    ...
    FloatingPointError: rule 'event-triggered' (RelativeErrorTrigger): threshold is nan at j = 3
    """
    v = float(value)
    if v != v:
        at = "" if j is None else f" at j = {j}"
        raise FloatingPointError(f"rule {rule_name(rule)!r} ({type(rule).__name__}): {quantity} is nan{at}")
    return v


def _takes_five(method) -> bool:
    """Whether ``method`` accepts five positional arguments (``True`` if unknowable)."""
    try:
        inspect.signature(method).bind(None, None, None, None, None)
    except TypeError:
        return False
    except ValueError:  # no signature (a builtin): give it the benefit of the doubt
        return True
    return True


def as_rule(rule: Any, name: str = "rule") -> TriggerRule:
    """Return ``rule`` after checking that it follows :class:`TriggerRule`.

    Raises
    ------
    TypeError
        Naming ``name``, if ``rule`` lacks a callable ``update`` or ``check``, or
        if its ``check`` does not accept ``(state, j, x, e, tau)`` (a rule written
        for the former four-argument ``check`` needs a ``tau`` parameter).

    Examples
    --------
    >>> from etmpc.triggering import PeriodicTrigger
    >>> as_rule(PeriodicTrigger(2)).period
    2
    >>> as_rule(lambda x: x)  # doctest: +NORMALIZE_WHITESPACE
    Traceback (most recent call last):
    ...
    TypeError: rule must follow the TriggerRule protocol (methods update(x_i, plan) and check(state, j, x, e, tau),
        see etmpc.triggering); got function without update, check
    """
    missing = [m for m in ("update", "check") if not callable(getattr(rule, m, None))]
    if missing:
        raise TypeError(
            f"{name} must follow the TriggerRule protocol (methods update(x_i, plan) and "
            f"check(state, j, x, e, tau), see etmpc.triggering); got {type(rule).__name__} without "
            f"{', '.join(missing)}"
        )
    if not _takes_five(rule.check):
        raise TypeError(
            f"{name}.check must accept (state, j, x, e, tau), the elapsed time tau = t - t_i included; "
            f"{type(rule).__name__}.check{inspect.signature(rule.check)} does not (add a tau parameter)"
        )
    return rule
