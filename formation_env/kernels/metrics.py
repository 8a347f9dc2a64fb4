"""Formation errors of every follower of every team, in one compiled loop.

:func:`formation_errors` is what :func:`formation_env.core.measures.team_metrics`
documents, robot by robot: errors against the ideal place relative to the
target in the frame of the leader's heading (thesis Section 5.1), and
:func:`formation_flags` what follows from them (within tolerance, connected).
Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.scalar import wrap

__all__ = ["errors_team", "flags_team", "formation_errors", "formation_flags"]

F = npt.NDArray[np.float64]
I = npt.NDArray[np.int64]  # noqa: E741
B = npt.NDArray[np.bool_]


@njit(cache=True)
def formation_errors(
    pos: F,
    heading: F,
    leader: I,
    target_or_self: I,
    follows: B,
    offsets: F,
    desired: F,
    values: F,
) -> None:
    """Write every robot's errors into ``values`` (``(B, N, 5)``).

    Columns: position error (m), distance error (m), angle error (rad), and
    the robot's place relative to its leader in the leader's frame, x ahead
    and y to the left (m). Errors are 0 for robots without a target.

    Args:
        pos: ``(B, N, 2)`` positions, m.
        heading: ``(B, N)`` headings, rad.
        leader: ``(B,)`` leader per team.
        target_or_self: ``(B, N)`` target id, own id for the leader.
        follows: ``(B, N)`` whether each robot has a target.
        offsets: ``(B, N, 2)`` formation offset of each target from its follower, m.
        desired: ``(B, N, 2)`` desired separation (m) and bearing (rad).
        values: ``(B, N, 5)`` out.
    """
    for b in range(follows.shape[0]):
        errors_team(b, pos, heading, leader, target_or_self, follows, offsets, desired, values)


@njit(cache=True)
def errors_team(
    b: int,
    pos: F,
    heading: F,
    leader: I,
    target_or_self: I,
    follows: B,
    offsets: F,
    desired: F,
    values: F,
) -> None:
    """:func:`formation_errors` of team ``b`` alone (its rows of ``values``)."""
    n = follows.shape[1]
    lead = leader[b]
    theta = heading[b, lead]
    c = math.cos(theta)
    s = math.sin(theta)
    lx, ly = pos[b, lead, 0], pos[b, lead, 1]
    for i in range(n):
        xi, yi = pos[b, i, 0], pos[b, i, 1]
        rx, ry = xi - lx, yi - ly
        values[b, i, 3] = rx * c + ry * s
        values[b, i, 4] = -rx * s + ry * c
        if not follows[b, i]:
            values[b, i, 0] = 0.0
            values[b, i, 1] = 0.0
            values[b, i, 2] = 0.0
            continue
        t = target_or_self[b, i]
        tx, ty = pos[b, t, 0], pos[b, t, 1]
        dx, dy = tx - xi, ty - yi
        ox, oy = offsets[b, i, 0], offsets[b, i, 1]
        # The ideal place: the target less its offset, turned into the leader's frame.
        mx = xi - (tx - (ox * c - oy * s))
        my = yi - (ty - (ox * s + oy * c))
        values[b, i, 0] = math.hypot(mx, my)
        values[b, i, 1] = abs(math.hypot(dx, dy) - desired[b, i, 0])
        values[b, i, 2] = abs(wrap(math.atan2(dy, dx) - theta - desired[b, i, 1]))


@njit(cache=True)
def formation_flags(
    values: F,
    frames_lost: I,
    follows: B,
    legal: B,
    big_loss: int,
    distance_tolerance: float,
    angle_tolerance: float,
    within: B,
    connected: B,
) -> None:
    """Tolerance and connectivity flags from :func:`formation_errors`'s ``values``.

    Writes ``within`` (``(B, N, 2)``: distance error <= ``distance_tolerance``
    m, angle error <= ``angle_tolerance`` rad) and ``connected`` (``(B,)``:
    the graph is ``legal`` and no follower has lost its target for more than
    ``big_loss`` frames).
    """
    for b in range(follows.shape[0]):
        flags_team(b, values, frames_lost, follows, legal, big_loss, distance_tolerance,
                   angle_tolerance, within, connected)  # fmt: skip


@njit(cache=True)
def flags_team(
    b: int,
    values: F,
    frames_lost: I,
    follows: B,
    legal: B,
    big_loss: int,
    distance_tolerance: float,
    angle_tolerance: float,
    within: B,
    connected: B,
) -> None:
    """:func:`formation_flags` of team ``b`` alone."""
    ok = legal[b]
    for i in range(follows.shape[1]):
        within[b, i, 0] = values[b, i, 1] <= distance_tolerance
        within[b, i, 1] = values[b, i, 2] <= angle_tolerance
        if follows[b, i] and frames_lost[b, i] > big_loss:
            ok = False
    connected[b] = ok
