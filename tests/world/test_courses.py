from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.world.config import Course, Dynamics, Obstacle
from formation_env.world.courses import (
    COURSES,
    PathFollower,
    arena_for,
    course,
    course_names,
    rounded_polyline,
)
from formation_env.world.physics import World

DT = 0.1


def polyline(c: Course, start=(0.0, 0.0), heading=0.0) -> np.ndarray:
    cos, sin = math.cos(heading), math.sin(heading)
    pts = [(0.0, 0.0), *c.waypoints]
    return np.array([(start[0] + cos * x - sin * y, start[1] + sin * x + cos * y) for x, y in pts])


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = 0.0 if not d.any() else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(a + t * d - p))


def distance_to_path(p: np.ndarray, path: np.ndarray) -> float:
    return min(point_segment(p, a, b) for a, b in itertools.pairwise(path))


def segments_distance(a, b, c, d) -> float:
    a, b, c, d = map(np.asarray, (a, b, c, d))

    def cross(o, u, v):
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    if cross(a, b, c) * cross(a, b, d) < 0 and cross(c, d, a) * cross(c, d, b) < 0:
        return 0.0
    return min(
        point_segment(a, c, d),
        point_segment(b, c, d),
        point_segment(c, a, b),
        point_segment(d, a, b),
    )


def inside(p, polygon) -> bool:
    hit = False
    for (x1, y1), (x2, y2) in zip(polygon, [*polygon[1:], polygon[0]], strict=True):
        if (y1 > p[1]) != (y2 > p[1]) and p[0] < x1 + (p[1] - y1) * (x2 - x1) / (y2 - y1):
            hit = not hit
    return hit


DYN = Dynamics()


def unicycle(c: Course, start=(0.0, 0.0), heading=0.0, limit=None, dyn=DYN, facing=None):
    """Drive a kinematic unicycle with the World's limits; return poses and the follower."""
    follower = PathFollower(c, start, heading)
    th = heading if facing is None else facing
    x, y, v, w = start[0], start[1], 0.0, 0.0
    poses = [(x, y, th)]
    limit = limit or int(c.length / (c.speed * DT) * 1.25) + 40
    for _ in range(limit):
        cv, cw = follower.command((x, y), th)
        if follower.done:
            break
        cv = float(np.clip(cv, -dyn.max_speed, dyn.max_speed))
        cw = float(np.clip(cw, -dyn.max_turn_rate, dyn.max_turn_rate))
        v = float(np.clip(cv, v - dyn.max_acceleration * DT, v + dyn.max_acceleration * DT))
        w = float(
            np.clip(cw, w - dyn.max_turn_acceleration * DT, w + dyn.max_turn_acceleration * DT)
        )
        x, y, th = x + v * math.cos(th) * DT, y + v * math.sin(th) * DT, th + w * DT
        poses.append((x, y, th))
    return np.array(poses), follower


def test_names_and_lookup():
    assert course_names() == ["straight-6m", "turns", "obstacles", "pillars"]
    assert set(COURSES) == set(course_names())
    for name in course_names():
        assert course(name) is COURSES[name]
        assert course(name).name == name
    custom = Course("mine", ((1.0, 1.0),))
    assert course(custom) is custom
    with pytest.raises(ScenarioError, match="straight-6m") as info:
        course("loop")
    assert info.value.field == "course"
    with pytest.raises(ScenarioError):
        course(3)  # type: ignore[arg-type]


def test_straight_course_is_the_thesis_run():
    c = COURSES["straight-6m"]
    assert c.waypoints == ((6.0, 0.0),)
    assert c.speed == 0.12
    assert c.length == 6.0
    assert c.obstacles == ()


def test_turns_course_shape():
    c = COURSES["turns"]
    assert c.waypoints[-1] == (4.0, 2.0)
    path = polyline(c)
    headings = np.arctan2(*np.diff(path, axis=0).T[::-1])
    assert headings[0] == 0.0 and headings[-1] == 0.0
    assert max(headings) == pytest.approx(math.pi / 2)  # the middle leg runs north
    # Consecutive chords turn by at most 15 degrees: rounded corners.
    assert np.abs(np.diff(headings)).max() <= math.radians(15) + 1e-4
    assert COURSES["obstacles"].waypoints == c.waypoints


def test_rounded_polyline_arcs_are_tangent_and_on_the_circle():
    pts = rounded_polyline([(0, 0), (2, 0), (2, -2)], 0.5, pieces=4)
    assert pts[0] == (1.5, 0.0) and pts[4] == (2.0, -0.5) and pts[-1] == (2.0, -2.0)
    for p in pts[:5]:
        assert math.dist(p, (1.5, -0.5)) == pytest.approx(0.5, abs=1e-6)
    assert rounded_polyline([(0, 0), (1, 0), (2, 0)], 0.5) == ((2.0, 0.0),)


