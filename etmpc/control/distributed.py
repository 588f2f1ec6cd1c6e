"""The local OCP (8.4a)-(8.4e) of one cooperating unicycle (Chapter 8), on :class:`NonlinearMPC`.

Agent ``i`` minimises, over ``u^i(k..k+N-1|k)`` with ``|v| <= v_bar``, ``|omega| <= omega_bar``,

.. math::

    \\sum_{t=0}^{N-1} \\Big[\\tilde x_t' S \\tilde x_t + u_t' R u_t
        + \\sum_{j \\in G^i} (w^j_t - x_t + d)' Q (w^j_t - x_t + d)\\Big]
        + \\tilde x_N' P \\tilde x_N, \\qquad \\tilde x = x - x^i_{des},

the costs of Section 8.5 (the thesis writes ``x'Sx`` with the desired state as
the origin). The neighbours' predictions ``w^j_t`` follow (8.6) with the
velocity of their last broadcast held: ``w^j_{t+1} = f(w^j_t, u^j)``, ``u^j``
constant, which is Lemma 11 (8.19). That is a model with a constant input, so
the OCP is :class:`NonlinearMPC` on the augmented state
``z = [x^i; w^1..w^p; u^1..u^p]`` with ``z+ = [f(x^i, u); f(w^j, u^j); u^j]``:
the neighbours' states and velocities enter as the initial state, the solver,
warm start and error handling are those of Chapter 3, and nothing is rebuilt
between solves.

``coupling="min-distance"`` is the reading in which ``d`` is a minimum distance
(Section 8.5 calls it "the minimum desired distance between the agents"): the
penalty acts only on agents closer than ``d_min`` in the plane,

.. math::

    c = \\max(0,\\, d_{\\min} - \\|p_w - p_x\\|)\\,
        \\Big[\\tfrac{p_w - p_x}{\\|p_w - p_x\\|};\\ 0\\Big],

with ``p`` the position ``(chi, y)``: the shortfall of the *distance*, along the
line joining the two agents, weighted by ``Q``. It is exactly zero whenever the
two agents are at least ``d_min`` apart, whatever their coordinates.
``d_min`` is ``min_distance``; by default the length ``||(d_1, d_2)||`` of the
printed offset's position part (``3 sqrt 2`` for ``d = [3, 3, 0]``).
``coupling="error"`` is the reading in which ``w`` and ``x`` are deviations
from the agents' own desired states, ``(w^j - w^j_{des}) - (x - x^i_{des}) + d``
(see the chapter's page). The terminal set is open in the thesis; here
``X_f = X`` with the terminal cost ``P = terminal_weight S``: no terminal
ingredients can satisfy Assumption 23 with this coupling (at ``x = x_des`` its
left side ``V(f(x_des, h)) - V(x_des) >= 0`` for any ``V >= 0`` vanishing there,
its right side ``-L - Q^i(x_des, w) < 0`` wherever the coupling is positive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Hashable, Mapping, Sequence

import casadi as ca
import numpy as np

from .._validation import as_matrix, as_vector, check_choice, check_psd, nonnegative_int, positive_int, \
    positive_scalar
from ..models.unicycle import unicycle_step
from ..theory.ch08 import lemma11_prediction
from ._casadi_options import NMPCSettings
from .base import Plan, Solution, rollout
from .nonlinear import NonlinearMPC

__all__ = ["CooperativeNMPC", "LocalSolve", "neighbour_broadcast"]

_N_X, _N_U = 3, 2


@dataclass(frozen=True)
class LocalSolve:
    """One solve of an agent's OCP (what its self-trigger reads).

    Attributes
    ----------
    k : int
        The step.
    x : (3,) ndarray
        The measured state.
    states : (N+1, 3) ndarray
        ``x^(k+t|k)``, the rollout of the optimal inputs (the plan's reference).
    inputs : (N, 2) ndarray
    neighbours : (p, 3) ndarray
        ``w^j(k|k)``: the neighbours' states at ``k`` as agent ``i`` predicts them (Lemma 11
        from their last broadcast).
    velocities : (p, 2) ndarray
        ``w_u^j``: the velocities of their last broadcast.
    sent_at : (p,) int ndarray
        When each broadcast was sent (``-1``: none yet, the initial configuration was used).
    cost : float
        ``J_N^{i*}(k)``.
    """

    k: int
    x: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    neighbours: np.ndarray
    velocities: np.ndarray
    sent_at: np.ndarray
    cost: float


def neighbour_broadcast(message: Any, dt: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(w^j(k), u^j)`` from a neighbour's :class:`~etmpc.simulate.Message`: Lemma 11 from its
    first state and input, ``k - sent_at`` steps on.

    Raises
    ------
    ValueError
        If the message's states are not 3-dimensional or its inputs not 2-dimensional
        (an agent that is not a unicycle of (8.1b): the coupling ``w - x + d`` needs equal
        dimensions).
    """
    states = np.asarray(message.states, dtype=float)
    if states.ndim != 2 or states.shape[1] != _N_X:
        raise ValueError(f"the broadcast of agent {message.sender!r} has states of shape {states.shape}; "
                         f"Chapter 8's coupling (w - x + d) needs every agent's state to have {_N_X} entries")
    if message.inputs is None or np.asarray(message.inputs).ndim != 2 or np.asarray(message.inputs).shape[1] != _N_U:
        shape = None if message.inputs is None else np.asarray(message.inputs).shape
        raise ValueError(f"the broadcast of agent {message.sender!r} has inputs of shape {shape}; "
                         f"(8.3b) needs its velocity [v, omega] ({_N_U} entries)")
    u = np.asarray(message.inputs, dtype=float)[0]
    return lemma11_prediction(states[0], u, dt, k - message.sent_at), u


