"""Chapter 2, Section 2.6: the readings of the example (2.40) and the threshold sweep.

The printed claims of the example are evaluated under every plausible reading
(:mod:`etmpc.analysis.readings`): the formula of (2.16), the norm, ``Q`` or
``Q~``, the ``P`` of the DARE or of (2.14), the gain sign, and extraction
errors in the printed data of (2.40)-(2.41), one at a time.

===============================  =================================================
:func:`printed_data`             the data of (2.40)-(2.41), sigma and x0, as printed
:func:`data_misprints`           the same with one extraction error at a time
:func:`explore_mu`               readings of ``mu = 0.2934`` (2.16)
:func:`explore_pattern`          readings of "every three steps" (Fig. 2-1)
:func:`explore_hypothesis`       readings of the hypothesis of Propositions 1, 2
:func:`hypothesis_verdict`       the ledger verdict of such a conditional statement
:func:`failure_causes`           why the failed readings of a report failed, counted
:func:`threshold_sweep`          mean inter-event time against ``mu``, diverging
                                 runs marked
===============================  =================================================

Each ``explore_*`` returns a :class:`~etmpc.analysis.ReadingsReport`; the
notebook prints its ``to_text()`` and records its ``verdict()``.
"""

from . import hypotheses, mu_pattern
from ._data import PrintedData, data_misprints, printed_data  # noqa: F401 - in __all__ (ruff cannot see into sorted())
from .hypotheses import *  # noqa: F401,F403
from .mu_pattern import *  # noqa: F401,F403

__all__ = sorted([*mu_pattern.__all__, *hypotheses.__all__, "PrintedData", "data_misprints", "printed_data"])
