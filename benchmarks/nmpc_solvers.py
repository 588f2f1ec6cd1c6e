"""Benchmark: NMPC solve time, etmpc's NonlinearMPC per solver against bare CasADi with the same solver.

Not a test (the machines are shared and noisy). Two OCPs of the book:

* the unicycle of Chapter 7 (``etmpc.examples.vehicle``, default parameters:
  N = 20, RK4, dt = 0.1, ``||u|| <= 2``, the camera-range state constraints,
  terminal cost, no terminal set);
* the two-link arm of Chapter 3 (N = 10, RK4, dt = 0.1, input box, the
  terminal set ``V(x_N) <= alpha_v`` of :func:`etmpc.terminal_ingredients`).

Cases, each solving the OCP at the same states (those of one closed loop of
etmpc's ipopt NMPC, in loop order, warm-started from the previous solution
shifted by one step):

* ``etmpc <solver>``: :class:`etmpc.NonlinearMPC` with ``NMPCSettings(solver=...)``
  for ``ipopt``, ``sqpmethod``, ``fatrop`` (if this CasADi build has it) and
  ``auto``, the default (sqpmethod first, ipopt when it fails);
* ``bare <solver>``: the same NLP written directly with CasADi (``nlpsol`` on SX
  symbols, the same stage-wise variable layout ``[x_0; u_0; x_1; ..; x_N]``, the
  same quiet options, the same shifted warm start) -- what a user of CasADi
  alone would write; ``auto`` is compared with bare sqpmethod, and the default
  with the fastest bare setup of each repeat;
* peers, when installed: do-mpc (``do_mpc.controller.MPC`` on a discrete-time
  model; unicycle only: do-mpc's nonlinear constraints hold at ``x_0..x_{N-1}``,
  not ``x_1..x_N``, and it has no level-set terminal constraint for the arm)
  and python-control's ``control.optimal.solve_ocp`` (single shooting with
  SciPy's SLSQP; unicycle only, a few states: it takes seconds per solve).

A figure is the ratio of two cases' median per-solve time within one repeat,
over interleaved repeats (see ``benchmarks/_common.py``). The results also
count the solves a solver did not flag as successful: bare fatrop's are solves
fatrop returns with a nonzero code at a converged point, which etmpc accepts
after checking the KKT conditions (``NMPCSettings.verify_tol``) and the bare
case uses as they are (their costs agree, see
``max_relative_cost_difference_to_etmpc_ipopt``).

    .venv/bin/python benchmarks/nmpc_solvers.py [--repeats 3] [--steps 30]
"""

from __future__ import annotations

import argparse
import time
import warnings
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from etmpc import (
    NMPCSettings,
    NonlinearMPC,
    PeriodicTrigger,
    QuadraticStageCost,
    QuadraticTerminalCost,
    auto_chain,
    available_solvers,
    models,
    simulate,
    terminal_ingredients,
)
from etmpc.errors import SolveError

from _common import interleaved, ratios, spread, table


# ------------------------------------------------------------------ the OCPs


@dataclass(frozen=True)
class OCP:
    """One OCP in the pieces that both etmpc and bare CasADi take."""

    name: str
    f: Callable           # x+ = f(x, u) on CasADi symbols
    n: int
    m: int
    N: int
    dt: float
    stage: Callable       # L(x, u)
    terminal: Callable    # V(x)
    u_box: tuple | None   # (lower, upper) arrays
    input_constraints: Callable | None   # c(u) <= 0
    state_constraints: Callable | None   # g(x) >= 0, x_1..x_N
    terminal_set: Callable | None        # s(x_N) <= level
    level: float | None
    max_iter: int | None
    x0: np.ndarray
    steps: int                           # closed-loop length the states are taken from

    def etmpc(self, solver: str) -> NonlinearMPC:
        extra = {} if self.terminal_set is None else dict(terminal_set=self.terminal_set,
                                                          terminal_level=self.level)
        return NonlinearMPC(self.f, self.n, self.m, self.N, self.stage, self.terminal, u_bounds=self.u_box,
                            input_constraints=self.input_constraints, state_constraints=self.state_constraints,
                            settings=NMPCSettings(solver=solver, max_iter=self.max_iter), **extra)


