"""Exact geometry of a formation and compiled sensor coverage options.

Positions, distance bounds and radii are exact decimals; they are scaled by a
common power of ten into integers so that squared distances, dot and cross
products are exact. Bearings are binary floats in degrees, computed from the
exact integer offsets and snapped to the exact value for the eight directions
that are multiples of 45°. That makes every angle comparison exact: by Niven's
theorem a point with rational offsets lies exactly on a ray at a rational
number of degrees only when the angle is a multiple of 45°, and those rays are
the snapped ones; any other bound is never hit exactly, so a float comparison
decides it correctly.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.intervals import Interval, decimal_places
from formation_env.scenario import WEIGHT_KEYS, AttributeWeights, RobotType, Scenario

__all__ = [
    "FormationGeometry",
    "SensorOptions",
    "arc_pieces",
    "bearings",
    "compile_options",
    "compile_scenario",
    "cost_places",
]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

_INT64_SAFE = 2**62


@dataclass(frozen=True)
class FormationGeometry:
    """Integer-scaled coordinates of a formation.

    Attributes:
        coords: ``(N, 2)`` exact coordinates times ``10**places`` (int64, or
            Python ints in an object array when int64 could overflow).
        places: The power of ten of the scaling.
        radii: Body radii times ``10**places``, same dtype as ``coords``.
        positions: ``(N, 2)`` float64 coordinates in the scenario's unit.
    """

    coords: npt.NDArray[np.int64] | npt.NDArray[np.object_]
    places: int
    radii: npt.NDArray[np.int64] | npt.NDArray[np.object_]
    positions: FloatArray

    @classmethod
    def of(cls, scenario: Scenario) -> FormationGeometry:
        """Scale the positions and radii of ``scenario`` (and its distance bounds) exactly."""
        robots = scenario.robots
        values = [v for r in robots for v in r.position]
        radii = [scenario.robot_types[r.type].radius for r in robots]
        # Each decimal is n / d with d = 2**a 5**b; scale all by the least 10**p that d divides.
        ratios = [v.as_integer_ratio() for v in values]
        places = compile_scenario(scenario).length_places
        common = math.lcm(*(d for _, d in ratios))
        while (10**places) % common:
            places += 1
        factor = 10**places
        scaled = [n * (factor // d) for n, d in ratios]
        scaled_radii = [int(r.scaleb(places)) for r in radii]
        largest = max(max(map(abs, scaled)), max(scaled_radii))
        # Differences of two coordinates, squared and summed, must fit in int64.
        dtype: type = np.int64 if 4 * largest < 2**31 else object
        coords: npt.NDArray[Any] = np.array(scaled, dtype=dtype).reshape(-1, 2)
        if dtype is object:
            positions = np.array([float(v) for v in values], dtype=np.float64).reshape(-1, 2)
        else:  # correctly rounded, as float(Decimal) is
            positions = (
                coords / float(factor) if places <= 22 else coords.astype(np.float64) / factor
            )
        return cls(
            coords=coords,
            places=places,
            radii=np.array(scaled_radii, dtype=dtype),
            positions=positions,
        )


def _distance_bounds(scenario: Scenario) -> list[Decimal]:
    bounds = []
    for name in {r.type for r in scenario.robots}:
        for sensor in scenario.robot_types[name].sensors:
            for entry in sensor.distance.usable:
                bounds += [b for b in (entry.range.lo, entry.range.hi) if b.is_finite()]
    return bounds


def bearings(dx: npt.NDArray[Any], dy: npt.NDArray[Any]) -> FloatArray:
    """Bearing ``atan2(dy, dx)`` in degrees, in (-180, 180], exact on multiples of 45°.

    Args:
        dx: Exact integer x offsets.
        dy: Exact integer y offsets (not both zero).
    """
    theta = np.degrees(np.arctan2(dy.astype(np.float64), dx.astype(np.float64)))
    special = np.flatnonzero((dx == 0) | (dy == 0) | (np.abs(dx) == np.abs(dy)))
    if len(special):
        sx = np.sign(dx[special]).astype(np.int64) + 1
        sy = np.sign(dy[special]).astype(np.int64) + 1
        theta[special] = _EXACT_BEARINGS[sx, sy]
    return theta


# Exact bearings of the eight directions, indexed by (sign(dx) + 1, sign(dy) + 1).
_EXACT_BEARINGS = np.array([[-135.0, 180.0, 135.0], [-90.0, np.nan, 90.0], [-45.0, 0.0, 45.0]])


def arc_pieces(arc: Interval) -> tuple[float, float, float, float]:
    """An angle interval (degrees, read modulo 360) as two closed float pieces of (-180, 180].

    Bearings lie in (-180, 180]; the arc is shifted exactly (in decimals) so
    that it starts there, and split at 180 when it wraps. Open ends become the
    next float inwards, so membership is ``a1 <= theta <= b1 or a2 <= theta <= b2``
    with no arithmetic on the bearing: a bearing that equals a bound is decided
    exactly.

    Example:
        >>> arc_pieces(Interval.parse("[160, 195]", "pan"))
        (160.0, 180.0, -inf, -165.0)
    """
    lo, hi = arc.lo, arc.hi
    width = hi - lo
    if width > 360 or (width == 360 and (arc.lo_closed or arc.hi_closed)):
        return (-math.inf, math.inf, math.inf, -math.inf)
    shift = 360 * math.ceil((lo - 180) / 360)
    lo, hi = lo - shift, hi - shift
    if width == 360:  # open at both ends: everything but the one direction lo
        return (-math.inf, _at_most(lo, True), _at_least(lo, True), math.inf)
    a1 = _at_least(lo, not arc.lo_closed)
    if hi <= 180:
        return (a1, _at_most(hi, not arc.hi_closed), math.inf, -math.inf)
    return (a1, 180.0, -math.inf, _at_most(hi - 360, not arc.hi_closed))


def _at_least(bound: Decimal, strict: bool) -> float:
    """The least float ``x`` with ``x >= bound`` (``x > bound`` when ``strict``)."""
    x = float(bound)
    if Decimal(x) < bound or (strict and Decimal(x) == bound):
        x = math.nextafter(x, math.inf)
    return x


def _at_most(bound: Decimal, strict: bool) -> float:
    """The greatest float ``x`` with ``x <= bound`` (``x < bound`` when ``strict``)."""
    x = float(bound)
    if Decimal(x) > bound or (strict and Decimal(x) == bound):
        x = math.nextafter(x, -math.inf)
    return x


@dataclass(frozen=True)
class SensorOptions:
    """Every coverage option of one robot type, flattened for vectorised tests.

    One row per choice of distance entry D, field-of-view entry F and pan entry P
    of one sensor (thesis Section 3.1): ``d in D`` and ``theta in P + F (mod 360)``.

    Attributes:
        sensor: Index of the sensor in the type's list, for each option (sorted).
        cost: Option cost ``sum_i w_i cost(i)`` as integers in units of ``1 / scale``.
        distance: The distance interval of each option.
        arcs: ``(O, 4)`` float pieces ``a1, b1, a2, b2`` of each option's ``P + F``
            arc (see :func:`arc_pieces`).
        num_sensors: Number of sensors of the type.
        present: The sensors that have at least one option.
        starts: Index of each present sensor's first option.
    """

    sensor: IntArray
    cost: npt.NDArray[Any]
    distance: tuple[Interval, ...]
    arcs: FloatArray
    num_sensors: int
    present: IntArray = field(init=False, repr=False, compare=False)
    starts: IntArray = field(init=False, repr=False, compare=False)
    _squared: dict[int, tuple[npt.NDArray[Any], npt.NDArray[Any]]] = field(
        default_factory=dict, compare=False, repr=False
    )

    def __post_init__(self) -> None:
        present, starts = np.unique(self.sensor, return_index=True)
        object.__setattr__(self, "present", present.astype(np.int64))
        object.__setattr__(self, "starts", starts)

    @property
    def max_reach(self) -> Decimal:
        """The largest distance any option covers (may be infinite)."""
        return max((d.hi for d in self.distance), default=Decimal(0))

    def squared_bounds(self, places: int, exact: bool) -> tuple[npt.NDArray[Any], npt.NDArray[Any]]:
        """Integer bounds on the squared scaled distance: ``lo2 <= d2 <= hi2``.

        Lengths are scaled by ``10**places``; open ends move by one, since
        squared scaled distances are integers. With ``exact`` false the bounds
        are int64, capped beyond any distance that int64 coordinates reach.
        """
        cached = self._squared.get(places * 2 + exact)
        if cached is None:
            factor = Decimal(10) ** places
            lo = [int((d.lo * factor) ** 2) + (not d.lo_closed) for d in self.distance]
            hi = [
                _BEYOND if not d.hi.is_finite() else int((d.hi * factor) ** 2) - (not d.hi_closed)
                for d in self.distance
            ]
            if exact:
                cached = (np.array(lo, dtype=object), np.array(hi, dtype=object))
            else:
                cached = (
                    np.array([min(v, _CAP) for v in lo], dtype=np.int64),
                    np.array([min(v, _CAP) for v in hi], dtype=np.int64),
                )
            self._squared[places * 2 + exact] = cached
        return cached


_CAP = 2**62
_BEYOND = 4**300


def cost_places(scenario: Scenario) -> int:
    """Decimal places of the exact weights: those of the costs plus those of the ``w_i``.

    Marker costs count among the costs and the marker weight among the ``w_i``.
    """
    costs = [
        e.cost
        for name in {r.type for r in scenario.robots}
        for s in scenario.robot_types[name].sensors
        for table in (s.distance, s.field_of_view, s.pan)
        for e in table.usable
    ]
    costs += [
        c
        for name in {r.type for r in scenario.robots}
        for s in scenario.robot_types[name].sensors
        for c in s.marker_costs.values()
        if c.is_finite()
    ]
    weights = scenario.attribute_weights
    w_places = max(decimal_places(getattr(weights, a)) for a in WEIGHT_KEYS)
    return max((decimal_places(c) for c in costs), default=0) + w_places


@dataclass(frozen=True)
class CompiledScenario:
    """What depends on a scenario's robot types and weights only, computed once per scenario.

    Attributes:
        cost_places: Decimal places of the exact edge weights.
        length_places: Decimal places of the distance bounds and radii.
        options: Coverage options per robot type name.
    """

    cost_places: int
    length_places: int
    options: dict[str, SensorOptions]


_COMPILED: dict[int, CompiledScenario] = {}


def compile_scenario(scenario: Scenario) -> CompiledScenario:
    """Compile the robot types of ``scenario`` (cached for the life of the object)."""
    key = id(scenario)
    compiled = _COMPILED.get(key)
    if compiled is None:
        places = cost_places(scenario)
        used = {r.type for r in scenario.robots}
        lengths = [*_distance_bounds(scenario), *(scenario.robot_types[t].radius for t in used)]
        compiled = CompiledScenario(
            cost_places=places,
            length_places=max((decimal_places(v) for v in lengths), default=0),
            options={
                t: compile_options(scenario.robot_types[t], scenario.attribute_weights, places)
                for t in used
            },
        )
        _COMPILED[key] = compiled
        weakref.finalize(scenario, _COMPILED.pop, key, None)
    return compiled


def compile_options(robot_type: RobotType, weights: AttributeWeights, places: int) -> SensorOptions:
    """Flatten the coverage options of ``robot_type`` with costs in units of ``10**-places``."""
    factor = Decimal(10) ** places
    rows: list[tuple[int, Decimal, Interval, Interval]] = []
    for k, sensor in enumerate(robot_type.sensors):
        for d in sensor.distance.usable:
            for f in sensor.field_of_view.usable:
                for p in sensor.pan.usable:
                    cost = (
                        weights.distance * d.cost
                        + weights.field_of_view * f.cost
                        + weights.pan * p.cost
                    )
                    rows.append((k, cost, d.range, p.range + f.range))
    costs = [int(cost * factor) for _, cost, _, _ in rows]
    dtype: type = np.int64 if max(costs, default=0) < _INT64_SAFE // 2**20 else object
    return SensorOptions(
        sensor=np.array([k for k, _, _, _ in rows], dtype=np.int64),
        cost=np.array(costs, dtype=dtype),
        distance=tuple(d for _, _, d, _ in rows),
        arcs=np.array([arc_pieces(a) for _, _, _, a in rows], dtype=np.float64).reshape(-1, 4),
        num_sensors=len(robot_type.sensors),
    )
