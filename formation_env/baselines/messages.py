"""What the switching protocol sends and records: payloads, its configuration, its counts.

Every payload is a frozen dataclass of ints, strings, tuples and frozensets,
so a message can be delivered to several robots without copying. ``to``
names the robots a (re)transmission is meant for: the others ignore it.
Robots are named by their names in payloads and by their ids in lost edges.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Literal, NamedTuple

from formation_env.baselines.protocol_variants import VARIANTS
from formation_env.errors import ScenarioError
from formation_env.graphs.switching import inverse_complement

__all__ = [
    "VARIANTS",
    "Ack",
    "Addressed",
    "Applied",
    "Commit",
    "GraphUpdate",
    "LostEdge",
    "Payload",
    "ProtocolConfig",
    "ProtocolStats",
    "Ready",
    "SwitchEvent",
    "Wait",
]


class LostEdge(NamedTuple):
    """A monitoring edge that failed: robot id, target id, sensor position."""

    robot: int
    target: int
    sensor: int


@dataclass(frozen=True)
class Wait:
    """The "wait for me" message: ``sender`` lost its target over ``edge`` in its ``epoch``."""

    epoch: int
    sender: str
    edge: LostEdge
    to: frozenset[str]


@dataclass(frozen=True)
class Ack:
    """``sender`` received ``to``'s message of ``kind`` for ``epoch``.

    An acknowledgement of a ``wait`` carries the sender's own lost edge of that
    epoch, when it initiated one (``None`` otherwise).
    """

    kind: Literal["wait", "commit", "graph", "applied"]
    epoch: int
    sender: str
    to: str
    edge: LostEdge | None = None


@dataclass(frozen=True)
class Commit:
    """The final set of lost edges of switch ``epoch`` (``dynamic-ack``), sorted."""

    epoch: int
    sender: str
    losses: tuple[LostEdge, ...]
    to: frozenset[str]


@dataclass(frozen=True)
class GraphUpdate:
    """The coordinator's new control graph (``centralized``): the result of switch ``epoch - 1``.

    ``entries`` is the coordinator's whole impossible-monitoring table as sorted
    ``((robot, target, sensor), (numerator, denominator))`` pairs.
    """

    epoch: int
    sender: str
    leader: int
    target: tuple[int | None, ...]
    sensor: tuple[int | None, ...]
    affected: tuple[int, ...]
    lost: tuple[int, ...]
    entries: tuple[tuple[tuple[int, int, int], tuple[int, int]], ...]
    to: frozenset[str]


@dataclass(frozen=True)
class Applied:
    """``sender`` now holds its edge of switch ``epoch``: its followers ``to`` may take theirs."""

    epoch: int
    sender: str
    to: frozenset[str]


@dataclass(frozen=True)
class Ready:
    """``sender`` recomputed switch ``epoch`` and holds its edge (``ProtocolConfig.adoption``).

    Sent once, never acknowledged (the timeout variants acknowledge nothing);
    the leader, holding the team, stops waiting for ``sender`` when it arrives.
    """

    epoch: int
    sender: str
    to: frozenset[str]


Addressed = Wait | Commit | GraphUpdate | Applied | Ready
"""Payloads with a ``to`` set of receivers (all but acknowledgements)."""

Payload = Addressed | Ack


def _whole(name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ScenarioError(name, f"expected a whole number of steps >= {low}, got {value!r}")


@dataclass(frozen=True)
class ProtocolConfig:
    """Parameters of the switching protocol.

    Attributes:
        variant: One of :data:`VARIANTS`.
        timeout: Steps a robot waits after its timer starts (``static``,
            ``dynamic``; the coordinator's collection time in ``centralized``);
            must exceed the channel latency.
        retransmit: Steps between retransmissions of unacknowledged messages.
        give_up: Steps after which a robot stops waiting for robots that never
            answer (a muted robot never acknowledges).
        big_loss: Lost frames beyond which a target is lost (``None``: the env's).
        table_step: What one loss adds to an impossible-monitoring entry.
        weight_map: Edge weight from the base weight and the entry.
        coordinator: The ``centralized`` coordinator (``None``: the leader at reset).
        adoption: ``static``, ``dynamic``: the team moves on once the new
            graph is adopted, not when the leader's timer ends. Every robot
            reports ``Ready`` once it has recomputed and holds its edge (after
            its own timer, which starts when it hears the first "wait"), and
            the leader of the new graph keeps the team waiting until every
            other robot's report has arrived or ``adoption_timeout`` steps
            have passed. So the wait comes from the protocol: the timers, the
            latency of the messages (a robot hears the "wait" a latency after
            its sender stopped, and its report takes another), and lost
            messages (a robot that missed the "wait" or whose report is lost
            keeps the leader waiting until the timeout). The frames a robot
            lost while it waited then do not count towards its next loss
            (the thesis: a waiting robot cannot lose its target). Off by
            default: the thesis's bare timer, every switch costing the
            leader ``timeout`` steps; the evaluation's ``switching`` and
            ``courses`` experiments switch it on.
        adoption_timeout: Steps the leader waits for missing ``Ready`` reports.

    Raises:
        ScenarioError: A bad value, naming the field.
    """

    variant: str = "dynamic"
    timeout: int = 10
    retransmit: int = 3
    give_up: int = 300
    big_loss: int | None = None
    table_step: Fraction = Fraction(1, 4)
    weight_map: Callable[[Fraction, Fraction], Fraction | None] = inverse_complement
    coordinator: str | None = None
    adoption: bool = False
    adoption_timeout: int = 30

    def __post_init__(self) -> None:
        if not isinstance(self.adoption, bool):
            raise ScenarioError("adoption", f"expected true or false, got {self.adoption!r}")
        _whole("adoption_timeout", self.adoption_timeout, 1)
        if self.variant not in VARIANTS:
            raise ScenarioError(
                "variant", f"unknown variant {self.variant!r}; variants are {list(VARIANTS)}"
            )
        _whole("timeout", self.timeout, 1)
        _whole("retransmit", self.retransmit, 1)
        _whole("give_up", self.give_up, 1)
        if self.big_loss is not None:
            _whole("big_loss", self.big_loss, 0)
        step = self.table_step
        if not isinstance(step, int | Fraction) or not 0 < step <= 1:
            raise ScenarioError("table_step", f"expected a Fraction in (0, 1], got {step!r}")
        object.__setattr__(self, "table_step", Fraction(step))
        if not callable(self.weight_map):
            raise ScenarioError("weight_map", f"expected a callable, got {self.weight_map!r}")
        if self.coordinator is not None and (
            not isinstance(self.coordinator, str) or not self.coordinator
        ):
            raise ScenarioError("coordinator", f"expected a robot name, got {self.coordinator!r}")


@dataclass(frozen=True)
class SwitchEvent:
    """One settled switch: from the first robot stopping until no robot waits any more.

    In ``centralized`` a switch also lasts until the coordinator's graph reached every robot.

    Attributes:
        step: Protocol step at which it settled (no robot waiting).
        start_step: Protocol step at which the first robot stopped.
        initiators: Robots that declared a lost target, in the order they did.
        affected: Robots that some instance found affected (Algorithm 8), by name.
        assignment: The env's ``(target, sensor)`` per robot once settled.
        leader: The env's leader once settled.
        agreed: Whether every instance then held the same graph.
    """

    step: int
    start_step: int
    initiators: tuple[str, ...]
    affected: tuple[str, ...]
    assignment: Mapping[str, tuple[str, str] | None]
    leader: str
    agreed: bool


@dataclass
class ProtocolStats:
    """Counts of an episode (see :class:`SwitchEvent` for what one switch is).

    Attributes:
        switches: Settled switches with at least one recomputation.
        disagreements: Switches after which the instances held different graphs.
        cycle_steps: Steps in which the env's combined assignment held a cycle.
        waiting_steps: Robot-steps spent waiting.
        events: One :class:`SwitchEvent` per switch.
    """

    switches: int = 0
    disagreements: int = 0
    cycle_steps: int = 0
    waiting_steps: int = 0
    events: list[SwitchEvent] = field(default_factory=list)
