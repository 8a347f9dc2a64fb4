"""stable-baselines3 training and loading (maskable-ppo, ppo) and the per-robot VecEnv."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.learning import DEFAULT_ENV, load_policy, read_config, train
from formation_env.wrappers.target_reassignment import (
    ParallelTargetReassignmentEnv,
    TargetReassignmentEnv,
)

pytest.importorskip("sb3_contrib")

# A decision every 5 env steps keeps a few hundred decisions to a few seconds.
FAST_ENV: dict[str, Any] = {"max_cycles": 400, "decision_interval": 5}
SMALL: dict[str, Any] = {"n_steps": 128, "batch_size": 64}


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("models")
    return {
        algo: train(
            algo, "aibo-diamond", timesteps=256, out=out, progress=False, env=FAST_ENV, **SMALL
        )
        for algo in ("maskable-ppo", "ppo")
    }


@pytest.mark.parametrize("algo", ["maskable-ppo", "ppo"])
def test_training_writes_a_model_directory(models: dict[str, Path], algo: str) -> None:
    folder = models[algo]
    assert folder.name == f"{algo}-aibo-diamond-0"
    assert {p.name for p in folder.iterdir()} >= {"model.zip", "config.json"}
    data = json.loads((folder / "config.json").read_text())
    assert data["algo"] == algo
    assert data["scenario"] == "aibo-diamond"
    assert data["course"] is None
    assert data["env"] == {**DEFAULT_ENV, **FAST_ENV}
    # What was trained: ppo's rollouts of n_steps=128 per robot are 512 choices each.
    assert data["timesteps"] == (256 if algo == "maskable-ppo" else 512)
    assert data["seed"] == 0
    assert data["train_time_s"] > 0
    assert read_config(folder).algo == algo
    siblings = [p.name for p in folder.parent.iterdir()]
    assert not [name for name in siblings if name.startswith(".")]


@pytest.mark.parametrize("algo", ["maskable-ppo", "ppo"])
def test_loaded_policy_picks_allowed_slots_over_an_episode(
    models: dict[str, Path], algo: str
) -> None:
    policy = load_policy(models[algo])
    assert policy.config.algo == algo
    env = TargetReassignmentEnv(policy.config.scenario, **policy.config.env)
    obs, _ = env.reset(seed=123)
    decisions, done = 0, False
    while not done and decisions < 40:
        mask = env.action_masks()
        slot = policy.choose(obs, mask)
        assert isinstance(slot, int)
        assert mask[slot], (decisions, slot, np.flatnonzero(mask))
        obs, _, terminated, truncated, _ = env.step(slot)  # "raise" on a masked slot
        decisions += 1
        done = terminated or truncated
    assert decisions >= 5


def test_ppo_policy_drives_every_robot_of_the_parallel_env(models: dict[str, Path]) -> None:
    policy = load_policy(models["ppo"])
    env = ParallelTargetReassignmentEnv("aibo-diamond", **FAST_ENV)  # invalid_action="raise"
    observations, _ = env.reset(seed=5)
    assert set(observations) == set(env.agents) and env.agents
    steps = 0
    for _ in range(10):
        if not env.agents:
            break
        actions = {}
        for agent, o in observations.items():
            mask = o["action_mask"].astype(bool)
            actions[agent] = policy.choose(o["observation"], mask)
            assert mask[actions[agent]], (agent, actions[agent])
        assert set(actions) == set(env.agents)
        observations, rewards, *_ = env.step(actions)  # "raise" on a masked slot
        assert set(rewards) == set(actions)
        steps += 1
    assert steps == 10 or not env.agents
    assert steps >= 1


def test_policy_rejects_an_observation_of_another_shape(models: dict[str, Path]) -> None:
    policy = load_policy(models["ppo"])
    n = int(policy.model.action_space.n)
    with pytest.raises(ScenarioError) as error:
        policy.choose(np.zeros(3, np.float32), np.ones(n, bool))
    assert error.value.field == "observation"


# ------------------------------------------------------------------ ParallelVecEnv
def _parallel(**options: Any) -> ParallelTargetReassignmentEnv:
    return ParallelTargetReassignmentEnv(
        "aibo-diamond",
        invalid_action="keep",
        **{"max_cycles": 60, "decision_interval": 5, **options},
    )


def test_parallel_vec_env_meets_the_vec_env_interface() -> None:
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
    from stable_baselines3.common.vec_env import VecEnv

    from formation_env.learning.vec_env import ParallelVecEnv

    env = _parallel()
    venv = ParallelVecEnv(env)
    assert isinstance(venv, VecEnv)
    n, dim, actions = len(env.possible_agents), env.process.observation_size, env.process.num_slots
    assert venv.num_envs == n
    assert venv.observation_space.shape == (dim,)
    assert venv.action_space.n == actions
    venv.seed(0)
    obs = venv.reset()
    assert isinstance(obs, np.ndarray)
    assert obs.shape == (n, dim) and obs.dtype == np.float32
    masks = venv.action_masks()
    assert masks.shape == (n, actions) and masks.dtype == bool
    assert masks[:, -1].all()  # keep is always legal
    assert is_masking_supported(venv)
    np.testing.assert_array_equal(get_action_masks(venv), masks)
    keep = np.full(n, actions - 1)
    for _ in range(100):
        obs, rewards, dones, infos = venv.step(keep)
        assert obs.shape == (n, dim)
        assert rewards.shape == (n,) and rewards.dtype == np.float32
        assert dones.shape == (n,) and dones.dtype == bool
        assert len(infos) == n
        assert len(set(rewards.tolist())) == 1  # the team reward, to every robot
        if dones.any():
            break
    else:
        pytest.fail("no episode ended in 100 steps")
    assert dones.all()  # the team ends together
    for info in infos:
        assert info["terminal_observation"].shape == (dim,)
        assert info["TimeLimit.truncated"] is True  # 60 cycles do not finish the course
    assert venv.get_attr("render_mode") == [None] * n
    assert venv.env_is_wrapped(object) == [False] * n
    venv.close()


def test_parallel_vec_env_copies_and_seeding() -> None:
    from formation_env.learning.vec_env import ParallelVecEnv

    venv = ParallelVecEnv([_parallel(), _parallel()])
    n = len(venv.envs[0].possible_agents)
    assert venv.num_envs == 2 * n
    assert venv.seed(3) == [3] * n + [4] * n
    first = venv.reset()
    venv.step(np.full(2 * n, venv.action_space.n - 1))
    venv.seed(3)
    np.testing.assert_array_equal(venv.reset(), first)
    assert venv.env_method("action_masks", indices=[0, n])[1].shape == (venv.action_space.n,)


# ------------------------------------------------------------------------- errors
def test_bad_settings_are_named(tmp_path: Path) -> None:
    cases: list[tuple[dict[str, Any], str]] = [
        ({"algo": "a2c"}, "algo"),
        ({"timesteps": 0}, "timesteps"),
        ({"n_stepz": 16}, "n_stepz"),
        ({"checkpoint_every": 0}, "checkpoint_every"),
        ({"env": {"decision_interval": 0}}, "decision_interval"),
    ]
    for algo in ("maskable-ppo", "ppo"):
        for change, field in cases:
            kwargs: dict[str, Any] = {"algo": algo, "timesteps": 16, **change}
            with pytest.raises(ScenarioError) as error:
                train(out=tmp_path, progress=False, **kwargs)
            assert error.value.field == field, (algo, change, error.value)
            assert field in str(error.value)
    with pytest.raises(ScenarioError) as error:  # PPO's own check, named
        train("ppo", timesteps=16, out=tmp_path, progress=False, batch_size=1)
    assert error.value.field == "batch_size"
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_not_a_model_directory(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as error:
        load_policy(tmp_path)
    assert error.value.field == "model"
    (tmp_path / "config.json").write_text(json.dumps({"algo": "ppo", "scenario": "aibo-diamond"}))
    with pytest.raises(ScenarioError, match=r"model\.zip") as error:
        load_policy(tmp_path)
    assert error.value.field == "model"
    (tmp_path / "model.zip").write_text("not a zip")
    with pytest.raises(ScenarioError) as error:
        load_policy(tmp_path)
    assert error.value.field == "model"


def test_retraining_replaces_the_directory_and_checkpoints(tmp_path: Path) -> None:
    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "stale.txt").write_text("old")
    settings: dict[str, Any] = {"timesteps": 16, "out": tmp_path, "name": "m", "env": FAST_ENV}
    with pytest.raises(ScenarioError, match="overwrite") as refused:
        train("maskable-ppo", progress=False, **settings)
    assert refused.value.field == "out" and (folder / "stale.txt").exists()
    out = train(
        "maskable-ppo",
        progress=False,
        overwrite=True,
        n_steps=16,
        batch_size=16,
        checkpoint_every=8,
        **settings,
    )
    assert out == folder
    names = {p.name for p in folder.iterdir()}
    assert "stale.txt" not in names and {"model.zip", "config.json", "checkpoints"} <= names
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == [
        "model_16_steps.zip",
        "model_8_steps.zip",
    ]
    assert [p.name for p in tmp_path.iterdir()] == ["m"]


def test_a_saved_model_runs_in_compare(models: dict[str, Path], tmp_path: Path) -> None:
    from formation_env.evaluation.compare import CompareTrial, compare, run_compare_trial

    model = str(models["maskable-ppo"])
    row = run_compare_trial(CompareTrial(model, "aibo-diamond", None, 5, 4, max_cycles=300))
    assert row["kind"] == "model" and row["policy"] == model and row["steps"] == 300
    report = compare(
        ["cost", model],
        trials=1,
        thresholds=(4,),
        max_cycles=300,
        out=tmp_path / "c",
        progress=False,
        figures=False,
    )
    assert model in report.read_text()
    with pytest.raises(ScenarioError, match="trained on"):
        run_compare_trial(CompareTrial(model, "square-8-mixed", None, 5, 4, max_cycles=50))


def test_a_learning_curve_scores_held_out_seeds_during_training(tmp_path: Path) -> None:
    import csv

    from formation_env.learning.curves import CURVE_COLUMNS, held_out_scores

    env = {**FAST_ENV, "max_cycles": 150}
    out = train(
        "maskable-ppo",
        timesteps=32,
        out=tmp_path,
        name="curve",
        progress=False,
        env=env,
        n_steps=16,
        batch_size=16,
        eval_every=16,
        eval_episodes=2,
    )
    with (out / "learning_curve.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == list(CURVE_COLUMNS)
    assert [float(r["timesteps"]) for r in rows] == [0.0, 16.0, 32.0]
    assert all(0.0 <= float(r["connected_pct"]) <= 100.0 for r in rows)
    assert (out / "learning_curve.png").stat().st_size > 0
    # the last point is the saved model's score on the same held-out seeds
    policy = load_policy(out)
    again = held_out_scores(policy.choose, read_config(out), 2, 1_000_000)
    assert again["connected_pct"] == pytest.approx(float(rows[-1]["connected_pct"]))
    with pytest.raises(ScenarioError) as info:
        train("maskable-ppo", timesteps=16, out=tmp_path, name="bad", progress=False,
              env=env, eval_every=0)  # fmt: skip
    assert info.value.field == "eval_every"


def test_training_writes_tensorboard_logs(models: dict[str, Path]) -> None:
    pytest.importorskip("tensorboard")
    for folder in models.values():
        assert list((folder / "tb").rglob("events.out.tfevents.*"))


def _parameters(folder: Path) -> list[np.ndarray]:
    policy: Any = load_policy(folder)
    return [p.detach().numpy().copy() for p in policy.model.policy.parameters()]


def test_resume_goes_on_from_the_saved_model_and_adds_the_timesteps(tmp_path: Path) -> None:
    settings: dict[str, Any] = {"env": FAST_ENV, "progress": False}
    first = train("maskable-ppo", timesteps=32, out=tmp_path, name="m", n_steps=16,
                  batch_size=16, checkpoint_every=16, **settings)  # fmt: skip
    trained = _parameters(first)
    before = read_config(first)
    # With a learning rate of 0 the resumed model is exactly the saved one: loaded, not new.
    again = train("maskable-ppo", timesteps=32, resume=first, learning_rate=0.0,
                  checkpoint_every=16, **settings)  # fmt: skip
    assert again == first
    config = read_config(again)
    assert config.timesteps == 64 and config.train_time_s > before.train_time_s
    assert load_policy(again).model.num_timesteps == 64  # type: ignore[attr-defined]
    assert all(np.array_equal(a, b) for a, b in zip(_parameters(again), trained, strict=True))
    assert sorted(p.name for p in (again / "checkpoints").iterdir()) == [
        f"model_{n}_steps.zip" for n in (16, 32, 48, 64)
    ]
    # The saved model's settings come back with it (a learning rate of 0 still);
    # options given replace them.
    still = train("maskable-ppo", timesteps=16, resume=again / "model.zip", **settings)
    assert all(np.array_equal(a, b) for a, b in zip(_parameters(still), trained, strict=True))
    third = train("maskable-ppo", timesteps=16, resume=still, learning_rate=3e-4, **settings)
    assert read_config(third).timesteps == 96
    assert not all(np.array_equal(a, b) for a, b in zip(_parameters(third), trained, strict=True))
    assert [p.name for p in tmp_path.iterdir()] == ["m"]


def test_resume_refuses_what_is_not_its_model(tmp_path: Path) -> None:
    folder = train("maskable-ppo", timesteps=16, out=tmp_path, name="m", progress=False,
                   env=FAST_ENV, n_steps=16, batch_size=16)  # fmt: skip
    cases: list[tuple[dict[str, Any], str]] = [
        ({"resume": tmp_path / "nothing"}, "resume"),
        ({"resume": folder, "scenario": "square-8-mixed"}, "scenario"),
        ({"resume": folder, "seed": 1}, "seed"),
        ({"resume": folder, "env": {**FAST_ENV, "big_loss": 20}}, "env.big_loss"),
        ({"resume": folder, "name": "other"}, "name"),
    ]
    for given, field in cases:
        options = {"env": FAST_ENV, **given}
        with pytest.raises(ScenarioError) as error:
            train("maskable-ppo", timesteps=16, progress=False, **options)
        assert error.value.field == field, given
    with pytest.raises(ScenarioError) as error:
        train("ppo", timesteps=16, progress=False, env=FAST_ENV, resume=folder)
    assert error.value.field == "algo"
    assert read_config(folder).timesteps == 16
