"""Contacts between robots and with obstacles, decided from the poses.

The physics (:mod:`formation_env.world.physics`) gives each robot a disc, each
wall obstacle a segment of its thickness, each polygon obstacle its solid
outline and the arena four walls; Chipmunk steps them in a compiled loop that
Python never sees (:mod:`formation_env.world.spaces`). Whether two of them
touch is decided here again, geometrically, from the robots' centres after
each step (see :mod:`formation_env.kernels.events`): robots ``i`` and ``j``
touch when their centres are at most ``r_i + r_j +`` :data:`CONTACT_TOLERANCE`
apart, and a robot touches an obstacle when its centre is at most its radius
plus the edge's radius plus :data:`CONTACT_TOLERANCE` from one of the
obstacle's edges (or inside a solid polygon). An obstacle is one thing, however
many edges it has: sliding along a box past its corner stays one contact. The
arena's four walls are four obstacles, after the course's.

:func:`proximity` gives what each robot's proximity ring reads from the same
shapes: the gap to the nearest obstacle and to the nearest other robot, with
bearings (the observation's ``obstacle_gap`` ... ``robot_bearing``).

Units are SI (metres).

Example:
    >>> from formation_env.world.config import Obstacle
    >>> shapes = ObstacleShapes.of([Obstacle(((1.0, -1.0), (1.0, 1.0)), thickness=0.2)])
    >>> touching(np.array([[0.0, 0.0], [0.75, 0.0]]), np.full(2, 0.15), shapes).tolist()
    [[False, False, False], [False, False, True]]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.kernels.events import fill_proximity, record_events
from formation_env.world.config import Obstacle
from formation_env.world.pymunk_space import WALL_THICKNESS

__all__ = ["CONTACT_TOLERANCE", "ObstacleShapes", "proximity", "touching"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

CONTACT_TOLERANCE = 1e-3
"""Gap in metres up to which two shapes count as touching.

