"""Assembled examples of the thesis, ready for the notebooks (one module per example).

In the manner of do-mpc's ``template_model`` / ``template_mpc``: a notebook imports
a ready example instead of building it cell by cell. Each module has a frozen
parameters dataclass (every field with its value, meaning and source: the thesis
or "chosen here" and why), a ``make_*(**overrides)`` that assembles the example,
and a frozen result with the assembled pieces and ``run(rule, case)`` for
:func:`etmpc.simulate.run_grid`:

==========================  =================================================
:func:`make_arm`            Chapter 3, Example 1: the two-link manipulator
:func:`make_vehicle`        Chapter 3, Example 2: the unicycle with a camera
:func:`make_pendulums`      Section 3.4: two coupled pendulums, decentralized
:func:`make_pwa`            Section 3.5: the Bemporad-Morari PWA benchmark
:func:`make_team`           Section 4.4: three cooperating double integrators (Chapter 4)
:func:`make_aperiodic`      Section 5.5: the damped rigid body (Chapter 5)
:func:`make_chen_allgower`  Chapter 6 (no example printed): the Chen-Allgower benchmark
:func:`make_vehicle_ct`     Section 7.4: the unicycle with a camera, in continuous time
:func:`make_agents`         Section 8.5: three cooperating unicycles (Chapter 8)
:func:`make_compliant`      Section 9.4: the arm against a compliant wall (Chapter 9)
==========================  =================================================

``etmpc.examples.arm`` etc. are the modules; :class:`Case` says nominal or perturbed;
:class:`Interval` is a constant of a guarantee as ``[lower, upper]`` with its
method. :mod:`etmpc.examples.runs` runs the examples in worker processes
(perturbed runs over seeds, readings of a rule).
"""

from . import arm
from . import vehicle
from . import pendulums
from . import pwa
from . import aperiodic
from . import agents
from . import vehicle_ct
from . import chen_allgower
from . import compliant
from . import sweeps  # noqa: F401 - the module as the attribute etmpc.examples.sweeps (not star-exported)
from . import compliant_event
from . import agents_ch04  # noqa: F401 - the module as the attribute etmpc.examples.agents_ch04 (names imported below)
from . import runs
from . import readings_ch02
from . import design
from ._params import describe
from ._common import Case
from ._certified import Interval
from .arm import *  # noqa: F401,F403
from .vehicle import *  # noqa: F401,F403
from .pendulums import *  # noqa: F401,F403
from .pwa import *  # noqa: F401,F403
from .aperiodic import *  # noqa: F401,F403
from .agents import *  # noqa: F401,F403
from .vehicle_ct import *  # noqa: F401,F403
from .chen_allgower import *  # noqa: F401,F403
from .compliant import *  # noqa: F401,F403
from .compliant_event import *  # noqa: F401,F403
from .agents_ch04 import Ch4Example, Ch4Parameters, make_team
from .runs import *  # noqa: F401,F403
from .design import *  # noqa: F401,F403

__all__ = ["Case", "Interval", "describe", *runs.__all__, *design.__all__, *arm.__all__, *vehicle.__all__,
           *pendulums.__all__, *pwa.__all__, *aperiodic.__all__, *agents.__all__, *vehicle_ct.__all__,
           *chen_allgower.__all__, *compliant.__all__, *compliant_event.__all__,
           "Ch4Example", "Ch4Parameters", "make_team",
           "readings_ch02"]
