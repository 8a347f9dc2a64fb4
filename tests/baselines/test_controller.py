"""The scripted separation-bearing controller: formation quality, edge cases, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_env
from formation_env.baselines.controller import ControllerGains, FormationController
from formation_env.envs import layout
from formation_env.errors import ScenarioError

WARM_UP = 5.0  # s: quality is measured after this


def episode(preset, course, seed, law="l-psi", zero=False, switch=None):
    """Run an episode; return per follower-step (in formation, distance, position error), infos."""
    env = formation_env.parallel_env(preset, course=course, max_cycles=1500)
    controller = FormationController(env, law=law)
    obs, infos = env.reset(seed=seed)
    controller.reset()
    rows, errors, step = [], [], 0
    while env.agents:
        if switch is not None and step == switch[0]:
            env.set_target(*switch[1:])
        actions = controller.act(obs)
        if zero:
            actions = {a: np.zeros(3, dtype=np.float32) for a in actions}
        obs, _, _, _, infos = env.step(actions)
        step += 1
        for agent, info in infos.items():
            if info["target"] is None:
                continue
            errors.append((step, agent, info["position_error_m"]))
            if step * env.options.dt > WARM_UP:
                rows.append(
                    (
                        info["in_distance"] and info["in_angle"],
                        info["distance_error_m"],
                        info["position_error_m"],
                    )
                )
    return np.array(rows, dtype=np.float64), infos, errors


# Measured (seeds 0-2): straight-6m 1.00 for both laws; turns 0.73-0.76 for both laws.
# Zero actions: 0.0 on both courses.
STRAIGHT_BAR = 0.95
TURNS_BAR = 0.70


@pytest.mark.parametrize("law", ["l-psi", "vtp"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_straight_diamond_keeps_formation(law, seed):
    rows, _, _ = episode("aibo-diamond", "straight-6m", seed, law)
    assert rows[:, 0].mean() >= STRAIGHT_BAR


def test_zero_policy_fails_the_bars():
    rows, _, _ = episode("aibo-diamond", "straight-6m", 0, zero=True)
    assert rows[:, 0].mean() < STRAIGHT_BAR
    rows, _, _ = episode("aibo-diamond", "turns", 0, zero=True)
    assert rows[:, 0].mean() < TURNS_BAR


@pytest.mark.parametrize("law", ["l-psi", "vtp"])
@pytest.mark.parametrize("seed", [0, 1])
def test_turns_diamond_keeps_formation(law, seed):
    rows, _, _ = episode("aibo-diamond", "turns", seed, law)
    assert rows[:, 0].mean() >= TURNS_BAR


# Mean position error after the warm-up, m (seeds 0-2): stairs-9 straight-6m 0.54 (old
# controller without course filter, view keeping and prior speed: 1.10; zero actions: 1.57);
# square-8-mixed straight-6m 0.035 (old: 0.59; zero actions: 2.37).
LARGE_BARS = {"stairs-9": 0.8, "square-8-mixed": 0.2}


@pytest.mark.parametrize("preset", sorted(LARGE_BARS))
def test_large_presets_follow_the_leader(preset):
    # Narrow pan ranges and sight lines that clear other robots by 2 cm: followers
    # must keep their targets in view and coast on the course when they lose them.
    rows, _, _ = episode(preset, "straight-6m", 0)
    zero, _, _ = episode(preset, "straight-6m", 0, zero=True)
    assert rows[:, 2].mean() < LARGE_BARS[preset] < zero[:, 2].mean()


def test_align_law_keeps_the_triangle():
    rows, _, _ = episode("triangle-7-type4", "straight-6m", 0, law="align")
    assert rows[:, 0].mean() >= STRAIGHT_BAR  # measured 1.00; zero actions 0.67


@pytest.mark.parametrize("law", ["l-psi", "vtp"])
def test_obstacles_course_ends_near_the_edges(law):
    _, infos, _ = episode("aibo-diamond", "obstacles", 0, law)
    assert max(info["position_error_m"] for info in infos.values()) < 1.0  # zero actions: 4.4


def test_new_edge_is_re_estimated():
    # Without restarting its estimate, Shayke would place itself relative to Gavri
    # with the offset of its new edge to Ubu: 0.36 m off.
    _, infos, errors = episode("aibo-diamond", "straight-6m", 0, switch=(100, "Shayke", "Ubu"))
    assert infos["Shayke"]["target"] == "Ubu"
    after = [e for step, agent, e in errors if agent == "Shayke" and step > 150]
    assert np.mean(after) < 0.1
    assert infos["Shayke"]["position_error_m"] < 0.15


def test_restart_on_edge_change_and_pan_toward_new_target():
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    controller = FormationController(env)
    obs, _ = env.reset(seed=0)
    controller.act(obs)
    assert controller.trackers["Shayke"].has_track
    env.set_target("Shayke", "Poli")
    obs, *_ = env.step(controller.act(obs))
    o = obs["Shayke"]
    new_bearing = float(o[layout.obs_index("desired_bearing")])
    o = o.copy()
    o[layout.obs_index("detected")] = 0.0
    action = controller.act({"Shayke": o})["Shayke"]
    assert not controller.trackers["Shayke"].has_track
    assert action[0] == action[1] == 0.0
    pan = float(o[layout.obs_index("pan")])
    assert np.sign(action[2]) == np.sign(new_bearing - pan)


def test_halted_robot_stops_but_pans_and_leader_gets_zeros():
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    controller = FormationController(env)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(controller.act(obs))
    o = obs["Ubu"].copy()
    pan_i = layout.obs_index("pan")
    o[pan_i] = float(o[layout.obs_index("bearing")]) - 0.4  # target 0.4 rad left of the axis
    actions = controller.act({**obs, "Ubu": o}, halted={"Ubu"})
    assert actions["Ubu"][0] == 0.0 and actions["Ubu"][1] == 0.0
    assert actions["Ubu"][2] > 0.0
    assert actions[env.leader].tolist() == [0.0, 0.0, 0.0]
    assert np.any(actions["Poli"][:2] != 0.0)  # not halted


_VALUES = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=32)


@settings(max_examples=200, deadline=None)
@given(
    vectors=st.lists(
        st.lists(_VALUES, min_size=layout.OBSERVATION_SIZE, max_size=layout.OBSERVATION_SIZE),
        min_size=1,
        max_size=6,
    ),
    law=st.sampled_from(["align", "l-psi", "vtp"]),
    halted=st.booleans(),
)
def test_actions_always_valid(vectors, law, halted):
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    controller = FormationController(env, law=law)
    for v in vectors:
        obs = {a: np.array(v, dtype=np.float32) for a in env.possible_agents}
        actions = controller.act(obs, halted=env.possible_agents[:1] if halted else ())
        assert set(actions) == set(obs)
        for action in actions.values():
            assert action.dtype == np.float32 and action.shape == (3,)
            assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"offset": -1.0}, "offset"),
        ({"offset": 0.0}, "offset"),
        ({"law": "pid"}, "law"),
        ({"separation_gain": float("nan")}, "separation_gain"),
        ({"max_forward": 1.5}, "max_forward"),
        ({"max_reverse": -0.1}, "max_reverse"),
        ({"alpha": 0.0}, "alpha"),
        ({"beta": 2.0}, "beta"),
        ({"pan_gain": True}, "pan_gain"),
        ({"course_alpha": 0.0}, "course_alpha"),
        ({"max_deviation": 2.0}, "max_deviation"),
        ({"prior_speed": -0.1}, "prior_speed"),
    ],
)
def test_bad_gains_name_the_field(overrides, field):
    with pytest.raises(ScenarioError) as error:
        ControllerGains(**overrides)
    assert error.value.field == field
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    with pytest.raises(ScenarioError) as error:
        FormationController(env, **overrides)
    assert error.value.field == field


def test_unknown_override_is_an_error():
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    with pytest.raises(ScenarioError, match="unknown gain") as error:
        FormationController(env, gain=1.0)
    assert error.value.field == "gain"


def test_same_seed_same_actions():
    def actions(seed):
        env = formation_env.parallel_env("aibo-diamond", course="turns", max_cycles=200)
        controller = FormationController(env)
        obs, _ = env.reset(seed=seed)
        out = []
        while env.agents:
            act = controller.act(obs)
            out.append(np.stack([act[a] for a in env.possible_agents]))
            obs, *_ = env.step(act)
        return np.stack(out)

    first = actions(3)
    assert np.array_equal(first, actions(3))
    assert not np.array_equal(first, actions(4))
