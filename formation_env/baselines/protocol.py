"""Distributed control-graph switching (thesis Section 4.1, Algorithms 7-9).

Algorithm 7 in words: a robot that loses its target (its lost frames pass the
big-loss threshold while it moves and follows) stops, adds itself and its lost
edge to its list ``R`` of robots needing new targets, broadcasts "wait for me"
and starts a timer. A robot that hears "wait for me" stops, adds the sender
to ``R`` and starts its timer unless it runs already; a waiting robot declares
no loss of its own. When the waiting is over, every robot records the
reported losses in its own impossible-monitoring table (Section 4.2), finds
the affected robots (Algorithm 8), reassigns their targets (Algorithm 9, with
leader re-selection), takes its own edge in the new graph, clears ``R`` and
moves on. Every robot runs its own :class:`RobotProtocol` with its own copies
of the graph, the table, ``R``, its timer, state and epoch, and the instances
talk only through ``env.broadcast`` and ``env.receive``.

The variants (:data:`VARIANTS`: ``static``, ``dynamic``, ``dynamic-diagnose``,
``dynamic-ack``, ``centralized``), what each does and what it guarantees, are
described in :mod:`formation_env.baselines.protocol_variants`.

A switch (:class:`ProtocolStats`) is one stretch of steps during which some
robot waits (``centralized``: or the coordinator's graph is still being
delivered), ending when none does; it counts when some instance recomputed.

Loss detection: a moving, following robot declares a loss on the first step
on which its lost frames reach ``big_loss + 1`` or more (the threshold crossing
when it moves throughout; a robot whose loss could not be declared while it
waited declares it once it moves again). A robot whose own loss was part of a
switch re-takes its edge (``env.set_target``), which restarts its loss count,
even when the edge did not change (``static``).

Example:
    >>> import formation_env
    >>> env = formation_env.parallel_env("aibo-diamond", max_cycles=20)
    >>> observations, _ = env.reset(seed=0)
    >>> protocol = SwitchingProtocol(env, variant="dynamic-ack")
    >>> protocol.step(observations), protocol.graphs_agree(), protocol.stats.switches
    (frozenset(), True, 0)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from formation_env.baselines.diagnosis import DIAGNOSE, Diagnosis, PanWatch
from formation_env.baselines.messages import (
    VARIANTS,
    ProtocolConfig,
    ProtocolStats,
    SwitchEvent,
)
from formation_env.baselines.protocol_team import ReassignMemo
from formation_env.baselines.robot_protocol import (
    MOVING,
    TIMEOUT_VARIANTS,
    WAITING,
    RobotProtocol,
    Team,
)
from formation_env.core.team import TeamControls
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping
from formation_env.graphs.switching import ImpossibleMonitoringTable, additive_update
from formation_env.world.channel import Message

__all__ = [
    "VARIANTS",
    "ProtocolConfig",
    "ProtocolStats",
    "RobotProtocol",
    "SwitchEvent",
    "SwitchingProtocol",
]

_FRAMES_LOST = layout.obs_index("frames_lost")
_HAS_TARGET = layout.obs_index("has_target")
_INBOX = layout.obs_index("inbox")


class SwitchingProtocol:
    """Every robot's instance of the protocol, run step by step next to the env.

    Args:
        env: The ``formation_v0`` parallel env.
        config: The protocol parameters (default :class:`ProtocolConfig`).
        reassign_memo: A memo of Algorithm 9 to share with the protocols of
            other teams on the same multi-graph (the batched runner gives all
            its teams one); ``None``: this protocol's own.
        pan_watch: ``dynamic-diagnose``: a pan watch of several teams and this
            team's row in it, fed by the caller; ``None``: the protocol's own,
            fed by :meth:`step` and :meth:`commanded`.
        **overrides: Fields of :class:`ProtocolConfig` replacing those of ``config``.

    Attributes:
        env: The env.
        config: The parameters in force.
        robots: Each robot's :class:`RobotProtocol`, in id order.
        stats: Counts of the episode so far.

    Raises:
        ScenarioError: An unknown parameter or a bad value (named), a ``timeout``
            not above the channel latency, or an unknown ``coordinator``.
    """

    def __init__(
        self,
        env: TeamControls,
        config: ProtocolConfig | None = None,
        *,
        reassign_memo: ReassignMemo | None = None,
        pan_watch: tuple[PanWatch, int] | None = None,
        **overrides: Any,
    ) -> None:
        config = config if config is not None else ProtocolConfig()
        fields = {f.name for f in dataclasses.fields(ProtocolConfig)}
        for key in sorted(overrides):
            if key not in fields:
                raise ScenarioError(
                    key, f"unknown protocol parameter; parameters are {sorted(fields)}"
                )
        config = dataclasses.replace(config, **overrides) if overrides else config
        latency = env.options.channel.latency
        if config.variant != "dynamic-ack" and config.timeout <= latency:
            raise ScenarioError(
                "timeout",
                f"must exceed the channel latency ({latency} steps), got {config.timeout}",
            )
        if config.coordinator is not None and config.coordinator not in env.possible_agents:
            raise ScenarioError(
                "coordinator",
                f"no robot is called {config.coordinator!r}; robots are {env.possible_agents}",
            )
        self.env = env
        self.config = config
        self._memo = reassign_memo
        self.diagnosis = Diagnosis.of(env, pan_watch) if config.variant == DIAGNOSE else None
        self._losses_first = config.variant in ("dynamic-ack", "centralized")
        self.robots: dict[str, RobotProtocol] = {}
        self.stats = ProtocolStats()
        self.reset()

    def reset(self) -> None:
        """Start an episode; call it right after ``env.reset``."""
        env, cfg = self.env, self.config
        coordinator = cfg.coordinator if cfg.coordinator is not None else env.leader
        self._team = Team(env, cfg, coordinator, self._memo)
        if self.diagnosis is not None:
            self.diagnosis.reset()
        self._big_loss = cfg.big_loss if cfg.big_loss is not None else env.options.big_loss
        timed = cfg.variant in TIMEOUT_VARIANTS
        self._grace = self._big_loss if cfg.adoption and timed else 0
        graph = env.control_graph()
        table = ImpossibleMonitoringTable(
            update=additive_update(cfg.table_step), weight_map=cfg.weight_map
        )
        self.robots = {
            name: RobotProtocol(self._team, name, graph, table) for name in env.possible_agents
        }
        self._order = list(self.robots.values())
        self.stats = ProtocolStats()
        self._active = False
        self._holding = False
        self._prior_pause = False
        self._open_since: int | None = None

    @property
    def big_loss(self) -> int:
        """Lost frames beyond which a robot declares its target lost (its episode's threshold)."""
        return self._big_loss

    @property
    def active(self) -> bool:
        """Whether a switch is under way (someone waits or has messages to send)."""
        return self._active

    def idle_step(self, has_cycle: bool) -> None:
        """A step in which nothing happens: no message, no loss, no switch under way."""
        self.idle_steps(1, int(has_cycle))

    def idle_steps(self, count: int, cycles: int) -> None:
        """``count`` steps in which nothing happens, ``cycles`` of them with a cycle of targets.

        What :meth:`step` does then, for callers that know it without looking
        at every robot's observation (the batched runner checks all teams at
        once and settles a team's idle steps before its next busy one).
        """
        self._team.step += count
        self.stats.cycle_steps += cycles

    def graphs_agree(self) -> bool:
        """Whether every instance holds the same graph (leader, targets, sensors)."""
        views = {(r.graph.leader, r.graph.target, r.graph.sensor) for r in self._order}
        return len(views) == 1

    def _lost(self, row: np.ndarray) -> bool:
        return bool(row[_FRAMES_LOST] > self._big_loss and row[_HAS_TARGET] > 0.5)

    def step(
        self,
        observations: Mapping[str, np.ndarray],
        inboxes: Mapping[str, Sequence[Message]] | None = None,
    ) -> frozenset[str]:
        """Run every robot's instance for one env step; call it before choosing actions.

        Reads the inboxes, declares losses from ``observations`` (lost frames,
        whether the robot follows, its inbox size), sends messages, applies
        each robot's own edge to the env and holds the leader while it waits.

        Args:
            observations: Each robot's observation vector.
            inboxes: The protocol's messages per robot, when the caller took
                the robots' inboxes itself (the formation aids share the
                channel); ``None``: the protocol reads the env's inboxes.

        Returns:
            The robots that must stand still this step.
        """
        names = self._team.names
        rows = [observations.get(name) for name in names]
        if self.diagnosis is not None:
            self.diagnosis.observe(rows)
        lost = [row is not None and self._lost(row) for row in rows]
        if inboxes is None:
            mail = [row is not None and row[_INBOX] > 0 for row in rows]
        else:
            mail = [row is not None and bool(inboxes.get(names[i])) for i, row in enumerate(rows)]
        if not self._active and not any(lost[i] or mail[i] for i in range(len(rows))):
            self.idle_step(self.env.has_cycle)
            return frozenset()
        if inboxes is None:
            return frozenset(names[i] for i in self.busy_step(lost))
        return frozenset(names[i] for i in self.busy_step(lost, mail, inboxes))

    def commanded(self, actions: Mapping[str, np.ndarray]) -> None:
        """The actions chosen after :meth:`step` (``dynamic-diagnose``: its pan commands)."""
        if self.diagnosis is not None:
            self.diagnosis.commanded(self._team.names, actions)

    def busy_step(
        self,
        lost: Sequence[bool],
        mail: Sequence[bool] | None = None,
        inboxes: Mapping[str, Sequence[Message]] | None = None,
    ) -> list[int]:
        """:meth:`step` of a step known to be busy, from each robot's loss flag.

        For callers that already looked at every robot's observation (the
        batched runner checks all teams at once).

        Args:
            lost: Per robot in id order, whether its lost frames pass
                :attr:`big_loss` while it follows (what :meth:`step` reads
                from its observation).
            mail: Per robot, whether its inbox holds messages (``None``: read
                every inbox). A robot flagged without mail is not asked for
                messages: the caller vouches that its inbox is empty.
            inboxes: The robots' messages when the caller took their inboxes
                (see :meth:`step`); ``None``: read from the env.

        Returns:
            The ids of the robots that must stand still this step, ascending.
        """
        team, stats, env, order = self._team, self.stats, self.env, self._order
        if self._losses_first:
            # Ordered variants: a loss is judged on the edge the robot held when
            # it was observed, before this step's messages move it on.
            self._declare(lost)
            self._read(mail, inboxes)
        else:
            self._read(mail, inboxes)
            self._declare(lost)
        for robot in order:
            # tick() does nothing to a moving robot with an empty outbox
            if robot.state == WAITING or robot.outbox:
                robot.tick()
        waiting = [i for i, r in enumerate(order) if r.state == WAITING]
        if waiting:
            self._active = True
            wanted = self.robots[env.leader].state == WAITING
        else:
            self._active = any(r.outbox for r in order)
            wanted = False
        if wanted != self._holding:
            self._hold_leader(wanted)
        stats.cycle_steps += env.has_cycle
        stats.waiting_steps += len(waiting)
        busy = bool(waiting) or self._delivering()
        if busy and self._open_since is None:
            self._open_since = team.step
        elif not busy and self._open_since is not None:
            self._settle()
        team.step += 1
        return waiting

    def _read(
        self, mail: Sequence[bool] | None, inboxes: Mapping[str, Sequence[Message]] | None = None
    ) -> None:
        """Hand every robot (or the robots flagged with ``mail``) its messages."""
        if mail is None or True in mail:
            env = self.env
            for i, robot in enumerate(self._order):
                if mail is None or mail[i]:
                    box = (
                        env.receive(robot.name) if inboxes is None else inboxes.get(robot.name, ())
                    )
                    for message in box:
                        robot.handle(message)

    def _declare(self, lost: Sequence[bool]) -> None:
        """Robots flagged ``lost`` declare their loss, or note it while they wait.

        A loss seen on consecutive steps is one loss. A moving robot declares
        it, unless it resumed this very step (the observation predates its new
        edge); a waiting one passes a new loss to :meth:`RobotProtocol.saw_loss`.
        With ``adoption`` (timeout variants) the frames a robot lost while it
        waited do not count: "when a robot receives a message to wait it stops
        all its behaviors and waits. Thus it is impossible for it to lose its
        target at this period" (thesis, Section 4.1), so it declares only once
        it has lost more than ``big_loss`` frames since it resumed.
        """
        if True not in lost:
            return
        now = self._team.step
        grace = self._grace
        for i, robot in enumerate(self._order):
            if not lost[i]:
                continue
            fresh = robot.lost_at != now - 1
            robot.lost_at = now
            if robot.state == MOVING:
                # resumed this very step (grace 0), or within its grace after a wait
                if robot.resumed_at >= 0 and now - robot.resumed_at <= grace:
                    continue
                report = robot.lose
            elif fresh:
                report = robot.saw_loss
            else:
                continue
            edge = self._team.held_edge(robot.id)
            if edge is not None:
                if self.diagnosis is not None and robot.state == MOVING:
                    self._team.diagnoses[edge] = self.diagnosis.diagnose(edge)
                report(edge)

    def _delivering(self) -> bool:
        """``centralized``: whether the coordinator's last graph has yet to reach some robot."""
        if self.config.variant != "centralized":
            return False
        chief = self.robots[self._team.coordinator]
        return ("graph", chief.epoch) in chief.outbox

    def _hold_leader(self, wanted: bool) -> None:
        """Pause the env's leader while its instance waits; restore the pause it had."""
        if wanted and not self._holding:
            self._prior_pause = self.env.leader_paused
            self.env.pause_leader(True)
            self._holding = True
        elif not wanted and self._holding:
            self.env.pause_leader(self._prior_pause)
            self._holding = False

    def _settle(self) -> None:
        """No robot waits any more: count the switch and whether the graphs agree."""
        team, stats, env = self._team, self.stats, self.env
        if team.recomputed:
            agreed = self.graphs_agree()
            stats.switches += 1
            stats.disagreements += not agreed
            stats.events.append(
                SwitchEvent(
                    step=team.step,
                    start_step=self._open_since if self._open_since is not None else team.step,
                    initiators=tuple(team.initiators),
                    affected=tuple(team.names[v] for v in sorted(team.affected)),
                    assignment=FrozenMapping(env.assignment),
                    leader=env.leader,
                    agreed=agreed,
                )
            )
        self._open_since = None
        team.initiators, team.affected, team.recomputed = [], set(), False
