"""How a sensor's detection depends on its target's colour and, optionally, on its own cost tables.

The cost tables of a scenario and the detection rates of the world are tied by
one mapping, used in both directions: a cost ``c`` (in the tables' units, after
its attribute weight) corresponds to a factor ``exp(-c)`` of the per-frame
detection probability, and a measured rate ``p`` to the cost ``-ln p``
(:func:`factor_of_cost`, :func:`cost_of_rate`). Costs then add as the graph's
weights do: an edge's weight is ``-ln`` of the probability that its sensor
detects its target in a frame, and a path's cost ``-ln`` of the probability
that every link of it does (for ``p`` near 1, ``-ln p`` is about ``1 - p``,
the expected fraction of frames lost).

Two parts of the world follow the tables through this mapping:

* **Marker colours.** A sensor's ``marker_costs`` entry ``c`` for the colour
  its target carries multiplies the detection probability by
  ``exp(-w_marker * c)`` (``inf``: never detected), on top of the detection
  model's visibility of that colour
  (:attr:`~formation_env.world.config.DetectionModel.marker_visibility`, keyed by
  colour). Both describe the same colours: a robot's scenario ``marker``, or
  for a robot without one the colour the env gives it
  (:func:`formation_env.envs.options.robot_marker`); the marker costs apply to
  scenario markers only, as the graph's do.
* **A world built from the tables**
  (:attr:`~formation_env.world.config.DetectionModel.from_costs`): the
  probability is also multiplied by ``exp(-(w_d c_d + w_f c_f + w_p c_p))``
  of the active sensor's distance, field-of-view and pan rows that contain
  the current distance, angle from the sensor axis and pan (the cheapest such
  row; 0 where no finite row contains the value). In such a world the tables
  are exactly right, which is what calibration is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation_env.scenario import LENGTH_UNITS, Scenario, SensorTable
from formation_env.world.angles import wrap_angle

__all__ = [
    "CostTables",
    "cost_factors",
    "cost_of_rate",
    "factor_of_cost",
    "marker_factors",
    "table_factors",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def factor_of_cost(cost: float) -> float:
    """The factor ``exp(-cost)`` of a detection probability that a cost stands for (inf: 0)."""
    return 0.0 if math.isinf(cost) and cost > 0 else math.exp(-cost)


def cost_of_rate(rate: float) -> float:
    """The cost ``-ln(rate)`` of a per-frame detection rate in (0, 1] (``inf`` for 0)."""
    return math.inf if rate <= 0.0 else -math.log(rate)


def marker_factors(scenario: Scenario, visibility: Sequence[float] | FloatArray) -> FloatArray:
    """Per observer ``i``, sensor ``k`` and target ``j``: the factor of ``j``'s colour, (N, K, N).

    ``visibility[j] * exp(-w_marker * marker_costs[m_j])`` with ``m_j`` robot
    ``j``'s scenario marker (none: no marker cost) and the costs those of
    sensor ``k`` of ``i``'s robot type; ``K`` is the most sensors of any
    robot type (missing sensors get 0).

    Args:
        scenario: The scenario (robot types, markers, attribute weights).
        visibility: Each robot's visibility as a target, in [0, 1], in id
            order (:func:`~formation_env.world.sensing.marker_visibility` of
            the colours the robots carry in the world).
    """
    n = len(scenario.robots)
    if len(visibility) != n:
        raise ValueError(f"expected {n} visibilities, got {len(visibility)}")
    k = max(len(scenario.robot_type(i).sensors) for i in range(n)) if n else 0
    weight = float(scenario.attribute_weights.marker)
    table = np.zeros((n, k, n))
    markers = [robot.marker for robot in scenario.robots]
    for i in range(n):
        for s, sensor in enumerate(scenario.robot_type(i).sensors):
            for j, marker in enumerate(markers):
                cost = float(sensor.marker_costs.get(marker, 0)) if marker is not None else 0.0
                extra = 1.0 if cost == 0.0 else factor_of_cost(weight * cost)
                table[i, s, j] = float(visibility[j]) * extra
    return table


@dataclass(frozen=True, eq=False)
class CostTables:
    """Every robot's sensor tables as arrays, in SI units, for :func:`cost_factors`.

    Each of ``distance``, ``field_of_view`` and ``pan`` is a tuple of five
    ``(N, K, R)`` arrays: lower end, upper end (m or rad), whether each end is
    closed, and the weighted cost (``w * c``; ``inf`` pads missing rows and
    sensors, and stands for an infinite cost).
    """

    distance: tuple[FloatArray, FloatArray, BoolArray, BoolArray, FloatArray]
    field_of_view: tuple[FloatArray, FloatArray, BoolArray, BoolArray, FloatArray]
    pan: tuple[FloatArray, FloatArray, BoolArray, BoolArray, FloatArray]

    @classmethod
    def of(cls, scenario: Scenario) -> CostTables:
        """The tables of ``scenario``: distances in metres, angles in radians."""
        n = len(scenario.robots)
        types = [scenario.robot_type(i) for i in range(n)]
        k = max((len(t.sensors) for t in types), default=0)
        weights = scenario.attribute_weights
        scales = {
            "distance": LENGTH_UNITS[scenario.length_unit],
            "field_of_view": math.pi / 180.0,
            "pan": math.pi / 180.0,
        }
        packed = {}
        for attribute, scale in scales.items():
            tables: list[list[SensorTable | None]] = [
                [getattr(s, attribute) for s in t.sensors] + [None] * (k - len(t.sensors))
                for t in types
            ]
            rows = max((len(tb.entries) for per in tables for tb in per if tb), default=0)
            lo, hi = np.zeros((n, k, rows)), np.zeros((n, k, rows))
            lo_closed, hi_closed = np.zeros((n, k, rows), bool), np.zeros((n, k, rows), bool)
            cost = np.full((n, k, rows), math.inf)
            weight = float(getattr(weights, attribute))
            for i, per in enumerate(tables):
                for s, tb in enumerate(per):
                    for r, entry in enumerate(tb.entries if tb else ()):
                        lo[i, s, r] = float(entry.range.lo) * scale
                        hi[i, s, r] = float(entry.range.hi) * scale
                        lo_closed[i, s, r] = entry.range.lo_closed
                        hi_closed[i, s, r] = entry.range.hi_closed
                        c = float(entry.cost)
                        cost[i, s, r] = math.inf if math.isinf(c) else weight * c
            packed[attribute] = (lo, hi, lo_closed, hi_closed, cost)
        return cls(packed["distance"], packed["field_of_view"], packed["pan"])


def _row_cost(
    table: tuple[FloatArray, FloatArray, BoolArray, BoolArray, FloatArray],
    value: FloatArray,
    robots: IntArray,
    sensors: IntArray,
) -> FloatArray:
    """The cheapest weighted cost of the rows containing ``value`` (``(B, N)``; inf for none)."""
    lo, hi, lo_closed, hi_closed, cost = (part[robots, sensors] for part in table)
    v = value[..., None]
    inside = ((v > lo) | ((v == lo) & lo_closed)) & ((v < hi) | ((v == hi) & hi_closed))
    result: FloatArray = np.where(inside, cost, math.inf).min(axis=-1, initial=math.inf)
    return result


def cost_factors(
    tables: CostTables,
    positions: FloatArray,
    headings: FloatArray,
    pans: FloatArray,
    targets: IntArray,
    sensors: IntArray,
) -> FloatArray:
    """Per observer, ``exp(-(w_d c_d + w_f c_f + w_p c_p))`` at its target, ``(B, N)``.

    The distance, the angle of the target from the sensor axis and the pan
    are those the sensing kernel computes (``wrap(atan2(dy, dx) - heading -
    pan)``); a robot without a target gets 1.

    Args:
        tables: The scenario's tables (:meth:`CostTables.of`).
        positions: ``(B, N, 2)`` robot centres, m.
        headings: ``(B, N)`` headings, rad.
        pans: ``(B, N)`` pans of the active sensors, rad.
        targets: ``(B, N)`` target ids, -1 for none.
        sensors: ``(B, N)`` active sensor index of each robot within its type.
    """
    b, n = targets.shape
    robots = np.broadcast_to(np.arange(n), (b, n))
    has = targets >= 0
    index = np.where(has, targets, robots)
    team = np.arange(b)[:, None]
    delta = positions[team, index] - positions
    distance = np.hypot(delta[..., 0], delta[..., 1])
    bearing = wrap_angle(np.arctan2(delta[..., 1], delta[..., 0]) - headings)
    axis = wrap_angle(bearing - pans)
    factor = table_factors(tables, robots, sensors, distance, axis, pans)
    result: FloatArray = np.where(has, factor, 1.0)
    return result


def table_factors(
    tables: CostTables,
    robots: ArrayLike,
    sensors: ArrayLike,
    distance: ArrayLike,
    axis: ArrayLike,
    pan: ArrayLike,
) -> FloatArray:
    """``exp(-(w_d c_d + w_f c_f + w_p c_p))`` of sensor ``sensors`` of ``robots`` at the values.

    All arguments broadcast to one shape: robot ids, sensor indices within
    their types, distances (m), angles from the sensor axis (rad) and pans
    (rad). Each cost is that of the cheapest row containing the value; no
    finite row gives 0.
    """
    robots, sensors, distance, axis, pan = np.broadcast_arrays(robots, sensors, distance, axis, pan)
    total = (
        _row_cost(tables.distance, distance, robots, sensors)
        + _row_cost(tables.field_of_view, axis, robots, sensors)
        + _row_cost(tables.pan, pan, robots, sensors)
    )
    result: FloatArray = np.exp(-total)
    return result
