"""Write fitted costs into a scenario: same brackets, refitted costs, every colour named.

Calibration refits the costs, never the brackets: each row keeps its range
(the hand-made interval), and gets the fitted cost rounded to 3 decimal places
as an exact decimal (``0.105``). A row without a fit (not probed, or every
sample point of it unseeable) keeps its hand-made cost. The marker costs of a
sensor are the fitted colour costs (a colour it had at ``inf`` stays ``inf``:
the world never detects it either); every robot's world colour is written as
its ``marker`` so that those costs apply to it. The attribute weights are
written as 1: with costs in one unit (nats), a weight times a cost cannot be
told apart from the cost itself, so the weights carry nothing to fit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from decimal import Decimal

from formation_env.calibration.fit import SensorFit
from formation_env.calibration.measure import SensorMeasurement
from formation_env.envs.options import robot_marker
from formation_env.scenario import (
    ATTRIBUTES,
    AttributeWeights,
    CostEntry,
    Scenario,
    Sensor,
    SensorTable,
)

__all__ = ["Key", "calibrated_scenario", "exact_cost", "kept_rows", "split_distance_rows"]

Key = tuple[str, str]
"""``(robot type, sensor name)``."""


def exact_cost(value: float) -> Decimal:
    """A fitted cost as an exact decimal rounded to 3 places, at least 0.

    Example:
        >>> exact_cost(0.10536), exact_cost(-0.0004), exact_cost(2.0)
        (Decimal('0.105'), Decimal('0'), Decimal('2'))
        >>> exact_cost(120.0)
        Decimal('120')
    """
    rounded = Decimal(f"{max(0.0, value):.3f}")
    if rounded == rounded.to_integral_value():
        return rounded.quantize(Decimal(1))
    return rounded.normalize()


def _table(table: SensorTable, costs: object) -> SensorTable:
    fitted = list(costs)  # type: ignore[call-overload]
    entries = tuple(
        e if math.isnan(c) else CostEntry(e.range, exact_cost(c))
        for e, c in zip(table.entries, fitted, strict=True)
    )
    return SensorTable(table.attribute, entries)


def _sensor(sensor: Sensor, fit: SensorFit, measurement: SensorMeasurement) -> Sensor:
    tables = {a: _table(getattr(sensor, a), fit.factor(a)) for a in ATTRIBUTES}
    markers = dict(sensor.marker_costs)
    for colour, cost in zip(measurement.colours, fit.marker, strict=True):
        # A colour the hand-made table says this sensor cannot see stays unseeable.
        if not math.isnan(cost) and markers.get(colour, Decimal(0)).is_finite():
            markers[colour] = exact_cost(float(cost))
    return Sensor(sensor.name, **tables, marker_costs=markers)


def calibrated_scenario(
    scenario: Scenario,
    fits: Mapping[Key, tuple[SensorFit, SensorMeasurement]],
    description: str,
) -> Scenario:
    """``scenario`` with the fitted costs of ``fits``, every robot's colour, weights 1.

    Args:
        scenario: The hand-made scenario.
        fits: Per ``(robot type, sensor)``, its fit and the measurement it came from.
        description: The calibrated scenario's description.
    """
    types = {}
    for type_name, robot_type in scenario.robot_types.items():
        sensors = tuple(
            _sensor(s, *fits[(type_name, s.name)]) if (type_name, s.name) in fits else s
            for s in robot_type.sensors
        )
        types[type_name] = dataclasses.replace(robot_type, sensors=sensors)
    robots = tuple(
        dataclasses.replace(r, marker=robot_marker(scenario, i))
        for i, r in enumerate(scenario.robots)
    )
    return scenario.with_changes(
        robot_types=types,
        formation=robots,
        attribute_weights=AttributeWeights(),
        description=description,
    )


def kept_rows(
    scenario: Scenario, fits: Mapping[Key, tuple[SensorFit, SensorMeasurement]]
) -> list[tuple[str, str, str, int]]:
    """``(type, sensor, attribute, row)`` of every finite-cost row that kept its hand-made cost."""
    kept = []
    for type_name, robot_type in scenario.robot_types.items():
        for sensor in robot_type.sensors:
            fit = fits.get((type_name, sensor.name))
            for attribute in ATTRIBUTES:
                for r, entry in enumerate(getattr(sensor, attribute).entries):
                    if not entry.cost.is_finite():
                        continue
                    if fit is None or math.isnan(float(fit[0].factor(attribute)[r])):
                        kept.append((type_name, sensor.name, attribute, r))
    return kept


def split_distance_rows(scenario: Scenario, parts: int) -> Scenario:
    """``scenario`` with every finite distance row of finite cost cut into ``parts`` equal rows.

    A single hand-made row such as ``[200, 1500]`` mm averages detection over
    its whole range, so a fade inside it cannot reach the costs; cut into
    parts, each part gets its own fitted cost. The pieces are ``[lo, m1)``,
    ``[m1, m2)``, ..., ``[m_{k-1}, hi]`` (the outer ends keep the row's own
    brackets; inner bounds rounded to 3 decimal places), each with the row's
    cost until it is fitted. ``parts`` 1 returns ``scenario`` unchanged.
    """
    if parts == 1:
        return scenario
    types = {}
    for name, robot_type in scenario.robot_types.items():
        sensors = []
        for sensor in robot_type.sensors:
            rows: list[CostEntry] = []
            for entry in sensor.distance.entries:
                r = entry.range
                if not (r.is_finite and entry.cost.is_finite() and r.hi > r.lo):
                    rows.append(entry)
                    continue
                step = (r.hi - r.lo) / parts
                bounds = [r.lo, *((r.lo + step * k).quantize(Decimal("0.001")) for k in
                                  range(1, parts)), r.hi]  # fmt: skip
                for k in range(parts):
                    piece = dataclasses.replace(
                        r,
                        lo=bounds[k],
                        hi=bounds[k + 1],
                        lo_closed=r.lo_closed if k == 0 else True,
                        hi_closed=r.hi_closed if k == parts - 1 else False,
                    )
                    rows.append(CostEntry(piece, entry.cost))
            table = SensorTable("distance", tuple(rows))
            sensors.append(dataclasses.replace(sensor, distance=table))
        types[name] = dataclasses.replace(robot_type, sensors=tuple(sensors))
    return dataclasses.replace(scenario, robot_types=types)
