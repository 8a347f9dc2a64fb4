"""The numpy implementation of sensing and formation metrics the kernels replaced.

Kept only as the tests' reference (what the compiled kernels of
:mod:`formation_env.kernels` must agree with, up to the last bits of their
transcendental functions): numpy's SIMD ``arctan2``, ``exp`` and complex
products round differently from the C library's. SI units: m, rad.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from formation_env.core.measures import TeamMetrics
from formation_env.world.angles import wrap_angle
from formation_env.world.config import DetectionModel
from formation_env.world.sensing import Readings, SensingFrame, SensorLimits

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]


def _complex(points):
    """Points of shape (..., 2) as complex numbers ``x + iy`` of shape (...)."""
    return np.ascontiguousarray(points, dtype=np.float64).view(np.complex128)[..., 0]


def reference_sense_teams(
    frame: SensingFrame,
    limits: SensorLimits,
    radii: FloatArray,
    visibility: FloatArray,
    segments: FloatArray,
    model: DetectionModel,
    rngs: Sequence[np.random.Generator],
) -> Readings:
    """Sense every robot's target in ``B`` teams at once; :class:`Readings` of ``(B, N)``.

    The same model as :func:`sense`, team by team: every value is computed
    element by element, so team ``b``'s readings are bit for bit those of the
    team sensed alone. Each team draws from its own generator ``rngs[b]``:
    ``N`` uniforms, then ``2N`` standard normals, whoever is visible.

    Args:
        frame: Positions, headings, pans, targets, working sensors (and the
            detectors' last state) of every team.
        limits: The active sensors' limits.
        radii: ``(N,)`` body radii for occlusion, m.
        visibility: ``(N,)`` marker visibility of each robot as a target.
        segments: ``(S, 2, 2)`` obstacle segments, m (the same for every team).
        model: The detection model.
        rngs: One generator per team.
    """
    index, heading, pan = frame.targets, frame.headings, frame.pans
    b, n = index.shape
    # Index -1 (no target) picks the last robot; every such row is masked by ``has``.
    has = index >= 0
    z = _complex(frame.positions)
    team = np.arange(b)[:, None]
    v = z[team, index] - z
    true_distance = np.abs(v)
    true_bearing = wrap_angle(np.arctan2(v.imag, v.real) - heading)
    axis = wrap_angle(true_bearing - pan)
    in_view = has & (axis >= limits.fov_min) & (axis <= limits.fov_max)
    in_range = has & (true_distance >= limits.range_min) & (true_distance <= limits.range_max)
    clear = _clear(z, v, radii, index, has, segments, team)
    visible = in_range & in_view & clear & frame.working
    excess = np.maximum(true_distance - model.knee, 0.0)
    chance = (model.base_probability * visibility[index]) * np.exp(excess * (-1.0 / model.falloff))
    probability = chance * visible

    draws = np.empty((b, n))
    noise = np.empty((b, 2 * n))
    for k, rng in enumerate(rngs):
        rng.random(out=draws[k])
        rng.standard_normal(out=noise[k])
    rho = model.miss_correlation
    if rho > 0.0 and frame.previous is not None:
        chance = chance * (1.0 - rho) + rho * frame.previous
    detector = draws < chance
    detected = visible & detector
    distance = np.where(
        detected, true_distance * (1.0 + model.distance_noise * noise[:, :n]), np.nan
    )
    bearing = wrap_angle(true_bearing + model.bearing_noise * noise[:, n:])
    bearing[~detected] = np.nan
    if not has.all():
        true_distance[~has] = np.nan
        true_bearing[~has] = np.nan
    return Readings(
        in_range=in_range,
        in_view=in_view,
        line_of_sight=clear,
        visible=visible,
        detected=detected,
        detector=detector,
        probability=probability,
        distance=distance,
        bearing=bearing,
        true_distance=true_distance,
        true_bearing=true_bearing,
    )


def _clear(
    z: NDArray[np.complex128],
    v: NDArray[np.complex128],
    radii: FloatArray,
    targets: IntArray,
    has: BoolArray,
    segments: FloatArray,
    team: IntArray | None = None,
) -> BoolArray:
    """Line-of-sight test for valid inputs; rows without target come out False.

    Points are complex numbers of shape ``(..., N)`` (any leading batch
    shape, one team per row); robot ``i`` looks along ``v[i] = z[t] - z[i]``.
    For every robot ``h``, ``(z[i] - z[h]) * conj(v[i])`` holds ``dot`` (real
    part) and ``cross`` (imaginary part); ``h`` blocks when
    ``-|v|^2 < dot < 0`` and ``cross^2 < r_h^2 |v|^2``. The robot itself
    (``dot == 0``) and its target (whose ``dot`` *is* ``-|v|^2``) fall out exactly.
    Every team's result is computed element by element, so it does not depend
    on the other rows of the batch. ``team`` is ``arange(B)[:, None]`` for
    ``(B, N)`` inputs (``None``: one team, ``(N,)`` inputs).
    """
    if team is None:
        return _clear(
            z[None], v[None], radii, targets[None], has[None], segments, np.zeros((1, 1), np.intp)
        )[0]
    back = np.conj(v)[..., None]
    product = (z[..., :, None] - z[..., None, :]) * back
    dot = product.real
    robot = np.arange(z.shape[-1])
    negative_length2 = dot[team, robot, targets][..., None]
    cross = product.imag
    blocking = (dot < 0) & (dot > negative_length2)
    blocking &= cross * cross < negative_length2 * -(radii * radii)
    clear: BoolArray = np.asarray(has & ~blocking.any(axis=-1))
    if segments.shape[0]:
        clear &= ~_crosses(z, back, targets, _complex(segments), team)
    return clear


def _crosses(
    z: NDArray[np.complex128],
    back: NDArray[np.complex128],
    targets: IntArray,
    ends: NDArray[np.complex128],
    team: IntArray,
) -> BoolArray:
    """(B, N): whether the sight line ``z -> z[targets]`` meets any segment ``ends[s]``.

    Touching counts: each segment's ends must not lie strictly on one side of
    the other's line. Collinear pairs meet only if their bounding boxes overlap.
    """
    c = ends[:, 0]
    d = ends[:, 1]
    wall = np.conj(d - c)
    from_c = z[..., None] - c
    side_a = (from_c * wall).imag  # sides of the sight line's ends of segment s
    side_b = side_a[team, targets]
    side_c = (from_c * back).imag  # sides of the segment's ends of sight line i
    side_d = ((z[..., None] - d) * back).imag
    worst = np.maximum(side_a * side_b, side_c * side_d)
    meets = worst <= 0
    touching = worst == 0  # rare: an end exactly on the other line, or collinear
    if touching.any():
        collinear = touching & (side_a == 0) & (side_b == 0)
        a = z[..., None]
        b = z[team, targets][..., None]
        overlap = _overlap(a.real, b.real, c.real, d.real) & _overlap(
            a.imag, b.imag, c.imag, d.imag
        )
        meets &= ~collinear | overlap
    result: BoolArray = np.asarray(meets.any(axis=-1))
    return result


def _overlap(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> BoolArray:
    """Whether intervals ``[min(a, b), max(a, b)]`` and ``[min(c, d), max(c, d)]`` overlap."""
    low = np.maximum(np.minimum(a, b), np.minimum(c, d))
    high = np.minimum(np.maximum(a, b), np.maximum(c, d))
    result: BoolArray = low <= high
    return result


def reference_team_metrics(
    positions: FloatArray,
    headings: FloatArray,
    graphs,
    frames_lost: npt.NDArray[np.int64],
    options,
) -> TeamMetrics:
    """Errors of every follower of every team against its current edge.

    Args:
        positions: ``(B, N, 2)`` robot positions, m.
        headings: ``(B, N)`` headings, rad.
        graphs: The teams' control graphs.
        frames_lost: ``(B, N)`` consecutive frames each follower has lost its target.
        options: Tolerances (``distance_tolerance`` m, ``angle_tolerance``
            rad) and ``big_loss`` (frames).
    """
    b = positions.shape[0]
    rows = np.arange(b)
    lead = graphs.leader
    lead_heading = headings[rows, lead]
    target = positions[rows[:, None], graphs.target_or_self]
    rel = target - positions
    distance = np.hypot(rel[..., 0], rel[..., 1])
    bearing = np.arctan2(rel[..., 1], rel[..., 0]) - lead_heading[:, None]
    c, s = np.cos(lead_heading), np.sin(lead_heading)
    rotation = np.empty((b, 2, 2))
    rotation[:, 0, 0] = c
    rotation[:, 0, 1] = s
    rotation[:, 1, 0] = -s
    rotation[:, 1, 1] = c
    miss = positions - (target - graphs.offsets @ rotation)
    position_error = np.hypot(miss[..., 0], miss[..., 1])
    distance_error = np.abs(distance - graphs.desired[..., 0])
    angle_error = np.abs(wrap_angle(bearing - graphs.desired[..., 1]))
    follows = graphs.follows
    position_error[~follows] = distance_error[~follows] = angle_error[~follows] = 0.0
    relative = positions - positions[rows, lead][:, None, :]
    in_loss = (frames_lost > options.big_loss) & follows
    return TeamMetrics(
        position_error_m=position_error,
        distance_error_m=distance_error,
        angle_error_rad=angle_error,
        in_distance=distance_error <= options.distance_tolerance,
        in_angle=angle_error <= options.angle_tolerance,
        leader_offset_m=relative @ np.swapaxes(rotation, 1, 2),
        connected=graphs.legal & ~in_loss.any(axis=1),
        legal=graphs.legal.copy(),
    )
