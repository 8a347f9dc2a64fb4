"""The env's control graph: the leader, each follower's target and sensor.

It is part of the env's state (the switching protocol and learned policies
change it while the episode runs) and everything that depends only on it is
recomputed here when it changes, not on every step: each follower's desired
separation and bearing (from its edge in the formation), the active sensors'
limits, whether the graph is legal, and the constant part of the observations.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.envs import layout
from formation_env.errors import ScenarioError, UnknownAgentError
from formation_env.graphs.control import (
    ControlGraph,
    evaluate_control_graph,
    has_cycle,
    resolve_leader,
)
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.world.sensing import SensorGeometry

__all__ = ["ControlState"]

FloatArray = npt.NDArray[np.float64]


class ControlState:
    """Who follows whom with which sensor, and what follows from it.

    Attributes:
        leader: Leader id.
        targets: ``(N,)`` target id per robot, -1 for the leader.
        sensors: ``(N,)`` active sensor position per robot.
        desired: ``(N, 2)`` desired separation (m) and bearing (rad) of each edge.
        follows: ``(N,)`` whether each robot has a target.
        target_or_self: ``(N,)`` target id, own id for the leader.
        offsets: ``(N, 2)`` formation offset of each target from its follower, m.
        legal: Whether every follower has a path to the leader.
        cyclic: Whether some robots follow each other round (a cycle of targets).
        geometry: Limits of the active sensors.
        static_obs: ``(N, len(OBSERVATION))`` observation columns that depend
            only on the graph (other columns are zero).
        edge_names: Per robot, ``(target name, sensor name)`` or ``(None, None)``.
    """

    def __init__(self, multigraph: MonitoringMultigraph, start: FloatArray) -> None:
        """Track the graph of ``multigraph``'s team placed at ``start`` (``(N, 2)`` m)."""
        self.multigraph = multigraph
        self.names = list(multigraph.names)
        self.index = {name: i for i, name in enumerate(self.names)}
        scenario = multigraph.scenario
        self.sensor_names = [
            [s.name for s in scenario.robot_type(i).sensors] for i in range(len(self.names))
        ]
        self._start = start

    def adopt(self, graph: ControlGraph) -> None:
        """Take every edge and the leader of ``graph``.

        Raises:
            ScenarioError: Its leader's robot type says ``can_lead: false`` (field ``leader``).
        """
        resolve_leader(self.multigraph, graph.leader)
        n = len(self.names)
        self.leader = graph.leader
        self.targets = np.array([-1 if u is None else u for u in graph.target], dtype=np.int64)
        self.sensors = np.array([0 if k is None else k for k in graph.sensor], dtype=np.int64)
        self.desired = np.zeros((n, 2))
        for v in range(n):
            if self.targets[v] >= 0:
                self.desired[v] = self._edge_geometry(v, int(self.targets[v]))
        self._changed()

    def copy(self) -> ControlState:
        """An independent copy (a new episode starts from a copy of the initial graph)."""
        other = copy.copy(self)
        other.targets = self.targets.copy()
        other.sensors = self.sensors.copy()
        other.desired = self.desired.copy()
        return other

    def agent_id(self, name: Any, field: str) -> int:
        """Id of the robot called ``name``; raises naming ``field`` when there is none."""
        if name not in self.index:
            raise UnknownAgentError(field, f"unknown agent {name!r}; agents are {self.names}")
        return self.index[name]

    def set_target(self, v: int, u: int, sensor: str | int | None) -> bool:
        """Robot ``v`` follows ``u`` with ``sensor`` (default: its cheapest sensor for ``u``).

        Returns whether the graph changed: re-taking the current edge (as a
        protocol does to restart a loss count) leaves everything as it was.
        """
        if u == v:
            raise ScenarioError("target", f"{self.names[v]} cannot follow itself")
        k = self._sensor_id(v, u, sensor)
        if self.targets[v] == u and self.sensors[v] == k:
            return False
        self.targets[v] = u
        self.sensors[v] = k
        self.desired[v] = self._edge_geometry(v, u)
        self._changed()
        return True

    def set_leader(self, v: int) -> None:
        """Robot ``v`` leads and follows no one.

        Raises:
            ScenarioError: ``v``'s robot type says ``can_lead: false`` (field ``leader``).
        """
        resolve_leader(self.multigraph, v)
        self.leader = v
        self.targets[v] = -1
        self._changed()

    def assignment(self) -> dict[str, tuple[str, str] | None]:
        """Each robot's ``(target, sensor)`` by name; ``None`` for the leader."""
        return {
            name: None if edge[0] is None or edge[1] is None else (edge[0], edge[1])
            for name, edge in zip(self.names, self.edge_names, strict=True)
        }

    def control_graph(self) -> ControlGraph:
        """The assignment as a costed :class:`ControlGraph` (``legal`` tells if it is)."""
        chosen: dict[int | str, tuple[int | str, int | str]] = {
            v: (int(u), int(k))
            for v, (u, k) in enumerate(zip(self.targets, self.sensors, strict=True))
            if u >= 0
        }
        return evaluate_control_graph(self.multigraph, chosen, self.leader)

    def _sensor_id(self, v: int, u: int, sensor: str | int | None) -> int:
        names = self.sensor_names[v]
        if sensor is None:
            # pair_minimum holds, per pair, the first sensor among the cheapest.
            s, t, _, k = self.multigraph.pair_minimum
            match = np.flatnonzero((s == v) & (t == u))
            return int(k[match[0]]) if len(match) else 0
        if isinstance(sensor, str):
            if sensor not in names:
                raise ScenarioError("sensor", f"{self.names[v]} has no sensor {sensor!r}")
            return names.index(sensor)
        if not 0 <= int(sensor) < len(names):
            raise ScenarioError("sensor", f"sensor index {sensor} out of range 0..{len(names) - 1}")
        return int(sensor)

    def _edge_geometry(self, v: int, u: int) -> tuple[float, float]:
        """Desired separation (m) and bearing (rad) of edge v -> u, from the formation."""
        dx, dy = self._start[u] - self._start[v]
        return math.hypot(dx, dy), math.atan2(dy, dx)

    def _changed(self) -> None:
        """Recompute what depends only on the control graph."""
        n = len(self.names)
        self.geometry = SensorGeometry.from_scenario(
            self.multigraph.scenario, self.sensors.tolist()
        )
        self.follows = self.targets >= 0
        self.target_or_self = np.where(self.follows, self.targets, np.arange(n))
        want_d, want_b = self.desired[:, 0], self.desired[:, 1]
        self.offsets = np.column_stack([want_d * np.cos(want_b), want_d * np.sin(want_b)])
        self.legal = self.control_graph().legal
        self.cyclic = has_cycle(self.targets.tolist())
        g = self.geometry
        static = np.zeros((n, len(layout.OBSERVATION)))
        for name, column in (
            ("desired_separation", want_d),
            ("desired_bearing", want_b),
            ("has_target", self.follows),
            ("is_leader", np.arange(n) == self.leader),
            ("pan_min", g.pan_min),
            ("pan_max", g.pan_max),
            ("fov_min", g.fov_min),
            ("fov_max", g.fov_max),
        ):
            static[:, layout.obs_index(name)] = column
        self.static_obs = static
        self.edge_names: list[tuple[str | None, str | None]] = [
            (None, None) if u < 0 else (self.names[u], self.sensor_names[v][k])
            for v, (u, k) in enumerate(
                zip(self.targets.tolist(), self.sensors.tolist(), strict=True)
            )
        ]
