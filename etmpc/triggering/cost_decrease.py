"""The event rule of Chapter 3, (3.29a)-(3.29b) with (3.11), and its decentralized
(3.36) and PWA (3.43) instances.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validation import as_vector, check_callable, check_choice, check_sigma, positive_int
from ..theory.ch03 import PWATriggerConstants
from .base import not_nan

__all__ = ["CostDecreaseTrigger", "pwa_trigger"]


@dataclass(frozen=True)
class CostDecreaseTrigger:
    """The event rule of Chapter 3, (3.29a)-(3.29b), with the feasibility bound (3.11).

    After an update at ``k_i = k - 1`` the plan (the optimal sequence) runs open
    loop. At ``k_i + j`` (``j = m + 1``) with ``e_j = ||x_{k_i+j} - x^(k_i+j | k_i)||``
    (3.4) the rule is violated, and a new OCP is solved, when any of

    * (3.29a) ``L_{Z_m} e_j <= sigma sum_{l=0}^{m} Lbar(||z_l||)``,
    * (3.29b) ``L_{Z_m} e_j - sigma Lbar(||z_{l*}||) <= L_{Z_{m-1}} e_{j-1}`` (for ``m >= 1``),
    * (3.11) ``e_j <= (alpha - alpha_v) / (L_V L_f^{(N-1)-m})`` (if ``feasibility`` is given)

    fails. Which states ``z_l`` enter the sums: the proof of Lemma 3 ((3.17),
    (3.22)) removes the stage costs of ``J*_N(k_i)`` at the *predicted* states
    ``x^(k_i+l | k_i)`` (only ``l = 0`` is measured), so ``states="predicted"``
    (default) takes ``z_l = x^(k_i+l | k_i)`` from the plan; (3.15) and (3.29a)
    as printed use the measured ``x_{k_i+l}`` (``states="measured"``).
    In (3.29b), ``l* = m`` is the index for which (3.29b) says "the bound
    ``L_Z e - sigma sum Lbar`` at ``m`` is below the one at ``m - 1``" (the sum
    gains the term ``l = m`` from ``m - 1`` to ``m``); with ``sigma < 1`` that is
    sufficient for the bound (3.15) itself to decrease. (3.29b) as printed uses
    ``l* = m - 1`` (``form="printed"``).

    ``check`` keeps ``e_{j-1}`` (and, with ``states="measured"``, the measured
    norms) in the interval's ``state``: it is called once per ``j``, in order, as
    the loops of :mod:`etmpc.simulate` do. ``tau`` is not used: the rule is in steps.

    The longest interval. Section 3.2 states that the inter-event time
    ``delta_i = t_{i+1} - t_i`` satisfies ``1 <= delta_i <= N - 1``: of the ``N``
    optimal inputs at most ``N - 1`` are applied before the next OCP. (The
    analysis of Section 3.3, (3.7)-(3.11) and Lemma 3, is written for
    ``m = 0..N-1``, i.e. for a re-solve up to ``k_i + N``, where the shifted
    sequence (3.7) is ``h`` alone; it covers ``delta_i = N`` as well, but the
    scheme as stated stops at ``N - 1``.) With ``max_interval=None`` (default)
    the rule itself never forces an update inside the plan: the loops of
    :mod:`etmpc.simulate` re-solve when the plan's ``N`` inputs run out, so
    ``delta_i <= N``, and ``check`` reports a violation for ``m >= len(L_Z)``.
    ``max_interval=d`` reports a violation at ``j = d`` whatever the conditions,
    so ``delta_i <= d``; ``max_interval=N - 1`` (``len(L_Z) - 1``) is the
    thesis's ``delta_i <= N - 1``. The threshold logged at that step is still
    the rule's.

    Every constant is checked at construction: ``L_Z`` finite and positive,
    ``feasibility`` finite and ``>= 0`` (a NaN would make a comparison always
    False and the rule silently never fire), ``sigma`` a real number in (0, 1),
    ``stage_lower`` callable.

    Parameters
    ----------
    L_Z : sequence of float
        ``L_{Z_m}`` for ``m = 0..N-1`` (:func:`etmpc.theory.L_Z`; for PWA systems
        ``L_j^{linear}`` of (3.43)).
    stage_lower : callable
        ``Lbar(r)``, the class-K_inf lower bound of the stage cost (Assumption 2);
        ``q r`` for the norm costs of (3.43).
    sigma : float
        In (0, 1).
    feasibility : sequence of float, optional
        The bound (3.11) for ``m = 0..N-1`` (:func:`etmpc.theory.feasibility_error_bound`).
    form : {"corrected", "printed"}
        Index in (3.29b), see above.
    states : {"predicted", "measured"}
        The states in the sums, see above.
    name : str
    max_interval : int, optional
        ``>= 1``: force an update at ``j = max_interval`` (``delta_i <= max_interval``);
        ``N - 1`` as in Section 3.2, see above. ``None``: only the plan's length limits ``delta_i``.
    """

    L_Z: tuple
    stage_lower: Callable[[float], float]
    sigma: float
    feasibility: tuple | None = None
    form: str = "corrected"
    states: str = "predicted"
    name: str = "event-triggered (3.29)"
    max_interval: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", check_sigma(self.sigma))
        L_Z = _constants("L_Z", self.L_Z, "the L_{Z_m} of (3.29), m = 0..N-1 (etmpc.theory.L_Z)")
        if np.any(L_Z <= 0):
            raise ValueError(f"L_Z must be positive (Lipschitz constants of (3.29)), got {L_Z.tolist()}")
        object.__setattr__(self, "L_Z", tuple(float(v) for v in L_Z))
        check_callable("stage_lower", self.stage_lower)
        if self.feasibility is not None:
            feas = _constants("feasibility", self.feasibility, "the bounds (3.11) for m = 0..N-1")
            if feas.size != len(self.L_Z):
                raise ValueError(f"feasibility needs {len(self.L_Z)} entries (m = 0..N-1), got {feas.size}")
            if np.any(feas < 0):
                raise ValueError(f"feasibility bounds (3.11) must be >= 0, got {feas.tolist()}")
            object.__setattr__(self, "feasibility", tuple(float(v) for v in feas))
        check_choice("form", self.form, ("corrected", "printed"))
        check_choice("states", self.states, ("predicted", "measured"))
        if self.max_interval is not None:
            object.__setattr__(self, "max_interval", positive_int("max_interval", self.max_interval))

    def update(self, x_i: np.ndarray, plan: Any) -> dict:
        # per-interval memory: ||z_l|| (measured states appended as they come, or the
        # plan's predicted states) and the last error
        if self.states == "predicted":
            ref = np.asarray(plan.reference, dtype=float)
            return {"norms": [float(v) for v in np.linalg.norm(ref, axis=1)], "e_prev": None, "fixed": True}
        return {"norms": [float(np.linalg.norm(x_i))], "e_prev": None, "fixed": False}

    def check(self, state: dict, j: int, x: np.ndarray, e: np.ndarray, tau: float) -> tuple[bool, float]:
        m = j - 1
        if m >= len(self.L_Z):
            return True, float("nan")
        en = not_nan(self, "||e||", np.linalg.norm(e), j)
        norms = state["norms"]
        budget = self.sigma * sum(not_nan(self, "stage_lower(||z||)", self.stage_lower(r), j) for r in norms[: m + 1])
        threshold = budget / self.L_Z[m]
        violated = self.L_Z[m] * en > budget
        if m >= 1 and state["e_prev"] is not None:
            l_star = m if self.form == "corrected" else m - 1
            lower = not_nan(self, "stage_lower(||z||)", self.stage_lower(norms[l_star]), j)
            lhs = self.L_Z[m] * en - self.sigma * lower
            violated |= lhs > self.L_Z[m - 1] * state["e_prev"]
        if self.feasibility is not None:
            violated |= en > self.feasibility[m]
            threshold = min(threshold, self.feasibility[m])
        state["e_prev"] = en
        if not state["fixed"]:
            norms.append(float(np.linalg.norm(x)))
        if self.max_interval is not None:
            violated |= j >= self.max_interval
        return bool(violated), float(threshold)


def _constants(name: str, value, what: str) -> np.ndarray:
    """A non-empty finite 1-D float array of constants (``TypeError``/``ValueError`` naming ``name``)."""
    if isinstance(value, (str, bytes)) or np.ndim(value) == 0:
        raise TypeError(f"{name} must be a sequence of numbers, {what}; got {value!r}")
    if np.ndim(value) != 1:
        raise ValueError(f"{name} must be one-dimensional, {what}; got shape {np.shape(value)}")
    return as_vector(name, value)


def pwa_trigger(constants: PWATriggerConstants, sigma: float, **kwargs) -> CostDecreaseTrigger:
    """The PWA rule (3.43) as a :class:`CostDecreaseTrigger` (``L_Z = L_linear``, ``Lbar(r) = q r``).

    Parameters
    ----------
    constants : PWATriggerConstants
        From :func:`etmpc.theory.pwa_trigger_constants`.
    sigma : float
        In (0, 1).
    **kwargs
        Passed on to :class:`CostDecreaseTrigger` (``feasibility``, ``form``,
        ``states``, ``name``, ``max_interval``).
    """
    if not isinstance(constants, PWATriggerConstants):
        raise TypeError(f"constants must be a PWATriggerConstants, got {type(constants).__name__}")
    q = constants.q
    return CostDecreaseTrigger(L_Z=tuple(constants.L_linear), stage_lower=lambda r: q * r, sigma=sigma,
                               **{"name": "event-triggered PWA (3.43)", **kwargs})
