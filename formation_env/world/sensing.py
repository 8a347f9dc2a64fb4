"""Vectorised sensing: what every robot's active sensor sees of its target, all at once.

Each robot ``i`` follows one target robot ``targets[i]`` (``-1``: none) and
looks at it through its active sensor, a camera with a range finder on a
panning head (thesis Section 5.1: the AIBO sees 35 degrees either side of its
axis, from 200 to 1500 mm, and pans its head 90 degrees either side). The
target is *visible* when it is within range, within the field of view at the
current pan, not hidden by a third robot's body or an obstacle, and the sensor
works; a visible target is *detected* with the probability of
:class:`~formation_env.world.config.DetectionModel` (blob detection fades with
distance, Section 5.2), and a detection measures distance and bearing with
noise. Everything is in SI units; angles are radians.

Example:
    >>> import numpy as np
    >>> from formation_env.world.config import DetectionModel
    >>> geometry = SensorGeometry.uniform(2, pan=(-1.5, 1.5), fov=(-0.6, 0.6), range_=(0.2, 1.5))
    >>> readings = sense(
    ...     np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(2), np.zeros(2), geometry,
    ...     np.array([1, -1]), np.zeros((0, 2, 2)), np.ones(2, bool), np.ones(2),
    ...     DetectionModel(base_probability=1.0, knee=2.0), np.random.default_rng(0),
    ... )
    >>> readings.visible.tolist(), readings.detected.tolist()
    ([True, False], [True, False])
    >>> round(float(readings.true_distance[0]), 3)
    1.0
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.kernels.drive import move_pans
from formation_env.kernels.sensing import sense_all
from formation_env.world.angles import wrap_angle
from formation_env.world.config import DetectionModel
from formation_env.world.sensor_geometry import PanLimits, SensorGeometry, SensorLimits
from formation_env.world.sight import (
    _check_segments,
    _check_targets,
    _vector,
    line_of_sight,
)

__all__ = [
    "Readings",
    "SensingFrame",
    "SensorGeometry",
    "SensorLimits",
    "clip_pan",
    "line_of_sight",
    "marker_visibility",
    "sense",
    "sense_teams",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

DETECTED = 4
"""Column of :attr:`Readings.detected` in the sensing kernel's ``(B, N, 6)`` flags."""


@dataclass(frozen=True, eq=False)
class Readings:
    """What each robot's active sensor reports this step; arrays of shape (N,).

    Attributes:
        in_range: The target is within the sensor's distance limits.
        in_view: The target is within the field of view at the current pan.
        line_of_sight: No third robot or obstacle hides the target.
        visible: In range, in view, in line of sight, the sensor works and
            the robot has a target.
        detected: Visible and detected by this step's draw.
        detector: Whether the blob detector fired this step, visible or not:
            the state of its miss-burst chain (see
            :attr:`~formation_env.world.config.DetectionModel.miss_correlation`),
            to pass back as ``previous`` next step.
        probability: Detection probability of a visible target (0 elsewhere).
        distance: Measured distance in m; NaN where not detected.
        bearing: Measured bearing from the robot's heading in rad, in
            (-pi, pi]; NaN where not detected.
        true_distance: True distance to the target, m (NaN without target).
        true_bearing: True bearing from the heading, rad (NaN without target).
    """

    in_range: BoolArray
    in_view: BoolArray
    line_of_sight: BoolArray
    visible: BoolArray
    detected: BoolArray
    detector: BoolArray
    probability: FloatArray
    distance: FloatArray
    bearing: FloatArray
    true_distance: FloatArray
    true_bearing: FloatArray


def _flags(value: object, n: int, name: str) -> BoolArray:
    """Return ``value`` as a boolean array of shape (n,), or raise naming ``name``."""
    array: BoolArray = np.asarray(value, dtype=np.bool_)
    if array.shape != (n,):
        raise ScenarioError(name, f"expected an array of shape ({n},), got shape {array.shape}")
    return array


