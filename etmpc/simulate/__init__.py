"""Closed-loop simulation: one loop for one agent or several decentralized agents,
returning frozen results.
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

__all__ = [*result.__all__, *discrete.__all__, *disturbances.__all__, *agents.__all__, *continuous.__all__, *grid.__all__]
