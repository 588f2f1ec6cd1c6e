"""Quadratic costs that evaluate on numpy arrays and on CasADi symbols alike.

The same cost objects define the NMPC's OCP (3.5a) and are evaluated along
simulated runs (optimal and feasible costs, Lemma 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_matrix, check_psd

__all__ = ["QuadraticStageCost", "QuadraticTerminalCost"]


def _quad(z, M: np.ndarray):
    try:
        import casadi as ca

        if isinstance(z, (ca.SX, ca.MX, ca.DM)):
            return ca.bilin(ca.DM(M), z, z)
    except ImportError:  # pragma: no cover
        pass
    z = np.asarray(z, dtype=float).reshape(-1)
    return float(z @ M @ z)


@dataclass(frozen=True)
class QuadraticStageCost:
    """``L(x, u) = x'Qx + u'Ru`` (Assumption 2 with ``Lbar(r) = lambda_min(Q) r^2``)."""

    Q: np.ndarray
    R: np.ndarray

    def __post_init__(self) -> None:
        Q = as_matrix("Q", self.Q)
        R = as_matrix("R", self.R)
        check_psd("Q", Q, definite=True)
        check_psd("R", R)
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "R", R)

    def __call__(self, x, u):
        return _quad(x, self.Q) + _quad(u, self.R)

    @property
    def lower_coefficient(self) -> float:
        """``lambda_min(Q)``: ``L(x, u) >= lambda_min(Q) ||x||^2``."""
        return float(np.linalg.eigvalsh(self.Q).min())

    def lower(self, r: float) -> float:
        """``Lbar(r) = lambda_min(Q) r^2`` of Assumption 2."""
        return self.lower_coefficient * float(r) ** 2

    def lipschitz_x(self, radius: float) -> float:
        """Lipschitz constant in ``x`` on ``||x|| <= radius``: ``2 lambda_max(Q) radius`` (exact)."""
        return float(2 * np.linalg.eigvalsh(self.Q).max() * radius)

    def lipschitz_u(self, radius: float) -> float:
        """Lipschitz constant in ``u`` on ``||u|| <= radius``: ``2 lambda_max(R) radius`` (exact)."""
        return float(2 * np.linalg.eigvalsh(self.R).max() * radius)


@dataclass(frozen=True)
class QuadraticTerminalCost:
    """``V(x) = x'Px``."""

    P: np.ndarray

    def __post_init__(self) -> None:
        P = as_matrix("P", self.P)
        check_psd("P", P, definite=True)
        object.__setattr__(self, "P", P)

    def __call__(self, x):
        return _quad(x, self.P)

    def lipschitz_on_ball(self, radius: float) -> float:
        """Lipschitz constant of ``V`` on ``{||x|| <= radius}``: ``2 lambda_max(P) radius`` (exact)."""
        if radius < 0:
            raise ValueError(f"radius must be >= 0, got {radius}")
        return float(2 * np.linalg.eigvalsh(self.P).max() * radius)

    def lipschitz_on_level_set(self, level: float) -> float:
        """Lipschitz constant of ``V`` on ``{V <= level}``: ``max ||2Px|| = 2 sqrt(level lambda_max(P))``
        (exact)."""
        if level < 0:
            raise ValueError(f"level must be >= 0, got {level}")
        return float(2 * np.sqrt(level * np.linalg.eigvalsh(self.P).max()))
