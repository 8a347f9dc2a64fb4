"""The numba kernels of the scripted controller: its control laws, pan and avoidance.

:func:`act_all` gives every robot's action from its observation: it advances
the robot's target estimate with the trackers' kernels
(:mod:`formation_env.baselines.tracker_kernels`, whose public names this
module re-exports: :func:`jit`, :func:`wrap`, :func:`hypot`, the
``track_*`` kernels, :func:`view_heading`, :data:`NUM_COLUMNS`,
:data:`NUM_PARAMS`), then drives by the chosen law (align, l-psi, vtp), keeps
the target in view, stays off obstacles and aims the sensor head. The kernels
follow the trackers' rules: compiled as :func:`jit` compiles (cached, no
fastmath, no parallel), the same scalar operations in the same order as a
plain Python implementation, bit for bit (see
:mod:`~formation_env.baselines.tracker_kernels`). Units are SI (m, rad, s).

numba's on-disk cache is invalidated by a change of the file that defines a
kernel, not of the files of the kernels it calls or of the constants it
reads: the kernels here depend on no other file but
:mod:`~formation_env.baselines.tracker_kernels` and
:mod:`formation_env.kernels.scalar` (observation indices are passed in at run
time). After changing either, drop the stale caches
(``find formation_env -name '*.nb[ic]' -delete``).

**State layout.** Per robot ``(b, n)``: the tracker's state, ``has_track``
and ``updates`` (see :mod:`~formation_env.baselines.tracker_kernels`); the
controller's gains a ``(NUM_GAINS,)`` vector in the order of
:data:`GAIN_FIELDS`, and the robot's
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

import numpy as np
import numpy.typing as npt

from formation_env.baselines.tracker_kernels import (
    COAST_TIME,
    COURSE,
    COURSE_RATE,
    COURSE_SPEED,
    DT,
    HEADING,
    LOST_TIME,
    NUM_COLUMNS,
    NUM_PARAMS,
    PX,
    PY,
    THETA,
    UX,
    UY,
    X,
    Y,
    hypot,
    hypot_py,
    jit,
    track_restart,
    track_step,
    track_update,
    view_heading,
    wrap,
)

__all__ = [
    "GAIN_FIELDS", "LAW_CODES", "NUM_COLUMNS", "NUM_LIMITS", "NUM_PARAMS", "OBS_FIELDS", "act_all",
    "finite", "hypot", "hypot_py", "jit", "track_restart", "track_step", "track_update",
    "view_heading", "wrap",
]  # fmt: skip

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

_ABEAM = 0.3  # |cos| of a proximity bearing below which the barrier never backs away


@jit
def finite(x: float) -> float:
    """``x``, or 0.0 when it is not finite (a defensive guard on observations)."""
    return x if math.isfinite(x) else 0.0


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