class CooperativeNMPC:
    """The local NMPC of agent ``i``: the OCP (8.4a)-(8.4e) with the costs of Section 8.5.

    Parameters
    ----------
    dt : float
        Sampling period of (8.1b).
    N : int
        Horizon ``N^i`` (>= 2).
    S, R, Q : array_like
        ``3 x 3``, ``2 x 2``, ``3 x 3`` weights (``S``, ``Q`` positive semidefinite, ``R`` definite).
    d : (3,) array_like
        The offset ``d^i`` of the coupling.
    target : (3,) array_like
        ``x^i_{des}``.
    n_neighbours : int
        ``|G^i|`` (0: no coupling).
    u_bar : (2,) array_like
        ``[v_bar, omega_bar]``: the box ``|v| <= v_bar``, ``|omega| <= omega_bar`` of (8.2).
    neighbour_targets : sequence of (3,) array_like, optional
        The neighbours' desired states (needed for ``coupling="error"``).
    coupling : {"absolute", "error", "min-distance"}
        The coordinates of ``w - x + d`` (see the module docstring).
    terminal_weight : float
        ``P = terminal_weight S`` (>= 0).
    min_distance : float, optional
        ``d_min`` of ``coupling="min-distance"`` (> 0); default ``||(d_1, d_2)||``. Refused
        with the other couplings, which do not use it.
    settings : NMPCSettings, optional

    Attributes
    ----------
    mpc : NonlinearMPC
        The OCP on the augmented state.
    last : LocalSolve or None
        The latest solve.
    """

    def __init__(self, dt: float, N: int, S, R, Q, d, target, n_neighbours: int, u_bar, *,
                 neighbour_targets: Sequence | None = None, coupling: str = "absolute",
                 terminal_weight: float = 1.0, min_distance: float | None = None,
                 settings: NMPCSettings | None = None) -> None:
        self.dt = positive_scalar("dt", dt)
        self.N = positive_int("N", N)
        if self.N < 2:
            raise ValueError(f"N must be >= 2 (the trigger (8.18) is checked for m = 1..N-1), got {N}")
        self.S = as_matrix("S", S, (_N_X, _N_X))
        self.R = as_matrix("R", R, (_N_U, _N_U))
        self.Q = as_matrix("Q", Q, (_N_X, _N_X))
        check_psd("S", self.S)
        check_psd("R", self.R, definite=True)
        check_psd("Q", self.Q)
        self.d = as_vector("d", d, _N_X)
        self.target = as_vector("target", target, _N_X)
        self.p = p = nonnegative_int("n_neighbours", n_neighbours)
        self.u_bar = as_vector("u_bar", u_bar, _N_U)
        if np.any(self.u_bar <= 0):
            raise ValueError(f"u_bar = [v_bar, omega_bar] must be positive, got {self.u_bar.tolist()}")
        self.coupling = check_choice("coupling", coupling, ("absolute", "error", "min-distance"))
        if coupling == "error":
            if neighbour_targets is None or len(neighbour_targets) != p:
                raise ValueError(f"coupling='error' needs neighbour_targets, one desired state per neighbour ({p})")
            offsets = [as_vector(f"neighbour_targets[{j}]", t, _N_X) - self.target for j, t in
                       enumerate(neighbour_targets)]
        else:
            offsets = [np.zeros(_N_X)] * p
        self.terminal_weight = positive_scalar("terminal_weight", terminal_weight, allow_zero=True)
        if coupling == "min-distance":
            d_min = float(np.linalg.norm(self.d[:2])) if min_distance is None else min_distance
            self.min_distance = positive_scalar("min_distance", d_min)
        elif min_distance is not None:
            raise ValueError(f"min_distance is used only with coupling='min-distance', not {coupling!r}; "
                             "drop it or choose that coupling")
        else:
            self.min_distance = None
        f = unicycle_step(self.dt)
        self.f = f
        nz = _N_X + p * (_N_X + _N_U)
        S_, R_, Q_, d_, xd = (ca.DM(a) for a in (self.S, self.R, self.Q, self.d, self.target))

        def split(z):
            x = z[0:_N_X]
            w = [z[_N_X * (1 + j):_N_X * (2 + j)] for j in range(p)]
            wu = [z[_N_X * (1 + p) + _N_U * j:_N_X * (1 + p) + _N_U * (j + 1)] for j in range(p)]
            return x, w, wu

        def f_aug(z, u):
            x, w, wu = split(z)
            return ca.vertcat(f(x, u), *[f(w[j], wu[j]) for j in range(p)], *wu)

        def stage(z, u):
            x, w, _ = split(z)
            e = x - xd
            cost = ca.mtimes([e.T, S_, e]) + ca.mtimes([u.T, R_, u])
            for j in range(p):
                if self.coupling == "min-distance":   # the distance's shortfall below d_min
                    dp = w[j][0:2] - x[0:2]
                    dist = ca.sqrt(ca.sumsqr(dp) + 1e-12)
                    shortfall = ca.fmax(0, self.min_distance - dist)
                    c = ca.vertcat(shortfall * dp / dist, 0)
                else:
                    c = w[j] - ca.DM(offsets[j]) - x + d_
                cost += ca.mtimes([c.T, Q_, c])
            return cost

        def terminal(z):
            e = z[0:_N_X] - xd
            return self.terminal_weight * ca.mtimes([e.T, S_, e])

        zs, us = ca.SX.sym("z", nz), ca.SX.sym("u", _N_U)
        self._stage = ca.Function("stage", [zs, us], [stage(zs, us)])
        grad_w = ca.jacobian(stage(zs, us), zs)[_N_X:_N_X * (1 + p)] if p else ca.SX.zeros(1, 1)
        self._grad_w = ca.Function("grad_w", [zs, us], [grad_w])
        self.mpc = NonlinearMPC(f_aug, nz, _N_U, self.N, stage, terminal,
                                u_bounds=(-self.u_bar, self.u_bar), settings=settings)
        self.last: LocalSolve | None = None

    def step(self, x, u) -> np.ndarray:
        """The unicycle (8.1b), numerically."""
        return np.asarray(self.f(np.asarray(x, float), np.asarray(u, float)), dtype=float).reshape(-1)

    def stage_cost(self, x, u, neighbour_states: Sequence) -> float:
        """``L^i(x, u) + Q^i(x, w)`` of (8.4a) at the actual neighbour states (the closed-loop cost)."""
        z = np.concatenate([np.asarray(x, float).reshape(-1)]
                           + [np.asarray(w, float).reshape(-1) for w in neighbour_states]
                           + [np.zeros(_N_U)] * self.p)
        return float(self._stage(z, np.asarray(u, float)))

    def local_lipschitz(self, last: "LocalSolve | None" = None) -> float:
        """``max_t ||grad_w Q^i(x^(k+t|k), w^(k+t|k))||``, ``t = 0..N-1``, along a solve's predictions
        (the neighbours by Lemma 11 from their states and velocities at the solve): a local value of
        ``L_qw``, not a bound on ``X x W`` (the latest solve by default)."""
        last = self.last if last is None else last
        if last is None:
            raise RuntimeError("no solve yet: local_lipschitz reads a LocalSolve")
        if self.p == 0:
            return 0.0
        best = 0.0
        for t in range(self.N):
            w = [lemma11_prediction(last.neighbours[j], last.velocities[j], self.dt, t) for j in range(self.p)]
            z = np.concatenate([last.states[t], *w, *last.velocities])
            best = max(best, float(np.linalg.norm(np.asarray(self._grad_w(z, np.zeros(_N_U)), dtype=float))))
        return best

    def solve(self, x, neighbours: Sequence[tuple], *, k: int | None = None) -> Solution:
        """Solve (8.4a)-(8.4e) at ``x`` with the neighbours' ``(w^j(k), u^j)``, in the order of ``G^i``.

        Returns the augmented :class:`~etmpc.control.Solution` (states ``z``).
        """
        x = as_vector("x", x, _N_X)
        if len(neighbours) != self.p:
            raise ValueError(f"neighbours must hold {self.p} (state, velocity) pairs, got {len(neighbours)}")
        w = [as_vector(f"neighbours[{j}] state", s, _N_X) for j, (s, _) in enumerate(neighbours)]
        wu = [as_vector(f"neighbours[{j}] velocity", v, _N_U) for j, (_, v) in enumerate(neighbours)]
        z = np.concatenate([x, *w, *wu]) if self.p else x
        return self.mpc.solve(z, k=k)

    def controller(self, neighbour_ids: Sequence[Hashable], initial: Mapping[Hashable, Any]) -> Callable:
        """The controller of :func:`etmpc.simulate.simulate_agents`: ``controller(x, k, received) -> Plan``.

        Parameters
        ----------
        neighbour_ids : sequence
            ``G^i``, in the order of the augmented state.
        initial : mapping of id to (3,) array_like
            The neighbours' initial states, used (with zero velocity) until their first broadcast
            arrives (at ``k = 0`` no broadcast has arrived yet).
        """
        ids = tuple(neighbour_ids)
        if len(ids) != self.p:
            raise ValueError(f"neighbour_ids names {len(ids)} agents, the OCP was built for {self.p}")
        missing = [j for j in ids if j not in initial]
        if missing:
            raise ValueError(f"initial has no state for the neighbours {missing}")
        init = {j: as_vector(f"initial[{j!r}]", initial[j], _N_X) for j in ids}

        def control(x: np.ndarray, k: int, received: dict) -> Plan:
            info, sent = [], []
            for j in ids:
                msg = received.get(j)
                if msg is None:
                    info.append((init[j], np.zeros(_N_U)))
                    sent.append(-1)
                else:
                    info.append(neighbour_broadcast(msg, self.dt, k))
                    sent.append(msg.sent_at)
            sol = self.solve(x, info, k=k)
            states = rollout(self.step, x, sol.inputs)
            self.last = LocalSolve(k=k, x=np.array(x, float), states=states, inputs=sol.inputs,
                                   neighbours=np.array([s for s, _ in info]).reshape(self.p, _N_X),
                                   velocities=np.array([v for _, v in info]).reshape(self.p, _N_U),
                                   sent_at=np.array(sent, dtype=int), cost=sol.cost)
            return Plan(inputs=sol.inputs, reference=states, cost=sol.cost, status=sol.status)

        return control
