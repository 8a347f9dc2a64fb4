"""Measure detection rates in the simulated world on a grid inside every row of the tables.

For each robot type and each of its sensors, the world's probe
(:func:`formation_env.world.probe.detection_rates`) places a target at
sample points inside every probed row of the distance, field-of-view and
pan tables (``points`` per row, the midpoints of as many equal parts, so
never on a bound) and counts the frames in which the sensor detects it, once
per marker colour in the team. A probed row has a finite cost and a finite
range; the others (``inf`` rows, unbounded distance rows) keep their
hand-made cost. The observer is the first robot of the type; for a colour
only that robot carries, the next robot of the type observes. The target of a
colour is the first other robot carrying it (:func:`~formation_env.envs.options.robot_marker`).

Distances are converted from the scenario's length unit to metres and angles
from degrees to radians at this edge; everything stored is in the scenario's
units.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_env.envs.options import EnvOptions, team_markers
from formation_env.interrupts import raise_if_interrupted
from formation_env.intervals import Interval
from formation_env.scenario import ATTRIBUTES, LENGTH_UNITS, Scenario, SensorTable

__all__ = ["Probe", "SensorMeasurement", "measure", "probed_rows", "sample_points", "unprobed"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

Probe = Callable[..., Any]
"""The signature of :func:`formation_env.world.probe.detection_rates`."""


def sample_points(interval: Interval, points: int) -> list[float]:
    """``points`` values inside ``interval``, away from its bounds: midpoints of equal parts.

    A one-value interval (``[0, 0]``) gives that value once.

    Example:
        >>> sample_points(Interval.parse("[-40, 40]", "pan"), 4)
        [-30.0, -10.0, 10.0, 30.0]
    """
    lo, hi = float(interval.lo), float(interval.hi)
    if lo == hi:
        return [lo]
    return [lo + (hi - lo) * (j + 0.5) / points for j in range(points)]


def probed_rows(table: SensorTable) -> tuple[int, ...]:
    """Positions of the rows of ``table`` that are probed: finite cost and finite range."""
    return tuple(
        r
        for r, entry in enumerate(table.entries)
        if entry.cost.is_finite() and entry.range.is_finite
    )


@dataclass(frozen=True, eq=False)
class SensorMeasurement:
    """The detection rates measured for one sensor of one robot type.

    Attributes:
        robot_type: The robot type's name.
        sensor: The sensor's name.
        colours: The marker colours probed, in team order.
        observers: Per colour, the robot whose sensor looked.
        targets: Per colour, the robot looked at.
        values: Per attribute (``distance``, ``field_of_view``, ``pan``), the
            sample points, in the scenario's length unit or degrees.
        rows: Per attribute, the row (position in the table) of each sample point.
        rates: ``(colours, distances, angles, pans)`` fraction of frames detected;
            NaN where the target cannot be seen at all.
        frames: Frames per cell.
    """

    robot_type: str
    sensor: str
    colours: tuple[str, ...]
    observers: tuple[str, ...]
    targets: tuple[str, ...]
    values: dict[str, tuple[float, ...]]
    rows: dict[str, tuple[int, ...]]
    rates: FloatArray
    frames: int

    def cells(self) -> tuple[IntArray, FloatArray, FloatArray]:
        """The measured cells as the fitter reads them: ``(C, 4)`` rows, detections, frames.

        A cell's columns are its distance row, field-of-view row, pan row and
        colour; unseeable (NaN) cells are left out; detections are
        ``round(rate * frames)``.
        """
        grid = np.indices(self.rates.shape).reshape(4, -1).T
        rates = self.rates.reshape(-1)
        kept = ~np.isnan(rates)
        lookup = [np.asarray(self.rows[a], dtype=np.intp) for a in ATTRIBUTES]
        cells = np.column_stack(
            [*(lookup[k][grid[kept, k + 1]] for k in range(3)), grid[kept, 0]]
        ).astype(np.intp)
        detected = np.round(rates[kept] * self.frames)
        return cells, detected, np.full(detected.shape, float(self.frames))


def _pairs(scenario: Scenario, type_name: str) -> list[tuple[str, str, str]]:
    """``(colour, observer, target)`` per colour of the team that this type can look at."""
    names = scenario.names
    colours = team_markers(scenario)
    own = [i for i, r in enumerate(scenario.robots) if r.type == type_name]
    pairs = []
    for colour in dict.fromkeys(colours):
        carriers = [i for i, c in enumerate(colours) if c == colour]
        choice = next(
            ((o, t) for o in own for t in carriers if t != o),
            None,
        )
        if choice is not None:
            pairs.append((colour, names[choice[0]], names[choice[1]]))
    return pairs


def _default_probe() -> Probe:
    from formation_env.world.probe import detection_rates

    return detection_rates


def measure(
    scenario: Scenario,
    options: EnvOptions,
    *,
    frames: int,
    points: int,
    seed: int,
    probe: Probe | None = None,
) -> list[SensorMeasurement]:
    """Probe every sensor of every robot type of ``scenario`` in the world of ``options``.

    Args:
        scenario: The scenario whose tables give the rows to sample.
        options: The world to measure (its scenario must have the same robots
            and types; its detection model is the reality the costs are fitted to).
        frames: Frames per grid cell.
        points: Sample points per row.
        seed: Seed of the first probe call; call ``c`` gets ``seed + c``.
        probe: The probe function (default: the world's ``detection_rates``).

    Returns:
        One measurement per (robot type, sensor) that has a robot to look at.
    """
    run = probe or _default_probe()
    metres = LENGTH_UNITS[scenario.length_unit]
    radians = np.pi / 180.0
    results = []
    call = 0
    for type_name, robot_type in scenario.robot_types.items():
        pairs = _pairs(scenario, type_name)
        if not pairs:
            continue
        for sensor in robot_type.sensors:
            values: dict[str, tuple[float, ...]] = {}
            rows: dict[str, tuple[int, ...]] = {}
            for attribute in ATTRIBUTES:
                table: SensorTable = getattr(sensor, attribute)
                pairs_of_rows = [
                    (v, r)
                    for r in probed_rows(table)
                    for v in sample_points(table.entries[r].range, points)
                ]
                values[attribute] = tuple(v for v, _ in pairs_of_rows)
                rows[attribute] = tuple(r for _, r in pairs_of_rows)
            if not all(values.values()):
                continue
            scale = (metres, radians, radians)
            axes = [np.asarray(values[a]) * s for a, s in zip(ATTRIBUTES, scale, strict=True)]
            rates = []
            for _colour, observer, target in pairs:
                raise_if_interrupted()
                measured = run(
                    options, observer, sensor.name, target, *axes, frames=frames, seed=seed + call
                )
                call += 1
                rates.append(np.asarray(measured, dtype=np.float64))
            results.append(
                SensorMeasurement(
                    robot_type=type_name,
                    sensor=sensor.name,
                    colours=tuple(c for c, _, _ in pairs),
                    observers=tuple(o for _, o, _ in pairs),
                    targets=tuple(t for _, _, t in pairs),
                    values=values,
                    rows=rows,
                    rates=np.stack(rates),
                    frames=frames,
                )
            )
    return results


def unprobed(scenario: Scenario) -> list[tuple[str, str, str, int]]:
    """``(type, sensor, attribute, row)`` of every finite-cost row that is not probed."""
    out = []
    for type_name, robot_type in scenario.robot_types.items():
        for sensor in robot_type.sensors:
            for attribute in ATTRIBUTES:
                table: SensorTable = getattr(sensor, attribute)
                probed: Sequence[int] = probed_rows(table)
                out += [
                    (type_name, sensor.name, attribute, r)
                    for r, e in enumerate(table.entries)
                    if e.cost.is_finite() and r not in probed
                ]
    return out
