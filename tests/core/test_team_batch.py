"""TeamBatch: teams edited, paused or reset one at a time leave the others alone."""

from __future__ import annotations

import numpy as np
import pytest

from formation_env.core import TeamBatch
from formation_env.core.observe import observations
from formation_env.envs.options import resolve_options
from formation_env.errors import ScenarioError


def _batch(b: int, **options: object) -> TeamBatch:
    return TeamBatch(resolve_options("aibo-diamond", "turns", None, 1500, options), b)


def test_editing_one_team_changes_only_that_team() -> None:
    core = _batch(3)
    core.reset([0, 0, 0])
    before = core.graphs.targets[0, 3]
    other = next(u for u in range(4) if u not in (3, before, core.graphs.leader[1]))
    core.set_target(1, 3, other)  # in team 1 robot 3 follows another robot
    assert core.graphs.targets[1, 3] == other
    assert core.graphs.targets[0, 3] == core.graphs.targets[2, 3] == before
    core.set_paused(2, True)
    commands = np.zeros((3, 4, 3))
    for _ in range(30):
        core.advance(commands)
    lead = core.graphs.leader
    x = core.world.positions[np.arange(3), lead, 0]
    assert x[2] == pytest.approx(0.0, abs=1e-9) and x[0] > 0.05
    obs = observations(core)
    assert np.array_equal(obs[0], observations(core)[0])


def test_resetting_some_teams_keeps_the_others_running() -> None:
    core = _batch(2)
    twin = _batch(2)
    core.reset([1, 2])
    twin.reset([1, 2])
    commands = np.random.default_rng(0).uniform(-1, 1, (40, 2, 4, 3))
    for t in range(20):
        core.advance(commands[t])
        twin.advance(commands[t])
    core.reset([7], [0])  # only team 0 starts over
    assert core.steps.tolist() == [0, 20]
    for t in range(20, 40):
        core.advance(commands[t])
        twin.advance(commands[t])
    assert np.array_equal(observations(core)[1], observations(twin)[1])
    assert np.array_equal(core.world.positions[1], twin.world.positions[1])


def test_views_are_read_only_and_first_reset_starts_all() -> None:
    core = _batch(2)
    with pytest.raises(ScenarioError, match=r"^teams: the first reset"):
        core.reset([0], [1])
    core.reset()
    with pytest.raises(ValueError):
        core.frames_lost[0, 0] = 3
    with pytest.raises(ValueError):
        core.world.positions[0, 0, 0] = 1.0
    with pytest.raises(ScenarioError, match=r"^teams:"):
        core.reset([0], [5])
    with pytest.raises(ScenarioError, match=r"^seed:"):
        core.reset([-3], [0])
