"""The constants of the thesis's theorems, one module per chapter, one function per
equation; no optimal control problem is solved here.
"""

from . import ch02
from . import ch02_lyapunov
from . import ch03
from . import ch04
from . import ch05
from . import ch06  # noqa: F401 - the module as the attribute etmpc.theory.ch06 (not star-exported)
from . import ch07
from . import ch08
from .ch02 import *  # noqa: F401,F403
from .ch02_lyapunov import *  # noqa: F401,F403
from .ch03 import *  # noqa: F401,F403
from .ch04 import *  # noqa: F401,F403
from .ch05 import *  # noqa: F401,F403
from .ch07 import *  # noqa: F401,F403
from .ch08 import *  # noqa: F401,F403

__all__ = [*ch02.__all__, *ch02_lyapunov.__all__, *ch03.__all__, *ch04.__all__, *ch05.__all__, *ch07.__all__,
           *ch08.__all__]
