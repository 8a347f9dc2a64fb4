"""formation_v0 against PettingZoo's checkers; determinism, options and the control-graph API."""

from __future__ import annotations

import pickle
import types

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
)

import formation_env
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, Fault


def still(env):
    """Every agent's action to stand still (and hold its pan)."""
    return {a: np.zeros(3) for a in env.agents}


CASES = [
    ("aibo-diamond", "straight-6m"),
    ("stairs-9-mixed", "turns"),
    ("aibo-triangle", "obstacles"),
]


@pytest.mark.parametrize(("scenario", "course"), CASES)
def test_parallel_api(scenario, course):
    parallel_api_test(
        formation_env.parallel_env(scenario=scenario, course=course, max_cycles=120), num_cycles=150
    )


@pytest.mark.parametrize(("scenario", "course"), CASES[:2])
def test_aec_api(scenario, course):
    api_test(formation_env.env(scenario=scenario, course=course, max_cycles=60), num_cycles=80)


def test_parallel_seed():
    parallel_seed_test(
        lambda: formation_env.parallel_env(scenario="aibo-diamond", max_cycles=100), num_cycles=100
    )


def test_max_cycles():
    module = types.SimpleNamespace(
        parallel_env=lambda **kw: formation_env.parallel_env(scenario="aibo-diamond", **kw),
        env=lambda **kw: formation_env.env(scenario="aibo-diamond", **kw),
    )
    max_cycles_test(module)


def test_render_modes():
    render_test(lambda render_mode=None: formation_env.env(render_mode=render_mode, max_cycles=20))
    env = formation_env.parallel_env(render_mode="rgb_array", max_cycles=5)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()


def _rollout(env, seed, steps=150):
    observations, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [np.concatenate([observations[a] for a in env.possible_agents])]
    for _ in range(steps):
        if not env.agents:
            break
        actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
        observations, rewards, *_ = env.step(actions)
        trace.append(
            np.concatenate(
                [observations[a] for a in env.possible_agents] + [list(rewards.values())]
            )
        )
        trace.append(env.state())
    return trace


def _noisy_env(**kwargs):
    return formation_env.parallel_env(
        scenario="aibo-diamond",
        course="turns",
        max_cycles=300,
        channel=ChannelConfig(latency=2, loss=0.3),
        random_faults={"rates": {"blind": 0.05}},
        **kwargs,
    )


def test_same_seed_same_episode_bit_for_bit():
    a, b = _noisy_env(), _noisy_env()
    for x, y in zip(_rollout(a, 7), _rollout(b, 7), strict=True):
        assert np.array_equal(x, y)
    first, second = _rollout(a, 3), _rollout(a, 3)
    assert all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert not all(
        np.array_equal(x, y) for x, y in zip(_rollout(a, 3), _rollout(a, 4), strict=False)
    )


def test_pickle_round_trip_continues_identically():
    env = _noisy_env()
    env.reset(seed=5)
    actions = {a: np.array([0.5, 0.1, -0.2], dtype=np.float32) for a in env.agents}
    for _ in range(10):
        env.step(actions)
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        out_a = env.step(actions)
        out_b = copy.step(actions)
        for x, y in zip(out_a[0].values(), out_b[0].values(), strict=True):
            assert np.array_equal(x, y)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"scenario": "no-such-preset"}, "preset"),
        ({"course": "no-such-course"}, "course"),
        ({"frobnicate": 1}, "frobnicate"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"dt": float("nan")}, "dt"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"render_width": 650}, "render_width"),
        ({"faults": [Fault("stuck-pan", "Nobody")]}, "faults[0].robot"),
        ({"big_loss": 2}, "big_loss"),
    ],
)
def test_bad_options_name_the_option(kwargs, field):
    with pytest.raises(ScenarioError) as info:
        formation_env.parallel_env(**kwargs)
    assert info.value.field == field, str(info.value)


def test_bad_dynamics_values_name_the_field():
    from formation_env.world.config import Dynamics

    with pytest.raises(ScenarioError, match=r"dynamics\.max_speed"):
        Dynamics(max_speed=-1)
    with pytest.raises(ScenarioError, match=r"dynamics\.max_pan_rate"):
        Dynamics(max_pan_rate=float("nan"))


