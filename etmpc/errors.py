"""The error types of :mod:`etmpc` (a leaf module: it imports nothing of etmpc).

Bad *arguments* raise Python's own ``ValueError`` (a wrong value: shape, sign,
range, an unknown option) or ``TypeError`` (a wrong kind: a string for a number,
a non-callable for a function); see :mod:`etmpc._validation`. The classes here
are for what goes wrong *after* the arguments were accepted:

:class:`SolveError`
    an optimal control problem was not solved (infeasible, solver failure, a
    status that a setting refuses). It carries the state, the step and the
    status, and, when raised inside a closed loop, the partial result.
:class:`ResidualError`
    a matrix equation was solved with a residual above its tolerance.
:class:`DegenerateSolutionError`
    a solution is not differentiable where a sensitivity was asked for (a
    weakly active constraint, a singular KKT matrix): no gain is returned.
:class:`NonFiniteStateError`
    the state of a closed loop became non-finite (or its integration failed).

:data:`RUN_FAILURES` is the one tuple of what a *run* (a seed of
:func:`etmpc.analysis.run_seeds`, a point of a sweep, a reading) may fail
with and still be recorded as a failure rather than raised;
:data:`NOT_RUN_FAILURES` are the programming errors among its subclasses,
which propagate. :func:`attach_partial` is how the closed loops hand what they
computed to the caller of a failed run.
"""

from __future__ import annotations

from typing import Any, Callable

__all__ = ["NOT_RUN_FAILURES", "RUN_FAILURES", "DegenerateSolutionError", "NonFiniteStateError", "ResidualError",
           "SolveError", "attach_partial", "is_run_failure"]


class SolveError(RuntimeError):
    """An optimal control problem was not solved.

    The message names the state, the step ``k`` and the solver status; they
    are also kept as attributes.

    Attributes
    ----------
    x : ndarray or None
        The state at which the OCP was solved.
    k : int or None
        The step (``None`` outside a closed loop).
    status : str
        The solver's status (``"exception"`` if the solver raised).
    iterations : int or None
        Solver iterations, where reported.
    partial : object or None
        Set by :func:`etmpc.simulate` when the failure happens inside a closed
        loop: the result up to (not including) step ``k``.
    """

    def __init__(self, message: str, *, x: Any = None, k: int | None = None, status: str = "unknown",
                 iterations: int | None = None, partial: Any = None):
        super().__init__(message)
        self.x = x
        self.k = k
        self.status = status
        self.iterations = iterations
        self.partial = partial


class ResidualError(RuntimeError):
    """A matrix-equation solve left a residual above its tolerance."""


class DegenerateSolutionError(ValueError):
    """The optimal solution is not differentiable at this point (Chapter 5's gain ``K*`` does not exist).

    Raised instead of returning a gain when the active set is degenerate: a
    constraint at its bound with a zero multiplier (weakly active: the
    derivative is one-sided), or a singular KKT matrix (LICQ or second-order
    sufficiency fails).

    Attributes
    ----------
    constraints : tuple of str
        The constraints concerned (weakly active ones, or the active set).
    """

    def __init__(self, message: str, *, constraints: tuple[str, ...] = ()):
        super().__init__(message)
        self.constraints = tuple(constraints)


class NonFiniteStateError(FloatingPointError):
    """The state of a closed loop became non-finite (or its integration failed).

    Raised by the loops of :mod:`etmpc.simulate` with what was computed, like
    :class:`etmpc.errors.SolveError` when a controller fails inside a loop.

    Attributes
    ----------
    k : int
        The step (the sample index, in a continuous run) of the non-finite state.
    x : ndarray
        That state.
    partial : result
        The run up to (not including) step ``k``: ``partial.x`` has ``k + 1``
        rows, the last being ``x``; ``partial.steps == k``.
    """

    def __init__(self, message: str, *, k: int, x: Any, partial: Any = None):
        super().__init__(message)
        self.k = k
        self.x = x
        self.partial = partial


