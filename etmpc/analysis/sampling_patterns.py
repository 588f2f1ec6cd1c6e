"""Inter-event sequences of the LTI event and self triggers of Chapter 2 as a map on directions.

Chapter 10 names the periodicity of the Chapter 2 runs an open problem (the
"equilibrium sampling interval sequences", ESIS, of Velasco, Marti and
Bini). This module carries it out for the LTI loop ``x+ = A x + B K x(k_i)``
(2.17) under the event trigger (2.16) in its corrected form
``||e|| <= mu ||x||`` (``e = x(k_i) - x``, (2.6)) and the self trigger
(2.23)-(2.24) with ``C`` of (2.22).

Both rules are homogeneous of degree one: from ``c x(k_i)`` (``c != 0``) the
trajectory until the next event is ``c`` times the one from ``x(k_i)``, and
``||e|| <= mu ||x||`` is invariant under the scaling. So the inter-event time
is a function of the direction ``d = x(k_i) / ||x(k_i)||`` alone, and the loop
induces a map of the unit sphere,

.. math::

    \\tau(d) = \\min\\{k \\ge 1 : \\|(I - M_k) d\\| > \\mu \\|M_k d\\|\\}, \\qquad
    F(d) = \\frac{M_{\\tau(d)} d}{\\|M_{\\tau(d)} d\\|},

with ``M_k = A^k + sum_{j<k} A^{k-1-j} B K`` the held-input state map of
(2.18). The inter-event sequence from ``d`` is ``tau(d), tau(F(d)), ...``. A
periodic pattern (an ESIS) ``(k_1, ..., k_p)`` with a direction ``v`` that
returns to itself is an eigenvector of the cycle matrix
``Pi = M_{k_p} ... M_{k_1}``; its stability on the sphere is decided by the
ratio of the other eigenvalues of ``Pi`` to the eigenvalue of ``v``
(:class:`Cycle`).

=============================  ==============================================
:func:`held_input_maps`        ``M_k`` of (2.18), ``x(k_i + k) = M_k x(k_i)``
:func:`inter_event_step`       ``tau`` and ``F`` for a batch of states
:func:`inter_event_times`      ``tau`` only
:func:`event_sequences`        the sequences ``tau(F^i(d))`` from directions
:func:`survey_patterns`        periodic patterns, their cycles and basins
:func:`sweep_patterns`         the survey over a range of ``mu``
:func:`check_homogeneity`      ``tau(c x) = tau(x)``, ``F(c x) = sign(c) F(x)``
:func:`angle_directions`       a deterministic grid of 2-D directions
:func:`sphere_directions`      seeded random directions in ``R^n``
=============================  ==============================================

Comparisons are strict (an event when the rule is *violated*), as in
:func:`etmpc.theory.k_star`, :func:`etmpc.theory.k_double_star` and
:class:`etmpc.triggering.RelativeErrorTrigger`, so that the times here are the
ones the closed loop of :func:`etmpc.simulate` produces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._validation import (as_array, check_choice, lti_matrices, nonnegative_int, positive_int, positive_scalar,
                           real_scalar)
from ..theory.ch02 import self_trigger_matrix

__all__ = [
    "NON_PERIODIC",
    "NOT_CONVERGED",
    "NO_CYCLE",
    "NO_EVENT",
    "Cycle",
    "DirectionStep",
    "EventSequences",
    "HomogeneityCheck",
    "PatternSurvey",
    "PatternSweep",
    "angle_directions",
    "check_homogeneity",
    "event_sequences",
    "held_input_maps",
    "inter_event_step",
    "inter_event_times",
    "sphere_directions",
    "survey_patterns",
    "sweep_patterns",
]

Rule = Literal["event", "self"]
RULES = ("event", "self")

#: Inter-event time recorded when the rule is not violated within ``k_max`` steps.
NO_EVENT = 0
#: Labels of directions whose sequence has no periodic pattern: no period at all in the window ...
NO_CYCLE = "no cycle"
#: ... or times that repeat in the window while the direction has not converged to the pattern's cycle.
NOT_CONVERGED = "repeats, not converged"
#: The labels of sequences that settle on no pattern (see :func:`survey_patterns`).
NON_PERIODIC = (NO_CYCLE, NOT_CONVERGED)
STOPPED_NO_EVENT = "no event"
STOPPED_ORIGIN = "origin reached"


# ----------------------------------------------------------------------------- inputs


def _states(name: str, value, n: int) -> np.ndarray:
    """``value`` as an ``(N, n)`` array of nonzero states (a single state becomes ``(1, n)``)."""
    arr = as_array(name, value)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ValueError(f"{name} must be a state of {n} entries or an (N, {n}) array of states, "
                         f"got shape {np.shape(value)}")
    norms = np.linalg.norm(arr, axis=1)
    if np.any(norms == 0):
        bad = np.flatnonzero(norms == 0)[:5].tolist()
        raise ValueError(f"{name} has zero rows {bad}: a zero state has no direction (the loop stays at "
                         "the origin and no event ever happens); pass nonzero states")
    return arr


def _loop(A, B, K, mu) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    A, B, K = lti_matrices(A, B, K)
    return A, B, K, positive_scalar("mu", mu)


# ----------------------------------------------------------------------------- the maps


def held_input_maps(A, B, K, k_max: int) -> np.ndarray:
    """``M_k`` for ``k = 1..k_max``: ``x(k_i + k) = M_k x(k_i)`` under ``u = K x(k_i)``.

    .. math:: M_0 = I, \\qquad M_{k+1} = A M_k + BK,

    the recursion (2.17), whose solution is (2.18):
    ``M_k = A^k + sum_{j=0}^{k-1} A^{k-1-j} BK``. The error (2.6) is
    ``e(k_i + k) = (I - M_k) x(k_i)``.

    Returns
    -------
    ndarray, shape (k_max, n, n)
        Row ``k - 1`` holds ``M_k``.

    Examples
    --------
    >>> M = held_input_maps([[1.1]], [[1.0]], [[-0.2]], 3)
    >>> np.round(M[:, 0, 0], 4).tolist()   # 1.1 m - 0.2, from m = 1
    [0.9, 0.79, 0.669]
    """
    A, B, K = lti_matrices(A, B, K)
    k_max = positive_int("k_max", k_max)
    n = A.shape[0]
    BK = B @ K
    out = np.empty((k_max, n, n))
    M = np.eye(n)
    for k in range(k_max):
        M = A @ M + BK
        out[k] = M
    return out


def _trigger_blocks(A, B, K, rule: str, k_max: int) -> tuple[np.ndarray, np.ndarray]:
    """``(X_k, E_k)``, ``k = 1..k_max``: ``x(k_i+k) = X_k x(k_i)`` and ``e(k_i+k) = E_k x(k_i)``.

    ``"event"``: from (2.17)-(2.18) and (2.6). ``"self"``: the blocks of
    ``C^k [I; 0]`` with ``C`` of (2.22), computed from ``C`` alone.
    """
    n = A.shape[0]
    if rule == "event":
        X = held_input_maps(A, B, K, k_max)
        return X, np.eye(n)[None, :, :] - X
    C = self_trigger_matrix(A, B, K)
    Y = np.empty((k_max, 2 * n, n))
    Yk = np.vstack([np.eye(n), np.zeros((n, n))])
    for k in range(k_max):
        Yk = C @ Yk
        Y[k] = Yk
    return np.ascontiguousarray(Y[:, :n, :]), np.ascontiguousarray(Y[:, n:, :])


def _first_violation(X: np.ndarray, E: np.ndarray, S: np.ndarray, mu: float, rule: str) -> np.ndarray:
    """The first ``k`` at which the rule is violated from each row of ``S``; :data:`NO_EVENT` if none.

    Steps ``k = 1, 2, ...`` are tried for the rows still waiting only, so the
    cost is the longest inter-event time of the batch, not ``k_max``.
    """
    times = np.full(S.shape[0], NO_EVENT, dtype=int)
    wait = np.arange(S.shape[0])
    for k in range(X.shape[0]):
        Sw = S[wait]
        x2 = np.sum((Sw @ X[k].T) ** 2, axis=1)
        e2 = np.sum((Sw @ E[k].T) ** 2, axis=1)
        if rule == "event":
            # (2.16), corrected form: violated when ||e|| > mu ||x||
            viol = np.sqrt(e2) > mu * np.sqrt(x2)
        else:
            # (2.23)-(2.24): violated when ||y||^2 > (1 + mu^2) ||I~ y||^2, y = [x; e]
            viol = x2 + e2 > (1 + mu**2) * x2
        times[wait[viol]] = k + 1
        wait = wait[~viol]
        if wait.size == 0:
            break
    return times


@dataclass(frozen=True)
class DirectionStep:
    """One event of the loop from a batch of states: ``tau`` and the state at the next event.

    Attributes
    ----------
    states : ndarray, shape (N, n)
        The states ``x(k_i)`` given.
    times : ndarray of int, shape (N,)
        ``tau = k_{i+1} - k_i``; :data:`NO_EVENT` (0) where the rule is not
        violated within ``k_max`` steps.
    next_states : ndarray, shape (N, n)
        ``x(k_{i+1}) = M_tau x(k_i)`` (NaN where there is no event).
    next_directions : ndarray, shape (N, n)
        ``x(k_{i+1}) / ||x(k_{i+1})||``, the map ``F`` (NaN where there is no
        event or the state reaches the origin, ``||x(k_{i+1})|| <= origin_tol
        ||x(k_i)||``).
    growth : ndarray, shape (N,)
        ``||x(k_{i+1})|| / ||x(k_i)||`` (NaN where there is no event).
    rule : str
        ``"event"`` (2.16) or ``"self"`` (2.23)-(2.24).
    """

    states: np.ndarray
    times: np.ndarray
    next_states: np.ndarray
    next_directions: np.ndarray
    growth: np.ndarray
    rule: str

    @property
    def reached_origin(self) -> np.ndarray:
        """Rows whose state is (to ``origin_tol``) at the origin at the next event."""
        return (self.times != NO_EVENT) & np.isnan(self.next_directions[:, 0])


def _step(X, E, S, mu, rule, origin_tol) -> DirectionStep:
    times = _first_violation(X, E, S, mu, rule)
    nxt = np.full(S.shape, np.nan)
    ok = times != NO_EVENT
    nxt[ok] = np.einsum("nij,nj->ni", X[times[ok] - 1], S[ok])
    n0 = np.linalg.norm(S, axis=1)
    n1 = np.linalg.norm(nxt, axis=1)
    growth = n1 / n0
    dirs = np.full(S.shape, np.nan)
    live = ok & (growth > origin_tol)
    dirs[live] = nxt[live] / n1[live, None]
    return DirectionStep(states=S, times=times, next_states=nxt, next_directions=dirs, growth=growth, rule=rule)


def inter_event_step(A, B, K, mu: float, states, *, rule: Rule = "event", k_max: int = 200,
                     origin_tol: float = 1e-12) -> DirectionStep:
    """The inter-event time ``tau`` and the map ``F`` of the module docstring, for a batch of states.

    Parameters
    ----------
    A, B, K : array_like
        The loop (2.11) with the held gain ``u = K x(k_i)`` (2.5).
    mu : float
        The event constant of (2.16), corrected form (``mu > 0``); for the self
        trigger the constant of (2.23).
    states : array_like, shape (n,) or (N, n)
        States ``x(k_i)`` at an event; any nonzero vectors (not normalised
        here, so that homogeneity can be checked).
    rule : {"event", "self"}
        ``"event"``: ``||e(k)|| > mu ||x(k)||`` with ``x`` from (2.18) and ``e``
        from (2.6). ``"self"``: ``||C^k y_0||^2 > (1+mu^2) ||I~ C^k y_0||^2``,
        (2.24), with ``C`` of (2.22) and ``y_0 = [x(k_i); 0]``.
    k_max : int
        Search horizon; beyond it the time is :data:`NO_EVENT`.
    origin_tol : float
        ``||x(k_{i+1})|| <= origin_tol ||x(k_i)||`` counts as reaching the
        origin (a deadbeat direction); the next direction is then NaN.

    Returns
    -------
    DirectionStep

    Raises
    ------
    ValueError
        For a non-square ``A``, mismatched ``B``/``K``, ``mu <= 0``, a zero
        state, an unknown ``rule``.
    """
    A, B, K, mu = _loop(A, B, K, mu)
    check_choice("rule", rule, RULES)
    S = _states("states", states, A.shape[0])
    origin_tol = positive_scalar("origin_tol", origin_tol)
    X, E = _trigger_blocks(A, B, K, rule, positive_int("k_max", k_max))
    return _step(X, E, S, mu, rule, origin_tol)


def inter_event_times(A, B, K, mu: float, states, *, rule: Rule = "event", k_max: int = 200) -> np.ndarray:
    """``tau(x(k_i))`` for each state: the k* of (2.21) (corrected closed form) or the k** of (2.24).

    :data:`NO_EVENT` (0) where the rule is not violated within ``k_max``
    steps. See :func:`inter_event_step` for the parameters.

    Examples
    --------
    The scalar loop of the Chapter 2 page, ``x+ = 1.1 x + u``, ``K = -0.2``,
    with its ``mu = 0.4943``: every state waits three steps.

    >>> inter_event_times([[1.1]], [[1.0]], [[-0.2]], 0.4943, [[1.0], [-3.0]]).tolist()
    [3, 3]
    """
    return inter_event_step(A, B, K, mu, states, rule=rule, k_max=k_max).times


# ----------------------------------------------------------------------------- sequences


@dataclass(frozen=True)
class EventSequences:
    """The inter-event sequences ``tau(F^i(d))``, ``i = 0..n_events-1``, from a batch of directions.

    Attributes
    ----------
    times : ndarray of int, shape (N, n_events)
        Inter-event times; :data:`NO_EVENT` after a sequence stopped.
    directions : ndarray, shape (N, n_events + 1, n)
        ``F^i(d)``; row 0 is the (normalised) start, NaN after a stop.
    log_growth : ndarray, shape (N, n_events)
        ``log(||x(k_{i+1})|| / ||x(k_i)||)`` (NaN after a stop).
    stopped : tuple of str
        Per direction: ``""``, ``"no event"`` (the rule was not violated
        within ``k_max``) or ``"origin reached"``.
    rule : str
    mu : float
    """

    times: np.ndarray
    directions: np.ndarray
    log_growth: np.ndarray
    stopped: tuple[str, ...]
    rule: str
    mu: float

    @property
    def starts(self) -> np.ndarray:
        """The start directions, ``(N, n)``."""
        return self.directions[:, 0, :]

    @property
    def first_times(self) -> np.ndarray:
        """``tau(d)`` of each start direction."""
        return self.times[:, 0]


def event_sequences(A, B, K, mu: float, directions, *, n_events: int = 200, rule: Rule = "event",
                    k_max: int = 200, origin_tol: float = 1e-12) -> EventSequences:
    """Iterate ``F`` ``n_events`` times from each direction, recording the inter-event times.

    The directions are normalised first (only the direction matters, by
    homogeneity; :func:`check_homogeneity`). A sequence stops when the rule is
    not violated within ``k_max`` steps or the state reaches the origin.

    Parameters
    ----------
    directions : array_like, shape (n,) or (N, n)
        Nonzero start vectors ``x(k_0)``.
    n_events : int
        Events per sequence.

    Other parameters as in :func:`inter_event_step`.
    """
    A, B, K, mu = _loop(A, B, K, mu)
    check_choice("rule", rule, RULES)
    D = _states("directions", directions, A.shape[0])
    n_events = positive_int("n_events", n_events)
    origin_tol = positive_scalar("origin_tol", origin_tol)
    X, E = _trigger_blocks(A, B, K, rule, positive_int("k_max", k_max))
    N, n = D.shape
    times = np.full((N, n_events), NO_EVENT, dtype=int)
    dirs = np.full((N, n_events + 1, n), np.nan)
    logg = np.full((N, n_events), np.nan)
    stopped = [""] * N
    dirs[:, 0] = D / np.linalg.norm(D, axis=1, keepdims=True)
    live = np.arange(N)
    for i in range(n_events):
        if live.size == 0:
            break
        st = _step(X, E, dirs[live, i], mu, rule, origin_tol)
        times[live, i] = st.times
        with np.errstate(divide="ignore"):   # growth 0: the origin is reached, log = -inf
            logg[live, i] = np.log(st.growth)
        dirs[live, i + 1] = st.next_directions
        for j, t, o in zip(live, st.times, st.reached_origin):
            if t == NO_EVENT:
                stopped[j] = STOPPED_NO_EVENT
            elif o:
                stopped[j] = STOPPED_ORIGIN
        live = live[(st.times != NO_EVENT) & ~st.reached_origin]
    return EventSequences(times=times, directions=dirs, log_growth=logg, stopped=tuple(stopped), rule=rule, mu=mu)


# ----------------------------------------------------------------------------- patterns and cycles


def _canonical(word: tuple[int, ...]) -> tuple[tuple[int, ...], int]:
    """The primitive root of a periodic word in its least rotation, and the shift that gives it."""
    p = len(word)
    for q in range(1, p + 1):
        if p % q == 0 and word == word[:q] * (p // q):
            word = word[:q]
            break
    rots = [word[s:] + word[:s] for s in range(len(word))]
    best = min(range(len(word)), key=lambda s: rots[s])
    return rots[best], best


def _tail_period(tail: np.ndarray, max_period: int) -> int | None:
    """The least ``p <= max_period`` with ``tail[j] = tail[j + p]`` for all ``j``, seen at least 3 times."""
    w = tail.size
    for p in range(1, min(max_period, w // 3) + 1):
        if np.array_equal(tail[p:], tail[:-p]):
            return p
    return None


def _label(pattern: tuple[int, ...]) -> str:
    return ",".join(str(k) for k in pattern)


@dataclass(frozen=True)
class Cycle:
    """A periodic orbit of the direction map ``F``: an equilibrium sampling interval sequence.

    Attributes
    ----------
    pattern : tuple of int
        The inter-event times of one period, primitive and in least rotation
        (the ESIS).
    direction : ndarray, shape (n,)
        The cycle's direction ``v`` at the start of ``pattern``: the
        eigenvector of ``Pi = M_{k_p} ... M_{k_1}`` for :attr:`eigenvalue`.
    eigenvalue : float
        ``Pi v = lambda v``: the state shrinks by ``|lambda|`` per period; a
        negative ``lambda`` means the sphere orbit visits ``-v`` (two periods
        on the sphere, one on the projective space).
    multiplier : float
        ``max_j |lambda_j| / |lambda|`` over the other eigenvalues of ``Pi``;
        below 1 the cycle attracts nearby directions (where ``tau`` is locally
        constant along the orbit), above 1 it repels.
    confirmed : bool
        The rule, run from ``v``, reproduces ``pattern`` and returns to ``v``
        (residual below the survey's tolerance).
    residual : float
        ``||F^p(v) - sign(lambda) v||`` along the rule, ``p = len(pattern)``.
    """

    pattern: tuple[int, ...]
    direction: np.ndarray
    eigenvalue: float
    multiplier: float
    confirmed: bool
    residual: float

    @property
    def label(self) -> str:
        """The pattern as text, ``"1,1,2"``."""
        return _label(self.pattern)

    @property
    def steps(self) -> int:
        """Time steps per period, ``sum(pattern)``."""
        return int(sum(self.pattern))

    @property
    def decay_per_step(self) -> float:
        """``|lambda|^(1 / steps)``: the contraction of ``||x||`` per time step along the cycle."""
        return float(abs(self.eigenvalue) ** (1.0 / self.steps))

    @property
    def mean_time(self) -> float:
        """Mean inter-event time along the cycle, ``steps / len(pattern)``."""
        return self.steps / len(self.pattern)


def _run_period(X, E, v, pattern, mu, rule) -> tuple[bool, np.ndarray]:
    """Run the rule from ``v`` through ``len(pattern)`` events: (times equal ``pattern``, last direction)."""
    d = v[None, :]
    for k in pattern:
        st = _step(X, E, d, mu, rule, 1e-300)
        if st.times[0] != k or st.reached_origin[0]:
            return False, d[0]
        d = st.next_directions
    return True, d[0]


def _cycle(X, E, pattern, near, mu, rule, tol) -> Cycle:
    """The cycle of ``pattern``: a real eigenvector of ``Pi`` on which the rule repeats ``pattern``.

    Among the real eigenvectors that the rule confirms, the one with the
    smallest multiplier (the attracting one, if any); without a confirmed one,
    the eigenvector nearest to ``near`` (unconfirmed); with complex
    eigenvalues only, no cycle direction (NaN eigenvalue and multiplier).
    """
    n = near.size
    Pi = np.eye(n)
    for k in pattern:
        Pi = X[k - 1] @ Pi
    lam, V = np.linalg.eig(Pi)
    real = np.flatnonzero(np.abs(lam.imag) <= 1e-12 * np.maximum(1.0, np.abs(lam)))
    if real.size == 0:
        return Cycle(tuple(pattern), near.copy(), float("nan"), float("nan"), False, float("nan"))
    found = []
    for i in real:
        v = np.real(V[:, i])
        v = v / np.linalg.norm(v)
        if v @ near < 0:
            v = -v
        others = np.delete(np.abs(lam), i)
        if not others.size:
            mult = 0.0
        elif lam[i] == 0:
            mult = float("inf")   # v is mapped to the origin: not a cycle of F
        else:
            mult = float(others.max() / abs(lam[i]))
        ok, d = _run_period(X, E, v, pattern, mu, rule)
        res = float(np.linalg.norm(d - np.sign(lam[i].real) * v)) if ok else float("inf")
        found.append(Cycle(tuple(pattern), v, float(lam[i].real), mult, bool(ok and res <= tol), res))
    confirmed = [c for c in found if c.confirmed]
    if confirmed:
        return min(confirmed, key=lambda c: c.multiplier)
    return max(found, key=lambda c: abs(c.direction @ near))


@dataclass(frozen=True)
class PatternSurvey:
    """Periodic patterns of the inter-event sequences from a set of start directions, and their basins.

    Attributes
    ----------
    sequences : EventSequences
        The sequences the survey is made of.
    labels : tuple of str
        Per start direction: the pattern its sequence settles on (``"1,2"``),
        or ``"no cycle"`` (no period up to ``max_period`` in the last
        ``window`` events), ``"repeats, not converged"`` (the window repeats a
        pattern while the direction has not converged to its cycle),
        ``"no event"``, ``"origin reached"``.
    cycles : tuple of Cycle
        One per pattern in ``labels``, computed from a real eigenvector of
        its cycle matrix (see :func:`survey_patterns`).
    cycle_gap : ndarray, shape (N,)
        Distance of each sequence's direction, at the start of its last full
        pattern, from ``+-v`` of its cycle (NaN without a cycle): small when
        the direction has converged to the cycle.
    window : int
        Events at the end of each sequence examined for periodicity.
    max_period : int
        Longest pattern looked for (in events).
    """

    sequences: EventSequences
    labels: tuple[str, ...]
    cycles: tuple[Cycle, ...]
    cycle_gap: np.ndarray
    window: int
    max_period: int

    @property
    def rule(self) -> str:
        return self.sequences.rule

    @property
    def directions(self) -> np.ndarray:
        """Start directions, ``(N, n)``."""
        return self.sequences.starts

    @property
    def first_times(self) -> np.ndarray:
        return self.sequences.first_times

    def basins(self) -> dict[str, float]:
        """Fraction of the start directions per label, largest first (ties by label)."""
        labels, counts = np.unique(np.array(self.labels), return_counts=True)
        order = sorted(zip(labels.tolist(), counts.tolist()), key=lambda lc: (-lc[1], lc[0]))
        return {lab: c / len(self.labels) for lab, c in order}

    def non_periodic(self) -> np.ndarray:
        """Per start direction, whether its label is one of :data:`NON_PERIODIC` (boolean ``(N,)``)."""
        return np.isin(np.array(self.labels), NON_PERIODIC)

    @property
    def non_periodic_fraction(self) -> float:
        """Fraction of the start directions whose sequence settles on no confirmed pattern
        (the labels of :data:`NON_PERIODIC`)."""
        return float(np.mean(self.non_periodic())) if self.labels else 0.0

    def cycle(self, label: str) -> Cycle:
        """The :class:`Cycle` of a pattern label."""
        for c in self.cycles:
            if c.label == label:
                return c
        raise KeyError(f"no cycle with pattern {label!r}; the patterns are {[c.label for c in self.cycles]}")

    def window_means(self) -> np.ndarray:
        """Each direction's mean inter-event time over the last ``window`` events (NaN if none)."""
        t = self.sequences.times[:, -self.window:]
        count = np.sum(t != NO_EVENT, axis=1)
        total = np.sum(t, axis=1).astype(float)
        return np.divide(total, count, out=np.full(total.shape, np.nan), where=count > 0)

    def window_decay(self) -> np.ndarray:
        """Each direction's contraction of ``||x||`` per time step over the last ``window`` events.

        ``exp(sum log g_i / sum tau_i)`` with the growth ``g_i`` of
        :attr:`EventSequences.log_growth`; NaN if the sequence stopped in the window.
        """
        t = self.sequences.times[:, -self.window:]
        lg = self.sequences.log_growth[:, -self.window:]
        ok = np.all(t != NO_EVENT, axis=1)
        out = np.full(t.shape[0], np.nan)
        out[ok] = np.exp(lg[ok].sum(axis=1) / t[ok].sum(axis=1))
        return out

    @property
    def periodic_fraction(self) -> float:
        """Fraction of start directions whose sequence settles on a pattern."""
        bad = {*NON_PERIODIC, STOPPED_NO_EVENT, STOPPED_ORIGIN}
        return float(np.mean([lab not in bad for lab in self.labels]))


def survey_patterns(A, B, K, mu: float, directions, *, rule: Rule = "event", n_events: int = 300,
                    window: int = 150, max_period: int = 50, tol: float = 1e-8, gap_tol: float = 1e-3,
                    k_max: int = 200) -> PatternSurvey:
    """Find the periodic inter-event patterns reached from each direction, their cycles and basins.

    A sequence is labelled by the least period ``p <= max_period`` of its last
    ``window`` inter-event times (seen at least three times in the window),
    as the primitive word in least rotation. For each pattern found the cycle
    direction is computed exactly, as a real eigenvector of the cycle matrix
    ``Pi`` on which the rule repeats the pattern (:class:`Cycle`). A sequence
    keeps the label only if its direction, at the start of its last period,
    lies within ``gap_tol`` of ``+-v`` (it has converged to the cycle), or if
    ``Pi`` has no real eigenvector (the pattern repeats while the direction
    keeps rotating); otherwise a window that merely looks periodic is labelled
    ``"repeats, not converged"`` (:data:`NOT_CONVERGED`: the times repeat, the direction
    has not reached the cycle). A window with no period at all is ``"no cycle"``.

    Parameters
    ----------
    directions : array_like, shape (N, n)
        Start vectors (normalised here); e.g. :func:`angle_directions` or
        :func:`sphere_directions`.
    n_events, window : int
        Events per sequence, and how many at the end are examined
        (``window <= n_events``; the first ``n_events - window`` are the
        transient).
    max_period : int
        Longest pattern looked for, at most ``window // 3``.
    tol : float
        Residual below which a cycle counts as confirmed.
    gap_tol : float
        Distance on the unit sphere within which a direction has converged
        to its cycle.

    Other parameters as in :func:`inter_event_step`.

    Raises
    ------
    ValueError
        For the inputs of :func:`inter_event_step`, ``window > n_events`` or
        ``max_period > window // 3``.
    """
    A, B, K, mu = _loop(A, B, K, mu)
    n_events = positive_int("n_events", n_events)
    window = positive_int("window", window)
    max_period = positive_int("max_period", max_period)
    tol = positive_scalar("tol", tol)
    gap_tol = positive_scalar("gap_tol", gap_tol)
    if window > n_events:
        raise ValueError(f"window must be at most n_events = {n_events}, got {window}")
    if max_period > window // 3:
        raise ValueError(f"max_period must be at most window // 3 = {window // 3} (a pattern must be seen "
                         f"three times in the window), got {max_period}; raise window or lower max_period")
    seq = event_sequences(A, B, K, mu, directions, n_events=n_events, rule=rule, k_max=k_max)
    X, E = _trigger_blocks(A, B, K, rule, positive_int("k_max", k_max))
    N = seq.times.shape[0]
    labels: list[str] = []
    gap = np.full(N, np.nan)
    cycles: dict[str, Cycle] = {}
    for j in range(N):
        if seq.stopped[j]:
            labels.append(seq.stopped[j])
            continue
        tail = seq.times[j, n_events - window:]
        p = _tail_period(tail, max_period)
        if p is None:
            labels.append(NO_CYCLE)
            continue
        last = tuple(int(k) for k in seq.times[j, n_events - p:])
        pattern, shift = _canonical(last)
        lab = _label(pattern)
        i0 = n_events - p + shift   # p is the least period, so the word is primitive and len(pattern) = p
        near = seq.directions[j, i0]
        if lab not in cycles:
            cycles[lab] = _cycle(X, E, pattern, near, mu, rule, tol)
        c = cycles[lab]
        if np.isnan(c.eigenvalue):
            labels.append(lab)   # no real cycle direction: the pattern repeats, the direction rotates
            continue
        gap[j] = min(np.linalg.norm(near - c.direction), np.linalg.norm(near + c.direction))
        labels.append(lab if gap[j] <= gap_tol else NOT_CONVERGED)
    used = set(labels)
    cycles = {k: c for k, c in cycles.items() if k in used}
    order = sorted(cycles.values(), key=lambda c: (len(c.pattern), c.pattern))
    return PatternSurvey(sequences=seq, labels=tuple(labels), cycles=tuple(order), cycle_gap=gap, window=window,
                         max_period=max_period)


@dataclass(frozen=True)
class PatternSweep:
    """:func:`survey_patterns` for each threshold of a sweep.

    Attributes
    ----------
    mus : ndarray
        The thresholds ``mu`` of (2.16), in the order given.
    surveys : tuple of PatternSurvey
        One per ``mu``.
    """

    mus: np.ndarray
    surveys: tuple[PatternSurvey, ...]

    @property
    def periodic_fractions(self) -> np.ndarray:
        """Fraction of directions on a periodic pattern, per ``mu``."""
        return np.array([s.periodic_fraction for s in self.surveys])

    @property
    def n_patterns(self) -> np.ndarray:
        """Number of distinct patterns found, per ``mu``."""
        return np.array([len(s.cycles) for s in self.surveys])

    def window_means(self) -> list[np.ndarray]:
        """Per ``mu``: :meth:`PatternSurvey.window_means` of its survey."""
        return [s.window_means() for s in self.surveys]


def sweep_patterns(A, B, K, mus, directions, **survey) -> PatternSweep:
    """Run :func:`survey_patterns` for every ``mu`` in ``mus`` (each ``mu > 0``), same directions.

    For a fixed gain, ``mu`` of (2.16) (corrected form) is proportional to
    ``sqrt(sigma)``, so a sweep of ``mu`` is a sweep of ``sigma`` in (0, 1)
    (and beyond it, where no guarantee is given).

    Parameters
    ----------
    mus : array_like
        Thresholds, each positive.
    **survey
        Keyword arguments of :func:`survey_patterns`.
    """
    mus = as_array("mus", mus, 1)
    for m in mus:
        positive_scalar("mus (each)", m)
    return PatternSweep(mus=mus, surveys=tuple(survey_patterns(A, B, K, float(m), directions, **survey) for m in mus))


# ----------------------------------------------------------------------------- homogeneity


@dataclass(frozen=True)
class HomogeneityCheck:
    """``tau(c x) = tau(x)`` and ``F(c x) = sign(c) F(x)`` over states and scales.

    Attributes
    ----------
    n_pairs : int
        (state, scale) pairs compared.
    n_time_mismatch : int
        Pairs whose inter-event times differ.
    max_direction_gap : float
        ``max ||F(c x) - sign(c) F(x)||``.
    max_growth_gap : float
        ``max |g(c x) - g(x)| / g(x)`` of the growth ``||x(k_{i+1})|| / ||x(k_i)||``.
    """

    n_pairs: int
    n_time_mismatch: int
    max_direction_gap: float
    max_growth_gap: float


def check_homogeneity(A, B, K, mu: float, states, scales, *, rule: Rule = "event",
                      k_max: int = 200) -> HomogeneityCheck:
    """Compare the rule from ``x`` and from ``c x`` for every state and nonzero scale ``c``.

    The loop (2.17) is linear and the rules (2.16), (2.23) are invariant
    under ``(x, e) -> (c x, c e)``, so the times must agree exactly (up to
    rounding on the rule's boundary) and the directions up to the sign of ``c``.

    Raises
    ------
    ValueError
        For a zero scale or the bad inputs of :func:`inter_event_step`.
    """
    A, B, K, mu = _loop(A, B, K, mu)
    S = _states("states", states, A.shape[0])
    c = as_array("scales", scales, 1)
    if np.any(c == 0):
        raise ValueError("scales must be nonzero: c = 0 maps every state to the origin, which has no direction")
    base = inter_event_step(A, B, K, mu, S, rule=rule, k_max=k_max)
    n_t, gap_d, gap_g = 0, 0.0, 0.0
    for ci in c:
        sc = inter_event_step(A, B, K, mu, ci * S, rule=rule, k_max=k_max)
        n_t += int(np.sum(sc.times != base.times))
        both = (sc.times == base.times) & (base.times != NO_EVENT)
        if both.any():
            d = sc.next_directions[both] - np.sign(ci) * base.next_directions[both]
            gap_d = max(gap_d, float(np.nanmax(np.linalg.norm(d, axis=1), initial=0.0)))
            gap_g = max(gap_g, float(np.max(np.abs(sc.growth[both] - base.growth[both]) / base.growth[both])))
    return HomogeneityCheck(n_pairs=int(S.shape[0] * c.size), n_time_mismatch=n_t, max_direction_gap=gap_d,
                            max_growth_gap=gap_g)


# ----------------------------------------------------------------------------- directions


def angle_directions(n_angles: int, *, offset: float = 0.5) -> np.ndarray:
    """``n_angles`` unit vectors ``(cos theta, sin theta)`` on a uniform grid of ``[0, 2 pi)``.

    ``theta_j = 2 pi (j + offset) / n_angles``; the default half-step offset
    keeps the grid off the axes. Deterministic (no seed).

    Examples
    --------
    >>> np.round(angle_directions(4, offset=0.0), 6).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
    """
    n_angles = positive_int("n_angles", n_angles)
    offset = real_scalar("offset", offset)
    th = 2 * np.pi * (np.arange(n_angles) + offset) / n_angles
    return np.round(np.column_stack([np.cos(th), np.sin(th)]), 15) + 0.0


def sphere_directions(n_directions: int, dim: int, *, seed: int) -> np.ndarray:
    """``n_directions`` unit vectors in ``R^dim``, uniform on the sphere (normalised Gaussians), seeded.

    Raises
    ------
    ValueError
        For ``n_directions < 1``, ``dim < 1`` or a negative ``seed``.
    """
    n_directions = positive_int("n_directions", n_directions)
    dim = positive_int("dim", dim)
    rng = np.random.default_rng(nonnegative_int("seed", seed))
    G = rng.normal(size=(n_directions, dim))
    return G / np.linalg.norm(G, axis=1, keepdims=True)