def marker_visibility(model: DetectionModel, colours: Sequence[str]) -> FloatArray:
    """Per robot, the visibility factor of its marker colour under ``model``, shape (N,).

    Args:
        model: The detection model (its ``marker_visibility`` is keyed by colour).
        colours: The colour each robot carries, in id order.
    """
    table = model.marker_visibility
    return np.array([table.get(c, model.default_visibility) for c in colours], np.float64)


def sense(
    positions: FloatArray,
    headings: FloatArray,
    pans: FloatArray,
    geometry: SensorGeometry,
    targets: IntArray,
    segments: FloatArray,
    working: BoolArray,
    visibility: FloatArray,
    model: DetectionModel,
    rng: np.random.Generator,
    *,
    radii: FloatArray | None = None,
    previous: BoolArray | None = None,
) -> Readings:
    """Sense every robot's target through its active sensor.

    Bearing from the heading is ``wrap(atan2(dy, dx) - heading)``; the target
    is in view when ``wrap(bearing - pan)`` lies in ``[fov_min, fov_max]`` and
    in range when ``range_min <= d <= range_max``. A visible target is detected
    with probability ``model.probability(d, visibility[target], edge gap, pan)`` (with a
    ``model.miss_correlation`` rho above 0 and the detector state of the last
    frame in ``previous``: ``p (1 - rho) + rho`` after a detection and
    ``p (1 - rho)`` after a miss, which keeps ``p`` on average); a
    detection measures ``d * (1 + N(0, distance_noise))`` and
    ``wrap(bearing + N(0, bearing_noise))``.

    Every call draws exactly ``N`` uniforms and then ``2N`` standard normals
    from ``rng``, whoever is visible, so the random stream never depends on
    the state.

    Args:
        positions: Robot centres, shape (N, 2), m.
        headings: Robot headings, shape (N,), rad.
        pans: Pan of each active sensor from the robot's heading, shape (N,), rad.
        geometry: Limits of the active sensors.
        targets: Index of each robot's target, shape (N,); ``-1`` for none.
        segments: Obstacle segments, shape (S, 2, 2), m.
        working: Whether each active sensor works (alive and not blinded), shape (N,).
        visibility: Marker visibility of each robot as a target, shape (N,),
            see :func:`marker_visibility`.
        model: The detection model.
        rng: Source of all randomness.
        radii: Body radii for occlusion, shape (N,), m; ``None`` for
            ``geometry.body_radius``.
        previous: Whether each robot's detector fired last frame for the
            same target (``Readings.detector``), shape (N,); ``None``: no
            history (independent draws, as with ``miss_correlation`` 0).

    Raises:
        ScenarioError: An argument has the wrong shape or a target index is invalid.
    """
    points = np.asarray(positions, dtype=np.float64)
    n = points.shape[0]
    if points.shape != (n, 2):
        raise ScenarioError("positions", f"expected shape (N, 2), got {points.shape}")
    if geometry.n != n:
        raise ScenarioError("geometry", f"has {geometry.n} robots, positions have {n}")
    heading = _vector(headings, n, "headings")
    pan = _vector(pans, n, "pans")
    works = _flags(working, n, "working")
    marker = _vector(visibility, n, "visibility")
    body = geometry.body_radius if radii is None else _vector(radii, n, "radii")
    index = _check_targets(targets, n)
    walls = _check_segments(segments)
    last = None if previous is None else _flags(previous, n, "previous")
    frame = SensingFrame(
        points[None], heading[None], pan[None], index[None], works[None],
        None if last is None else last[None],
    )  # fmt: skip
    readings = sense_teams(frame, geometry, body, marker, walls, model, (rng,))
    return Readings(*(getattr(readings, f.name)[0] for f in dataclasses.fields(Readings)))


@dataclass(frozen=True, eq=False)
class SensingFrame:
    """Where every team's robots are and look this step; arrays of shape ``(B, N)``.

    Attributes:
        positions: ``(B, N, 2)`` robot centres, m.
        headings: Headings, rad.
        pans: Pan of each active sensor from the heading, rad.
        targets: Index of each robot's target within its team, ``-1`` for none.
        working: Whether each active sensor works (alive and not blinded).
        previous: Whether each detector fired last frame for the same target
            (``Readings.detector``), or ``None`` for no history.
    """

    positions: FloatArray
    headings: FloatArray
    pans: FloatArray
    targets: IntArray
    working: BoolArray
    previous: BoolArray | None = None


