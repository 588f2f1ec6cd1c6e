"""Closed-loop simulation: frozen results with a time axis ``t``.

:func:`simulate`
    the discrete loop of Algorithms 1-2, for every rule of :mod:`etmpc.triggering`;
:func:`simulate_decentralized`
    the same loop for agents that share one coupled plant (Section 3.4);
:func:`simulate_agents`
    dynamically decoupled agents that broadcast their predictions to their
    neighbours, every message counted, with optional delays (Chapters 4, 8);
:func:`simulate_continuous`
    a sample-and-hold loop for ``xdot = f(x, u) + w`` with dense event location
    (Chapters 6-7).

All know the controller as ``controller(x, k) -> Plan`` and the rule through
:class:`~etmpc.triggering.TriggerRule` only. A failure keeps what was computed:
``SolveError`` and :class:`~etmpc.errors.NonFiniteStateError` carry ``k``, ``x`` and
``partial``, the result up to the failing step.
"""

from . import result
from . import discrete
from . import disturbances
from . import agents
from . import continuous
from . import grid
from .result import *  # noqa: F401,F403
from .discrete import *  # noqa: F401,F403
from .disturbances import *  # noqa: F401,F403
from .agents import *  # noqa: F401,F403
from .continuous import *  # noqa: F401,F403
from .grid import *  # noqa: F401,F403

__all__ = [*result.__all__, *discrete.__all__, *disturbances.__all__, *agents.__all__, *continuous.__all__,
           *grid.__all__]
