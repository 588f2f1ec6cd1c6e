"""Triggering rules: when to recompute the control law.

Every rule follows the :class:`~etmpc.triggering.base.TriggerRule` protocol
(beside :class:`~etmpc.control.Controller`), the only way the loops of
:mod:`etmpc.simulate` know a rule:

``update(x_i, plan) -> state``
    called at every triggering instant ``t_i`` (step ``k_i``) with the measured
    state and the controller's new :class:`~etmpc.control.Plan`; returns the
    rule's state for the interval that starts.
``check(state, j, x, e, tau) -> (violated, threshold)``
    called after the instant with the measured state ``x`` and the error ``e``
    against the plan's reference; ``j >= 1`` is the step since the instant and
    ``tau = t - t_i`` the elapsed time (``tau = j dt`` in the discrete loop of
    :func:`~etmpc.simulate.simulate`; continuous in the sample-and-hold loop of
    :func:`~etmpc.simulate.simulate_continuous`, where ``j`` counts periods
    ``beta``). ``violated`` triggers a new evaluation at that time.
    ``threshold`` is logged (``nan`` if the rule has none).

A rule also has a ``name`` (the loops fall back to the class name). The rules
here are frozen dataclasses whose constants are validated at construction
(``TypeError`` for a wrong kind, ``ValueError`` for a wrong value, naming the
argument); :func:`~etmpc.triggering.base.as_rule` checks an object against the
protocol.

=========================  ==========================  ======================
rule                       thesis                      uses
=========================  ==========================  ======================
``PeriodicTrigger``        Algorithm 1                 ``j``
``RelativeErrorTrigger``   (2.16), (2.39)              ``x``, ``e``
``LyapunovLineTrigger``    (2.32)                      ``j``, ``x``
``SelfTrigger``            (2.24), Sections 2.3.2, 7   ``j`` (state from ``x_i``)
``CostDecreaseTrigger``    (3.29a)-(3.29b), (3.11),    ``j``, ``e`` (``x``)
                           (3.36), (3.43)
=========================  ==========================  ======================
"""

from . import periodic
from . import event
from . import self_triggered
from . import cost_decrease
from . import corrected
from . import distributed
from . import cooperative_event
from . import continuous_self
from . import continuous_event
from . import force_event
from . import base
from .periodic import *  # noqa: F401,F403
from .event import *  # noqa: F401,F403
from .self_triggered import *  # noqa: F401,F403
from .cost_decrease import *  # noqa: F401,F403
from .corrected import *  # noqa: F401,F403
from .distributed import *  # noqa: F401,F403
from .cooperative_event import *  # noqa: F401,F403
from .continuous_self import *  # noqa: F401,F403
from .continuous_event import *  # noqa: F401,F403
from .force_event import *  # noqa: F401,F403
from .base import *  # noqa: F401,F403

__all__ = [*periodic.__all__, *event.__all__, *self_triggered.__all__, *cost_decrease.__all__, *corrected.__all__,
           *distributed.__all__, *cooperative_event.__all__, *continuous_self.__all__, *continuous_event.__all__,
           *force_event.__all__,
           *base.__all__]
