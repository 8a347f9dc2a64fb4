"""The numba kernels of the scripted controller and its target trackers.

The scripted controller's arithmetic runs in numba kernels (``@njit``, cached,
no fastmath, no parallel) that loop over teams and robots and perform, for each
robot, the same scalar operations in the same order as a plain Python
implementation would: numba's ``+ - * /``, ``%`` on floats (Python's sign rule),
``min``, ``max``, ``abs``, ``math.copysign``, ``math.sqrt``, ``math.atan2``,
``math.sin``, ``math.cos`` and ``math.exp`` agree with CPython bit for bit.
``math.hypot`` does not (CPython uses its own algorithm, numba the C
library's): the kernels call :func:`formation_env.kernels.scalar.hypot`, a port
of CPython's algorithm, so the compiled controller gives the same bits as the
Python one with ``math.hypot``. Units are SI (m, rad, s).

All kernels live in this one file: numba's on-disk cache is invalidated by a
change of the file that defines a kernel, not of the files of the kernels it
calls or of the constants it reads, so nothing compiled here depends on
another file (observation indices are passed in at run time) except the
scalar helpers of :mod:`formation_env.kernels.scalar` (after changing those,
``make clean`` drops the stale caches). :func:`wrap` is
a copy of :func:`formation_env.world.angles.wrap` for that reason (the tests
check that they agree bit for bit).

**State layout.** Per robot ``(b, n)``: a row of the ``(B, N, NUM_COLUMNS)``
float64 state (columns :data:`X` ... :data:`LOST_TIME`, see
:class:`~formation_env.baselines.estimator.TargetTracker`), ``has_track[b, n]``
(bool) and ``updates[b, n]`` (int64); the tracker's parameters form a
``(NUM_PARAMS,)`` vector (:data:`DT` ...), the controller's gains a
``(NUM_GAINS,)`` vector in the order of :data:`GAIN_FIELDS`, and the robot's
limits a row ``(max_speed m/s, max_turn_rate rad/s, max_pan_rate rad/s,
reverse)``, ``reverse`` 1.0 for a robot that can drive backwards and 0.0 for
one that cannot (its lowest forward command is then 0, whatever
``max_reverse`` says).
A flagged *feed* row (:data:`F_ON` ...) replaces the laws' course (heading rad,
turn rate rad/s, speed and lateral speed m/s), tilts the off-axle point's goal
(rad), and turns a robot without an estimate to the course heading in place:
:mod:`~formation_env.baselines.aids`.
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
    "GAIN_FIELDS", "LAW_CODES", "NUM_COLUMNS", "NUM_LIMITS", "NUM_PARAMS", "OBS_FIELDS", "act_all",
    "finite", "hypot", "hypot_py", "jit", "track_restart", "track_step", "track_update",
    "view_heading", "wrap",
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
# Observation fields the kernels read, passed as an index array (the layout may change).
OBS_FIELDS = (
    "detected", "separation", "bearing", "desired_separation", "desired_bearing", "pan",
    "speed", "turn_rate", "has_target", "is_leader", "pan_min", "pan_max", "fov_min", "fov_max",
    "obstacle_gap", "obstacle_bearing", "robot_gap", "robot_bearing",
)  # fmt: skip
O_DETECTED, O_SEPARATION, O_BEARING, O_DESIRED_SEPARATION, O_DESIRED_BEARING, O_PAN = range(6)
O_SPEED, O_TURN_RATE, O_HAS_TARGET, O_IS_LEADER, O_PAN_MIN, O_PAN_MAX = range(6, 12)
O_FOV_MIN, O_FOV_MAX, O_OBSTACLE_GAP, O_OBSTACLE_BEARING, O_ROBOT_GAP, O_ROBOT_BEARING = range(
    12, 18
)
# The edge: a change of any of these fields restarts the robot's estimate.
_EDGE = (O_DESIRED_SEPARATION, O_DESIRED_BEARING, O_HAS_TARGET, O_IS_LEADER, O_PAN_MIN, O_PAN_MAX)
NUM_EDGE = len(_EDGE)
# ControllerGains fields the kernels read, in the order of the gain vector.
GAIN_FIELDS = (
    "separation_gain", "bearing_gain", "vtp_gain", "offset", "pan_gain", "max_forward",
    "max_reverse", "max_turn", "along_gain", "lateral_gain", "heading_gain", "max_deviation",
    "view_margin", "min_speed", "avoidance", "avoid_margin", "avoid_rate", "avoid_robots",
)  # fmt: skip
G_SEPARATION, G_BEARING, G_VTP, G_OFFSET, G_PAN, G_MAX_FORWARD = range(6)
G_MAX_REVERSE, G_MAX_TURN, G_ALONG, G_LATERAL, G_HEADING, G_MAX_DEVIATION = range(6, 12)
G_VIEW_MARGIN, G_MIN_SPEED, G_AVOID, G_AVOID_MARGIN, G_AVOID_RATE, G_AVOID_ROBOTS = range(12, 18)
NUM_GAINS = len(GAIN_FIELDS)
LAW_CODES = {"align": 0, "l-psi": 1, "vtp": 2}
_ALIGN, _L_PSI = 0, 1
# A robot's feed row: flag, course heading, turn rate, speed, lateral speed.
F_ON, F_HEADING, F_RATE, F_SPEED, F_LATERAL, F_TILT = range(6)
NUM_FEED = 6
# A robot's limits: max speed (m/s), max turn rate (rad/s), max pan rate (rad/s),
# whether it can reverse (1.0 or 0.0).
V_MAX, W_MAX, PAN_RATE, REVERSE = range(4)
NUM_LIMITS = 4

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Counts = npt.NDArray[np.int64]
Indices = npt.NDArray[np.int64]
Floats32 = npt.NDArray[np.float32]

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
_ABEAM = 0.3  # |cos| of a proximity bearing below which the barrier never backs away


@jit
def wrap(angle: float) -> float:
    """``angle`` (rad) wrapped to (-pi, pi]: :func:`formation_env.world.angles.wrap`, compiled."""
    return math.pi - (math.pi - angle) % _TWO_PI


@jit
def finite(x: float) -> float:
    """``x``, or 0.0 when it is not finite (a defensive guard on observations)."""
    return x if math.isfinite(x) else 0.0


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


@jit
def act_all(
    obs: Floats, halted: Flags, active: Flags, fields: Indices, law: int, g: Floats,
    limits: Floats, p: Floats, s: Floats, track: Flags, updates: Counts,
    edges: Floats, has_edge: Flags, feed: Floats, out: Floats32,
) -> None:  # fmt: skip
    """Every active robot's action into ``out``, advancing its state (see the module docstring).

    Args:
        obs: ``(B, N, 22)`` observations.
        halted: ``(B, N)`` robots to stop (they keep panning).
        active: ``(B, N)`` robots to act for; the others are left as they are.
        fields: Indices of :data:`OBS_FIELDS` in an observation.
        law: :data:`LAW_CODES` of the law.
        g: Gain vector (:data:`GAIN_FIELDS`).
        limits: ``(N, NUM_LIMITS)`` per robot max speed (m/s), turn rate and
            pan rate (rad/s), and whether it can reverse (1.0 or 0.0).
        p: Tracker parameters.
        s: ``(B, N, NUM_COLUMNS)`` tracker state.
        track: ``(B, N)`` whether there is a target estimate.
        updates: ``(B, N)`` corrections of the current tracks.
        edges: ``(B, N, 6)`` the edge each robot last saw.
        has_edge: ``(B, N)`` whether ``edges`` holds one.
        feed: ``(B, N, NUM_FEED)`` the course to use instead of the tracker's, where flagged.
        out: ``(B, N, 3)`` float32 actions, written for the active robots.
    """
    for b in range(obs.shape[0]):
        for n in range(obs.shape[1]):
            if not active[b, n]:
                continue
            o = obs[b, n]
            track_step(
                p, s, track, b, n, finite(o[fields[O_SPEED]]), finite(o[fields[O_TURN_RATE]])
            )
            changed = not has_edge[b, n]
            for k in range(len(_EDGE)):
                value = finite(o[fields[_EDGE[k]]])
                if edges[b, n, k] != value:
                    changed = True
                edges[b, n, k] = value
            has_edge[b, n] = True
            if changed:
                track_restart(s, track, updates, b, n)
            if o[fields[O_IS_LEADER]] > 0.5 or o[fields[O_HAS_TARGET]] < 0.5:
                continue
            separation = finite(o[fields[O_SEPARATION]])
            if o[fields[O_DETECTED]] > 0.5 and separation > 0.0:
                bearing = finite(o[fields[O_BEARING]])
                track_update(p, s, track, updates, b, n, separation, bearing)
            forward = turn = 0.0
            t, f = s[b, n], feed[b, n]
            fed = f[F_ON] > 0.5
            # with a feed, a robot without a fresh estimate faces the course in place
            search = fed and (not track[b, n] or t[LOST_TIME] > p[COAST_TIME])
            if track[b, n] and not halted[b, n] and not search:
                course = (t[COURSE], t[COURSE_RATE], t[COURSE_SPEED], 0.0, 0.0)
                if fed:
                    course = (f[F_HEADING], f[F_RATE], f[F_SPEED], f[F_LATERAL], f[F_TILT])
                forward, turn = _drive(o, fields, law, g, limits[n], p, s, track, b, n, course)
            elif search and not halted[b, n]:
                w = g[G_HEADING] * wrap(f[F_HEADING] - t[THETA]) / limits[n, W_MAX]
                turn = max(-g[G_MAX_TURN], min(g[G_MAX_TURN], w))
            if g[G_AVOID] > 0.5 and forward != 0.0:
                forward, turn = _avoid(o, fields, g, limits[n], forward, turn)
            pan = _pan(o, fields, g, limits[n], p, s, track, b, n, forward, turn)
            out[b, n, 0] = _clip(np.float32(forward))
            out[b, n, 1] = _clip(np.float32(turn))
            out[b, n, 2] = _clip(np.float32(pan))


@jit
def _clip(x: np.float32) -> np.float32:
    """``np.clip(x, -1.0, 1.0)`` of a float32 (NaN passes through)."""
    if x < -1.0:
        return np.float32(-1.0)
    if x > 1.0:
        return np.float32(1.0)
    return x


@jit
def _lowest(g: Floats, lim: Floats) -> float:
    """The lowest forward speed (m/s) a robot is commanded: 0 if it cannot reverse."""
    lowest: float = -g[G_MAX_REVERSE] * lim[V_MAX] if lim[REVERSE] > 0.5 else 0.0
    return lowest


@jit
def _window(o: Floats, fields: Indices, margin: float) -> tuple[float, float]:
    """Bearings from the heading (rad) the sensor can see, ``margin`` inside the edges."""
    low = finite(o[fields[O_PAN_MIN]]) + finite(o[fields[O_FOV_MIN]]) + margin
    high = finite(o[fields[O_PAN_MAX]]) + finite(o[fields[O_FOV_MAX]]) - margin
    return low, high


@jit
def _drive(
    o: Floats, fields: Indices, law: int, g: Floats, lim: Floats,
    p: Floats, s: Floats, track: Flags, b: int, n: int,
    course: tuple[float, float, float, float, float],
) -> tuple[float, float]:  # fmt: skip
    """Normalised forward and turn commands of the chosen law (on ``course``), saturated."""
    t = s[b, n]
    d = g[G_OFFSET]
    s_d, b_d = finite(o[fields[O_DESIRED_SEPARATION]]), finite(o[fields[O_DESIRED_BEARING]])
    v_max, w_max = lim[V_MAX], lim[W_MAX]
    th_i, w_i, v_i, lat, tilt = course
    th_j = t[THETA]
    if law == _ALIGN:
        v, w = _align(o, fields, g, p, s, track, b, n, s_d, b_d, course)
        v = min(max(v, _lowest(g, lim)), g[G_MAX_FORWARD] * v_max)
        w = min(max(w, -g[G_MAX_TURN] * w_max), g[G_MAX_TURN] * w_max)
        return v / v_max, w / w_max
    gx = -s_d * math.cos(b_d) + d  # goal of the off-axle point, target frame
    gy = -s_d * math.sin(b_d)
    if tilt != 0.0:  # the centre's goal stays; the point ahead of it turns with the heading
        gx, gy = gx - d + d * math.cos(tilt), gy + d * math.sin(tilt)
    qx = t[X] + d * math.cos(th_j) - t[PX]  # off-axle point from the target
    qy = t[Y] + d * math.sin(th_j) - t[PY]
    if law == _L_PSI:
        ell, l_d = hypot(qx, qy), hypot(gx, gy)
        psi = wrap(math.atan2(qy, qx) - th_i)
        psi_d = math.atan2(gy, gx)
        gamma = th_i + psi - th_j
        a = g[G_SEPARATION] * (l_d - ell) + v_i * math.cos(psi)
        bb = g[G_BEARING] * ell * wrap(psi_d - psi) - v_i * math.sin(psi) + ell * w_i
        if lat != 0.0:  # the target's velocity across its course
            a += lat * math.sin(psi)
            bb += lat * math.cos(psi)
        v = a * math.cos(gamma) - bb * math.sin(gamma)
        w = (a * math.sin(gamma) + bb * math.cos(gamma)) / d
    else:
        c, sn = math.cos(th_i), math.sin(th_i)
        rx, ry = c * gx - sn * gy, sn * gx + c * gy  # goal offset in the odometry frame
        fx = v_i * c - w_i * ry + g[G_VTP] * (rx - qx)
        fy = v_i * sn + w_i * rx + g[G_VTP] * (ry - qy)
        if lat != 0.0:
            fx -= lat * sn
            fy += lat * c
        v = math.cos(th_j) * fx + math.sin(th_j) * fy
        w = (-math.sin(th_j) * fx + math.cos(th_j) * fy) / d
    low, high = _window(o, fields, g[G_VIEW_MARGIN])
    moved, kept = view_heading(p, s, track, b, n, th_j + w * p[DT], low, high)
    if moved:
        w = w_i + g[G_HEADING] * wrap(kept - th_j)
    low, high = _lowest(g, lim), g[G_MAX_FORWARD] * v_max
    if v < 0.0 and not lim[REVERSE] > 0.5:  # it cannot reverse: it stands and turns
        v = 0.0
    scale = 1.0
    if v > high > 0.0:
        scale = high / v
    elif v < low < 0.0:
        scale = low / v
    elif not low <= v <= high:
        scale = 0.0
    if abs(w) * scale > g[G_MAX_TURN] * w_max:
        scale = g[G_MAX_TURN] * w_max / abs(w)
    return v * scale / v_max, w * scale / w_max


@jit
def _avoid(
    o: Floats, fields: Indices, g: Floats, lim: Floats, forward: float, turn: float
) -> tuple[float, float]:  # fmt: skip
    """Normalised forward and turn commands kept off obstacles (and robots).

    A control barrier per proximity reading (the nearest obstacle; with
    ``avoid_robots`` the nearest robot too), at bearing ``phi`` and ``gap``
    metres: the robot may close in at no more than
    ``allowed = avoid_rate (gap - avoid_margin)`` (negative within the
    margin: it must back away, except from a robot, which yields as well,
    or from a reading nearly abeam). The command moves the point ``offset``
    ahead of the centre with velocity ``u = (v, offset w)`` (robot frame).
    Where ``u`` closes in on an obstacle faster than allowed, the excess is
    turned from the reading's direction into its tangent, on the side ``u``
    already leans to (left when head on): the robot keeps its speed and
    slides past instead of stopping. Then the centre's own closing speed
    ``v cos(phi)`` is cut to ``allowed`` if still above it; towards a robot
    only this cut applies (the other robot moves on: turning aside would
    only lose the target from view). Commands within both barriers pass
    unchanged, so the formation law decides everywhere but near contact.
    """
    v_max, w_max, d = lim[V_MAX], lim[W_MAX], g[G_OFFSET]
    ux, uy = forward * v_max, turn * w_max * d
    cut = False
    for column in (O_OBSTACLE_GAP, O_ROBOT_GAP):
        if column == O_ROBOT_GAP and not g[G_AVOID_ROBOTS] > 0.5:
            break
        gap, phi = finite(o[fields[column]]), finite(o[fields[column + 1]])
        nx, ny = math.cos(phi), math.sin(phi)
        allowed = g[G_AVOID_RATE] * (gap - g[G_AVOID_MARGIN])
        if abs(nx) < _ABEAM or column == O_ROBOT_GAP:  # never back away
            allowed = max(allowed, 0.0)
        excess = ux * nx + uy * ny - allowed
        if excess > 0.0 and column == O_OBSTACLE_GAP:
            side = 1.0 if uy * nx - ux * ny >= 0.0 else -1.0  # u's lean along the tangent
            ux += excess * (-nx - side * ny)
            uy += excess * (-ny + side * nx)
            cut = True
        if ux * nx > allowed:  # the centre itself
            ux = allowed / nx
            cut = True
    if not cut:
        return forward, turn
    v = min(max(ux, _lowest(g, lim)), g[G_MAX_FORWARD] * v_max)
    w = min(max(uy / d, -g[G_MAX_TURN] * w_max), g[G_MAX_TURN] * w_max)
    return v / v_max, w / w_max


@jit
def _align(
    o: Floats, fields: Indices, g: Floats, p: Floats, s: Floats, track: Flags,
    b: int, n: int, s_d: float, b_d: float, course: tuple[float, float, float, float, float],
) -> tuple[float, float]:  # fmt: skip
    """Unsaturated forward speed (m/s) and turn rate (rad/s) of the align law."""
    t = s[b, n]
    th_c, w_c, v_c, lat, _ = course
    c, sn = math.cos(th_c), math.sin(th_c)
    cx, cy = -s_d * math.cos(b_d), -s_d * math.sin(b_d)  # goal from the target, course frame
    ex = t[PX] + c * cx - sn * cy - t[X]
    ey = t[PY] + sn * cx + c * cy - t[Y]
    ux = v_c - w_c * cy + g[G_ALONG] * (c * ex + sn * ey)
    uy = w_c * cx + g[G_LATERAL] * (-sn * ex + c * ey)
    if lat != 0.0:
        uy += lat
    dev = math.atan2(uy, max(abs(ux), g[G_MIN_SPEED]))
    dev = min(max(dev, -g[G_MAX_DEVIATION]), g[G_MAX_DEVIATION])
    goal = th_c + dev
    low, high = _window(o, fields, g[G_VIEW_MARGIN])
    moved, kept = view_heading(p, s, track, b, n, goal, low, high)
    if moved:
        goal = kept
    err = wrap(t[THETA] - th_c)
    v = ux * math.cos(err) + uy * math.sin(err)
    return v, w_c + g[G_HEADING] * wrap(goal - t[THETA])


@jit
def _pan(
    o: Floats, fields: Indices, g: Floats, lim: Floats, p: Floats, s: Floats,
    track: Flags, b: int, n: int, forward: float, turn: float,
) -> float:  # fmt: skip
    """Normalised pan-rate command aiming the field of view's centre at the target."""
    t = s[b, n]
    dt = p[DT]
    pan = finite(o[fields[O_PAN]])
    centre = 0.5 * (finite(o[fields[O_FOV_MIN]]) + finite(o[fields[O_FOV_MAX]]))
    if track[b, n] and not t[LOST_TIME] > p[COAST_TIME]:
        w = turn * lim[W_MAX]
        heading = t[THETA] + w * dt
        mid = t[THETA] + 0.5 * w * dt
        step = forward * lim[V_MAX] * dt
        dx = t[PX] + t[UX] * dt - (t[X] + step * math.cos(mid))
        dy = t[PY] + t[UY] * dt - (t[Y] + step * math.sin(mid))
        bearing = math.atan2(dy, dx) - heading
    else:
        bearing = finite(o[fields[O_DESIRED_BEARING]]) + wrap(t[HEADING] - t[THETA])
    rate = g[G_PAN] * wrap(bearing - pan - centre)
    low, high = finite(o[fields[O_PAN_MIN]]), finite(o[fields[O_PAN_MAX]])
    if low <= high:
        rate = (min(max(pan + rate * dt, low), high) - pan) / dt
    command: float = max(-1.0, min(1.0, rate / lim[PAN_RATE]))
    return command
