"""The two-link planar manipulator of Chapter 3, Example 1 (and Chapter 9).
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validation import check_fields, check_instance
from .integrate import _ops

__all__ = ["ManipulatorParams", "manipulator_dynamics"]


@dataclass(frozen=True)
class ManipulatorParams:
    """Two-link planar arm with point masses at the link ends (Section 3.6.1, (3.44)).

    The thesis takes the values "as in [LK97]" without printing them. *Chosen
    here*: the standard textbook arm with ``m1 = m2 = 1 kg`` point masses at the
    tips of links of ``l1 = l2 = 1 m``, ``g = 9.81 m/s^2``, no friction (``F = 0``,
    as the thesis says), joint angles measured from the downward vertical so that
    ``x = 0`` (hanging at rest) is an equilibrium with zero torque, ``f(0, 0) = 0``.
    Torque bound ``|tau_i| <= 40 N m`` (chosen: above the 29.4 N m of gravity torque
    at the initial state).

    Every field must be finite; masses, lengths and ``tau_max`` positive, ``g >= 0``
    (``ValueError`` naming the field otherwise).
    """

    m1: float = 1.0
    m2: float = 1.0
    l1: float = 1.0
    l2: float = 1.0
    g: float = 9.81
    tau_max: float = 40.0

    def __post_init__(self) -> None:
        check_fields(self, positive=("m1", "m2", "l1", "l2", "tau_max"), nonnegative=("g",))


def manipulator_dynamics(p: ManipulatorParams = ManipulatorParams()):
    """Continuous-time ``x' = fc(x, tau)``, ``x = [q1, q2, q1', q2']`` of (3.44) with ``F = 0``.

    ``B(q) q'' + C(q, q') q' + g(q) = tau`` with

    * ``B11 = (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 cos q2``, ``B12 = m2 l2^2 + m2 l1 l2 cos q2``, ``B22 = m2 l2^2``;
    * ``C q' = [-h q2' (2 q1' + q2'), h q1'^2]``, ``h = m2 l1 l2 sin q2``;
    * ``g = [(m1 + m2) g l1 sin q1 + m2 g l2 sin(q1 + q2), m2 g l2 sin(q1 + q2)]``

    (``q1`` from the downward vertical, ``q2`` relative to link 1).
    """
    check_instance("p", p, ManipulatorParams)

    def fc(x, u):
        sin, cos, vcat = _ops(x)
        q1, q2, d1, d2 = x[0], x[1], x[2], x[3]
        b11 = (p.m1 + p.m2) * p.l1**2 + p.m2 * p.l2**2 + 2 * p.m2 * p.l1 * p.l2 * cos(q2)
        b12 = p.m2 * p.l2**2 + p.m2 * p.l1 * p.l2 * cos(q2)
        b22 = p.m2 * p.l2**2
        h = p.m2 * p.l1 * p.l2 * sin(q2)
        c1 = -h * d2 * (2 * d1 + d2)
        c2 = h * d1**2
        g1 = (p.m1 + p.m2) * p.g * p.l1 * sin(q1) + p.m2 * p.g * p.l2 * sin(q1 + q2)
        g2 = p.m2 * p.g * p.l2 * sin(q1 + q2)
        r1 = u[0] - c1 - g1
        r2 = u[1] - c2 - g2
        det = b11 * b22 - b12 * b12
        a1 = (b22 * r1 - b12 * r2) / det
        a2 = (-b12 * r1 + b11 * r2) / det
        return vcat(d1, d2, a1, a2)

    return fc
