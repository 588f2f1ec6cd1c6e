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

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import linalg, models, theory
from .._validation import check_choice, check_sigma
from ..analysis import Axis, ReadingsReport, explore_readings, matrix_misprints, scalar_misprints
from ..control import state_feedback
from ..ledger import Verdict, conditional
from ..simulate import ClosedLoopResult, simulate
from ..triggering import RelativeErrorTrigger

__all__ = [
    "MU_FORMULAS",
    "Hypothesis",
    "Pattern",
    "PrintedData",
    "Sweep",
    "data_misprints",
    "explore_hypothesis",
    "explore_mu",
    "explore_pattern",
    "failure_causes",
    "hypothesis_verdict",
    "mu_of",
    "pattern_of",
    "printed_data",
    "threshold_sweep",
]

# ---------------------------------------------------------------- the printed data


@dataclass(frozen=True, eq=False)
class PrintedData:
    """The data of the example (2.40)-(2.41): ``A, B, Q, R``, ``sigma`` and ``x0`` (compared by identity)."""

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    sigma: float
    x0: np.ndarray

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The plant (2.40), ``x+ = Ax + Bu``."""
        return self.A @ x + self.B @ u


def printed_data() -> PrintedData:
    """The data as printed (:func:`etmpc.models.example_2_40`)."""
    ex = models.example_2_40()
    return PrintedData(ex.A, ex.B, ex.Q, ex.R, float(ex.sigma), ex.x0)


def _common_entry(M: np.ndarray) -> float | None:
    """The value of every nonzero entry of ``M``, if they are all equal (``0.01`` for ``0.01 * ones``)."""
    nz = M[M != 0]
    return float(nz[0]) if nz.size and np.all(nz == nz[0]) else None


def _matrix_variants(M: np.ndarray, *, symmetric: bool) -> dict[str, np.ndarray]:
    """:func:`matrix_misprints` of ``M`` and, for ``c`` times a 0/1 pattern, of the pattern.

    ``R = [[0.01, 0.01], [0.01, 0.01]]`` is ``0.01`` times a matrix of ones: the
    structural misprints of the pattern (ones read for an identity) are added,
    scaled. For a weight (``symmetric``) only the symmetric part enters
    ``x'Qx``, so a misprinted off-diagonal entry is read symmetrised.
    """
    c = _common_entry(M)
    pattern = matrix_misprints(M / c, entries=False) if c is not None else {}
    variants = {"as printed": M, **{k: c * S for k, S in pattern.items() if k != "as printed"}}
    for label, V in matrix_misprints(M).items():   # the structural variants first: their label wins
        variants.setdefault(label, V)
    out: dict[str, np.ndarray] = {}
    for label, V in variants.items():
        V = np.atleast_2d(V)
        if symmetric and not np.array_equal(V, V.T):
            V, label = (V + V.T) / 2, f"{label} (symmetric part)"
        if V.shape == M.shape and not any(np.array_equal(V, W) for W in out.values()):
            out[label] = V
    return out


def data_misprints(fields=("A", "B", "Q", "R", "sigma"), data: PrintedData | None = None) -> dict[str, PrintedData]:
    """The printed data and every variant with **one** extraction error, by field.

    Generated systematically (:func:`~etmpc.analysis.matrix_misprints`,
    :func:`~etmpc.analysis.scalar_misprints`): each entry of ``A``, ``B``,
    ``Q``, ``R`` (and ``x0``) and ``sigma`` with a lost or gained sign, a lost
    or doubled digit, a moved decimal point or transposed digits; a transposed
    matrix; ``Q = 0.001 I`` and ``R = 0.01 * ones`` with the identity and the
    matrix of ones exchanged. The first entry is ``"as printed"``.

    Examples
    --------
    >>> v = data_misprints()
    >>> list(v)[0], v["R: ones read as identity"].R.tolist()
    ('as printed', [[0.01, 0.0], [0.0, 0.01]])
    """
    data = data if data is not None else printed_data()
    out = {"as printed": data}
    for name in fields:
        check_choice("field", name, ("A", "B", "Q", "R", "sigma", "x0"))
        value = getattr(data, name)
        if name == "sigma":
            variants = {k: v for k, v in scalar_misprints(f"{value:g}").items()}
        elif name == "x0":
            variants = {k: v.ravel() for k, v in matrix_misprints(value).items() if k != "transposed"}
        else:
            variants = _matrix_variants(value, symmetric=name in ("Q", "R"))
        for label, v in variants.items():
            if label != "as printed":
                out[f"{name}: {label}"] = dataclasses.replace(data, **{name: v})
    return out


# ---------------------------------------------------------------- the loop of one reading


@dataclass(frozen=True, eq=False)
class _Loop:
    """The LQR loop of one data reading (``u = Kx``, ``K = sign * K_LQR``)."""

    data: PrintedData
    K: np.ndarray
    P: np.ndarray
    Q_tilde: np.ndarray

    @property
    def Acl(self) -> np.ndarray:
        return self.data.A + self.data.B @ self.K


class _Loops:
    """The loops of the data readings, solved once each (a failure is kept and raised again)."""

    def __init__(self, data: dict[str, PrintedData]):
        self.data = data
        self._cache: dict[tuple, Any] = {}

    def _cached(self, key: tuple, make: Callable[[], Any]) -> Any:
        if key not in self._cache:
            try:
                self._cache[key] = make()
            except Exception as exc:  # noqa: BLE001 - a failed reading is reported, not dropped
                self._cache[key] = exc
        value = self._cache[key]
        if isinstance(value, Exception):
            raise value
        return value

    def loop(self, label: str, sign: int = 1) -> _Loop:
        def make():
            d = self.data[label]
            lqr = linalg.dlqr(d.A, d.B, d.Q, d.R)
            K = sign * lqr.K
            Acl = d.A + d.B @ K
            return _Loop(d, K, lqr.P, lqr.P - Acl.T @ lqr.P @ Acl)      # (2.42)
        return self._cached(("loop", label, sign), make)

    def lyapunov_P(self, label: str, sign: int) -> np.ndarray:
        """``P`` of (2.14), ``(A+BK)'P(A+BK) - P = -Q``, with the LQR weight ``Q``."""
        lp = self.loop(label, sign)
        return self._cached(("lyap", label, sign), lambda: linalg.dlyap(lp.Acl, lp.data.Q))


