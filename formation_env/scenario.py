"""Scenario description: robot types with their sensor tables, robots, formation.

The classes here are typed, frozen and validated when built; they follow
the scenario format (README) to the letter. Lengths are in the scenario's
``length_unit`` (``mm`` in every thesis preset), angles in degrees, and every
number is an exact :class:`~decimal.Decimal`. Reading and writing files lives in
:mod:`formation_env.scenario_io`.

Example:
    >>> from formation_env.scenario import Robot
    >>> Robot("Shayke", "aibo", (0, 0.5)).position
    (Decimal('0'), Decimal('0.5'))
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Mapping
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any, Literal

from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping
from formation_env.intervals import Interval, parse_cost, to_decimal
from formation_env.world.config import Course

__all__ = [
    "ATTRIBUTES",
    "LENGTH_UNITS",
    "WEIGHT_KEYS",
    "AttributeWeights",
    "CostEntry",
    "Formation",
    "Robot",
    "RobotType",
    "Scenario",
    "Sensor",
    "SensorTable",
]

ATTRIBUTES = ("distance", "field_of_view", "pan")
"""The three cost attributes of a sensor table, in the order of the format."""

WEIGHT_KEYS = (*ATTRIBUTES, "marker")
"""The keys of ``attribute_weights``: the three table attributes and the marker costs."""

LENGTH_UNITS: Mapping[str, float] = FrozenMapping({"mm": 1e-3, "cm": 1e-2, "m": 1.0})
"""Length units a scenario may use, with their size in metres."""

Objective = Literal["individual", "social"]


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class CostEntry:
    """One row of a sensor table: a range of values and the cost of using it.

    Attributes:
        range: The range, in the scenario's length unit for distance and in
            degrees for field of view and pan.
        cost: Non-negative exact cost, or infinity (as if the row were absent).
    """

    range: Interval
    cost: Decimal

    def __post_init__(self) -> None:
        value: object = self.range
        if isinstance(value, str):
            value = Interval.parse(value, "range")
            _set(self, "range", value)
        if not isinstance(value, Interval):
            raise ScenarioError("range", f"expected an interval, got {value!r}")
        _set(self, "cost", parse_cost(self.cost, "cost"))


@dataclass(frozen=True)
class SensorTable:
    """The rows of one attribute (distance, field of view or pan) of a sensor.

    Attributes:
        attribute: ``distance``, ``field_of_view`` or ``pan``.
        entries: The rows, in file order.
    """

    attribute: str
    entries: tuple[CostEntry, ...]

    def __post_init__(self) -> None:
        if self.attribute not in ATTRIBUTES:
            raise ScenarioError("attribute", f"must be one of {ATTRIBUTES}, got {self.attribute!r}")
        _set(self, "entries", tuple(self.entries))
        for i, entry in enumerate(self.entries):
            where = f"{self.attribute}[{i}].range"
            if self.attribute == "distance" and entry.range.lo < 0:
                raise ScenarioError(where, f"a distance cannot be negative, got {entry.range}")
            if self.attribute != "distance" and not entry.range.is_finite:
                raise ScenarioError(where, f"an angle range must be finite, got {entry.range}")

    @property
    def usable(self) -> tuple[CostEntry, ...]:
        """The rows with a finite cost."""
        return tuple(e for e in self.entries if e.cost.is_finite())


@dataclass(frozen=True)
class Sensor:
    """A monitoring sensor (for instance a camera with a range finder on a pan head).

    Attributes:
        name: Name, unique within the robot type.
        distance: Distance table, in the scenario's length unit.
        field_of_view: Field-of-view table, degrees from the sensor's axis.
        pan: Pan table, degrees of the sensor's axis from the robot's heading.
        marker_costs: Extra cost of monitoring a robot by its marker colour:
            each edge of this sensor to a robot carrying marker ``m`` weighs
            ``attribute_weights.marker * marker_costs[m]`` more; infinity
            removes those edges. Markers not listed cost nothing.
    """

    name: str
    distance: SensorTable
    field_of_view: SensorTable
    pan: SensorTable
    marker_costs: Mapping[str, Decimal] = field(default_factory=lambda: FrozenMapping({}))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError("name", f"expected a non-empty string, got {self.name!r}")
        for attribute in ATTRIBUTES:
            table = getattr(self, attribute)
            if not isinstance(table, SensorTable):
                _set(self, attribute, SensorTable(attribute, tuple(table)))
        costs = self.marker_costs
        if not isinstance(costs, Mapping):
            raise ScenarioError("marker_costs", f"expected a mapping of markers, got {costs!r}")
        checked = {}
        for marker, cost in costs.items():
            if not isinstance(marker, str) or not marker:
                raise ScenarioError(
                    f"marker_costs.{marker}", f"a marker is a non-empty name, got {marker!r}"
                )
            checked[marker] = parse_cost(cost, f"marker_costs.{marker}")
        _set(self, "marker_costs", FrozenMapping(checked))


@dataclass(frozen=True)
class RobotType:
    """A kind of robot: its body radius, its sensors, how it may move and lead.

    Attributes:
        radius: Body radius in the scenario's length unit; also the radius
            within which the body occludes a sight line (0: only exactly on it).
        sensors: The sensors; a sensor's position in this tuple breaks the last tie.
        reverse: Whether it can drive backwards. When false it cannot follow a
            robot behind it: it has no edge to a robot at a bearing beyond
            ±90 degrees (exactly ±90 is kept).
        can_lead: Whether it may lead; leader selection skips it when false.
        lead_cost: Exact cost (any finite decimal; a negative one favours the
            type) added to its sum of path costs (or of edge weights, socially)
            when it is compared as a candidate leader; never part of a control
            graph's total cost.
    """

    sensors: tuple[Sensor, ...]
    radius: Decimal = Decimal(0)
    reverse: bool = True
    can_lead: bool = True
    lead_cost: Decimal = Decimal(0)

    def __post_init__(self) -> None:
        _set(self, "sensors", tuple(self.sensors))
        radius = to_decimal(self.radius, "radius")
        if radius < 0:
            raise ScenarioError("radius", f"must be non-negative, got {self.radius!r}")
        _set(self, "radius", radius)
        for flag in ("reverse", "can_lead"):
            if not isinstance(getattr(self, flag), bool):
                raise ScenarioError(flag, f"expected true or false, got {getattr(self, flag)!r}")
        _set(self, "lead_cost", to_decimal(self.lead_cost, "lead_cost"))
        names = [s.name for s in self.sensors]
        for k, name in enumerate(names):
            if name in names[:k]:
                raise ScenarioError(f"sensors[{k}].name", f"duplicate sensor name {name!r}")


@dataclass(frozen=True)
class Robot:
    """A robot in the formation.

    Attributes:
        name: Unique name; the robot's id is its position in the robot list.
        type: Name of its robot type.
        position: ``(x, y)`` in the scenario's length unit; x points in the
            direction of movement and y to the left (ROS REP 103).
        marker: Its marker colour (any name), or ``None``; sensors may price
            monitoring it by colour (:attr:`Sensor.marker_costs`).
    """

    name: str
    type: str
    position: tuple[Decimal, Decimal]
    marker: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError("name", f"expected a non-empty string, got {self.name!r}")
        if not isinstance(self.type, str) or not self.type:
            raise ScenarioError("type", f"expected a robot type name, got {self.type!r}")
        position = self.position
        if (
            isinstance(position, str | bytes)
            or not hasattr(position, "__len__")
            or len(position) != 2
        ):
            raise ScenarioError("position", f"expected [x, y], got {position!r}")
        try:
            _set(self, "position", tuple(to_decimal(v, "position") for v in position))
        except ScenarioError:
            raise ScenarioError(
                "position", f"expected two finite numbers, got {list(position)!r}"
            ) from None
        if self.marker is not None and (not isinstance(self.marker, str) or not self.marker):
            raise ScenarioError("marker", f"expected a marker name, got {self.marker!r}")


@dataclass(frozen=True)
class AttributeWeights:
    """The ``w_i`` of ``weight(e) = sum_i w_i * cost(i)`` (thesis Section 3.1).

    ``marker`` weighs the marker cost of the edge's target
    (:attr:`Sensor.marker_costs`), an extension of the thesis's future work.
    """

    distance: Decimal = Decimal(1)
    field_of_view: Decimal = Decimal(1)
    pan: Decimal = Decimal(1)
    marker: Decimal = Decimal(1)

    def __post_init__(self) -> None:
        for attribute in WEIGHT_KEYS:
            value = to_decimal(getattr(self, attribute), attribute)
            if value < 0:
                raise ScenarioError(attribute, f"must be non-negative, got {value}")
            _set(self, attribute, value)


@dataclass(frozen=True)
class Formation:
    """Robots at their places; the list order gives each robot's id 0, 1, 2, ..."""

    robots: tuple[Robot, ...]

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        _set(self, "robots", robots)
        if not robots:
            raise ScenarioError("robots", "a formation needs at least one robot")
        seen_names: dict[str, int] = {}
        seen_places: dict[tuple[Decimal, Decimal], int] = {}
        for i, robot in enumerate(robots):
            if robot.name in seen_names:
                raise ScenarioError(
                    f"robots[{i}].name",
                    f"{robot.name!r} is already the name of robots[{seen_names[robot.name]}]",
                )
            if robot.position in seen_places:
                other = robots[seen_places[robot.position]].name
                raise ScenarioError(
                    f"robots[{i}].position",
                    f"{robot.name} is at {[float(v) for v in robot.position]}, "
                    f"where {other} already is",
                )
            seen_names[robot.name] = i
            seen_places[robot.position] = i

    @property
    def names(self) -> tuple[str, ...]:
        """Robot names in id order."""
        return tuple(r.name for r in self.robots)

    def index(self, name: str, field: str = "robot") -> int:
        """Return the id of the robot called ``name``.

        Raises:
            ScenarioError: No robot has that name.
        """
        for i, robot in enumerate(self.robots):
            if robot.name == name:
                return i
        raise ScenarioError(field, f"no robot is called {name!r}; robots are {list(self.names)}")


