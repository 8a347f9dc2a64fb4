"""BatchReassignmentVecEnv: a DummyVecEnv of TargetReassignmentEnv copies, stepped as one batch."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.utils import get_action_masks
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from formation_env.errors import ScenarioError
from formation_env.learning.batch_vec_env import BatchReassignmentVecEnv
from formation_env.wrappers.features import SLOT_FEATURES
from formation_env.wrappers.target_reassignment import TargetReassignmentEnv

# Short runs with a decision every 10 steps: several episodes (auto-resets) per test.
FAST: dict[str, Any] = {"max_cycles": 150, "decision_interval": 10}


def _legal(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(row)) for row in masks])


def _rollout(env: Any, steps: int, seed: int) -> list[Any]:
    env.seed(seed)
    obs = env.reset()
    rng = np.random.default_rng(seed)
    out: list[Any] = [obs]
    for _ in range(steps):
        masks = get_action_masks(env)
        out.append(masks)
        obs, rewards, dones, infos = env.step(_legal(masks, rng))
        out += [obs, rewards, dones]
        for info in infos:
            out.append(info.get("TimeLimit.truncated"))
            out.append(info.get("terminal_observation"))
            out.append(info.get("robot"))
            out.append(info.get("metrics"))
    return out


def test_it_steps_as_a_dummy_vec_env_of_single_envs() -> None:
    b = 3
    batched = BatchReassignmentVecEnv(b, "aibo-diamond", **FAST)
    single = DummyVecEnv([lambda: TargetReassignmentEnv("aibo-diamond", **FAST) for _ in range(b)])
    got, want = _rollout(batched, 60, 5), _rollout(single, 60, 5)
    assert len(got) == len(want)
    for k, (x, y) in enumerate(zip(got, want, strict=True)):
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert np.array_equal(x, y), k
        else:
            assert x == y, k
    dones = [x for x in got if isinstance(x, np.ndarray) and x.dtype == bool and x.ndim == 1]
    assert any(d.any() for d in dones)  # episodes ended and were restarted


def test_shapes_masks_and_seeds() -> None:
    env = BatchReassignmentVecEnv(4, "aibo-diamond", **FAST)
    assert env.num_envs == 4
    assert env.seed(3) == [3, 4, 5, 6]
    obs = env.reset()
    assert obs.shape == (4, *env.observation_space.shape) and obs.dtype == np.float32
    masks = env.action_masks()
    assert masks.shape == (4, env.action_space.n) and masks.dtype == bool
    assert np.array_equal(np.stack(env.env_method("action_masks")), masks)
    assert np.array_equal(np.stack([f() for f in env.get_attr("action_masks")]), masks)
    rng = np.random.default_rng(0)
    for _ in range(30):
        masks = env.action_masks()
        # the observation's "legal" column is the mask: no slot is legal but masked
        width = len(SLOT_FEATURES)
        table = env._obs[:, : env.process.num_slots * width].reshape(
            4, env.process.num_slots, width
        )
        assert np.array_equal(table[:, :, 0] > 0.5, masks)
        for j, team in enumerate(env.process.teams):
            assert np.array_equal(team.mask(), masks[j])
        obs, rewards, dones, infos = env.step(_legal(masks, rng))
        assert obs.shape == (4, env.process.observation_size)
        assert rewards.shape == (4,) and rewards.dtype == np.float32 and dones.shape == (4,)
        assert len(infos) == 4
    with pytest.raises(ScenarioError, match=r"^action:"):
        masked = np.flatnonzero(~env.action_masks()[0])[0]
        env.step(np.full(4, masked))


def test_the_same_seed_gives_the_same_rollout() -> None:
    a = _rollout(BatchReassignmentVecEnv(2, "aibo-diamond", **FAST), 20, 11)
    c = _rollout(BatchReassignmentVecEnv(2, "aibo-diamond", **FAST), 20, 11)
    for x, y in zip(a, c, strict=True):
        assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y


def test_invalid_actions_keep_with_keep() -> None:
    env = BatchReassignmentVecEnv(2, "aibo-diamond", invalid_action="keep", **FAST)
    env.seed(0)
    env.reset()
    _, _, _, infos = env.step(np.array([10**6, env.process.keep]))
    assert infos[0]["invalid"] and "invalid" not in infos[1]
    with pytest.raises(ScenarioError, match=r"^invalid_action:"):
        BatchReassignmentVecEnv(2, invalid_action="skip")


def test_a_tiny_maskable_ppo_run_completes() -> None:
    env = VecMonitor(BatchReassignmentVecEnv(4, "aibo-diamond", **FAST))
    model = MaskablePPO(
        "MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0,
        policy_kwargs={"net_arch": [16]}, device="cpu",
    )  # fmt: skip
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256


def test_training_uses_the_batched_vec_env_for_maskable_ppo_with_several_envs() -> None:
    from formation_env.learning import TrainConfig
    from formation_env.learning.sb3 import _make_env

    one = TrainConfig("maskable-ppo", "aibo-diamond", env={**FAST, "big_loss": 4})
    env = _make_env(one, 3)
    assert isinstance(env.venv, BatchReassignmentVecEnv) and env.num_envs == 3
    several = TrainConfig("maskable-ppo", "aibo-diamond", env={**FAST, "big_loss": [4, 20]})
    assert isinstance(_make_env(several, 2), DummyVecEnv)  # a batch shares one threshold
    assert isinstance(_make_env(one, 1), DummyVecEnv)
