"""Pure-pursuit steering of every team's leader in one compiled loop.

:func:`pursue` is :meth:`formation_env.world.courses.PathFollower.command`
for ``B`` followers at once, step for step the same floating-point
operations (Python's ``min``/``max`` tie rules included), so a leader steers
the same in a batch as alone. State per team: arc length ``s``, segment,
done flag; the path of team ``b`` is ``points[b]`` with cumulative lengths
``cum[b]``. Units: metres, radians, seconds.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.scalar import hypot, wrap

__all__ = ["pursue"]

_QUARTER = math.cos(math.pi / 4.0)
_HALF_PI = math.pi / 2.0


@njit(cache=True, inline="always")
def _max(a: float, b: float) -> float:
    return b if b > a else a  # Python's max(a, b): the first of equals


@njit(cache=True, inline="always")
def _min(a: float, b: float) -> float:
    return b if b < a else a  # Python's min(a, b)


@njit(cache=True)
def _nearest(
    points: npt.NDArray[np.float64],
    cum: npt.NDArray[np.float64],
    x: float,
    y: float,
    first: int,
    limit: float,
    s: float,
    segment: int,
) -> tuple[float, int]:
    best = math.inf
    best_s = s
    best_k = segment
    for k in range(first, points.shape[0] - 1):
        if cum[k] > limit:
            break
        ax, ay = points[k, 0], points[k, 1]
        dx = points[k + 1, 0] - ax
        dy = points[k + 1, 1] - ay
        seg2 = dx * dx + dy * dy
        t = 0.0 if seg2 == 0.0 else _min(1.0, _max(0.0, ((x - ax) * dx + (y - ay) * dy) / seg2))
        d = hypot(ax + t * dx - x, ay + t * dy - y)
        if d < best:
            best = d
            best_s = cum[k] + t * (cum[k + 1] - cum[k])
            best_k = k
    return best_s, best_k


@njit(cache=True)
def pursue(
    points: npt.NDArray[np.float64],
    cum: npt.NDArray[np.float64],
    length: npt.NDArray[np.float64],
    s: npt.NDArray[np.float64],
    segment: npt.NDArray[np.int64],
    done: npt.NDArray[np.bool_],
    drive: npt.NDArray[np.bool_],
    pos: npt.NDArray[np.float64],
    headings: npt.NDArray[np.float64],
    leader: npt.NDArray[np.int64],
    lookahead: float,
    max_turn_rate: float,
    slow_distance: float,
    speed: float,
    tolerance: float,
    forward: npt.NDArray[np.float64],
    turn: npt.NDArray[np.float64],
) -> None:
    """Steer the leader ``leader[b]`` of every team ``b`` with ``drive[b]``.

    Reads its position in ``pos`` (``(B, N, 2)``) and heading in ``headings``
    (``(B, N)``), writes its ``forward[b, leader[b]]`` (m/s) and
    ``turn[b, leader[b]]`` (rad/s), and updates the state arrays ``s``,
    ``segment``, ``done`` in place. Teams without ``drive`` get zeros.
    ``points``: ``(B, M, 2)``; ``cum``: ``(B, M)``.
    """
    m = points.shape[1]
    for b in range(pos.shape[0]):
        lead = leader[b]
        if not drive[b]:
            forward[b, lead] = 0.0
            turn[b, lead] = 0.0
            continue
        px, py = pos[b, lead, 0], pos[b, lead, 1]
        ex, ey = points[b, m - 1, 0], points[b, m - 1, 1]
        if done[b] or hypot(px - ex, py - ey) <= tolerance:
            done[b] = True
            s[b] = length[b]
            forward[b, lead] = 0.0
            turn[b, lead] = 0.0
            continue
        # Advance the progress to the nearest point on the segments just ahead.
        limit = s[b] + 2.0 * lookahead + 0.5
        near_s, near_k = _nearest(points[b], cum[b], px, py, segment[b], limit, s[b], segment[b])
        if near_s >= s[b]:
            s[b] = near_s
            segment[b] = near_k
        # The point ``lookahead`` further along the path.
        ahead = s[b] + lookahead
        if ahead >= length[b]:
            tx, ty = ex, ey
        else:
            k = segment[b]
            while k + 1 < m - 1 and cum[b, k + 1] <= ahead:
                k += 1
            ax, ay = points[b, k, 0], points[b, k, 1]
            bx, by = points[b, k + 1, 0], points[b, k + 1, 1]
            seg = cum[b, k + 1] - cum[b, k]
            t = 0.0 if seg == 0.0 else (ahead - cum[b, k]) / seg
            tx, ty = ax + t * (bx - ax), ay + t * (by - ay)
        distance = hypot(tx - px, ty - py)
        alpha = wrap(math.atan2(ty - py, tx - px) - headings[b, lead])
        w = speed * 2.0 * math.sin(alpha) / _max(distance, 1e-9)
        if abs(alpha) > _HALF_PI:  # facing away: turn on the spot, full rate
            w = math.copysign(max_turn_rate, alpha)
        w = _min(max_turn_rate, _max(-max_turn_rate, w))
        remaining = _max(length[b] - s[b], hypot(px - ex, py - ey))
        slow = _min(1.0, _max(0.2, remaining / slow_distance))
        facing = _min(1.0, _max(0.0, math.cos(alpha) / _QUARTER))
        forward[b, lead] = speed * slow * facing
        turn[b, lead] = w
