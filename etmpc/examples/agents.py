"""Chapter 8, Section 8.5: three cooperating unicycles under distributed self-triggered NMPC.

:func:`make_agents` assembles, from :class:`AgentsParameters`, one
:class:`~etmpc.control.distributed.CooperativeNMPC` per agent (the OCP
(8.4a)-(8.4e) with the printed weights), the certified ``L_qw`` of each agent on
the workspace box, the self-trigger (8.18)
(:class:`~etmpc.triggering.distributed.CooperativeSelfTrigger`) or the periodic
baseline (every step, every agent broadcasting every step), and runs them with
:func:`etmpc.simulate.simulate_agents` (every message counted). It also checks,
along a run, the bound (8.21) on the neighbours' prediction error and the
inequality (8.10) with the certified ``L_qw``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..control import NMPCSettings
from ..errors import RUN_FAILURES, is_run_failure
from ..control.distributed import CooperativeNMPC, neighbour_broadcast
from ..simulate.agents import CooperatingAgent, MultiAgentResult, simulate_agents
from ..theory.ch08 import coupling_lipschitz, deviation_bound, lemma11_prediction, next_interval, trigger_margins
from ..triggering import PeriodicTrigger
from ..triggering.distributed import CooperativeSelfTrigger
from .._validation import positive_int
from ._params import ANY_SEED, assembles, normalise, parameter, parameters

__all__ = ["AgentsExample", "AgentsParameters", "RestPoint", "TeamRun", "make_agents", "reading_metrics",
           "run_readings", "savings_metrics", "team_graph"]

_PRINTED = "printed, Section 8.5"
_IDS = (1, 2, 3)


@parameters
class AgentsParameters:
    """The parameters of the example of Section 8.5; each with its value and its source."""

    dt: float = parameter(0.1, "Sampling period [s].", _PRINTED)
    N: int = parameter(10, "Horizon N^i (every agent).",
                       "chosen here (not printed): 1 s; keeps 3 agents x 250 steps within the page's time budget")
    steps: int = parameter(
        250, "Simulated steps.",
        "chosen here (not printed): 25 s, longer than the 21.9 s of a feasible turn-drive-turn motion of "
        "agent 1 under u_bar, and more than twice the 10.5 s every motion of agents 2-3 needs (see the page)")
    sigma: float = parameter(0.8, "sigma of (8.18).", _PRINTED)
    S: tuple = parameter((3.0, 5.0, 0.1), "Diagonal of S^i (every agent).", _PRINTED)
    R: tuple = parameter((1.0, 1.0), "Diagonal of R^i (every agent).", _PRINTED)
    Q1: tuple = parameter((8.0, 8.0, 0.1), "Diagonal of Q^1.", _PRINTED)
    Q2: tuple = parameter((6.0, 6.0, 0.1), "Diagonal of Q^2.", _PRINTED)
    Q3: tuple = parameter((5.0, 14.0, 0.1), "Diagonal of Q^3.", _PRINTED)
    d: tuple = parameter((3.0, 3.0, 0.0), "The offset d^i of the coupling (every agent).", _PRINTED)
    x0_1: tuple = parameter((-20.0, 7.0, np.pi / 4), "Initial state of agent 1.", _PRINTED)
    x0_2: tuple = parameter((-10.0, -7.0, np.pi / 3), "Initial state of agent 2.", _PRINTED)
    x0_3: tuple = parameter((10.0, -7.0, np.pi - np.pi / 3), "Initial state of agent 3.", _PRINTED)
    xd_1: tuple = parameter((6.0, -9.0, 0.0), "Desired state of agent 1.", _PRINTED)
    xd_2: tuple = parameter((14.0, 18.0, 0.0), "Desired state of agent 2.", _PRINTED)
    xd_3: tuple = parameter((-14.0, 18.0, np.pi), "Desired state of agent 3.", _PRINTED)
    v_bar: float = parameter(10.0, "|v| <= v_bar [m/s].", "printed u_bar = [10, 0.1], read as |v| <= 10, "
                                                           "|omega| <= 0.1 as (8.2) states")
    omega_bar: float = parameter(0.1, "|omega| <= omega_bar [rad/s].", "printed u_bar = [10, 0.1]")
    graph: str = parameter("complete", "Who neighbours whom: 'complete' (every agent hears the other two) "
                           "or 'chain' (1-2-3).", "chosen here (not printed): Fig. 4-1 and the text treat a "
                           "team in which all agents cooperate")
    coupling: str = parameter(
        "absolute", "Reading of (w - x + d)'Q(w - x + d): 'absolute' (positions as printed), 'error' "
        "(deviations from the desired states) or 'min-distance' (only agents closer than ||(d_1, d_2)|| "
        "= 3 sqrt 2 m in the plane, on the distance's shortfall).",
        "printed form; the coordinates are not printed, the readings are run on the page")
    terminal_weight: float = parameter(
        1.0, "Terminal cost V = terminal_weight (x - x_d)'S(x - x_d); X_f = X.",
        "chosen here (not printed): no terminal ingredients can meet Assumption 23 with this coupling "
        "(at x = x_d, V(f) - V >= 0 > -L - Q^i(x_d, w))")
    box: float = parameter(
        40.0, "Workspace X^i: |chi|, |y| <= box [m], |theta| <= 2 pi (for L_qw).",
        "chosen here (not printed): contains the initial and desired states and the runs of the page")
    agent_radius: float = parameter(
        0.5, "Radius of an agent [m]: a collision is a distance below twice it.",
        "chosen here (not printed): the thesis says only that the agents do not coincide")
    converged_radius: float = parameter(
        1.0, "An agent has converged when its final position is within this distance of x_d [m].",
        "chosen here (not printed): the terminal set 'includes the desired states'; its size is not given")
    x0_spread: float = parameter(
        0.5, "Seeded runs: initial positions perturbed uniformly in a disk of this radius [m], "
        "headings by up to x0_spread/10 rad.", "chosen here: a small spread that keeps the printed geometry")
    instant: str = parameter("first-violation", "Which m of (8.18) is the next instant.",
                             "printed: 'the time-step that this condition does no longer hold'")
    lipschitz: str = parameter(
        "certified", "L_qw of the rule: 'certified' (the maximum on the box) or 'local' (the largest "
        "gradient along the current predictions).", "Assumption 22: a Lipschitz constant on X x W")
    stage_lower: str = parameter(
        "lambda_min", "r^i of the rule: 'lambda_min' (lambda_min(S) ||x - x_d||^2) or 'stage' "
        "((x - x_d)'S(x - x_d)).", "Assumption 21: a K_inf lower bound of the stage cost")
    solver: str = parameter(
        "fatrop", "CasADi NLP solver of the local OCPs ('fatrop' or 'ipopt').",
        "chosen here: fatrop (structure-exploiting interior point) is about 2.7 times faster than ipopt on "
        "these OCPs; with ipopt the ledger's statuses are the same, single readings land in other local "
        "optima (e.g. the closest approach of the 'min-distance', omega_bar = 1 reading)")
    max_iter: int = parameter(200, "Solver iteration limit.", "chosen here: a failing solve stops early")
    seed: int = parameter(0, "Seed of the representative perturbed run.", ANY_SEED)

    def __post_init__(self) -> None:
        normalise(self, positive=("dt", "v_bar", "omega_bar", "box", "agent_radius", "converged_radius"),
                  integers=("N", "steps", "max_iter"), seeds=("seed",),
                  vectors={"S": 3, "R": 2, "Q1": 3, "Q2": 3, "Q3": 3, "d": 3, "x0_1": 3, "x0_2": 3,
                           "x0_3": 3, "xd_1": 3, "xd_2": 3, "xd_3": 3})
        object.__setattr__(self, "terminal_weight", float(self.terminal_weight))
        object.__setattr__(self, "x0_spread", float(self.x0_spread))
        if self.x0_spread < 0 or self.terminal_weight < 0:
            raise ValueError("x0_spread and terminal_weight must be >= 0")
        if self.N < 2:
            raise ValueError(f"N must be >= 2 (8.18 is checked for m = 1..N-1), got {self.N}")
        for name, options in (("graph", ("complete", "chain")), ("coupling", ("absolute", "error", "min-distance")),
                              ("instant", ("first-violation", "last-hold")), ("solver", ("fatrop", "ipopt")),
                              ("lipschitz", ("certified", "local")), ("stage_lower", ("lambda_min", "stage"))):
            if getattr(self, name) not in options:
                raise ValueError(f"{name} must be one of {options}, got {getattr(self, name)!r}")


def team_graph(kind: str) -> dict:
    """``G^i`` for ``i = 1, 2, 3``: ``"complete"`` or ``"chain"`` (1-2-3)."""
    if kind == "complete":
        return {i: tuple(j for j in _IDS if j != i) for i in _IDS}
    if kind == "chain":
        return {1: (2,), 2: (1, 3), 3: (2,)}
    raise ValueError(f"graph must be 'complete' or 'chain', got {kind!r}")


@dataclass(frozen=True)
class TeamRun:
    """One run of the team.

    Attributes
    ----------
    scheme : str
        ``"self-triggered"`` or ``"time-triggered"`` (periodic, every step).
    result : MultiAgentResult
    records : mapping of id to tuple of TriggerRecord
        The margins of (8.18) at each instant (empty for the periodic scheme).
    mpcs : mapping of id to CooperativeNMPC
    graph : mapping of id to tuple
    x0 : mapping of id to (3,) ndarray
    """

    scheme: str
    result: MultiAgentResult
    records: Mapping[int, tuple]
    mpcs: Mapping[int, CooperativeNMPC]
    graph: Mapping[int, tuple]
    x0: Mapping[int, np.ndarray]


@dataclass(frozen=True)
class RestPoint:
    """Where the printed cost lets the team rest: each agent's stage cost minimal given its neighbours.

    Attributes
    ----------
    states : mapping of id to (3,) ndarray
        ``x^i`` minimising ``L^i + Q^i(x^i, w^i)`` at ``u = 0`` with the neighbours
        held at theirs (a Nash point of the stage costs).
    gaps : mapping of id to float
        ``||(chi, y)^i - (chi, y)_d^i||`` [m]: how far from its target agent ``i`` rests.
    sweeps : int
        Rounds of best responses until no agent moved by more than the tolerance.
    """

    states: Mapping[int, np.ndarray]
    gaps: Mapping[int, float]
    sweeps: int

    @property
    def worst_gap(self) -> float:
        return max(self.gaps.values())


@dataclass(frozen=True)
class AgentsExample:
    """The example of Section 8.5, assembled by :func:`make_agents`.

    Attributes
    ----------
    params : AgentsParameters
    graph : mapping of id to tuple of id
        ``G^i``.
    S, R : ndarray
    Q : mapping of id to ndarray
    x0, targets : mapping of id to (3,) ndarray
    u_bar : (2,) ndarray
    L_qw : mapping of id to float
        The exact maximum of ``||grad_w Q^i||`` on the box (:func:`~etmpc.theory.ch08.coupling_lipschitz`).
    """

    params: AgentsParameters
    graph: Mapping[int, tuple]
    S: np.ndarray
    R: np.ndarray
    Q: Mapping[int, np.ndarray]
    x0: Mapping[int, np.ndarray]
    targets: Mapping[int, np.ndarray]
    u_bar: np.ndarray
    L_qw: Mapping[int, float]

    def r(self, e: np.ndarray) -> float:
        """``r^i(||x~||) = lambda_min(S) ||x~||^2``: the K_inf lower bound of ``L^i`` (Assumption 21);
        ``x~' S x~`` with ``stage_lower="stage"``."""
        if self.params.stage_lower == "stage":
            return float(e @ self.S @ e)
        return float(np.min(self.params.S)) * float(np.dot(e, e))

    def initial_states(self, seed: int | None) -> dict:
        """The printed initial states, perturbed (``seed`` given) within ``x0_spread``."""
        if seed is None:
            return {i: self.x0[i].copy() for i in _IDS}
        rng = np.random.default_rng(seed)
        out = {}
        for i in _IDS:
            rad = self.params.x0_spread * np.sqrt(rng.uniform())
            ang = rng.uniform(0, 2 * np.pi)
            dth = rng.uniform(-1, 1) * self.params.x0_spread / 10
            out[i] = self.x0[i] + np.array([rad * np.cos(ang), rad * np.sin(ang), dth])
        return out

    def mpc(self, i: int) -> CooperativeNMPC:
        """A fresh OCP of agent ``i`` (cold start)."""
        p = self.params
        return CooperativeNMPC(p.dt, p.N, np.diag(p.S), np.diag(p.R), self.Q[i], p.d, self.targets[i],
                               len(self.graph[i]), self.u_bar,
                               neighbour_targets=[self.targets[j] for j in self.graph[i]], coupling=p.coupling,
                               terminal_weight=p.terminal_weight,
                               settings=NMPCSettings(solver=p.solver, max_iter=p.max_iter))

    def cost_rest_point(self, *, max_sweeps: int = 200, tol: float = 1e-9) -> RestPoint:
        """The team's rest point under the printed cost, by best responses from the targets.

        Each round, every agent in turn minimises its stage cost
        ``L^i(x^i, 0) + Q^i(x^i, w^i)`` (8.4a) over its own state with its neighbours
        fixed (BFGS, gradient tolerance 1e-10), until no agent moves by more than
        ``tol``. A point where every agent rests off its target under ``u = 0`` does
        not depend on the horizon or the run length: a closed loop that settles,
        settles there. Raises ``RuntimeError`` if ``max_sweeps`` rounds do not settle.
        """
        from scipy.optimize import minimize

        max_sweeps = positive_int("max_sweeps", max_sweeps)
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be a finite tolerance > 0 [m], got {tol!r}")
        rest = {i: np.array(self.targets[i], dtype=float) for i in _IDS}
        for sweep in range(1, max_sweeps + 1):
            moved = 0.0
            for i in _IDS:
                nbrs = [rest[j] for j in self.graph[i]]
                mpc = self.mpc(i)
                best = minimize(lambda z, mpc=mpc, nbrs=nbrs: mpc.stage_cost(z, np.zeros(2), nbrs), rest[i],
                                method="BFGS", options={"gtol": 1e-10}).x
                moved = max(moved, float(np.linalg.norm(best - rest[i])))
                rest[i] = best
            if moved < tol:
                gaps = {i: float(np.linalg.norm(rest[i][:2] - self.targets[i][:2])) for i in _IDS}
                return RestPoint(rest, gaps, sweep)
        raise RuntimeError(f"the best responses did not settle in max_sweeps = {max_sweeps} rounds (last move "
                           f"{moved:.2e} > tol = {tol:g}): raise max_sweeps or tol")

    def run(self, scheme: str = "self-triggered", *, seed: int | None = None,
            steps: int | None = None) -> TeamRun:
        """Run the team under ``scheme`` (``"self-triggered"`` or ``"time-triggered"``) from the
        printed initial states (``seed=None``) or perturbed ones."""
        if scheme not in ("self-triggered", "time-triggered"):
            raise ValueError(f"scheme must be 'self-triggered' or 'time-triggered', got {scheme!r}")
        p = self.params
        x0 = self.initial_states(seed)
        mpcs, agents, rules = {}, {}, {}
        for i in _IDS:
            mpc = self.mpc(i)
            ctrl = mpc.controller(self.graph[i], {j: x0[j] for j in self.graph[i]})
            if scheme == "self-triggered":
                L = "local" if p.lipschitz == "local" else self.L_qw[i]
                rule = CooperativeSelfTrigger(mpc, L, p.sigma, self.r, instant=p.instant)
            else:
                rule = PeriodicTrigger(1)
            mpcs[i], rules[i] = mpc, rule
            agents[i] = CooperatingAgent(mpc.step, ctrl, rule, x0[i])
        res = simulate_agents(agents, self.graph, p.steps if steps is None else steps, dt=p.dt,
                              broadcast_period=None if scheme == "self-triggered" else 1)
        records = {i: tuple(getattr(rules[i], "records", ())) for i in _IDS}
        return TeamRun(scheme, res, records, mpcs, dict(self.graph), x0)

    # ------------------------------------------------------------ what a run shows

    def min_distance(self, run: TeamRun) -> float:
        """The smallest distance between two agents at a sampling time [m]."""
        P = {i: run.result.agents[i].x[:, :2] for i in _IDS}
        return float(min(np.linalg.norm(P[a] - P[b], axis=1).min() for a in _IDS for b in _IDS if a < b))

    def final_errors(self, run: TeamRun) -> dict:
        """``||(chi, y)(T) - (chi, y)_des||`` per agent [m]."""
        return {i: float(np.linalg.norm(run.result.agents[i].x[-1, :2] - self.targets[i][:2])) for i in _IDS}

    def cost(self, run: TeamRun) -> float:
        """Closed-loop cost ``sum_k sum_i L^i + Q^i`` at the actual states (the coupling as the run's reading)."""
        res = run.result
        total = 0.0
        for i in _IDS:
            X, U = res.agents[i].x, res.agents[i].u
            for k in range(U.shape[0]):
                total += run.mpcs[i].stage_cost(X[k], U[k], [res.agents[j].x[k] for j in self.graph[i]])
        return float(total)

    def metrics(self, run: TeamRun) -> dict:
        """Solves, messages, cost, minimum distance, worst final error, converged, collision-free."""
        res = run.result
        err = self.final_errors(run)
        dmin = self.min_distance(run)
        return {"solves": int(res.n_evaluations), "messages": int(res.n_messages), "cost": self.cost(run),
                "min_distance": dmin, "worst_final_error": max(err.values()),
                "converged": bool(max(err.values()) <= self.params.converged_radius),
                "collision_free": bool(dmin >= 2 * self.params.agent_radius)}

    def intervals(self, run: TeamRun) -> dict:
        """Inter-execution times (steps) per agent."""
        return {i: np.diff(np.append(run.result.agents[i].trigger_instants, run.result.agents[i].x.shape[0] - 1))
                for i in _IDS}

    def rescheduled(self, run: TeamRun, *, L_qw: str = "certified", r: str = "lambda_min",
                    instant: str = "first-violation") -> np.ndarray:
        """The intervals (8.18) gives at the instants of ``run`` under other readings of its constants.

        Parameters
        ----------
        L_qw : {"certified", "local"}
            ``"certified"``: :attr:`AgentsExample.L_qw` (the maximum on the box); ``"local"``: the
            largest ``||grad_w Q^i||`` along the agent's own prediction and its neighbours' Lemma-11
            predictions at the instant (a local value, not a bound on the box).
        r : {"lambda_min", "stage"}
            ``r^i(||x~||) = lambda_min(S) ||x~||^2`` (Assumption 21) or ``x~' S x~`` (the stage cost's
            state part itself).
        instant : {"first-violation", "last-hold"}

        Notes
        -----
        The run itself is not repeated: the states are those of ``run`` (a cheap reading of the
        schedule, not a closed loop under it). Only for the ``"absolute"`` and ``"error"`` couplings.
        """
        p = self.params
        if p.coupling == "min-distance" and L_qw == "local":
            raise ValueError("the local L_qw is computed for the 'absolute' and 'error' couplings only")
        S = np.diag(p.S)
        out = []
        for i in _IDS:
            mpc = run.mpcs[i]
            shift = [self.targets[j] - self.targets[i] if p.coupling == "error" else np.zeros(3)
                     for j in self.graph[i]]
            for rec in run.records[i]:
                if L_qw == "certified":
                    L = self.L_qw[i]
                elif L_qw == "local":
                    L = 0.0
                    for t in range(p.N):
                        g = [2 * self.Q[i] @ (lemma11_prediction(w, u, p.dt, t) - shift[n] - rec.states[t] + p.d)
                             for n, (w, u) in enumerate(zip(rec.neighbours, rec.velocities))]
                        L = max(L, float(np.linalg.norm(np.concatenate(g))))
                else:
                    raise ValueError(f"L_qw must be 'certified' or 'local', got {L_qw!r}")
                if r == "lambda_min":
                    rv = [self.r(rec.states[k] - mpc.target) for k in range(p.N - 1)]
                elif r == "stage":
                    rv = [float((rec.states[k] - mpc.target) @ S @ (rec.states[k] - mpc.target))
                          for k in range(p.N - 1)]
                else:
                    raise ValueError(f"r must be 'lambda_min' or 'stage', got {r!r}")
                g = trigger_margins(L, p.sigma, rv, np.abs(rec.velocities[:, 0]).tolist(), self.u_bar, p.dt)
                out.append(next_interval(g, instant=instant))
        return np.array(out, dtype=int)

    def check_8_21(self, run: TeamRun) -> dict:
        """(8.21) along the run, with ``m`` read as the steps since the broadcast.

        At every step ``k`` and on every link ``j -> i``: the neighbour's actual
        state against agent ``i``'s prediction of it (Lemma 11 from ``j``'s last
        broadcast, ``t = k - sent_at`` steps on), and the bound
        ``dt (t - 1) (2 (v_bar + |v^j|)^2 + omega_bar^2)^(1/2)``.

        Returns
        -------
        dict
            ``pairs`` checked, ``violations``, ``max_ratio`` (deviation / bound where the bound > 0),
            ``max_deviation`` [m].
        """
        res = run.result
        dt = self.params.dt
        pairs = viol = 0
        ratio = dev_max = 0.0
        for i in _IDS:
            for j in self.graph[i]:
                msgs = [d.message for d in res.log if d.receiver == i and d.message.sender == j]
                for k in range(1, res.t.size):
                    arrived = [m for m in msgs if m.sent_at + 1 <= k]
                    if not arrived:
                        continue
                    m = arrived[-1]
                    w_pred, u = neighbour_broadcast(m, dt, k)
                    dev = float(np.linalg.norm(res.agents[j].x[k] - w_pred))
                    bound = deviation_bound(k - m.sent_at, [abs(u[0])], self.u_bar, dt)
                    pairs += 1
                    dev_max = max(dev_max, dev)
                    if dev > bound + 1e-9:
                        viol += 1
                    if bound > 0:
                        ratio = max(ratio, dev / bound)
        return {"pairs": pairs, "violations": viol, "max_ratio": ratio, "max_deviation": dev_max}

    def check_8_10(self, run: TeamRun) -> dict:
        """(8.10) with the certified ``L_qw`` at every instant of every agent.

        ``Q^i(x^(k+t|k), w^(k+t|k+1)) - Q^i(x^(k+t|k), w^(k+t|k)) <= L_qw ||w^(k+t|k+1) - w^(k+t|k)||``
        for ``t = 1..N-1``, where ``w^(.|k+1)`` is Lemma 11 from the neighbours'
        actual states and inputs at ``k + 1`` (what a broadcast at ``k + 1`` would carry).

        Returns
        -------
        dict
            ``terms`` checked, ``violations``, ``max_ratio`` of the left side to the right side.
        """
        res = run.result
        p = self.params
        terms = viol = 0
        ratio = 0.0
        for i in _IDS:
            mpc = run.mpcs[i]
            for plan_k, plan in zip(res.agents[i].trigger_instants, res.agents[i].plans):
                k = int(plan_k)
                if k + 1 >= res.t.size - 1:
                    continue
                states = plan.reference
                # agent i's neighbour predictions at k: rebuilt from the log as the controller did
                w_k = []
                w_k1 = []
                for j in self.graph[i]:
                    msgs = [d.message for d in res.log if d.receiver == i and d.message.sender == j
                            and d.delivered_at <= k]
                    if msgs:
                        w0, u0 = neighbour_broadcast(msgs[-1], p.dt, k)
                    else:
                        w0, u0 = run.x0[j], np.zeros(2)
                    w_k.append((w0, u0))
                    xj, uj = res.agents[j].x[k + 1], res.agents[j].u[k + 1]
                    w_k1.append((xj, uj))
                for t in range(1, p.N):
                    if k + t >= res.t.size:
                        break
                    a = [lemma11_prediction(w0, u0, p.dt, t) for (w0, u0) in w_k]
                    b = [lemma11_prediction(xj, uj, p.dt, t - 1) for (xj, uj) in w_k1]
                    x = states[t]
                    lhs = mpc.stage_cost(x, np.zeros(2), b) - mpc.stage_cost(x, np.zeros(2), a)
                    rhs = self.L_qw[i] * float(np.linalg.norm(np.concatenate(b) - np.concatenate(a)))
                    terms += 1
                    if lhs > rhs + 1e-9:
                        viol += 1
                    if rhs > 0:
                        ratio = max(ratio, lhs / rhs)
        return {"terms": terms, "violations": viol, "max_ratio": ratio}

    def time_scales(self) -> dict:
        """What the input bounds imply (Section 8.5 data; item 8 of the issue).

        Returns
        -------
        dict
            ``turning_radius``: ``v_bar / omega_bar`` [m], the smallest radius at full speed; per agent:
            ``distance`` to the target [m] and ``t_distance`` at ``v_bar`` [s]; ``turn_final``
            ``|theta_des - theta_0|`` [rad] and ``t_turn_final`` at ``omega_bar`` [s];
            ``turn_face`` (to face the target first) and ``t_turn_face``; ``t_lower``
            ``= max(t_distance, t_turn_final)``, a lower bound of the time to reach ``x_des``
            (any motion must cover the distance and the heading change); ``t_upper``, the time
            of one feasible motion: turn in place to face the target, drive at ``v_bar``, turn in
            place to ``theta_des``, an upper bound of the minimum time.
        """
        p = self.params

        def wrap(a: float) -> float:
            return float(abs((a + np.pi) % (2 * np.pi) - np.pi))

        out = {"turning_radius": p.v_bar / p.omega_bar}
        for i in _IDS:
            dx = self.targets[i][:2] - self.x0[i][:2]
            face = float(np.arctan2(dx[1], dx[0]))
            turn_face = wrap(face - self.x0[i][2])
            turn_final = wrap(self.targets[i][2] - self.x0[i][2])
            turn_last = wrap(self.targets[i][2] - face)
            dist = float(np.linalg.norm(dx))
            out[i] = {"distance": dist, "t_distance": dist / p.v_bar, "turn_final": turn_final,
                      "t_turn_final": turn_final / p.omega_bar, "turn_face": turn_face,
                      "t_turn_face": turn_face / p.omega_bar,
                      "t_lower": max(dist / p.v_bar, turn_final / p.omega_bar),
                      "t_upper": (turn_face + turn_last) / p.omega_bar + dist / p.v_bar}
        return out


