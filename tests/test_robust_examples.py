"""The declared choices of Chapters 1 and 2 and their one-point runs (issue 22)."""

from __future__ import annotations

from etmpc.analysis import as_mapping, robust_design
from etmpc.examples import readings_ch02 as rd
from etmpc.examples.chapter1 import CH1_CHOICES, algorithms_metrics
from etmpc.examples.chapter3_arm import ARM_CHOICES
from etmpc.examples.chapter3_vehicle import VEHICLE_CHOICES
from etmpc.examples.sweeps import SWEEPS
from etmpc.examples.theorem2 import THM2_CHOICES, theorem2_metrics
from etmpc.ledger import Printed


def test_every_value_of_the_examples_is_declared_with_alternatives():
    for choices in (CH1_CHOICES, THM2_CHOICES, VEHICLE_CHOICES, ARM_CHOICES, rd.pattern_choices(0.2934)):
        assert all(c.source in ("chosen", "reading") and c.alternatives and c.why for c in choices)


def test_the_designs_are_deterministic_and_start_at_the_defaults():
    for choices in (CH1_CHOICES, THM2_CHOICES, VEHICLE_CHOICES):
        assert robust_design(choices).values(0) == as_mapping(choices)
    cached = robust_design(CH1_CHOICES, n_joint=8, morris_trajectories=2)
    assert cached is robust_design(CH1_CHOICES, n_joint=8, morris_trajectories=2)
    from etmpc.analysis.robust import _robust_design
    assert cached.points == _robust_design(CH1_CHOICES, 8, 2, 0).points


def test_the_default_points_give_the_pages_runs():
    ch1 = algorithms_metrics(1, **as_mapping(CH1_CHOICES))
    assert ch1["holds"] == 1.0 and ch1["saved"] == 9.0          # 51 vs 60 solves on the Chapter 1 page
    thm2 = theorem2_metrics(0, **as_mapping(THM2_CHOICES))
    assert thm2["rearranged stabilises"] == 1.0 and thm2["rearranged solves"] == 80.0
    assert thm2["printed stabilises"] == 0.0


def test_the_sweeps_cover_every_point_of_their_designs():
    for name, choices, design in (("ch01_alg2_choices", CH1_CHOICES, (8, 2)),
                                  ("ch02_thm2_choices", THM2_CHOICES, (12, 3)),
                                  ("ch03_vehicle_choices", VEHICLE_CHOICES, (8, 2)),
                                  ("ch03_arm_choices", ARM_CHOICES, (8, 2))):
        points = robust_design(choices, n_joint=design[0], morris_trajectories=design[1]).points
        assert len(SWEEPS[name].grid[0][1]) == len(points)
    assert len(SWEEPS["ch01_alg2_choices"].seeds) >= 20 and len(SWEEPS["ch03_vehicle_choices"].seeds) >= 20


def test_every_three_steps_fails_over_the_choices_with_the_printed_data():
    rv = rd.robust_pattern(Printed("0.2934"))
    assert rv.status == "fails" and rv.failed == 0
