"""Closed-loop simulation: one loop for one agent or several decentralized agents,
returning frozen results.
"""

from . import result
from . import discrete
from . import disturbances
from .result import *  # noqa: F401,F403
from .discrete import *  # noqa: F401,F403
from .disturbances import *  # noqa: F401,F403

__all__ = [*result.__all__, *discrete.__all__, *disturbances.__all__]
