"""etmpc.analysis.OptimalCostCache: one verification solve per distinct state."""

import numpy as np
import pytest

from etmpc import LinearMPC, OptimalCostCache


def _mpc():
    A, B = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.005], [0.1]])   # a double integrator
    return LinearMPC(A, B, np.eye(2), np.eye(1), 10, u_bounds=(-1, 1))


def test_each_state_is_solved_once_and_the_value_is_the_solve():
    mpc = _mpc()
    J = OptimalCostCache(mpc)
    xs = [np.array([1.0, 0.0]), np.array([0.5, -0.2]), np.array([1.0, 0.0])]
    values = [J(x) for x in xs]
    assert (J.calls, J.solves) == (3, 2)
    assert values[0] == values[2]
    assert values[1] == pytest.approx(mpc.solve(xs[1]).cost, rel=1e-9)
    assert "2 solves for 3 calls" in repr(J)


def test_bad_arguments_are_named():
    with pytest.raises(TypeError, match="mpc must have a solve"):
        OptimalCostCache(lambda x: 0.0)
    J = OptimalCostCache(_mpc())
    with pytest.raises(ValueError, match="x"):
        J(np.ones((2, 2)))
