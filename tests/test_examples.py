"""The assembled examples of etmpc.examples: they assemble, every parameter is documented,
overrides work and are validated, and a short closed loop runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from etmpc import PeriodicTrigger, examples, run_grid, theory
from etmpc.examples import Case

MAKERS = {
    "arm": (examples.make_arm, examples.ArmParameters),
    "vehicle": (examples.make_vehicle, examples.VehicleParameters),
    "pendulums": (examples.make_pendulums, examples.PendulumsParameters),
    "pwa": (examples.make_pwa, examples.PWAParameters),
}


@pytest.fixture(scope="module")
def built():
    return {name: make() for name, (make, _) in MAKERS.items()}


@pytest.mark.parametrize("name", MAKERS)
def test_every_parameter_is_documented(name):
    _, params = MAKERS[name]
    fields = dataclasses.fields(params)
    assert fields
    for f in fields:
        assert f.metadata.get("doc"), f"{params.__name__}.{f.name} has no doc"
        source = f.metadata.get("source", "")
        assert source, f"{params.__name__}.{f.name} has no source"
        assert any(w in source for w in ("Section", "(", "chosen here", "printed", "read")), source
        # the generated numpydoc section names the field and its default
        assert f"{f.name} : " in params.__doc__ and repr(f.default) in params.__doc__
    assert "Parameters\n" in params.__doc__
    text = examples.describe(params())
    assert len(text.splitlines()) == len(fields)


@pytest.mark.parametrize("name", MAKERS)
def test_parameters_are_frozen_and_hashable(name, built):
    p = built[name].params
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.steps = 3
    hash(p)


@pytest.mark.parametrize("name", MAKERS)
def test_unknown_override_names_the_valid_ones(name):
    make, _ = MAKERS[name]
    with pytest.raises(TypeError, match="unknown parameter.*'steps'"):
        make(stpes=3)


@pytest.mark.parametrize("name, bad, error", [
    ("arm", dict(N=0), ValueError),
    ("arm", dict(sigma=1.5), ValueError),
    ("arm", dict(x0=(0.0, 1.0)), ValueError),
    ("arm", dict(kappa=1.0), ValueError),
    ("arm", dict(robot="heavy"), TypeError),
    ("vehicle", dict(dt=-0.1), ValueError),
    ("vehicle", dict(angle_of_view=4.0), ValueError),
    ("vehicle", dict(N=2.5), ValueError),
    ("pendulums", dict(sigma=0.0), ValueError),
    ("pendulums", dict(plant=None), TypeError),
    ("pwa", dict(norm=2), ValueError),
    ("pwa", dict(w_max="small"), TypeError),
])
def test_bad_values_are_refused(name, bad, error):
    _, params = MAKERS[name]
    with pytest.raises(error):
        params(**bad)


def test_arm_assembles_consistently(built):
    ex = built["arm"]
    p = ex.params
    assert ex.L_Z == theory.L_Z_sequence(ex.term.L_V, ex.L_f, ex.L_c, p.N)
    assert len(ex.feasibility_311) == len(ex.gamma_312) == p.N
    assert ex.gamma_max == min(ex.gamma_312) > 0
    assert ex.term.alpha >= ex.term.alpha_v > 0
    assert ex.L_f == ex.lipschitz.value and ex.L_f > 1
    assert ex.margins(1e-3).shape == (8, p.N)
    assert ex.rule.L_Z == ex.L_Z and ex.rule.feasibility == ex.feasibility_311
    np.testing.assert_allclose(ex.f(np.zeros(4), np.zeros(2)), 0.0, atol=1e-12)   # x = 0 is an equilibrium


def test_overrides_reach_the_assembly():
    ex = examples.make_arm(N=12, sigma=0.9, steps=4, terminal_samples=200, lipschitz_samples=200)
    assert ex.params.N == 12 and len(ex.L_Z) == 12 and ex.mpc_run.N == 12
    assert ex.rule.sigma == 0.9
    r = ex.run(PeriodicTrigger(1), Case())
    assert r.steps == 4 and r.n_evaluations == 4


def test_arm_short_runs_nominal_perturbed_tightened(built):
    ex = built["arm"]
    nominal = ex.run(ex.rule, Case(), steps=3)
    assert nominal.steps == 3 and np.all(nominal.w == 0)
    perturbed = ex.run(PeriodicTrigger(1), Case(1e-3), steps=3)
    assert np.all(np.linalg.norm(perturbed.w, axis=1) <= 1e-3 + 1e-15) and np.any(perturbed.w != 0)
    again = ex.run(PeriodicTrigger(1), Case(1e-3), steps=3)
    np.testing.assert_array_equal(perturbed.x, again.x)     # seeded and cold-started: reproducible
    tight = ex.run(PeriodicTrigger(1), Case(ex.gamma_max / 2, tightened=True), steps=2)
    assert tight.n_evaluations == 2
    assert ex.excursion(nominal) == 0.0


def test_vehicle_short_runs(built):
    ex = built["vehicle"]
    assert ex.w_step == pytest.approx(0.07)
    assert len(ex.L_Z) == ex.params.N
    grid = run_grid({"periodic": PeriodicTrigger(1), "event": ex.rule},
                    {"nominal": Case(), "perturbed": Case(ex.w_step)},
                    lambda rule, case: ex.run(rule, case, steps=3), order="scheme",
                    cost=lambda r: r.stage_cost(ex.Q, ex.R), metrics={"min g": ex.min_constraint})
    assert all(row.ok and row.n_evaluations >= 1 for row in grid.rows)
    assert grid.row("nominal", "periodic")["min g"] > 0
    with pytest.raises(ValueError, match="untightened"):
        ex.run(PeriodicTrigger(1), Case(0.01, tightened=True), steps=2)


def test_pendulums_short_run(built):
    ex = built["pendulums"]
    r = ex.run(ex.rule, steps=3)
    assert len(r.agents) == 2 and r.x.shape == (4, 4)
    assert ex.cost(r) == pytest.approx(sum(a.stage_cost(ex.Q, ex.R) for a in r.agents))
    assert ex.L_Z_printed[0] > ex.L_Z[0]                      # (3.36) as printed lacks the -1
    with pytest.raises(ValueError, match="no external disturbance"):
        ex.run(ex.rule, Case(0.1), steps=2)


def test_pwa_short_runs(built):
    ex = built["pwa"]
    assert ex.constants.eta == pytest.approx(0.8)
    r = ex.run(ex.rule, Case(ex.params.w_max), steps=4)
    assert r.steps == 4 and np.all(np.abs(r.w) <= ex.params.w_max)
    assert ex.mpc_tight.tightening.shape == (ex.params.N - 1,)
    with pytest.raises(ValueError, match="untightened"):
        ex.run(ex.rule, Case(0.01, tightened=True))


def test_case_validation():
    assert Case().nominal and not Case(0.1).nominal
    with pytest.raises(ValueError, match="needs gamma"):
        Case(tightened=True)
    with pytest.raises(ValueError):
        Case(-1.0)
    with pytest.raises(TypeError):
        Case(0.1, tightened="yes")
    with pytest.raises(TypeError, match="Case"):
        examples.make_pwa().run(PeriodicTrigger(1), None)
