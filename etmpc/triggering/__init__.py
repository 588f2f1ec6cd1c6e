"""Triggering rules: when to recompute the control law.

A rule has two methods, used by :func:`etmpc.simulate.simulate`:

``update(x_i, plan) -> state``
    called at every triggering instant ``k_i`` with the measured state and the
    controller's new :class:`~etmpc.control.Plan`; returns the rule's state for
    the interval that starts.
``check(state, j, x, e) -> (violated, threshold)``
    called at each later step ``k = k_i + j`` (``j >= 1``) with the measured
    state ``x(k)`` and the error ``e(k)``; ``violated`` triggers a new
    evaluation at ``k``. ``threshold`` is logged (``nan`` if the rule has none).
"""

from . import periodic
from . import event
from . import self_triggered
from . import cost_decrease
from . import base
from .periodic import *  # noqa: F401,F403
from .event import *  # noqa: F401,F403
from .self_triggered import *  # noqa: F401,F403
from .cost_decrease import *  # noqa: F401,F403
from .base import *  # noqa: F401,F403

__all__ = [*periodic.__all__, *event.__all__, *self_triggered.__all__, *cost_decrease.__all__, *base.__all__]