@dataclass(frozen=True)
class Scenario:
    """A complete scenario: what the monitoring multi-graph is built from.

    Attributes:
        name: Scenario name.
        robot_types: Robot types by name.
        formation: The robots and their places.
        length_unit: ``mm``, ``cm`` or ``m``; positions, distances and radii use it.
        attribute_weights: Weights of the cost attributes (default 1 each).
        leader: Name of the leader, or ``None`` to select it (thesis Algorithm 5).
        objective: ``individual`` (thesis Algorithm 3) or ``social``
            (minimum-cost arborescence), the default objective of the scenario.
        description: Free text, for presets: where the geometry comes from.
        course: The leader's course (in metres, converted from the file's
            length unit), or ``None``: the env then takes its ``course`` argument.
    """

    name: str
    robot_types: Mapping[str, RobotType]
    formation: Formation
    length_unit: str = "mm"
    attribute_weights: AttributeWeights = field(default_factory=AttributeWeights)
    leader: str | None = None
    objective: Objective = "individual"
    description: str = ""
    course: Course | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError("name", f"expected a non-empty string, got {self.name!r}")
        if self.length_unit not in LENGTH_UNITS:
            raise ScenarioError(
                "length_unit", f"must be one of {list(LENGTH_UNITS)}, got {self.length_unit!r}"
            )
        if self.objective not in ("individual", "social"):
            raise ScenarioError(
                "objective", f"must be 'individual' or 'social', got {self.objective!r}"
            )
        _set(self, "robot_types", FrozenMapping(dict(self.robot_types)))
        formation: Any = self.formation
        if not isinstance(formation, Formation):
            _set(self, "formation", Formation(tuple(formation)))
        for i, robot in enumerate(self.formation.robots):
            if robot.type not in self.robot_types:
                raise ScenarioError(
                    f"robots[{i}].type",
                    f"unknown robot type {robot.type!r}; "
                    f"known types are {sorted(self.robot_types)}",
                )
        able = [r.name for r in self.formation.robots if self.robot_types[r.type].can_lead]
        if not able:
            raise ScenarioError(
                "leader", "no robot can lead: the type of every robot says can_lead: false"
            )
        if self.leader is not None:
            lead = self.formation.robots[self.formation.index(self.leader, "leader")]
            if self.leader not in able:
                raise ScenarioError(
                    "leader",
                    f"{self.leader!r} cannot lead: its robot type {lead.type!r} says "
                    f"can_lead: false",
                )

    @property
    def robots(self) -> tuple[Robot, ...]:
        """The robots in id order."""
        return self.formation.robots

    @property
    def names(self) -> tuple[str, ...]:
        """Robot names in id order."""
        return self.formation.names

    def robot_type(self, robot: int | str) -> RobotType:
        """Return the type of a robot given by id or name.

        Raises:
            ScenarioError: No such robot (field ``robot``).
        """
        if isinstance(robot, str):
            index = self.formation.index(robot)
        elif isinstance(robot, bool) or not hasattr(robot, "__index__") or robot < 0:
            raise ScenarioError("robot", f"expected a robot id or name, got {robot!r}")
        elif robot >= len(self.robots):
            raise ScenarioError(
                "robot", f"robot id {robot} is out of range 0..{len(self.robots) - 1}"
            )
        else:
            index = operator.index(robot)
        return self.robot_types[self.formation.robots[index].type]

    def __hash__(self) -> int:
        return hash((self.name, self.formation, self.leader, tuple(self.robot_types)))

    def with_changes(self, **changes: Any) -> Scenario:
        """Return a copy with some fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)
