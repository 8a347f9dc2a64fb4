"""Ray RLlib multi-agent PPO (rllib-ppo): training, the model directory, loading."""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.learning import load_policy, read_config, train
from formation_env.wrappers.target_reassignment import ParallelTargetReassignmentEnv

pytest.importorskip("ray.rllib")

# A decision every 5 env steps makes a 200-decision batch take about a second
# of simulation (without it, every decision runs the world for ~0.1 s).
FAST_ENV: dict[str, Any] = {"max_cycles": 400, "decision_interval": 5}
SMALL: dict[str, Any] = {
    "train_batch_size_per_learner": 200,
    "minibatch_size": 100,
    "num_epochs": 1,
}


@pytest.fixture(scope="module")
def ray_session() -> Iterator[None]:
    import ray

    yield
    if ray.is_initialized():
        ray.shutdown()


@pytest.fixture(scope="module")
def model(ray_session: None, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models")
    return train(
        "rllib-ppo", "aibo-diamond", timesteps=200, out=out, progress=False, env=FAST_ENV, **SMALL
    )


def test_training_writes_a_model_directory(model: Path) -> None:
    assert model.name == "rllib-ppo-aibo-diamond-0"
    assert (model / "checkpoint" / "learner_group" / "learner" / "rl_module" / "shared").is_dir()
    assert not list(model.parent.glob(".*"))  # no temporary directory left
    data = json.loads((model / "config.json").read_text())
    assert data["algo"] == "rllib-ppo"
    assert data["timesteps"] == 200
    assert data["env"]["max_cycles"] == 400
    assert data["train_time_s"] > 0
    assert read_config(model).scenario == "aibo-diamond"


def test_loaded_policy_chooses_allowed_slots(model: Path) -> None:
    policy = load_policy(model)
    assert policy.config.algo == "rllib-ppo"
    env = ParallelTargetReassignmentEnv("aibo-diamond", invalid_action="keep", **FAST_ENV)
    observations, _ = env.reset(seed=3)
    checked = 0
    for _ in range(5):
        actions = {}
        for agent in env.agents:
            obs = observations[agent]
            mask = obs["action_mask"].astype(bool)
            slot = policy.choose(obs["observation"], mask)
            assert isinstance(slot, int)
            assert mask[slot]
            actions[agent] = slot
            checked += 1
        observations, *_ = env.step(actions)
        if not env.agents:
            observations, _ = env.reset()
    assert checked >= 5
    # A single allowed slot is the answer whatever the logits.
    first = observations[env.possible_agents[0]]
    only = np.zeros(first["action_mask"].size, dtype=np.bool_)
    only[-1] = True
    assert policy.choose(first["observation"], only) == only.size - 1
    with pytest.raises(ScenarioError, match="mask"):
        policy.choose(first["observation"], np.zeros(only.size, dtype=np.bool_))


def test_retraining_replaces_the_model_directory(model: Path) -> None:
    (model / "stale").write_text("old")
    with pytest.raises(ScenarioError, match="overwrite"):
        train("rllib-ppo", "aibo-diamond", timesteps=100, out=model.parent, env=FAST_ENV)
    assert (model / "stale").exists()
    again = train(
        "rllib-ppo",
        "aibo-diamond",
        timesteps=100,
        out=model.parent,
        overwrite=True,
        progress=False,
        env=FAST_ENV,
        train_batch_size_per_learner=100,
        minibatch_size=50,
        num_epochs=1,
    )
    assert again == model
    assert not (model / "stale").exists()
    assert read_config(model).timesteps == 100
    assert load_policy(model).config.timesteps == 100


def test_unknown_option_is_named(ray_session: None, tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="n_steps"):
        train("rllib-ppo", "aibo-diamond", timesteps=10, out=tmp_path, n_steps=5)
    with pytest.raises(ScenarioError, match="minibatch_size"):
        train(
            "rllib-ppo",
            "aibo-diamond",
            timesteps=10,
            out=tmp_path,
            train_batch_size_per_learner=10,
            minibatch_size=20,
        )
    assert not list(tmp_path.iterdir())


def test_bad_model_directory(tmp_path: Path) -> None:
    (tmp_path / "config.json").write_text(json.dumps({"algo": "rllib-ppo", "scenario": "x"}))
    with pytest.raises(ScenarioError, match="model"):
        load_policy(tmp_path)


def test_training_writes_tensorboard_scalars(model: Path) -> None:
    pytest.importorskip("tensorboard")
    assert list((model / "tb").glob("events.out.tfevents.*"))


def test_training_on_the_deciding_robots_only(ray_session: None, tmp_path: Path) -> None:
    folder = train("rllib-ppo", "aibo-diamond", timesteps=100, out=tmp_path, progress=False,
                   env=FAST_ENV, only_deciding=True, auto_keep=True,
                   train_batch_size_per_learner=100,
                   minibatch_size=50, num_epochs=1)  # fmt: skip
    assert read_config(folder).timesteps >= 100
    policy = load_policy(folder)
    env = ParallelTargetReassignmentEnv("aibo-diamond", only_deciding=True, **FAST_ENV)
    observations, _ = env.reset(seed=2)
    for agent, obs in observations.items():
        mask = obs["action_mask"].astype(bool)
        assert mask[policy.choose(obs["observation"], mask)], agent
    with pytest.raises(ScenarioError) as error:
        train("rllib-ppo", timesteps=10, out=tmp_path, name="bad", only_deciding="yes")
    assert error.value.field == "only_deciding"
    with pytest.raises(ScenarioError) as error:
        train("rllib-ppo", timesteps=10, out=tmp_path, name="bad", auto_keep=True)
    assert error.value.field == "auto_keep"


def test_training_on_the_batched_core(ray_session: None, tmp_path: Path) -> None:
    folder = train("rllib-ppo", "aibo-diamond", timesteps=64, out=tmp_path, progress=False,
                   env=FAST_ENV, n_envs=4, train_batch_size_per_learner=64,
                   minibatch_size=32, num_epochs=1)  # fmt: skip
    assert read_config(folder).timesteps >= 64
    assert (
        folder / "checkpoint" / "learner_group" / "learner" / "rl_module" / "default_policy"
    ).is_dir()
    policy = load_policy(folder)
    env = ParallelTargetReassignmentEnv("aibo-diamond", only_deciding=True, **FAST_ENV)
    observations, _ = env.reset(seed=2)
    for obs in observations.values():
        mask = obs["action_mask"].astype(bool)
        assert mask[policy.choose(obs["observation"], mask)]
    with pytest.raises(ScenarioError) as error:
        train("rllib-ppo", timesteps=10, out=tmp_path, name="bad", n_envs=2, only_deciding=True)
    assert error.value.field == "only_deciding"


def test_resume_restores_the_checkpoint_and_adds_the_timesteps(
    ray_session: None, tmp_path: Path
) -> None:
    options: dict[str, Any] = {"env": FAST_ENV, "progress": False, **SMALL}
    options.update(train_batch_size_per_learner=100, minibatch_size=50)
    folder = train("rllib-ppo", timesteps=100, out=tmp_path, **options)
    first = read_config(folder)
    again = train("rllib-ppo", timesteps=100, resume=folder, **options)
    assert again == folder
    config = read_config(again)
    assert config.timesteps == 200 and config.train_time_s > first.train_time_s
    load_policy(again)
    if importlib.util.find_spec("tensorboard") is not None:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        steps = []
        for events in sorted((folder / "tb").glob("events.out.tfevents.*")):
            log = EventAccumulator(str(events))
            log.Reload()
            steps.append(
                sorted({e.step for tag in log.Tags()["scalars"] for e in log.Scalars(tag)})
            )
        # both runs' logs are kept; the resumed one counts on from the restored 100 steps
        assert steps == [[100], [200]]
    with pytest.raises(ScenarioError) as error:
        train("rllib-ppo", timesteps=100, resume=folder, n_envs=2, **options)
    assert error.value.field == "n_envs"
    assert read_config(folder).timesteps == 200
