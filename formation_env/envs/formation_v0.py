"""``formation_v0``: robots keep a formation seeing each other only through their sensors.

A PettingZoo parallel environment. The agents are the robots of a scenario
(named as in it; they stay for the whole episode, whatever fails). The leader
drives a course with a built-in path follower (or by its actions, with
``leader_agent=True``); every follower sees the robot it follows only through
its active sensor: a pan-able field of view with range limits, blocked by robot
bodies and obstacles, detected with a probability that falls with distance
and differs by marker, and measured with noise (thesis Section 5.1).

The control graph (who follows whom, with which sensor) is part of the state:
it starts as the scenario's optimal graph and is read and changed through
:attr:`FormationEnv.assignment`, :meth:`FormationEnv.set_target`,
:meth:`FormationEnv.set_control_graph` and :meth:`FormationEnv.set_leader`;
each follower's desired separation and bearing come from its current edge.

Action (per agent): ``Box(-1, 1, (3,))``, scaled to the robot type's limits:
forward speed, turn rate, pan rate of the active sensor.

Observation (per agent): ``Box`` of 18 float32 values.

OBSERVATION_TABLE

Rewards: minus each follower's position error in metres (its distance from
where its current edge puts it relative to its target, in the leader's
frame); 0 for the leader. Episodes terminate when the leader finishes the
course and truncate after ``max_cycles`` steps. ``infos[agent]`` holds the
robot's target and sensor, loss counters (``frames_lost``, ``little_losses``,
``big_losses``), active faults, and the step's formation metrics.

Version History:
    * v0: initial release.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation_env.envs import layout
from formation_env.envs.control_state import ControlState
from formation_env.envs.metrics import StepMetrics, formation_metrics, step_infos
from formation_env.envs.options import EnvOptions, resolve_options
from formation_env.envs.snapshot import Snapshot
from formation_env.errors import ScenarioError
from formation_env.graphs.control import ControlGraph, control_graph
from formation_env.graphs.multigraph import MonitoringMultigraph, monitoring_multigraph
from formation_env.scenario import LENGTH_UNITS, Scenario
from formation_env.world.channel import BroadcastChannel, Message
from formation_env.world.courses import PathFollower, arena_for
from formation_env.world.faults import FaultState
from formation_env.world.physics import World
from formation_env.world.sensing import Readings, clip_pan, sense_unchecked

__all__ = ["FormationEnv"]

__doc__ = (__doc__ or "").replace("OBSERVATION_TABLE", layout.table())

FloatArray = npt.NDArray[np.float64]
_OBS = {f.name: i for i, f in enumerate(layout.OBSERVATION)}


class FormationEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """Robots in formation, following targets they can lose sight of (see module docstring).

    Build it with :func:`formation_env.parallel_env` (or :func:`formation_env.env`
    for the AEC form).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "formation_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | Path | Scenario = "aibo-diamond",
        course: Any = None,
        render_mode: str | None = None,
        max_cycles: int = 1500,
        **options: Any,
    ) -> None:
        """Build the env; see :class:`formation_env.envs.options.EnvOptions` for ``options``.

        Raises:
            ScenarioError: An unknown scenario, course or option, or a bad value.
        """
        self.options: EnvOptions = resolve_options(
            scenario, course, render_mode, max_cycles, options
        )
        opts = self.options
        self.scenario: Scenario = opts.scenario
        self.render_mode = render_mode
        self.possible_agents = list(self.scenario.names)
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.monitoring_multigraph: MonitoringMultigraph = monitoring_multigraph(self.scenario)
        self._initial_graph: ControlGraph = control_graph(self.monitoring_multigraph)
        n = len(self.possible_agents)
        unit = LENGTH_UNITS[self.scenario.length_unit]
        self._start = self.monitoring_multigraph.geometry.positions * unit
        self._radii = np.array([float(self.scenario.robot_type(i).radius) * unit for i in range(n)])
        self._max_rate = np.array([opts.dynamics[i].max_pan_rate for i in range(n)])
        self._max_speed = np.array([opts.dynamics[i].max_speed for i in range(n)])
        self._max_turn = np.array([opts.dynamics[i].max_turn_rate for i in range(n)])
        self._visibility = np.array(
            [
                opts.detection.marker_visibility.get(a, opts.detection.default_visibility)
                for a in self.possible_agents
            ]
        )
        self._arena = arena_for(opts.course, self._start - self._start[self._initial_graph.leader])
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, (3,), dtype=np.float32) for a in self.possible_agents
        }
        self.observation_spaces = {a: layout.observation_space() for a in self.possible_agents}
        self._renderer: Any = None
        self.np_random = np.random.default_rng()
        self._built = False
        self._has_faults = bool(opts.faults) or opts.random_faults is not None
        self._all_working = np.ones(n, dtype=bool)
        self._leader_paused = False
        self._graph = ControlState(self.monitoring_multigraph, self._start)
        self._graph.adopt(self._initial_graph)  # the control-graph API works before reset()

    # ----------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """The observation space of ``agent`` (the same for every agent)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The action space of ``agent``: forward speed, turn rate, pan rate in [-1, 1]."""
        return self.action_spaces[agent]

    # ---------------------------------------------------------- control graph
    @property
    def leader(self) -> str:
        """Name of the current leader."""
        return self.possible_agents[self._graph.leader]

    @property
    def assignment(self) -> dict[str, tuple[str, str] | None]:
        """Each robot's current ``(target, sensor)`` by name; ``None`` for the leader."""
        return self._graph.assignment()

    @property
    def has_cycle(self) -> bool:
        """Whether some robots follow each other round (a cycle of targets, never legal).

        Kept up to date as edges change, so reading it every step costs nothing.
        """
        return self._graph.cyclic

    @property
    def formation_positions(self) -> np.ndarray:
        """``(N, 2)`` the formation's robot positions in m, formation frame (x ahead, y left).

        The ideal place of robot ``i`` relative to the leader ``L`` in the
        leader's frame is ``formation_positions[i] - formation_positions[L]``.
        """
        positions: np.ndarray = self._start.copy()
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
        self._graph.set_target(v, self._graph.agent_id(target, "target"), sensor)
        if self._built:
            self._frames_lost[v] = 0
            self._last[v] = 0.0

    def set_leader(self, leader: str) -> None:
        """Make ``leader`` the leader: it stops following and drives the course from where it is."""
        v = self._graph.agent_id(leader, "leader")
        self._graph.set_leader(v)
        if self._built:
            offset = self._start[v] - self._start[self._initial_graph.leader]
            self._follower = PathFollower(self.options.course, offset, 0.0)
            self._follower.skip_to(self._pos[v])

    def set_control_graph(self, graph: ControlGraph) -> None:
        """Adopt every edge and the leader of ``graph``."""
        if graph.multigraph.names != self.monitoring_multigraph.names:
            raise ScenarioError("graph", "the control graph belongs to another scenario")
        if graph.leader != self._graph.leader:
            self.set_leader(self.possible_agents[graph.leader])
        names = self.possible_agents
        for v, (u, k) in enumerate(zip(graph.target, graph.sensor, strict=True)):
            if u is not None and k is not None:
                self.set_target(names[v], names[u], k)

    @property
    def leader_paused(self) -> bool:
        """Whether the leader's path follower is held (the leader stands still)."""
        return self._leader_paused

    def pause_leader(self, paused: bool = True) -> None:
        """Hold the leader where it is (``True``) or let it drive on along the course.

        For protocols in which the whole team stops and waits (thesis Algorithm 7);
        a new leader inherits the hold. Ignored with ``leader_agent=True``, where
        the leader's actions drive it. Reset clears it.
        """
        if not isinstance(paused, bool):
            raise ScenarioError("paused", f"expected True or False, got {paused!r}")
        self._leader_paused = paused

    # ------------------------------------------------------------- messaging
    def broadcast(self, agent: str, payload: Any) -> None:
        """Send ``payload`` from ``agent`` to every other robot over the simulated channel."""
        self._channel.send(self.possible_agents[self._graph.agent_id(agent, "agent")], payload)

    def receive(self, agent: str) -> list[Message]:
        """Take the messages in ``agent``'s inbox (each robot sees only its own)."""
        return self._channel.receive(self.possible_agents[self._graph.agent_id(agent, "agent")])

    # ------------------------------------------------------------------ reset
    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; the same ``seed`` gives the same episode, bit for bit.

        Every episode starts from the scenario's optimal control graph, the
        leader at the origin facing +x. ``options`` is accepted for the
        PettingZoo signature and not used yet.
        """
        if seed is not None or not self._built:
            self.np_random = np.random.default_rng(seed)
        self._rng_sense, self._rng_fault, self._rng_channel = self.np_random.spawn(3)
        opts = self.options
        n = len(self.possible_agents)
        graph = self._initial_graph
        start = self._start - self._start[graph.leader]
        self._world = World(
            positions=start,
            headings=np.zeros(n),
            radii=self._radii,
            dynamics=opts.dynamics,
            obstacles=opts.course.obstacles,
            arena=self._arena,
            dt=opts.dt,
        )
        self._graph.adopt(self._initial_graph)
        self._pans = np.clip(
            self._graph.desired[:, 1], self._graph.geometry.pan_min, self._graph.geometry.pan_max
        )
        self._pans[self._graph.targets < 0] = 0.0
        self._pos, self._head = self._world.positions, self._world.headings
        self._follower = PathFollower(opts.course, np.zeros(2), 0.0)
        self._faults = FaultState(
            self.possible_agents,
            self._graph.sensor_names,
            opts.faults,
            opts.random_faults,
            self._rng_fault,
            opts.dt,
        )
        self._channel = BroadcastChannel(self.possible_agents, opts.channel, self._rng_channel)
        self._frames_lost = np.zeros(n, dtype=np.int64)
        self._little = np.zeros(n, dtype=np.int64)
        self._big = np.zeros(n, dtype=np.int64)
        self._last = np.zeros((n, 2))
        self._detector = np.ones((n, n), dtype=bool)  # per (observer, target): fired last frame
        self._step = 0
        self._leader_paused = False
        self._trail: list[FloatArray] = []
        self._built = True
        self.agents = list(self.possible_agents)
        self._readings = self._sense()
        self._update_losses(self._readings)
        observations = self._observations(self._readings)
        infos = self._infos(self._readings, self._metrics())
        if self.render_mode == "human":
            self.render()
        return observations, infos

    # ------------------------------------------------------------------- step
    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Advance one step of ``dt`` seconds with every agent's action."""
        if not self.agents:
            raise ScenarioError("step", "the episode is over; call reset()")
        command = self._commands(actions)
        opts = self.options
        self._channel.step()
        time = self._step * opts.dt
        if self._has_faults:
            self._faults.step(time, self._pans, self._graph.sensors)
            self._channel.set_muted(self._faults.muted())
        forward = command[:, 0] * self._max_speed
        turn = command[:, 1] * self._max_turn
        if not opts.leader_agent:
            lead = self._graph.leader
            if self._leader_paused:
                forward[lead] = turn[lead] = 0.0
            else:
                forward[lead], turn[lead] = self._follower.command(
                    self._pos[lead], float(self._head[lead])
                )
        self._pans = clip_pan(
            self._pans,
            command[:, 2] * self._max_rate,
            opts.dt,
            self._graph.geometry,
            self._max_rate,
        )
        if self._has_faults:
            stuck = self._faults.stuck_pan()
            self._pans = np.where(np.isnan(stuck), self._pans, stuck)
        self._world.advance(forward, turn)
        self._pos, self._head = self._world.positions, self._world.headings
        self._step += 1
        readings = self._sense()
        self._readings = readings
        self._update_losses(readings)
        metrics = self._metrics()
        observations = self._observations(readings)
        rewards = dict(zip(self.agents, (-metrics.position_error_m).tolist(), strict=True))
        done = bool(self._follower.done)
        truncated = self._step >= opts.max_cycles
        terminations = dict.fromkeys(self.agents, done)
        truncations = dict.fromkeys(self.agents, truncated and not done)
        infos = self._infos(readings, metrics)
        if len(self._trail) >= opts.trail_length:
            self._trail.pop(0)
        self._trail.append(self._pos)
        if done or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ----------------------------------------------------------------- state
    def state(self) -> np.ndarray:
        """Global state for centralised training (see ``layout.STATE_PER_ROBOT``)."""
        w = self._world
        r = self._readings
        pos, head = w.positions, w.headings
        blocks = np.column_stack(
            [
                pos[:, 0],
                pos[:, 1],
                np.cos(head),
                np.sin(head),
                w.speeds,
                w.turn_rates,
                self._pans,
                r.detected.astype(np.float64),
                self._frames_lost,
                self._graph.targets,
            ]
        )
        return np.append(blocks.ravel(), self._graph.leader).astype(np.float32)

    # ---------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """Draw the world (pygame, imported on first use)."""
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self._renderer is None:
            from formation_env.envs.rendering import Renderer

            self._renderer = Renderer(
                self.render_mode,
                self.options.render_width,
                self.options.render_height,
                self.metadata["render_fps"],
            )
        frame: np.ndarray | None = self._renderer.render(self.snapshot())
        return frame

    def snapshot(self) -> Snapshot:
        """The current state as the renderer sees it."""
        w = self._world
        g = self._graph.geometry
        trails = (
            np.stack(self._trail, axis=1) if self._trail else np.zeros((len(self._radii), 0, 2))
        )
        return Snapshot(
            names=tuple(self.possible_agents),
            positions=w.positions,
            headings=w.headings,
            radii=self._radii,
            pans=self._pans.copy(),
            fov=np.column_stack([g.fov_min, g.fov_max]),
            ranges=np.column_stack([g.range_min, g.range_max]),
            targets=self._graph.targets.copy(),
            leader=self._graph.leader,
            detected=self._readings.detected.copy(),
            lost=self._frames_lost > self.options.little_loss,
            faulty=np.array(self._fault_flags(), dtype=bool),
            obstacles=tuple(np.array(o.vertices) for o in self.options.course.obstacles),
            course=np.asarray(self._follower.path, dtype=np.float64),
            trails=trails,
            arena=self._arena,
            time=self._step * self.options.dt,
            step=self._step,
            title=f"{self.scenario.name} / {self.options.course.name}",
        )

    def close(self) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # -------------------------------------------------------------- internals
    def _fault_flags(self) -> list[bool]:
        faulty = {name for name, _, _ in self._faults.active_faults()}
        return [a in faulty for a in self.possible_agents]

    def _commands(self, actions: Mapping[str, Any]) -> FloatArray:
        """Actions as an ``(N, 3)`` array; agents without an action stand still."""
        unknown = actions.keys() - self._index.keys()
        if unknown:
            name = sorted(map(str, unknown))[0]
            raise ScenarioError(
                "actions", f"unknown agent {name!r}; agents are {self.possible_agents}"
            )
        command = np.zeros((len(self.possible_agents), 3))
        try:
            for agent, action in actions.items():
                command[self._index[agent]] = action
        except (ValueError, TypeError):
            pass  # reported below, naming the agent
        else:
            if np.isfinite(command).all() and (np.abs(command) <= 1.0).all():
                return command
        for agent, action in actions.items():
            value = np.asarray(action, dtype=np.float64)
            if value.shape != (3,):
                raise ScenarioError(
                    f"actions[{agent!r}]", f"expected shape (3,), got {value.shape}"
                )
            if not np.all(np.isfinite(value)) or np.any(np.abs(value) > 1.0):
                raise ScenarioError(
                    f"actions[{agent!r}]", f"must lie in [-1, 1], got {value.tolist()}"
                )
        raise AssertionError("unreachable: some action was invalid")  # pragma: no cover

    def _sense(self) -> Readings:
        geometry = self._graph.geometry
        bursty = self.options.detection.miss_correlation > 0.0
        if bursty:
            rows = np.flatnonzero(self._graph.targets >= 0)
            pairs = (rows, self._graph.targets[rows])
            previous = np.ones(len(self._pos), dtype=bool)
            previous[rows] = self._detector[pairs]
        readings = sense_unchecked(
            self._pos,
            self._head,
            self._pans,
            geometry,
            self._graph.targets,
            self.options.segments,
            self._faults.working(self._graph.sensors) if self._has_faults else self._all_working,
            self._visibility,
            self.options.detection,
            self._rng_sense,
            geometry.body_radius,
            previous if bursty else None,
        )
        if bursty:
            self._detector[pairs] = readings.detector[rows]
        return readings

    def _update_losses(self, readings: Readings) -> None:
        seen = readings.detected
        following = self._graph.targets >= 0
        self._frames_lost = np.where(seen | ~following, 0, self._frames_lost + 1)
        opts = self.options
        self._little += (self._frames_lost == opts.little_loss + 1) & following
        self._big += (self._frames_lost == opts.big_loss + 1) & following
        self._last[seen, 0] = readings.distance[seen]
        self._last[seen, 1] = readings.bearing[seen]

    def _metrics(self) -> StepMetrics:
        opts = self.options
        return formation_metrics(
            self._pos,
            float(self._head[self._graph.leader]),
            self._graph.target_or_self,
            self._graph.follows,
            self._graph.offsets,
            self._graph.desired,
            leader=self._graph.leader,
            connected=self._graph.legal
            and bool(np.all(self._frames_lost[self._graph.follows] <= opts.big_loss)),
            legal=self._graph.legal,
            distance_tolerance=opts.distance_tolerance,
            angle_tolerance=opts.angle_tolerance,
        )

    def _observations(self, readings: Readings) -> dict[str, np.ndarray]:
        seen = readings.detected
        obs = self._graph.static_obs.copy()
        obs[:, _OBS["detected"]] = seen
        obs[:, _OBS["separation"]] = np.where(seen, readings.distance, 0.0)
        obs[:, _OBS["bearing"]] = np.where(seen, readings.bearing, 0.0)
        obs[:, _OBS["pan"]] = self._pans
        obs[:, _OBS["frames_lost"]] = self._frames_lost
        obs[:, _OBS["speed"]] = self._world.speeds
        obs[:, _OBS["turn_rate"]] = self._world.turn_rates
        obs[:, _OBS["inbox"]] = self._channel.pending_counts()
        obs[:, _OBS["last_separation"]] = self._last[:, 0]
        obs[:, _OBS["last_bearing"]] = self._last[:, 1]
        out = obs.astype(np.float32)
        return {a: out[i] for i, a in enumerate(self.agents)}

    def _infos(self, readings: Readings, metrics: StepMetrics) -> dict[str, dict[str, Any]]:
        faults: dict[str, list[tuple[str, str | None]]] = {}
        for name, kind, sensor in self._faults.active_faults() if self._has_faults else ():
            faults.setdefault(name, []).append((kind, sensor))
        team = {
            "connected": metrics.connected,
            "legal": metrics.legal,
            "leader": self.leader,
            "progress": self._follower.progress,
        }
        return step_infos(
            self.agents,
            self._graph.edge_names,
            readings.detected,
            self._frames_lost,
            self._little,
            self._big,
            faults,
            metrics,
            team,
        )
