"""One robot's part in a switch: its own state and the steps it takes to switch.

:class:`RobotSwitch` holds a robot's own copies of the graph, the table,
``R``, its timer, state, epoch and outbox (set up in its constructor), and
the steps of a switch (Algorithm 7): stop and broadcast a loss, decide on the
final ``R`` (``dynamic-ack``), publish the new graph (``centralized``
coordinator), recompute (Algorithms 8 and 9), take the new edge in order, and
resume. When to take them, in reaction to messages, losses and the passing
of steps, is :class:`~formation_env.baselines.robot_protocol.RobotProtocol`'s
part, which is built on this class and whose docstring lists the state; the
steps are kept apart from it because they call nothing it reacts to.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from formation_env.baselines.messages import (
    Ack,
    Addressed,
    Applied,
    Commit,
    GraphUpdate,
    LostEdge,
    Payload,
    Ready,
    Wait,
)
from formation_env.baselines.protocol_team import Team
from formation_env.baselines.protocol_variants import _ORDERED_VARIANTS, TIMEOUT_VARIANTS
from formation_env.graphs.control import ControlGraph
from formation_env.graphs.switching import ImpossibleMonitoringTable

__all__ = ["MOVING", "WAITING", "RobotSwitch"]

MOVING, WAITING = "moving", "waiting"


@dataclass
class _Reliable:
    """A message retransmitted to ``remaining`` until they acknowledge or ``deadline``."""

    payload: Addressed
    remaining: set[str]
    next_send: int
    deadline: int


@dataclass(frozen=True)
class _Deferred:
    """An edge that waits for the robot's new target to take its own edge first."""

    epoch: int
    target: str
    since: int
    relost: bool
    affected: frozenset[int]


