"""Configuration of the simulated world: dynamics, detection, faults, channel, courses.

Every class is a frozen dataclass validated when built; bad values raise
:class:`~formation_env.errors.ScenarioError` naming the field and the value.
The world works in SI units (metres, radians, seconds); angles given in
degrees say so in their names (``*_deg``), and conversion happens here, once.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, cast

from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping

__all__ = [
    "FAULT_KINDS",
    "SCHEDULED_FAULT_KINDS",
    "ChannelConfig",
    "Course",
    "DetectionModel",
    "Dynamics",
    "Fault",
    "Obstacle",
    "RandomFaults",
]

FaultKind = Literal["stuck-pan", "blind", "dead-sensor", "mute", "colour-blind"]
FAULT_KINDS: tuple[str, ...] = ("stuck-pan", "blind", "dead-sensor", "mute")
"""Fault kinds that can also strike at random (:class:`RandomFaults`), in draw order."""
SCHEDULED_FAULT_KINDS: tuple[str, ...] = (*FAULT_KINDS, "colour-blind")
"""Every kind of scheduled :class:`Fault` (``colour-blind`` needs a colour: never random)."""


def _finite(
    owner: str,
    name: str,
    value: float,
    *,
    low: float | None = None,
    high: float | None = None,
    strict_low: bool = False,
) -> float:
    """Check that ``value`` is a finite real within bounds; return it as float."""
    field_name = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(field_name, f"expected a finite number, got {value!r}")
    if low is not None and (value <= low if strict_low else value < low):
        relation = ">" if strict_low else ">="
        raise ScenarioError(field_name, f"must be {relation} {low}, got {value!r}")
    if high is not None and value > high:
        raise ScenarioError(field_name, f"must be <= {high}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Dynamics:
    """Unicycle limits of one robot type (SI units).

    Attributes:
        max_speed: Largest forward (and backward) speed, m/s. A robot whose
            scenario robot type says ``reverse: false`` has no backward speed.
        max_turn_rate: Largest turn rate, rad/s.
        max_acceleration: Largest change of forward speed, m/s^2.
        max_turn_acceleration: Largest change of turn rate, rad/s^2.
        max_pan_rate: Largest pan speed of a sensor head, rad/s.
        mass: Body mass in kg (for collisions).
    """

    max_speed: float = 0.3
    max_turn_rate: float = 1.5
    max_acceleration: float = 0.6
    max_turn_acceleration: float = 6.0
    max_pan_rate: float = math.radians(180.0)
    mass: float = 1.6

    def __post_init__(self) -> None:
        for name in (
            "max_speed",
            "max_turn_rate",
            "max_acceleration",
            "max_turn_acceleration",
            "max_pan_rate",
            "mass",
        ):
            _finite("dynamics", name, getattr(self, name), low=0.0, strict_low=True)


@dataclass(frozen=True)
class DetectionModel:
    """How reliably a sensor that could see its target actually detects it.

    Deliberately not what the cost tables say (thesis Section 5.1: colour-blob
    detection grew unreliable with distance, and differed by marker colour):
    the probability of a detection is ``base_probability`` up to ``knee``
    metres and falls as ``exp(-(d - knee) / falloff)`` past it, times the
    target's marker visibility, times two factors of where the target lies in
    the image (both 1 by default): towards the edges of the field of view it
    falls linearly to 0 over the last ``edge_width`` radians (a marker blob
    partly out of the image), and with the pan further than ``pan_limit``
    from straight ahead it is multiplied by ``pan_factor``.

    Attributes:
        base_probability: Detection probability at short range, in [0, 1].
        knee: Distance in metres past which detection degrades.
        falloff: Metres over which the probability falls by a factor e.
        marker_visibility: Per marker colour, a factor in [0, 1] of detecting
            a target that carries it, for every sensor (a sensor's own
            ``marker_costs`` come on top, see
            :mod:`formation_env.world.detection`); colours not listed get
            ``default_visibility``. The env checks that some robot carries
            each colour named.
        default_visibility: Factor of colours not in ``marker_visibility``.
        distance_noise: Standard deviation of the measured distance, as a
            fraction of the true distance.
        bearing_noise: Standard deviation of the measured bearing, radians.
        edge_width: Width in radians of the band inside each edge of the field
            of view over which detection falls linearly to 0 at the edge
            (0: none).
        pan_limit: Pan angle from straight ahead, radians, beyond which
            detection is multiplied by ``pan_factor``.
        pan_factor: Factor of detections with the pan beyond ``pan_limit``,
            in [0, 1].
        miss_correlation: How much a miss makes the next frame's miss likelier,
            in [0, 1). 0 draws every frame independently; above 0 the blob
            detector of each (observer, target) pair is a two-state Markov
            chain (Gilbert-Elliott) that keeps the per-frame detection
            probability ``p`` but detects after a miss only with probability
            ``p (1 - rho)``, so misses come in bursts of mean length
            ``1 / (p (1 - rho))`` frames, as a colour blob lost against the
            background stays lost for a while. In the env every chain starts
            at a detection (each robot has acquired its target at the start)
            and keeps its state while its pair is not watched.
        from_costs: Also multiply the probability by ``exp(-(w_d c_d + w_f c_f
            + w_p c_p))`` of the active sensor's own distance, field-of-view
            and pan rows at the current distance, angle and pan (0 where no
            finite row holds the value): a world in which the scenario's cost
            tables are exactly right (:mod:`formation_env.world.detection`).
            With ``base_probability=1`` and ``knee`` beyond the sensor's range
            nothing else fades detection.
    """

    base_probability: float = 0.98
    knee: float = 0.6
    falloff: float = 1.2
    marker_visibility: Mapping[str, float] = field(default_factory=dict)
    default_visibility: float = 1.0
    distance_noise: float = 0.03
    bearing_noise: float = math.radians(1.5)
    miss_correlation: float = 0.0
    edge_width: float = 0.0
    pan_limit: float = math.pi
    pan_factor: float = 1.0
    from_costs: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.from_costs, bool):
            raise ScenarioError(
                "detection.from_costs", f"expected true or false, got {self.from_costs!r}"
            )
        _finite("detection", "edge_width", self.edge_width, low=0.0)
        _finite("detection", "pan_limit", self.pan_limit, low=0.0)
        _finite("detection", "pan_factor", self.pan_factor, low=0.0, high=1.0)
        _finite("detection", "miss_correlation", self.miss_correlation, low=0.0)
        if self.miss_correlation >= 1.0:
            raise ScenarioError(
                "detection.miss_correlation", f"must be below 1, got {self.miss_correlation!r}"
            )
        _finite("detection", "base_probability", self.base_probability, low=0.0, high=1.0)
        _finite("detection", "knee", self.knee, low=0.0)
        _finite("detection", "falloff", self.falloff, low=0.0, strict_low=True)
        _finite("detection", "default_visibility", self.default_visibility, low=0.0, high=1.0)
        _finite("detection", "distance_noise", self.distance_noise, low=0.0)
        _finite("detection", "bearing_noise", self.bearing_noise, low=0.0)
        for name, value in self.marker_visibility.items():
            _finite("detection", f"marker_visibility[{name!r}]", value, low=0.0, high=1.0)
        object.__setattr__(self, "marker_visibility", FrozenMapping(dict(self.marker_visibility)))

    def probability(
        self,
        distance: float,
        visibility: float = 1.0,
        edge_gap: float = math.inf,
        pan: float = 0.0,
    ) -> float:
        """Detection probability at ``distance`` metres for a marker of ``visibility``.

        ``edge_gap`` is the target's angle inside the nearer edge of the
        field of view and ``pan`` the sensor's pan, radians.
        """
        fade = math.exp(-max(0.0, distance - self.knee) / self.falloff)
        chance = self.base_probability * fade * visibility
        if self.edge_width > 0.0:
            chance *= min(1.0, max(0.0, edge_gap) / self.edge_width)
        if abs(pan) > self.pan_limit:
            chance *= self.pan_factor
        return chance


@dataclass(frozen=True)
class Fault:
    """A scheduled fault.

    Attributes:
        kind: ``stuck-pan`` (the pan motor stops at ``angle_deg``; permanent
            unless ``duration`` is set), ``blind`` (the sensor sees nothing
            for ``duration`` seconds), ``dead-sensor`` (sees nothing from
            ``start`` on), ``mute`` (the robot's messages are lost),
            ``colour-blind`` (the sensor never detects a target whose marker
            is ``colour``; permanent unless ``duration`` is set).
        robot: Name of the robot.
        start: Time of onset, seconds from the start of the episode.
        duration: Seconds it lasts; ``None`` for permanent (the default for
            every kind but ``blind``, which needs a duration).
        angle_deg: For ``stuck-pan``: the pan angle it sticks at, degrees
            (``None``: wherever the pan is at onset).
        sensor: Name of the sensor (``None``: every sensor of the robot).
        colour: For ``colour-blind``: the marker colour the sensor misses
            (checked against the scenario's markers when the episode starts).
    """

    kind: FaultKind
    robot: str
    start: float = 0.0
    duration: float | None = None
    angle_deg: float | None = None
    sensor: str | None = None
    colour: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in SCHEDULED_FAULT_KINDS:
            raise ScenarioError(
                "fault.kind", f"must be one of {list(SCHEDULED_FAULT_KINDS)}, got {self.kind!r}"
            )
        if not isinstance(self.robot, str) or not self.robot:
            raise ScenarioError("fault.robot", f"expected a robot name, got {self.robot!r}")
        _finite("fault", "start", self.start, low=0.0)
        if self.duration is not None:
            _finite("fault", "duration", self.duration, low=0.0, strict_low=True)
        elif self.kind == "blind":
            raise ScenarioError("fault.duration", "a blind fault needs a duration in seconds")
        if self.angle_deg is not None:
            _finite("fault", "angle_deg", self.angle_deg)
            if self.kind != "stuck-pan":
                raise ScenarioError(
                    "fault.angle_deg", f"only a stuck-pan fault has an angle, not {self.kind}"
                )
        if self.kind == "colour-blind":
            if not isinstance(self.colour, str) or not self.colour:
                raise ScenarioError(
                    "fault.colour", f"a colour-blind fault needs a colour, got {self.colour!r}"
                )
        elif self.colour is not None:
            raise ScenarioError(
                "fault.colour", f"only a colour-blind fault has a colour, not {self.kind}"
            )

    @classmethod
    def from_spec(cls, spec: str) -> Fault:
        """Parse the command-line syntax ``KIND:ROBOT[/SENSOR][:ANGLE][@START[+DURATION]]``.

        ``ANGLE`` (degrees) is only for ``stuck-pan``; for ``colour-blind`` the
        third part is the marker colour instead. ``START`` and ``DURATION``
        are seconds. Examples: ``stuck-pan:Shayke:60`` (stuck at 60 degrees from
        the start), ``blind:Poli@5+3`` (blind from 5 s to 8 s),
        ``dead-sensor:Ubu/camera@10``, ``mute:Gavri@2``,
        ``colour-blind:Shayke/head:red@4`` (from 4 s on the head misses red markers).

        Raises:
            ScenarioError: The text does not parse, or the fault is invalid (field ``fault``).

        Example:
            >>> Fault.from_spec("blind:Poli@5+3")  # doctest: +NORMALIZE_WHITESPACE
            Fault(kind='blind', robot='Poli', start=5.0, duration=3.0, angle_deg=None,
                  sensor=None, colour=None)
        """
        text, _, when = spec.partition("@")
        parts = text.split(":")
        if len(parts) not in (2, 3) or not all(parts):
            raise ScenarioError(
                "fault", f"expected KIND:ROBOT[/SENSOR][:ANGLE][@START[+DURATION]], got {spec!r}"
            )
        kind, who = parts[0], parts[1]
        robot, _, sensor = who.partition("/")
        colour = None
        if kind == "colour-blind":
            colour, parts = parts[2] if len(parts) == 3 else None, parts[:2]
        try:
            angle = float(parts[2]) if len(parts) == 3 else None
            start_text, plus, duration_text = when.partition("+")
            start = float(start_text) if start_text else 0.0
            duration = float(duration_text) if plus else None
        except ValueError:
            raise ScenarioError(
                "fault", f"expected numbers for angle, start and duration in {spec!r}"
            ) from None
        # An unknown kind is rejected by __post_init__, naming the field.
        return cls(cast(FaultKind, kind), robot, start, duration, angle, sensor or None, colour)

    def active(self, time: float) -> bool:
        """Whether the fault is in effect at ``time`` seconds."""
        return time >= self.start and (self.duration is None or time < self.start + self.duration)


@dataclass(frozen=True)
class RandomFaults:
    """Faults that strike at random, seeded by the episode.

    Attributes:
        rates: Per fault kind, the expected number of onsets per robot per second.
        blind_duration: Seconds a random ``blind`` fault lasts.
    """

    rates: Mapping[str, float] = field(default_factory=dict)
    blind_duration: float = 2.0

    def __post_init__(self) -> None:
        for kind, rate in self.rates.items():
            if kind not in FAULT_KINDS:
                raise ScenarioError("random_faults.rates", f"unknown fault kind {kind!r}")
            _finite("random_faults", f"rates[{kind!r}]", rate, low=0.0)
        _finite("random_faults", "blind_duration", self.blind_duration, low=0.0, strict_low=True)
        object.__setattr__(self, "rates", FrozenMapping(dict(self.rates)))


@dataclass(frozen=True)
class ChannelConfig:
    """The simulated broadcast channel.

    Attributes:
        latency: Steps between sending and delivery (0: delivered at the next step).
        loss: Probability that one receiver misses one message, in [0, 1].
    """

    latency: int = 1
    loss: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.latency, bool) or not isinstance(self.latency, int) or self.latency < 0:
            raise ScenarioError(
                "channel.latency", f"expected a whole number of steps >= 0, got {self.latency!r}"
            )
        _finite("channel", "loss", self.loss, low=0.0, high=1.0)


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle: a closed polygon (three or more vertices) or a wall segment (two).

    Attributes:
        vertices: Corner points in metres, in the course's frame.
        thickness: Thickness of a wall segment in metres (ignored for polygons).
    """

    vertices: tuple[tuple[float, float], ...]
    thickness: float = 0.02

    def __post_init__(self) -> None:
        points = tuple((float(x), float(y)) for x, y in self.vertices)
        if len(points) < 2 or not all(math.isfinite(v) for p in points for v in p):
            raise ScenarioError(
                "obstacle.vertices", f"expected two or more finite points, got {self.vertices!r}"
            )
        _finite("obstacle", "thickness", self.thickness, low=0.0, strict_low=True)
        object.__setattr__(self, "vertices", points)

    @property
    def edges(self) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """The obstacle's boundary as segments (a wall is one segment)."""
        v = self.vertices
        if len(v) == 2:
            return [(v[0], v[1])]
        return [(v[k], v[(k + 1) % len(v)]) for k in range(len(v))]


@dataclass(frozen=True)
class Course:
    """A course for the leader: waypoints, speed and obstacles.

    Coordinates are metres in the formation's frame with the leader's start
    position at the origin (x forward, y to the left).

    Attributes:
        name: Course name.
        waypoints: Points the leader drives through, in order (the start is
            the origin and need not be listed).
        speed: The leader's cruising speed, m/s.
        obstacles: Static obstacles.
        tolerance: Distance in metres at which a waypoint counts as reached.
        margin: Free space around the course and formation inside the arena walls, m.
    """

    name: str
    waypoints: tuple[tuple[float, float], ...]
    speed: float = 0.12
    obstacles: tuple[Obstacle, ...] = ()
    tolerance: float = 0.1
    margin: float = 1.5

    def __post_init__(self) -> None:
        points = tuple((float(x), float(y)) for x, y in self.waypoints)
        if not points or not all(math.isfinite(v) for p in points for v in p):
            raise ScenarioError(
                "course.waypoints", f"expected one or more finite points, got {self.waypoints!r}"
            )
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        _finite("course", "speed", self.speed, low=0.0, strict_low=True)
        _finite("course", "tolerance", self.tolerance, low=0.0, strict_low=True)
        _finite("course", "margin", self.margin, low=0.0)

    @property
    def length(self) -> float:
        """Length of the polyline from the origin through the waypoints, m."""
        points: Sequence[tuple[float, float]] = ((0.0, 0.0), *self.waypoints)
        return sum(math.dist(a, b) for a, b in itertools.pairwise(points))