@assembles(AgentsParameters)
def make_agents(p: AgentsParameters) -> AgentsExample:
    """Assemble the example of Section 8.5 (see :class:`AgentsParameters`)."""
    graph = team_graph(p.graph)
    Q = {1: np.diag(p.Q1), 2: np.diag(p.Q2), 3: np.diag(p.Q3)}
    x0 = {1: np.array(p.x0_1), 2: np.array(p.x0_2), 3: np.array(p.x0_3)}
    targets = {1: np.array(p.xd_1), 2: np.array(p.xd_2), 3: np.array(p.xd_3)}
    lo = np.array([-p.box, -p.box, -2 * np.pi])
    hi = -lo
    L_qw = {i: coupling_lipschitz(Q[i], len(graph[i]), lo, hi, p.d) for i in _IDS}
    return AgentsExample(p, graph, np.diag(p.S), np.diag(p.R), Q, x0, targets,
                         np.array([p.v_bar, p.omega_bar]), L_qw)


def savings_metrics(seed: int, **overrides: Any) -> dict:
    """For :func:`etmpc.run_seeds`: the self-triggered and the periodic run from the same perturbed
    initial states, and their ratios (solves, messages, cost)."""
    ex = make_agents(**overrides)
    st = ex.metrics(ex.run("self-triggered", seed=seed))
    tt = ex.metrics(ex.run("time-triggered", seed=seed))
    return {"solves_ratio": st["solves"] / tt["solves"], "messages_ratio": st["messages"] / tt["messages"],
            "cost_ratio": st["cost"] / tt["cost"], "st_solves": st["solves"], "tt_solves": tt["solves"],
            "st_messages": st["messages"], "tt_messages": tt["messages"],
            "st_min_distance": st["min_distance"], "tt_min_distance": tt["min_distance"],
            "st_worst_final_error": st["worst_final_error"], "tt_worst_final_error": tt["worst_final_error"]}


def reading_metrics(overrides: tuple) -> dict:
    """The self-triggered run's :meth:`AgentsExample.metrics` under ``make_agents(**dict(overrides))``;
    a failure is returned as ``{"error": "<exception>"}`` (counted by the caller, not dropped)."""
    try:
        ex = make_agents(**dict(overrides))
        return ex.metrics(ex.run("self-triggered"))
    except RUN_FAILURES as exc:   # a failed reading is reported, not dropped; a bug is raised
        if not is_run_failure(exc):
            raise
        return {"error": f"{type(exc).__name__}: {exc}"}


def run_readings(configs: Sequence[Mapping[str, Any]], *, n_jobs: int = 2) -> dict:
    """:func:`reading_metrics` for every configuration (a mapping of overrides), in worker processes.

    Returns
    -------
    dict
        ``{tuple(sorted(config.items())): metrics}``.
    """
    from joblib import Parallel, delayed

    keys = [tuple(sorted(dict(c).items())) for c in configs]
    n_jobs = positive_int("n_jobs", n_jobs)
    out = Parallel(n_jobs=n_jobs)(delayed(reading_metrics)(k) for k in keys) if n_jobs > 1 else \
        [reading_metrics(k) for k in keys]
    return dict(zip(keys, out))
