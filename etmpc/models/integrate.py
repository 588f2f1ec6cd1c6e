"""Discretisation and linearisation of models written once for NumPy and CasADi.

A model ``fc(x, u)`` written with :func:`_ops` arithmetic works on NumPy arrays
and on CasADi symbols alike, so the same function is simulated and handed to
the OCP.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_vector, check_callable, positive_int, positive_scalar

__all__ = ["linearize", "rk4", "state_jacobian"]


def _is_casadi(z) -> bool:
    """True for CasADi symbols and matrices (the models then build CasADi expressions)."""
    import casadi as ca

    return isinstance(z, (ca.SX, ca.MX, ca.DM))


def _ops(z):
    """``(sin, cos, vertcat)`` for numpy arrays or CasADi symbols."""
    if _is_casadi(z):
        import casadi as ca

        return ca.sin, ca.cos, ca.vertcat
    return np.sin, np.cos, lambda *a: np.array(a, dtype=float).reshape(-1)


def rk4(fc, dt: float):
    """Discretise ``x' = fc(x, u)`` with one classical Runge-Kutta step of length ``dt`` (u held).

    ``dt`` must be finite and positive. The returned ``f(x, u)`` works on NumPy
    arrays and CasADi symbols alike.

    Examples
    --------
    >>> import numpy as np
    >>> f = rk4(lambda x, u: u + 0 * x, 0.5)      # x' = u: one step is x + dt u
    >>> f(np.array([1.0]), np.array([2.0]))
    array([2.])
    """
    check_callable("fc", fc)
    dt = positive_scalar("dt", dt)

    def f(x, u):
        k1 = fc(x, u)
        k2 = fc(x + dt / 2 * k1, u)
        k3 = fc(x + dt / 2 * k2, u)
        k4 = fc(x + dt * k3, u)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    return f


def linearize(f, n: int, m: int, x_eq=None, u_eq=None) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B) = (df/dx, df/du)`` at ``(x_eq, u_eq)`` (default the origin), by CasADi's AD."""
    import casadi as ca

    check_callable("f", f)
    n, m = positive_int("n", n), positive_int("m", m)
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u", m)
    fx = f(x, u)
    J = ca.Function("J", [x, u], [ca.jacobian(fx, x), ca.jacobian(fx, u)])
    xe = np.zeros(n) if x_eq is None else as_vector("x_eq", x_eq, n)
    ue = np.zeros(m) if u_eq is None else as_vector("u_eq", u_eq, m)
    A, B = J(xe, ue)
    return np.array(A), np.array(B)


def state_jacobian(f, n: int, m: int):
    """``z -> df/dx (z[:n], z[n:])`` as a numpy callable, for :func:`etmpc.analysis.jacobian_lipschitz`
    over the box ``X x U`` (``L_f`` is the Lipschitz constant in ``x`` on ``X x U``, Section 3.3.1)."""
    import casadi as ca

    check_callable("f", f)
    n, m = positive_int("n", n), positive_int("m", m)
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u", m)
    J = ca.Function("Jx", [x, u], [ca.jacobian(f(x, u), x)])
    return lambda z: np.array(J(z[:n], z[n:]))
