"""The unicycle (underwater vehicle) of Chapter 3, Example 2, and its camera constraints.
"""

from __future__ import annotations

import numpy as np

from .._validation import positive_scalar, real_scalar, scalar_in
from .integrate import _is_casadi, _ops

__all__ = ["camera_range_constraints", "unicycle_step"]


def unicycle_step(dt: float = 0.1):
    """Discrete unicycle kinematics of Section 3.6.2 (nominal part).

    ``[chi, y, theta]+ = [chi + dt cos(theta) v, y + dt sin(theta) v, theta + dt omega]``,
    ``u = [v, omega]``; ``dt = 0.1`` as printed (finite and positive).

    Examples
    --------
    >>> import numpy as np
    >>> unicycle_step(0.5)(np.zeros(3), np.array([1.0, 2.0])).tolist()
    [0.5, 0.0, 1.0]
    """
    dt = positive_scalar("dt", dt)

    def f(x, u):
        sin, cos, vcat = _ops(x)
        return vcat(x[0] + dt * cos(x[2]) * u[0], x[1] + dt * sin(x[2]) * u[0], x[2] + dt * u[1])

    return f


def camera_range_constraints(angle_of_view: float, r_max: float, y_T: float):
    """The sensing constraints of Section 3.6.2 as ``g(x) >= 0`` (numpy or CasADi).

    ``g = [-y + chi tan(theta - a/2) - y_T,  y - chi tan(theta + a/2) - y_T,  R_max^2 - chi^2 - y^2]``
    for ``x = [chi, y, theta]``: the target at the origin inside the camera's view
    cone of angle ``a`` (with margin ``y_T``) and within range ``R_max``.

    Parameters
    ----------
    angle_of_view : float
        ``a`` in ``(0, pi)`` [rad].
    r_max : float
        ``R_max > 0``.
    y_T : float
        Finite margin (``y_T <= 0`` makes the target ``x = 0`` admissible).
    """
    angle_of_view = scalar_in("angle_of_view", angle_of_view, 0.0, np.pi, open_low=True, open_high=True,
                              why=" (a camera's view cone)")
    r_max = positive_scalar("r_max", r_max)
    y_T = real_scalar("y_T", y_T)

    def g(x):
        if _is_casadi(x):
            import casadi as ca

            tan, vcat = ca.tan, ca.vertcat
        else:
            tan, vcat = np.tan, (lambda *a: np.array(a, dtype=float))
        return vcat(-x[1] + x[0] * tan(x[2] - angle_of_view / 2) - y_T,
                    x[1] - x[0] * tan(x[2] + angle_of_view / 2) - y_T,
                    r_max**2 - x[0] ** 2 - x[1] ** 2)

    return g
