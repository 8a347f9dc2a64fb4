"""One team of a batch through the env's API: control graph, leader, messages.

:class:`TeamControls` is the part of the ``formation_v0`` API that acts on one
team: who follows whom (:attr:`~TeamControls.assignment`,
:meth:`~TeamControls.set_target`, :meth:`~TeamControls.set_leader`,
:meth:`~TeamControls.set_control_graph`), holding the leader
(:meth:`~TeamControls.pause_leader`), slowing it down
(:meth:`~TeamControls.set_leader_speed`) and the broadcast channel
(:meth:`~TeamControls.broadcast`, :meth:`~TeamControls.receive`). The
PettingZoo env is it for team 0 of a batch of one; :class:`TeamView` is it for
team ``b`` of any batch, which is how the switching protocol runs on every
team of a batched evaluation without knowing it is batched.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from formation_env.core.teams import TeamBatch
from formation_env.envs.control_state import ControlState
from formation_env.envs.options import EnvOptions
from formation_env.errors import ResetNeededError, ScenarioError
from formation_env.graphs.control import ControlGraph
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.world.channel import Message

__all__ = ["TeamControls", "TeamView"]


class TeamControls:
    """The one-team API over team :attr:`_team` of the batch :attr:`_core`.

    Subclasses set ``_core`` (a started or unstarted :class:`TeamBatch`),
    ``_team`` (the team index) and ``possible_agents``.
    """

    _core: TeamBatch
    _team: int
    possible_agents: list[str]

    @property
    def options(self) -> EnvOptions:
        """The options every team of the batch shares."""
        return self._core.options

    @property
    def monitoring_multigraph(self) -> MonitoringMultigraph:
        """The scenario's monitoring multi-graph."""
        return self._core.graphs.multigraph

    @property
    def _graph(self) -> ControlState:
        """This team's control-graph state."""
        return self._core.graphs.states[self._team]

    @property
    def leader(self) -> str:
        """Name of the current leader."""
        return self.possible_agents[int(self._core.graphs.leader[self._team])]

    @property
    def assignment(self) -> dict[str, tuple[str, str] | None]:
        """Each robot's current ``(target, sensor)`` by name; ``None`` for the leader."""
        return self._graph.assignment()

    @property
    def has_cycle(self) -> bool:
        """Whether some robots follow each other round (a cycle of targets, never legal).

        Kept up to date as edges change, so reading it every step costs nothing.
        """
        return bool(self._core.graphs.cyclic[self._team])

    @property
    def formation_positions(self) -> np.ndarray:
        """``(N, 2)`` the formation's robot positions in m, formation frame (x ahead, y left).

        The ideal place of robot ``i`` relative to the leader ``L`` in the
        leader's frame is ``formation_positions[i] - formation_positions[L]``.
        """
        positions: np.ndarray = self._core.start.copy()
        return positions

    def control_graph(self) -> ControlGraph:
        """The current assignment as a costed :class:`ControlGraph` (``legal`` tells if it is)."""
        return self._graph.control_graph()

    def set_target(self, agent: str, target: str, sensor: str | int | None = None) -> None:
        """Make ``agent`` follow ``target`` with ``sensor`` (default: its cheapest sensor for it).

        The edge need not be in the monitoring multi-graph (a robot may insist
        on a target it cannot see), nor keep the graph legal: protocols under
        message loss may produce cycles, and the env must be able to hold them.
        A new target starts a fresh loss count.

        Raises:
            ScenarioError: Unknown agent, target or sensor, or ``agent == target``.
        """
        v = self._graph.agent_id(agent, "agent")
        self._core.set_target(self._team, v, self._graph.agent_id(target, "target"), sensor)

    def set_leader(self, leader: str) -> None:
        """Make ``leader`` the leader: it stops following and drives the course from where it is.

        Raises:
            ScenarioError: Unknown agent, or its robot type says ``can_lead: false``.
        """
        self._core.set_leader(self._team, self._graph.agent_id(leader, "leader"))

    def set_control_graph(self, graph: ControlGraph) -> None:
        """Adopt every edge and the leader of ``graph``."""
        if graph.multigraph.names != self.monitoring_multigraph.names:
            raise ScenarioError("graph", "the control graph belongs to another scenario")
        if graph.leader != int(self._core.graphs.leader[self._team]):
            self.set_leader(self.possible_agents[graph.leader])
        names = self.possible_agents
        for v, (u, k) in enumerate(zip(graph.target, graph.sensor, strict=True)):
            if u is not None and k is not None:
                self.set_target(names[v], names[u], k)

    @property
    def leader_paused(self) -> bool:
        """Whether the leader's path follower is held (the leader stands still)."""
        return self._core.started and bool(self._core.paused[self._team])

    def pause_leader(self, paused: bool = True) -> None:
        """Hold the leader where it is (``True``) or let it drive on along the course.

        For protocols in which the whole team stops and waits (thesis Algorithm 7);
        a new leader inherits the hold. Ignored with ``leader_agent=True``, where
        the leader's actions drive it. Reset clears it.
        """
        if not isinstance(paused, bool):
            raise ScenarioError("paused", f"expected True or False, got {paused!r}")
        self._require_reset("pause_leader")
        self._core.set_paused(self._team, paused)

    @property
    def leader_speed(self) -> float:
        """Fraction of the course speed the leader drives at, in [0, 1] (1 before a reset)."""
        return float(self._core.leader_speed[self._team]) if self._core.started else 1.0

    def set_leader_speed(self, scale: float) -> None:
        """Drive the leader at ``scale`` times its course speed, ``scale`` in [0, 1].

        Both the path follower's forward speed (m/s) and turn rate (rad/s) are
        scaled, so the leader keeps to its path, only slower (formation
        feedback: a leader waiting for its followers). ``pause_leader`` still
        holds it; a new leader inherits the scale; reset restores 1. Ignored
        with ``leader_agent=True``.

        Raises:
            ScenarioError: ``scale`` not a number in [0, 1] (field ``scale``),
                or no reset yet.
        """
        if isinstance(scale, bool) or not isinstance(scale, int | float):
            raise ScenarioError("scale", f"expected a number in [0, 1], got {scale!r}")
        if not 0.0 <= scale <= 1.0:  # False for NaN too
            raise ScenarioError("scale", f"must lie in [0, 1], got {scale!r}")
        self._require_reset("set_leader_speed")
        self._core.set_leader_speed(self._team, float(scale))

    def broadcast(self, agent: str, payload: Any) -> None:
        """Send ``payload`` from ``agent`` to every other robot over the simulated channel."""
        name = self.possible_agents[self._graph.agent_id(agent, "agent")]
        self._require_reset("broadcast")
        self._core.channels[self._team].send(name, payload)

    def receive(self, agent: str) -> list[Message]:
        """Take the messages in ``agent``'s inbox (each robot sees only its own)."""
        name = self.possible_agents[self._graph.agent_id(agent, "agent")]
        self._require_reset("receive")
        return self._core.channels[self._team].receive(name)

    def _require_reset(self, what: str) -> None:
        if not self._core.started:
            raise ResetNeededError(what, "call reset() first")


class TeamView(TeamControls):
    """Team ``team`` of ``core`` through the one-team API (see :class:`TeamControls`)."""

    def __init__(self, core: TeamBatch, team: int) -> None:
        if not 0 <= team < core.num_teams:
            raise ScenarioError("team", f"expected a team index in [0, {core.num_teams})")
        self._core = core
        self._team = int(team)
        self.possible_agents = list(core.names)

    def __repr__(self) -> str:
        return f"TeamView(team={self._team} of {self._core.num_teams})"