The physics' own :data:`~formation_env.world.pymunk_space.COLLISION_SLOP`: Chipmunk
lets shapes in contact overlap by up to this much and pushes them apart beyond
it, so shapes resting against each other stay within a millimetre of contact
distance on either side, and a tolerance of a millimetre keeps them touching
step after step (numerical jitter around the contact distance never counts a
new contact). Shapes that pass within a millimetre without touching count as a
contact too.
"""


@dataclass(frozen=True, eq=False)
class ObstacleShapes:
    """The obstacles as the contact test reads them; ``K`` obstacles with ``E`` edges.

    Attributes:
        edges: ``(E, 5)`` edges, obstacle by obstacle: ``x0, y0, x1, y1`` and
            the edge's radius (a wall's half thickness, 0 for a polygon's
            side), m.
        parts: ``(K, 3)`` per obstacle the index of its first edge, one past
            its last, and 1 if it is a solid polygon (else 0).
        boxes: ``(K, 4)`` ``xmin, ymin, xmax, ymax`` of each obstacle, edge
            radii included, m.
    """

    edges: FloatArray
    parts: npt.NDArray[np.int64]
    boxes: FloatArray

    @classmethod
    def of(
        cls,
        obstacles: Sequence[Obstacle],
        arena: tuple[float, float, float, float] | None = None,
    ) -> ObstacleShapes:
        """The shapes of ``obstacles``, then of the walls of ``arena`` as the physics builds them.

        Args:
            obstacles: The course's obstacles (a 2-vertex one is a wall of its
                thickness, more vertices a solid polygon).
            arena: ``(xmin, ymin, xmax, ymax)`` in metres whose walls' inner
                faces lie on these bounds (each :data:`WALL_THICKNESS` thick);
                ``None`` for none.
        """
        parts: list[tuple[list[tuple[tuple[float, float], tuple[float, float]]], float, bool]]
        parts = [
            (o.edges, o.thickness / 2.0 if len(o.vertices) == 2 else 0.0, len(o.vertices) > 2)
            for o in obstacles
        ]
        if arena is not None:
            x0, y0, x1, y1 = arena
            t = WALL_THICKNESS / 2.0  # the corners of pymunk_space._walls, in its arithmetic
            a, b, c, d = (x0 - t, y0 - t), (x1 + t, y0 - t), (x1 + t, y1 + t), (x0 - t, y1 + t)
            parts += [([(u, v)], t, False) for u, v in ((a, b), (b, c), (c, d), (d, a))]
        edges = np.array(
            [(*u, *v, radius) for part, radius, _ in parts for u, v in part], dtype=np.float64
        ).reshape(-1, 5)
        ends = np.cumsum([len(part) for part, _, _ in parts], dtype=np.int64)
        index = np.zeros((len(parts), 3), dtype=np.int64)
        index[:, 1] = ends
        index[1:, 0] = ends[:-1]
        index[:, 2] = [solid for _, _, solid in parts]
        boxes = np.empty((len(parts), 4))
        for k, (part, radius, _) in enumerate(parts):
            points = np.array(part, dtype=np.float64).reshape(-1, 2)
            boxes[k, :2] = points.min(axis=0) - radius
            boxes[k, 2:] = points.max(axis=0) + radius
        return cls(edges, index, boxes)

    @property
    def count(self) -> int:
        """Number of obstacles ``K`` (the arena's walls included)."""
        return int(self.parts.shape[0])


def touching(
    positions: FloatArray,
    radii: FloatArray,
    shapes: ObstacleShapes,
    tolerance: float = CONTACT_TOLERANCE,
) -> BoolArray:
    """Which pairs touch, as the contact count decides it: ``(N, N + K)`` booleans.

    Row ``i``, column ``j > i``: robots ``i`` and ``j`` touch (columns
    ``j <= i`` are False); column ``N + k``: robot ``i`` touches obstacle ``k``.

    Args:
        positions: ``(N, 2)`` robot centres, m.
        radii: ``(N,)`` body radii, m.
        shapes: The obstacles.
        tolerance: Gap in metres up to which shapes touch.

    Raises:
        ScenarioError: ``positions`` or ``radii`` has the wrong shape.
    """
    points = np.ascontiguousarray(positions, dtype=np.float64)
    n = points.shape[0]
    if points.shape != (n, 2):
        raise ScenarioError("positions", f"expected shape (N, 2), got {points.shape}")
    body = np.ascontiguousarray(radii, dtype=np.float64)
    if body.shape != (n,):
        raise ScenarioError("radii", f"expected shape ({n},), got {body.shape}")
    out = np.zeros((1, n, n + shapes.count), dtype=np.bool_)
    record_events(
        points[None], body, np.zeros((1, n, 6), dtype=np.bool_), shapes.edges, shapes.parts,
        shapes.boxes, float(tolerance), np.ones(1, dtype=np.bool_), False, out,
        np.zeros((1, n + 1), dtype=np.int64),
    )  # fmt: skip
    result: BoolArray = out[0]
    return result


def proximity(
    positions: FloatArray,
    headings: FloatArray,
    radii: FloatArray,
    shapes: ObstacleShapes,
    reach: float,
) -> FloatArray:
    """Each robot's proximity-ring readings: ``(N, 4)`` float32 values as float64.

    Columns: the gap (m) from the body to the nearest obstacle or wall, its
    bearing from the heading (rad), the gap to the nearest other robot's body
    and the bearing of that robot's centre. A gap is 0 when touching (or
    inside a solid polygon); nothing within ``reach`` reads ``reach``, bearing 0.

    Args:
        positions: ``(N, 2)`` robot centres, m.
        headings: ``(N,)`` headings, rad.
        radii: ``(N,)`` body radii, m.
        shapes: The obstacles.
        reach: The ring's range, m.

    Raises:
        ScenarioError: An argument has the wrong shape.
    """
    points = np.ascontiguousarray(positions, dtype=np.float64)
    n = points.shape[0]
    if points.shape != (n, 2):
        raise ScenarioError("positions", f"expected shape (N, 2), got {points.shape}")
    for name, value in (("headings", headings), ("radii", radii)):
        if np.shape(value) != (n,):
            raise ScenarioError(name, f"expected shape ({n},), got {np.shape(value)}")
    out = np.zeros((1, n, 4), dtype=np.float32)
    fill_proximity(
        points[None], np.asarray(headings, dtype=np.float64)[None],
        np.ascontiguousarray(radii, dtype=np.float64), shapes.edges, shapes.parts, shapes.boxes,
        float(reach), np.arange(4, dtype=np.int64), out,
    )  # fmt: skip
    result: FloatArray = out[0].astype(np.float64)
    return result
