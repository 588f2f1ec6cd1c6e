"""Tests of etmpc.analysis.readings: the readings explorer of the fidelity pass."""

from __future__ import annotations

import numpy as np
import pytest

from etmpc import Axis, explore_readings, matrix_misprints, scalar_misprints
from etmpc.ledger import Printed


def test_scalar_misprints_are_systematic():
    v = scalar_misprints("0.2934")
    assert v["as printed"] == 0.2934
    assert v["minus sign lost or gained"] == -0.2934
    assert v["digit 2 ('2') lost"] == 0.934
    assert v["decimal point lost"] == 2934.0
    assert v["decimal point moved right"] == 2.934
    assert v["digits 29 transposed"] == 0.9234
    assert len(set(v.values())) == len(v)          # each value once
    assert scalar_misprints("-1.5")["minus sign lost or gained"] == 1.5
    with pytest.raises(ValueError, match="not a printed number"):
        scalar_misprints("abc")


def test_matrix_misprints():
    v = matrix_misprints(np.eye(2))
    assert "identity read as ones" in v and np.array_equal(v["as printed"], np.eye(2))
    w = matrix_misprints([[1.0, 2.0], [0.0, 3.0]], structure=False)
    assert np.array_equal(w["transposed"], [[1.0, 0.0], [2.0, 3.0]])
    assert np.array_equal(w["entry (1, 0): zero read for a one"], [[1.0, 2.0], [1.0, 3.0]])
    assert np.array_equal(w["entry (0, 1): minus sign lost or gained"], [[1.0, -2.0], [0.0, 3.0]])
    # as printed + ones (transpose is equal)
    assert len(matrix_misprints(np.eye(2), entries=False, structure=False)) == 2
    # + the antidiagonal (rows exchanged) and the sign of either row (equal variants kept once)
    assert len(matrix_misprints(np.eye(2), entries=False)) == 5


def _square(x, root):
    return np.sqrt(x) if root else x


def test_literal_hit_is_reproduced():
    rep = explore_readings(lambda x, root: _square(x, root), [Axis("x", {"printed": 0.25}),
                                                          Axis("root", {"as printed": True, "no root": False})],
                           Printed("0.50"), claim="sqrt(x)")
    assert rep.literal.hit and rep.verdict().status == "reproduced"
    assert rep.verdict().reading["best"] == "literal (as printed)"


def test_a_rare_non_literal_hit_is_reading_dependent():
    # the printed formula lacks a root: only the reading with the root reproduces 0.5
    rep = explore_readings(lambda formula: 0.25 ** (0.5 if formula else 1.0),
                           [Axis("formula", {"as printed": False, "with a square root": True})],
                           Printed("0.50"))
    v = rep.verdict()
    assert v.status == "reading-dependent"
    assert "formula: with a square root" in v.evidence and "not under the printed data" in v.evidence
    assert rep.chance < 0.1


def test_hits_explained_by_chance_are_not_evidence():
    # many distinct values densely around the printed one: hits are expected by chance
    values = {f"v{i}": 0.4 + 0.001 * i for i in range(300)}
    rep = explore_readings(lambda v: v, [Axis("v", {"literal": 10.0, **values})], Printed("0.45"))
    assert rep.hits and rep.chance > 0.1
    v = rep.verdict()
    assert v.status == "differs" and "chance" in v.evidence


def test_no_hit_names_the_closest_and_counts_failures():
    def f(k):
        if k == "bad":
            raise np.linalg.LinAlgError("singular")
        return {"a": 0.36, "b": 0.35}[k]

    rep = explore_readings(f, [Axis("k", {"a": "a", "b": "b", "bad": "bad"})], Printed("0.2934"))
    v = rep.verdict()
    assert v.status == "differs" and "closest: 'k: b'" in v.evidence
    assert len(rep.failed) == 1 and "1 failed" in rep.summary()
    assert "fails" not in rep.to_text().splitlines()[2]


def test_categorical_claim_with_chance_model():
    rep = explore_readings(lambda mu: 3 if mu > 1.2 else 1, [Axis("mu", {"printed": 0.29, "big": 1.3})],
                           "every three steps", matches=lambda v: v == 3, p_single=0.1)
    assert rep.verdict().status == "reading-dependent" or rep.chance >= 0.1
    rep2 = explore_readings(lambda mu: 1, [Axis("mu", {"printed": 0.29})], "every three steps",
                            matches=lambda v: v == 3)
    assert rep2.verdict().status == "qualitative-mismatch" and rep2.chance is None


