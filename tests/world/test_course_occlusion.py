"""The obstacle courses hide targets: in the turns (teams spanning the corners), at the pole."""

from __future__ import annotations

import numpy as np
import pytest

import formation_env
from formation_env.world.courses import PathFollower
from formation_env.world.sight import line_of_sight


def _blocked_steps(scenario: str, course: str) -> tuple[int, int]:
    """Carry the formation rigidly along the course; count follower-steps with a blocked target."""
    env = formation_env.parallel_env(scenario=scenario, course=course)
    graph = env.control_graph()
    start = env.monitoring_multigraph.geometry.positions / 1000.0
    start = start - start[graph.leader]
    targets = np.array([-1 if u is None else u for u in graph.target])
    follower = PathFollower(env.options.course, np.zeros(2), 0.0)
    position, heading, blocked, steps = np.zeros(2), 0.0, 0, 0
    while not follower.done and steps < 3000:
        forward, turn = follower.command(position, heading)
        heading += turn * 0.1
        position = position + forward * 0.1 * np.array([np.cos(heading), np.sin(heading)])
        rotation = np.array(
            [[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]]
        )
        placed = position + start @ rotation.T
        clear = line_of_sight(placed, np.zeros(len(placed)), targets, env.options.segments)
        blocked += int(((targets >= 0) & ~clear).sum())
        steps += 1
    return blocked, steps


@pytest.mark.parametrize("scenario", ["stairs-9-mixed", "triangle-7-type4"])
def test_obstacles_hide_targets_during_turns(scenario):
    blocked, steps = _blocked_steps(scenario, "obstacles")
    assert follower_done(steps) and blocked > 10


def test_pillars_hide_the_aibo_diamonds_targets_where_obstacles_do_not():
    # carried rigidly, the diamond's sight lines clear the corner obstacles; the pole cuts them
    assert _blocked_steps("aibo-diamond", "obstacles")[0] == 0
    blocked, steps = _blocked_steps("aibo-diamond", "pillars")
    assert follower_done(steps) and blocked > 0


@pytest.mark.parametrize("course", ["straight-6m", "turns"])
def test_courses_without_obstacles_hide_nothing(course):
    blocked, steps = _blocked_steps("stairs-9", course)
    assert follower_done(steps) and blocked == 0


def follower_done(steps: int) -> bool:
    return 0 < steps < 3000
