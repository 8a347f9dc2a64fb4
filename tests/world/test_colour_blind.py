"""The colour-blind fault: a sensor never detects targets of one marker colour."""

from __future__ import annotations

import numpy as np
import pytest

import formation_env
from formation_env.baselines.run import run_scripted
from formation_env.envs.options import MARKER_PALETTE, robot_marker, team_markers
from formation_env.errors import ScenarioError
from formation_env.presets import preset
from formation_env.world.config import FAULT_KINDS, Fault, RandomFaults
from formation_env.world.faults import FaultState

NAMES = ["a", "b", "c"]
SENSORS = [["head"], ["s1", "s2"], ["head"]]
MARKERS = ["red", "blue", "red"]


def state(faults: list[Fault]) -> FaultState:
    return FaultState(NAMES, SENSORS, faults, None, np.random.default_rng(0), 0.1, MARKERS)


def test_spec_parses_the_colour_and_the_times() -> None:
    assert Fault.from_spec("colour-blind:Shayke/head:red@4+2") == Fault(
        "colour-blind", "Shayke", 4.0, 2.0, None, "head", "red"
    )
    assert Fault.from_spec("colour-blind:Shayke:sky blue").colour == "sky blue"


@pytest.mark.parametrize(
    ("fault", "field"),
    [
        (lambda: Fault.from_spec("colour-blind:Shayke"), "fault.colour"),
        (lambda: Fault("blind", "a", duration=1.0, colour="red"), "fault.colour"),
        (lambda: Fault.from_spec("colour-blind:Shayke:red:3"), "fault"),
    ],
)
def test_bad_colour_faults_name_the_field(fault, field) -> None:
    with pytest.raises(ScenarioError) as info:
        fault()
    assert str(info.value).startswith(f"{field}:")


def test_colour_blind_is_never_random() -> None:
    assert "colour-blind" not in FAULT_KINDS
    with pytest.raises(ScenarioError, match=r"random_faults\.rates"):
        RandomFaults({"colour-blind": 1.0})


def test_hides_exactly_the_targets_of_its_colour_from_its_sensor() -> None:
    s = state([Fault("colour-blind", "b", start=1.0, duration=2.0, sensor="s2", colour="red")])
    on_s2 = np.array([0, 1, 0])
    targets = np.array([1, 0, 1])  # b follows a (red)
    s.step(0.5, np.zeros(3), on_s2)
    assert s.working(on_s2, targets).tolist() == [True, True, True]
    s.step(1.5, np.zeros(3), on_s2)
    assert s.working(on_s2, targets).tolist() == [True, False, True]
    assert s.working(on_s2, np.array([1, 2, 1])).tolist() == [True, False, True]  # c: red too
    assert s.working(on_s2, np.array([1, -1, 1])).tolist() == [True, True, True]  # no target
    assert s.working(np.array([0, 0, 0]), targets).tolist() == [True, True, True]  # s1 sees red
    assert s.working(on_s2).tolist() == [True, True, True]  # without targets: the sensor works
    assert s.active_faults() == [("b", "colour-blind", "s2")]
    s.step(3.0, np.zeros(3), on_s2)
    assert s.working(on_s2, targets).tolist() == [True, True, True]


def test_unknown_colour_lists_the_known_ones() -> None:
    with pytest.raises(ScenarioError) as info:
        state([Fault("colour-blind", "a", colour="green")])
    assert str(info.value).startswith("faults[0].colour:")
    assert "['blue', 'red']" in str(info.value)


def test_markers_default_to_the_palette_by_id() -> None:
    scenario = preset("aibo-diamond")
    assert team_markers(scenario) == tuple(c for c, _ in MARKER_PALETTE[: len(scenario.robots)])
    assert robot_marker(scenario, 0) == MARKER_PALETTE[0][0]


def test_env_rejects_an_unknown_colour_by_field() -> None:
    with pytest.raises(ScenarioError) as info:
        formation_env.parallel_env(faults=[Fault.from_spec("colour-blind:Shayke:red")])
    assert str(info.value).startswith("faults[0].colour:")
    assert "orange" in str(info.value)


def test_a_colour_blind_follower_loses_its_target_and_episodes_repeat() -> None:
    scenario = preset("aibo-diamond")
    names = [r.name for r in scenario.robots]
    env = formation_env.parallel_env(faults=[Fault("colour-blind", "Shayke", colour="orange")])
    env.reset(seed=0)
    target = env.assignment["Shayke"][0]
    assert robot_marker(scenario, names.index(target)) == "orange"
    for _ in range(30):
        _, _, _, _, infos = env.step({a: np.zeros(3, np.float32) for a in env.agents})
    assert infos["Shayke"]["frames_lost"] >= 29
    first = run_scripted("dynamic", faults=["colour-blind:Shayke:orange"], seed=3, max_cycles=200)
    again = run_scripted("dynamic", faults=["colour-blind:Shayke:orange"], seed=3, max_cycles=200)
    assert first.metrics == again.metrics
