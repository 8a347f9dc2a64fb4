"""Options of ``formation_v0``, validated once when the env is built.

Every keyword argument of :func:`formation_env.parallel_env` besides
``scenario``, ``course``, ``render_mode`` and ``max_cycles`` is one of the
fields of :class:`EnvOptions`; an unknown keyword is an error naming it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from formation_env.envs.camera import CAMERA_MODES
from formation_env.envs.labels import LABEL_MODES
from formation_env.errors import ScenarioError
from formation_env.scenario import Scenario
from formation_env.world.config import (
    ChannelConfig,
    Course,
    DetectionModel,
    Dynamics,
    Fault,
    RandomFaults,
)

__all__ = ["MARKER_PALETTE", "EnvOptions", "resolve_options", "robot_marker", "team_markers"]

MARKER_PALETTE: tuple[tuple[str, float], ...] = (
    ("orange", 1.0),
    ("pink", 0.88),
    ("yellow", 0.96),
    ("sky blue", 0.8),
    ("green", 0.9),
    ("violet", 0.84),
)
"""Marker colours given to robots in id order, with how well each is detected
(a factor of the detection probability): the AIBOs' colour stickers were not
equally easy to see (thesis Chapter 6)."""


def robot_marker(scenario: Scenario, robot: int) -> str:
    """The marker colour robot id ``robot`` of ``scenario`` carries.

    Its scenario ``marker`` when it has one; a robot without one carries the
    colour :data:`MARKER_PALETTE` gives its id.

    Example:
        >>> from formation_env.presets import preset
        >>> robot_marker(preset("aibo-diamond"), 1)
        'pink'
    """
    marker = scenario.robots[robot].marker
    return marker if marker is not None else MARKER_PALETTE[robot % len(MARKER_PALETTE)][0]


def team_markers(scenario: Scenario) -> tuple[str, ...]:
    """The marker colour of every robot of ``scenario``, in id order (:func:`robot_marker`)."""
    return tuple(robot_marker(scenario, i) for i in range(len(scenario.robots)))


@dataclass(frozen=True)
class EnvOptions:
    """Everything that configures an episode besides the seed.

    Attributes:
        scenario: The scenario (resolved from a preset name or file).
        course: The leader's course.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        max_cycles: Steps before truncation.
        dt: Seconds per step (one camera frame).
        dynamics: Per robot id, its unicycle limits (whether it can reverse
            comes from the scenario instead: :attr:`can_reverse`).
        detection: The detection model (default: falls off past 0.6 m, and
            marker visibility from :data:`MARKER_PALETTE`).
        faults: Scheduled faults.
        random_faults: Faults striking at random rates, or ``None``.
        channel: Latency and loss of the broadcast channel.
        leader_agent: Whether the leader is driven by its actions instead of
            the built-in path follower.
        little_loss: Consecutive lost frames that are normal (thesis Section 5.1: 4).
        big_loss: Consecutive lost frames that declare the target lost (11).
        distance_tolerance: Formation kept in distance within this, m (0.15).
        angle_tolerance: Formation kept in angle within this, rad (10 degrees).
        render_width: Frame width in pixels (a multiple of 16).
        render_height: Frame height in pixels (a multiple of 16).
        trail_length: Past positions kept for drawing trails.
        render_labels: Which robots are named in rendered frames: ``all``
            (every robot, where its name fits without covering another name
            or a body), ``key`` (the leader and robots that lost their target
            or have a fault) or ``none``.
        render_camera: What frames show: ``follow`` (the team, zoomed in to
            fill most of the frame, eased from frame to frame, with a
            mini-map of the whole arena) or ``arena`` (the whole arena at a
            fixed scale).
    """

    scenario: Scenario
    course: Course
    render_mode: str | None
    max_cycles: int
    dt: float = 0.1
    dynamics: tuple[Dynamics, ...] = ()
    detection: DetectionModel = field(default_factory=DetectionModel)
    faults: tuple[Fault, ...] = ()
    random_faults: RandomFaults | None = None
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    leader_agent: bool = False
    little_loss: int = 4
    big_loss: int = 11
    distance_tolerance: float = 0.15
    angle_tolerance: float = math.radians(10.0)
    render_width: int = 640
    render_height: int = 480
    trail_length: int = 60
    render_labels: str = "all"
    render_camera: str = "follow"

    def __repr__(self) -> str:
        """Every field, the scenario and the course by name (they are long)."""
        shown = [f"scenario={self.scenario.name!r}", f"course={self.course.name!r}"]
        shown += [
            f"{f.name}={getattr(self, f.name)!r}"
            for f in dataclasses.fields(self)
            if f.name not in ("scenario", "course")
        ]
        return f"EnvOptions({', '.join(shown)})"

    @property
    def can_reverse(self) -> tuple[bool, ...]:
        """Per robot id, whether it can drive backwards: its robot type's ``reverse``.

        A fact of the scenario, not of :attr:`dynamics`, so that no option can
        contradict it; the world and the scripted controller both read it here.
        """
        types = self.scenario.robot_types
        return tuple(types[r.type].reverse for r in self.scenario.robots)

    @property
    def segments(self) -> npt.NDArray[np.float64]:
        """Obstacle boundaries as ``(S, 2, 2)`` segments, m (they block sight lines)."""
        edges = [edge for o in self.course.obstacles for edge in o.edges]
        return np.array(edges, dtype=np.float64).reshape(-1, 2, 2)


_SETTABLE = {f.name for f in dataclasses.fields(EnvOptions)} - {
    "scenario",
    "course",
    "render_mode",
    "max_cycles",
}


def _scenario(spec: Any) -> Scenario:
    if isinstance(spec, Scenario):
        return spec
    if isinstance(spec, str | Path):
        from formation_env.scenario_io import resolve_scenario

        return resolve_scenario(spec)
    raise ScenarioError("scenario", f"expected a preset name, a file or a Scenario, got {spec!r}")


_TOUCHING = 1e-4
"""Relative slack below the radii sum that still counts as touching: positions are
often written rounded (to 0.01 mm in the presets), which moves centres by that much."""


def _check_bodies_apart(scenario: Scenario) -> None:
    """Reject a formation whose robot bodies overlap: the world cannot place it.

    Two bodies overlap when their centres are closer than the sum of their
    radii; touching (exactly the sum apart, within a relative 1e-4 for
    positions written as rounded decimals) is fine. The physics would push
    overlapping bodies apart at the first step, so the team would never hold
    the formation its control graph was computed for. The graph algorithms
    themselves accept such a scenario (a radius is also an occlusion radius,
    which may be drawn wider than the body), so the check belongs to the world.

    Raises:
        ScenarioError: At ``robots[j].position`` of the later robot of the
            first overlapping pair, with both names, the distance and the
            radii sum in the scenario's length unit.
    """
    robots = scenario.robots
    places = [(float(r.position[0]), float(r.position[1])) for r in robots]
    radii = [float(scenario.robot_types[r.type].radius) for r in robots]
    unit = scenario.length_unit
    for j in range(1, len(robots)):
        for i in range(j):
            reach = radii[i] + radii[j]
            apart = math.dist(places[i], places[j])
            if apart < reach * (1.0 - _TOUCHING):
                raise ScenarioError(
                    f"robots[{j}].position",
                    f"{robots[j].name}'s body overlaps {robots[i].name}'s (robots[{i}]): "
                    f"their centres are {apart:g} {unit} apart, less than the sum of "
                    f"their radii {reach:g} {unit}; the world cannot place them",
                )


def _course(spec: Any, scenario: Scenario) -> Course:
    from formation_env.world.courses import course

    if spec is None:
        return scenario.course if scenario.course is not None else course("straight-6m")
    if isinstance(spec, Course | str):
        return course(spec)
    if isinstance(spec, Mapping):
        return _build(Course, spec, "course")
    raise ScenarioError("course", f"expected a course name, a Course or a mapping, got {spec!r}")


T = TypeVar("T")


def _int(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ScenarioError(name, f"expected a whole number >= {low}, got {value!r}")
    return int(value)


def _float(name: str, value: Any) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ScenarioError(name, f"expected a positive finite number, got {value!r}")
    return float(value)


def _dynamics(scenario: Scenario, spec: Any) -> tuple[Dynamics, ...]:
    types = [r.type for r in scenario.robots]
    if spec is None:
        return tuple(Dynamics() for _ in types)
    if isinstance(spec, Dynamics):
        return tuple(spec for _ in types)
    if isinstance(spec, Mapping):
        for name, value in spec.items():
            if name not in scenario.robot_types:
                raise ScenarioError("dynamics", f"unknown robot type {name!r}")
            if not isinstance(value, Dynamics):
                raise ScenarioError(f"dynamics[{name!r}]", f"expected a Dynamics, got {value!r}")
        return tuple(spec.get(t, Dynamics()) for t in types)
    raise ScenarioError("dynamics", f"expected a Dynamics or a mapping of type names, got {spec!r}")


def _detection(scenario: Scenario, spec: Any) -> DetectionModel:
    colours = team_markers(scenario)
    if spec is None:
        palette = dict(MARKER_PALETTE)
        return DetectionModel(marker_visibility={c: palette[c] for c in colours if c in palette})
    if not isinstance(spec, DetectionModel):
        raise ScenarioError("detection", f"expected a DetectionModel, got {spec!r}")
    for colour in spec.marker_visibility:
        if colour not in colours:
            raise ScenarioError(
                "detection.marker_visibility",
                f"no robot carries a {colour!r} marker; colours are {sorted(set(colours))}",
            )
    return spec


def _faults(scenario: Scenario, spec: Any) -> tuple[Fault, ...]:
    if isinstance(spec, Fault):
        spec = [spec]
    if not isinstance(spec, Sequence) or isinstance(spec, str):
        raise ScenarioError("faults", f"expected a list of Fault, got {spec!r}")
    result = []
    for k, fault in enumerate(spec):
        if isinstance(fault, Mapping):
            fault = _build(Fault, fault, f"faults[{k}]")
        if not isinstance(fault, Fault):
            raise ScenarioError(f"faults[{k}]", f"expected a Fault, got {fault!r}")
        scenario.formation.index(fault.robot, f"faults[{k}].robot")
        colours = team_markers(scenario)
        if fault.colour is not None and fault.colour not in colours:
            raise ScenarioError(
                f"faults[{k}].colour",
                f"no robot carries a {fault.colour!r} marker; colours are {sorted(set(colours))}",
            )
        result.append(fault)
    return tuple(result)


def _build(kind: type[T], spec: Mapping[str, Any], field: str) -> T:
    """``kind(**spec)``, with an unknown or missing key, or a bad value, reported at ``field``.

    The classes name their own fields generically (``fault.kind``); the error
    is re-raised with the option's path (``faults[2].kind``).
    """
    names = {f.name for f in dataclasses.fields(kind)}  # type: ignore[arg-type]
    unknown = sorted(map(str, spec.keys() - names))
    if unknown:
        raise ScenarioError(
            f"{field}.{unknown[0]}", f"unknown key; {kind.__name__} has {sorted(names)}"
        )
    try:
        return kind(**spec)
    except TypeError as error:  # a required key is missing
        raise ScenarioError(field, str(error)) from None
    except ScenarioError as error:
        inner = error.field.partition(".")[2]
        path = f"{field}.{inner}" if inner else field
        raise ScenarioError(path, str(error).removeprefix(f"{error.field}: ")) from None


def resolve_options(
    scenario: Any, course: Any, render_mode: Any, max_cycles: Any, options: Mapping[str, Any]
) -> EnvOptions:
    """Validate the env's arguments and return them as :class:`EnvOptions`.

    Raises:
        ScenarioError: An unknown option, or a bad value, named in the message.
    """
    for name in options:
        if name not in _SETTABLE:
            raise ScenarioError(name, f"unknown option; options are {sorted(_SETTABLE)}")
    if render_mode not in (None, "human", "rgb_array"):
        raise ScenarioError(
            "render_mode", f"must be None, 'human' or 'rgb_array', got {render_mode!r}"
        )
    resolved = _scenario(scenario)
    _check_bodies_apart(resolved)
    values: dict[str, Any] = {
        "scenario": resolved,
        "course": _course(course, resolved),
        "render_mode": render_mode,
        "max_cycles": _int("max_cycles", max_cycles, 1),
        "dynamics": _dynamics(resolved, options.get("dynamics")),
        "detection": _detection(resolved, options.get("detection")),
        "faults": _faults(resolved, options.get("faults", ())),
    }
    if "dt" in options:
        values["dt"] = _float("dt", options["dt"])
    for name in ("little_loss", "big_loss", "trail_length"):
        if name in options:
            values[name] = _int(name, options[name], 0)
    for name in ("render_width", "render_height"):
        if name in options:
            values[name] = _int(name, options[name], 16)
            if values[name] % 16:
                raise ScenarioError(name, f"must be a multiple of 16, got {values[name]}")
    for name in ("distance_tolerance", "angle_tolerance"):
        if name in options:
            values[name] = _float(name, options[name])
    for name, modes in (("render_labels", LABEL_MODES), ("render_camera", CAMERA_MODES)):
        if name in options:
            if options[name] not in modes:
                raise ScenarioError(name, f"must be one of {list(modes)}, got {options[name]!r}")
            values[name] = options[name]
    if "leader_agent" in options:
        if not isinstance(options["leader_agent"], bool):
            raise ScenarioError(
                "leader_agent", f"expected True or False, got {options['leader_agent']!r}"
            )
        values["leader_agent"] = options["leader_agent"]
    if "channel" in options:
        channel = options["channel"]
        values["channel"] = (
            _build(ChannelConfig, channel, "channel") if isinstance(channel, Mapping) else channel
        )
        if not isinstance(values["channel"], ChannelConfig):
            raise ScenarioError("channel", f"expected a ChannelConfig, got {channel!r}")
    if "random_faults" in options:
        rf = options["random_faults"]
        values["random_faults"] = (
            _build(RandomFaults, rf, "random_faults") if isinstance(rf, Mapping) else rf
        )
        if values["random_faults"] is not None and not isinstance(
            values["random_faults"], RandomFaults
        ):
            raise ScenarioError("random_faults", f"expected RandomFaults, got {rf!r}")
    if values.get("big_loss", 11) < values.get("little_loss", 4):
        raise ScenarioError("big_loss", "must not be below little_loss")
    return EnvOptions(**values)