def sense_teams(
    frame: SensingFrame,
    limits: SensorLimits,
    radii: FloatArray,
    visibility: FloatArray,
    segments: FloatArray,
    model: DetectionModel,
    rngs: Sequence[np.random.Generator],
    *,
    factors: FloatArray | None = None,
) -> Readings:
    """Sense every robot's target in ``B`` teams at once; :class:`Readings` of ``(B, N)``.

    The model of :func:`sense`, computed robot by robot in one compiled loop
    (:func:`formation_env.kernels.sensing.sense_all`), so team ``b``'s readings
    are bit for bit those of the team sensed alone. Each team draws from its
    own generator ``rngs[b]``: ``N`` uniforms, then ``2N`` standard normals,
    whoever is visible.

    Args:
        frame: Positions, headings, pans, targets, working sensors (and the
            detectors' last state) of every team.
        limits: The active sensors' limits.
        radii: ``(N,)`` body radii for occlusion, m.
        visibility: ``(N,)`` marker visibility of each robot as a target.
        segments: ``(S, 2, 2)`` obstacle segments, m (the same for every team).
        model: The detection model.
        rngs: One generator per team.
        factors: ``(B, N)`` further factors of each observer's detection
            probability (e.g. its sensor's marker cost for its target's
            colour, :mod:`formation_env.world.detection`); ``None``: 1.
    """
    b, n = frame.targets.shape
    draws = np.empty((b, n))
    noise = np.empty((b, 2 * n))
    for k, rng in enumerate(rngs):
        rng.random(out=draws[k])
        rng.standard_normal(out=noise[k])
    previous = frame.previous
    parameters = detection_parameters(model, bursts=previous is not None)
    targets = np.ascontiguousarray(frame.targets, dtype=np.int64)
    # The burst chain's state as the kernel keeps it: per observer and target.
    detectors = np.ones((b, n, n), dtype=np.bool_)
    if previous is not None:
        # Followers' state sits under their target, the others' on the diagonal.
        team, robot = np.indices((b, n)).reshape(2, -1)
        column = np.where(targets >= 0, targets, np.arange(n)).reshape(-1)
        detectors[team, robot, column] = np.asarray(previous).reshape(-1)
    # The kernel takes each observer's factor for its own target.
    observed = _floats(visibility)[np.where(targets >= 0, targets, n - 1)]
    if factors is not None:
        observed = observed * _per_robot(factors, b, n)
    flags = np.empty((b, n, 6), dtype=np.bool_)
    values = np.empty((b, n, 5))
    sense_all(
        _floats(frame.positions),
        _floats(frame.headings),
        _floats(frame.pans),
        targets,
        np.ascontiguousarray(frame.working, dtype=np.bool_),
        _per_robot(limits.fov_min, b, n),
        _per_robot(limits.fov_max, b, n),
        _per_robot(limits.range_min, b, n),
        _per_robot(limits.range_max, b, n),
        _floats(radii),
        _floats(observed),
        _floats(segments.reshape(-1, 2, 2)),
        parameters,
        detectors,
        np.ones(b, dtype=np.bool_),
        draws,
        noise,
        flags,
        values,
    )
    return readings_of(flags, values)


def detection_parameters(model: DetectionModel, bursts: bool) -> FloatArray:
    """The detection model as the sensing kernel reads it (``bursts``: keep the burst chain)."""
    return np.array(
        [
            model.knee,
            model.falloff,
            model.base_probability,
            model.miss_correlation,
            model.distance_noise,
            model.bearing_noise,
            1.0 if bursts else 0.0,
            model.edge_width,
            model.pan_limit,
            model.pan_factor,
        ]
    )


