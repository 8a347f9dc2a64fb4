"""The env's robots whose type says ``reverse: false`` stop when told to drive backwards."""

from __future__ import annotations

import numpy as np

import formation_env
from formation_env.envs.layout import obs_index
from formation_env.scenario import Scenario


def test_full_backwards_keeps_their_speed_non_negative(forward_diamond: Scenario):
    env = formation_env.parallel_env(scenario=forward_diamond, course="straight-6m")
    obs, _ = env.reset(seed=0)
    assert env.leader == "Gavri"
    followers = [a for a in env.agents if a != env.leader]
    assert all(env.action_space(a) == env.action_space(env.leader) for a in followers)
    speed = obs_index("speed")
    rows = [env.possible_agents.index(a) for a in followers]
    before = env.snapshot()
    for _ in range(40):
        actions = {a: np.array([-1.0, 0.0, 0.0], dtype=np.float32) for a in env.agents}
        obs, *_ = env.step(actions)
        assert all(obs[a][speed] >= 0.0 for a in followers)
        after = env.snapshot()
        moved = after.positions[rows] - before.positions[rows]
        h = before.headings[rows]
        assert (moved[:, 0] * np.cos(h) + moved[:, 1] * np.sin(h) >= -1e-9).all()
        before = after


def test_robots_that_can_reverse_still_do():
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    obs, _ = env.reset(seed=0)
    speed = obs_index("speed")
    for _ in range(10):
        actions = {a: np.array([-1.0, 0.0, 0.0], dtype=np.float32) for a in env.agents}
        obs, *_ = env.step(actions)
    assert all(obs[a][speed] < 0.0 for a in env.agents if a != env.leader)
