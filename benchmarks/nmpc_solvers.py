"""Benchmark: NMPC solve time per solver, as ratios to IPOPT in the same run.

Not a test (the machines are shared and noisy): it prints, for the two-link arm
of Chapter 3 (same OCP as the book: N = 10, RK4 with dt = 0.1, input box,
terminal set), the median wall-clock time of one warm-started OCP solve along a
closed-loop run, for each solver this CasADi build has, and its ratio to IPOPT.
The solvers are interleaved run by run so that load changes hit all of them.

    .venv/bin/python benchmarks/nmpc_solvers.py [--repeats 3]
"""

from __future__ import annotations

import argparse

import numpy as np

from etmpc import (
    NMPCSettings,
    NonlinearMPC,
    PeriodicTrigger,
    QuadraticStageCost,
    QuadraticTerminalCost,
    available_solvers,
    models,
    simulate,
    terminal_ingredients,
)


def arm_problem():
    arm = models.ManipulatorParams()
    f = models.rk4(models.manipulator_dynamics(arm), 0.1)
    Q, R = np.diag([10.0, 10.0, 1.0, 1.0]), 0.1 * np.eye(2)
    stage = QuadraticStageCost(Q, R)
    A, B = models.linearize(f, 4, 2)
    term = terminal_ingredients(f, A, B, Q, R, stage, u_ok=lambda u: bool(np.all(np.abs(u) <= arm.tau_max)),
                                n_samples=500, seed=0)
    V = QuadraticTerminalCost(term.P)

    def build(solver: str) -> NonlinearMPC:
        return NonlinearMPC(f, 4, 2, 10, stage, V, u_bounds=(-arm.tau_max, arm.tau_max), terminal_set=V,
                            terminal_level=term.alpha_v, settings=NMPCSettings(solver=solver))

    return build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="closed-loop runs per solver (interleaved)")
    parser.add_argument("--steps", type=int, default=60, help="steps per run")
    args = parser.parse_args()
    build = arm_problem()
    solvers = [s for s in ("ipopt", "sqpmethod", "fatrop") if s in available_solvers()]
    times: dict[str, list[float]] = {s: [] for s in solvers}
    finals: dict[str, float] = {}
    x0 = np.array([np.pi / 2, 0.0, 0.0, 0.0])
    for _ in range(args.repeats):
        for s in solvers:
            mpc = build(s)
            try:
                r = simulate(mpc.step, mpc.controller(), PeriodicTrigger(1), x0, args.steps)
            except Exception as exc:  # report, do not hide
                print(f"{s}: failed ({exc})")
                continue
            times[s].extend(r.evaluation_times[1:])  # the first solve is cold
            finals[s] = float(np.linalg.norm(r.x[-1]))
    base = np.median(times["ipopt"])
    print(f"{'solver':10s} {'median ms':>10s} {'ratio to ipopt':>15s} {'final ||x||':>12s}")
    for s in solvers:
        if times[s]:
            med = np.median(times[s])
            print(f"{s:10s} {1e3 * med:10.2f} {med / base:15.2f} {finals[s]:12.2e}")


if __name__ == "__main__":
    main()
