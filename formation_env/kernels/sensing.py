"""Every robot's sensor reading of its target, for every team, in one compiled loop.

:func:`sense_all` computes, robot by robot, the model that
:func:`formation_env.world.sensing.sense` documents: bearing from the heading
``wrap(atan2(dy, dx) - heading)``, in view when ``wrap(bearing - pan)`` lies
in ``[fov_min, fov_max]``, in range when ``range_min <= d <= range_max``, not
hidden by a third robot's body (its centre projects strictly between the two
ends, closer than its radius to the line) or by an obstacle segment (the two
segments cross or touch; collinear ones only where they overlap), detected
with the model's probability (with the miss-burst chain when ``rho > 0``),
and measured with the given standard-normal draws. Each team reads only its
own rows, so a team's readings never depend on the others. Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.scalar import wrap

__all__ = ["clear_lines", "sense_all"]

F = npt.NDArray[np.float64]
B = npt.NDArray[np.bool_]
I = npt.NDArray[np.int64]  # noqa: E741


@njit(cache=True, inline="always")
def _overlap(a: float, b: float, c: float, d: float) -> bool:
    """Whether ``[min(a, b), max(a, b)]`` and ``[min(c, d), max(c, d)]`` overlap."""
    return max(min(a, b), min(c, d)) <= min(max(a, b), max(c, d))


@njit(cache=True)
def _hidden(pos: F, b: int, i: int, t: int, radii: F, segments: F, vx: float, vy: float) -> bool:
    """Whether a third robot or an obstacle hides robot ``t`` from robot ``i`` (team ``b``)."""
    n = pos.shape[1]
    xi, yi = pos[b, i, 0], pos[b, i, 1]
    wx, wy = xi - pos[b, t, 0], yi - pos[b, t, 1]
    limit = wx * vx + wy * vy  # the target's own dot product: -|v|^2
    for h in range(n):
        wx = xi - pos[b, h, 0]
        wy = yi - pos[b, h, 1]
        dot = wx * vx + wy * vy
        cross = wy * vx - wx * vy
        if dot < 0.0 and dot > limit and cross * cross < limit * -(radii[h] * radii[h]):
            return True
    tx, ty = pos[b, t, 0], pos[b, t, 1]
    for s in range(segments.shape[0]):
        cx, cy = segments[s, 0, 0], segments[s, 0, 1]
        dx, dy = segments[s, 1, 0], segments[s, 1, 1]
        ex, ey = dx - cx, dy - cy
        side_a = (yi - cy) * ex - (xi - cx) * ey  # sides of the sight line's ends
        side_b = (ty - cy) * ex - (tx - cx) * ey
        side_c = (yi - cy) * vx - (xi - cx) * vy  # sides of the segment's ends
        side_d = (yi - dy) * vx - (xi - dx) * vy
        worst = max(side_a * side_b, side_c * side_d)
        if worst < 0.0:
            return True
        if worst == 0.0:  # an end exactly on the other line, or collinear
            if side_a == 0.0 and side_b == 0.0:
                if _overlap(xi, tx, cx, dx) and _overlap(yi, ty, cy, dy):
                    return True
            else:
                return True
    return False


@njit(cache=True)
def sense_all(
    pos: F,
    heading: F,
    pan: F,
    targets: I,
    working: B,
    fov_min: F,
    fov_max: F,
    range_min: F,
    range_max: F,
    radii: F,
    visibility: F,
    segments: F,
    model: F,
    detectors: B,
    rows: B,
    draws: F,
    noise: F,
    flags: B,
    values: F,
) -> None:
    """Sense every robot of every team; results go to ``flags`` and ``values``.

    Args:
        pos: ``(B, N, 2)`` positions, m.
        heading: ``(B, N)`` headings, rad.
        pan: ``(B, N)`` pans from the heading, rad.
        targets: ``(B, N)`` target index per robot, -1 for none.
        working: ``(B, N)`` whether each active sensor works.
        fov_min: ``(B, N)``; so are ``fov_max`` (rad), ``range_min``, ``range_max`` (m).
        fov_max: Upper edge of the field of view, rad.
        range_min: Shortest distance measured, m.
        range_max: Longest distance measured, m.
        radii: ``(N,)`` body radii, m.
        visibility: ``(B, N)`` factor of each observer's detection of its
            current target by that target's colour (the model's visibility
            and the active sensor's marker cost), and of any other factor
            the caller folds in.
        segments: ``(S, 2, 2)`` obstacle segments, m.
        model: ``knee, falloff, base_probability, miss_correlation,
            distance_noise, bearing_noise, bursts, edge_width, pan_limit,
            pan_factor`` (``bursts`` 1.0: keep the miss-burst chain in
            ``detectors``, 0.0: independent draws; the rest as
            :class:`~formation_env.world.config.DetectionModel`).
        detectors: ``(B, N, N)`` whether observer ``i``'s detector fired at
            the last frame for target ``j`` (the burst chain's state; read
            and updated when ``bursts`` is set, else ignored). A robot without
            a target reads its own diagonal entry (and leaves it).
        rows: ``(B,)`` the teams to sense; the others' outputs are left as they are.
        draws: ``(B, N)`` uniforms in [0, 1).
        noise: ``(B, 2 N)`` standard normals (distance noise, then bearing noise).
        flags: ``(B, N, 6)`` out: in_range, in_view, line_of_sight, visible,
            detected, detector.
        values: ``(B, N, 5)`` out: probability, distance, bearing,
            true_distance, true_bearing (NaN where undefined).
    """
    knee, falloff, base, rho = model[0], model[1], model[2], model[3]
    distance_noise, bearing_noise, bursts = model[4], model[5], model[6] > 0.5
    edge_width, pan_limit, pan_factor = model[7], model[8], model[9]
    teams, n = targets.shape
    for b in range(teams):
        if not rows[b]:
            continue
        for i in range(n):
            t = targets[b, i]
            has = t >= 0
            u = t if has else n - 1  # masked below, as index -1 is in numpy
            vx = pos[b, u, 0] - pos[b, i, 0]
            vy = pos[b, u, 1] - pos[b, i, 1]
            d = math.hypot(vx, vy)
            bearing = wrap(math.atan2(vy, vx) - heading[b, i])
            axis = wrap(bearing - pan[b, i])
            in_view = has and fov_min[b, i] <= axis <= fov_max[b, i]
            in_range = has and range_min[b, i] <= d <= range_max[b, i]
            clear = has and not _hidden(pos, b, i, u, radii, segments, vx, vy)
            visible = in_range and in_view and clear and working[b, i]
            chance = (base * visibility[b, i]) * math.exp(max(d - knee, 0.0) * (-1.0 / falloff))
            if edge_width > 0.0:
                gap = min(axis - fov_min[b, i], fov_max[b, i] - axis)
                chance *= min(1.0, max(0.0, gap) / edge_width)
            if abs(pan[b, i]) > pan_limit:
                chance *= pan_factor
            values[b, i, 0] = chance if visible else 0.0
            if rho > 0.0 and bursts:
                fired = detectors[b, i, u if has else i]
                chance = chance * (1.0 - rho) + rho * (1.0 if fired else 0.0)
            detector = draws[b, i] < chance
            if bursts and has:
                detectors[b, i, u] = detector
            detected = visible and detector
            values[b, i, 1] = d * (1.0 + distance_noise * noise[b, i]) if detected else np.nan
            values[b, i, 2] = (
                wrap(bearing + bearing_noise * noise[b, n + i]) if detected else np.nan
            )
            values[b, i, 3] = d if has else np.nan
            values[b, i, 4] = bearing if has else np.nan
            flags[b, i, 0] = in_range
            flags[b, i, 1] = in_view
            flags[b, i, 2] = clear
            flags[b, i, 3] = visible
            flags[b, i, 4] = detected
            flags[b, i, 5] = detector


@njit(cache=True)
def clear_lines(pos: F, targets: I, radii: F, segments: F, out: B) -> None:
    """Whether each robot's sight line to its target is clear, into ``out`` (``(B, N)``).

    The occlusion test of :func:`sense_all` alone (False for robots without a target).
    """
    teams, n = targets.shape
    for b in range(teams):
        for i in range(n):
            t = targets[b, i]
            if t < 0:
                out[b, i] = False
                continue
            vx = pos[b, t, 0] - pos[b, i, 0]
            vy = pos[b, t, 1] - pos[b, i, 1]
            out[b, i] = not _hidden(pos, b, i, t, radii, segments, vx, vy)