def unicycle() -> OCP:
    """Chapter 7's unicycle with the camera-range constraints (``etmpc.examples.vehicle`` defaults)."""
    from etmpc.examples.vehicle import VehicleParameters

    p = VehicleParameters()
    Q, R = np.diag(p.q_weights), np.diag(p.r_weights)
    u2 = p.u_norm_max ** 2
    return OCP(f"unicycle N={p.N}", models.unicycle_step(p.dt), 3, 2, p.N, p.dt, QuadraticStageCost(Q, R),
               QuadraticTerminalCost(p.terminal_factor * Q), None, lambda u: ca.sumsqr(u) - u2,
               models.camera_range_constraints(p.angle_of_view, p.r_max, p.y_T), None, None, p.max_iter,
               np.array(p.x0), 40)


def arm() -> OCP:
    """Chapter 3's two-link arm (N = 10) with the terminal set ``V(x_N) <= alpha_v``."""
    par = models.ManipulatorParams()
    f = models.rk4(models.manipulator_dynamics(par), 0.1)
    Q, R = np.diag([10.0, 10.0, 1.0, 1.0]), 0.1 * np.eye(2)
    stage = QuadraticStageCost(Q, R)
    A, B = models.linearize(f, 4, 2)
    term = terminal_ingredients(f, A, B, Q, R, stage, u_ok=lambda u: bool(np.all(np.abs(u) <= par.tau_max)),
                                n_samples=500, seed=0)
    V = QuadraticTerminalCost(term.P)
    tau = np.broadcast_to(np.asarray(par.tau_max, float), (2,)).copy()
    return OCP("arm N=10", f, 4, 2, 10, 0.1, stage, V, (-tau, tau), None, None, V, float(term.alpha_v), None,
               np.array([np.pi / 2, 0.0, 0.0, 0.0]), 40)


# ------------------------------------------------------------------ bare CasADi


