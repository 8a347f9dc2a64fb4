"""The pymunk space a :class:`~formation_env.world.physics.World` runs in, built once.

:func:`build_space` lays out a fresh :class:`pymunk.Space` (no gravity) in a
fixed order, so that the same inputs give the same space: a dynamic disc per
robot, then per robot its *drive* (a kinematic body tied to it by a pivot
joint whose force is :data:`DRIVE_ACCELERATION` times the mass), then static
shapes for the obstacles (a wall segment of its thickness, a convex polygon,
or the convex parts of a concave one) and the arena's walls. What the space is
made of is kept apart from how :mod:`formation_env.world.physics` drives and
reads it each step (which re-exports the constants here). SI units (metres).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk

from formation_env.world.config import Dynamics, Obstacle

__all__ = ["COLLISION_SLOP", "DRIVE_ACCELERATION", "WALL_THICKNESS", "build_space"]

FloatArray = npt.NDArray[np.float64]

COLLISION_SLOP = 1e-3
"""Overlap in metres that pymunk tolerates between shapes (its default, 0.1, is for pixels)."""

DRIVE_ACCELERATION = 20.0
"""Largest acceleration in m/s^2 with which a robot's drive holds it to its heading and speed."""

WALL_THICKNESS = 0.1
"""Thickness in metres of the arena walls; their inner faces lie on the arena bounds."""

_ROBOT = 1
_STATIC = 2


def _convex(points: Sequence[tuple[float, float]]) -> bool:
    """Whether the polygon through ``points`` is convex (either orientation)."""
    signs = set()
    n = len(points)
    for k in range(n):
        (ax, ay), (bx, by), (cx, cy) = points[k], points[(k + 1) % n], points[(k + 2) % n]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if cross != 0.0:
            signs.add(cross > 0.0)
    return len(signs) <= 1


def _static_shapes(body: Any, obstacle: Obstacle) -> list[Any]:
    """Pymunk shapes of one obstacle attached to the static ``body``."""
    v = obstacle.vertices
    if len(v) == 2:
        return [pymunk.Segment(body, v[0], v[1], obstacle.thickness / 2.0)]
    if _convex(v):
        return [pymunk.Poly(body, v)]
    import pymunk.autogeometry as autogeometry

    parts = autogeometry.convex_decomposition([*v, v[0]], 1e-9)
    return [pymunk.Poly(body, [(float(x), float(y)) for x, y in part]) for part in parts]


def build_space(
    p: FloatArray,
    h: FloatArray,
    r: FloatArray,
    dynamics: Sequence[Dynamics],
    obstacles: Sequence[Obstacle],
    box: FloatArray | None,
) -> tuple[Any, list[Any], list[Any], dict[Any, int]]:
    """Build the space: robots, then their drives, then the static shapes.

    Args:
        p: ``(N, 2)`` start positions of the body centres, m.
        h: ``(N,)`` start headings, rad.
        r: ``(N,)`` body radii, m.
        dynamics: One :class:`~formation_env.world.config.Dynamics` per robot.
        obstacles: Static obstacles.
        box: ``(xmin, ymin, xmax, ymax)`` of the arena walls, m; ``None``: no walls.

    Returns:
        The space, the robots' bodies and their drives in id order, and the
        robot id of each robot's shape.
    """
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = COLLISION_SLOP
    bodies: list[Any] = []
    drives: list[Any] = []
    robot_of: dict[Any, int] = {}
    for i in range(len(p)):
        mass = dynamics[i].mass
        body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, float(r[i])))
        body.position = (float(p[i, 0]), float(p[i, 1]))
        body.angle = float(h[i])
        shape = pymunk.Circle(body, float(r[i]))
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.collision_type = _ROBOT
        space.add(body, shape)
        bodies.append(body)
        robot_of[shape] = i
    for i, body in enumerate(bodies):
        drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        drive.position = body.position
        joint = pymunk.PivotJoint(drive, body, (0.0, 0.0), (0.0, 0.0))
        joint.max_bias = 0.0  # match velocities only, never pull back to the drive
        joint.max_force = dynamics[i].mass * DRIVE_ACCELERATION
        space.add(drive, joint)
        drives.append(drive)
    # pymunk creates the static body on first access; it then takes part in
    # body iteration (and batch records), so create it now, always.
    static = space.static_body
    statics: list[Any] = []
    for obstacle in obstacles:
        statics.extend(_static_shapes(static, obstacle))
    if box is not None:
        statics.extend(_walls(static, *(float(b) for b in box)))
    for shape in statics:
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.collision_type = _STATIC
    space.add(*statics)
    # No collision handlers: a space with callbacks cannot be pickled. Contacts
    # are read from the bodies' arbiters when asked for.
    return space, bodies, drives, robot_of


def _walls(body: Any, x0: float, y0: float, x1: float, y1: float) -> list[Any]:
    """Four wall segments whose inner faces lie on the rectangle's sides."""
    t = WALL_THICKNESS / 2.0
    a, b, c, d = (x0 - t, y0 - t), (x1 + t, y0 - t), (x1 + t, y1 + t), (x0 - t, y1 + t)
    return [pymunk.Segment(body, u, v, t) for u, v in ((a, b), (b, c), (c, d), (d, a))]
