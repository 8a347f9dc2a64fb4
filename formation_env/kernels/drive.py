"""The robots' drive commands for every team's pymunk space, in one compiled loop.

What :meth:`formation_env.world.physics.World.advance` computes with numpy
before each substep, robot by robot with the same operations (``cos`` and
``sin`` are the C library's in both): speed and turn-rate limits and
acceleration windows (:func:`limit`), then the batch buffer that pymunk reads
(:func:`drive_rows`). Units: m/s, rad/s, rad.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.scalar import wrap

__all__ = [
    "drive_rows", "drive_team", "in_unit_box", "limit", "limit_team", "move_pans", "pan_team",
    "read_rows", "read_team", "split_commands", "split_team",
]  # fmt: skip

F = npt.NDArray[np.float64]


@njit(cache=True, inline="always")
def _window(command: float, current: float, step: float, top: float, bottom: float) -> float:
    """``max(min(command, min(current + step, top)), max(current - step, bottom))``."""
    high = current + step
    if top < high:
        high = top
    low = current - step
    if bottom > low:
        low = bottom
    value = command if command < high else high
    return value if value > low else low


@njit(cache=True)
def limit(
    forward: F,
    turn: F,
    speeds: F,
    turns: F,
    dv: F,
    dw: F,
    max_speed: F,
    min_speed: F,
    max_turn: F,
) -> None:
    """Limit ``forward`` and ``turn`` (``(B, N)``) in place to each robot's window.

    The forward speed is clipped to ``[min_speed, max_speed]`` (m/s; ``min_speed``
    is ``-max_speed`` for a robot that can reverse, 0 for one that cannot), the
    turn rate to ``[-max_turn, max_turn]`` (rad/s), and both to at most ``dv``
    (``dw``) from the current speed (turn rate) ``speeds`` (``turns``).
    """
    for b in range(forward.shape[0]):
        limit_team(b, forward, turn, speeds, turns, dv, dw, max_speed, min_speed, max_turn)


@njit(cache=True)
def limit_team(
    b: int,
    forward: F,
    turn: F,
    speeds: F,
    turns: F,
    dv: F,
    dw: F,
    max_speed: F,
    min_speed: F,
    max_turn: F,
) -> None:
    """:func:`limit` of team ``b`` alone."""
    for i in range(forward.shape[1]):
        forward[b, i] = _window(forward[b, i], speeds[b, i], dv[i], max_speed[i], min_speed[i])
        top = max_turn[i]
        turn[b, i] = _window(turn[b, i], turns[b, i], dw[i], top, -top)


@njit(cache=True)
def drive_rows(
    got: F,
    out: F,
    forward: F,
    turn: F,
    lead: float,
    angle: int,
    velocity: int,
    set_velocity: int,
    set_spin: int,
) -> None:
    """Fill the set buffer of every team for the next substep.

    Args:
        got: ``(B, rows, get stride)`` the bodies as read (robots first).
        out: ``(B, rows, set stride)`` to write: each robot keeps its velocity
            and turns at ``turn``; its drive (row ``N + i``) moves at
            ``forward`` along the heading it will have halfway through the
            substep, ``angle + lead * turn``.
        forward: ``(B, N)`` limited forward speeds, m/s.
        turn: ``(B, N)`` limited turn rates, rad/s.
        lead: Seconds ahead at which the heading is aimed (1.5 substeps).
        angle: Column of the angle in ``got``.
        velocity: First column of the velocity in ``got``.
        set_velocity: First column of the velocity in ``out``.
        set_spin: Column of the angular velocity in ``out``.
    """
    for b in range(forward.shape[0]):
        drive_team(b, got, out, forward, turn, lead, angle, velocity, set_velocity, set_spin)


@njit(cache=True)
def drive_team(
    b: int,
    got: F,
    out: F,
    forward: F,
    turn: F,
    lead: float,
    angle: int,
    velocity: int,
    set_velocity: int,
    set_spin: int,
) -> None:
    """:func:`drive_rows` of team ``b`` alone."""
    n = forward.shape[1]
    for i in range(n):
        w = turn[b, i]
        out[b, i, set_velocity] = got[b, i, velocity]
        out[b, i, set_velocity + 1] = got[b, i, velocity + 1]
        out[b, i, set_spin] = w
        aim = got[b, i, angle] + w * lead
        f = forward[b, i]
        out[b, n + i, set_velocity] = f * math.cos(aim)
        out[b, n + i, set_velocity + 1] = f * math.sin(aim)


@njit(cache=True)
def move_pans(
    pans: F,
    rates: F,
    max_rate: F,
    dt: float,
    pan_min: F,
    pan_max: F,
    stuck: F,
    out: F,
) -> None:
    """Every sensor head's pan after one step, into ``out`` (``(B, N)``, rad).

    The rate (rad/s) is clipped to ``[-max_rate, max_rate]``, integrated over
    ``dt`` (s), replaced by ``stuck`` where that is not NaN (a stuck head;
    ``stuck`` may be ``(0, 0)`` for none), and clipped to ``[pan_min, pan_max]``.
    """
    for b in range(pans.shape[0]):
        pan_team(b, pans, rates, max_rate, dt, pan_min, pan_max, stuck, out)


@njit(cache=True)
def pan_team(
    b: int,
    pans: F,
    rates: F,
    max_rate: F,
    dt: float,
    pan_min: F,
    pan_max: F,
    stuck: F,
    out: F,
) -> None:
    """:func:`move_pans` of team ``b`` alone."""
    held = stuck.shape[0] > 0
    for i in range(pans.shape[1]):
        top = max_rate[i]
        rate = rates[b, i]
        rate = rate if rate < top else top
        rate = rate if rate > -top else -top
        moved = pans[b, i] + rate * dt
        if held and not math.isnan(stuck[b, i]):
            moved = stuck[b, i]
        high = pan_max[b, i]
        moved = moved if moved < high else high
        low = pan_min[b, i]
        out[b, i] = moved if moved > low else low


@njit(cache=True)
def split_commands(
    commands: F, max_speed: F, max_turn: F, max_pan_rate: F, forward: F, turn: F, rates: F
) -> None:
    """Scale ``(B, N, 3)`` actions in [-1, 1] to each robot's limits.

    Writes ``forward`` (m/s), ``turn`` (rad/s) and pan ``rates`` (rad/s),
    each ``(B, N)``: column ``k`` of ``commands`` times the robot's maximum,
    the one product numpy's broadcasting computes.
    """
    for b in range(forward.shape[0]):
        split_team(b, commands, max_speed, max_turn, max_pan_rate, forward, turn, rates)


@njit(cache=True)
def split_team(
    b: int, commands: F, max_speed: F, max_turn: F, max_pan_rate: F, forward: F, turn: F, rates: F
) -> None:
    """:func:`split_commands` of team ``b`` alone."""
    for i in range(forward.shape[1]):
        forward[b, i] = commands[b, i, 0] * max_speed[i]
        turn[b, i] = commands[b, i, 1] * max_turn[i]
        rates[b, i] = commands[b, i, 2] * max_pan_rate[i]


@njit(cache=True)
def read_rows(
    got: F, n: int, position: int, angle: int, positions: F, angles: F, headings: F
) -> None:
    """The robots' poses from the bodies as read (``got``, ``(B, rows, stride)``).

    Writes ``positions`` (``(B, N, 2)``, m), ``angles`` (``(B, N)``, the
    bodies' unwrapped angles, rad) and ``headings`` (the angles wrapped to
    (-pi, pi] as :func:`formation_env.world.angles.wrap_angle` wraps them).
    """
    for b in range(got.shape[0]):
        read_team(b, got, n, position, angle, positions, angles, headings)


@njit(cache=True)
def read_team(
    b: int, got: F, n: int, position: int, angle: int, positions: F, angles: F, headings: F
) -> None:
    """:func:`read_rows` of team ``b`` alone."""
    for i in range(n):
        positions[b, i, 0] = got[b, i, position]
        positions[b, i, 1] = got[b, i, position + 1]
        a = got[b, i, angle]
        angles[b, i] = a
        headings[b, i] = wrap(a)


@njit(cache=True)
def in_unit_box(values: F) -> bool:
    """Whether every element of ``values`` lies in [-1, 1] (False for NaN)."""
    for x in values.flat:  # noqa: SIM110 (numba does not compile all() over a generator)
        if not abs(x) <= 1.0:
            return False
    return True