def _gap_to_path(obstacle: Obstacle, path) -> float:
    """Metres between an obstacle's surface and the polyline ``path``."""
    half = obstacle.thickness / 2 if len(obstacle.vertices) == 2 else 0.0
    return (
        min(
            segments_distance(a, b, p, q)
            for a, b in obstacle.edges
            for p, q in itertools.pairwise(path)
        )
        - half
    )


def test_pillars_course_is_the_obstacles_course_and_a_pole_an_aibo_passes():
    obstacles, pillars = COURSES["obstacles"], COURSES["pillars"]
    assert pillars.waypoints == obstacles.waypoints
    assert pillars.obstacles[: len(obstacles.obstacles)] == obstacles.obstacles
    (pole,) = pillars.obstacles[len(obstacles.obstacles) :]
    centre = np.mean(pole.vertices, axis=0)
    assert max(math.dist(v, centre) for v in pole.vertices) == pytest.approx(0.01)
    gap = _gap_to_path(pole, polyline(pillars))
    assert 0.15 < gap < 0.17  # an AIBO (150 mm) on the path passes it; its lane-mates do not
    assert not any(inside(p, pole.vertices) for p in polyline(pillars))


@pytest.mark.parametrize("name", ["straight-6m", "turns", "obstacles"])
def test_obstacles_keep_clear_of_the_path(name):
    c = COURSES[name]
    path = polyline(c)
    for obstacle in c.obstacles:
        half = obstacle.thickness / 2 if len(obstacle.vertices) == 2 else 0.0
        gap = min(
            segments_distance(a, b, p, q)
            for a, b in obstacle.edges
            for p, q in itertools.pairwise(path)
        )
        assert gap - half >= 0.5
        if len(obstacle.vertices) > 2:
            assert not any(inside(p, obstacle.vertices) for p in path)


def test_obstacles_course_has_obstacles_inside_both_corners():
    c = COURSES["obstacles"]
    assert len(c.obstacles) >= 2
    centres = [np.mean(o.vertices, axis=0) for o in c.obstacles]
    assert any(x < 2.0 and y > 0.0 for x, y in centres)  # inside the left turn
    assert any(x > 2.0 and y < 2.0 for x, y in centres)  # inside the right turn


@pytest.mark.parametrize("name", ["straight-6m", "turns", "obstacles", "pillars"])
@pytest.mark.parametrize(
    ("start", "heading"), [((0.0, 0.0), 0.0), ((1.5, -2.0), 2.0)], ids=["origin", "moved"]
)
def test_follower_completes_each_course_within_the_corridor(name, start, heading):
    c = COURSES[name]
    poses, follower = unicycle(c, start, heading)
    path = polyline(c, start, heading)
    assert follower.done
    assert math.dist(poses[-1, :2], path[-1]) <= c.tolerance
    assert len(poses) <= c.length / (c.speed * DT) * 1.1 + 20
    assert max(distance_to_path(p, path) for p in poses[:, :2]) <= 0.3
    assert follower.progress == 1.0 and follower.remaining == 0.0
    assert follower.command(poses[-1, :2], poses[-1, 2]) == (0.0, 0.0)


@pytest.mark.parametrize("name", ["straight-6m", "turns", "obstacles", "pillars"])
def test_follower_drives_a_world_robot_without_touching_obstacles(name):
    c = COURSES[name]
    start = np.array([[0.0, 0.0]])
    w = World(start, [0.0], [0.15], [Dynamics()], c.obstacles, arena_for(c, start))
    follower = PathFollower(c, (0.0, 0.0), 0.0)
    path = polyline(c)
    progress = [0.0]
    for _ in range(int(c.length / (c.speed * DT) * 1.1) + 20):
        forward, turn = follower.command(w.positions[0], float(w.headings[0]))
        if follower.done:
            break
        w.step(np.array([forward]), np.array([turn]))
        assert w.contacts == 0
        assert distance_to_path(w.positions[0], path) <= 0.3
        progress.append(follower.progress)
    assert follower.done
    assert all(0.0 <= p <= 1.0 for p in progress)
    assert progress == sorted(progress)  # progress never goes back