def readings_of(flags: BoolArray, values: FloatArray) -> Readings:
    """:class:`Readings` as views of the kernel's ``(B, N, 6)`` flags and ``(B, N, 5)`` values."""
    return Readings(
        in_range=flags[:, :, 0],
        in_view=flags[:, :, 1],
        line_of_sight=flags[:, :, 2],
        visible=flags[:, :, 3],
        detected=flags[:, :, DETECTED],
        detector=flags[:, :, 5],
        probability=values[:, :, 0],
        distance=values[:, :, 1],
        bearing=values[:, :, 2],
        true_distance=values[:, :, 3],
        true_bearing=values[:, :, 4],
    )


def _per_robot(array: FloatArray, b: int, n: int) -> FloatArray:
    """``array`` (``(N,)`` or ``(B, N)``) as a C-contiguous ``(B, N)`` float64 array."""
    result: FloatArray = np.ascontiguousarray(np.broadcast_to(array, (b, n)), dtype=np.float64)
    return result


def _floats(array: object) -> FloatArray:
    """``array`` as a C-contiguous float64 array (the kernels' argument type)."""
    result: FloatArray = np.ascontiguousarray(array, dtype=np.float64)
    return result


def clip_pan(
    pans: FloatArray,
    rate_cmd: FloatArray,
    dt: float,
    geometry: PanLimits,
    max_rate: FloatArray,
    stuck: FloatArray | None = None,
) -> FloatArray:
    """Move each sensor head by a pan-rate command for one step, within its limits.

    The rate is clipped to ``[-max_rate, max_rate]``, integrated over ``dt``,
    and the new pan clipped to ``[pan_min, pan_max]`` (a pan outside the
    limits, e.g. after switching sensors, snaps to the nearest limit).

    This is the one place where pans move: the env and the batched core both
    call it, with ``(N,)`` arrays for one team or ``(B, N)`` for a batch.

    Args:
        pans: Current pans from the heading, the shape of ``geometry.pan_min``, rad.
        rate_cmd: Commanded pan rates, the same shape, rad/s.
        dt: Step length, s.
        geometry: Limits of the active sensors (:class:`SensorGeometry`, or
            the batch's ``(B, N)`` limits).
        max_rate: Largest pan rate of each robot's head, shape (N,), rad/s.
        stuck: Optional pan each head is stuck at (NaN: free), the shape of
            ``pans``, rad, as :meth:`~formation_env.world.faults.FaultState.stuck_pan`
            gives; a stuck head stays there, within its limits (a fault's
            angle beyond them holds the head at the nearest limit).

    Raises:
        ScenarioError: ``dt`` is not a positive finite number, or an array
            has the wrong shape.

    Example:
        >>> g = SensorGeometry.uniform(2, pan=(-1.0, 1.0), fov=(-0.5, 0.5), range_=(0.0, 2.0))
        >>> clip_pan(np.array([0.0, 0.9]), np.array([5.0, 5.0]), 0.1, g, np.full(2, 2.0))
        array([0.2, 1. ])
    """
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ScenarioError("dt", f"expected a positive finite step in seconds, got {dt!r}")
    shape = np.shape(geometry.pan_min)
    pan = _shaped(pans, shape, "pans")
    limit = _shaped(max_rate, shape[-1:], "max_rate")
    rate = _shaped(rate_cmd, shape, "rate_cmd")
    held = np.zeros((0, 0)) if stuck is None else _shaped(stuck, shape, "stuck")
    rows = (1, shape[0]) if len(shape) == 1 else shape
    out = np.empty(rows)
    move_pans(
        _floats(pan.reshape(rows)),
        _floats(rate.reshape(rows)),
        _floats(limit),
        float(dt),
        _floats(np.reshape(geometry.pan_min, rows)),
        _floats(np.reshape(geometry.pan_max, rows)),
        _floats(held.reshape(rows) if held.size else held),
        out,
    )
    result: FloatArray = out.reshape(shape)
    return result


def _shaped(value: object, shape: tuple[int, ...], name: str) -> FloatArray:
    """Return ``value`` as a float array of ``shape``, or raise naming ``name``."""
    array: FloatArray = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ScenarioError(name, f"expected an array of shape {shape}, got shape {array.shape}")
    return array
