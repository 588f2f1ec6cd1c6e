"""Controllers behind one interface: :class:`Plan` for the loop, one error type
(:class:`etmpc.errors.SolveError`), linear MPC (cvxpy), nonlinear MPC (CasADi),
PWA MPC (MILP), held state feedback, quadratic costs.
"""

from . import base
from . import feedback
from . import costs
from . import linear
from . import _casadi_options
from . import nonlinear
from . import pwa
from . import transcription
from . import sensitivity
from .base import *  # noqa: F401,F403
from .feedback import *  # noqa: F401,F403
from .costs import *  # noqa: F401,F403
from .linear import *  # noqa: F401,F403
from ._casadi_options import *  # noqa: F401,F403
from .nonlinear import *  # noqa: F401,F403
from .pwa import *  # noqa: F401,F403
from .transcription import *  # noqa: F401,F403
from .sensitivity import *  # noqa: F401,F403

__all__ = [
    *base.__all__,
    *feedback.__all__,
    *costs.__all__,
    *linear.__all__,
    *_casadi_options.__all__,
    *nonlinear.__all__,
    *pwa.__all__,
    *transcription.__all__,
    *sensitivity.__all__,
]
