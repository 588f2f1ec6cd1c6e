"""Verification solves, solved once per state.

The checks of the lemmas along a run (Lemma 3, (3.15): ``J*_N(x_{k_i+j}) - J*_N(k_i)``;
:func:`~etmpc.analysis.check_lemma3`) need ``J*_N(x)`` at the run's states, and a page
usually checks the same run more than once (with the predicted and with the measured
states, say), so the same states come back. :class:`OptimalCostCache` solves each
distinct state once and counts what it did.
"""

from __future__ import annotations

from typing import Any

from .._validation import as_vector

__all__ = ["OptimalCostCache"]


class OptimalCostCache:
    """``J*_N(x)``: the cost of ``mpc.solve(x)``, solved once per distinct ``x``.

    Parameters
    ----------
    mpc : object
        A controller with ``solve(x)`` returning a solution with a ``cost``
        (:class:`~etmpc.control.NonlinearMPC`, :class:`~etmpc.control.LinearMPC`, ...).
        Use a separate instance from the one that runs the loop, so that the run's
        warm start is not disturbed.

    Notes
    -----
    States are the same when their float64 entries are bitwise equal (no tolerance:
    two states that differ in the last bit are solved twice). A warm-started ``mpc``
    starts each solve from the previous one, so a value depends on the order of the
    solves at the solver's tolerance; the cache keeps the first, and a repeated check
    then reads exactly the value the first check used.

    Examples
    --------
    >>> class Square:            # J*(x) = ||x||^2, counting its solves
    ...     solves = 0
    ...     def solve(self, x):
    ...         Square.solves += 1
    ...         return type("Sol", (), {"cost": float(x @ x)})()
    >>> J = OptimalCostCache(Square())
    >>> J([1.0, 2.0]), J([1.0, 2.0]), J([0.0, 1.0])
    (5.0, 5.0, 1.0)
    >>> J.calls, J.solves, Square.solves
    (3, 2, 2)
    """

    def __init__(self, mpc: Any) -> None:
        if not callable(getattr(mpc, "solve", None)):
            raise TypeError(f"mpc must have a solve(x) method (an etmpc controller), "
                            f"got {type(mpc).__name__}")
        self.mpc = mpc
        self._values: dict[bytes, float] = {}
        self.calls = 0

    @property
    def solves(self) -> int:
        """Verification solves made (distinct states seen)."""
        return len(self._values)

    def __call__(self, x: Any) -> float:
        x = as_vector("x", x)
        key = x.tobytes()   # as_vector gives float64
        self.calls += 1
        if key not in self._values:
            self._values[key] = float(self.mpc.solve(x).cost)
        return self._values[key]

    def __repr__(self) -> str:
        return f"OptimalCostCache({type(self.mpc).__name__}, {self.solves} solves for {self.calls} calls)"