@pytest.mark.parametrize(
    ("actions", "field"),
    [
        ({"Shayke": np.zeros(2)}, "actions['Shayke']"),
        ({"Shayke": np.array([0, 0, 2.0])}, "actions['Shayke'][2]"),
        ({"Shayke": np.array([0, np.nan, 0])}, "actions['Shayke'][1]"),
        ({"Nobody": np.zeros(3)}, "actions"),
    ],
)
def test_bad_actions_raise(actions, field):
    env = formation_env.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ScenarioError) as info:
        env.step(actions)
    assert info.value.field == field


def test_control_graph_api():
    env = formation_env.parallel_env()
    env.reset(seed=0)
    assert env.leader == "Gavri"
    assert env.assignment["Shayke"] == ("Gavri", "head")
    assert env.control_graph().legal
    obs, *_ = env.step(still(env))
    assert obs["Shayke"][3] == pytest.approx(0.69282, abs=1e-3)  # desired separation, m
    env.set_target("Shayke", "Ubu")
    assert env.assignment["Shayke"] == ("Ubu", "head")
    obs, *_ = env.step(still(env))
    assert obs["Shayke"][3] == pytest.approx(0.4, abs=1e-3)
    assert obs["Shayke"][4] == pytest.approx(np.radians(10), abs=1e-3)
    env.set_target("Ubu", "Shayke")
    assert not env.control_graph().legal  # a cycle is allowed, and reported
    with pytest.raises(ScenarioError, match="target"):
        env.set_target("Shayke", "Shayke")
    with pytest.raises(ScenarioError, match="sensor"):
        env.set_target("Shayke", "Poli", "eye")


def test_set_leader_refuses_a_robot_that_cannot_lead():
    import dataclasses

    from formation_env.presets import preset

    base = preset("aibo-diamond")
    lazy = dataclasses.replace(base.robot_types["aibo"], can_lead=False)
    robots = tuple(
        dataclasses.replace(r, type="lazy") if r.name == "Shayke" else r for r in base.robots
    )
    scenario = base.with_changes(robot_types={**base.robot_types, "lazy": lazy}, formation=robots)
    env = formation_env.parallel_env(scenario=scenario)
    env.reset(seed=0)
    with pytest.raises(ScenarioError, match=r"^leader: 'Shayke' cannot lead"):
        env.set_leader("Shayke")
    assert env.leader == "Gavri"
    env.set_leader("Ubu")
    assert env.leader == "Ubu"
    led_by_shayke = formation_env.evaluate_control_graph(
        env.monitoring_multigraph, {"Ubu": ("Shayke", 0)}, "Shayke"
    )
    with pytest.raises(ScenarioError, match=r"^leader: 'Shayke' cannot lead"):
        env.set_control_graph(led_by_shayke)
    assert env.leader == "Ubu"


def test_messages_go_through_the_channel_only():
    env = formation_env.parallel_env(channel=ChannelConfig(latency=1, loss=0.0))
    env.reset(seed=0)
    env.broadcast("Shayke", {"wait": "Shayke"})
    assert env.receive("Gavri") == []
    env.step(still(env))
    env.step(still(env))
    received = env.receive("Gavri")
    assert [m.payload for m in received] == [{"wait": "Shayke"}]
    assert env.receive("Shayke") == []
    assert env.receive("Gavri") == []


def test_stuck_pan_makes_a_follower_lose_its_target():
    # Shayke's head sticks at +90 deg (to its left) at once; Gavri is at -20 deg.
    env = formation_env.parallel_env(
        faults=[Fault("stuck-pan", "Shayke", start=0.0, angle_deg=90.0)]
    )
    env.reset(seed=0)
    lost = []
    for _ in range(30):
        _, _, _, _, infos = env.step(still(env))
        lost.append(infos["Shayke"]["frames_lost"])
    assert lost[-1] >= 25
    assert infos["Shayke"]["big_losses"] == 1
    assert ("stuck-pan", None) in infos["Shayke"]["faults"]


def test_leader_reaches_the_end_of_the_straight_course():
    env = formation_env.parallel_env(max_cycles=2000)
    env.reset(seed=0)
    steps, terminations, truncations = 0, {}, {}
    while env.agents and steps < 2000:
        _, _, terminations, truncations, _ = env.step(still(env))
        steps += 1
    assert any(terminations.values()) and not any(truncations.values())
    assert env.agents == []
    assert 6.0 / 0.12 / 0.1 * 0.9 < steps < 6.0 / 0.12 / 0.1 * 1.3