class BareOCP:
    """The OCP written with CasADi alone: multiple shooting, ``nlpsol``, a shifted warm start.

    The layout is the stage-wise one that fatrop's structure detection needs
    (and etmpc uses): ``w = [x_0; u_0; x_1; ..; x_N]``, per stage the shooting
    gap, then the stage's constraints.
    """

    def __init__(self, ocp: OCP, solver: str) -> None:
        n, m, N = ocp.n, ocp.m, ocp.N
        x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
        F = ca.Function("F", [x, u], [ca.vertcat(ocp.f(x, u))])
        self.F = F
        p = ca.SX.sym("p", n)
        X = [ca.SX.sym(f"X{j}", n) for j in range(N + 1)]
        U = [ca.SX.sym(f"U{j}", m) for j in range(N)]
        w, g, lbg, ubg, J = [], [], [], [], 0

        def add(expr, lo, hi):
            expr = ca.vertcat(expr)
            g.append(expr)
            lbg.extend([lo] * expr.shape[0])
            ubg.extend([hi] * expr.shape[0])

        for j in range(N):
            w += [X[j], U[j]]
            add(X[j + 1] - F(X[j], U[j]), 0.0, 0.0)
            if j == 0:
                add(X[0] - p, 0.0, 0.0)
            elif ocp.state_constraints is not None:
                add(ocp.state_constraints(X[j]), 0.0, np.inf)
            if ocp.input_constraints is not None:
                add(ocp.input_constraints(U[j]), -np.inf, 0.0)
            J += ocp.stage(X[j], U[j])
        w.append(X[N])
        if ocp.state_constraints is not None:
            add(ocp.state_constraints(X[N]), 0.0, np.inf)
        if ocp.terminal_set is not None:
            add(ocp.terminal_set(X[N]) - ocp.level, -np.inf, 0.0)
        J += ocp.terminal(X[N])
        nlp = {"x": ca.vertcat(*w), "p": p, "f": J, "g": ca.vertcat(*g)}
        stride = n + m
        self.idx_x = np.array([[j * stride + i for i in range(n)] for j in range(N + 1)])
        self.idx_u = np.array([[j * stride + n + i for i in range(m)] for j in range(N)])
        nw = N * stride + n
        self.lbx, self.ubx = np.full(nw, -np.inf), np.full(nw, np.inf)
        if ocp.u_box is not None:
            self.lbx[self.idx_u] = np.broadcast_to(ocp.u_box[0], (N, m))
            self.ubx[self.idx_u] = np.broadcast_to(ocp.u_box[1], (N, m))
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        opts: dict = {"print_time": False, "error_on_fail": False}
        if solver == "ipopt":
            opts["ipopt"] = {"print_level": 0, "sb": "yes"}
            if ocp.max_iter:
                opts["ipopt"]["max_iter"] = ocp.max_iter
        elif solver == "sqpmethod":
            opts.update(qpsol="qrqp", print_header=False, print_iteration=False, print_status=False,
                        qpsol_options={"print_iter": False, "print_header": False, "print_info": False,
                                       "print_time": False, "error_on_fail": False})
            if ocp.max_iter:
                opts["max_iter"] = ocp.max_iter
        else:  # fatrop
            opts.update(structure_detection="auto", equality=(self.lbg == self.ubg).tolist(),
                        fatrop={"print_level": 0})
            if ocp.max_iter:
                opts["fatrop"]["max_iter"] = ocp.max_iter
        self.solver = ca.nlpsol("bare", solver, nlp, opts)
        self.ocp = ocp
        self.last: tuple | None = None
        self.failures = 0
        self.iterations: list[int] = []

    def reset(self) -> None:
        self.last = None

    def solve(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        ocp = self.ocp
        if self.last is None:
            U0 = np.zeros((ocp.N, ocp.m))
            X0 = np.tile(x, (ocp.N + 1, 1))
        else:  # the previous solution shifted by one step, the last input repeated
            Xp, Up = self.last
            U0 = np.vstack([Up[1:], Up[-1:]])
            X0 = np.vstack([Xp[1:], np.asarray(self.F(Xp[-1], Up[-1])).reshape(1, -1)])
            X0[0] = x
        w0 = np.empty(self.lbx.size)
        w0[self.idx_x] = X0
        w0[self.idx_u] = U0
        res = self.solver(x0=w0, p=x, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        wopt = np.asarray(res["x"]).reshape(-1)
        X, U = wopt[self.idx_x], wopt[self.idx_u]
        stats = self.solver.stats()
        self.iterations.append(int(stats.get("iter_count", -1)))
        if not stats["success"]:  # counted; fatrop flags converged solves too (see etmpc's
            self.failures += 1                  # KKT check), and a CasADi user takes the result as well
        if np.all(np.isfinite(wopt)):
            self.last = (X, U)
        return U, float(res["f"])


# ------------------------------------------------------------------ peers


def do_mpc_solver(ocp: OCP):
    """do-mpc's MPC on the discrete-time model (ipopt, quiet), or ``None`` if not installed."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
    except ImportError:
        return None
    model = do_mpc.model.Model("discrete", "SX")
    xs = model.set_variable("_x", "x", (ocp.n, 1))
    us = model.set_variable("_u", "u", (ocp.m, 1))
    model.set_rhs("x", ca.vertcat(ocp.f(xs, us)))
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0}
    if ocp.max_iter:
        opts["ipopt.max_iter"] = ocp.max_iter
    mpc.settings.n_horizon = ocp.N
    mpc.settings.t_step = ocp.dt
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = opts
    mpc.set_objective(mterm=ocp.terminal(xs), lterm=ocp.stage(xs, us))
    mpc.set_rterm(u=0.0)
    if ocp.u_box is not None:
        mpc.bounds["lower", "_u", "u"] = ocp.u_box[0]
        mpc.bounds["upper", "_u", "u"] = ocp.u_box[1]
    if ocp.input_constraints is not None:
        mpc.set_nl_cons("input", ocp.input_constraints(us), ub=0.0)
    if ocp.state_constraints is not None:
        mpc.set_nl_cons("state", -ocp.state_constraints(xs), ub=0.0)
    mpc.setup()
    first = {"done": False}

    def solve(x):
        x = np.asarray(x, float).reshape(-1, 1)
        if not first["done"]:
            mpc.x0 = x
            mpc.set_initial_guess()
            first["done"] = True
        return np.asarray(mpc.make_step(x)).reshape(-1), None

    def reset():
        mpc.reset_history()
        first["done"] = False

    return solve, reset


def python_control_solver(ocp: OCP):
    """python-control's ``solve_ocp`` (single shooting, SLSQP) on the discrete-time model."""
    import control as ct
    from scipy.optimize import NonlinearConstraint

    x, u = ca.SX.sym("x", ocp.n), ca.SX.sym("u", ocp.m)
    F = ca.Function("F", [x, u], [ca.vertcat(ocp.f(x, u))])
    L = ca.Function("L", [x, u], [ocp.stage(x, u)])
    V = ca.Function("V", [x], [ocp.terminal(x)])
    sys = ct.nlsys(lambda t, xx, uu, params: F(xx, uu).full().reshape(-1), None,
                   inputs=ocp.m, states=ocp.n, dt=ocp.dt, name="plant")
    cons = []
    if ocp.input_constraints is not None:
        c = ca.Function("c", [u], [ocp.input_constraints(u)])
        nc = c.size1_out(0)
        cons.append((NonlinearConstraint, lambda xx, uu: c(uu).full().reshape(-1),
                     np.full(nc, -np.inf), np.zeros(nc)))
    if ocp.state_constraints is not None:
        g = ca.Function("g", [x], [ocp.state_constraints(x)])
        ng = g.size1_out(0)
        cons.append((NonlinearConstraint, lambda xx, uu: g(xx).full().reshape(-1),
                     np.zeros(ng), np.full(ng, np.inf)))
    timepts = np.arange(ocp.N + 1) * ocp.dt
    state = {"guess": None}

    def solve(x0):
        res = ct.optimal.solve_ocp(
            sys, timepts, np.asarray(x0, float), lambda xx, uu: float(L(xx, uu)), cons,
            terminal_cost=lambda xx, uu: float(V(xx)), initial_guess=state["guess"], print_summary=False)
        if res.success:
            state["guess"] = np.hstack([res.inputs[:, 1:], res.inputs[:, -1:]])
        return res.inputs[:, 0], None

    def reset():
        state["guess"] = None

    return solve, reset


# ------------------------------------------------------------------ run


def closed_loop_states(ocp: OCP, steps: int) -> np.ndarray:
    """The states of one closed loop of etmpc's ipopt NMPC (every step a solve)."""
    mpc = ocp.etmpc("ipopt")
    r = simulate(mpc.step, mpc.controller(), PeriodicTrigger(1), ocp.x0, steps)
    return r.x[:steps]


def bench(ocp: OCP, repeats: int, steps: int, peer_steps: int, peers: tuple, peer_repeats: int) -> dict:
    states = closed_loop_states(ocp, steps)
    solvers = [s for s in ("ipopt", "sqpmethod", "fatrop") if s in available_solvers()]
    cases: dict[str, Callable[[], float]] = {}
    failures: dict[str, int] = {}
    costs: dict[str, list] = {}
    iters: dict[str, list] = {}

    def etmpc_case(solver):
        mpc = ocp.etmpc(solver)
        name = f"etmpc {solver}"
        failures[name], costs[name], iters[name] = 0, [], []

        def one() -> float:
            mpc.reset()
            times, cs = [], []
            for k, x in enumerate(states):
                t0 = time.perf_counter()
                try:
                    s = mpc.solve(x, k=k)
                    cs.append(s.cost)
                    iters[name].append(s.iterations)
                except SolveError:
                    failures[name] += 1
                    cs.append(np.nan)
                times.append(time.perf_counter() - t0)
            costs[name] = cs
            return float(np.median(times[1:]))
        return name, one

    def bare_case(solver):
        bare = BareOCP(ocp, solver)
        name = f"bare {solver}"

        def one() -> float:
            bare.reset()
            times, cs = [], []
            for x in states:
                t0 = time.perf_counter()
                _, c = bare.solve(x)
                times.append(time.perf_counter() - t0)
                cs.append(c)
            costs[name] = cs
            failures[name] = bare.failures
            iters[name] = bare.iterations
            return float(np.median(times[1:]))
        return name, one

    for solver in solvers + ["auto"]:
        name, fn = etmpc_case(solver)
        cases[name] = fn
        if solver != "auto":
            name, fn = bare_case(solver)
            cases[name] = fn
    peer_notes = {}
    caps = {}
    builders = {"do-mpc (ipopt)": do_mpc_solver, "python-control solve_ocp (SLSQP)": python_control_solver}
    for key, (label, build) in zip(("do-mpc", "python-control"), builders.items()):
        if key not in peers:
            peer_notes[label] = "not run (--quick or --no-peers)"
            continue
        if ocp.terminal_set is not None:
            peer_notes[label] = "skipped: no level-set terminal constraint in this peer's OCP"
            continue
        try:
            made = build(ocp)
        except Exception as exc:  # noqa: BLE001 - a peer that does not build is reported, not fatal
            peer_notes[label] = f"failed to build: {type(exc).__name__}: {exc}"
            continue
        if made is None:
            peer_notes[label] = "not installed"
            continue
        solve, reset = made
        few = states[:peer_steps] if "python-control" in label else states
        if "python-control" in label:
            caps[label] = peer_repeats

        def one(solve=solve, reset=reset, few=few) -> float:
            reset()
            times = []
            for x in few:
                t0 = time.perf_counter()
                solve(x)
                times.append(time.perf_counter() - t0)
            return float(np.median(times[1:]))
        cases[label] = one
        peer_notes[label] = f"{len(few)} states per repeat (the first dropped)" + (
            f", the first {caps[label]} repeats only (seconds per solve)" if label in caps else "")
    medians = interleaved(cases, repeats, caps)
    base = "bare ipopt"
    figures = {"seconds_per_solve": {c: spread(v) for c, v in medians.items()},
               "ratio_to_bare_ipopt": {c: spread(v) for c, v in ratios(medians, base).items()},
               "overhead_etmpc_over_bare": {}}
    for solver in solvers + ["auto"]:
        bare = f"bare {solver}" if solver != "auto" else f"bare {auto_chain()[0]}"  # auto's first solver
        if bare in medians:
            figures["overhead_etmpc_over_bare"][solver] = spread(ratios(medians, bare)[f"etmpc {solver}"])
    # etmpc's default setting against the fastest bare setup of each repeat (issue 13's target: <= 1.3)
    default = f"etmpc {NMPCSettings().solver}"
    bare_names = [c for c in medians if c.startswith("bare ")]
    per_repeat = np.array([medians[c] for c in bare_names], float)          # (bare setups, repeats)
    fastest = np.nanmin(per_repeat, axis=0)
    figures["default_over_fastest_bare"] = {default: spread(np.asarray(medians[default], float) / fastest)}
    fastest_names = [bare_names[i] for i in np.nanargmin(per_repeat, axis=0)]
    ref = np.asarray(costs["etmpc ipopt"], float)
    cost_diff = {c: float(np.nanmax(np.abs(np.asarray(v, float) - ref) / np.maximum(np.abs(ref), 1e-12)))
                 for c, v in costs.items() if len(v) == len(ref)}
    return {"problem": ocp.name, "states": len(states), "repeats": repeats, "figures": figures,
            "not_successful_solves_all_repeats": failures, "solves_per_case_all_repeats": repeats * len(states),
            "max_relative_cost_difference_to_etmpc_ipopt": cost_diff,
            "iterations": {c: spread(v) for c, v in iters.items() if v}, "peers": peer_notes,
            "default_setting": {"case": default, "fastest_bare_per_repeat": fastest_names}}


def run(quick: bool = False, repeats: int | None = None, steps: int | None = None,
        problems: tuple = ("unicycle", "arm"), peers: bool = True) -> tuple[dict, list, list]:
    """``(config, results, tables)`` for ``benchmarks/run.py``.

    ``quick``: the first problem only, 2 repeats over 3 states, do-mpc only as a peer (python-control's
    solve_ocp takes tens of seconds per solve); ``peers=False``: no peers.
    """
    repeats = (2 if quick else 5) if repeats is None else repeats
    steps = (3 if quick else 25) if steps is None else steps
    peer_steps, peer_repeats = 2, 2   # python-control: 2 states (1 timed) in the first 2 repeats
    which = () if not peers else ("do-mpc",) if quick else ("do-mpc", "python-control")
    build = {"unicycle": unicycle, "arm": arm}
    if quick:
        problems = problems[:1]
    results = [bench(build[p](), repeats, steps, peer_steps, which, peer_repeats) for p in problems]
    config = {"repeats": repeats, "closed_loop_states": steps, "peers": list(which),
              "python_control_states": peer_steps, "python_control_repeats": peer_repeats,
              "solvers": list(available_solvers()),
              "per_repeat_figure": "median over the states (the first, cold, dropped) of the per-solve time"}
    return config, results, tables(results)


def tables(results: list) -> list:
    out = []
    for r in results:
        f = r["figures"]
        rows = []
        for c, t in f["seconds_per_solve"].items():
            q = f["ratio_to_bare_ipopt"][c]
            solver = c.split(" ", 1)[1] if c.startswith("etmpc ") else None
            o = f["overhead_etmpc_over_bare"].get(solver) if solver else None
            rows.append([c, 1e3 * t["median"], 1e3 * t["min"], 1e3 * t["max"], q["median"], q["min"], q["max"],
                         None if o is None else o["median"], None if o is None else o["min"],
                         None if o is None else o["max"],
                         r["max_relative_cost_difference_to_etmpc_ipopt"].get(c),
                         r["iterations"].get(c, {}).get("median")])
        out.append(table(f"NMPC, {r['problem']}: {r['states']} closed-loop states, {r['repeats']} interleaved "
                         "repeats", ["case", "ms/solve median", "min", "max", "ratio to bare ipopt", "min", "max",
                                     "etmpc / bare same solver", "min", "max", "max rel. dcost vs etmpc ipopt",
                                     "iterations median"],
                         rows))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=25)
    args = parser.parse_args()
    from linear_mpc import _print

    _print(run(repeats=args.repeats, steps=args.steps)[2])


if __name__ == "__main__":
    main()