# ---------------------------------------------------------------- mu (2.16)


def _x0(M: float, N: float, lam: float, c4: float = 4.0, c2: float = 2.0) -> float:
    """``c4 ||(A+BK)'PBK||^2 / lambda^2 + c2 ||K'B'PBK|| / lambda``, the bracket of (2.16) without sigma."""
    if not lam > 0:
        raise ValueError(f"lambda_min = {lam:.3g} is not positive: (2.16) is undefined")
    return c4 * M**2 / lam**2 + c2 * N / lam


#: The formula variants of (2.16), each ``f(M, N, lambda, sigma)``; the first is the printed one.
#: ``M = ||(A+BK)'PBK||``, ``N = ||K'B'PBK||``.
MU_FORMULAS: dict[str, Callable[[float, float, float, float], float]] = {
    "(2.16) as printed, exponent -1": lambda M, N, lam, s: s / _x0(M, N, lam),
    "with the square root of (2.8)": lambda M, N, lam, s: np.sqrt(s / _x0(M, N, lam)),
    "sigma multiplying, not dividing": lambda M, N, lam, s: 1 / (s * _x0(M, N, lam)),
    "sigma multiplying, with the root": lambda M, N, lam, s: 1 / np.sqrt(s * _x0(M, N, lam)),
    "sigma outside the root": lambda M, N, lam, s: s / np.sqrt(_x0(M, N, lam)),
    "alpha without its 1/2 (factors 2, 1)": lambda M, N, lam, s: s / _x0(M, N, lam, 2.0, 1.0),
    "alpha without its 1/2, with the root": lambda M, N, lam, s: np.sqrt(s / _x0(M, N, lam, 2.0, 1.0)),
}

_NORMS = {"2 (induced)": 2, "Frobenius": "fro", "1": 1, "inf": np.inf}
_LAMBDAS = {"of Q~ (2.42)": "Q~", "of the LQR weight Q": "Q"}
_PS = {"DARE (below (2.41))": "dare", "Lyapunov (2.14) with the LQR weight Q": "lyap"}
_SIGNS = {"u = Kx, K = -(R+B'PB)^-1 B'PA": 1, "flipped (the u = -Kx gain)": -1}


