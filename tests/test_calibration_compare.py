"""Episodes of the hand-made and the calibrated scenario, with the evaluation's statistics."""

from __future__ import annotations

import math

import pytest

from formation_env.calibration.compare import METRICS, ComparisonRow, _verdict, compare_scenarios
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
