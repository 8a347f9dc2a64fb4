"""Every team's control graph, as ``(B, N)`` arrays kept in step with per-team state.

Each team has its own :class:`~formation_env.envs.control_state.ControlState`
(who follows whom with which sensor, and what follows from it: desired
separations and bearings, the active sensors' limits, legality). Protocols
and policies change one team's graph at a time; :class:`TeamGraphs` then
copies that team's row into the batch arrays that sensing, metrics and
observations read. Nothing is recomputed while graphs stay as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from formation_env.envs.control_state import ControlState
from formation_env.graphs.control import ControlGraph, control_graph
from formation_env.graphs.multigraph import MonitoringMultigraph, monitoring_multigraph
from formation_env.scenario import LENGTH_UNITS, Scenario

__all__ = ["BatchLimits", "TeamGraphs"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BatchLimits:
    """Limits of every team's active sensors, ``(B, N)`` arrays (rad, rad, m).

    The batch form of :class:`~formation_env.world.sensing.SensorGeometry`;
    row ``b`` is team ``b``'s geometry.
    """

    pan_min: FloatArray
    pan_max: FloatArray
    fov_min: FloatArray
    fov_max: FloatArray
    range_min: FloatArray
    range_max: FloatArray

    def rows(self, rows: npt.NDArray[np.intp]) -> BatchLimits:
        """The limits of the teams ``rows`` only."""
        return BatchLimits(
            self.pan_min[rows],
            self.pan_max[rows],
            self.fov_min[rows],
            self.fov_max[rows],
            self.range_min[rows],
            self.range_max[rows],
        )


_LIMITS = ("pan_min", "pan_max", "fov_min", "fov_max", "range_min", "range_max")


class TeamGraphs:
    """The control graphs of ``num_teams`` teams of ``scenario``.

    Attributes:
        multigraph: The scenario's monitoring multi-graph.
        initial: The optimal control graph every episode starts from.
        start: ``(N, 2)`` formation positions, m.
        radii: ``(N,)`` body radii, m.
        states: Per team, its :class:`ControlState` (change it through the
            methods here, which keep the arrays in step).
        leader: ``(B,)`` leader id per team.
        targets: ``(B, N)`` target id per robot, -1 for the leader.
        sensors: ``(B, N)`` active sensor position per robot.
        follows: ``(B, N)`` whether each robot has a target.
        target_or_self: ``(B, N)`` target id, own id for the leader.
        desired: ``(B, N, 2)`` desired separation (m) and bearing (rad).
        offsets: ``(B, N, 2)`` formation offset of each target from its follower, m.
        legal: ``(B,)`` whether every follower has a path to the leader.
        cyclic: ``(B,)`` whether some robots follow each other round.
        limits: The active sensors' limits.
        static_obs: ``(B, N, 22)`` observation columns fixed by the graph.
        visibility: ``(B, N)`` factor of each robot's detection of its
            target by the target's colour through its active sensor (from
            ``target_factors``; 1 without them).
    """

    def __init__(
        self, scenario: Scenario, num_teams: int, target_factors: FloatArray | None = None
    ) -> None:
        self.multigraph: MonitoringMultigraph = monitoring_multigraph(scenario)
        self.initial: ControlGraph = control_graph(self.multigraph)
        self.names = list(self.multigraph.names)
        n = len(self.names)
        unit = LENGTH_UNITS[scenario.length_unit]
        self.start: FloatArray = self.multigraph.geometry.positions * unit
        self.radii: FloatArray = np.array(
            [float(scenario.robot_type(i).radius) * unit for i in range(n)]
        )
        self._template = ControlState(self.multigraph, self.start)
        self._template.adopt(self.initial)
        self.sensor_names = self._template.sensor_names
        b = num_teams
        self.states: list[ControlState] = [self._template.copy() for _ in range(b)]
        t = self._template
        self.leader = np.full(b, t.leader, dtype=np.int64)
        self.targets = np.repeat(t.targets[None], b, axis=0)
        self.sensors = np.repeat(t.sensors[None], b, axis=0)
        self.follows = np.repeat(t.follows[None], b, axis=0)
        self.target_or_self = np.repeat(t.target_or_self[None], b, axis=0)
        self.desired = np.repeat(t.desired[None], b, axis=0)
        self.offsets = np.repeat(t.offsets[None], b, axis=0)
        self.legal = np.full(b, t.legal, dtype=np.bool_)
        self.cyclic = np.full(b, t.cyclic, dtype=np.bool_)
        self.static_obs = np.repeat(t.static_obs[None], b, axis=0)
        self.limits = BatchLimits(
            *(np.repeat(getattr(t.geometry, name)[None], b, axis=0) for name in _LIMITS)
        )
        # Per observer, sensor and target (N, K, N); None: every factor is 1.
        self._factors = target_factors
        self.visibility: FloatArray = np.repeat(self._visibility(t)[None], b, axis=0)

    @property
    def num_teams(self) -> int:
        """Number of teams ``B``."""
        return len(self.states)

    def restart(self, team: int) -> None:
        """Give ``team`` the initial graph again (an episode's start)."""
        self.states[team] = self._template.copy()
        self._sync(team)

    def adopt(self, team: int, graph: ControlGraph) -> None:
        """Take every edge and the leader of ``graph`` for ``team``."""
        self.states[team].adopt(graph)
        self._sync(team)

    def set_target(self, team: int, v: int, u: int, sensor: str | int | None) -> None:
        """In ``team``, robot ``v`` follows ``u`` with ``sensor`` (default: its cheapest)."""
        if self.states[team].set_target(v, u, sensor):
            self._sync(team)

    def set_leader(self, team: int, v: int) -> None:
        """In ``team``, robot ``v`` leads and follows no one.

        Raises:
            ScenarioError: ``v``'s robot type says ``can_lead: false`` (field ``leader``).
        """
        self.states[team].set_leader(v)
        self._sync(team)

    def _sync(self, team: int) -> None:
        """Copy ``team``'s state into row ``team`` of the arrays."""
        s = self.states[team]
        self.leader[team] = s.leader
        self.targets[team] = s.targets
        self.sensors[team] = s.sensors
        self.follows[team] = s.follows
        self.target_or_self[team] = s.target_or_self
        self.desired[team] = s.desired
        self.offsets[team] = s.offsets
        self.legal[team] = s.legal
        self.cyclic[team] = s.cyclic
        self.static_obs[team] = s.static_obs
        for name in _LIMITS:
            getattr(self.limits, name)[team] = getattr(s.geometry, name)
        if self._factors is not None:
            self.visibility[team] = self._visibility(s)

    def _visibility(self, state: ControlState) -> FloatArray:
        """Each robot's colour factor for its target in ``state`` (the leader: its last robot's)."""
        n = len(self.names)
        if self._factors is None:
            return np.ones(n)
        # A robot without a target reads robot N - 1's, as the sensing kernel indexes it.
        target = np.where(state.targets >= 0, state.targets, n - 1)
        result: FloatArray = self._factors[np.arange(n), state.sensors, target]
        return result
