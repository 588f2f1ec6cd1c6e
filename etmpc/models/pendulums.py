"""Two coupled inverted pendulums: the decentralized example of Section 3.4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_vector, check_fields
from .integrate import _ops

__all__ = ["CoupledPendulums"]


@dataclass(frozen=True)
class CoupledPendulums:
    """Two pendulums coupled by a spring: the decentralized example of Section 3.4 (chosen here).

    The thesis gives no decentralized example. Subsystem ``s`` (``x_s = [theta_s, omega_s]``,
    angle from the downward vertical) follows, with explicit Euler of step ``dt``,

    ``x_s+ = f_s(x_s, u_s) + g_s(x)``,
    ``f_s = x_s + dt [omega_s, -(g/l) sin(theta_s) - c omega_s - kappa theta_s + u_s]``,
    ``g_s = dt [0, kappa theta_other]``,

    so that the interconnection ``g_s(0) = 0`` and ``||g_s(x)|| <= dt kappa ||x_other||``
    as (3.30) requires (``L_{g_s,other} = dt kappa``). Unit mass and length,
    ``g = 9.81``, damping ``c = 0.5``, coupling ``kappa = 2``, ``dt = 0.05 s``,
    ``|u_s| <= 5``: chosen as a plain, documented mechanical example. Every field
    must be finite; ``dt``, ``length``, ``u_max`` positive, ``g``, ``damping``,
    ``kappa`` >= 0 (``ValueError`` naming the field otherwise).
    """

    dt: float = 0.05
    g: float = 9.81
    length: float = 1.0
    damping: float = 0.5
    kappa: float = 2.0
    u_max: float = 5.0

    def __post_init__(self) -> None:
        check_fields(self, positive=("dt", "length", "u_max"), nonnegative=("g", "damping", "kappa"))

    def local(self):
        """``f_s(x_s, u_s)``: the nominal model each agent's NMPC uses (3.33)."""

        def f(x, u):
            sin, cos, vcat = _ops(x)
            acc = -(self.g / self.length) * sin(x[0]) - self.damping * x[1] - self.kappa * x[0] + u[0]
            return vcat(x[0] + self.dt * x[1], x[1] + self.dt * acc)

        return f

    def coupling_gain(self) -> float:
        """``L_{g_s,other} = dt kappa`` (exact)."""
        return self.dt * self.kappa

    def plant(self):
        """The coupled system (3.32), ``x = [x_1; x_2]``, ``u = [u_1; u_2]`` (numpy)."""
        f = self.local()

        def step(x, u):
            x = as_vector("x", x, 4)
            u = as_vector("u", u, 2)
            x1, x2 = x[:2], x[2:]
            g1 = np.array([0.0, self.dt * self.kappa * x2[0]])
            g2 = np.array([0.0, self.dt * self.kappa * x1[0]])
            return np.concatenate([f(x1, u[:1]) + g1, f(x2, u[1:]) + g2])

        return step
