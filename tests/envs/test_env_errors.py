"""formation_v0's answers to misuse: reset first, known agents, every action, in the box."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import formation_env
from formation_env.errors import ResetNeededError, ScenarioError, UnknownAgentError
from formation_env.presets import preset
from formation_env.scenario_io import scenario_from_dict, scenario_to_dict

FOLLOWERS = ["Ubu", "Poli", "Shayke"]  # aibo-diamond; Gavri leads


def started(**options):
    env = formation_env.parallel_env(**options)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("call", ["state", "render", "snapshot", "broadcast", "pause_leader"])
def test_use_before_reset_says_to_call_reset(call):
    env = formation_env.parallel_env(render_mode="rgb_array")
    args = {"broadcast": ("Ubu", "hello")}.get(call, ())
    with pytest.raises(ResetNeededError, match=rf"^{call}: call reset\(\) first$") as info:
        getattr(env, call)(*args)
    assert isinstance(info.value, gymnasium.error.ResetNeeded)
    assert isinstance(info.value, ScenarioError)


def test_step_before_reset_and_after_the_end_say_to_call_reset():
    env = formation_env.parallel_env(max_cycles=1)
    zeros = dict.fromkeys(env.possible_agents, np.zeros(3))
    with pytest.raises(ResetNeededError, match=r"^step: call reset\(\) first$"):
        env.step(zeros)
    env.reset(seed=0)
    env.step(zeros)
    with pytest.raises(ResetNeededError, match=r"^step: the episode is over; call reset\(\)$"):
        env.step(zeros)


@pytest.mark.parametrize("space", ["observation_space", "action_space"])
def test_an_unknown_agent_is_a_key_error_listing_the_agents(space):
    env = formation_env.parallel_env()
    with pytest.raises(KeyError) as info:
        getattr(env, space)("Bob")
    assert isinstance(info.value, UnknownAgentError)
    assert str(info.value) == (
        "agent: unknown agent 'Bob'; agents are ['Gavri', 'Ubu', 'Poli', 'Shayke']"
    )


def test_missing_actions_are_an_error_naming_the_agents():
    env = started()
    with pytest.raises(ScenarioError, match=r"^actions: no action for Poli, Shayke;"):
        env.step({"Gavri": np.zeros(3), "Ubu": np.zeros(3)})


def test_the_leader_may_be_left_out_and_its_drive_is_not_checked():
    """Its forward speed and turn rate are ignored, so a NaN there is harmless."""
    a, b = started(), started()
    followers = {name: np.array([0.5, -0.2, 0.3]) for name in FOLLOWERS}
    out_a = a.step(followers)
    out_b = b.step({**followers, "Gavri": np.array([np.nan, 7.0, 0.0])})
    for x, y in zip(out_a[0].values(), out_b[0].values(), strict=True):
        assert np.array_equal(x, y)
    with pytest.raises(ScenarioError, match=r"^actions\['Gavri'\]\[2\]: the pan rate"):
        b.step({**followers, "Gavri": np.array([0.0, 0.0, 1.5])})


def test_a_driving_leader_must_act():
    env = started(leader_agent=True)
    with pytest.raises(ScenarioError, match=r"^actions: no action for Gavri;"):
        env.step(dict.fromkeys(FOLLOWERS, np.zeros(3)))


def test_values_a_rounding_error_outside_the_box_are_clipped():
    a, b = started(), started()
    over = {name: np.array([1 + 1e-7, -1 - 1e-7, 1.0], dtype=np.float32) for name in a.agents}
    edge = {name: np.array([1.0, -1.0, 1.0]) for name in a.agents}
    for x, y in zip(a.step(over)[0].values(), b.step(edge)[0].values(), strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(a.state(), b.state())


@pytest.mark.parametrize(
    ("action", "field", "fragment"),
    [
        ([1 + 1e-5, 0, 0], "actions['Ubu'][0]", "forward speed must be a number in [-1, 1]"),
        ([0, -3, 0], "actions['Ubu'][1]", "got -3.0"),
        ([0, 0, np.inf], "actions['Ubu'][2]", "got inf"),
        ([0, np.nan, 0], "actions['Ubu'][1]", "got nan"),
        ([0, 0], "actions['Ubu']", "expected shape (3,), got (2,)"),
        (0.5, "actions['Ubu']", "expected shape (3,), got ()"),
        ([[0, 0, 0]], "actions['Ubu']", "expected shape (3,), got (1, 3)"),
        (["a", 0, 0], "actions['Ubu']", "expected 3 numbers"),
        (None, "actions['Ubu']", "expected shape (3,), got ()"),
    ],
)
def test_bad_actions_name_agent_index_and_value(action, field, fragment):
    env = started()
    actions = {**dict.fromkeys(env.agents, np.zeros(3)), "Ubu": action}
    with pytest.raises(ScenarioError) as info:
        env.step(actions)
    assert info.value.field == field
    assert fragment in str(info.value)


def test_aec_reports_a_bad_action_at_the_agent_that_gave_it():
    env = formation_env.env()
    env.reset(seed=0)
    assert env.agent_selection == "Gavri"
    env.step(np.zeros(3))
    assert env.agent_selection == "Ubu"
    with pytest.raises(ScenarioError, match=r"^actions\['Ubu'\]\[1\]"):
        env.step(np.array([0.0, 2.0, 0.0]))
    assert env.agent_selection == "Ubu"  # it may try again
    for _ in FOLLOWERS:
        env.step(np.zeros(3))
    assert env.agent_selection == "Gavri"


@pytest.mark.parametrize(
    ("seed", "options", "field"),
    [
        (-1, None, "seed"),
        (1.5, None, "seed"),
        ("1", None, "seed"),
        (0, ["x"], "options"),
    ],
)
def test_bad_reset_arguments_name_the_field(seed, options, field):
    env = formation_env.parallel_env()
    with pytest.raises(ScenarioError) as info:
        env.reset(seed=seed, options=options)
    assert info.value.field == field


def test_reset_ignores_option_keys_with_a_warning():
    a, b = formation_env.parallel_env(), formation_env.parallel_env()
    with pytest.warns(UserWarning, match=r"reset\(\) takes no options, ignoring \['max_cycles'\]"):
        a.reset(seed=1, options={"max_cycles": 3})
    b.reset(seed=1)
    assert np.array_equal(a.state(), b.state())


def test_reset_accepts_empty_options_and_numpy_seeds():
    a, b = formation_env.parallel_env(), formation_env.parallel_env()
    a.reset(seed=np.int64(4), options={})
    b.reset(seed=4)
    assert np.array_equal(a.state(), b.state())


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"channel": {"latncy": 1}}, "channel.latncy"),
        ({"channel": {"latency": -1}}, "channel.latency"),
        ({"random_faults": {"rate": 1}}, "random_faults.rate"),
        ({"faults": [{"robot": "Ubu", "kind": "bogus"}]}, "faults[0].kind"),
        ({"faults": [{"robot": "Ubu"}]}, "faults[0]"),
        ({"course": {"waypoints": [(0, 0), (1, 0)], "sped": 1}}, "course.sped"),
    ],
)
def test_options_given_as_mappings_name_the_bad_key(options, field):
    with pytest.raises(ScenarioError) as info:
        formation_env.parallel_env(**options)
    assert info.value.field == field, str(info.value)


def test_options_repr_names_the_scenario_instead_of_printing_it():
    text = repr(formation_env.parallel_env("stairs-9-mixed").options)
    assert text.startswith("EnvOptions(scenario='stairs-9-mixed', course='straight-6m', ")
    assert "RobotType" not in text


def diamond_with_shayke_at(x):
    data = scenario_to_dict(preset("aibo-diamond"))
    data["robots"][3].update(position=[x, -236.96])
    return scenario_from_dict(data)


def test_overlapping_bodies_are_a_world_error_naming_both_robots():
    scenario = diamond_with_shayke_at(651.04 + 299)  # 299 mm right of Gavri, radii 150 mm
    fe_graph = formation_env.control_graph(formation_env.monitoring_multigraph(scenario))
    assert fe_graph.legal  # the graphs accept it (a radius is also an occlusion radius)
    with pytest.raises(ScenarioError) as info:
        formation_env.parallel_env(scenario=scenario)
    assert info.value.field == "robots[3].position"
    message = str(info.value)
    assert "Shayke" in message and "Gavri" in message
    assert "299 mm apart" in message and "radii 300 mm" in message


@pytest.mark.parametrize("x", [951.04, 951.0399999999999])  # exactly touching, then rounded
def test_touching_bodies_are_accepted_by_the_world(x):
    env = formation_env.parallel_env(scenario=diamond_with_shayke_at(x))
    env.reset(seed=0)
    assert env.agents
