"""Robots whose type says ``reverse: false`` never drive backwards: World, BatchWorld, TeamBatch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_env.core import TeamBatch
from formation_env.envs.options import resolve_options
from formation_env.errors import ScenarioError
from formation_env.scenario import Scenario
from formation_env.world.batch_physics import BatchWorld
from formation_env.world.config import Dynamics, Obstacle
from formation_env.world.physics import World

R = 0.15


def _world(positions, headings, reverse=None, **kwargs) -> World:
    n = len(positions)
    return World(positions, headings, [R] * n, [Dynamics()] * n, reverse=reverse, **kwargs)


def _along(w: World, before: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """Each robot's displacement since ``before`` along its heading, m."""
    delta = w.positions - before
    return delta[:, 0] * np.cos(headings) + delta[:, 1] * np.sin(headings)


def test_full_backwards_stops_a_robot_that_cannot_reverse():
    headings = np.array([0.7, 0.7, -2.0])
    w = _world([[0.0, 0.0], [0.0, 2.0], [2.0, 0.0]], headings, reverse=[False, True, False])
    start = w.positions
    back = np.full(3, -0.3)
    for _ in range(50):
        before = w.positions
        w.step(back, np.zeros(3))
        assert (w.speeds[[0, 2]] >= 0.0).all()
        assert (_along(w, before, headings)[[0, 2]] >= 0.0).all()
    assert w.speeds.tolist() == [0.0, -0.3, 0.0]
    moved = _along(w, start, headings)
    assert moved[0] == moved[2] == 0.0
    assert moved[1] < -1.0  # the one that can reverse does (about 50 * 0.03 m)


def test_commanded_backwards_while_driving_forward_it_brakes_to_a_stop():
    w = _world([[0.0, 0.0]], [0.0], reverse=[False])
    for _ in range(10):
        w.step([0.3], [0.0])
    speeds, xs = [], []
    for _ in range(20):
        w.step([-0.3], [1.0])  # backwards and turning: it turns, braking at its deceleration
        speeds.append(float(w.speeds[0]))
        xs.append(float(w.positions[0, 0]))
    np.testing.assert_allclose(speeds[:5], [0.24, 0.18, 0.12, 0.06, 0.0], atol=1e-12)
    assert min(speeds) == 0.0
    assert w.turn_rates[0] == 1.0
    assert np.diff(xs[:5]).min() > 0.0  # still rolling on while it brakes


def test_a_robot_that_can_reverse_moves_exactly_as_without_the_flag():
    def run(reverse):
        w = _world([[0.0, 0.0], [0.5, 0.1]], [0.0, 3.0], reverse=reverse)
        rng = np.random.default_rng(5)
        for _ in range(100):
            w.step(rng.uniform(-0.4, 0.4, 2), rng.uniform(-2.0, 2.0, 2))
        return w

    a, b = run(None), run([True, True])
    assert a.positions.tobytes() == b.positions.tobytes()
    assert a.speeds.tobytes() == b.speeds.tobytes()


def test_a_collision_may_still_push_it_back():
    # Robot 1 drives head on into robot 0, which faces it and is told to reverse.
    w = _world([[0.0, 0.0], [0.5, 0.0]], [0.0, math.pi], reverse=[False, True])
    for _ in range(60):
        w.step([-0.3, 0.3], [0.0, 0.0])
        assert w.speeds[0] == 0.0
    assert w.positions[0, 0] < -0.2  # shoved backwards: not driving


def _teams(rng: np.random.Generator, reverse: list[bool]) -> World:
    n = len(reverse)
    return _world(
        rng.uniform(-0.8, 0.8, size=(n, 2)) * [1.0, 0.3] + np.arange(n)[:, None] * [0.0, 0.35],
        rng.uniform(-math.pi, math.pi, size=n),
        reverse=reverse,
        obstacles=[Obstacle(((0.0, 2.5), (0.5, 2.0), (1.0, 2.5)))],
        arena=(-2.0, -2.0, 2.0, 3.0),
    )


def test_a_batch_of_worlds_agrees_with_each_world_alone():
    reverse = [False, True, False, True, False]
    alone = _teams(np.random.default_rng(7), reverse)
    batch = BatchWorld([_teams(np.random.default_rng(k), reverse) for k in (7, 1, 2)])
    commands = np.random.default_rng(3)
    low = np.array([not r for r in reverse])
    for _ in range(200):
        forward = commands.uniform(-0.4, 0.4, size=(3, 5))
        turn = commands.uniform(-2.0, 2.0, size=(3, 5))
        alone.step(forward[0], turn[0])
        batch.advance(forward, turn)
        assert (batch.speeds[:, low] >= 0.0).all()
    assert (batch.speeds[:, ~low] < 0.0).any()
    assert batch.positions[0].tobytes() == alone.positions.tobytes()
    assert batch.headings[0].tobytes() == alone.headings.tobytes()
    assert batch.speeds[0].tobytes() == alone.speeds.tobytes()


def test_a_batch_refuses_worlds_that_differ_in_who_can_reverse():
    rng = np.random.default_rng(0)
    worlds = [_teams(rng, [True, False]), _teams(rng, [True, True])]
    with pytest.raises(ScenarioError, match=r"^worlds:"):
        BatchWorld(worlds)


@pytest.mark.parametrize("reverse", [[True], [1, 0], ["yes", "no"], [[True, False]]])
def test_bad_reverse_flags_raise_naming_the_argument(reverse):
    with pytest.raises(ScenarioError) as info:
        _world([[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0], reverse=reverse)
    assert info.value.field == "reverse"


def test_the_core_keeps_the_followers_speeds_non_negative(forward_diamond: Scenario):
    options = resolve_options(forward_diamond, "straight-6m", None, 100, {})
    assert options.can_reverse == (True, False, False, False)
    core = TeamBatch(options, 2)
    core.reset([0, 1])
    assert core.can_reverse.tolist() == [True, False, False, False]
    commands = np.zeros((2, 4, 3))
    commands[:, :, 0] = -1.0
    start = core.world.positions.copy()
    for _ in range(30):
        core.advance(commands)
        assert (core.world.speeds[:, 1:] >= 0.0).all()
    np.testing.assert_array_equal(core.world.positions[:, 1:], start[:, 1:])
