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
forward speed, turn rate, pan rate of the active sensor; a robot whose type
cannot reverse (``reverse: false``) stops instead of driving backwards, and the
space stays the same for it. Every live agent acts at every step, except the
leader, which may be left out (it then holds its pan): unless
``leader_agent=True`` its forward speed and turn rate come from its path
follower and are neither used nor checked. Values up to 1e-6 outside [-1, 1]
(float32 rounding of a squashed or clipped Gaussian policy) are clipped to the
box, as Stable-Baselines3 clips to the action space; a value further out, NaN
or infinite, an action of another shape, a missing or an unknown agent raise
:class:`~formation_env.errors.ScenarioError` naming the agent and the index
(see :mod:`formation_env.envs.actions`). The AEC form checks each action at its
own agent's ``step``.

Misuse: ``state()``, ``render()``, ``snapshot()``, ``step()`` and the channel
and leader controls before ``reset()`` (or ``step()`` after the episode ended)
raise :class:`~formation_env.errors.ResetNeededError`, which is Gymnasium's
``ResetNeeded``; an unknown agent name raises
:class:`~formation_env.errors.UnknownAgentError`, a ``KeyError`` listing the agents.

Observation (per agent): ``Box`` of 22 float32 values.

OBSERVATION_TABLE

Rewards: minus each follower's position error in metres (its distance from
where its current edge puts it relative to its target, in the leader's
frame); 0 for the leader. Episodes terminate when the leader finishes the
course and truncate after ``max_cycles`` steps. ``infos[agent]`` holds the
robot's target and sensor, loss counters (``frames_lost``, ``little_losses``,
``big_losses``), ``hidden_target_steps`` (steps so far whose target was in
range and in view but hidden by a body or an obstacle), active faults, and the
step's formation metrics; ``infos[agent]["team"]`` the team's connectivity,
leader, progress and ``collisions`` (contacts begun so far between robots or
with obstacles and walls, see :mod:`formation_env.core.events`).

Version History:
    * v0: initial release.
    * v0, issue 14 (no change to the dynamics; episodes with valid actions
      are unchanged, bit for bit): missing actions are an error instead of
      zeros; values within 1e-6 outside [-1, 1] are clipped instead of
      rejected; the leader's ignored forward speed and turn rate are not
      checked; the AEC form reports a bad action at its own agent; misuse
      before ``reset()`` raises ``ResetNeededError``, an unknown agent
      ``UnknownAgentError``; ``reset`` warns about (and ignores) option keys;
      robot names in frames no longer overlap (option ``render_labels``:
      ``all``, ``key`` or ``none``).
    * v0, reverse: a robot whose scenario type says ``reverse: false`` cannot
      drive backwards any more (a backward command stops it); episodes of
      robots that can reverse are unchanged, bit for bit.
    * v0, camera (no change to episodes): frames follow the team by default
      (option ``render_camera``: ``follow`` or ``arena``); edges are coloured
      by sensor, and :meth:`FormationEnv.annotate` shows who waits for a switch.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, ClassVar

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation_env.core.observe import observations, states
from formation_env.core.team import TeamControls
from formation_env.core.teams import TeamBatch
from formation_env.envs import layout
from formation_env.envs.actions import check_action, commands
from formation_env.envs.metrics import StepMetrics, step_infos
from formation_env.envs.options import EnvOptions, resolve_options
from formation_env.envs.snapshot import Snapshot
from formation_env.errors import ResetNeededError, ScenarioError, UnknownAgentError
from formation_env.scenario import Scenario
from formation_env.world.sensing import DETECTED

__all__ = ["FormationEnv"]

__doc__ = (__doc__ or "").replace("OBSERVATION_TABLE", layout.table())

FloatArray = npt.NDArray[np.float64]