def _mu(loops: _Loops, data: str, formula: str = "(2.16) as printed, exponent -1", norm: Any = 2,
        lam: str = "Q~", P: str = "dare", sign: int = 1) -> float:
    lp = loops.loop(data, sign)
    PP = lp.P if P == "dare" else loops.lyapunov_P(data, sign)
    lam_value = float(np.linalg.eigvalsh(lp.Q_tilde if lam == "Q~" else lp.data.Q).min())
    BK = lp.data.B @ lp.K
    M = float(np.linalg.norm(lp.Acl.T @ PP @ BK, norm))
    N = float(np.linalg.norm(BK.T @ PP @ BK, norm))
    value = float(MU_FORMULAS[formula](M, N, lam_value, check_sigma(lp.data.sigma)))
    if not np.isfinite(value):
        raise FloatingPointError(f"mu is {value}")
    return value


def mu_of(data: PrintedData | None = None, formula: str = "(2.16) as printed, exponent -1") -> float:
    """``mu`` of one formula variant for the data (DARE ``P``, ``lambda_min(Q~)``, 2-norm)."""
    check_choice("formula", formula, tuple(MU_FORMULAS))
    return _mu(_Loops({"d": data if data is not None else printed_data()}), "d", formula)


def explore_mu(printed: Any, *, data: dict[str, PrintedData] | None = None) -> ReadingsReport:
    """Readings of ``mu = 0.2934``: data (one misprint) x formula x norm x lambda_min x P x gain sign.

    The literal reading: the printed data, (2.16) as printed, the induced 2-norm,
    ``lambda_min(Q~)`` of (2.42), the DARE ``P`` (the text uses it in
    ``V = x'Px``) and the printed gain sign. A reading whose loop cannot be
    formed (no stabilising DARE solution, ``Q`` indefinite, ``sigma`` outside
    (0, 1), ``lambda_min <= 0``) is counted as failed.
    """
    data = data if data is not None else data_misprints()
    loops = _Loops(data)
    axes = (Axis("data", {k: k for k in data}),
            Axis("formula", {k: k for k in MU_FORMULAS}),
            Axis("norm", _NORMS), Axis("lambda_min", _LAMBDAS), Axis("P", _PS), Axis("sign", _SIGNS))

    def evaluate(data, formula, norm, lambda_min, P, sign):
        return _mu(loops, data, formula, norm, lambda_min, P, sign)

    return explore_readings(evaluate, axes, printed, claim="mu of (2.16) for (2.40), sigma = 0.98")


# ---------------------------------------------------------------- the inter-event pattern (Fig. 2-1)


@dataclass(frozen=True)
class Pattern:
    """The inter-event times of a run and whether it diverged.

    Attributes
    ----------
    gaps : tuple of int
        The complete inter-event times ``k_{i+1} - k_i`` (the interval after the
        last update is cut by the end of the run and not counted).
    diverged : bool
        ``||x(T)|| > ||x(0)||``: the state grew over the run.
    """

    gaps: tuple
    diverged: bool

    def every(self, n: int) -> bool:
        """Whether the run is sampled periodically every ``n`` steps: two or more complete gaps, all ``n``, no divergence."""
        return not self.diverged and len(self.gaps) >= 2 and all(g == n for g in self.gaps)

    def __str__(self) -> str:
        if not self.gaps:
            text = "no update after k = 0"
        elif len(set(self.gaps)) == 1:
            text = f"every {self.gaps[0]} ({len(self.gaps)} gaps)"
        else:
            head = ",".join(str(g) for g in self.gaps[:6])
            text = f"{head}{',...' if len(self.gaps) > 6 else ''}"
        return text + (", diverges" if self.diverged else "")


def pattern_of(run: ClosedLoopResult) -> Pattern:
    """The :class:`Pattern` of a closed-loop run."""
    grew = float(np.linalg.norm(run.x[-1])) > float(np.linalg.norm(run.x[0]))
    return Pattern(tuple(int(g) for g in run.inter_event_times), bool(grew))


def _held_run(lp: _Loop, mu: float, steps: int) -> ClosedLoopResult:
    """The event-triggered loop (2.5), (2.16): ``u = Kx(k_i)`` held until ``||e|| <= mu ||x||`` fails."""
    return simulate(lp.data.step, state_feedback(lp.K), RelativeErrorTrigger(mu), lp.data.x0, steps)


