"""One robot's instance of the switching protocol (see :mod:`formation_env.baselines.protocol`).

:class:`RobotProtocol` holds the robot's own graph, table, ``R``, timer,
state, epoch and outbox, and reacts to its messages, its losses and the
passing of steps; :class:`SwitchingProtocol
<formation_env.baselines.protocol.SwitchingProtocol>` runs one per robot.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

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
from formation_env.graphs.control import ControlGraph, evaluate_control_graph
from formation_env.graphs.switching import (
    ImpossibleMonitoringTable,
    additive_update,
)
from formation_env.world.channel import Message

__all__ = [
    "MOVING",
    "TIMEOUT_VARIANTS",
    "WAITING",
    "RobotProtocol",
    "Team",
]  # Team: see protocol_team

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


class RobotProtocol:
    """One robot's instance of the protocol (Algorithm 7), with its own copies of everything.

    Attributes:
        name: The robot's name.
        id: The robot's id.
        graph: Its control graph.
        table: Its impossible-monitoring table.
        state: ``moving`` or ``waiting``.
        epoch: Switches it has completed (``centralized``: graphs adopted).
        pending: ``R``: robots needing reassignment with the edge each lost.
        timer: Protocol step at which its timer started (``None``: not running).
        outbox: Messages it retransmits until they are acknowledged.
        resumed_at: Protocol step at which it last resumed (its observation of
            that step predates its new edge, so it declares no loss from it).
        lost_at: Protocol step at which it was last seen lost (a loss seen
            on consecutive steps is one loss).
        late: ``dynamic-ack``, ``centralized``: a loss it saw while waiting,
            declared as soon as it moves again if it still follows that edge.
    """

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

    @property
    def waiting(self) -> bool:
        """Whether the robot stands still for the protocol."""
        return self.state == WAITING

    # ---------------------------------------------------------------- input
    def handle(self, message: Message) -> None:
        """Process one received message (payloads of other kinds are ignored)."""
        p = message.payload
        if isinstance(p, Ack):
            if p.to == self.name:
                self._on_ack(p)
        elif isinstance(p, Ready):
            if self.name in p.to:
                # a report may come before this robot's own timer ends; epochs of the
                # timeout variants drift apart under loss, so reports are matched by time
                self._ready_at[p.sender] = self._team.step
                self._awaiting.discard(p.sender)
        elif isinstance(p, Wait | Commit | GraphUpdate | Applied) and self.name in p.to:
            if isinstance(p, Wait):
                self._on_wait(p)
            elif isinstance(p, Commit):
                self._on_commit(p)
            elif isinstance(p, GraphUpdate):
                self._on_graph(p)
            else:
                self._on_applied(p)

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

    def saw_loss(self, edge: LostEdge) -> None:
        """While waiting, the robot lost its target over ``edge`` (a loss of its own).

        In the ordered variants the switch under way has its final ``R``
        already (every robot acknowledged without it), so the loss waits for
        the next switch: :meth:`_resume` declares it then, if the robot still
        follows over ``edge`` (a loss of an edge it no longer uses is moot).
        The timeout variants keep Algorithm 7: a waiting robot declares nothing.
        """
        if self._team.config.variant in _ORDERED_VARIANTS:
            self.late = edge

    def tick(self) -> None:
        """Retransmit, and finish waiting when the variant says so."""
        team = self._team
        now, cfg = team.step, team.config
        if self.outbox:
            for key, item in list(self.outbox.items()):
                if not item.remaining or now >= item.deadline:
                    del self.outbox[key]
                elif now >= item.next_send:
                    to = frozenset(item.remaining)
                    team.env.broadcast(self.name, dataclasses.replace(item.payload, to=to))
                    item.next_send = now + cfg.retransmit
        if self.state != WAITING:
            return
        if self._deferred is not None:
            if now - self._deferred.since >= cfg.give_up:
                self._take_edge(self._deferred.relost, self._deferred.affected)
            return
        if self._holding:
            if not self._awaiting or now - self._await_since >= cfg.adoption_timeout:
                self._holding, self._awaiting = False, set()
                self._resume()
            return
        if self.timer is None:
            return
        waited = now - self.timer
        if cfg.variant in TIMEOUT_VARIANTS:
            if waited >= cfg.timeout:
                self._switch(self.pending)
        elif cfg.variant == "dynamic-ack" and self._initiated is not None and not self._decided:
            if ("wait", self.epoch) not in self.outbox:
                self._decide()
        elif self.name == team.coordinator and cfg.variant == "centralized":
            if waited >= cfg.timeout and ("graph", self.epoch) not in self.outbox:
                self._publish()
        elif waited >= 2 * cfg.give_up:
            self._resume()

    # ------------------------------------------------------------- messages
    def _send(self, payload: Payload) -> None:
        self._team.env.broadcast(self.name, payload)

    def _reliable(self, key: tuple[str, int], payload: Addressed, remaining: set[str]) -> None:
        self._send(payload)
        now, cfg = self._team.step, self._team.config
        self.outbox[key] = _Reliable(payload, remaining, now + cfg.retransmit, now + cfg.give_up)

    def _ack(self, p: Wait | Commit | GraphUpdate | Applied, edge: LostEdge | None = None) -> None:
        kind: Literal["wait", "commit", "graph", "applied"] = (
            "wait"
            if isinstance(p, Wait)
            else "commit"
            if isinstance(p, Commit)
            else "graph"
            if isinstance(p, GraphUpdate)
            else "applied"
        )
        self._send(Ack(kind, p.epoch, self.name, p.sender, edge))

    def _on_ack(self, p: Ack) -> None:
        item = self.outbox.get((p.kind, p.epoch))
        if item is not None:
            item.remaining.discard(p.sender)
            if p.kind == "wait" and p.epoch == self.epoch:
                self._acks[p.sender] = p.edge

    def _on_wait(self, p: Wait) -> None:
        variant = self._team.config.variant
        if variant in TIMEOUT_VARIANTS:
            # a new switch supersedes the adoption the leader waited for
            self._holding, self._awaiting = False, set()
            self.pending.setdefault(p.sender, p.edge)
            self._stop()
        elif variant == "dynamic-ack":
            if p.epoch < self.epoch:
                self._ack(p, self._history.get(p.epoch))
            elif p.epoch == self.epoch and self._deferred is None:
                self.pending.setdefault(p.sender, p.edge)
                self._stop()
                self._ack(p, self._initiated)
        elif self._deferred is None:  # centralized; while taking its edge it ignores waits
            if self.name == self._team.coordinator:
                self._ack(p)
            if p.epoch == self.epoch:
                self.pending.setdefault(p.sender, p.edge)
                self._stop()

    def _on_commit(self, p: Commit) -> None:
        if p.epoch > self.epoch:
            return
        if p.epoch == self.epoch:
            if self._deferred is not None:
                self._take_edge(self._deferred.relost, self._deferred.affected)
            names = self._team.names
            self._switch({names[edge.robot]: edge for edge in p.losses})
        self._ack(p)

    def _on_graph(self, p: GraphUpdate) -> None:
        if p.epoch <= self.epoch:
            if self._deferred is None:
                self._ack(p)  # acknowledged once the robot holds its edge
            return
        if self._deferred is not None:
            self._take_edge(self._deferred.relost, self._deferred.affected)
        team, cfg = self._team, self._team.config
        entries = {key: Fraction(n, d) for key, (n, d) in p.entries}
        table = ImpossibleMonitoringTable(entries, additive_update(cfg.table_step), cfg.weight_map)
        chosen: dict[int | str, tuple[int | str, int | str]] = {
            v: (u, k)
            for v, (u, k) in enumerate(zip(p.target, p.sensor, strict=True))
            if u is not None and k is not None
        }
        graph = evaluate_control_graph(table.apply(team.multigraph), chosen, p.leader)
        if (graph.target, graph.sensor) != (p.target, p.sensor):
            # The coordinator kept an edge its table has removed (no legal graph was left).
            graph = evaluate_control_graph(team.multigraph, chosen, p.leader)
        self.graph, self.table, self.epoch = graph, table, p.epoch
        team.recomputed = True
        self._clear()
        self._arrive(self.id in p.lost, frozenset(p.affected))

    def _on_applied(self, p: Applied) -> None:
        self._ack(p)
        self._applied.add((p.epoch, p.sender))
        d = self._deferred
        if d is not None and (d.epoch, d.target) == (p.epoch, p.sender):
            self._take_edge(d.relost, d.affected)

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