def test_control_graph_api_works_before_reset():
    env = formation_env.parallel_env()
    assert env.leader == "Gavri" and env.assignment["Ubu"] == ("Gavri", "head")
    assert env.control_graph().legal


def test_a_new_target_starts_a_fresh_loss_count():
    env = formation_env.parallel_env(
        faults=[Fault("stuck-pan", "Shayke", start=0.0, angle_deg=90.0)]
    )
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, infos = env.step(still(env))
    assert infos["Shayke"]["frames_lost"] >= 15 and infos["Shayke"]["big_losses"] == 1
    env.set_target("Shayke", "Ubu")  # also out of view of a head stuck at +90 deg
    _, _, _, _, infos = env.step(still(env))
    assert infos["Shayke"]["frames_lost"] == 1
    for _ in range(15):
        _, _, _, _, infos = env.step(still(env))
    assert infos["Shayke"]["big_losses"] == 2


def test_paused_leader_stands_still_and_drives_on_when_released() -> None:
    env = formation_env.parallel_env("aibo-diamond", max_cycles=200)
    env.reset(seed=0)
    still = {a: np.zeros(3, dtype=np.float32) for a in env.agents}
    for _ in range(20):
        env.step(still)
    lead = env.possible_agents.index(env.leader)
    moving = env.state()[lead * 10]  # state block: x first
    env.pause_leader(True)
    assert env.leader_paused
    for _ in range(30):
        env.step(still)
    x0 = env.state()[lead * 10]
    for _ in range(10):
        env.step(still)
    assert env.state()[lead * 10] == pytest.approx(x0, abs=1e-3)
    env.pause_leader(False)
    for _ in range(20):
        env.step(still)
    assert env.state()[lead * 10] > x0 + 0.05 > moving
    with pytest.raises(ScenarioError, match=r"^paused:"):
        env.pause_leader(1)
    env.reset(seed=0)
    assert not env.leader_paused


def test_has_cycle_follows_the_assignment() -> None:
    env = formation_env.parallel_env("aibo-diamond")
    assert not env.has_cycle
    env.set_target("Ubu", "Poli")
    env.set_target("Poli", "Ubu")  # Ubu and Poli now follow each other
    assert env.has_cycle and not env.control_graph().legal
    env.set_target("Poli", "Gavri")
    assert not env.has_cycle


@pytest.mark.parametrize(("scenario", "course"), CASES[:2])
def test_pettingzoo_state_test(scenario, course):
    from pettingzoo.test.state_test import state_test

    state_test(
        formation_env.env(scenario=scenario, course=course, max_cycles=60),
        formation_env.parallel_env(scenario=scenario, course=course, max_cycles=60),
        num_cycles=30,
    )
    env = formation_env.parallel_env(scenario=scenario, course=course)
    env.reset(seed=0)
    assert env.state().shape == env.state_space.shape == (10 * len(env.possible_agents) + 1,)


def test_a_head_stuck_beyond_its_limits_stays_at_the_nearest_limit():
    # One rule for stuck heads (clip_pan's): a fault angle past the pan range holds
    # the head at the limit, in the env as in clip_pan.
    env = formation_env.parallel_env(
        "aibo-diamond", faults=[Fault("stuck-pan", "Shayke", start=0.0, angle_deg=170.0)]
    )
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step({a: np.ones(3, dtype=np.float32) * -1 for a in env.agents})
    from formation_env.envs import layout

    row = obs["Shayke"]
    assert row[layout.obs_index("pan")] == pytest.approx(row[layout.obs_index("pan_max")])


def test_trail_length_zero_keeps_only_the_current_position() -> None:
    env = formation_env.parallel_env("aibo-diamond", trail_length=0)
    env.reset(seed=0)
    actions = {a: np.zeros(3, np.float32) for a in env.agents}
    for _ in range(3):
        env.step(actions)
    trails = env.snapshot().trails
    assert trails.shape == (len(env.possible_agents), 1, 2)
    np.testing.assert_array_equal(trails[:, 0], env.snapshot().positions)