def _mu_axis(mu_printed: float) -> Axis:
    """``mu`` of a reading: the printed value (literal) or (2.16) computed for the reading's data."""
    return Axis("mu", {f"printed {float(mu_printed):g}": float(mu_printed),
                       "(2.16) as printed, computed": "(2.16) as printed, exponent -1",
                       "with the square root of (2.8)": "with the square root of (2.8)"})


def _mu_reading(loops: _Loops, data: str, source: float | str) -> float:
    return float(source) if not isinstance(source, str) else _mu(loops, data, source)


def explore_pattern(mu_printed: float, printed: str = "every three steps", *, steps: int = 30,
                    data: dict[str, PrintedData] | None = None, p_single: float = 0.1) -> ReadingsReport:
    """Readings of "sampled periodically, every three steps": data x mu x trigger x periodic.

    The value of a reading is the :class:`Pattern` of the event-triggered run
    from ``x0`` over ``steps`` steps; it matches when :meth:`Pattern.every` ``(3)``.
    ``mu`` is ``mu_printed`` (literal), or (2.16) computed as printed or with the
    square root, for the reading's data; the trigger is ``||e|| <= mu ||x||``
    (2.16) or ``||e||^2 <= mu ||x||^2`` (``mu`` read as the squared threshold of
    (2.39)); "periodic" is judged on every gap (literal) or after a first,
    transient one. ``p_single``: the chance that one distinct pattern matches
    (the notebook says why it takes 0.1).
    """
    data = data if data is not None else data_misprints(("A", "B", "Q", "R", "sigma", "x0"))
    loops = _Loops(data)
    axes = (Axis("data", {k: k for k in data}), _mu_axis(mu_printed),
            Axis("trigger", {"||e|| <= mu ||x|| (2.16)": 1.0, "||e||^2 <= mu ||x||^2": 0.5}),
            Axis("periodic", {"from k = 0 (every gap)": 0, "after the first gap (a transient)": 1}))

    def evaluate(data, mu, trigger, periodic):
        p = pattern_of(_held_run(loops.loop(data), _mu_reading(loops, data, mu) ** trigger, steps))
        return dataclasses.replace(p, gaps=p.gaps[periodic:])

    def distance(p: Pattern) -> float:
        if p.diverged or not p.gaps:
            return 2.0
        return float(np.mean([abs(g - 3) for g in p.gaps]) / 3)

    return explore_readings(evaluate, axes, printed, claim="inter-event pattern of Fig. 2-1",
                            matches=lambda p: p.every(3), distance=distance, p_single=p_single)


# ---------------------------------------------------------------- Propositions 1 and 2


@dataclass(frozen=True, repr=False)
class Hypothesis:
    """The hypothesis ``k* > 1`` for all ``k_i``: met iff ``sup_x(k_i) ||e(k_i+1)|| / ||x(k_i+1)|| <= mu``."""

    mu: float
    sup_ratio: float

    @property
    def met(self) -> bool:
        return bool(self.sup_ratio <= self.mu)

    def __str__(self) -> str:
        return f"sup {self.sup_ratio:.3g} {'<=' if self.met else '>'} mu {self.mu:.4g}"

    def __repr__(self) -> str:
        # the outcome is yes or no: readings count as distinct by it (the chance estimate)
        return f"Hypothesis(met={self.met})"


def explore_hypothesis(mu_printed: float, which: str = "event", *, data: dict[str, PrintedData] | None = None,
                       p_single: float = 0.5) -> ReadingsReport:
    """Readings of the hypothesis of Proposition 1 (``"event"``) or 2 (``"self"``): data x mu.

    ``"event"``: ``k* > 1`` of (2.21) for all ``k_i``, from the one-step closed
    forms (:func:`etmpc.theory.first_step_error_ratio_range`). ``"self"``:
    ``k** > 1`` of (2.24) for all ``k_i``, from ``C`` of (2.22)
    (:func:`etmpc.theory.self_trigger_first_step_range`). ``mu`` as in
    :func:`explore_pattern`. ``p_single = 0.5``: a yes/no outcome with no prior
    either way (readings are distinct by the outcome, so chance is at most 1:
    a hit of this explorer is never evidence by itself).
    """
    check_choice("which", which, ("event", "self"))
    data = data if data is not None else data_misprints()
    loops = _Loops(data)
    axes = (Axis("data", {k: k for k in data}), _mu_axis(mu_printed))

    def evaluate(data, mu):
        lp = loops.loop(data)
        if which == "event":
            _, hi = theory.first_step_error_ratio_range(lp.data.A, lp.data.B, lp.K)
        else:
            _, hi = theory.self_trigger_first_step_range(theory.self_trigger_matrix(lp.data.A, lp.data.B, lp.K))
        return Hypothesis(_mu_reading(loops, data, mu), hi)

    name = "k* > 1 (2.21)" if which == "event" else "k** > 1 (2.24)"
    return explore_readings(evaluate, axes, f"{name} for all k_i", claim=f"hypothesis of Proposition "
                            f"{1 if which == 'event' else 2}", matches=lambda h: h.met,
                            distance=lambda h: 0.0 if h.met else float(min(h.sup_ratio / h.mu, 1e300)),
                            p_single=p_single)


