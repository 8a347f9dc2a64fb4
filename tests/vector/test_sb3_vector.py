"""TeamVecEnv and AgentVecEnv: the SB3 VecEnv contract, checked by use against DummyVecEnv."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    VecEnv,
    VecMonitor,
    VecNormalize,
)

import formation_env
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.vector.sb3 import AgentVecEnv, TeamVecEnv
from formation_env.world.config import Course
from formation_env.wrappers.joint import JointControlEnv

# An unheld leader finishes this course (termination) after 37 steps.
SHORT = Course("short-0.4m", ((0.4, 0.0),))
MAX_CYCLES = 60
STEPS = 130
# Team b's leader is held for its first HOLD[b] steps: team 0 terminates at
# step 37, team 1 at 57, team 2 is truncated at 60.
HOLD = (0, 20, 40)


def _hold(t: int, pause: Any) -> None:
    for b, steps in enumerate(HOLD):
        if steps and t in (0, steps):
            pause(b, t == 0)


def _actions(shape: tuple[int, ...], seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (STEPS, *shape)).astype(np.float32)


def test_team_vec_env_is_dummy_vec_env_of_joint_control_envs() -> None:
    vec = TeamVecEnv("aibo-diamond", num_envs=3, course=SHORT, max_cycles=MAX_CYCLES)
    dummy = DummyVecEnv(
        [lambda: JointControlEnv("aibo-diamond", course=SHORT, max_cycles=MAX_CYCLES)] * 3
    )
    assert isinstance(vec, VecEnv) and vec.num_envs == 3
    assert vec.observation_space == dummy.observation_space
    assert vec.action_space == dummy.action_space
    assert vec.seed(4) == dummy.seed(4) == [4, 5, 6]
    obs = vec.reset()
    assert obs.shape == (3, 4 * layout.OBSERVATION_SIZE) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs, dummy.reset())
    seen = {"terminated": 0, "truncated": 0}
    for t, action in enumerate(_actions((3, 12))):
        _hold(t, lambda b, held: vec.env_method("set_paused", held, indices=b))
        _hold(t, lambda b, held: dummy.envs[b].unwrapped.parallel_env.pause_leader(held))
        obs, rewards, dones, infos = vec.step(action)
        d_obs, d_rewards, d_dones, d_infos = dummy.step(action)
        assert obs.shape == (3, 4 * layout.OBSERVATION_SIZE) and obs.dtype == np.float32
        assert rewards.shape == (3,) and rewards.dtype == np.float32
        assert dones.shape == (3,) and dones.dtype == np.bool_
        assert isinstance(infos, list) and len(infos) == 3
        np.testing.assert_array_equal(obs, d_obs, err_msg=f"step {t}")
        np.testing.assert_array_equal(rewards, d_rewards, err_msg=f"step {t}")
        np.testing.assert_array_equal(dones, d_dones)
        for b in range(3):
            truncated = infos[b]["TimeLimit.truncated"]
            assert truncated is d_infos[b]["TimeLimit.truncated"]
            assert ("terminal_observation" in infos[b]) is bool(dones[b])
            if dones[b]:
                # The JointControlEnv's last observation; obs[b] is the new episode's.
                last = infos[b]["terminal_observation"]
                np.testing.assert_array_equal(last, d_infos[b]["terminal_observation"])
                assert not np.array_equal(last, obs[b])
                assert infos[b]["step"] == MAX_CYCLES or not truncated  # the ending step's
                assert vec.reset_infos[b]["step"] == 0  # the new episode's
                seen["truncated" if truncated else "terminated"] += 1
    assert seen["terminated"] >= 3 and seen["truncated"] >= 1


def test_same_seed_same_trajectory() -> None:
    def rollout(seed: int) -> list[np.ndarray]:
        vec = TeamVecEnv("aibo-diamond", num_envs=2, max_cycles=30)
        vec.seed(seed)
        out = [vec.reset()]
        for action in _actions((2, 12))[:40]:
            obs, rewards, dones, _ = vec.step(action)
            out += [obs, rewards, dones]
        return out

    first, again, other = rollout(3), rollout(3), rollout(4)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not np.array_equal(first[0], other[0])
    # seed(s) seeds team b with s + b, so team 1 of seed 3 is team 0 of seed 4.
    np.testing.assert_array_equal(first[0][1], other[0][0])


def test_seeds_are_used_once_then_episodes_go_on() -> None:
    vec = TeamVecEnv(num_envs=2)
    vec.seed(0)
    seeded = vec.reset()
    other = TeamVecEnv(num_envs=2)
    other.seed(0)
    np.testing.assert_array_equal(seeded, other.reset())
    np.testing.assert_array_equal(seeded[1], JointControlEnv().reset(seed=1)[0])
    assert not np.array_equal(vec.reset(), seeded)  # no seed: the generators go on


def test_agent_vec_env_is_every_robot_of_the_parallel_envs() -> None:
    vec = AgentVecEnv("aibo-diamond", num_envs=3, course=SHORT, max_cycles=MAX_CYCLES)
    assert vec.num_envs == 12 and vec.observation_space.shape == (layout.OBSERVATION_SIZE,)
    assert vec.action_space.shape == (3,)
    envs = [
        formation_env.parallel_env("aibo-diamond", course=SHORT, max_cycles=MAX_CYCLES)
        for _ in range(3)
    ]
    names = envs[0].possible_agents
    assert vec.seed(7)[::4] == [7, 8, 9]
    obs = vec.reset()
    assert obs.shape == (12, layout.OBSERVATION_SIZE) and obs.dtype == np.float32
    reference = [env.reset(seed=7 + b)[0] for b, env in enumerate(envs)]
    np.testing.assert_array_equal(obs, np.stack([o[a] for o in reference for a in names]))
    ended = 0
    for t, action in enumerate(_actions((12, 3))):
        _hold(t, lambda b, held: vec.env_method("set_paused", held, indices=4 * b))
        _hold(t, lambda b, held: envs[b].pause_leader(held))
        obs, rewards, dones, infos = vec.step(action)
        assert (
            obs.shape == (12, layout.OBSERVATION_SIZE)
            and rewards.dtype == np.float32
            and dones.shape == (12,)
        )
        for b, env in enumerate(envs):
            step = {a: action[4 * b + i] for i, a in enumerate(names)}
            p_obs, p_rew, p_term, p_trunc, _ = env.step(step)
            done = any(p_term.values()) or any(p_trunc.values())
            assert dones[4 * b : 4 * b + 4].tolist() == [done] * 4
            for i, a in enumerate(names):
                k = 4 * b + i
                assert infos[k]["agent"] == a
                assert rewards[k] == np.float32(p_rew[a])
                assert infos[k]["TimeLimit.truncated"] is (p_trunc[a] and not p_term[a])
                if done:
                    np.testing.assert_array_equal(infos[k]["terminal_observation"], p_obs[a])
                else:
                    np.testing.assert_array_equal(obs[k], p_obs[a])
            if done:
                ended += 1
                p_obs, _ = env.reset()
                np.testing.assert_array_equal(obs[4 * b : 4 * b + 4], [p_obs[a] for a in names])
    assert ended >= 4


def test_attributes_methods_and_render() -> None:
    vec = TeamVecEnv(num_envs=3)
    assert vec.render_mode is None and vec.render() is None
    assert vec.get_attr("render_mode") == [None, None, None]
    assert vec.get_attr("action_space", indices=[0, 2]) == [vec.action_space] * 2
    assert vec.get_attr("possible_agents", indices=1) == [vec.venv.possible_agents]
    assert vec.has_attr("num_envs") and not vec.has_attr("no_such_thing")
    assert vec.env_is_wrapped(VecMonitor) == [False, False, False]
    vec.set_attr("label", "x")
    assert vec.get_attr("label") == ["x"] * 3
    with pytest.raises(ScenarioError, match="indices"):
        vec.set_attr("label", "y", indices=[0])
    vec.reset()
    vec.env_method("set_leader", 2, indices=[1])
    assert vec.venv.venv.core.graphs.leader.tolist() == [0, 2, 0]
    agents = AgentVecEnv(num_envs=2)
    agents.reset()
    agents.env_method("set_leader", 3, indices=[5])  # robot 1 of team 1
    assert agents.venv.venv.core.graphs.leader.tolist() == [0, 3]
    assert agents.get_attr("observation_space", indices=[0]) == [agents.observation_space]


def test_bad_calls_raise() -> None:
    vec = TeamVecEnv(num_envs=2)
    vec.reset()
    with pytest.raises(ScenarioError, match="shape"):
        vec.step(np.zeros((2, 11)))
    with pytest.raises(ScenarioError, match="step_async"):
        vec.step_wait()
    vec.set_options({"anything": 1})
    with pytest.raises(ScenarioError, match="options"):
        vec.reset()
    agents = AgentVecEnv(num_envs=2)
    agents.reset()
    with pytest.raises(ScenarioError, match="shape"):
        agents.step(np.zeros((2, 12)))


@pytest.mark.parametrize("agents_as_envs", [False, True])
def test_ppo_learns_through_vec_normalize_and_vec_monitor(agents_as_envs: bool) -> None:
    vec_cls = AgentVecEnv if agents_as_envs else TeamVecEnv
    vec = VecMonitor(VecNormalize(vec_cls("aibo-diamond", num_envs=2, max_cycles=30)))
    model = PPO("MlpPolicy", vec, n_steps=64, batch_size=64, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps >= 256
    # VecMonitor saw whole episodes of 30 steps.
    assert model.ep_info_buffer and all(info["l"] == 30 for info in model.ep_info_buffer)
    obs = vec.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (vec.num_envs, 3 if agents_as_envs else 12)
    vec.close()


def test_formation_env_vector_does_not_import_stable_baselines3() -> None:
    code = (
        "import sys, gymnasium, formation_env, formation_env.vector, formation_env.vector.joint\n"
        "gymnasium.make_vec('formation_env/JointControl-v0', num_envs=2)\n"
        "assert 'stable_baselines3' not in sys.modules, 'imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