def test_speed_is_the_course_speed_then_slows_at_the_end():
    c = COURSES["straight-6m"]
    f = PathFollower(c, (0.0, 0.0), 0.0)
    assert f.command((1.0, 0.0), 0.0) == pytest.approx((0.12, 0.0))
    assert f.remaining == pytest.approx(5.0)
    assert f.progress == pytest.approx(1.0 / 6.0)
    v, _ = f.command((5.85, 0.0), 0.0)
    assert 0.02 < v < 0.12
    assert not f.done
    f.command((5.95, 0.0), 0.0)
    assert f.done


def test_follower_turns_towards_the_path():
    c = COURSES["straight-6m"]
    v, w = PathFollower(c, (0.0, 0.0), 0.0).command((0.0, 0.2), 0.0)
    assert v > 0 and w < 0  # left of the line: turn right
    v, w = PathFollower(c, (0.0, 0.0), 0.0).command((0.0, 0.0), math.pi)
    assert v == 0.0 and abs(w) > 0  # facing backwards: turn on the spot
    poses, follower = unicycle(c, (0.0, 0.0), 0.0, facing=math.pi)
    assert follower.done  # turned round first
    assert max(distance_to_path(p, polyline(c)) for p in poses[:, :2]) <= 0.3
    poses, follower = unicycle(c, (0.0, 0.0), math.pi)  # the course's x axis turns with it
    assert follower.done
    np.testing.assert_allclose(poses[-1, :2], [-6.0, 0.0], atol=c.tolerance)


def test_bad_follower_arguments():
    c = COURSES["turns"]
    with pytest.raises(ScenarioError, match=r"^lookahead"):
        PathFollower(c, (0.0, 0.0), 0.0, lookahead=0.0)
    f = PathFollower(c, (0.0, 0.0), 0.0)
    with pytest.raises(ScenarioError, match=r"^position"):
        f.command((np.nan, 0.0), 0.0)
    with pytest.raises(ScenarioError, match=r"^heading"):
        f.command((0.0, 0.0), math.inf)


def test_arena_covers_formation_and_course():
    c = COURSES["turns"]
    diamond = np.array([[0.0, 0.0], [-0.26, 0.31], [-0.39, -0.07], [-0.65, 0.24]])
    x0, y0, x1, y1 = arena_for(c, diamond)
    reach = max(np.hypot(*diamond.T))
    assert x0 <= -0.65 - c.margin and y0 <= -reach - c.margin
    assert x1 >= 4.0 + reach + c.margin and y1 >= 2.0 + reach + c.margin
    tight = arena_for(c, diamond, margin=0.0)
    assert tight[0] == pytest.approx(-reach) and tight[2] == pytest.approx(4.0 + reach)
    moved = arena_for(c, diamond + np.array([10.0, 5.0]), start=(10.0, 5.0))
    assert moved == pytest.approx((x0 + 10.0, y0 + 5.0, x1 + 10.0, y1 + 5.0))
    turned = arena_for(COURSES["straight-6m"], diamond, margin=0.0, heading=math.pi / 2)
    assert turned[3] == pytest.approx(6.0 + reach) and turned[1] < 0.0
    with pytest.raises(ScenarioError, match=r"^positions"):
        arena_for(c, [[0.0, 0.0, 0.0]])
    with pytest.raises(ScenarioError, match=r"^margin"):
        arena_for(c, diamond, margin=-1.0)


def test_diamond_starts_clear_of_walls_and_obstacles():
    c = COURSES["obstacles"]
    diamond = np.array([[0.0, 0.0], [-0.26, 0.31], [-0.39, -0.07], [-0.65, 0.24]])
    w = World(
        diamond, np.zeros(4), np.full(4, 0.15), [Dynamics()] * 4, c.obstacles, arena_for(c, diamond)
    )
    w.step(np.zeros(4), np.zeros(4))
    assert w.contacts == 0


def test_path_and_skip_to():
    c = COURSES["turns"]
    f = PathFollower(c, np.array([1.0, 1.0]), 0.0)
    path = f.path
    assert path.shape == (len(c.waypoints) + 1, 2)
    np.testing.assert_allclose(path[0], [1.0, 1.0])
    np.testing.assert_allclose(path[-1], [5.0, 3.0])
    path[0] = 99.0
    assert f.path[0, 0] == 1.0
    f.skip_to((3.1, 2.0))  # on the middle leg
    assert f.remaining == pytest.approx(c.length - f.progress * c.length)
    assert 0.4 < f.progress < 0.6
    f.skip_to((1.2, 1.0))  # back near the start
    assert f.progress == pytest.approx(0.2 / c.length)
    _, follower = unicycle(c, (1.0, 1.0))
    assert follower.done


def test_obstacles_course_obstacles_are_obstacles():
    assert all(isinstance(o, Obstacle) for o in COURSES["obstacles"].obstacles)
