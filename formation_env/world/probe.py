"""Measure how often a sensor detects a target, on a grid of distances, angles and pans.

:func:`detection_rates` puts one observer and one target alone in the world,
at every cell of a grid, and counts the frames in which the observer's sensor
detects the target, frame after frame as the env does (the detection model's
miss bursts carry from frame to frame). It runs the world's own sensing code
with the env's detection model, the target's colour visibility and the
sensor's marker cost, and, for a model built from the cost tables, their
factors: what the env's robots would see at those places, without occlusion.
Calibration (:mod:`formation_env.calibration`) fits cost tables to these rates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation_env.arguments import check_seed, check_whole
from formation_env.envs.options import EnvOptions, team_markers
from formation_env.errors import ScenarioError
from formation_env.scenario import LENGTH_UNITS
from formation_env.world.detection import CostTables, marker_factors, table_factors
from formation_env.world.sensing import SensingFrame, marker_visibility, sense_teams
from formation_env.world.sensor_geometry import SensorGeometry

__all__ = ["detection_rates"]

FloatArray = NDArray[np.float64]


def _grid(values: ArrayLike, name: str) -> FloatArray:
    """``values`` as a non-empty 1-D array of finite floats, or raise naming ``name``."""
    array: FloatArray = np.atleast_1d(np.asarray(values, dtype=np.float64))
    if array.ndim != 1 or array.size == 0 or not np.isfinite(array).all():
        raise ScenarioError(name, f"expected a non-empty list of finite numbers, got {values!r}")
    return array


def detection_rates(
    options: EnvOptions,
    observer: str,
    sensor: str,
    target: str,
    distances: ArrayLike,
    angles: ArrayLike,
    pans: ArrayLike,
    *,
    frames: int,
    seed: int,
) -> FloatArray:
    """Fraction of ``frames`` frames in which ``observer``'s ``sensor`` detects ``target``.

    At cell ``(d, a, p)`` the observer stands at the origin heading along
    +x with its sensor panned by ``p`` and the target at distance ``d`` and
    angle ``a`` from the sensor's axis (bearing ``p + a``).

    Args:
        options: The env's options (scenario and detection model), as
            :func:`~formation_env.envs.options.resolve_options` gives them.
        observer: Name of the observing robot; its type's sensor is probed.
        sensor: Name of the sensor, one of the observer's type's.
        target: Name of the target robot (its colour counts).
        distances: Separations, m, shape (D,).
        angles: Angles of the target from the sensor axis, rad, shape (A,).
        pans: Pans of the sensor from the heading, rad, shape (P,).
        frames: Frames per cell (a whole number >= 1).
        seed: Seed of the detection draws (a whole number >= 0).

    Returns:
        ``(D, A, P)`` detection rates in [0, 1]; NaN where the target cannot
        be seen at all (outside the sensor's distance, field-of-view or pan
        limits).

    Raises:
        ScenarioError: A robot or sensor name is unknown, a grid is empty or
            not finite, or ``frames`` or ``seed`` is not a whole number in range.
    """
    scenario = options.scenario
    i = scenario.formation.index(observer, "observer")
    j = scenario.formation.index(target, "target")
    if i == j:
        raise ScenarioError("target", f"a robot does not observe itself: {target!r}")
    names = [s.name for s in scenario.robot_type(i).sensors]
    if sensor not in names:
        raise ScenarioError("sensor", f"{observer}'s sensors are {names}, not {sensor!r}")
    k = names.index(sensor)
    frames = check_whole(frames, "frames", minimum=1)
    check_seed(seed)
    d, a, p = _grid(distances, "distances"), _grid(angles, "angles"), _grid(pans, "pans")
    dd, aa, pp = (x.reshape(-1) for x in np.meshgrid(d, a, p, indexing="ij"))
    b = dd.size
    geometry = SensorGeometry.from_scenario(
        scenario, [k if r == i else 0 for r in range(len(scenario.robots))]
    )
    pan_ok = (geometry.pan_min[i] <= pp) & (pp <= geometry.pan_max[i])
    bearing = pp + aa
    positions = np.zeros((b, 2, 2))
    positions[:, 1, 0] = dd * np.cos(bearing)
    positions[:, 1, 1] = dd * np.sin(bearing)
    colours = team_markers(scenario)
    visibility = marker_factors(scenario, marker_visibility(options.detection, colours))[i, k, j]
    factors = np.full((b, 2), visibility)
    if options.detection.from_costs:
        factors[:, 0] *= table_factors(CostTables.of(scenario), i, k, dd, aa, pp)
    limits = _pair_limits(geometry, i)
    unit = LENGTH_UNITS[scenario.length_unit]
    radii = np.array([float(scenario.robot_type(r).radius) * unit for r in (i, j)])
    rngs = np.random.default_rng(seed).spawn(b)
    targets = np.tile(np.array([1, -1]), (b, 1))
    heading = np.zeros((b, 2))
    pans_ = np.stack([pp, np.zeros(b)], axis=1)
    working = np.ones((b, 2), dtype=np.bool_)
    previous = np.ones((b, 2), dtype=np.bool_)
    bursts = options.detection.miss_correlation > 0.0
    seen = np.zeros(b)
    visible = np.zeros(b, dtype=np.bool_)
    for _ in range(frames):
        frame = SensingFrame(
            positions, heading, pans_, targets, working, previous if bursts else None
        )
        readings = sense_teams(
            frame, limits, radii, np.ones(2), np.zeros((0, 2, 2)), options.detection, rngs,
            factors=factors,
        )  # fmt: skip
        seen += readings.detected[:, 0]
        visible = readings.visible[:, 0] & pan_ok
        previous = readings.detector.copy()
    rates = np.where(visible, seen / frames, np.nan)
    result: FloatArray = rates.reshape(d.size, a.size, p.size)
    return result


def _pair_limits(geometry: SensorGeometry, observer: int) -> SensorGeometry:
    """The observer's limits for a two-robot frame (the target's are never used)."""
    pick = np.array([observer, observer])
    return SensorGeometry(
        geometry.pan_min[pick],
        geometry.pan_max[pick],
        geometry.fov_min[pick],
        geometry.fov_max[pick],
        geometry.range_min[pick],
        geometry.range_max[pick],
        geometry.body_radius[pick],
    )
