"""The proximity ring's readings against brute force, and in the env's observations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_env
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.world.config import Obstacle
from formation_env.world.contacts import ObstacleShapes, proximity

REACH = layout.PROXIMITY_RANGE
BOX = Obstacle(((1.0, -0.5), (2.0, -0.5), (2.0, 0.5), (1.0, 0.5)))
WALL = Obstacle(((0.0, 1.0), (1.0, 1.0)), thickness=0.2)  # faces at y = 0.9 and 1.1


def _surface(obstacle: Obstacle, samples: int = 4000) -> tuple[np.ndarray, float]:
    """Dense points on ``obstacle``'s outline (a wall: its centre line) and the edge radius."""
    v = np.array(obstacle.vertices, dtype=np.float64)
    if len(v) == 2:
        ends = [(v[0], v[1])]
        radius = obstacle.thickness / 2.0
    else:
        ends = [(v[k], v[(k + 1) % len(v)]) for k in range(len(v))]
        radius = 0.0
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in ends]), radius


def _inside(point: np.ndarray, obstacle: Obstacle) -> bool:
    """Whether ``point`` lies inside a polygon obstacle (ray casting)."""
    v = obstacle.vertices
    if len(v) == 2:
        return False
    inside = False
    x, y = point
    for (ax, ay), (bx, by) in zip(v, (*v[1:], v[0]), strict=True):
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return inside


def _brute(positions, headings, radii, obstacles):
    """The readings by sampling every outline: ``(N, 4)`` as :func:`proximity` lays them out."""
    out = np.zeros((len(positions), 4))
    for i, (p, h, r) in enumerate(zip(positions, headings, radii, strict=True)):
        best, point = math.inf, p
        for o in obstacles:
            surface, edge = _surface(o)
            d = np.hypot(*(surface - p).T) - r - edge
            k = int(np.argmin(d))
            gap = -1.0 if _inside(p, o) else d[k]
            if gap < best:
                best, point = gap, surface[k]
        others = [j for j in range(len(positions)) if j != i]
        gaps = [math.dist(p, positions[j]) - r - radii[j] for j in others]
        nearest = (min(gaps), positions[others[int(np.argmin(gaps))]]) if gaps else (math.inf, p)
        for column, (gap, q) in enumerate([(best, point), nearest]):
            if gap >= REACH:
                out[i, 2 * column : 2 * column + 2] = REACH, 0.0
            else:
                angle = math.atan2(q[1] - p[1], q[0] - p[0]) - h
                out[i, 2 * column] = max(0.0, gap)
                out[i, 2 * column + 1] = math.remainder(angle, 2 * math.pi)
    return out


coordinate = st.floats(-0.5, 2.5, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=4),
    headings=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    radius=st.floats(0.05, 0.2),
)
def test_readings_match_brute_force(points, headings, radius) -> None:
    positions = np.array(points, dtype=np.float64)
    n = len(points)
    radii = np.full(n, radius)
    heads = np.array(headings[:n])
    got = proximity(positions, heads, radii, ObstacleShapes.of([BOX, WALL]), REACH)
    want = _brute(positions, heads, radii, [BOX, WALL])
    # gaps within the sampling's resolution (a quarter millimetre) and float32 rounding
    np.testing.assert_allclose(got[:, [0, 2]], want[:, [0, 2]], atol=5e-4)
    for i in range(n):
        for column in (1, 3):
            if want[i, column - 1] < REACH - 1e-3 and want[i, column - 1] > 1e-3:
                turn = math.remainder(got[i, column] - want[i, column], 2 * math.pi)
                assert abs(turn) < 0.02, (i, column, got[i], want[i])


def test_nothing_in_range_reads_the_range_and_bearing_zero() -> None:
    got = proximity(np.array([[5.0, 5.0], [5.0, 6.0]]), np.zeros(2), np.full(2, 0.1),
                    ObstacleShapes.of([BOX]), REACH)  # fmt: skip
    np.testing.assert_allclose(got, [[REACH, 0.0, REACH, 0.0]] * 2, rtol=1e-7)


def test_touching_reads_zero_and_inside_a_box_too() -> None:
    # robot 0 touches the box's left face; robot 1 sits inside the box
    got = proximity(np.array([[0.9, 0.0], [1.5, 0.2]]), np.zeros(2),
                    np.full(2, 0.1), ObstacleShapes.of([BOX]), REACH)  # fmt: skip
    assert got[0, 0] == pytest.approx(0.0, abs=1e-7)
    assert got[0, 1] == pytest.approx(0.0, abs=1e-6)  # the face is straight ahead
    assert got[1, 0] == 0.0
    assert got[1, 1] == pytest.approx(math.pi / 2, abs=1e-6)  # nearest edge y = 0.5: to its left


def test_robot_bearing_points_at_the_nearest_robot_in_the_robot_frame() -> None:
    positions = np.array([[0.0, 0.0], [0.0, 0.35], [0.5, 0.0]])
    got = proximity(positions, np.array([math.pi / 2, 0.0, 0.0]), np.full(3, 0.1),
                    ObstacleShapes.of([]), REACH)  # fmt: skip
    assert got[0, 2] == pytest.approx(0.15)  # robot 1, 0.35 m away, straight ahead
    assert got[0, 3] == pytest.approx(0.0, abs=1e-6)
    assert got[2, 2] == pytest.approx(0.3, abs=1e-6)  # robot 0 at 0.5 m: out of range
    assert got[2, 3] == 0.0


def test_bad_shapes_are_named() -> None:
    with pytest.raises(ScenarioError, match="headings"):
        proximity(np.zeros((2, 2)), np.zeros(3), np.zeros(2), ObstacleShapes.of([]), REACH)


def test_observations_carry_the_readings_of_the_start_poses() -> None:
    env = formation_env.parallel_env("stairs-9-mixed", "straight-6m")
    obs, _ = env.reset(seed=0)
    gap, bearing = layout.obs_index("robot_gap"), layout.obs_index("robot_bearing")
    # r0 leads, r1 300 mm straight behind it: a gap of 100 mm between the 100 mm bodies
    assert obs["r0"][gap] == pytest.approx(0.1)
    assert abs(obs["r0"][bearing]) == pytest.approx(math.pi)
    # r1 and r2 are 200 mm apart: touching
    assert obs["r1"][gap] == pytest.approx(0.0, abs=1e-6)
    for name in env.agents:
        assert obs[name][layout.obs_index("obstacle_gap")] == pytest.approx(REACH)
    assert env.observation_space("r0").contains(obs["r0"])
