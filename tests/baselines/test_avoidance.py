"""The followers' collision avoidance: a control barrier on the proximity readings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_env.baselines import kernels as k
from formation_env.baselines.gains import ControllerGains
from formation_env.baselines.run import run_scripted
from formation_env.envs import layout

FIELDS = np.array([layout.obs_index(f) for f in k.OBS_FIELDS], dtype=np.int64)
# max speed m/s, turn rate and pan rate rad/s, whether it can reverse (1.0: yes)
LIMITS = np.array([0.3, 1.5, 2.0, 1.0])
GAP, BEARING = layout.obs_index("obstacle_gap"), layout.obs_index("obstacle_bearing")
ROBOT_GAP, ROBOT_BEARING = layout.obs_index("robot_gap"), layout.obs_index("robot_bearing")


def _gains(**overrides) -> np.ndarray:
    g = ControllerGains(avoidance=True, **overrides)
    return np.array([float(getattr(g, name)) for name in k.GAIN_FIELDS])


def _row(gap: float, bearing: float, robot_gap: float = 0.3, robot_bearing: float = 0.0):
    o = np.zeros(layout.OBSERVATION_SIZE)
    o[GAP], o[BEARING], o[ROBOT_GAP], o[ROBOT_BEARING] = gap, bearing, robot_gap, robot_bearing
    return o


def _avoid(o, forward, turn, limits=LIMITS, **gains) -> tuple[float, float]:
    return k._avoid(o, FIELDS, _gains(**gains), limits, forward, turn)


DEFAULT = ControllerGains()


def _allowed(gap: float) -> float:
    return DEFAULT.avoid_rate * (gap - DEFAULT.avoid_margin)


commands = st.floats(-1.0, 1.0)
bearings = st.floats(-math.pi, math.pi)
gaps = st.floats(0.0, layout.PROXIMITY_RANGE)


@settings(max_examples=300, deadline=None)
@given(gap=gaps, bearing=bearings, forward=commands, turn=commands)
def test_commands_within_the_barrier_pass_unchanged(gap, bearing, forward, turn):
    v, w = forward * LIMITS[0], turn * LIMITS[1]
    d = ControllerGains().offset
    allowed = _allowed(gap)
    if abs(math.cos(bearing)) < k._ABEAM:
        allowed = max(allowed, 0.0)
    closing = v * math.cos(bearing) + d * w * math.sin(bearing)
    if closing <= allowed and v * math.cos(bearing) <= allowed:
        assert _avoid(_row(gap, bearing), forward, turn) == (forward, turn)


@settings(max_examples=300, deadline=None)
@given(gap=st.floats(ControllerGains().avoid_margin, 0.3), bearing=bearings, forward=commands,
       turn=commands)  # fmt: skip
def test_the_centre_never_closes_in_faster_than_allowed(gap, bearing, forward, turn):
    v, w = _avoid(_row(gap, bearing), forward, turn)
    assert -1.0 <= v <= 1.0 and -1.0 <= w <= 1.0
    assert v * LIMITS[0] * math.cos(bearing) <= _allowed(gap) + 1e-12


def test_head_on_it_slows_and_turns_left_to_slide_past():
    v, w = _avoid(_row(0.03, 0.0), 1.0, 0.0)
    assert v * LIMITS[0] == pytest.approx(_allowed(0.03))
    assert w > 0.0  # head on: the left tangent
    v, w = _avoid(_row(0.03, 0.0), 1.0, -0.2)
    assert w < -0.2  # leaning right already: slides right, turning harder


def test_within_the_margin_it_backs_away_unless_abeam():
    v, _ = _avoid(_row(0.0, 0.2), 0.0, 0.0)
    assert v < 0.0  # pushed back from the obstacle ahead
    v, _ = _avoid(_row(0.0, math.pi / 2 - 0.05), 0.5, 0.0)
    assert v == pytest.approx(0.0, abs=1e-12)  # abeam: stops closing in, does not back away


def test_within_the_margin_a_robot_that_cannot_reverse_stops_instead():
    forward_only = np.array([0.3, 1.5, 2.0, 0.0])
    for forward in (0.0, 0.5, 1.0):
        v, _ = _avoid(_row(0.0, 0.2), forward, 0.0, limits=forward_only)
        assert v == 0.0


def test_robots_only_with_avoid_robots_and_never_backing_away():
    o = _row(0.3, 0.0, robot_gap=0.0, robot_bearing=0.1)
    assert _avoid(o, 0.5, 0.0) == (0.5, 0.0)
    v, _ = _avoid(o, 0.5, 0.0, avoid_robots=True)
    assert v == pytest.approx(0.0, abs=1e-12)
    assert _avoid(o, 0.0, 0.0, avoid_robots=True) == (0.0, 0.0)
    # towards a robot the speed is cut without turning aside; towards an obstacle it slides
    v, w = _avoid(_row(0.3, 0.0, robot_gap=0.02, robot_bearing=0.0), 1.0, 0.1, avoid_robots=True)
    assert v * LIMITS[0] == pytest.approx(_allowed(0.02)) and w == pytest.approx(0.1)
    v, w = _avoid(_row(0.02, 0.0), 1.0, 0.1)
    assert w > 0.1


def test_avoidance_is_off_by_default_and_in_the_bundle():
    from formation_env.baselines.policy import split_params

    assert ControllerGains().avoidance is False and ControllerGains().avoid_robots is False
    gains, _ = split_params("dynamic", {"formation_aids": True})
    assert gains["avoidance"] is True and gains["avoid_robots"] is True


def test_the_diamond_passes_the_pole_without_touching_it():
    """Without the barrier the diamond's followers run into the pole or each other; with it not."""
    kept = run_scripted(
        "dynamic", "aibo-diamond", "pillars", seed=1,
        policy_params={"formation_aids": True, "avoid_robots": True},
    )  # fmt: skip
    bumped = run_scripted(
        "dynamic", "aibo-diamond", "pillars", seed=1,
        policy_params={"formation_aids": True, "avoidance": False},
    )  # fmt: skip
    assert kept.metrics["collisions"] == 0 and kept.metrics["hidden_target_steps"] > 0
    assert bumped.metrics["collisions"] > 0


@pytest.mark.parametrize("course", ["straight-6m", "turns", "obstacles", "pillars"])
@pytest.mark.parametrize("scenario", ["aibo-triangle", "square-8-mixed"])
def test_the_aided_baseline_keeps_these_teams_off_everything(scenario, course):
    """With the aids these teams never touch; the plain controller touches on some course."""
    from formation_env.baselines.batch import run_scripted_batch

    seeds = [1, 2, 3]
    aided = run_scripted_batch(
        "dynamic", scenario, course, seeds, policy_params={"formation_aids": True}
    )
    assert [r.metrics["collisions"] for r in aided] == [0, 0, 0]


@pytest.mark.parametrize("scenario", ["aibo-triangle", "square-8-mixed"])
def test_the_plain_controller_touches_on_pillars(scenario):
    from formation_env.baselines.batch import run_scripted_batch

    plain = run_scripted_batch("dynamic", scenario, "pillars", [1, 2, 3])
    assert sum(r.metrics["collisions"] for r in plain) > 0
