"""The numba kernels of the scripted controller's target trackers, and the rules they follow.

A :class:`~formation_env.baselines.estimator.TargetTracker` keeps, per robot,
the odometry of the robot and an alpha-beta estimate of its target's place,
velocity and course; :func:`track_restart`, :func:`track_step` and
:func:`track_update` advance it and :func:`view_heading` reads it. These are
the kernels the controller's (:mod:`formation_env.baselines.kernels`, which
re-exports every public name here) build on, kept apart from its control
laws, pan and avoidance: the estimate of where the target is, not what to do
about it.

The kernels (``@njit``, cached, no fastmath, no parallel) loop over teams and
robots and perform, for each robot, the same scalar operations in the same
order as a plain Python implementation would: numba's ``+ - * /``, ``%`` on
floats (Python's sign rule), ``min``, ``max``, ``abs``, ``math.copysign``,
``math.sqrt``, ``math.atan2``, ``math.sin``, ``math.cos`` and ``math.exp``
agree with CPython bit for bit. ``math.hypot`` does not (CPython uses its own
algorithm, numba the C library's): the kernels call
:func:`formation_env.kernels.scalar.hypot`, a port of CPython's algorithm, so
the compiled controller gives the same bits as the Python one with
``math.hypot``. Units are SI (m, rad, s).

numba's on-disk cache is invalidated by a change of the file that defines a
kernel, not of the files of the kernels it calls or of the constants it
reads: nothing compiled here depends on another file except the scalar
helpers of :mod:`formation_env.kernels.scalar`, and the controller's kernels
depend on this file and that one only. After changing either, drop the stale
caches (``find formation_env -name '*.nb[ic]' -delete``). :func:`wrap` is a
copy of :func:`formation_env.world.angles.wrap` for that reason (the tests
check that they agree bit for bit).

**State layout.** Per robot ``(b, n)``: a row of the ``(B, N, NUM_COLUMNS)``
float64 state (columns :data:`X` ... :data:`LOST_TIME`, see
:class:`~formation_env.baselines.estimator.TargetTracker`), ``has_track[b, n]``
(bool) and ``updates[b, n]`` (int64); the tracker's parameters form a
``(NUM_PARAMS,)`` vector (:data:`DT` ...).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from formation_env.kernels.scalar import hypot as _cpython_hypot

__all__ = [
    "NUM_COLUMNS", "NUM_PARAMS", "hypot", "hypot_py", "jit", "track_restart", "track_step",
    "track_update", "view_heading", "wrap",
]  # fmt: skip

_N0 = 2
_MAX_TURN = 2.0  # rad/s: no robot turns faster; clips the turn rate's raw samples

# Columns of the float state of one robot (units as in TargetTracker's attributes).
X, Y, THETA, SPEED, PX, PY, UX, UY, HEADING, TURN_RATE, COURSE, COURSE_RATE = range(12)
COURSE_SPEED, LOST_TIME = 12, 13
NUM_COLUMNS = 14
# Entries of the parameter vector (TargetTracker's arguments, in order).
DT, ALPHA, BETA, HEADING_SPEED, TURN_SMOOTHING, COAST_TIME, STALE_DECAY = range(7)
RESET_DISTANCE, COURSE_ALPHA, COURSE_BETA, SPEED_SMOOTHING, PRIOR_SPEED = range(7, 12)
NUM_PARAMS = 12

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Counts = npt.NDArray[np.int64]

_F = TypeVar("_F", bound=Callable[..., Any])


def jit(func: _F) -> _F:
    """``func`` compiled by numba in nopython mode, cached on disk, without fastmath.

    The compiled function keeps the Python one's signature for type checkers;
    its Python original stays reachable as ``.py_func``.
    """
    return cast(_F, numba.njit(cache=True)(func))


hypot_py = math.hypot
"""``math.hypot``: what the Python side of the controller calls."""

hypot = _cpython_hypot
"""Compiled ``math.hypot``, rounded as CPython rounds it (:mod:`formation_env.kernels.scalar`)."""

_TWO_PI = 2.0 * math.pi


@jit
def wrap(angle: float) -> float:
    """``angle`` (rad) wrapped to (-pi, pi]: :func:`formation_env.world.angles.wrap`, compiled."""
    return math.pi - (math.pi - angle) % _TWO_PI


@jit
def track_restart(s: Floats, track: Flags, updates: Counts, b: int, n: int) -> None:
    """Forget robot ``(b, n)``'s target estimate (keep the odometry): a new edge or episode."""
    r = s[b, n]
    track[b, n] = False
    r[PX] = r[PY] = r[UX] = r[UY] = 0.0
    r[HEADING] = r[COURSE] = r[THETA]
    r[TURN_RATE] = r[COURSE_RATE] = 0.0
    r[COURSE_SPEED] = r[SPEED]
    r[LOST_TIME] = 0.0
    updates[b, n] = 0


