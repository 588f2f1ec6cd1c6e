"""Sampled estimates of the constants of Theorem 2 (Section 2.5) from an MPC.

The constants of (2.36)-(2.38) are properties of the MPC value function
``V_N^*`` and the receding-horizon law ``kappa_N``, which are piecewise
quadratic and piecewise affine but whose partition is not computed here. They
are *estimated* by sampling states in a box: every value returned is the
extreme over the samples, so it is an **estimate**, not a bound:

* ``C_q`` (2.36), the decrease rate: the sampled minimum of
  ``(V(x) - V(Ax + B kappa(x))) / ||x||^2`` (the true infimum is <= it);
* ``L~`` (2.37): the sampled maximum of ``||grad V(x)|| / ||x||`` (the true
  supremum is >= it; the gradient comes from the multiplier of ``x_0 = x``);
* ``C_A`` (below (2.38)): the sampled maximum of ``||Ax + B kappa(x)|| / ||x||``;
* ``C_B`` (below (2.38)): ``(sampled max of ||B(kappa(x') - kappa(x))|| / ||x' - x||)^2``,
  the square of the gain from ``e`` to the input perturbation, which is how
  ``C_B`` enters the proof (the thesis writes ``C_B = ||B kappa_N(x)||^2``, a
  function of ``x``, not a constant).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._validation import positive_int, positive_scalar

if TYPE_CHECKING:  # any controller with solve(x) -> Solution (gradient, cost) will do
    from ..control.linear import LinearMPC

__all__ = ["MPCISSConstants", "estimate_mpc_iss_constants"]


@dataclass(frozen=True)
class MPCISSConstants:
    """Sampled estimates of ``C_q``, ``L~``, ``C_A``, ``C_B`` (see module docstring).

    Attributes
    ----------
    C_q, L_tilde, C_A, C_B : float
    n_samples : int
        States sampled.
    radius : float
        Half-width of the sampled box.
    """

    C_q: float
    L_tilde: float
    C_A: float
    C_B: float
    n_samples: int
    radius: float


def estimate_mpc_iss_constants(mpc: LinearMPC, *, radius: float, n_samples: int = 200,
                               seed: int = 0, pair_scale: float = 0.1) -> MPCISSConstants:
    """Estimate the constants of Theorem 2 by sampling ``n_samples`` states in a box.

    Parameters
    ----------
    mpc : LinearMPC
    radius : float
        States are drawn uniformly in ``[-radius, radius]^n``.
    n_samples : int
    seed : int
        Seed of the sampler (deterministic).
    pair_scale : float
        For ``C_B``, each sample ``x`` is paired with ``x + d``, ``d`` uniform in
        ``[-pair_scale radius, pair_scale radius]^n``.
    """
    radius, pair_scale = positive_scalar("radius", radius), positive_scalar("pair_scale", pair_scale)
    n_samples = positive_int("n_samples", n_samples)
    rng = np.random.default_rng(seed)
    n = mpc.n
    X = rng.uniform(-radius, radius, size=(n_samples, n))
    D = rng.uniform(-pair_scale * radius, pair_scale * radius, size=(n_samples, n))
    cq, lt, ca, cb = np.inf, 0.0, 0.0, 0.0
    for x, d in zip(X, D):
        nx2 = float(x @ x)
        sol = mpc.solve(x)
        u0 = sol.inputs[0]
        y = mpc.A @ x + mpc.B @ u0
        v_next = mpc.solve(y).cost
        cq = min(cq, (sol.cost - v_next) / nx2)
        lt = max(lt, float(np.linalg.norm(sol.gradient)) / np.sqrt(nx2))
        ca = max(ca, float(np.linalg.norm(y)) / np.sqrt(nx2))
        u1 = mpc.feedback(x + d)
        cb = max(cb, float(np.linalg.norm(mpc.B @ (u1 - u0))) / float(np.linalg.norm(d)))
    return MPCISSConstants(C_q=float(cq), L_tilde=float(lt), C_A=float(ca), C_B=float(cb**2),
                           n_samples=n_samples, radius=float(radius))
