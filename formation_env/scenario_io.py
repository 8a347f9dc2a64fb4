"""Read and write scenario files (YAML or JSON), in the format the README documents.

Every problem is reported as a :class:`~formation_env.errors.ScenarioError`
naming the field path (``robots[2].position``) and the bad value; unknown keys
are errors, not warnings.

Example:
    >>> text = '''
    ... name: pair
    ... robot_types:
    ...   cam:
    ...     sensors:
    ...       - name: eye
    ...         distance: [{range: "[0, 1000]", cost: 0.1}]
    ...         field_of_view: [{range: "[-30, 30]", cost: 0.2}]
    ...         pan: [{range: "[0, 0]", cost: 0}]
    ... robots:
    ...   - {name: a, type: cam, position: [500, 0]}
    ...   - {name: b, type: cam, position: [0, 0]}
    ... '''
    >>> scenario_from_text(text).names
    ('a', 'b')
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from decimal import Decimal
from pathlib import Path
from typing import Any

import yaml

from formation_env.errors import ScenarioError
from formation_env.files import replaced_file
from formation_env.intervals import Interval, format_decimal, to_decimal
from formation_env.scenario import (
    ATTRIBUTES,
    LENGTH_UNITS,
    WEIGHT_KEYS,
    AttributeWeights,
    CostEntry,
    Formation,
    Robot,
    RobotType,
    Scenario,
    Sensor,
    SensorTable,
)
from formation_env.world.config import Course, Obstacle

__all__ = [
    "load_scenario",
    "resolve_scenario",
    "save_scenario",
    "scenario_from_dict",
    "scenario_from_text",
    "scenario_to_dict",
    "scenario_to_yaml",
]

_SCENARIO_KEYS = {
    "name",
    "length_unit",
    "attribute_weights",
    "robot_types",
    "robots",
    "leader",
    "objective",
    "description",
    "course",
}
_ROBOT_KEYS = {"name", "type", "position"}
_COURSE_KEYS = {"name", "waypoints", "speed", "obstacles", "tolerance", "margin"}


@contextmanager
def _within(prefix: str) -> Iterator[None]:
    """Prefix the field path of any :class:`ScenarioError` raised inside."""
    try:
        yield
    except ScenarioError as error:
        field = f"{prefix}.{error.field}" if error.field else prefix
        message = str(error).removeprefix(f"{error.field}: ") if error.field else str(error)
        raise ScenarioError(field, message) from None


def _mapping(value: Any, field: str, allowed: set[str], required: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {value!r}")
    for key in value:
        if key not in allowed:
            raise ScenarioError(
                f"{field}.{key}" if field else str(key),
                f"unknown key; expected one of {sorted(allowed)}",
            )
    for key in sorted(required):
        if key not in value:
            raise ScenarioError(f"{field}.{key}" if field else key, "this field is required")
    return value


def _list(value: Any, field: str) -> list[Any]:
    if not isinstance(value, list):
        raise ScenarioError(field, f"expected a list, got {value!r}")
    return value


def _table(value: Any, field: str, attribute: str) -> SensorTable:
    entries = []
    for i, row in enumerate(_list(value, field)):
        where = f"{field}[{i}]"
        row = _mapping(row, where, {"range", "cost"}, {"range", "cost"})
        with _within(where):
            entries.append(CostEntry(Interval.parse(row["range"], "range"), row["cost"]))
    with _within(field.rsplit(".", 1)[0]):
        return SensorTable(attribute, tuple(entries))


def _sensor(value: Any, field: str) -> Sensor:
    value = _mapping(value, field, {"name", "marker_costs", *ATTRIBUTES}, {"name", *ATTRIBUTES})
    tables = {a: _table(value[a], f"{field}.{a}", a) for a in ATTRIBUTES}
    marker_costs = value.get("marker_costs", {})
    with _within(field):
        return Sensor(value["name"], **tables, marker_costs=marker_costs)


_ROBOT_TYPE_KEYS = {"radius", "sensors", "reverse", "can_lead", "lead_cost"}


def _robot_type(value: Any, field: str) -> RobotType:
    value = _mapping(value, field, _ROBOT_TYPE_KEYS, {"sensors"})
    sensors = tuple(
        _sensor(s, f"{field}.sensors[{k}]")
        for k, s in enumerate(_list(value["sensors"], f"{field}.sensors"))
    )
    with _within(field):
        return RobotType(
            sensors,
            value.get("radius", 0),
            reverse=value.get("reverse", True),
            can_lead=value.get("can_lead", True),
            lead_cost=value.get("lead_cost", 0),
        )


def scenario_from_dict(data: Any) -> Scenario:
    """Build a :class:`Scenario` from the parsed structure of a scenario file.

    Raises:
        ScenarioError: Any field is missing, unknown, malformed or inconsistent.
    """
    data = _mapping(data, "", _SCENARIO_KEYS, {"name", "robot_types", "robots"})
    types_data = data["robot_types"]
    if not isinstance(types_data, Mapping) or not types_data:
        raise ScenarioError("robot_types", f"expected a mapping of type names, got {types_data!r}")
    robot_types = {str(n): _robot_type(t, f"robot_types.{n}") for n, t in types_data.items()}
    robots = []
    for i, robot in enumerate(_list(data["robots"], "robots")):
        where = f"robots[{i}]"
        robot = _mapping(robot, where, {*_ROBOT_KEYS, "marker"}, _ROBOT_KEYS)
        with _within(where):
            robots.append(
                Robot(robot["name"], robot["type"], robot["position"], robot.get("marker"))
            )
    weights_data = _mapping(
        data.get("attribute_weights", {}) or {}, "attribute_weights", set(WEIGHT_KEYS), set()
    )
    with _within("attribute_weights"):
        weights = AttributeWeights(**{k: v for k, v in weights_data.items()})
    formation = Formation(tuple(robots))
    unit = data.get("length_unit", "mm")
    course = _course(data["course"], LENGTH_UNITS.get(unit, 1.0)) if data.get("course") else None
    return Scenario(
        name=data["name"],
        robot_types=robot_types,
        formation=formation,
        length_unit=data.get("length_unit", "mm"),
        attribute_weights=weights,
        leader=data.get("leader"),
        objective=data.get("objective", "individual"),
        description=data.get("description", "") or "",
        course=course,
    )


def _points(value: Any, field: str, metres: float, minimum: int) -> tuple[tuple[float, float], ...]:
    points = []
    for k, point in enumerate(_list(value, field)):
        if not isinstance(point, list) or len(point) != 2:
            raise ScenarioError(f"{field}[{k}]", f"expected [x, y], got {point!r}")
        x, y = (float(to_decimal(v, f"{field}[{k}]")) * metres for v in point)
        points.append((x, y))
    if len(points) < minimum:
        raise ScenarioError(field, f"expected at least {minimum} points, got {len(points)}")
    return tuple(points)


def _course(value: Any, metres: float) -> Course:
    """A course written in the scenario's length unit (speed in that unit per second)."""
    data = _mapping(value, "course", _COURSE_KEYS, {"waypoints"})
    obstacles = []
    for k, item in enumerate(_list(data.get("obstacles", []), "course.obstacles")):
        where = f"course.obstacles[{k}]"
        item = _mapping(item, where, {"vertices", "thickness"}, {"vertices"})
        thickness = float(
            to_decimal(item.get("thickness", 20 / 1000 / metres), f"{where}.thickness")
        )
        with _within(where):
            obstacles.append(
                Obstacle(_points(item["vertices"], "vertices", metres, 2), thickness * metres)
            )
    scalars: dict[str, float] = {}
    for key in ("speed", "tolerance", "margin"):
        if key in data:
            value = to_decimal(data[key], f"course.{key}")
            if value < 0 or (value == 0 and key != "margin"):
                raise ScenarioError(f"course.{key}", f"must be positive, got {data[key]!r}")
            scalars[key] = float(value) * metres
    return Course(
        name=str(data.get("name", "scenario")),
        waypoints=_points(data["waypoints"], "course.waypoints", metres, 1),
        obstacles=tuple(obstacles),
        **scalars,
    )


