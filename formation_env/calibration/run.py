"""Calibrate a scenario's costs to the simulated world: measure, fit, write the tables back.

:func:`calibrate` measures every sensor's detection rates in the world
(:mod:`~formation_env.calibration.measure`), fits the additive model of
:mod:`~formation_env.calibration.fit` to them, and returns the scenario with
the fitted costs (:mod:`~formation_env.calibration.tables`) in a
:class:`CalibrationResult`. Comparing the two scenarios' control graphs in
episodes is :func:`~formation_env.calibration.compare.compare_scenarios`; the
report is :mod:`~formation_env.calibration.report`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from formation_env.arguments import check_seed, check_whole
from formation_env.calibration.fit import SensorFit, fit_sensor
from formation_env.calibration.measure import Probe, SensorMeasurement, measure
from formation_env.calibration.tables import (
    Key,
    calibrated_scenario,
    kept_rows,
    split_distance_rows,
)
from formation_env.envs.options import EnvOptions, resolve_options
from formation_env.errors import ScenarioError
from formation_env.scenario import ATTRIBUTES, Scenario
from formation_env.scenario_io import resolve_scenario
from formation_env.world.noise import noise_model

__all__ = ["CalibrationResult", "calibrate", "world_options"]


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """What :func:`calibrate` measured and fitted.

    Attributes:
        original: The hand-made scenario.
        scenario: The calibrated scenario (same brackets, fitted costs).
        measurements: The detection rates of every probed sensor.
        fits: Per ``(robot type, sensor)``, the fit of its costs (nats).
        kept: ``(type, sensor, attribute, row)`` of the finite-cost rows that
            kept their hand-made cost (not probed, or never seeable).
        noise: Name of the detection-noise model measured (``custom`` for a
            world given as options).
        frames: Frames per grid cell.
        points: Sample points per row.
        seed: Seed of the first probe call.
    """

    original: Scenario
    scenario: Scenario
    measurements: tuple[SensorMeasurement, ...]
    fits: Mapping[Key, SensorFit]
    kept: tuple[tuple[str, str, str, int], ...]
    noise: str
    frames: int
    points: int
    seed: int


def world_options(scenario: Scenario, noise: str) -> EnvOptions:
    """The env options of ``scenario``'s world under the detection-noise model ``noise``.

    Raises:
        ScenarioError: Unknown noise (field ``noise``) or a scenario the world cannot place.
    """
    detection = noise_model(noise)
    extra: dict[str, Any] = {} if detection is None else {"detection": detection}
    return resolve_options(scenario, None, None, 1, extra)


def _check_world(scenario: Scenario, options: EnvOptions) -> None:
    world = options.scenario
    same = world.names == scenario.names and all(
        a.type == b.type for a, b in zip(world.robots, scenario.robots, strict=True)
    )
    if not same:
        raise ScenarioError("world", "its scenario must have the same robots, of the same types")
    for name, robot_type in scenario.robot_types.items():
        theirs = world.robot_types.get(name)
        mine = [s.name for s in robot_type.sensors]
        if theirs is None or [s.name for s in theirs.sensors] != mine:
            raise ScenarioError("world", f"robot type {name!r} needs the sensors {mine}")


def calibrate(
    scenario: Scenario | str | Path,
    noise: str = "default",
    *,
    frames: int = 200,
    points: int = 3,
    seed: int = 0,
    split: int = 1,
    world: EnvOptions | None = None,
    probe: Probe | None = None,
) -> CalibrationResult:
    """Fit ``scenario``'s sensor tables and marker costs to the world's detection rates.

    Each cost becomes ``-ln p`` of the detection probability measured inside
    its row (see :mod:`formation_env.calibration.fit`); brackets stay as they
    are; every robot's world colour is written as its marker; the attribute
    weights are 1.

    Args:
        scenario: The hand-made scenario (or a preset name or scenario file).
        noise: The detection-noise model of the world
            (:data:`~formation_env.world.noise.NOISE_MODELS`).
        frames: Frames per grid cell (a whole number >= 1).
        points: Sample points per row (a whole number >= 1).
        seed: Seed of the first probe call (a whole number >= 0).
        split: Cut every finite distance row into this many equal rows
            before measuring (:func:`~formation_env.calibration.tables.split_distance_rows`),
            so that a fade inside a wide row reaches the costs; 1 keeps the
            hand-made brackets.
        world: The world to measure instead of ``scenario``'s under
            ``noise`` (e.g. one whose detection model is built from other
            tables); it must have the same robots, types and sensors.
        probe: The probe function (default:
            :func:`formation_env.world.probe.detection_rates`).

    Raises:
        ScenarioError: A bad argument, named.

    Example:
        >>> import formation_env as fe
        >>> result = calibrate(fe.preset("aibo-diamond"), "pan-limited", frames=50, points=1)
        >>> [r.marker for r in result.scenario.robots]
        ['orange', 'pink', 'yellow', 'sky blue']
        >>> [str(e.range) for e in result.scenario.robot_types["aibo"].sensors[0].pan.entries]
        ['[-90, -40)', '[-40, 40]', '(40, 90]']
    """
    check_whole(frames, "frames")
    check_whole(points, "points")
    check_seed(seed)
    check_whole(split, "split")
    if not isinstance(scenario, Scenario):
        scenario = resolve_scenario(scenario)
    original = scenario
    scenario = split_distance_rows(scenario, split)
    options = world_options(scenario, noise) if world is None else world
    if world is not None:
        _check_world(scenario, world)
    measurements = measure(scenario, options, frames=frames, points=points, seed=seed, probe=probe)
    fits = {}
    for m in measurements:
        robot_type = scenario.robot_types[m.robot_type]
        sensor = next(s for s in robot_type.sensors if s.name == m.sensor)
        sizes = (*(len(getattr(sensor, a).entries) for a in ATTRIBUTES), len(m.colours))
        cells, detected, counts = m.cells()
        fits[(m.robot_type, m.sensor)] = (fit_sensor(cells, detected, counts, sizes), m)
    label = noise if world is None else "custom"
    description = (
        f"{scenario.name} with costs calibrated to the simulated world (noise {label}, "
        f"{frames} frames per cell, seed {seed}"
        + (f", distance rows cut in {split}" if split > 1 else "")
        + "): cost = -ln(detection probability)."
    )
    return CalibrationResult(
        original=original,
        scenario=calibrated_scenario(scenario, fits, description),
        measurements=tuple(measurements),
        fits={key: fit for key, (fit, _) in fits.items()},
        kept=tuple(kept_rows(scenario, fits)),
        noise=label,
        frames=frames,
        points=points,
        seed=seed,
    )
