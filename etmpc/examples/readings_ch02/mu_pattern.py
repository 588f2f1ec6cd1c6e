"""Readings of mu = 0.2934 (2.16) and of the inter-event pattern "every three steps" (Fig. 2-1).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import check_choice, check_sigma
from ...analysis import Axis, Choice, ReadingsReport, RobustVerdict, explore_readings, robust_verdict
from ...control import state_feedback
from ...simulate import ClosedLoopResult, simulate
from ...theory.ch02 import MU_VARIANTS
from ...triggering import RelativeErrorTrigger
from ._data import PrintedData, _Loop, _Loops, data_misprints, printed_data

__all__ = ["MU_FORMULAS", "Pattern", "explore_mu", "explore_pattern", "mu_of", "pattern_choices", "pattern_of",
           "robust_pattern"]


# ---------------------------------------------------------------- mu (2.16)


#: The formula variants of (2.16) live with the formula: :data:`etmpc.theory.ch02.MU_VARIANTS`.
MU_FORMULAS = MU_VARIANTS

_NORMS = {"2 (induced)": 2, "Frobenius": "fro", "1": 1, "inf": np.inf}
#: The eigenvalue of (2.16): which matrix (``Q~`` of (2.42) or the LQR weight ``Q``)
#: and which extreme. The printed subscript is "min"; "max" is the eigenvalue
#: choice read the other way (a subscript misread, or the bound of alpha_2).
_LAMBDAS = {"min of Q~ (2.42)": ("Q~", "min"), "min of the LQR weight Q": ("Q", "min"),
            "max of Q~ (2.42)": ("Q~", "max"), "max of the LQR weight Q": ("Q", "max")}
_PS = {"DARE (below (2.41))": "dare", "Lyapunov (2.14) with the LQR weight Q": "lyap"}
_SIGNS = {"u = Kx, K = -(R+B'PB)^-1 B'PA": 1, "flipped (the u = -Kx gain)": -1}


def _mu(loops: _Loops, data: str, formula: str = "(2.16) as printed, exponent -1", norm: Any = 2,
        lam: tuple = ("Q~", "min"), P: str = "dare", sign: int = 1) -> float:
    lp = loops.loop(data, sign)
    PP = lp.P if P == "dare" else loops.lyapunov_P(data, sign)
    which, extreme = lam
    eig = np.linalg.eigvalsh(lp.Q_tilde if which == "Q~" else lp.data.Q)
    lam_value = float(eig.min() if extreme == "min" else eig.max())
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
    """Readings of ``mu = 0.2934``: data (one misprint) x formula x norm x eigenvalue x P x gain sign.

    The literal reading: the printed data, (2.16) as printed, the induced 2-norm,
    ``lambda_min(Q~)`` of (2.42), the DARE ``P`` (the text uses it in
    ``V = x'Px``) and the printed gain sign. The data axis holds one extraction
    error of one field (:func:`data_misprints`: characters and layout), so a
    reading departs from the text in at most one place of the data and in any
    number of places of the formula. A reading whose loop cannot be
    formed (no stabilising DARE solution, ``Q`` indefinite, ``sigma`` outside
    (0, 1), ``lambda_min <= 0``) is counted as failed.
    """
    data = data if data is not None else data_misprints()
    loops = _Loops(data)
    axes = (Axis("data", {k: k for k in data}),
            Axis("formula", {k: k for k in MU_FORMULAS}),
            Axis("norm", _NORMS), Axis("eigenvalue", _LAMBDAS), Axis("P", _PS), Axis("sign", _SIGNS))

    def evaluate(data, formula, norm, eigenvalue, P, sign):
        return _mu(loops, data, formula, norm, eigenvalue, P, sign)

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
        """Whether the run is sampled periodically every ``n`` steps.

        Two or more complete gaps, all ``n``, and no divergence.
        """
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




# ---------------------------------------------------------------- the pattern over the book's choices

_TRIGGERS = {"||e|| <= mu ||x|| (2.16)": 1.0, "||e||^2 <= mu ||x||^2": 0.5}
_PERIODIC = {"from k = 0 (every gap)": 0, "after the first gap (a transient)": 1}


def pattern_choices(mu_printed: float, steps: int = 30) -> tuple[Choice, ...]:
    """The values the Fig. 2-1 verdict depends on, beyond the printed data (2.40)-(2.41).

    The run length is chosen (the figure is not in the text); ``mu``, the trigger's
    form and the judgement of "periodic" are readings of the printed text (the
    same as the axes of :func:`explore_pattern`).
    """
    return (
        Choice("steps", int(steps), "chosen", tuple(n for n in (20, 30, 60, 100) if n != int(steps)),
               "the run length of Fig. 2-1 is not printed; shorter and longer runs"),
        Choice("mu", f"printed {float(mu_printed):g}", "reading",
               ("(2.16) as printed, exponent -1", "with the square root of (2.8)"),
               "the printed mu, or (2.16) computed for the data as printed or with the root of (2.8)"),
        Choice("trigger", "||e|| <= mu ||x|| (2.16)", "reading", ("||e||^2 <= mu ||x||^2",),
               "mu as the threshold of (2.16), or as the squared threshold of (2.39)"),
        Choice("periodic", "from k = 0 (every gap)", "reading", ("after the first gap (a transient)",),
               "whether a first, transient gap breaks 'periodic'"),
    )


def robust_pattern(mu_printed: float, steps: int = 30, *, n_joint: int = 8,
                   morris_trajectories: int = 3) -> RobustVerdict:
    """Whether "sampled periodically, every three steps" holds over :func:`pattern_choices`.

    The data are as printed. The loop has no random part, so one seed is run
    (the verdict is the same for any). Readings of the *data* (extraction errors)
    are not choices: :func:`explore_pattern` weighs them against chance.
    """
    loops = _Loops({"as printed": printed_data()})

    def holds(seed: int, steps: int, mu: str, trigger: str, periodic: str) -> bool:
        source = float(mu_printed) if mu.startswith("printed") else mu
        run = _held_run(loops.loop("as printed"), _mu_reading(loops, "as printed", source) ** _TRIGGERS[trigger],
                        steps)
        p = pattern_of(run)
        return dataclasses.replace(p, gaps=p.gaps[_PERIODIC[periodic]:]).every(3)

    return robust_verdict(holds, pattern_choices(mu_printed, steps), seeds=[0], n_joint=n_joint,
                          morris_trajectories=morris_trajectories, claim="every three steps (Fig. 2-1)")