def scenario_from_text(text: str) -> Scenario:
    """Parse a scenario from YAML text (JSON is valid YAML too)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(error, "problem", None) or "malformed YAML"
        raise ScenarioError("", f"not a valid YAML/JSON scenario{where}: {problem}") from None
    return scenario_from_dict(data)


def resolve_scenario(spec: str | Path) -> Scenario:
    """A scenario from a file path or a preset name (what the CLI and the env accept).

    Raises:
        ScenarioError: Neither a readable scenario file nor a known preset.
    """
    from formation_env.presets import preset

    path = Path(spec)
    if path.is_file():
        return load_scenario(path)
    text = str(spec)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or "/" in text:
        raise ScenarioError("scenario", f"no such scenario file {text!r}")
    return preset(text)


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario file (``.yaml``, ``.yml`` or ``.json``).

    Raises:
        ScenarioError: The file cannot be read or is not a valid scenario.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(
            "", f"cannot read scenario file {str(path)!r}: {error.strerror}"
        ) from None
    except UnicodeDecodeError:
        raise ScenarioError("", f"scenario file {str(path)!r} is not UTF-8 text") from None
    return scenario_from_text(text)


def _number(value: Decimal) -> int | float | str:
    """A JSON/YAML number that reads back as exactly ``value``."""
    if value.is_infinite():
        return "inf"
    if value == value.to_integral_value():
        return int(value)
    as_float = float(value)
    return as_float if Decimal(repr(as_float)) == value else format_decimal(value)


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The plain structure of ``scenario``, as written to a scenario file."""

    def table(t: SensorTable) -> list[dict[str, Any]]:
        return [{"range": str(e.range), "cost": _number(e.cost)} for e in t.entries]

    def sensor(s: Sensor) -> dict[str, Any]:
        data: dict[str, Any] = {"name": s.name, **{a: table(getattr(s, a)) for a in ATTRIBUTES}}
        if s.marker_costs:
            data["marker_costs"] = {m: _number(c) for m, c in s.marker_costs.items()}
        return data

    def robot_type(t: RobotType) -> dict[str, Any]:
        data: dict[str, Any] = {"radius": _number(t.radius)}
        if not t.reverse:
            data["reverse"] = False
        if not t.can_lead:
            data["can_lead"] = False
        if t.lead_cost:
            data["lead_cost"] = _number(t.lead_cost)
        data["sensors"] = [sensor(s) for s in t.sensors]
        return data

    def robot(r: Robot) -> dict[str, Any]:
        data = {"name": r.name, "type": r.type, "position": [_number(v) for v in r.position]}
        return data if r.marker is None else {**data, "marker": r.marker}

    data: dict[str, Any] = {"name": scenario.name}
    if scenario.description:
        data["description"] = scenario.description
    data["length_unit"] = scenario.length_unit
    weights = scenario.attribute_weights
    data["attribute_weights"] = {a: _number(getattr(weights, a)) for a in ATTRIBUTES}
    if weights.marker != 1:
        data["attribute_weights"]["marker"] = _number(weights.marker)
    data["robot_types"] = {name: robot_type(t) for name, t in scenario.robot_types.items()}
    data["robots"] = [robot(r) for r in scenario.robots]
    if scenario.leader is not None:
        data["leader"] = scenario.leader
    if scenario.objective != "individual":
        data["objective"] = scenario.objective
    if scenario.course is not None:
        data["course"] = _course_to_dict(scenario.course, LENGTH_UNITS[scenario.length_unit])
    return data


