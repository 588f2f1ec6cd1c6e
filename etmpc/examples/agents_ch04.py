"""Chapter 4, Example 4.4: three cooperating agents in the plane under event-based NMPC.

The thesis takes the agents' parameters "as in [FPP04]" and prints none. The
choices here (see :class:`Ch4Parameters`, each with its reason): planar double
integrators (the simplest agents with inertia for which the terminal ingredients
of Assumption 10 exist in closed form: the LQR value and gain), the distance
coupling ``Q^i = q sum_j max(0, d^2 - ||p - p_j||^2)^2`` (zero when the agents keep
``d`` apart, so it is a "keep some relative distance" cost that vanishes at the
targets), and targets diametrically opposite the starts on a circle, so that all
three paths cross at the centre and the agents must pass each other.

:func:`make_team` assembles one :class:`~etmpc.control.cooperative_ch04.HeldNeighbourNMPC`
per agent, the event rule (4.24a)-(4.24b)
(:class:`~etmpc.triggering.cooperative_event.CooperativeEventTrigger`) or the
periodic baseline, and runs them with :func:`etmpc.simulate.simulate_agents`
(every message counted). Every agent broadcasts its state at every step in both
schemes: the rule (4.24) needs the neighbours' current states ``w_{k+t}`` at every
step (Section 4.2: "any agent knows the state of the agents in its neighborhood
without delay"). The rule reads them from :class:`TeamLog`, which records the
agents' states as the plants produce them; the page checks that this is exactly
what the messages carry.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..control import NMPCSettings
from ..control.cooperative_ch04 import HeldNeighbourNMPC
from ..errors import RUN_FAILURES, is_run_failure
from ..simulate.agents import CooperatingAgent, MultiAgentResult, simulate_agents
from ..theory.ch04 import coupling_lipschitz_w, coupling_lipschitz_x, decrease_bound, delay_gamma
from ..triggering import PeriodicTrigger
from ..triggering.cooperative_event import CooperativeEventTrigger
from ._certified import Interval
from ._params import ANY_SEED, assembles, normalise, parameter, parameters

__all__ = ["Ch4Example", "Ch4Parameters", "Ch4Run", "TeamLog", "check_graph", "make_team", "reading_metrics",
           "run_readings", "savings_metrics", "with_heading"]

_CHOSEN = "chosen here (not printed; the thesis cites [FPP04])"


@parameters
class Ch4Parameters:
    """The parameters of Example 4.4 (none is printed in the thesis); each with its value and its source."""

    dt: float = parameter(0.2, "Sampling period [s].",
                          f"{_CHOSEN}: 5 Hz: at v_max an agent moves 0.2 m per step, a tenth of d")
    N: int = parameter(10, "Horizon N^i (every agent).", f"{_CHOSEN}: 2 s, twice the time to brake from v_max")
    steps: int = parameter(100, "Simulated steps.", f"{_CHOSEN}: 20 s, twice the 2 R / v_max = 10 s crossing")
    sigma: float = parameter(0.8, "sigma of (4.24a)-(4.24b).", f"{_CHOSEN}: the value printed in Chapter 8")
    S: tuple = parameter((1.0, 1.0, 0.5, 0.5), "Diagonal of S^i: L^i = x~'S x~ + u'R u.", _CHOSEN)
    R: tuple = parameter((0.5, 0.5), "Diagonal of R^i.", _CHOSEN)
    q: float = parameter(30.0, "Weight q of the coupling Q^i.",
                         f"{_CHOSEN}: at 1 m apart (contact of two 0.5 m agents) one stage of coupling, "
                         "9 q = 270, is more than twice the largest position cost, (2 radius)^2 = 100")
    d: float = parameter(2.0, "Distance d of the coupling [m]: Q^i = 0 beyond it.", _CHOSEN)
    a_max: float = parameter(1.0, "|a_c| <= a_max per axis [m/s^2] (U^i).", _CHOSEN)
    v_max: float = parameter(1.0, "|v_c| <= v_max per axis [m/s] (X^i).", _CHOSEN)
    radius: float = parameter(
        5.0, "Starts on a circle of this radius at 90, 210, 330 deg, at rest; targets on it near the opposite "
        "point [m].",
        f"{_CHOSEN}: the straight paths cross near the centre, so the agents must pass each other")
    target_offset: float = parameter(
        20.0, "Targets rotated by this angle from the diametrically opposite point [deg].",
        f"{_CHOSEN}: breaks the three-fold symmetry of the crossing (exactly opposite targets deadlock "
        "the team at the centre, 40 deg keeps them beyond d: see the page); each path passes 0.87 m from the "
        "centre and crosses the other two")
    graph: str = parameter("complete", "Who neighbours whom: 'complete' or 'chain' (1-2-3).",
                           f"{_CHOSEN}: every agent must avoid the other two")
    form: str = parameter("corrected", "The bound (4.10): 'corrected' (N - t - 1, r at x_{k-1}..) or "
                          "'printed' (N - t - 2, r at x_k..).", "re-derived on the page")
    bound: str = parameter("lipschitz", "Coupling term of the rule: 'lipschitz' (L_qw e_w, (4.16)) or "
                           "'exact' (the coupling differences along the plan).", "(4.16) as printed")
    agent_radius: float = parameter(0.5, "Radius of an agent [m]: a collision is a distance below twice it.",
                                    f"{_CHOSEN}: the thesis says only that collision was avoided")
    converged_radius: float = parameter(0.2, "Converged: final position within this distance of the target [m].",
                                        f"{_CHOSEN}: a tenth of d")
    x0_spread: float = parameter(0.5, "Seeded runs: start positions perturbed uniformly in a disk of this "
                                 "radius [m].", "chosen here: a small spread that keeps the crossing geometry")
    solver: str = parameter("fatrop", "CasADi NLP solver ('fatrop' or 'ipopt').",
                            "chosen here: as Chapter 8 (structure-exploiting, faster)")
    max_iter: int = parameter(200, "Solver iteration limit.", "chosen here: a failing solve stops early")
    seed: int = parameter(0, "Seed of the representative perturbed run.", ANY_SEED)

    def __post_init__(self) -> None:
        normalise(self, positive=("dt", "q", "d", "a_max", "v_max", "radius", "agent_radius",
                                  "converged_radius"),
                  integers=("N", "steps", "max_iter"), seeds=("seed",), vectors={"S": 4, "R": 2})
        object.__setattr__(self, "x0_spread", float(self.x0_spread))
        if self.x0_spread < 0:
            raise ValueError(f"x0_spread must be >= 0, got {self.x0_spread}")
        if self.N < 2:
            raise ValueError(f"N must be >= 2 (Section 4.3.2), got {self.N}")
        if not 0 < self.sigma < 1:
            raise ValueError(f"sigma must be in (0, 1), got {self.sigma}")
        for name, options in (("graph", ("complete", "chain")), ("form", ("corrected", "printed")),
                              ("bound", ("lipschitz", "exact")), ("solver", ("fatrop", "ipopt"))):
            if getattr(self, name) not in options:
                raise ValueError(f"{name} must be one of {options}, got {getattr(self, name)!r}")


def check_graph(graph: Mapping, ids) -> dict:
    """``G^i`` checked: every agent named exists, none neighbours itself.

    Raises
    ------
    ValueError
        Naming the agent and the missing neighbour.
    """
    ids = tuple(ids)
    out = {}
    for i, nbrs in graph.items():
        if i not in ids:
            raise ValueError(f"the graph names agent {i!r}, which does not exist (agents: {list(ids)})")
        nbrs = tuple(nbrs)
        missing = [j for j in nbrs if j not in ids]
        if missing:
            raise ValueError(f"graph[{i!r}] names missing agents {missing} (agents: {list(ids)}); "
                             "fix the graph or add the agents")
        if i in nbrs:
            raise ValueError(f"graph[{i!r}] names agent {i!r} itself")
        out[i] = nbrs
    return out


class TeamLog:
    """The agents' states as their plants produce them: ``states[i][k] = x^i_k`` (nominal agents).

    ``sensor(i, graph, delays)`` returns ``sense(k) -> w^i`` with ``x^j_{max(0, k - Delta_ij)}``,
    the information a message sent every step delivers (Section 4.3.3).
    """

    def __init__(self, x0: Mapping) -> None:
        self.states = {i: [np.array(x, float)] for i, x in x0.items()}

    def plant(self, i, mpc: HeldNeighbourNMPC):
        def step(x, u):
            x_next = mpc.step(x, u)
            self.states[i].append(x_next)
            return x_next
        return step

    def sensor(self, neighbours, delays: Mapping | None = None):
        delays = dict(delays or {})

        def sense(k: int) -> np.ndarray:
            return np.concatenate([self.states[j][max(0, k - delays.get(j, 0))] for j in neighbours])
        return sense


@dataclass(frozen=True)
class Ch4Run:
    """One run of the team.

    Attributes
    ----------
    scheme : str
        ``"event-triggered"`` or ``"time-triggered"``.
    result : MultiAgentResult
    solves : mapping of id to tuple of HeldSolve
        Every solve of each agent.
    rules : mapping of id to rule
    mpcs : mapping of id to HeldNeighbourNMPC
    delay : int
        ``Delta`` on every link.
    gamma : float
        ``gamma`` of the rule.
    log : TeamLog
    """

    scheme: str
    result: MultiAgentResult
    solves: Mapping[int, tuple]
    rules: Mapping[int, Any]
    mpcs: Mapping[int, HeldNeighbourNMPC]
    delay: int
    gamma: float
    log: TeamLog


@dataclass(frozen=True)
class Ch4Example:
    """Example 4.4 assembled by :func:`make_team`.

    Attributes
    ----------
    params : Ch4Parameters
    ids : tuple
    graph : mapping of id to tuple
    x0, targets : mapping of id to (4,) ndarray
    L_qw, L_qx : mapping of id to Interval
        Assumption 9's constants (``[sampled, closed-form maximum]``).
    """

    params: Ch4Parameters
    ids: tuple
    graph: Mapping[int, tuple]
    x0: Mapping[int, np.ndarray]
    targets: Mapping[int, np.ndarray]
    L_qw: Mapping[int, Interval]
    L_qx: Mapping[int, Interval]

    def r(self, e: np.ndarray) -> float:
        """``r^i(||x~||) = lambda_min(S) ||x~||^2 <= L^i(x, u)`` (Assumption 8)."""
        return float(np.min(self.params.S)) * float(np.dot(e, e))

    def initial_states(self, seed: int | None) -> dict:
        """The chosen starts at rest, perturbed (``seed`` given) within ``x0_spread``."""
        if seed is None:
            return {i: self.x0[i].copy() for i in self.ids}
        rng = np.random.default_rng(seed)
        out = {}
        for i in self.ids:
            rad, ang = self.params.x0_spread * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
            out[i] = self.x0[i] + np.array([rad * np.cos(ang), rad * np.sin(ang), 0.0, 0.0])
        return out

    def mpc(self, i) -> HeldNeighbourNMPC:
        p = self.params
        return HeldNeighbourNMPC(p.dt, p.N, np.diag(p.S), np.diag(p.R), p.q, p.d, self.targets[i],
                                 len(self.graph[i]), a_max=p.a_max, v_max=p.v_max,
                                 settings=NMPCSettings(solver=p.solver, max_iter=p.max_iter))

    def gamma(self, delay: int, i) -> float:
        """``gamma`` of (4.25) for agent ``i`` with ``Delta`` on every link (:func:`~etmpc.theory.ch04.delay_gamma`)."""
        p = self.params
        return delay_gamma(delay, p.dt, p.v_max, p.a_max, len(self.graph[i]))

    def run(self, scheme: str = "event-triggered", *, seed: int | None = None, delay: int = 0,
            use_gamma: bool = True, steps: int | None = None, **rule_options: Any) -> Ch4Run:
        """Run the team under ``scheme`` (``"event-triggered"`` or ``"time-triggered"``).

        Parameters
        ----------
        seed : int, optional
            Perturbed starts (``None``: the chosen ones).
        delay : int
            ``Delta_ij`` on every link (Section 4.3.3), ``0 <= delay < N``.
        use_gamma : bool
            With a delay: the modified rule ((4.24) with ``e_wd + 2 gamma``); ``False``: ``e_wd`` alone.
        **rule_options
            ``form``, ``bound`` overriding the parameters.
        """
        p = self.params
        if scheme not in ("event-triggered", "time-triggered"):
            raise ValueError(f"scheme must be 'event-triggered' or 'time-triggered', got {scheme!r}")
        delay = int(delay)
        if delay < 0 or delay >= p.N:
            raise ValueError(f"delay must satisfy 0 <= delay < N = {p.N} (a state older than the horizon "
                             f"cannot be used in the OCP (4.6)), got {delay}")
        unknown = set(rule_options) - {"form", "bound"}
        if unknown:
            raise TypeError(f"unknown rule options {sorted(unknown)}; use form= or bound=")
        x0 = self.initial_states(seed)
        log = TeamLog(x0)
        mpcs, agents, rules, solves = {}, {}, {}, {}
        gam = 0.0
        for i in self.ids:
            mpc = self.mpc(i)
            lags = {j: delay for j in self.graph[i]}
            inner = mpc.controller(self.graph[i], {j: x0[j] for j in self.graph[i]}, delays=lags)
            record: list = []

            def ctrl(x, k, received, inner=inner, mpc=mpc, record=record):
                plan = inner(x, k, received)
                record.append(mpc.last)
                return plan

            if scheme == "event-triggered":
                g = self.gamma(delay, i) if (delay and use_gamma) else 0.0
                gam = max(gam, g)
                rule = CooperativeEventTrigger(mpc, self.L_qw[i].upper, p.sigma, self.r,
                                               log.sensor(self.graph[i], lags),
                                               form=rule_options.get("form", p.form),
                                               bound=rule_options.get("bound", p.bound), gamma=g)
            else:
                rule = PeriodicTrigger(1)
            mpcs[i], rules[i], solves[i] = mpc, rule, record
            agents[i] = CooperatingAgent(log.plant(i, mpc), ctrl, rule, x0[i])
        res = simulate_agents(agents, self.graph, p.steps if steps is None else steps, dt=p.dt,
                              broadcast_period=1, delays=delay)
        return Ch4Run(scheme, res, {i: tuple(s) for i, s in solves.items()}, rules, mpcs, delay, gam, log)

    # ------------------------------------------------------------ what a run shows
    def min_distance(self, run: Ch4Run) -> float:
        """Smallest distance between two agents at a sampling time [m]."""
        P = {i: run.result.agents[i].x[:, :2] for i in self.ids}
        return float(min(np.linalg.norm(P[a] - P[b], axis=1).min() for a in self.ids for b in self.ids
                         if a < b))

    def costs(self, run: Ch4Run) -> dict:
        """Closed-loop cost per agent: ``sum_k L^i(x_k, u_k) + Q^i(x_k, w_k)`` at the actual states."""
        res = run.result
        out = {}
        for i in self.ids:
            X, U = res.agents[i].x, res.agents[i].u
            out[i] = float(sum(run.mpcs[i].stage_cost(X[k], U[k], np.concatenate(
                [res.agents[j].x[k] for j in self.graph[i]])) for k in range(U.shape[0])))
        return out

    def metrics(self, run: Ch4Run) -> dict:
        """Solves, messages and cost (totals and per agent), closest approach, worst final error."""
        res = run.result
        err = {i: float(np.linalg.norm(res.agents[i].x[-1, :2] - self.targets[i][:2])) for i in self.ids}
        c = self.costs(run)
        dmin = self.min_distance(run)
        out = {"solves": int(res.n_evaluations), "messages": int(res.n_messages), "cost": float(sum(c.values())),
               "min_distance": dmin, "worst_final_error": max(err.values()),
               "converged": bool(max(err.values()) <= self.params.converged_radius),
               "collision_free": bool(dmin >= 2 * self.params.agent_radius)}
        sent = res.messages_sent
        for i in self.ids:
            out[f"solves_{i}"] = int(res.agents[i].n_evaluations)
            out[f"messages_{i}"] = int(sent[i])
            out[f"cost_{i}"] = c[i]
        return out

    def intervals(self, run: Ch4Run) -> np.ndarray:
        """All inter-execution times (steps), over the agents."""
        out = []
        for i in self.ids:
            k = run.result.agents[i].trigger_instants
            out.extend(np.diff(np.append(k, run.result.agents[i].x.shape[0] - 1)).tolist())
        return np.array(out, dtype=int)

    def check_messages(self, run: Ch4Run) -> float:
        """Largest difference between the ``w`` each OCP held (from the messages) and the
        :class:`TeamLog` sensor at the same step (the rule's information): 0 if they agree."""
        worst = 0.0
        for i in self.ids:
            sense = run.log.sensor(self.graph[i], {j: run.delay for j in self.graph[i]})
            for s in run.solves[i]:
                worst = max(worst, float(np.abs(s.w.reshape(-1) - sense(s.k)).max()))
        return worst

    def check_decrease(self, run: Ch4Run, *, L: str = "upper") -> dict:
        """Lemma 4 along the run: the exact ``Delta J_t`` of (4.9) against (4.10) in both forms.

        At every step ``s = k - 1 + 1 + t`` inside an interval (``t = 0 .. N - 2``, up to and
        including the step at which a new solve is triggered), ``Delta J_t`` is the cost (4.6a) of
        the shifted sequence (4.8) from ``x_s`` with ``w`` held at the sensed ``w_s`` minus the
        optimal cost at the instant (recomputed, checked against the solver's). The bounds use
        ``L_qw`` (``L="upper"``: the certified end) and ``e_w`` of the sensed states (``e_wd``
        with a delay, (4.26)).

        Returns
        -------
        dict
            ``terms``, ``violations_corrected``, ``violations_printed``, ``max_excess_corrected``,
            ``max_excess_printed`` (largest ``Delta J - bound``; ``<= 0``: held), ``max_cost_mismatch``
            (recomputed optimal cost against the solver's, relative), ``violations_by_reading``
            (``{(c, shift): count}``: factor ``N - t - c``, ``r`` from ``x_{k-1+shift}``; violations beyond
            the coupling on the terminal-controller steps, i.e. where Assumption 10 does not excuse them),
            ``unexplained_corrected`` (violations of the corrected bound larger than the coupling cost
            on the terminal-controller steps, which Assumption 10 assumes away: 0 if every violation is
            a failure of that hypothesis).
        """
        p = self.params
        res = run.result
        n = vc = vp = 0
        ec = ep = -np.inf
        mism = 0.0
        combos = {(c, shift): 0 for c in (1, 2) for shift in (0, 1)}
        unexplained = 0
        for i in self.ids:
            mpc = run.mpcs[i]
            L_qw = self.L_qw[i].upper if L == "upper" else self.L_qw[i].lower
            sense = run.log.sensor(self.graph[i], {j: run.delay for j in self.graph[i]})
            X = res.agents[i].x
            T = X.shape[0] - 1
            instants = list(res.agents[i].trigger_instants) + [T]
            for n_s, s0 in enumerate(run.solves[i]):
                k0 = s0.k
                J_star = mpc.sequence_cost(s0.x, s0.inputs, s0.w.reshape(-1))
                mism = max(mism, abs(J_star - s0.cost) / max(1.0, abs(s0.cost)))
                end = int(instants[n_s + 1])
                for t in range(0, min(p.N - 2, end - k0 - 1) + 1):
                    s = k0 + 1 + t
                    if s > T:
                        break
                    w_s = sense(s)
                    U_bar = mpc.shifted_inputs(s0, t, X[s])
                    J_bar = mpc.sequence_cost(X[s], U_bar, w_s)
                    xs_bar = [X[s]]
                    for u in U_bar:
                        xs_bar.append(mpc.step(xs_bar[-1], u))
                    # what Assumption 10 leaves out here: Q^i on the t + 1 steps of h (zero if it holds)
                    q_tail = sum(mpc.coupling(xs_bar[l], w_s) for l in range(p.N - t - 1, p.N))
                    dJ = J_bar - J_star
                    e = float(np.linalg.norm(w_s - s0.w.reshape(-1)))
                    r_proof = [self.r(X[k0 + rho] - mpc.target) for rho in range(t + 1)]
                    r_print = [self.r(X[k0 + 1 + rho] - mpc.target) for rho in range(t + 1)]
                    bc = decrease_bound(t, p.N, L_qw, e, r_proof)
                    bp = decrease_bound(t, p.N, L_qw, e, r_print, form="printed")
                    tol = 1e-7 * max(1.0, abs(J_star))
                    for c in (1, 2):
                        for shift, rv in ((0, r_proof), (1, r_print)):
                            bnd = (p.N - t - c) * L_qw * e - float(np.sum(rv))
                            combos[(c, shift)] += dJ > bnd + q_tail + tol
                    n += 1
                    vc += dJ > bc + tol
                    unexplained += dJ > bc + q_tail + tol
                    vp += dJ > bp + tol
                    ec, ep = max(ec, dJ - bc), max(ep, dJ - bp)
        return {"terms": n, "violations_corrected": int(vc), "violations_printed": int(vp),
                "max_excess_corrected": float(ec), "max_excess_printed": float(ep),
                "max_cost_mismatch": float(mism), "unexplained_corrected": int(unexplained),
                "violations_by_reading": {key: int(v) for key, v in combos.items()}}

    def check_delay(self, run: Ch4Run) -> dict:
        """(4.25) and (4.28) along a delayed run: ``||w_k - w_{k-Delta}|| <= gamma`` at every step and
        ``e_w(k+t|k-1) <= e_wd(k+t|k-1) + 2 gamma`` at every check of the rule.

        Returns
        -------
        dict
            ``gamma``, ``max_425`` (largest ``||w_k - w_{k-Delta}||``), ``violations_425``,
            ``checks``, ``violations_428``, ``max_ratio_428`` (``e_w / (e_wd + 2 gamma)``).
        """
        res = run.result
        T = res.t.size - 1
        worst, v25, n28, v28, ratio = 0.0, 0, 0, 0, 0.0
        gam = {i: self.gamma(run.delay, i) for i in self.ids}
        for i in self.ids:
            actual = run.log.sensor(self.graph[i])
            delayed = run.log.sensor(self.graph[i], {j: run.delay for j in self.graph[i]})
            for k in range(T + 1):
                dev = float(np.linalg.norm(actual(k) - delayed(k)))
                worst = max(worst, dev)
                v25 += dev > gam[i] + 1e-12
            for c in getattr(run.rules[i], "checks", ()):
                k0 = c.instant
                e_w = float(np.linalg.norm(actual(c.k) - actual(k0)))
                e_wd = float(np.linalg.norm(delayed(c.k) - delayed(k0)))
                n28 += 1
                v28 += e_w > e_wd + 2 * gam[i] + 1e-12
                if e_wd + 2 * gam[i] > 0:
                    ratio = max(ratio, e_w / (e_wd + 2 * gam[i]))
        return {"gamma": max(gam.values()), "max_425": worst, "violations_425": int(v25), "checks": n28,
                "violations_428": int(v28), "max_ratio_428": ratio}


def with_heading(result: MultiAgentResult, *, rename: Mapping | None = None) -> MultiAgentResult:
    """The run with each agent's state shown as ``[p_x, p_y, heading]``, the heading the direction of
    its velocity (for the heading triangles of :func:`etmpc.plotting.agents.plot_team_paths`)."""
    agents = {}
    for i, r in result.agents.items():
        heading = np.arctan2(r.x[:, 3], r.x[:, 2])
        agents[(rename or {}).get(i, i)] = dataclasses.replace(r, x=np.column_stack([r.x[:, :2], heading]))
    return dataclasses.replace(result, agents=agents)


@assembles(Ch4Parameters)
def make_team(p: Ch4Parameters) -> Ch4Example:
    """Assemble Example 4.4 (see :class:`Ch4Parameters`)."""
    ids = (1, 2, 3)
    graph = {i: tuple(j for j in ids if j != i) for i in ids} if p.graph == "complete" else \
        {1: (2,), 2: (1, 3), 3: (2,)}
    graph = check_graph(graph, ids)
    x0, targets = {}, {}
    for i, ang in zip(ids, np.deg2rad([90.0, 210.0, 330.0])):
        c = p.radius * np.array([np.cos(ang), np.sin(ang)])
        x0[i] = np.array([c[0], c[1], 0.0, 0.0])
        b = ang + np.pi + np.deg2rad(p.target_offset)
        targets[i] = np.array([p.radius * np.cos(b), p.radius * np.sin(b), 0.0, 0.0])
    rng = np.random.default_rng(4)
    L_qw, L_qx = {}, {}
    for i in ids:
        npb = len(graph[i])
        # sampled lower end: the largest gradient norm over random configurations near the peak distance
        best_w = best_x = 0.0
        for _ in range(400):
            pos = rng.uniform(-p.d, p.d, size=2)
            nbr = rng.uniform(-p.d, p.d, size=(npb, 2))
            g = []
            for w in nbr:
                s = p.d**2 - float(np.sum((pos - w) ** 2))
                g.append(4 * p.q * max(0.0, s) * (w - pos) if s > 0 else np.zeros(2))
            g = np.array(g)
            best_w = max(best_w, float(np.linalg.norm(g)))
            best_x = max(best_x, float(np.linalg.norm(g.sum(axis=0))))
        L_qw[i] = Interval(best_w, coupling_lipschitz_w(p.q, p.d, npb),
                           "sampled max of ||grad_w Q|| (400 draws) / closed-form maximum")
        L_qx[i] = Interval(best_x, coupling_lipschitz_x(p.q, p.d, npb),
                           "sampled max of ||grad_x Q|| (400 draws) / closed-form maximum")
    return Ch4Example(p, ids, graph, x0, targets, L_qw, L_qx)


def savings_metrics(seed: int, *, also: str | None = None, **overrides: Any) -> dict:
    """For :func:`etmpc.run_seeds`: the event-triggered and the periodic run from the same perturbed
    starts; solves, messages, costs (totals and per agent) and their ratios.

    ``also="lipschitz"`` (or ``"exact"``) runs the event rule with that coupling term too, from the
    same starts: keys ``also_solves``, ``also_solves_ratio``, ``also_cost_ratio``.
    """
    ex = make_team(**overrides)
    ev = ex.metrics(ex.run("event-triggered", seed=seed))
    tt = ex.metrics(ex.run("time-triggered", seed=seed))
    extra = {}
    if also is not None:
        ot = ex.metrics(ex.run("event-triggered", seed=seed, bound=also))
        extra = {"also_solves": ot["solves"], "also_solves_ratio": ot["solves"] / tt["solves"],
                 "also_cost_ratio": ot["cost"] / tt["cost"], "also_min_distance": ot["min_distance"]}
    out = {"solves_ratio": ev["solves"] / tt["solves"], "messages_ratio": ev["messages"] / tt["messages"],
           "cost_ratio": ev["cost"] / tt["cost"]}
    for key in ("solves", "messages", "cost", "min_distance", "worst_final_error"):
        out[f"ev_{key}"], out[f"tt_{key}"] = ev[key], tt[key]
    for i in ex.ids:
        out[f"ev_solves_{i}"], out[f"tt_solves_{i}"] = ev[f"solves_{i}"], tt[f"solves_{i}"]
        out[f"cost_ratio_{i}"] = ev[f"cost_{i}"] / tt[f"cost_{i}"]
    out["ev_converged"], out["tt_converged"] = float(ev["converged"]), float(tt["converged"])
    out["ev_collision_free"], out["tt_collision_free"] = float(ev["collision_free"]), float(tt["collision_free"])
    out.update(extra)
    return out



def reading_metrics(overrides: tuple) -> dict:
    """The event-triggered run's :meth:`Ch4Example.metrics` under ``make_team(**dict(overrides))``, with
    ``min_interval`` (the shortest inter-execution time) and ``settled`` (the first step after which
    every agent stays within ``converged_radius`` of its target); a failure is returned as
    ``{"error": "<exception>"}`` (counted by the caller, not dropped)."""
    try:
        ex = make_team(**dict(overrides))
        run = ex.run("event-triggered")
        out = ex.metrics(run)
        out["min_interval"] = int(ex.intervals(run).min())
        last = 0
        for i in ex.ids:
            d = np.linalg.norm(run.result.agents[i].x[:, :2] - ex.targets[i][:2], axis=1)
            away = np.flatnonzero(d > ex.params.converged_radius)
            last = max(last, 0 if away.size == 0 else int(away[-1]) + 1)
        out["settled"] = last
        return out
    except RUN_FAILURES as exc:   # a failed reading is reported, not dropped; a bug is raised
        if not is_run_failure(exc):
            raise
        return {"error": f"{type(exc).__name__}: {exc}"}


def run_readings(configs, *, n_jobs: int = 2) -> dict:
    """:func:`reading_metrics` for every configuration (a mapping of overrides), in worker processes.

    Returns
    -------
    dict
        ``{tuple(sorted(config.items())): metrics}``.
    """
    from joblib import Parallel, delayed

    keys = [tuple(sorted(dict(c).items())) for c in configs]
    out = Parallel(n_jobs=n_jobs)(delayed(reading_metrics)(k) for k in keys) if n_jobs > 1 else \
        [reading_metrics(k) for k in keys]
    return dict(zip(keys, out))