RUN_FAILURES: tuple[type[BaseException], ...] = (
    SolveError, NonFiniteStateError, ResidualError, DegenerateSolutionError,
    ArithmeticError, ValueError, RuntimeError,
)
"""What a run may legitimately fail with: recorded as a failed run, not raised.

* :class:`SolveError`, :class:`NonFiniteStateError`, :class:`ResidualError`,
  :class:`DegenerateSolutionError`: the project's own verdicts (an OCP not
  solved, a state that left the floats, a matrix equation not solved to
  tolerance, a gain that does not exist);
* ``ArithmeticError``: floating-point trouble in the run's own arithmetic
  (``FloatingPointError`` under ``np.errstate``, ``ZeroDivisionError``,
  ``OverflowError``);
* ``ValueError``: a value the run computed that a later step refuses (a
  non-finite state handed to a controller, a misprinted matrix of a reading
  that is not stabilisable, ...), including numpy's ``LinAlgError`` (a
  ``ValueError``; this module imports no numpy). A wrong *argument* also
  raises ``ValueError``: it then fails every run, and the recorded message
  says why;
* ``RuntimeError``: CasADi reports a failed evaluation or solver call as a
  ``RuntimeError`` (so does SciPy for some integrator failures).

Programming errors propagate: ``TypeError``, ``AttributeError``,
``NameError``, ``KeyError``/``IndexError`` (``LookupError``), ``ImportError``,
``AssertionError`` are not in the tuple, and :data:`NOT_RUN_FAILURES` (the
``RuntimeError`` subclasses ``NotImplementedError`` and ``RecursionError``) are
raised again by the handlers (see :func:`is_run_failure`). ``KeyboardInterrupt``
and ``SystemExit`` are not ``Exception`` and are never caught.
"""

NOT_RUN_FAILURES: tuple[type[BaseException], ...] = (NotImplementedError, RecursionError)
"""Subclasses of :data:`RUN_FAILURES` that are programming errors, raised again by the run helpers."""


def is_run_failure(exc: BaseException) -> bool:
    """Whether ``exc`` is recorded as a failed run (:data:`RUN_FAILURES`, not :data:`NOT_RUN_FAILURES`).

    The run helpers use it as::

        except RUN_FAILURES as exc:
            if not is_run_failure(exc):
                raise
            ...  # record the failure

    Examples
    --------
    >>> is_run_failure(SolveError("infeasible")), is_run_failure(NotImplementedError()), is_run_failure(TypeError())
    (True, False, False)
    """
    return isinstance(exc, RUN_FAILURES) and not isinstance(exc, NOT_RUN_FAILURES)


def attach_partial(exc: BaseException, make: Callable[[], Any], where: str) -> BaseException:
    """Attach a closed loop's partial result to ``exc`` (``exc.partial = make()``) with a note; return ``exc``.

    The loops of :mod:`etmpc.simulate` call it for *any* exception raised
    inside them and raise the same exception again, so that its type (and the
    caller's ``except`` clauses) are unchanged. A ``partial`` already set (by
    an inner loop, or by the raiser) is kept. If the partial result cannot be
    built, or the exception takes no attributes, the note says so and the
    exception is still the original one.

    Parameters
    ----------
    exc : BaseException
        The exception raised inside the loop.
    make : callable
        ``make() -> partial result``, the loop's result up to the failing step.
    where : str
        Where it was raised (``"step 3 of the closed loop"``), for the note.

    Examples
    --------
    >>> err = attach_partial(ValueError("bad plant"), lambda: "steps 0..2", "step 3 of the closed loop")
    >>> err.partial, err.__notes__
    ('steps 0..2', ['raised at step 3 of the closed loop; exc.partial holds what was computed before it'])
    """
    if getattr(exc, "partial", None) is not None:
        return exc
    try:
        partial = make()
    except Exception as inner:  # noqa: BLE001 - reported in the note; the original exception is raised
        exc.add_note(f"raised at {where}; the partial result could not be built: {type(inner).__name__}: {inner}")
        return exc
    try:
        exc.partial = partial
    except AttributeError:  # an exception type that takes no attributes
        exc.add_note(f"raised at {where}; the partial result could not be attached to a {type(exc).__name__}")
        return exc
    exc.add_note(f"raised at {where}; exc.partial holds what was computed before it")
    return exc
