"""etmpc: event- and self-triggered model predictive control.

The shared package behind *etmpc-book*, an executable companion to
A. Eqtami, *Event-Based Model Predictive Controllers*, PhD thesis, NTUA, 2013.

Subpackages by role (arrows point down only; ``tests/test_layers.py`` keeps it so)::

    plotting     figure functions: take results, return a Figure
    simulate     the closed loops: results with a time axis, disturbances
    triggering   rules behind one protocol: periodic, event, self-triggered
    control      controllers behind one interface: linear (cvxpy), nonlinear
                 (CasADi), PWA (MILP), state feedback; Plan, costs
    analysis     sets, Lipschitz constants, terminal ingredients, feasible
                 sequences, checks of the lemmas along runs
    theory       the constants of the theorems, one module per chapter
    linalg       dare / dlyap / dlqr with residual checks
    _validation  argument checks in one place
    models       plants as factories with documented defaults
    errors       SolveError, ResidualError (a leaf)
    ledger       the reproduction ledger (a leaf the notebooks call)
    report       rounding of printed numbers (a leaf)

Everything public is re-exported here, so that notebooks say
``from etmpc import simulate, NonlinearMPC, ...``; the subpackages stay
importable for the full picture (``etmpc.theory.ch03``).

Sign convention: every gain in ``etmpc`` is for ``u = K x`` (the thesis's
convention, ``K = -(R + B'PB)^{-1} B'PA``). python-control returns the gain for
``u = -K x``; :func:`etmpc.linalg.dlqr` converts and says so.
"""

__version__ = "0.1.0"

import sys as _sys

from ._determinism import pin_threads as _pin_threads

_pin_threads()   # the same BLAS/OpenMP threads in every process (etmpc._determinism), before numpy loads

from .errors import *  # noqa: F401,F403
from .linalg import *  # noqa: F401,F403
from .models import *  # noqa: F401,F403
from .theory import *  # noqa: F401,F403
from .analysis import *  # noqa: F401,F403
from .control import *  # noqa: F401,F403
from .triggering import *  # noqa: F401,F403
from .simulate import *  # noqa: F401,F403
from .plotting import *  # noqa: F401,F403
from .ledger import *  # noqa: F401,F403
from .report import *  # noqa: F401,F403
# ``etmpc.simulate`` is the function simulate(); the subpackage is sys.modules["etmpc.simulate"]
from . import _validation, analysis, control, errors, examples  # noqa: F401 - etmpc._validation, etmpc.examples as attributes
from . import ledger, linalg, models, plotting, report, theory, triggering

__all__ = sorted({
    *errors.__all__,
    *linalg.__all__,
    *models.__all__,
    *theory.__all__,
    *analysis.__all__,
    *control.__all__,
    *triggering.__all__,
    *plotting.__all__,
    *ledger.__all__,
    *report.__all__,
    *_sys.modules[__name__ + ".simulate"].__all__,
})
