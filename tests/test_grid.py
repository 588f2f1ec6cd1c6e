"""run_grid: every scheme on every case, results keyed by (case, scheme), a tidy table."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import GridResult, GridRow, PeriodicTrigger, RelativeErrorTrigger, SolveError, run_grid, simulate
from etmpc import state_feedback

A, B, K = np.array([[1.1]]), np.array([[1.0]]), np.array([[-0.6]])
Q, R = np.eye(1), np.eye(1)
SCHEMES = {"periodic": PeriodicTrigger(1), "every 3rd": PeriodicTrigger(3)}
CASES = {"x0 = 1": np.array([1.0]), "x0 = -2": np.array([-2.0])}


def plant(x, u):
    return A @ x + B @ u


def run(rule, x0):
    return simulate(plant, state_feedback(K), rule, x0, 12)


def cost(r):
    return r.stage_cost(Q, R)


@pytest.fixture(scope="module")
def grid() -> GridResult:
    return run_grid(SCHEMES, CASES, run, cost=cost, metrics={"max |u|": lambda r: float(np.abs(r.u).max())})


def test_keys_rows_and_order(grid):
    assert set(grid) == {(c, s) for c in CASES for s in SCHEMES}
    assert len(grid) == 4
    assert [(r.case, r.scheme) for r in grid.rows] == [
        ("x0 = 1", "periodic"), ("x0 = 1", "every 3rd"), ("x0 = -2", "periodic"), ("x0 = -2", "every 3rd")]
    assert grid.cases == tuple(CASES) and grid.schemes == tuple(SCHEMES)
    assert all(isinstance(r, GridRow) and r.ok and r.error is None for r in grid.rows)


def test_rows_match_the_results(grid):
    for row in grid.rows:
        r = grid[(row.case, row.scheme)]
        assert row.n_evaluations == r.n_evaluations
        assert row.cost == pytest.approx(cost(r))
        assert row.final_norm == pytest.approx(float(np.linalg.norm(r.x[-1])))
        assert row["max |u|"] == pytest.approx(float(np.abs(r.u).max()))
    assert grid.row("x0 = 1", "periodic").n_evaluations == 12
    assert grid.row("x0 = 1", "every 3rd").n_evaluations == 4


def test_cost_ratio_is_to_the_baseline_of_the_same_case(grid):
    assert grid.baseline == "periodic"
    for case in CASES:
        base = grid.row(case, "periodic")
        other = grid.row(case, "every 3rd")
        assert base.cost_ratio == 1.0
        assert other.cost_ratio == other.cost / base.cost          # the same float as by hand
    other_base = run_grid(SCHEMES, CASES, run, cost=cost, baseline="every 3rd")
    assert other_base.row("x0 = 1", "every 3rd").cost_ratio == 1.0


def test_order_scheme_runs_the_first_scheme_on_every_case_first():
    calls = []

    def logged(rule, x0):
        calls.append((rule.period, float(x0[0])))
        return run(rule, x0)

    g = run_grid(SCHEMES, CASES, logged, order="scheme")
    assert calls == [(1, 1.0), (1, -2.0), (3, 1.0), (3, -2.0)]
    assert [(r.scheme, r.case) for r in g.rows][:2] == [("periodic", "x0 = 1"), ("periodic", "x0 = -2")]


def test_factories_give_a_fresh_rule_per_run():
    made = []

    def factory():
        made.append(RelativeErrorTrigger(0.5))
        return made[-1]

    run_grid({"event": factory}, CASES, run)
    assert len(made) == 2 and made[0] is not made[1]


def test_without_cost_there_is_no_ratio():
    g = run_grid(SCHEMES, CASES, run)
    assert all(r.cost is None and r.cost_ratio is None for r in g.rows)
    assert "-" in g.to_text()


def test_a_failing_run_is_reported_not_dropped():
    def flaky(rule, x0):
        if rule.period == 3 and x0[0] < 0:
            raise SolveError("OCP not solved at x = [-2.0], k = 0: status 'infeasible'", status="infeasible")
        return run(rule, x0)

    g = run_grid(SCHEMES, CASES, flaky, cost=cost)
    assert len(g.rows) == 4 and len(g) == 3
    bad = g.row("x0 = -2", "every 3rd")
    assert not bad.ok and bad.error.startswith("SolveError: OCP not solved")
    assert bad.n_evaluations is None and bad.cost is None and bad.cost_ratio is None
    assert ("x0 = -2", "every 3rd") in g.failures
    with pytest.raises(KeyError, match="failed: SolveError"):
        g[("x0 = -2", "every 3rd")]
    text = g.to_text()
    assert "error" in text.splitlines()[0] and "SolveError" in text
    # a failed baseline leaves the case's ratios empty, the other case is unaffected
    g2 = run_grid(SCHEMES, CASES, lambda rule, x0: flaky(PeriodicTrigger(3), x0) if rule.period == 1
                  else run(rule, x0), cost=cost)
    assert g2.row("x0 = -2", "every 3rd").cost_ratio is None
    assert g2.row("x0 = 1", "every 3rd").cost_ratio == 1.0


def test_other_exceptions_propagate():
    def broken(rule, x0):
        raise ZeroDivisionError("a bug, not a failed run")

    with pytest.raises(ZeroDivisionError):
        run_grid(SCHEMES, CASES, broken)


def test_to_text_is_a_table(grid):
    lines = grid.to_text().splitlines()
    assert lines[0].split()[:3] == ["case", "scheme", "solves"] and "max |u|" in lines[0]
    assert set(lines[1]) <= {"-", " "}
    assert len(lines) == 2 + len(grid.rows)
    assert str(grid) == grid.to_text()


def test_for_case_and_mapping_interface(grid):
    by_scheme = grid.for_case("x0 = 1")
    assert list(by_scheme) == list(SCHEMES)
    assert by_scheme["periodic"] is grid[("x0 = 1", "periodic")]
    assert dict(grid.items())[("x0 = -2", "every 3rd")] is grid[("x0 = -2", "every 3rd")]
    with pytest.raises(KeyError, match="no case"):
        grid.for_case("x0 = 3")
    with pytest.raises(KeyError, match="no run"):
        grid[("x0 = 3", "periodic")]
    with pytest.raises(KeyError, match="no metric"):
        grid.rows[0]["cost"]


def test_rows_are_frozen(grid):
    with pytest.raises(AttributeError):
        grid.rows[0].cost = 0.0
    with pytest.raises(TypeError):
        grid.rows[0].metrics["max |u|"] = 0.0


@pytest.mark.parametrize("kwargs, error", [
    (dict(schemes={}), ValueError),
    (dict(cases={}), ValueError),
    (dict(schemes={"x": 3}), TypeError),
    (dict(cases={1: 0.0}), TypeError),
    (dict(run=None), TypeError),
    (dict(order="diagonal"), ValueError),
    (dict(baseline="nope"), ValueError),
    (dict(cost=3.0), TypeError),
    (dict(metrics={"m": 1}), TypeError),
    (dict(catch=ValueError), TypeError),
])
def test_bad_arguments(kwargs, error):
    args = dict(schemes=SCHEMES, cases=CASES, run=run)
    args.update(kwargs)
    with pytest.raises(error):
        run_grid(args.pop("schemes"), args.pop("cases"), args.pop("run"), **args)