def hypothesis_verdict(report: ReadingsReport, evidence: str, conclusion_holds: bool | None = None) -> Verdict:
    """The verdict of a conditional proposition from the readings of its hypothesis.

    If the literal reading meets the hypothesis, the conclusion is judged
    (:func:`etmpc.ledger.conditional`); otherwise the status is
    ``hypothesis-not-met``, and the evidence says whether any other reading
    meets it. The readings summary is attached either way.
    """
    rv = report.verdict()
    if report.literal.hit:
        return dataclasses.replace(conditional(True, conclusion_holds, evidence), reading=rv.reading)
    others = (f"No reading meets it ({report.summary()})." if not report.hits else
              f"Only non-literal readings meet it, best '{rv.reading['best']}' ({report.summary()}).")
    return dataclasses.replace(conditional(False, None, f"{evidence} {others}"), reading=rv.reading)


def failure_causes(report: ReadingsReport, top: int = 4) -> list[tuple[str, int]]:
    """The ``top`` commonest causes of the failed readings, numbers in the messages replaced by ``#``.

    Examples
    --------
    >>> rep = explore_readings(lambda x: 1 / x if x else 1 / 0, [Axis("x", {"a": 1.0, "b": 0.0})], "1.0")
    >>> failure_causes(rep)
    [('ZeroDivisionError: division by zero', 1)]
    """
    counts = Counter(re.sub(r"-?\d[\d.e+-]*", "#", r.error)[:80] for r in report.failed)
    return counts.most_common(top)


# ---------------------------------------------------------------- the threshold sweep


@dataclass(frozen=True, eq=False)
class Sweep:
    """The event-triggered loop for a range of thresholds.

    Attributes
    ----------
    mus : ndarray
    mean_inter_event : ndarray
        ``steps / updates`` (a run that never updates again counts one update).
    diverged : ndarray of bool
        ``||x(T)|| > ||x(0)||``: such a run's long "inter-event time" is the
        loop running open with a held input, not a saving.
    final_norms : ndarray
    """

    mus: np.ndarray
    mean_inter_event: np.ndarray
    diverged: np.ndarray
    final_norms: np.ndarray

    @property
    def converging_mean(self) -> np.ndarray:
        """:attr:`mean_inter_event` with ``nan`` where the run diverged (a gap in the curve)."""
        return np.where(self.diverged, np.nan, self.mean_inter_event)

    def first_mu_reaching(self, mean: float) -> float | None:
        """The smallest ``mu`` of a converging run whose mean inter-event time is at least ``mean``."""
        ok = ~self.diverged & (self.mean_inter_event >= mean)
        return float(self.mus[ok][0]) if ok.any() else None


def threshold_sweep(mus, *, steps: int = 60, data: PrintedData | None = None) -> Sweep:
    """Run the LQR loop of (2.40) with the event trigger ``||e|| <= mu ||x||`` for each ``mu``."""
    lp = _Loops({"d": data if data is not None else printed_data()}).loop("d")
    mus = np.asarray(mus, dtype=float)
    runs = [_held_run(lp, float(m), steps) for m in mus]
    pats = [pattern_of(r) for r in runs]
    return Sweep(mus, np.array([steps / r.n_evaluations for r in runs]), np.array([p.diverged for p in pats]),
                 np.array([float(np.linalg.norm(r.x[-1])) for r in runs]))
