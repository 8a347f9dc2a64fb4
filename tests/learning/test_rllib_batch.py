"""The batched core as a Gymnasium vector env for RLlib: next-step resets, one team = one env."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from formation_env.learning.rllib_batch import GymBatchReassignment, make_batch_env
from formation_env.wrappers.target_reassignment import TargetReassignmentEnv

FAST_ENV: dict[str, Any] = {"max_cycles": 120, "decision_interval": 5}


def test_each_team_is_a_single_env_with_next_step_resets() -> None:
    b, seed = 2, 7
    env = GymBatchReassignment(b, "aibo-diamond", **FAST_ENV)
    singles = [TargetReassignmentEnv("aibo-diamond", invalid_action="keep", **FAST_ENV)
               for _ in range(b)]  # fmt: skip
    obs, _ = env.reset(seed=seed)
    assert obs.shape == (b, *env.single_observation_space.shape)
    expected = [s.reset(seed=seed + j)[0] for j, s in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(expected))
    rng = np.random.default_rng(0)
    ended = [False] * b
    episodes = 0
    for _ in range(120):
        masks = env.venv.action_masks()
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        obs, rewards, terminated, truncated, _ = env.step(actions)
        for j, single in enumerate(singles):
            if ended[j]:  # the new episode's first observation; the action was not taken
                first, _ = single.reset()
                np.testing.assert_array_equal(obs[j], first)
                assert rewards[j] == 0.0 and not terminated[j] and not truncated[j]
                ended[j] = False
                continue
            o, r, term, trunc, _ = single.step(int(actions[j]))
            np.testing.assert_array_equal(obs[j], o)
            assert rewards[j] == pytest.approx(r)
            assert (terminated[j], truncated[j]) == (term, trunc)
            ended[j] = term or trunc
            episodes += ended[j]
    assert episodes >= 2
    assert isinstance(make_batch_env({"scenario": "aibo-diamond", "env": FAST_ENV, "num_envs": 3}),
                      GymBatchReassignment)  # fmt: skip


def test_rllib_ppo_trains_on_the_batched_core() -> None:
    pytest.importorskip("ray.rllib")
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        register_env("test_batch_reassignment", make_batch_env)
        config = (
            PPOConfig()
            .environment(
                "test_batch_reassignment",
                env_config={"scenario": "aibo-diamond", "course": None, "env": FAST_ENV},
            )
            .env_runners(
                num_env_runners=0,
                num_envs_per_env_runner=4,
                gym_env_vectorize_mode="vector_entry_point",
            )
            .training(train_batch_size_per_learner=64, minibatch_size=32, num_epochs=1)
        )
        algo = config.build_algo()
        try:
            result = algo.train()
        finally:
            algo.stop()
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 64
    finally:
        if started:
            ray.shutdown()
