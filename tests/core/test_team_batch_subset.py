"""TeamBatch.advance on a subset of teams: a team's episode does not depend on who steps with it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from formation_env.core import TeamBatch
from formation_env.core.observe import observations
from formation_env.envs.options import resolve_options
from formation_env.world.config import ChannelConfig, RandomFaults

SEEDS = [3, 11, 5]


def _options(**extra: Any) -> Any:
    return resolve_options("aibo-diamond", "turns", None, 400, extra)


def _snapshot(core: TeamBatch, t: int) -> tuple[np.ndarray, ...]:
    r = core.readings
    return (
        core.world.positions[t].copy(),
        core.world.headings[t].copy(),
        core.world.speeds[t].copy(),
        core.pans[t].copy(),
        r.detected[t].copy(),
        r.distance[t].copy(),
        r.bearing[t].copy(),
        core.frames_lost[t].copy(),
        core.big_losses[t].copy(),
        core.events.hidden_target_steps[t].copy(),
        np.array([core.events.collisions[t], core.steps[t]]),
        observations(core)[t].copy(),
    )


def _alone(options: Any, seed: int, commands: np.ndarray) -> list[tuple[np.ndarray, ...]]:
    core = TeamBatch(options, 1)
    core.reset([seed])
    trajectory = []
    for k in range(commands.shape[0]):
        core.advance(commands[k][None])
        trajectory.append(_snapshot(core, 0))
    return trajectory


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {
            "random_faults": RandomFaults({"blind": 0.2, "stuck-pan": 0.1}),
            "channel": ChannelConfig(latency=2, loss=0.3),
        },
    ],
    ids=["plain", "faults-and-channel"],
)
def test_a_team_advanced_in_a_random_subset_equals_it_advanced_alone(extra: dict) -> None:
    options = _options(**extra)
    b, steps = len(SEEDS), 60
    rng = np.random.default_rng(42)
    commands = rng.uniform(-1, 1, (b, steps, 4, 3))
    core = TeamBatch(options, b)
    core.reset(SEEDS)
    done = np.zeros(b, dtype=np.int64)
    trajectories: list[list[tuple[np.ndarray, ...]]] = [[] for _ in range(b)]
    while (done < steps).any():
        running = (rng.random(b) < 0.5) & (done < steps)
        if not running.any():
            continue
        batch_commands = np.zeros((b, 4, 3))
        for t in np.flatnonzero(running):
            batch_commands[t] = commands[t, done[t]]
        stand = [_snapshot(core, t) for t in np.flatnonzero(~running)]
        core.advance(batch_commands, running)
        for t, before in zip(np.flatnonzero(~running), stand, strict=True):
            for x, y in zip(before, _snapshot(core, t), strict=True):
                assert np.array_equal(x, y, equal_nan=True)  # a waiting team is untouched
        for t in np.flatnonzero(running):
            trajectories[t].append(_snapshot(core, t))
        done += running
    for t, seed in enumerate(SEEDS):
        alone = _alone(options, seed, commands[t])
        for k, (x, y) in enumerate(zip(trajectories[t], alone, strict=True)):
            for a, c in zip(x, y, strict=True):
                assert np.array_equal(a, c, equal_nan=True), f"team {t} step {k}"


def test_an_all_true_mask_is_a_plain_step() -> None:
    options = _options()
    a, c = TeamBatch(options, 2), TeamBatch(options, 2)
    a.reset([1, 2])
    c.reset([1, 2])
    commands = np.random.default_rng(0).uniform(-1, 1, (2, 4, 3))
    for _ in range(5):
        a.advance(commands)
        c.advance(commands, np.ones(2, dtype=np.bool_))
    assert np.array_equal(a.world.positions, c.world.positions)
    assert np.array_equal(observations(a), observations(c))