def test_every_reading_failing_is_an_error():
    def refuses(a):
        raise ValueError(f"reading {a} is outside the model's hypotheses")

    with pytest.raises(RuntimeError, match="every reading failed"):
        explore_readings(refuses, [Axis("a", {"x": 1})], Printed("1.0"))
    # a programming error (a wrong keyword) is not a failed reading: it propagates
    with pytest.raises(TypeError, match="unexpected keyword"):
        explore_readings(lambda wrong_name: 1.0, [Axis("a", {"x": 1})], Printed("1.0"))


def test_bad_arguments():
    with pytest.raises(TypeError, match="axes"):
        explore_readings(lambda: 1.0, [], Printed("1.0"))
    with pytest.raises(ValueError, match="distinct"):
        explore_readings(lambda a: 1.0, [Axis("a", {"x": 1}), Axis("a", {"y": 2})], Printed("1.0"))
    with pytest.raises(ValueError, match="repeated labels"):
        Axis("a", [("x", 1), ("x", 2)])
    with pytest.raises(ValueError, match="probability"):
        explore_readings(lambda a: 1, [Axis("a", {"x": 1})], "c", matches=bool, p_single=2.0)


def test_matrix_misprints_include_misread_layouts():
    v = matrix_misprints(np.array([[1.0, 2.0], [3.0, 4.0]]), entries=False)
    assert v["rows exchanged"].tolist() == [[3.0, 4.0], [1.0, 2.0]]
    assert v["columns exchanged"].tolist() == [[2.0, 1.0], [4.0, 3.0]]
    assert v["sign of row 2"].tolist() == [[1.0, 2.0], [-3.0, -4.0]]
    assert v["sign of the off-diagonal pair (0, 1)"].tolist() == [[1.0, -2.0], [-3.0, 4.0]]
    assert v["off-diagonal entries lost"].tolist() == [[1.0, 0.0], [0.0, 4.0]]
    assert "rows exchanged" not in matrix_misprints(np.eye(2) * 3, entries=False, structure=False)


def _grid(a, b, c):
    """a changes the value, b only together with a = 'a2', c never."""
    return 1.0 + a + (b if a == 2.0 else 0.0) + 0 * c


AXES = (Axis("a", {"a0": 0.0, "a1": 1.0, "a2": 2.0}), Axis("b", {"b0": 0.0, "b1": 0.5}),
        Axis("c", {"c0": 0.0, "c1": 1.0}))


def test_departure_counts_partition_the_grid_with_their_own_chance():
    rep = explore_readings(_grid, AXES, "3.5")
    rows = {r.departures: r for r in rep.by_departures}
    assert sum(r.tried for r in rows.values()) == len(rep.readings) == 12
    assert [rows[k].tried for k in (0, 1, 2, 3)] == [1, 4, 5, 2]
    assert rows[2].hits == 1 and rows[3].hits == 1 and rows[0].hits == 0   # 3.5 = a2 + b1 (+ c1)
    assert all(r.chance is not None and r.chance >= 0 for r in rows.values())
    assert "departures" in rep.departures_text()


def test_axis_effects_find_the_inert_axis_and_the_interaction():
    rep = explore_readings(_grid, AXES, "3.5")
    eff = {e.axis: e for e in rep.effects}
    assert rep.inert_axes == ("c",)
    assert eff["a"].alone == 3 and eff["a"].changed == eff["a"].lines == 4
    # b changes nothing one at a time (a at its literal 0) but does where a = 2
    assert eff["b"].alone == 1 and eff["b"].changed == 2 and eff["b"].lines == 6
    assert "changes nothing" in rep.effects_text()


def test_a_failed_reading_is_an_outcome_of_its_own_for_the_effects():
    def f(a, b, c):
        if b == 0.5:
            raise ValueError("no loop")
        return 1.0 + 0 * a + 0 * c
    rep = explore_readings(f, AXES, "1")
    assert dict((e.axis, e.inert) for e in rep.effects) == {"a": True, "b": False, "c": True}


def test_a_value_format_keeps_rounding_noise_out_of_the_table():
    from etmpc import fmt_small

    axes = (Axis("a", {"lit": 1.0, "exact": 0.0}),)
    rep = explore_readings(lambda a: a * 0.5 + (1 - a) * 5e-16, axes, "tiny", claim="err",
                           matches=lambda v: v < 1e-8, distance=lambda v: v, fmt=lambda v: fmt_small(v, spec=".4g"))
    assert "< 1e-12" in rep.to_text() and "5e-16" not in rep.to_text()
    with pytest.raises(TypeError, match="fmt"):
        explore_readings(lambda a: a, axes, "1", fmt="%.3g")
