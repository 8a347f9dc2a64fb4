"""Contacts decided from poses, and the episode counters built on them, by hand."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from formation_env.core.events import EpisodeEvents
from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel, Dynamics, Obstacle
from formation_env.world.contacts import CONTACT_TOLERANCE, ObstacleShapes, touching
from formation_env.world.physics import WALL_THICKNESS, World
from formation_env.world.sensing import SensorGeometry, sense

R = 0.15
TOL = CONTACT_TOLERANCE
BOX = Obstacle(((1.0, -0.5), (2.0, -0.5), (2.0, 0.5), (1.0, 0.5)))
WALL = Obstacle(((0.0, 1.0), (1.0, 1.0)), thickness=0.2)  # faces at y = 0.9 and 1.1
# An L: the square (0, 0)-(2, 2) less its upper right quarter (1, 1)-(2, 2).
ELL = Obstacle(((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)))


def _pair(gap: float) -> bool:
    """Whether two robots of radius R whose surfaces are ``gap`` apart touch."""
    positions = np.array([[0.0, 0.0], [2 * R + gap, 0.0]])
    return bool(touching(positions, np.full(2, R), ObstacleShapes.of([]))[0, 1])


def _one(x: float, y: float, obstacle: Obstacle, radius: float = R) -> bool:
    """Whether one robot at ``(x, y)`` touches ``obstacle``."""
    shapes = ObstacleShapes.of([obstacle])
    return bool(touching(np.array([[x, y]]), np.array([radius]), shapes)[0, 1])


def test_tolerance_is_a_millimetre() -> None:
    assert TOL == 1e-3


@pytest.mark.parametrize(
    ("gap", "touch"),
    [(-0.05, True), (0.0, True), (0.9e-3, True), (1.1e-3, False), (0.01, False)],
)
def test_two_robots_touch_within_the_tolerance(gap: float, touch: bool) -> None:
    assert _pair(gap) is touch


def test_only_pairs_above_the_diagonal_and_unequal_radii() -> None:
    positions = np.array([[0.0, 0.0], [0.25, 0.0], [5.0, 0.0]])
    radii = np.array([0.1, 0.15, 0.1])
    out = touching(positions, radii, ObstacleShapes.of([]))
    assert out.shape == (3, 3)
    assert out.tolist() == [[False, True, False], [False, False, False], [False, False, False]]
    radii[1] = 0.149  # surfaces 1 mm apart is still touching; 1.1 mm no more
    assert touching(positions, radii, ObstacleShapes.of([]))[0, 1]
    radii[1] = 0.1489
    assert not touching(positions, radii, ObstacleShapes.of([]))[0, 1]


@pytest.mark.parametrize(
    ("x", "y", "touch"),
    [
        (0.5, 0.9 - R, True),  # resting on the wall's lower face
        (0.5, 0.9 - R - 0.9e-3, True),
        (0.5, 0.9 - R - 2e-3, False),
        (0.5, 1.1 + R, True),  # the other face
        (1.0 + 0.1 + R, 1.0, True),  # beyond its end: the end cap
        (1.0 + 0.1 + R + 2e-3, 1.0, False),
        (1.0 + 0.1 + R * math.cos(0.3), 1.0 + 0.1 + R, False),  # by its box, off its end cap
    ],
)
def test_a_robot_touches_a_wall_of_its_thickness(x: float, y: float, touch: bool) -> None:
    assert _one(x, y, WALL) is touch


def test_a_wall_has_no_inside() -> None:
    diagonal = Obstacle(((0.0, 0.0), (1.0, 1.0)))
    assert not _one(0.2, 0.8, diagonal)  # within its bounding box, 0.42 m from it
    assert _one(0.5 - 0.1, 0.5 + 0.1, diagonal)  # 0.14 m from it


@pytest.mark.parametrize(
    ("x", "y", "touch"),
    [
        (1.0 - R, 0.0, True),  # against the left side
        (1.0 - R - 2e-3, 0.0, False),
        (1.5, 0.5 + R + 0.5e-3, True),  # on top
        (2.0 + R / math.sqrt(2), 0.5 + R / math.sqrt(2), True),  # at a corner
        (2.0 + R / math.sqrt(2) + 1e-3, 0.5 + R / math.sqrt(2) + 1e-3, False),
        (1.5, 0.0, True),  # deep inside (further than R from every side)
    ],
)
def test_a_robot_touches_a_solid_box(x: float, y: float, touch: bool) -> None:
    assert _one(x, y, BOX) is touch


def test_the_notch_of_a_concave_obstacle_is_free_space() -> None:
    assert not _one(1.6, 1.6, ELL)  # inside the bounding box, in the notch, far from both sides
    assert _one(1.6, 1.0 + R, ELL)  # on the notch's floor
    assert _one(0.5, 0.5, ELL, radius=0.1)  # inside the L, more than 0.1 from every side
    assert not _one(0.5, 2.3, ELL, radius=0.1)


def test_arena_walls_are_the_physics_walls_four_obstacles_after_the_course() -> None:
    arena = (-1.0, -2.0, 3.0, 4.0)
    shapes = ObstacleShapes.of([BOX, WALL], arena)
    assert shapes.count == 6
    assert shapes.parts.tolist() == [
        [0, 4, 1],
        [4, 5, 0],
        [5, 6, 0],
        [6, 7, 0],
        [7, 8, 0],
        [8, 9, 0],
    ]
    world = World([[0.0, 0.0]], [0.0], [R], [Dynamics()], arena=arena)
    walls = [s for s in world._space.shapes if isinstance(s, pymunk.Segment)]
    physics = sorted((*s.a, *s.b, s.radius) for s in walls)
    assert sorted(map(tuple, shapes.edges[5:].tolist())) == physics
    assert shapes.edges[5, 4] == WALL_THICKNESS / 2
    # A robot against the left bound touches the left wall only; one in the corner two walls.
    near = touching(np.array([[-1.0 + R, 0.0], [3.0 - R, 4.0 - R]]), np.full(2, R), shapes)
    assert near[0, 2:].tolist() == [False, False, False, False, False, True]
    assert near[1, 2:].tolist() == [False, False, False, True, True, False]


def test_shapes_radii_boxes_and_argument_errors() -> None:
    shapes = ObstacleShapes.of([WALL, BOX])
    assert shapes.edges[0].tolist() == [0.0, 1.0, 1.0, 1.0, 0.1]
    assert (shapes.edges[1:, 4] == 0.0).all()
    assert shapes.boxes.tolist() == [[-0.1, 0.9, 1.1, 1.1], [1.0, -0.5, 2.0, 0.5]]
    assert ObstacleShapes.of([]).count == 0
    with pytest.raises(ScenarioError, match=r"^positions:"):
        touching(np.zeros((2, 3)), np.full(2, R), shapes)
    with pytest.raises(ScenarioError, match=r"^radii:"):
        touching(np.zeros((2, 2)), np.full(3, R), shapes)


def _events(b: int, n: int, obstacles=(), radius: float = R) -> EpisodeEvents:
    return EpisodeEvents(ObstacleShapes.of(list(obstacles)), np.full(n, radius), b)


NO_FLAGS = np.zeros((2, 2, 6), dtype=bool)


def test_a_contact_counts_when_it_begins_once_while_held_and_again_after_parting() -> None:
    events = _events(2, 2, [BOX])
    # Team 0: robot 1 closes on robot 0, holds, backs off, comes back.
    # Team 1: robot 0 drives into the box's left side and slides along it past
    # the corner onto its top (one obstacle); robot 1 stays far away.
    gaps = [0.05, 0.02, 0.0, -5e-4, 0.0, 5e-4, 0.01, 0.03, 0.0, 0.0]
    corner = (1.0 - R / math.sqrt(2), 0.5 + R / math.sqrt(2))
    box_path = [(0.7, 0.0), (1.0 - R, 0.0), (1.0 - R, 0.3), (1.0 - R, 0.5), corner]
    box_path += [(1.0, 0.5 + R), (1.3, 0.5 + R), (1.3, 0.8), (1.3, 0.8), (1.3, 0.5 + R)]
    expected = [(0, 0), (0, 1), (1, 1), (1, 1), (1, 1), (1, 1), (1, 1), (1, 1), (2, 1), (2, 2)]
    start = np.array([[[-5.0, 0.0], [-5.0 + 2 * R + 0.1, 0.0]], [[0.5, 0.0], [-3.0, -3.0]]])
    events.restart(np.array([0, 1]), start, NO_FLAGS)
    got = []
    for gap, place, _ in zip(gaps, box_path, expected, strict=True):
        positions = np.array([[[-5.0, 0.0], [-5.0 + 2 * R + gap, 0.0]], [place, [-3.0, -3.0]]])
        events.step(positions, NO_FLAGS)
        got.append(tuple(events.collisions.tolist()))
    assert got == expected
    assert events.touching[1, 0].tolist() == [False, False, True]


def test_a_reset_zeroes_its_teams_and_start_contacts_count_nothing() -> None:
    events = _events(2, 2)
    touch = np.array([[[0.0, 0.0], [2 * R, 0.0]]] * 2)
    apart = np.array([[[0.0, 0.0], [1.0, 0.0]]] * 2)
    events.restart(np.array([0, 1]), touch, NO_FLAGS)
    events.step(touch, NO_FLAGS)  # touching since the start: not begun
    assert events.collisions.tolist() == [0, 0]
    events.step(apart, NO_FLAGS)
    events.step(touch, NO_FLAGS)
    assert events.collisions.tolist() == [1, 1]
    events.restart(np.array([1]), apart, NO_FLAGS)
    assert events.collisions.tolist() == [1, 0]
    events.step(touch, NO_FLAGS)
    assert events.collisions.tolist() == [1, 1]
    with pytest.raises(ValueError):
        events.collisions[0] = 5  # a read-only view


# Robot 0 leads (no target) at the origin; robot 1 follows it from 1 m behind,
# facing it; robot 2 is a third robot placed by each case.
GEOMETRY = SensorGeometry.uniform(3, pan=(-1.5, 1.5), fov=(-0.6, 0.6), range_=(0.2, 1.5))
CERTAIN = DetectionModel(base_probability=1.0, knee=5.0)
ON_LINE = (-0.5, 0.0)
FAR = (5.0, 5.0)
SEGMENT = np.array([[[-0.5, -0.5], [-0.5, 0.5]]])


def _flags(third, heading=0.0, follower=(-1.0, 0.0), segments=None) -> np.ndarray:
    """Sensing flags ``(1, 3, 6)`` of the case, as the core lays them out."""
    r = sense(
        np.array([[0.0, 0.0], follower, third]),
        np.array([0.0, heading, 0.0]),
        np.zeros(3),
        GEOMETRY,
        np.array([-1, 0, 0]),
        np.zeros((0, 2, 2)) if segments is None else segments,
        np.ones(3, bool),
        np.ones(3),
        CERTAIN,
        np.random.default_rng(0),
        radii=np.full(3, 0.1),
    )
    columns = (r.in_range, r.in_view, r.line_of_sight, r.visible, r.detected, r.detector)
    return np.stack(columns, axis=-1)[None]


@pytest.mark.parametrize(
    ("case", "flags", "hidden"),
    [
        ("a robot between", _flags(ON_LINE), [0, 1, 0]),
        ("a wall between", _flags(FAR, segments=SEGMENT), [0, 1, 0]),
        ("nothing between", _flags(FAR), [0, 0, 0]),
        ("a robot beside the line", _flags((-0.5, 0.15)), [0, 0, 0]),
        ("out of view, a robot between", _flags(ON_LINE, heading=math.pi), [0, 0, 0]),
        ("out of range, a robot between", _flags((-1.0, 0.0), follower=(-2.0, 0.0)), [0, 0, 0]),
        ("the third robot behind the follower", _flags((-1.3, 0.0)), [0, 0, 1]),
    ],
)
def test_a_hidden_target_is_in_range_in_view_and_not_in_sight(case, flags, hidden) -> None:
    # Robot 2 follows robot 0 too, facing +x: robot 1 hides the leader from it
    # only when robot 2 stands behind robot 1 on the x axis, within 1.5 m.
    events = _events(1, 3, radius=0.1)
    positions = np.zeros((1, 3, 2))
    events.restart(np.array([0]), positions, flags)
    assert events.hidden_target_steps.tolist() == [[0, 0, 0]]  # a reset counts nothing
    for _ in range(3):
        events.step(positions, flags)
    assert events.hidden_target_steps.tolist() == [[3 * h for h in hidden]], case


def test_the_flags_of_the_cases_are_what_their_names_say() -> None:
    between = _flags(ON_LINE)[0, 1]
    assert between[:3].tolist() == [True, True, False] and not between[3]
    assert _flags(FAR)[0, 1, :4].tolist() == [True, True, True, True]
    assert _flags(ON_LINE, heading=math.pi)[0, 1, :3].tolist() == [True, False, False]
    assert _flags((-1.0, 0.0), follower=(-2.0, 0.0))[0, 1, :3].tolist() == [False, True, False]
    assert _flags(FAR)[0, 0, :2].tolist() == [False, False]  # the leader has no target
