"""Analysis of the ingredients and of the runs: sets (Pontryagin differences),
Lipschitz constants, terminal ingredients, feasible sequences, checks of the
lemmas along runs; parameter sweeps over seeds (on this machine or a dask
cluster).
"""

from . import sets
from . import lipschitz
from . import terminal
from . import terminal_set
from . import feasible
from . import estimates
from . import checks
from . import checks_ch05
from . import lti_checks
from . import misprints
from . import robust
from . import readings
from . import bounds
from . import seeds
from . import sweep
from . import artifacts
from . import sampling_patterns
from . import verification
from .sets import *  # noqa: F401,F403
from .lipschitz import *  # noqa: F401,F403
from .terminal import *  # noqa: F401,F403
from .terminal_set import *  # noqa: F401,F403
from .feasible import *  # noqa: F401,F403
from .estimates import *  # noqa: F401,F403
from .checks import *  # noqa: F401,F403
from .checks_ch05 import *  # noqa: F401,F403
from .lti_checks import *  # noqa: F401,F403
from .misprints import *  # noqa: F401,F403
from .readings import *  # noqa: F401,F403
from .robust import *  # noqa: F401,F403
from .bounds import *  # noqa: F401,F403
from .seeds import *  # noqa: F401,F403
from .sweep import *  # noqa: F401,F403
from .artifacts import *  # noqa: F401,F403
from .sampling_patterns import *  # noqa: F401,F403
from .verification import *  # noqa: F401,F403

__all__ = [
    *sets.__all__,
    *lipschitz.__all__,
    *terminal.__all__,
    *terminal_set.__all__,
    *feasible.__all__,
    *estimates.__all__,
    *checks.__all__,
    *checks_ch05.__all__,
    *lti_checks.__all__,
    *misprints.__all__,
    *readings.__all__,
    *robust.__all__,
    *bounds.__all__,
    *seeds.__all__,
    *sweep.__all__,
    *artifacts.__all__,
    *sampling_patterns.__all__,
    *verification.__all__,
]
