"""Per-step episode events of every team in one compiled loop: hidden targets and contacts.

:func:`record_events` adds, for each team, the step's *hidden targets* (a
follower whose target is within its sensor's range and field of view but
behind a body or an obstacle: sensing's flags ``in_range & in_view &
~line_of_sight``) and the *contacts begun* (a robot newly touching another
robot or an obstacle). Touching is decided from the poses alone, after the
step, with a tolerance ``tol`` in metres:

* robots ``i`` and ``j`` touch when their centres are at most
  ``r_i + r_j + tol`` apart;
* robot ``i`` touches obstacle ``k`` when its centre is at most
  ``r_i + e + tol`` from one of ``k``'s edges of radius ``e`` (the half
  thickness of a wall, 0 for a polygon's side), or lies inside ``k`` when
  ``k`` is a solid polygon (the even-odd rule).

A pair counts once per contact: when it touches now and did not at the last
step (kept in ``touching``). The arrays are packed into few arguments: the
call itself costs more than the loop for one team. Units: m.

:func:`fill_proximity` writes the proximity ring's readings into the
observations: per robot the gap to the nearest obstacle and to the nearest
other robot, with their bearings.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["fill_proximity", "proximity_team", "record_events"]

F = npt.NDArray[np.float64]
I = npt.NDArray[np.int64]  # noqa: E741
B = npt.NDArray[np.bool_]


@njit(cache=True)
def _along(x: float, y: float, edges: F, e: int) -> float:
    """Where on edge ``e`` the point nearest to ``(x, y)`` lies: its fraction in [0, 1]."""
    ax, ay = edges[e, 0], edges[e, 1]
    ex, ey = edges[e, 2] - ax, edges[e, 3] - ay
    length2 = ex * ex + ey * ey
    if length2 > 0.0:
        t: float = min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / length2))
        return t
    return 0.0


@njit(cache=True)
def _crosses(x: float, y: float, edges: F, e: int) -> bool:
    """Whether edge ``e`` crosses the ray from ``(x, y)`` to the right (the even-odd rule)."""
    ax, ay, by = edges[e, 0], edges[e, 1], edges[e, 3]
    crosses: bool = (ay > y) != (by > y) and x < ax + (y - ay) * (edges[e, 2] - ax) / (by - ay)
    return crosses


@njit(cache=True)
def _touches(x: float, y: float, reach: float, first: int, end: int, edges: F) -> int:
    """Where a disc at ``(x, y)`` with radius plus tolerance ``reach`` is: 1 on an edge.

    ``edges[first:end]`` are one obstacle's. Returns 1 when the disc touches
    one of them, else 2 when its centre lies inside their outline (the
    even-odd rule), else 0.
    """
    inside = False
    for e in range(first, end):
        ax, ay = edges[e, 0], edges[e, 1]
        t = _along(x, y, edges, e)
        dx, dy = x - ax - t * (edges[e, 2] - ax), y - ay - t * (edges[e, 3] - ay)
        limit = reach + edges[e, 4]
        if dx * dx + dy * dy <= limit * limit:
            return 1
        if _crosses(x, y, edges, e):
            inside = not inside
    return 2 if inside else 0


@njit(cache=True)
def record_events(
    pos: F,
    body: F,
    flags: B,
    edges: F,
    parts: I,
    boxes: F,
    tol: float,
    rows: B,
    count: bool,
    touching: B,
    counts: I,
) -> None:
    """Add this step's hidden targets and contacts begun of the teams in ``rows``.

    Args:
        pos: ``(B, N, 2)`` robot centres after the step, m.
        body: ``(N,)`` body radii, m.
        flags: ``(B, N, 6)`` this step's sensing flags (columns 0, 1, 2:
            in range, in view, line of sight; a robot without a target is
            neither in range nor in view).
        edges: ``(E, 5)`` the obstacles' edges, obstacle by obstacle:
            ``x0, y0, x1, y1`` and the edge's radius, m.
        parts: ``(K, 3)`` per obstacle its first edge, its end (one past its
            last edge) and 1 for a solid polygon (its inside touches), else 0.
        boxes: ``(K, 4)`` ``xmin, ymin, xmax, ymax`` of each obstacle,
            edge radii included, m.
        tol: Gap in metres up to which two shapes count as touching.
        rows: ``(B,)`` the teams to update; the others are left as they are.
        count: Whether this step counts (False at a reset: only ``touching``
            is set, from the start poses).
        touching: ``(B, N, N + K)`` in and out: whether robot ``i`` touched
            robot ``j > i`` (column ``j``) or obstacle ``k`` (column
            ``N + k``) at the last step; updated in place.
        counts: ``(B, N + 1)`` in and out: per robot the follower-steps with
            a hidden target (columns ``0..N-1``), then the contacts begun
            (column ``N``); updated in place when ``count``.
    """
    teams, n = flags.shape[0], flags.shape[1]
    obstacles = parts.shape[0]
    for b in range(teams):
        if not rows[b]:
            continue
        begun = 0
        for i in range(n):
            if count and flags[b, i, 0] and flags[b, i, 1] and not flags[b, i, 2]:
                counts[b, i] += 1
            x, y = pos[b, i, 0], pos[b, i, 1]
            for j in range(i + 1, n):
                dx, dy = pos[b, j, 0] - x, pos[b, j, 1] - y
                limit = body[i] + body[j] + tol
                now = dx * dx + dy * dy <= limit * limit
                if now and not touching[b, i, j]:
                    begun += 1
                touching[b, i, j] = now
            reach = body[i] + tol
            for k in range(obstacles):
                now = not (
                    x < boxes[k, 0] - reach
                    or x > boxes[k, 2] + reach
                    or y < boxes[k, 1] - reach
                    or y > boxes[k, 3] + reach
                )
                if now:  # near the box: the edges decide
                    where = _touches(x, y, reach, parts[k, 0], parts[k, 1], edges)
                    now = where == 1 or (where == 2 and parts[k, 2] == 1)
                if now and not touching[b, i, n + k]:
                    begun += 1
                touching[b, i, n + k] = now
        if count:
            counts[b, n] += begun


@njit(cache=True)
def fill_proximity(
    pos: F,
    heading: F,
    body: F,
    edges: F,
    parts: I,
    boxes: F,
    reach: float,
    columns: I,
    out: npt.NDArray[np.float32],
) -> None:
    """Every robot's proximity-ring readings into its observation row.

    For robot ``i`` the nearest obstacle (or wall) and the nearest other
    robot: the gap between the surfaces (centre distance less the body
    radius and the edge's radius, or the other robot's radius; 0 when
    touching or inside a solid polygon) and the bearing from the heading of
    the nearest point (of the other robot: its centre). A gap beyond
    ``reach`` reads as ``reach`` with bearing 0.

    Args:
        pos: ``(B, N, 2)`` robot centres, m.
        heading: ``(B, N)`` headings, rad.
        body: ``(N,)`` body radii, m.
        edges: ``(E, 5)`` the obstacles' edges (as :func:`record_events` takes them).
        parts: ``(K, 3)`` per obstacle its first edge, its end and whether it is solid.
        boxes: ``(K, 4)`` the obstacles' bounding boxes, m.
        reach: The proximity range, m.
        columns: Indices of ``obstacle_gap``, ``obstacle_bearing``,
            ``robot_gap`` and ``robot_bearing`` in an observation row.
        out: ``(B, N, W)`` float32 observations, those four columns written.
    """
    for b in range(pos.shape[0]):
        proximity_team(b, pos, heading, body, edges, parts, boxes, reach, columns, out)


@njit(cache=True)
def proximity_team(
    b: int,
    pos: F,
    heading: F,
    body: F,
    edges: F,
    parts: I,
    boxes: F,
    reach: float,
    columns: I,
    out: npt.NDArray[np.float32],
) -> None:
    """:func:`fill_proximity` of team ``b`` alone (its rows of ``out``)."""
    n = pos.shape[1]
    for i in range(n):
        x, y = pos[b, i, 0], pos[b, i, 1]
        far = reach + body[i]
        best, bx, by = reach, 0.0, 0.0
        for k in range(parts.shape[0]):
            if (
                x < boxes[k, 0] - far
                or x > boxes[k, 2] + far
                or y < boxes[k, 1] - far
                or y > boxes[k, 3] + far
            ):
                continue
            inside = False
            near, nx, ny = math.inf, 0.0, 0.0
            for e in range(parts[k, 0], parts[k, 1]):
                ax, ay = edges[e, 0], edges[e, 1]
                t = _along(x, y, edges, e)
                dx = ax + t * (edges[e, 2] - ax) - x
                dy = ay + t * (edges[e, 3] - ay) - y
                gap = math.sqrt(dx * dx + dy * dy) - body[i] - edges[e, 4]
                if gap < near:
                    near, nx, ny = gap, dx, dy
                if _crosses(x, y, edges, e):
                    inside = not inside
            if inside and parts[k, 2] == 1:
                near = -1.0  # inside a solid polygon: touching, towards its nearest edge
            if near < best:
                best, bx, by = near, nx, ny
        _write(out, b, i, columns[0], columns[1], best, bx, by, heading[b, i], reach)
        best, bx, by = reach, 0.0, 0.0
        for j in range(n):
            if j == i:
                continue
            dx, dy = pos[b, j, 0] - x, pos[b, j, 1] - y
            gap = math.sqrt(dx * dx + dy * dy) - body[i] - body[j]
            if gap < best:
                best, bx, by = gap, dx, dy
        _write(out, b, i, columns[2], columns[3], best, bx, by, heading[b, i], reach)


@njit(cache=True)
def _write(
    out: npt.NDArray[np.float32],
    b: int,
    i: int,
    column: int,
    angle_column: int,
    gap: float,
    dx: float,
    dy: float,
    heading: float,
    reach: float,
) -> None:
    """One proximity reading (gap at ``column``, bearing at ``angle_column``) into ``out[b, i]``."""
    if gap >= reach:
        out[b, i, column] = np.float32(reach)
        out[b, i, angle_column] = 0.0
        return
    bearing = math.atan2(dy, dx) - heading
    bearing = math.pi - (math.pi - bearing) % (2.0 * math.pi)
    out[b, i, column] = np.float32(max(0.0, gap))
    out[b, i, angle_column] = np.float32(bearing)
