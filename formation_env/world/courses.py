"""Built-in courses for the leader, and the pure-pursuit path follower that drives it.

A :class:`~formation_env.world.config.Course` lists waypoints relative to the
leader's start (x forward, y to the left). :class:`PathFollower` maps them
into the world (shifted to the leader's start and turned by its start heading)
and steers along the polyline start -> waypoints by pure pursuit.
:func:`arena_for` sizes an arena that holds the formation along the whole course.

Units are SI throughout (metres, radians, seconds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping
from formation_env.world.angles import wrap
from formation_env.world.config import Course, Obstacle

__all__ = [
    "COURSES",
    "PathFollower",
    "arena_for",
    "course",
    "course_names",
    "pillar",
    "rounded_polyline",
]

Point = tuple[float, float]

CORNER_RADIUS = 0.5
"""Radius in metres of the rounded corners of the built-in courses."""


def rounded_polyline(corners: Sequence[Point], radius: float, pieces: int = 6) -> tuple[Point, ...]:
    """Replace the inner corners of a polyline by circular arcs.

    Args:
        corners: The polyline's points, the first one the start (not returned).
        radius: Arc radius in metres; each leg must be long enough for its arcs.
        pieces: Chords per arc.

    Returns:
        The points after the start: tangent points, arc points and the last corner,
        rounded to micrometres.

    >>> rounded_polyline([(0, 0), (2, 0), (2, 2)], 0.5, pieces=2)
    ((1.5, 0.0), (1.853553, 0.146447), (2.0, 0.5), (2.0, 2.0))
    """
    points: list[Point] = []
    for k in range(1, len(corners) - 1):
        (ax, ay), (bx, by), (cx, cy) = corners[k - 1], corners[k], corners[k + 1]
        u = (bx - ax, by - ay)
        v = (cx - bx, cy - by)
        turn = math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])
        if abs(turn) < 1e-9:
            continue
        lu = math.hypot(*u)
        d = radius * math.tan(abs(turn) / 2.0)
        entry = (bx - u[0] / lu * d, by - u[1] / lu * d)
        side = 1.0 if turn > 0 else -1.0  # centre to the left (+) or right (-)
        centre = (entry[0] - side * u[1] / lu * radius, entry[1] + side * u[0] / lu * radius)
        start = math.atan2(entry[1] - centre[1], entry[0] - centre[0])
        for j in range(pieces + 1):
            a = start + turn * j / pieces
            points.append((centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)))
    points.append((float(corners[-1][0]), float(corners[-1][1])))
    return tuple((round(x, 6) + 0.0, round(y, 6) + 0.0) for x, y in points)


def _box(x0: float, y0: float, x1: float, y1: float) -> Obstacle:
    """A solid axis-aligned box."""
    return Obstacle(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def pillar(x: float, y: float, radius: float = 0.025, sides: int = 8) -> Obstacle:
    """A thin round pillar: a regular polygon of ``sides`` around ``(x, y)``, m.

    >>> len(pillar(1.0, 0.0).vertices)
    8
    """
    return Obstacle(
        tuple(
            (
                round(x + radius * math.cos(2.0 * math.pi * k / sides), 6) + 0.0,
                round(y + radius * math.sin(2.0 * math.pi * k / sides), 6) + 0.0,
            )
            for k in range(sides)
        )
    )


_TURN_CORNERS: tuple[Point, ...] = ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (4.0, 2.0))
"""2 m ahead, 90 deg left, 2 m, 90 deg right, 2 m."""

_TURNS = rounded_polyline(_TURN_CORNERS, CORNER_RADIUS)

# Inside each corner, beyond the arc's centre, at least 0.54 m from the
# leader's path: a box in the corner and a wall along the next leg, where they
# can cut sight lines between robots that have turned the corner and robots
# still before it, or that cut the corner.
_CORNER_OBSTACLES = (
    _box(1.0, 0.6, 1.45, 1.0),
    Obstacle(((1.45, 1.15), (1.45, 1.65))),
    _box(2.6, 1.0, 3.0, 1.45),
    Obstacle(((3.15, 1.45), (3.65, 1.45))),
)

# A pole on the first leg, 0.17 m left of the leader's path: the leader
# passes it (an AIBO with 10 mm to spare), its formation does not. It stands
# inside the AIBO diamond, between the lanes of the leader and of the robots
# behind it on the left, which must give way to pass it, and it cuts the
# diamond's sight lines across it meanwhile. (No formation passes a post
# within its own width on a straight leg without giving way: the diamond's
# bodies, as the triangle's and the staircase's, cover their width without a
# gap.)
_POLE = pillar(1.0, 0.17, 0.01)

COURSES: Mapping[str, Course] = FrozenMapping(
    {
        "straight-6m": Course("straight-6m", ((6.0, 0.0),), speed=0.12),
        "turns": Course("turns", _TURNS, speed=0.12),
        "obstacles": Course("obstacles", _TURNS, speed=0.12, obstacles=_CORNER_OBSTACLES),
        "pillars": Course("pillars", _TURNS, speed=0.12, obstacles=(*_CORNER_OBSTACLES, _POLE)),
    }
)
"""The built-in courses by name: ``straight-6m`` (thesis Section 5.1: an
obstacle-free straight line of about six metres), ``turns`` (2 m, a 90 deg
left turn, 2 m, a 90 deg right turn, 2 m; corners rounded to 0.5 m) and
``obstacles`` (``turns`` with boxes and walls inside the corners) and
``pillars`` (``obstacles`` and a pole of 20 mm on the first leg, inside the
AIBO diamond: its followers must give way to pass it, and it hides their
targets meanwhile)."""


def course_names() -> list[str]:
    """Names of the built-in courses."""
    return list(COURSES)


def course(name_or_course: str | Course) -> Course:
    """Return a built-in course by name, or a :class:`Course` unchanged.

    Raises:
        ScenarioError: Unknown course name (field ``course``).
    """
    if isinstance(name_or_course, Course):
        return name_or_course
    try:
        return COURSES[name_or_course]
    except (KeyError, TypeError):
        raise ScenarioError(
            "course", f"unknown course {name_or_course!r}; expected one of {course_names()}"
        ) from None


def _point(name: str, value: npt.ArrayLike) -> Point:
    """``value`` as a finite ``(x, y)``, or raise naming ``name``."""
    try:
        xy = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        xy = np.full(0, np.nan)
    if xy.shape != (2,) or not np.isfinite(xy).all():
        raise ScenarioError(name, f"expected a finite (x, y), got {value!r}")
    return float(xy[0]), float(xy[1])


def _to_world(c: Course, start: Point, heading: float) -> list[Point]:
    """The course polyline (start first) in world coordinates."""
    cos, sin = math.cos(heading), math.sin(heading)
    sx, sy = start
    return [(sx, sy)] + [(sx + cos * x - sin * y, sy + sin * x + cos * y) for x, y in c.waypoints]


class PathFollower:
    """Pure-pursuit steering along a course.

    Args:
        course: The course (its waypoints relative to the leader's start).
        start: The leader's start position in the world, m.
        start_heading: The leader's start heading, rad; the course's x axis
            points this way.
        lookahead: Distance along the path from the leader's projection to the
            point it steers to, m.
        max_turn_rate: Largest turn rate it commands, rad/s.
        slow_distance: The leader slows linearly over the last this many
            metres, down to a fifth of the course speed.

    Raises:
        ScenarioError: ``start`` or ``start_heading`` not finite, or ``lookahead``,
            ``max_turn_rate`` or ``slow_distance`` not > 0.
    """

    def __init__(
        self,
        course: Course,
        start: npt.ArrayLike,
        start_heading: float = 0.0,
        lookahead: float = 0.3,
        max_turn_rate: float = 1.0,
        slow_distance: float = 0.3,
    ) -> None:
        for name, value in (
            ("lookahead", lookahead),
            ("max_turn_rate", max_turn_rate),
            ("slow_distance", slow_distance),
        ):
            if not (isinstance(value, int | float) and 0.0 < value < math.inf):
                raise ScenarioError(name, f"expected a finite number > 0, got {value!r}")
        self.course = course
        self.lookahead = float(lookahead)
        self.max_turn_rate = float(max_turn_rate)
        self.slow_distance = float(slow_distance)
        if not math.isfinite(start_heading):
            raise ScenarioError("start_heading", f"expected a finite angle, got {start_heading!r}")
        self.points = _to_world(course, _point("start", start), float(start_heading))
        self._cum = [0.0]
        for a, b in zip(self.points, self.points[1:], strict=False):
            self._cum.append(self._cum[-1] + math.dist(a, b))
        self.length = self._cum[-1]
        self._s = 0.0
        self._segment = 0
        self._done = False

    def _point_at(self, s: float) -> Point:
        """The point at arc length ``s`` along the path (clamped to its ends)."""
        if s >= self.length:
            return self.points[-1]
        k = self._segment
        while k + 1 < len(self._cum) - 1 and self._cum[k + 1] <= s:
            k += 1
        (ax, ay), (bx, by) = self.points[k], self.points[k + 1]
        seg = self._cum[k + 1] - self._cum[k]
        t = 0.0 if seg == 0.0 else (s - self._cum[k]) / seg
        return (ax + t * (bx - ax), ay + t * (by - ay))

    def _nearest(self, x: float, y: float, first: int, limit: float) -> tuple[float, int]:
        """Arc length and segment of the nearest point on segments ``first``.. starting <= limit."""
        best, best_s, best_k = math.inf, self._s, self._segment
        for k in range(first, len(self.points) - 1):
            if self._cum[k] > limit:
                break
            (ax, ay), (bx, by) = self.points[k], self.points[k + 1]
            dx, dy = bx - ax, by - ay
            seg2 = dx * dx + dy * dy
            t = 0.0 if seg2 == 0.0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / seg2))
            d = math.hypot(ax + t * dx - x, ay + t * dy - y)
            if d < best:
                best, best_s, best_k = d, self._cum[k] + t * (self._cum[k + 1] - self._cum[k]), k
        return best_s, best_k

    def _project(self, x: float, y: float) -> None:
        """Advance the progress to the nearest point on the segments starting just ahead."""
        s, k = self._nearest(x, y, self._segment, self._s + 2.0 * self.lookahead + 0.5)
        if s >= self._s:
            self._s, self._segment = s, k

    def skip_to(self, position: npt.ArrayLike) -> None:
        """Set the progress to the path point nearest to ``position`` (m), ahead or behind.

        For a follower created for a robot that is already under way, such as
        a new leader taking over.
        """
        x, y = _point("position", position)
        self._s, self._segment = self._nearest(x, y, 0, math.inf)
        self._done = False

    @property
    def path(self) -> npt.NDArray[np.float64]:
        """``(M, 2)`` the polyline in world coordinates, m: the start, then the waypoints."""
        return np.array(self.points, dtype=np.float64)

    def command(self, position: npt.ArrayLike, heading: float) -> tuple[float, float]:
        """Steer from ``position`` (m) and ``heading`` (rad).

        Returns:
            ``(forward, turn)``: forward speed in m/s (the course speed, less
            when slowing for the end or facing away from the path; 0 when done)
            and turn rate in rad/s.
        """
        x, y = _point("position", position)
        if not math.isfinite(heading):
            raise ScenarioError("heading", f"expected a finite angle, got {heading!r}")
        end = self.points[-1]
        if self._done or math.dist((x, y), end) <= self.course.tolerance:
            self._done = True
            self._s = self.length
            return 0.0, 0.0
        self._project(x, y)
        tx, ty = self._point_at(self._s + self.lookahead)
        distance = math.hypot(tx - x, ty - y)
        alpha = wrap(math.atan2(ty - y, tx - x) - heading)
        speed = self.course.speed
        turn = speed * 2.0 * math.sin(alpha) / max(distance, 1e-9)
        if abs(alpha) > math.pi / 2.0:  # facing away: turn on the spot, full rate
            turn = math.copysign(self.max_turn_rate, alpha)
        turn = min(self.max_turn_rate, max(-self.max_turn_rate, turn))
        remaining = max(self.length - self._s, math.dist((x, y), end))
        slow = min(1.0, max(0.2, remaining / self.slow_distance))
        facing = min(1.0, max(0.0, math.cos(alpha) / math.cos(math.pi / 4.0)))
        return speed * slow * facing, turn

    @property
    def done(self) -> bool:
        """Whether the final waypoint has come within the course tolerance."""
        return self._done

    @property
    def progress(self) -> float:
        """Fraction of the course length covered, in [0, 1]."""
        if self._done or self.length == 0.0:
            return 1.0
        return min(1.0, self._s / self.length)

    @property
    def remaining(self) -> float:
        """Metres of the course still ahead (0 when done)."""
        return 0.0 if self._done else max(0.0, self.length - self._s)


def arena_for(
    course: Course,
    positions: npt.ArrayLike,
    margin: float | None = None,
    *,
    start: npt.ArrayLike = (0.0, 0.0),
    heading: float = 0.0,
) -> tuple[float, float, float, float]:
    """An arena holding the formation at its start and wherever the course takes it.

    The formation may turn along the course, so it is swept as a disc around
    the leader with the radius of its farthest robot from the leader's start.

    Args:
        course: The course.
        positions: ``(N, 2)`` start positions of the robots, m.
        margin: Free space around it all, m (``None``: ``course.margin``).
        start: The leader's start position (the course's origin), m.
        heading: The leader's start heading (the course's x axis), rad.

    Returns:
        ``(xmin, ymin, xmax, ymax)`` in metres.

    Raises:
        ScenarioError: ``positions`` is not a finite ``(N, 2)`` array or
            ``margin`` is negative.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] != 2 or not np.isfinite(p).all():
        raise ScenarioError("positions", f"expected a finite (N, 2) array, got {positions!r}")
    m = course.margin if margin is None else float(margin)
    if not 0.0 <= m < math.inf:
        raise ScenarioError("margin", f"expected a finite number >= 0, got {margin!r}")
    path = np.array(_to_world(course, _point("start", start), float(heading)))
    reach = float(np.max(np.hypot(*(p - path[0]).T)))
    low = np.minimum(p.min(axis=0), path.min(axis=0) - reach) - m
    high = np.maximum(p.max(axis=0), path.max(axis=0) + reach) + m
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))
