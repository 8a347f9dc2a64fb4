"""One robot's instance of the switching protocol (see :mod:`formation_env.baselines.protocol`).

:class:`RobotProtocol` holds the robot's own graph, table, ``R``, timer,
state, epoch and outbox, and reacts to its messages, its losses and the
passing of steps; :class:`SwitchingProtocol
<formation_env.baselines.protocol.SwitchingProtocol>` runs one per robot. The
steps of a switch it takes in reaction, and its state, are those of
:class:`~formation_env.baselines.robot_switch.RobotSwitch`, which it extends
(and whose ``MOVING`` and ``WAITING`` it re-exports).
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from typing import Literal

from formation_env.baselines.messages import (
    Ack,
    Applied,
    Commit,
    GraphUpdate,
    LostEdge,
    Ready,
    Wait,
)
from formation_env.baselines.protocol_team import Team
from formation_env.baselines.protocol_variants import _ORDERED_VARIANTS, TIMEOUT_VARIANTS
from formation_env.baselines.robot_switch import MOVING, WAITING, RobotSwitch
from formation_env.graphs.control import evaluate_control_graph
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
]  # re-exported: Team, TIMEOUT_VARIANTS, MOVING, WAITING (see the imports)


class RobotProtocol(RobotSwitch):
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
