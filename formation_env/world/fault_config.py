"""The fault configuration: the kinds of fault, a scheduled :class:`Fault`, :class:`RandomFaults`.

What can go wrong with a robot's sensors and radio, and when, as frozen
dataclasses validated when built (bad values raise
:class:`~formation_env.errors.ScenarioError` naming the field). This is the
configuration an experiment writes (``--fault`` on the command line parses
with :meth:`Fault.from_spec`), kept apart from the other world settings
(:mod:`formation_env.world.config`, which re-exports every name here) and
from the state that applies it step by step
(:class:`~formation_env.world.faults.FaultState`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, cast

from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping
from formation_env.world.checks import _finite

__all__ = ["FAULT_KINDS", "SCHEDULED_FAULT_KINDS", "Fault", "RandomFaults"]

FaultKind = Literal["stuck-pan", "blind", "dead-sensor", "mute", "colour-blind"]
FAULT_KINDS: tuple[str, ...] = ("stuck-pan", "blind", "dead-sensor", "mute")
"""Fault kinds that can also strike at random (:class:`RandomFaults`), in draw order."""
SCHEDULED_FAULT_KINDS: tuple[str, ...] = (*FAULT_KINDS, "colour-blind")
"""Every kind of scheduled :class:`Fault` (``colour-blind`` needs a colour: never random)."""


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
