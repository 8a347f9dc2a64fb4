"""The JointControl-v0 single-agent wrapper and Gymnasium registration."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import formation_env
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.registration import ENV_IDS
from formation_env.wrappers import JointControlEnv

ENV_ID = "formation_env/JointControl-v0"


def test_every_id_is_registered_and_makes_its_class() -> None:
    for env_id in ENV_IDS:
        env = gymnasium.make(env_id)
        assert env_id in gymnasium.registry
        assert isinstance(env.unwrapped, gymnasium.Env)
        env.close()
    assert isinstance(gymnasium.make(ENV_ID).unwrapped, JointControlEnv)


def test_module_prefix_form_imports_the_package() -> None:
    env = gymnasium.make(f"formation_env:{ENV_ID}", scenario="stairs-9", max_cycles=5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (9 * layout.OBSERVATION_SIZE,)
    assert env.action_space.shape == (27,)


def test_registering_twice_is_harmless() -> None:
    before = len(gymnasium.registry)
    formation_env.register_envs()
    assert len(gymnasium.registry) == before


@pytest.mark.parametrize("scenario", ["aibo-diamond", "triangle-7-type4"])
def test_gymnasium_env_checker(scenario: str) -> None:
    check_env(JointControlEnv(scenario, max_cycles=30), skip_render_check=True)


def test_stable_baselines3_env_checker() -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(JointControlEnv("aibo-diamond", max_cycles=30), warn=True)


def test_observation_and_reward_are_the_parallel_envs() -> None:
    joint = JointControlEnv("aibo-diamond", course="turns", max_cycles=40)
    parallel = formation_env.parallel_env("aibo-diamond", course="turns", max_cycles=40)
    obs, info = joint.reset(seed=3)
    pobs, _ = parallel.reset(seed=3)
    names = parallel.possible_agents
    np.testing.assert_array_equal(obs, np.concatenate([pobs[a] for a in names]))
    rng = np.random.default_rng(0)
    for _ in range(40):
        action = rng.uniform(-1, 1, 12).astype(np.float32)
        obs, reward, terminated, truncated, info = joint.step(action)
        pobs, prew, pterm, ptrunc, pinfo = parallel.step(
            {a: action[3 * i : 3 * i + 3] for i, a in enumerate(names)}
        )
        np.testing.assert_array_equal(obs, np.concatenate([pobs[a] for a in names]))
        assert reward == pytest.approx(np.mean([prew[a] for a in names]))
        assert reward <= 0.0
        assert info["agents"] == pinfo
        assert (terminated, truncated) == (any(pterm.values()), any(ptrunc.values()))
        if terminated or truncated:
            break
    assert truncated and not terminated


def test_same_seed_same_episode() -> None:
    def rollout() -> list[np.ndarray]:
        env = JointControlEnv("aibo-diamond", max_cycles=25)
        out = [env.reset(seed=11)[0]]
        env.action_space.seed(5)
        for _ in range(25):
            out.append(env.step(env.action_space.sample())[0])
        return out

    for a, b in zip(rollout(), rollout(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_bad_actions_name_the_field() -> None:
    env = JointControlEnv("aibo-diamond", max_cycles=5)
    env.reset(seed=0)
    with pytest.raises(ScenarioError, match=r"^action: expected shape \(12,\)"):
        env.step(np.zeros(11, dtype=np.float32))
    bad = np.zeros(12, dtype=np.float32)
    bad[4] = 1.5
    with pytest.raises(ScenarioError, match=r"^actions\['Ubu'\]\[1\]: the turn rate must be"):
        env.step(bad)


def test_renders_through_the_parallel_env() -> None:
    pytest.importorskip("pygame")
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", max_cycles=3)
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


def test_a_bad_seed_is_a_scenario_error_naming_it() -> None:
    env = JointControlEnv("aibo-diamond", max_cycles=5)
    with pytest.raises(ScenarioError, match=r"^seed: expected a whole number >= 0"):
        env.reset(seed=-1)
