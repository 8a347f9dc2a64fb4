"""Episodes of the hand-made and the calibrated scenario, with the evaluation's statistics."""

from __future__ import annotations

import math

import pytest

from formation_env.calibration.compare import (
    METRICS,
    ComparisonRow,
    _verdict,
    compare_scenarios,
    same_world,
)
from formation_env.errors import ScenarioError
from formation_env.presets import preset


def test_the_same_scenario_on_both_sides_shows_no_difference():
    scenario = preset("aibo-diamond")
    result = compare_scenarios(
        scenario, scenario, courses=["straight-6m"], trials=2, max_cycles=60, progress=False
    )
    assert [(r.course, r.metric) for r in result.rows] == [("straight-6m", m) for m, _ in METRICS]
    assert len(result.trials) == 4 and result.seeds == (0, 1)
    for row in result.rows:
        assert isinstance(row, ComparisonRow)
        assert row.hand_made == row.calibrated and row.difference == 0
        assert row.verdict == "no detectable difference"


@pytest.mark.parametrize(
    ("difference", "p_holm", "sign", "verdict"),
    [
        (5.0, 0.01, 1, "better"),
        (-5.0, 0.01, 1, "worse"),
        (-1.0, 0.01, -1, "better"),
        (5.0, 0.2, 1, "no detectable difference"),
        (5.0, math.nan, 1, "no detectable difference"),
    ],
)
def test_verdicts_follow_the_holm_adjusted_p_and_the_good_direction(
    difference, p_holm, sign, verdict
):
    assert _verdict(difference, p_holm, sign) == verdict


def test_one_trial_cannot_be_compared():
    scenario = preset("aibo-diamond")
    with pytest.raises(ScenarioError, match="trials"):
        compare_scenarios(scenario, scenario, trials=1)


def _with_marker_costs(costs):
    import dataclasses
    from decimal import Decimal

    from formation_env.envs.options import team_markers

    hand = preset("aibo-diamond")
    head = hand.robot_types["aibo"].sensors[0]
    sensor = dataclasses.replace(head, marker_costs={k: Decimal(v) for k, v in costs.items()})
    aibo = dataclasses.replace(hand.robot_types["aibo"], sensors=(sensor,))
    robots = tuple(
        dataclasses.replace(r, marker=c)
        for r, c in zip(hand.robots, team_markers(hand), strict=True)
    )
    return hand, hand.with_changes(robot_types={"aibo": aibo}, formation=robots)


def test_marker_costs_that_carry_the_visibility_run_in_the_measured_world():
    # The default model's palette: pink 0.88, yellow 0.96, sky blue 0.8, orange 1.
    costs = {"orange": "0", "pink": "0.128", "yellow": "0.041", "sky blue": "0.223"}
    hand, calibrated = _with_marker_costs(costs)
    world = same_world(hand, calibrated, "default")
    assert world.mismatch < 1e-9
    # 0.128 is a little more than -ln 0.88 = 0.12783: both sides lose that 0.0002 nats.
    assert world.shift < 1e-3
    assert dict(world.hand_made.marker_visibility) == pytest.approx(
        {"orange": 1.0, "pink": 0.88, "yellow": 0.96, "sky blue": 0.8}, abs=1e-3
    )
    # The calibrated side sees each colour through its marker costs, not twice.
    assert min(world.calibrated.marker_visibility.values()) > 0.998


def test_a_marker_cost_beyond_the_measured_loss_lowers_both_sides_alike():
    hand, calibrated = _with_marker_costs({"orange": "0.1"})
    world = same_world(hand, calibrated, "blob-bursts")
    assert world.mismatch < 1e-9
    assert world.shift == pytest.approx(0.1)
    assert world.hand_made.marker_visibility["orange"] == pytest.approx(math.exp(-0.1))
    assert world.calibrated.marker_visibility["orange"] == 1.0