class FormationEnv(TeamControls, ParallelEnv[str, np.ndarray, np.ndarray]):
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
        resolved: EnvOptions = resolve_options(scenario, course, render_mode, max_cycles, options)
        self.scenario: Scenario = resolved.scenario
        self.render_mode = render_mode
        # The env is the view of team 0 of a batch of one (the control-graph and
        # messaging API come from TeamControls).
        self._core = TeamBatch(resolved, 1)
        self._team = 0
        self._graphs = self._core.graphs
        self.possible_agents = list(self._core.names)
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self._start = self._core.start
        self._radii = self._core.radii
        self._arena = self._core.arena
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, (3,), dtype=np.float32) for a in self.possible_agents
        }
        self.observation_spaces = {a: layout.observation_space() for a in self.possible_agents}
        self.state_space = layout.state_space(len(self.possible_agents))
        self._renderer: Any = None
        self._trail: deque[FloatArray] = self._new_trail()
        self._notes: tuple[frozenset[str], int | None] = (frozenset(), None)
        types = self.scenario.robot_types.values()
        self._sensor_names = tuple(sorted({s.name for t in types for s in t.sensors}))

    # ----------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """The observation space of ``agent`` (the same for every agent).

        Raises:
            UnknownAgentError: No such agent (a :class:`KeyError`, listing the agents).
        """
        return self.observation_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        """The action space of ``agent``: forward speed, turn rate, pan rate in [-1, 1].

        Raises:
            UnknownAgentError: No such agent (a :class:`KeyError`, listing the agents).
        """
        return self.action_spaces[self._known(agent)]

    def check_action(self, agent: str, action: Any) -> np.ndarray:
        """``agent``'s action as :meth:`step` takes it: float64, clipped to [-1, 1].

        What the AEC form calls at each agent's own turn, so that a bad action
        is reported there. Values up to 1e-6 outside [-1, 1] are clipped; the
        leader's forward speed and turn rate are not checked (they are ignored
        unless ``leader_agent=True``).

        Raises:
            UnknownAgentError: No such agent.
            ScenarioError: Not three numbers, or a value that is not finite or
                lies further outside [-1, 1] (naming agent, index and value).
        """
        drives = self._index[self._known(agent)] != self._undriven()
        return check_action(agent, action, drives=drives)

    def _known(self, agent: str) -> str:
        if agent not in self._index:
            raise UnknownAgentError(
                "agent", f"unknown agent {agent!r}; agents are {self.possible_agents}"
            )
        return agent

    @property
    def np_random(self) -> np.random.Generator:
        """The episode's random generator (seeded by :meth:`reset`)."""
        if not self._core.started:
            self.reset()
        random = self._core._random[0]
        assert random is not None
        return random.episode

    # ------------------------------------------------------------------ reset
    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; the same ``seed`` gives the same episode, bit for bit.

        Every episode starts from the scenario's optimal control graph, the
        leader at the origin facing +x. ``options`` is there for the
        PettingZoo signature and takes no keys: the env's options are given
        when it is built. Keys are ignored with a warning, not rejected,
        because PettingZoo's API tests pass made-up ones.

        Raises:
            ScenarioError: ``seed`` is not ``None`` or a whole number >= 0
                (field ``seed``), or ``options`` is not a mapping (field ``options``).
        """
        if options is not None and not isinstance(options, Mapping):
            raise ScenarioError("options", f"expected a mapping or None, got {options!r}")
        if options:
            gymnasium.logger.warn(
                f"reset() takes no options, ignoring {sorted(map(str, options))}; "
                "pass the env's options when building it"
            )
        self._core.reset([seed])
        self.agents = list(self.possible_agents)
        self._trail = self._new_trail()
        self._notes = (frozenset(), None)
        if self._renderer is not None:
            self._renderer.camera.reset()
        observations = self._observations()
        infos = self._infos(self._core.metrics.team(0))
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
        """Advance one step of ``dt`` seconds with every agent's action.

        Raises:
            ResetNeededError: Before the first :meth:`reset`, or after the episode ended.
            ScenarioError: An action is missing, unknown or bad (see the module docstring).
        """
        if not self.agents:
            self._require_reset("step")
            raise ResetNeededError("step", "the episode is over; call reset()")
        core = self._core
        core._advance(self._commands(actions)[None])
        metrics = core.metrics.team(0)
        observations = self._observations()
        rewards = dict(zip(self.agents, (-metrics.position_error_m).tolist(), strict=True))
        done = bool(core.leaders.done[0])
        truncated = int(core._steps[0]) >= self.options.max_cycles
        terminations = dict.fromkeys(self.agents, done)
        truncations = dict.fromkeys(self.agents, truncated and not done)
        infos = self._infos(metrics)
        self._trail.append(core.world._positions[0].copy())
        if done or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ----------------------------------------------------------------- state
    def state(self) -> np.ndarray:
        """Global state for centralised training, in :attr:`state_space`.

        Per robot in id order the block of ``layout.STATE_PER_ROBOT`` (position,
        heading's cosine and sine, speed, turn rate, pan, detected, frames
        lost, target id), then the leader's id.
        """
        self._require_reset("state")
        state: np.ndarray = states(self._core)[0]
        return state

    # ---------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """Draw the world (pygame, imported on first use).

        Raises:
            ResetNeededError: Before the first :meth:`reset`.
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        self._require_reset("render")
        if self._renderer is None:
            from formation_env.envs.rendering import Renderer

            self._renderer = Renderer(
                self.render_mode,
                self.options.render_width,
                self.options.render_height,
                self.metadata["render_fps"],
                self.options.render_labels,
                self.options.render_camera,
            )
        frame: np.ndarray | None = self._renderer.render(self.snapshot())
        return frame

    def annotate(self, waiting: Iterable[str] = (), switches: int | None = None) -> None:
        """Show in frames who waits for a switch and the switches so far, until :meth:`reset`.

        A policy runs the switching protocol, not the env: frames show what it is told.
        """
        self._notes = (frozenset(self._known(a) for a in waiting), switches)

    def snapshot(self) -> Snapshot:
        """The current state as the renderer sees it."""
        self._require_reset("snapshot")
        core = self._core
        g = core.graphs.limits
        trails = (
            np.stack(self._trail, axis=1) if self._trail else np.zeros((len(self._radii), 0, 2))
        )
        step = int(core.steps[0])
        return Snapshot(
            names=tuple(self.possible_agents),
            positions=core.world.positions[0].copy(),
            headings=core.world.headings[0].copy(),
            radii=self._radii,
            pans=core.pans[0].copy(),
            fov=np.column_stack([g.fov_min[0], g.fov_max[0]]),
            ranges=np.column_stack([g.range_min[0], g.range_max[0]]),
            targets=core.graphs.targets[0].copy(),
            leader=int(core.graphs.leader[0]),
            detected=core.readings.detected[0].copy(),
            lost=core.frames_lost[0] > self.options.little_loss,
            faulty=np.array(self._fault_flags(), dtype=bool),
            obstacles=tuple(np.array(o.vertices) for o in self.options.course.obstacles),
            course=core.leaders.path(0),
            trails=trails,
            arena=self._arena,
            time=step * self.options.dt,
            step=step,
            title=f"{self.scenario.name} / {self.options.course.name}",
            sensors=tuple(sensor or "" for _, sensor in self._graph.edge_names),
            sensor_names=self._sensor_names,
            waiting=tuple(a in self._notes[0] for a in self.possible_agents),
            switches=self._notes[1],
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
    def _new_trail(self) -> deque[FloatArray]:
        """Past positions for drawing (at least the current one)."""
        return deque(maxlen=max(1, self.options.trail_length))

    def _fault_flags(self) -> list[bool]:
        faulty = {name for name, _, _ in self._core.faults[0].active_faults()}
        return [a in faulty for a in self.possible_agents]

    def _commands(self, actions: Mapping[str, Any]) -> FloatArray:
        """The step's actions as an ``(N, 3)`` array (see :mod:`formation_env.envs.actions`)."""
        return commands(actions, self.agents, self._index, self._undriven())

    def _undriven(self) -> int:
        """Id of the robot whose forward speed and turn rate are ignored (the leader), or -1."""
        return -1 if self.options.leader_agent else int(self._core.graphs.leader[0])

    def _observations(self) -> dict[str, np.ndarray]:
        out = observations(self._core)[0]
        return {a: out[i] for i, a in enumerate(self.agents)}

    def _infos(self, metrics: StepMetrics) -> dict[str, dict[str, Any]]:
        core = self._core
        faults: dict[str, list[tuple[str, str | None]]] = {}
        for name, kind, sensor in core.faults[0].active_faults() if core.has_faults else ():
            faults.setdefault(name, []).append((kind, sensor))
        team = {
            "connected": metrics.connected,
            "legal": metrics.legal,
            "leader": self.possible_agents[int(core.graphs.leader[0])],
            "progress": core.leaders.progress_of(0),
            "collisions": int(core.events.collisions[0]),
        }
        return step_infos(
            self.agents,
            self._graph.edge_names,
            core.sensing.flags[0, :, DETECTED],  # without building the whole Readings
            core.sensing.frames_lost[0],
            core.sensing.little[0],
            core.sensing.big[0],
            core.events.hidden_target_steps[0],
            faults,
            metrics,
            team,
        )