def _course_to_dict(course: Course, metres: float) -> dict[str, Any]:
    def length(value: float) -> float:
        return float(repr(round(value / metres, 9)))

    return {
        "name": course.name,
        "waypoints": [[length(x), length(y)] for x, y in course.waypoints],
        "speed": length(course.speed),
        "obstacles": [
            {
                "vertices": [[length(x), length(y)] for x, y in o.vertices],
                "thickness": length(o.thickness),
            }
            for o in course.obstacles
        ],
        "tolerance": length(course.tolerance),
        "margin": length(course.margin),
    }


class _FlowListDumper(yaml.SafeDumper):
    """Writes short lists (positions) and table rows inline, as the format's example does."""


def _represent_list(dumper: yaml.SafeDumper, value: list[Any]) -> yaml.Node:
    flow = len(value) <= 2 and all(isinstance(v, int | float) for v in value)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)


def _represent_dict(dumper: yaml.SafeDumper, value: dict[str, Any]) -> yaml.Node:
    flow = set(value) in ({"range", "cost"}, _ROBOT_KEYS, {*_ROBOT_KEYS, "marker"})
    return dumper.represent_mapping("tag:yaml.org,2002:map", value.items(), flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)
_FlowListDumper.add_representer(dict, _represent_dict)


def scenario_to_yaml(scenario: Scenario) -> str:
    """The YAML text of ``scenario`` (what ``formation-env show`` prints)."""
    return yaml.dump(scenario_to_dict(scenario), Dumper=_FlowListDumper, sort_keys=False, width=100)


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` to ``path``: JSON for ``.json``, YAML otherwise.

    The file is written to a temporary name first and renamed, so a failure
    never leaves half a file behind.
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        text = json.dumps(scenario_to_dict(scenario), indent=2) + "\n"
    else:
        text = scenario_to_yaml(scenario)
    with replaced_file(path) as temp:
        temp.write_text(text, encoding="utf-8")
