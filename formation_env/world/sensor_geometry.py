"""The physical limits of each robot's active sensor, from the scenario's tables.

:class:`SensorGeometry` holds, per robot, the pan range of its sensor head,
the field of view around the sensor axis and the distance range it measures
(the hull of the usable rows of each table), in SI units (rad, m);
:class:`SensorLimits` and :class:`PanLimits` are what sensing and pan control
read of it, shaped ``(N,)`` for one team or ``(B, N)`` for a batch.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.scenario import LENGTH_UNITS, Scenario, Sensor, SensorTable
from formation_env.world.sight import _vector

__all__ = ["PanLimits", "SensorGeometry", "SensorLimits"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


_GEOMETRY_FIELDS = (
    "pan_min",
    "pan_max",
    "fov_min",
    "fov_max",
    "range_min",
    "range_max",
    "body_radius",
)


def _hull(table: SensorTable, scale: float) -> tuple[float, float]:
    """Smallest lower and largest upper end of a table's usable rows, times ``scale``."""
    rows = table.usable
    if not rows:
        raise ScenarioError(table.attribute, "the table has no row of finite cost")
    lo = min(row.range.lo for row in rows)
    hi = max(row.range.hi for row in rows)
    return float(lo) * scale, (math.inf if hi.is_infinite() else float(hi) * scale)


@functools.lru_cache(maxsize=256)
def _limits(sensor: Sensor, metres: float) -> tuple[float, ...]:
    """Pan, field-of-view (rad) and distance (m) limits of one sensor: six floats."""
    radians = math.pi / 180.0
    return (
        *_hull(sensor.pan, radians),
        *_hull(sensor.field_of_view, radians),
        *_hull(sensor.distance, metres),
    )


@dataclass(frozen=True, eq=False)
class SensorGeometry:
    """Physical limits of each robot's active sensor, as arrays of shape (N,).

    Attributes:
        pan_min: Lowest pan of the sensor axis from the robot's heading, rad.
        pan_max: Highest pan, rad.
        fov_min: Lowest angle from the sensor axis that the sensor sees, rad.
        fov_max: Highest angle from the sensor axis, rad.
        range_min: Shortest distance the sensor measures, m.
        range_max: Longest distance, m (``inf`` for no limit).
        body_radius: Radius of each robot's body, m: how far from a sight
            line between two other robots it hides them (empty: zeros).
    """

    pan_min: FloatArray
    pan_max: FloatArray
    fov_min: FloatArray
    fov_max: FloatArray
    range_min: FloatArray
    range_max: FloatArray
    body_radius: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = np.asarray(self.pan_min).size
        if np.asarray(self.body_radius).size == 0:
            object.__setattr__(self, "body_radius", np.zeros(n))
        for name in _GEOMETRY_FIELDS:
            array = _vector(getattr(self, name), n, f"geometry.{name}")
            if np.isnan(array).any():
                raise ScenarioError(f"geometry.{name}", "contains NaN")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        for low, high in (("pan_min", "pan_max"), ("fov_min", "fov_max")):
            if (getattr(self, low) > getattr(self, high)).any():
                raise ScenarioError(f"geometry.{low}", f"exceeds geometry.{high}")
        if (self.range_min < 0).any() or (self.range_min > self.range_max).any():
            raise ScenarioError("geometry.range_min", "must be >= 0 and <= geometry.range_max")
        if (self.body_radius < 0).any() or not np.isfinite(self.body_radius).all():
            raise ScenarioError("geometry.body_radius", "must be finite and >= 0")

    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.pan_min.size)

    @classmethod
    def from_scenario(cls, scenario: Scenario, sensors: Sequence[int]) -> SensorGeometry:
        """Limits of the active sensors of a scenario's robots, in SI units.

        Each limit is the hull of the usable (finite-cost) rows of the sensor's
        tables: pan from the lowest to the highest end of the pan rows, and so
        on; open or closed ends do not matter physically. Distances (and the
        robot types' body radii) are converted from the scenario's
        ``length_unit`` to metres, degrees to radians.

        Args:
            scenario: The scenario.
            sensors: Per robot, the index of its active sensor in its robot
                type's ``sensors``.

        Raises:
            ScenarioError: ``sensors`` has the wrong length, names a sensor that
                does not exist, or a sensor has a table without usable rows
                (field ``sensors[i]``).
        """
        n = len(scenario.robots)
        if len(sensors) != n:
            raise ScenarioError("sensors", f"expected {n} sensor indices, got {len(sensors)}")
        metres = LENGTH_UNITS[scenario.length_unit]
        rows = []
        for i, k in enumerate(sensors):
            where = f"sensors[{i}]"
            available = scenario.robot_type(i).sensors
            if isinstance(k, bool) or not isinstance(k, int | np.integer):
                raise ScenarioError(where, f"expected a sensor index, got {k!r}")
            if not 0 <= k < len(available):
                raise ScenarioError(
                    where,
                    f"robot {scenario.robots[i].name} has {len(available)} sensors, no sensor {k}",
                )
            sensor = available[int(k)]
            try:
                rows.append(_limits(sensor, metres))
            except ScenarioError as error:
                raise ScenarioError(
                    where,
                    f"the {error.field} table of sensor {sensor.name} of robot "
                    f"{scenario.robots[i].name} has no row of finite cost",
                ) from None
        table = np.array(rows, dtype=np.float64).reshape(n, 6)
        radius = np.array([float(scenario.robot_type(i).radius) * metres for i in range(n)])
        pan_min, pan_max, fov_min, fov_max, range_min, range_max = table.T.copy()
        return cls(pan_min, pan_max, fov_min, fov_max, range_min, range_max, radius)

    @classmethod
    def uniform(
        cls,
        n: int,
        *,
        pan: tuple[float, float],
        fov: tuple[float, float],
        range_: tuple[float, float],
        body_radius: float = 0.0,
    ) -> SensorGeometry:
        """The same limits for ``n`` robots: ``(low, high)`` pairs in rad, rad and m."""
        values = (*pan, *fov, *range_, body_radius)
        return cls(*(np.full(n, v, dtype=np.float64) for v in values))


class SensorLimits(Protocol):
    """Field-of-view and range limits of the active sensors, broadcasting to ``(B, N)``.

    :class:`SensorGeometry` is one (shape ``(N,)``, one team); the batched
    core keeps ``(B, N)`` arrays of the same names.
    """

    @property
    def fov_min(self) -> FloatArray:
        """Lowest angle from the sensor axis in view, rad."""

    @property
    def fov_max(self) -> FloatArray:
        """Highest angle from the sensor axis in view, rad."""

    @property
    def range_min(self) -> FloatArray:
        """Shortest distance measured, m."""

    @property
    def range_max(self) -> FloatArray:
        """Longest distance measured, m."""


class PanLimits(Protocol):
    """Pan limits of the active sensors (rad): ``(N,)`` for one team, ``(B, N)`` for a batch."""

    @property
    def pan_min(self) -> FloatArray:
        """Lowest pan from the heading, rad."""

    @property
    def pan_max(self) -> FloatArray:
        """Highest pan from the heading, rad."""
