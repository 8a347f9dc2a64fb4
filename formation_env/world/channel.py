"""A simulated broadcast channel between the robots, with latency and loss.

The recovery protocol of the thesis (Section 4.1, Algorithms 6-7) has a robot
that lost its target broadcast to the whole team, and the team agree on a new
control graph. Here every message goes to every robot but its sender; each
receiver independently misses it with probability ``loss``, and a muted
sender's messages are lost altogether.

Timing, in steps of the channel's clock (one :meth:`BroadcastChannel.step`
per environment step): a message sent while the clock reads ``s`` (``s``
calls of ``step()`` so far) has ``sent_step == s`` and lands in the inboxes
during the ``step()`` call that takes the clock to ``s + latency + 1``, which
is its ``delivered_step``. So with latency 0 a message sent during one
environment step can be read in the next; each unit of latency adds a step.

Every accepted broadcast draws exactly N uniforms (one per robot, the
sender's unused) when it is sent, whatever the loss, so the random stream
depends only on the sequence of ``send`` calls.

Example:
    >>> import numpy as np
    >>> from formation_env.world.config import ChannelConfig
    >>> rng = np.random.default_rng(0)
    >>> channel = BroadcastChannel(["a", "b", "c"], ChannelConfig(latency=0), rng)
    >>> channel.send("a", "lost my target")
    >>> channel.pending("b")
    0
    >>> channel.step()
    >>> [m.payload for m in channel.receive("b")], channel.pending("a")
    (['lost my target'], 0)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig

__all__ = ["BroadcastChannel", "ChannelStats", "Message"]


@dataclass(frozen=True)
class Message:
    """A message as one robot received it.

    Attributes:
        sender: Name of the sending robot.
        payload: What was sent (not copied: send immutable payloads).
        sent_step: Channel clock when it was sent.
        delivered_step: Channel clock when it reached the inbox
            (``sent_step + latency + 1``).
    """

    sender: str
    payload: Any
    sent_step: int
    delivered_step: int


@dataclass(frozen=True)
class ChannelStats:
    """Counts since the channel was built or reset.

    Attributes:
        sent: Broadcasts accepted (muted senders' are not).
        muted: Broadcasts dropped because the sender was muted.
        delivered: Copies that reached an inbox (one per message and receiver).
        lost: Copies that a receiver missed (counted when due, like ``delivered``).
        in_flight: Broadcasts sent but not yet due.
    """

    sent: int = 0
    muted: int = 0
    delivered: int = 0
    lost: int = 0
    in_flight: int = 0


@dataclass(frozen=True)
class _Flight:
    due: int
    sender: int
    payload: Any
    sent_step: int
    heard: NDArray[np.bool_]


class BroadcastChannel:
    """Broadcasts between named robots, each with its own inbox.

    Args:
        names: Robot names in id order (unique).
        config: Latency (steps) and loss probability.
        rng: Source of all randomness.

    Raises:
        ScenarioError: ``names`` has duplicates (field ``names``).
    """

    def __init__(
        self, names: Sequence[str], config: ChannelConfig, rng: np.random.Generator
    ) -> None:
        self.names: tuple[str, ...] = tuple(names)
        if len(set(self.names)) != len(self.names):
            raise ScenarioError("names", f"robot names must be unique, got {list(self.names)}")
        self.config = config
        self._rng = rng
        self._index = {name: i for i, name in enumerate(self.names)}
        self._muted = np.zeros(len(self.names), dtype=np.bool_)
        self.reset()

    def reset(self) -> None:
        """Empty the channel: no messages in flight or in inboxes, clock and counts at 0."""
        self._clock = 0
        self._flights: deque[_Flight] = deque()
        self._inboxes: list[list[Message]] = [[] for _ in self.names]
        self._sent = self._dropped = self._delivered = self._lost = 0
        self._waiting = 0  # messages in all inboxes

    @property
    def clock(self) -> int:
        """Number of :meth:`step` calls since the channel was built or reset."""
        return self._clock

    @property
    def stats(self) -> ChannelStats:
        """Counts of sent, muted, delivered, lost and in-flight messages."""
        return ChannelStats(
            self._sent, self._dropped, self._delivered, self._lost, len(self._flights)
        )

    def _robot(self, name: str, field: str) -> int:
        index = self._index.get(name) if isinstance(name, str) else None
        if index is None:
            raise ScenarioError(
                field, f"no robot is called {name!r}; robots are {list(self.names)}"
            )
        return index

    def set_muted(self, muted: NDArray[np.bool_]) -> None:
        """Set which robots are muted, shape (N,): their broadcasts are dropped from now on.

        Messages already in flight are still delivered.

        Raises:
            ScenarioError: ``muted`` has the wrong shape.
        """
        flags = np.asarray(muted, dtype=np.bool_)
        if flags.shape != self._muted.shape:
            raise ScenarioError(
                "muted", f"expected shape {self._muted.shape}, got shape {flags.shape}"
            )
        self._muted = flags.copy()

    @property
    def muted(self) -> NDArray[np.bool_]:
        """Which robots are muted, shape (N,) (a copy)."""
        return self._muted.copy()

    def send(self, sender: str, payload: Any) -> None:
        """Broadcast ``payload`` from ``sender`` to every other robot.

        Ignored (and counted as ``muted``) while the sender is muted.

        Raises:
            ScenarioError: ``sender`` is not a robot's name.
        """
        i = self._robot(sender, "sender")
        if self._muted[i]:
            self._dropped += 1
            return
        heard = self._rng.random(len(self.names)) >= self.config.loss
        heard[i] = False
        due = self._clock + self.config.latency + 1
        self._flights.append(_Flight(due, i, payload, self._clock, heard))
        self._sent += 1

    def step(self) -> None:
        """Advance the clock by one and deliver every message now due, in sending order."""
        self._clock += 1
        flights = self._flights
        while flights and flights[0].due <= self._clock:
            flight = flights.popleft()
            message = Message(
                self.names[flight.sender], flight.payload, flight.sent_step, flight.due
            )
            receivers = np.flatnonzero(flight.heard).tolist()
            for j in receivers:
                self._inboxes[j].append(message)
            self._waiting += len(receivers)
            self._delivered += len(receivers)
            self._lost += len(self.names) - 1 - len(receivers)

    def receive(self, name: str) -> list[Message]:
        """Return and clear the inbox of robot ``name``, oldest message first.

        Raises:
            ScenarioError: ``name`` is not a robot's name.
        """
        j = self._robot(name, "name")
        inbox = self._inboxes[j]
        self._inboxes[j] = []
        self._waiting -= len(inbox)
        return inbox

    @property
    def waiting(self) -> int:
        """Number of messages waiting in all inboxes together (0: nothing to read)."""
        return self._waiting

    def pending_counts(self) -> list[int]:
        """Inbox sizes of every robot, in name order (without clearing them)."""
        return [len(inbox) for inbox in self._inboxes]

    def pending(self, name: str) -> int:
        """Number of messages waiting in the inbox of robot ``name``.

        Raises:
            ScenarioError: ``name`` is not a robot's name.
        """
        return len(self._inboxes[self._robot(name, "name")])