@jit
def track_step(
    p: Floats, s: Floats, track: Flags, b: int, n: int, speed: float, turn_rate: float
) -> None:
    """Advance robot ``(b, n)``'s odometry by one step at ``speed`` (m/s), ``turn_rate`` (rad/s)."""
    r = s[b, n]
    dt = p[DT]
    mid = r[THETA] + 0.5 * turn_rate * dt
    r[X] += speed * dt * math.cos(mid)
    r[Y] += speed * dt * math.sin(mid)
    r[THETA] = wrap(r[THETA] + turn_rate * dt)
    r[SPEED] = speed
    if not track[b, n]:
        r[HEADING] = r[COURSE] = r[THETA]
        r[COURSE_SPEED] = speed
        return
    r[PX] += r[UX] * dt
    r[PY] += r[UY] * dt
    r[COURSE] = wrap(r[COURSE] + r[COURSE_RATE] * dt)
    r[LOST_TIME] += dt
    if r[LOST_TIME] > p[COAST_TIME]:
        fade = math.exp(-dt / p[STALE_DECAY])
        r[UX] *= fade
        r[UY] *= fade
        r[COURSE_RATE] *= fade
        r[COURSE_SPEED] *= fade


@jit
def track_update(
    p: Floats, s: Floats, track: Flags, updates: Counts, b: int, n: int, separation: float,
    bearing: float,
) -> None:  # fmt: skip
    """Correct robot ``(b, n)``'s estimate with a detection (separation m, bearing rad)."""
    r = s[b, n]
    angle = r[THETA] + bearing
    zx = r[X] + separation * math.cos(angle)
    zy = r[Y] + separation * math.sin(angle)
    r[LOST_TIME] = 0.0
    if not track[b, n]:
        track[b, n] = True
        r[PX], r[PY] = zx, zy
        speed = r[SPEED] if abs(r[SPEED]) > p[HEADING_SPEED] else p[PRIOR_SPEED]
        r[UX] = speed * math.cos(r[THETA])
        r[UY] = speed * math.sin(r[THETA])
        r[HEADING] = r[COURSE] = r[THETA]
        r[TURN_RATE] = r[COURSE_RATE] = 0.0
        r[COURSE_SPEED] = speed
        updates[b, n] = 1
        return
    rx, ry = zx - r[PX], zy - r[PY]
    if hypot(rx, ry) > p[RESET_DISTANCE]:
        r[PX], r[PY] = zx, zy
        return
    updates[b, n] += 1
    m = updates[b, n] + _N0
    alpha = max(p[ALPHA], 2.0 * (2 * m - 1) / (m * (m + 1)))
    beta = max(p[BETA], 6.0 / (m * (m + 1)))
    gain = beta / p[DT]
    r[PX] += alpha * rx
    r[PY] += alpha * ry
    r[UX] += gain * rx
    r[UY] += gain * ry
    if beta <= 3.0 * p[BETA]:  # the velocity has settled enough to give a heading
        _turn(p, r)


@jit
def _turn(p: Floats, r: Floats) -> None:
    speed = hypot(r[UX], r[UY])
    r[COURSE_SPEED] += p[SPEED_SMOOTHING] * (speed - r[COURSE_SPEED])
    if speed <= p[HEADING_SPEED]:
        r[TURN_RATE] *= 1.0 - p[TURN_SMOOTHING]
        r[COURSE_RATE] *= 1.0 - p[TURN_SMOOTHING]
        return
    heading = math.atan2(r[UY], r[UX])
    raw = wrap(heading - r[HEADING]) / p[DT]
    raw = max(-_MAX_TURN, min(_MAX_TURN, raw))
    r[TURN_RATE] += p[TURN_SMOOTHING] * (raw - r[TURN_RATE])
    r[HEADING] = heading
    e = wrap(heading - r[COURSE])
    r[COURSE] = wrap(r[COURSE] + p[COURSE_ALPHA] * e)
    rate = r[COURSE_RATE] + p[COURSE_BETA] / p[DT] * e
    r[COURSE_RATE] = max(-_MAX_TURN, min(_MAX_TURN, rate))


@jit
def view_heading(
    p: Floats, s: Floats, track: Flags, b: int, n: int, heading: float, low: float, high: float
) -> tuple[bool, float]:
    """``heading`` (rad) moved to keep robot ``(b, n)``'s target in view: ``(moved, heading)``.

    ``low`` and ``high`` bound the bearing from the heading (rad) at which the
    target stays in view (the window shrunk to its centre when ``low > high``).
    ``moved`` is False (and the heading 0.0) when ``heading`` already keeps it
    in view, or the estimate is missing or stale.
    """
    r = s[b, n]
    dx, dy = r[PX] - r[X], r[PY] - r[Y]
    if not track[b, n] or r[LOST_TIME] > p[COAST_TIME] or hypot(dx, dy) < 1e-3:
        return False, 0.0
    if low > high:
        low = high = 0.5 * (low + high)
    if high - low >= 2.0 * math.pi:
        return False, 0.0
    phi = math.atan2(dy, dx)
    centre, half = 0.5 * (low + high), 0.5 * (high - low)
    offset = wrap(wrap(phi - heading) - centre)
    if abs(offset) <= half:
        return False, 0.0
    return True, wrap(phi - centre - math.copysign(half, offset))