class RobotSwitch:
    """One robot's state in the protocol and the steps of its switches (module docstring)."""

    def __init__(
        self, team: Team, name: str, graph: ControlGraph, table: ImpossibleMonitoringTable
    ) -> None:
        self._team = team
        self.name = name
        self.id = team.index[name]
        self.graph = graph
        self.table = table
        self.state = MOVING
        self.resumed_at = -1
        self.lost_at = -2
        self.late: LostEdge | None = None
        self.epoch = 0
        self.pending: dict[str, LostEdge] = {}
        self.timer: int | None = None
        self.outbox: dict[tuple[str, int], _Reliable] = {}
        self._others = frozenset(team.names) - {name}
        self._initiated: LostEdge | None = None
        self._history: dict[int, LostEdge] = {}
        self._acks: dict[str, LostEdge | None] = {}
        self._decided = False
        self._deferred: _Deferred | None = None
        self._applied: set[tuple[int, str]] = set()
        self._holding = False  # the leader keeps the team waiting for the adoption reports
        self._awaiting: set[str] = set()
        self._await_since = 0
        self._started = 0  # protocol step at which its last switch's timer started
        self._ready_at: dict[str, int] = {}  # step at which each robot's last report came

    def lose(self, edge: LostEdge) -> None:
        """The robot lost its target over ``edge``: stop, add itself to ``R``, broadcast."""
        team, variant = self._team, self._team.config.variant
        self._initiated = edge
        self._history[self.epoch] = edge
        self.pending[self.name] = edge
        self._stop()
        team.initiators.append(self.name)
        wait = Wait(self.epoch, self.name, edge, self._others)
        coordinator = variant == "centralized" and self.name == team.coordinator
        if variant in TIMEOUT_VARIANTS or coordinator:  # no acknowledgement awaited
            team.env.broadcast(self.name, wait)
        elif variant == "dynamic-ack":
            self._reliable(("wait", self.epoch), wait, set(self._others))
        else:
            self._reliable(("wait", self.epoch), wait, {team.coordinator})

    # ------------------------------------------------------------- messages
    def _send(self, payload: Payload) -> None:
        self._team.env.broadcast(self.name, payload)

    def _reliable(self, key: tuple[str, int], payload: Addressed, remaining: set[str]) -> None:
        self._send(payload)
        now, cfg = self._team.step, self._team.config
        self.outbox[key] = _Reliable(payload, remaining, now + cfg.retransmit, now + cfg.give_up)

    # ------------------------------------------------------------ switching
    def _stop(self) -> None:
        self.state = WAITING
        if self.timer is None:
            self.timer = self._team.step

    def _clear(self) -> None:
        self.pending, self._acks = {}, {}
        self._initiated, self._decided, self.timer = None, False, None

    def _resume(self) -> None:
        self.resumed_at = self._team.step
        self._clear()
        self._deferred = None
        self.state = MOVING
        late, self.late = self.late, None
        if late is not None and self._team.held_edge(self.id) == late:
            self.lose(late)

    def _decide(self) -> None:
        """``dynamic-ack``: every robot acknowledged (or gave up): the final ``R`` is known."""
        self._decided = True
        losses = dict(self.pending)
        losses.update((s, e) for s, e in self._acks.items() if e is not None)
        if min(self._team.index[s] for s in losses) == self.id:
            epoch = self.epoch
            self._switch(losses)
            commit = Commit(epoch, self.name, tuple(sorted(losses.values())), self._others)
            self._reliable(("commit", epoch), commit, set(self._others))

    def _publish(self) -> None:
        """``centralized`` coordinator: compute from the losses collected and send the graph."""
        lost = tuple(sorted(self._team.index[s] for s in self.pending))
        affected = self._switch(self.pending)
        g = self.graph
        entries = tuple(
            sorted((key, (v.numerator, v.denominator)) for key, v in self.table.entries.items())
        )
        update = GraphUpdate(
            self.epoch,
            self.name,
            g.leader,
            g.target,
            g.sensor,
            tuple(sorted(affected)),
            lost,
            entries,
            self._others,
        )
        self._reliable(("graph", self.epoch), update, set(self._others))

    def _switch(self, losses: Mapping[str, LostEdge]) -> frozenset[int]:
        """Record the losses, recompute (Algorithms 8, 9), take the new edge; the affected set."""
        team = self._team
        old = self.graph
        table, robots, affected, recomputed = team.recompute(old, self.table, losses)
        new = old if recomputed is None else recomputed  # no legal graph: keep the old one
        if new.leader != old.leader:
            affected = frozenset(range(len(team.names)))
        self.graph, self.table = new, table
        self.outbox.pop(("wait", self.epoch), None)
        self.epoch += 1
        team.recomputed = True
        team.affected |= affected
        self._started = team.step if self.timer is None else self.timer
        self._clear()
        self._arrive(self.id in robots, affected)
        return affected

    def _arrive(self, relost: bool, affected: frozenset[int]) -> None:
        """Take the new edge now, or once the new target (itself affected) took its own."""
        team, g = self._team, self.graph
        self._applied = {a for a in self._applied if a[0] >= self.epoch - 1}
        target = g.target[self.id]
        if (
            team.config.variant in _ORDERED_VARIANTS
            and self.id in affected
            and g.leader != self.id
            and target is not None
            and target in affected
            and (self.epoch - 1, team.names[target]) not in self._applied
        ):
            self._deferred = _Deferred(
                self.epoch - 1, team.names[target], team.step, relost, affected
            )
        else:
            self._take_edge(relost, affected)

    def _take_edge(self, relost: bool, affected: frozenset[int]) -> None:
        """Apply the robot's own edge of its graph to the env, then move on."""
        team, g = self._team, self.graph
        env, names = team.env, team.names
        if g.leader == self.id:
            if env.leader != self.name:
                env.set_leader(self.name)
        else:
            u, k = g.target[self.id], g.sensor[self.id]
            if u is not None and k is not None:
                want = (names[u], team.multigraph.sensor_name(self.id, k))
                if relost or env.assignment[self.name] != want:
                    env.set_target(self.name, names[u], k)
        variant, epoch = team.config.variant, self.epoch - 1
        if variant in _ORDERED_VARIANTS and self.id in affected:
            followers = {names[v] for v in affected if g.target[v] == self.id}
            if followers:
                applied = Applied(epoch, self.name, frozenset(followers))
                self._reliable(("applied", epoch), applied, followers)
        if variant == "centralized" and self.name != team.coordinator:
            self._send(Ack("graph", self.epoch, self.name, team.coordinator))
        if variant in TIMEOUT_VARIANTS and team.config.adoption:
            # The team moves on once the new graph is adopted (ProtocolConfig.adoption):
            # every robot reports holding it, the leader of the new graph waits for all.
            if g.leader == self.id:
                # reports of this switch come after this robot's timer started
                awaiting = {n for n in self._others if self._ready_at.get(n, -1) < self._started}
                if awaiting:
                    self._holding, self._await_since = True, team.step
                    self._awaiting = awaiting
                    return
            else:
                self._send(Ready(epoch, self.name, self._others))
        self._resume()
