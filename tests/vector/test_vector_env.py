"""vector_env: team b of a batch is the single env with the same seed; autoreset; errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import formation_env
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, RandomFaults
from formation_env.world.noise import noise_model

NOISY: dict[str, Any] = {
    "detection": noise_model("blob-bursts"),
    "channel": ChannelConfig(latency=1, loss=0.2),
    "random_faults": RandomFaults(
        rates={"blind": 0.05, "dead-sensor": 0.01, "stuck-pan": 0.03, "mute": 0.02}
    ),
}


def _stack(obs: dict[str, np.ndarray], agents: list[str]) -> np.ndarray:
    return np.stack([obs[a] for a in agents])


def _single_runs(scenario: str, course: str, seeds: list[int], actions: np.ndarray, **kw: Any):
    """Each team alone in formation_v0, resetting as next-step autoreset does."""
    runs = []
    for b, seed in enumerate(seeds):
        env = formation_env.parallel_env(scenario, course=course, **kw)
        agents = env.possible_agents
        obs, _ = env.reset(seed=seed)
        observations, rewards, ended = [_stack(obs, agents)], [], []
        for t in range(actions.shape[0]):
            if not env.agents:
                obs, _ = env.reset()
                observations.append(_stack(obs, agents))
                rewards.append(np.zeros(len(agents), np.float32))
                ended.append(False)
                continue
            step = {a: actions[t, b, i] for i, a in enumerate(agents)}
            obs, rew, _, _, _ = env.step(step)
            observations.append(_stack(obs, agents))
            rewards.append(np.array([rew[a] for a in agents], dtype=np.float32))
            ended.append(not env.agents)
        runs.append((np.array(observations), np.array(rewards), np.array(ended)))
    return runs


@pytest.mark.parametrize(
    ("scenario", "course"), [("aibo-diamond", "turns"), ("stairs-9-mixed", "obstacles")]
)
def test_team_b_equals_the_single_env_with_its_seed(scenario: str, course: str) -> None:
    seeds = [5, 0, 5, 12]
    venv = formation_env.vector_env(scenario, num_envs=4, course=course, max_cycles=70, **NOISY)
    n = len(venv.possible_agents)
    actions = np.random.default_rng(1).uniform(-1, 1, (160, 4, n, 3)).astype(np.float32)
    obs, _ = venv.reset(seed=seeds)
    observations, rewards, ended = [obs], [], []
    for t in range(actions.shape[0]):
        obs, rew, term, trunc, _ = venv.step(actions[t])
        observations.append(obs)
        rewards.append(rew)
        ended.append(term | trunc)
    got = np.array(observations), np.array(rewards), np.array(ended)
    singles = _single_runs(scenario, course, seeds, actions, max_cycles=70, **NOISY)
    for b, (want_obs, want_rew, want_end) in enumerate(singles):
        assert np.array_equal(got[0][:, b], want_obs), f"team {b}: observations differ"
        assert np.array_equal(got[1][:, b], want_rew), f"team {b}: rewards differ"
        assert np.array_equal(got[2][:, b], want_end), f"team {b}: episode ends differ"
    assert got[2].sum() >= 8  # every team went through autoresets
    assert np.array_equal(got[0][:, 0], got[0][:, 2]) is False  # same seed, other actions


def test_a_team_does_not_depend_on_the_others_actions() -> None:
    venv = formation_env.vector_env("aibo-diamond", num_envs=3, max_cycles=400, **NOISY)
    rng = np.random.default_rng(2)
    mine = rng.uniform(-1, 1, (120, 4, 3))
    trajectories = []
    for other in (0.0, 1.0):
        obs, _ = venv.reset(seed=[9, 9, 9])
        rows = []
        for t in range(120):
            actions = np.full((3, 4, 3), other)
            actions[1] = mine[t]
            obs, *_ = venv.step(actions)
            rows.append(obs[1])
        trajectories.append(np.array(rows))
    assert np.array_equal(*trajectories)


def test_mixed_seeds_are_reproducible_and_int_seed_counts_up() -> None:
    a = formation_env.vector_env("aibo-diamond", num_envs=3, **NOISY)
    b = formation_env.vector_env("aibo-diamond", num_envs=3, **NOISY)
    actions = np.random.default_rng(3).uniform(-1, 1, (50, 3, 4, 3))
    runs = []
    for venv, seed in ((a, [4, 5, 6]), (b, 4)):
        obs, _ = venv.reset(seed=seed)
        out = [obs]
        for t in range(50):
            out.append(venv.step(actions[t])[0])
        runs.append(np.array(out))
    assert np.array_equal(runs[0], runs[1])


def test_next_step_autoreset_ignores_the_actions_and_restarts() -> None:
    venv = formation_env.vector_env("aibo-diamond", num_envs=2, max_cycles=5)
    venv.reset(seed=0)
    zeros = np.zeros((2, 4, 3))
    for _ in range(4):
        _, _, term, trunc, infos = venv.step(zeros)
        assert not (term | trunc).any()
    _, _, term, trunc, infos = venv.step(zeros)
    assert trunc.all() and not term.any() and (infos["step"] == 5).all()
    obs, rew, term, trunc, infos = venv.step(np.ones((2, 4, 3)))  # ignored
    assert (infos["step"] == 0).all() and not (term | trunc).any() and (rew == 0).all()
    fresh = formation_env.vector_env("aibo-diamond", num_envs=2, max_cycles=5)
    first, _ = fresh.reset(seed=0)
    assert obs.shape == first.shape


def test_same_step_autoreset_returns_the_final_observation_in_infos() -> None:
    venv = formation_env.vector_env(
        "aibo-diamond", num_envs=2, max_cycles=3, autoreset_mode="same_step"
    )
    twin = formation_env.vector_env("aibo-diamond", num_envs=2, max_cycles=3)
    venv.reset(seed=1)
    twin.reset(seed=1)
    zeros = np.zeros((2, 4, 3))
    for _ in range(2):
        venv.step(zeros)
        twin.step(zeros)
    obs, _, _, trunc, infos = venv.step(zeros)
    last, *_ = twin.step(zeros)
    assert trunc.all() and infos["_final_obs"].all()
    assert np.array_equal(infos["final_obs"], last)
    assert (infos["step"] == 0).all()
    assert not np.array_equal(obs, last)


def test_disabled_autoreset_and_reset_mask() -> None:
    venv = formation_env.vector_env(
        "aibo-diamond", num_envs=3, max_cycles=2, autoreset_mode="disabled"
    )
    venv.reset(seed=0)
    zeros = np.zeros((3, 4, 3))
    venv.step(zeros)
    _, _, _, trunc, _ = venv.step(zeros)
    assert trunc.all()
    with pytest.raises(ScenarioError, match="has ended"):
        venv.step(zeros)
    _, infos = venv.reset(options={"reset_mask": np.array([True, False, True])})
    assert infos["step"].tolist() == [0, 2, 0]


def test_state_matches_the_single_env_and_lies_in_its_space() -> None:
    venv = formation_env.vector_env("stairs-9-mixed", num_envs=2, course="turns")
    env = formation_env.parallel_env("stairs-9-mixed", course="turns")
    venv.reset(seed=[3, 4])
    env.reset(seed=4)
    assert np.array_equal(venv.state()[1], env.state())
    assert all(venv.state_space.contains(s) for s in venv.state())
    assert venv.observation_space.contains(venv.reset(seed=0)[0])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda v: v.step(np.zeros((2, 4, 2))), r"^actions: expected shape \(2, 4, 3\)"),
        (
            lambda v: v.step(np.full((2, 4, 3), 1.5)),
            r"^actions\[0, 0, 2\]: robot Gavri of team 0: the pan rate must be a number in",
        ),
        (
            lambda v: v.step(np.full((2, 4, 3), 1 + 1e-5)),
            r"^actions\[0, 0, 2\]: robot Gavri of team 0: .* got 1.00001",
        ),
        (lambda v: v.reset(seed=[1, 2, 3]), r"^seed: expected 2 seeds"),
        (lambda v: v.reset(seed=-1), r"^seed: expected a whole number >= 0"),
        (lambda v: v.reset(options={"bogus": 1}), r"^options: unknown option 'bogus'"),
    ],
)
def test_bad_input_is_named(call: Any, match: str) -> None:
    venv = formation_env.vector_env("aibo-diamond", num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ScenarioError, match=match):
        call(venv)


def test_bad_construction_and_step_before_reset() -> None:
    with pytest.raises(ScenarioError, match=r"^num_envs:"):
        formation_env.vector_env(num_envs=0)
    with pytest.raises(ScenarioError, match=r"^autoreset_mode:"):
        formation_env.vector_env(autoreset_mode="sometimes")
    with pytest.raises(ScenarioError, match=r"^bogus: unknown option"):
        formation_env.vector_env(bogus=1)
    with pytest.raises(ScenarioError, match=r"^step: call reset\(\) first"):
        formation_env.vector_env(num_envs=2).step(np.zeros((2, 4, 3)))


def test_rounding_errors_past_the_box_are_clipped_and_leader_drive_ignored() -> None:
    a = formation_env.vector_env("aibo-diamond", num_envs=2)
    b = formation_env.vector_env("aibo-diamond", num_envs=2)
    a.reset(seed=[5, 6])
    b.reset(seed=[5, 6])
    over = np.full((2, 4, 3), 1 + 1e-7)
    over[:, 0, :2] = np.nan  # Gavri leads: its forward speed and turn rate are ignored
    a.step(over)
    b.step(np.ones((2, 4, 3)))
    assert np.array_equal(a.state(), b.state())
