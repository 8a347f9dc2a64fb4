"""The simulation core: ``B`` teams of one scenario advanced together on ``(B, N)`` arrays.

:class:`TeamBatch` owns everything that changes in an episode, for every
team of a batch: poses and velocities (one pymunk space per team, see
:class:`~formation_env.world.batch_physics.BatchWorld`), sensor pans, the
control graph as arrays (target and sensor per robot, with what follows from
them), loss counters, hidden-target and collision counts
(:class:`~formation_env.core.events.EpisodeEvents`), faults, the broadcast
channel, the detectors' burst state, and one family of random generators per
team. Sensing, losses, metrics and observations are computed once for the
whole batch, element by element, so that **team b of a batch reset with seed
s is bit for bit the team of a batch of one reset with seed s**, whatever the
batch size and whatever the other teams do. The PettingZoo env
(``formation_v0``) is the view of a batch of one; the vector envs are views
of larger batches.

The sensing step and the loss counts are :class:`~formation_env.core.sensing.BatchSensing`'s
(``batch.sensing``); this class owns the rest and the episode's lifecycle.

Event-driven parts stay per team and cost nothing while nothing happens:
the channel delivers messages only when some are in flight, faults are
stepped only when the options have any, and a team's control-graph arrays
are recomputed only when its graph changes.

No Gymnasium or PettingZoo here. Units are SI (metres, radians, seconds).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.core.events import EpisodeEvents
from formation_env.core.graphs import TeamGraphs
from formation_env.core.leaders import LeaderPaths
from formation_env.core.measures import TeamMetrics
from formation_env.core.sensing import BatchSensing
from formation_env.core.views import BatchViews
from formation_env.envs.options import EnvOptions, team_markers
from formation_env.errors import ScenarioError
from formation_env.kernels.drive import move_pans, split_commands
from formation_env.kernels.steps import generator_list
from formation_env.world.batch_physics import BatchWorld
from formation_env.world.channel import BroadcastChannel
from formation_env.world.contacts import ObstacleShapes
from formation_env.world.courses import PathFollower, arena_for
from formation_env.world.detection import marker_factors
from formation_env.world.faults import FaultState
from formation_env.world.physics import World
from formation_env.world.sensing import Readings, marker_visibility

__all__ = ["TeamBatch", "TeamRandom"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass
class TeamRandom:
    """One team's random generators: the episode's, and the three spawned from it.

    A reset with a seed starts ``episode`` afresh; a reset without one goes
    on from it. ``sense`` feeds detection and noise, ``fault`` random faults,
    ``channel`` message loss: three streams, so that none depends on another.
    """

    episode: np.random.Generator
    sense: np.random.Generator
    fault: np.random.Generator
    channel: np.random.Generator


class TeamBatch(BatchViews):
    """``num_teams`` teams of the scenario of ``options``, advanced together.

    Args:
        options: The validated options (:func:`formation_env.envs.options.resolve_options`).
        num_teams: ``B`` (>= 1).

    Raises:
        ScenarioError: ``num_teams`` is not a whole number >= 1.

    Call :meth:`reset` before :meth:`advance`. Arrays read through the
    properties are read-only views of the current state, shaped
    ``(B, N, ...)`` with robots in the scenario's id order.
    """

    def __init__(self, options: EnvOptions, num_teams: int) -> None:
        if isinstance(num_teams, bool) or not isinstance(num_teams, int | np.integer):
            raise ScenarioError("num_envs", f"expected a whole number >= 1, got {num_teams!r}")
        if num_teams < 1:
            raise ScenarioError("num_envs", f"expected a whole number >= 1, got {num_teams!r}")
        self.options = options
        self.num_teams = b = int(num_teams)
        colours = team_markers(options.scenario)
        factors = marker_factors(options.scenario, marker_visibility(options.detection, colours))
        self.graphs = TeamGraphs(options.scenario, b, factors)
        self.names: tuple[str, ...] = tuple(self.graphs.names)
        self.n = n = len(self.names)
        dyn = options.dynamics
        self.radii: FloatArray = self.graphs.radii
        self.can_reverse = np.array(options.can_reverse, dtype=np.bool_)
        self.max_speed = np.array([dyn[i].max_speed for i in range(n)])
        self.max_turn = np.array([dyn[i].max_turn_rate for i in range(n)])
        self.max_pan_rate = np.array([dyn[i].max_pan_rate for i in range(n)])
        self.markers = colours
        self.segments = options.segments
        self.start: FloatArray = self.graphs.start
        lead = self.graphs.initial.leader
        self.arena = arena_for(options.course, self.start - self.start[lead])
        self.has_faults = bool(options.faults) or options.random_faults is not None
        self.sensing = BatchSensing(options, self.graphs, self.radii, self.segments)
        self._random: list[TeamRandom | None] = [None] * b
        self._built = False
        self._rng_list: Any = None
        self.world: BatchWorld
        # Hidden-target steps and contacts begun, counted after every step.
        shapes = ObstacleShapes.of(options.course.obstacles, self.arena)
        self.events = EpisodeEvents(shapes, self.radii, b)

    # ------------------------------------------------------------------ reset
    def reset(
        self, seeds: Sequence[int | None] | None = None, teams: Sequence[int] | None = None
    ) -> None:
        """Start a new episode in ``teams`` (default: all), team ``teams[k]`` with ``seeds[k]``.

        A team reset with seed ``s`` gets a fresh ``numpy.random.default_rng(s)``;
        with ``None`` it goes on from its last generator (a fresh unseeded
        one at the first reset). The other teams are untouched.

        Raises:
            ScenarioError: ``seeds`` and ``teams`` differ in length, a team
                index is out of range, or a seed is not a whole number >= 0.
        """
        rows = list(range(self.num_teams)) if teams is None else [int(t) for t in teams]
        if any(not 0 <= t < self.num_teams for t in rows):
            raise ScenarioError("teams", f"indices must lie in [0, {self.num_teams}), got {rows}")
        if seeds is None:
            seeds = [None] * len(rows)
        if len(seeds) != len(rows):
            raise ScenarioError("seed", f"expected {len(rows)} seeds, got {len(seeds)}")
        for s in seeds:
            if s is not None and (
                isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0
            ):
                raise ScenarioError("seed", f"expected a whole number >= 0 or None, got {s!r}")
        if not self._built:
            if sorted(rows) != list(range(self.num_teams)):
                raise ScenarioError("teams", "the first reset must start every team")
            self._allocate()
        opts = self.options
        graph = self.graphs.initial
        start = self.start - self.start[graph.leader]
        for t, seed in zip(rows, seeds, strict=True):
            previous = self._random[t]
            episode = (
                np.random.default_rng(seed)
                if seed is not None or previous is None
                else previous.episode
            )
            sense, fault, channel = episode.spawn(3)
            if self._rng_list is not None and previous is not None:
                # The compiled draws read the generator the list holds: it takes
                # the new stream's state (putting a new one in costs 100 times more).
                held = previous.sense
                held.bit_generator.state = sense.bit_generator.state
                sense = held
            self._random[t] = TeamRandom(episode, sense, fault, channel)
            world = World(
                positions=start,
                headings=np.zeros(self.n),
                radii=self.radii,
                dynamics=opts.dynamics,
                obstacles=opts.course.obstacles,
                arena=self.arena,
                dt=opts.dt,
                reverse=self.can_reverse,
            )
            if self._built:
                self.world.replace(t, world)
            else:
                self._new_worlds.append(world)
            self.graphs.restart(t)
            self.leaders.set(t, PathFollower(opts.course, np.zeros(2), 0.0))
            self.faults[t] = FaultState(
                self.names,
                self.graphs.sensor_names,
                opts.faults,
                opts.random_faults,
                fault,
                opts.dt,
                self.markers,
            )
            self.channels[t] = BroadcastChannel(self.names, opts.channel, channel)
        if not self._built:
            self.world = BatchWorld(self._new_worlds)
            del self._new_worlds
            self._built = True
        g = self.graphs
        idx = np.asarray(rows)
        pans = np.clip(g.desired[idx, :, 1], g.limits.pan_min[idx], g.limits.pan_max[idx])
        pans[g.targets[idx] < 0] = 0.0
        self._pans[idx] = pans
        self.sensing.restart(idx)
        self._steps[idx] = 0
        self._paused[idx] = False
        self._speed_scale[idx] = 1.0
        self._sense(idx)
        self.events.restart(idx, self.world._positions, self.sensing.flags)

    def _allocate(self) -> None:
        b, n = self.num_teams, self.n
        self._new_worlds: list[World] = []
        self.leaders = LeaderPaths(self.options.course, b)
        self.faults: list[FaultState] = [None] * b  # type: ignore[list-item]
        self.channels: list[BroadcastChannel] = [None] * b  # type: ignore[list-item]
        self._pans = np.zeros((b, n))
        self._steps = np.zeros(b, dtype=np.int64)
        self._paused = np.zeros(b, dtype=np.bool_)
        self._speed_scale = np.ones(b)  # fraction of the course speed each leader drives at
        self._free = np.zeros((0, 0))  # no head is stuck (move_pans' "none")
        self._no_messages = np.zeros((b, n), dtype=np.int64)

    # ------------------------------------------------------------------ step
    def advance(self, commands: FloatArray, running: BoolArray | None = None) -> Readings:
        """Advance every team (or the teams ``running``) one step of ``dt`` seconds.

        Args:
            commands: ``(B, N, 3)`` finite float64 actions in [-1, 1]: forward
                speed, turn rate and pan rate as fractions of each robot's
                limits (the leader's first two are replaced by its path
                follower unless ``options.leader_agent``). Not checked here:
                the front ends check what users give them.
            running: ``(B,)`` bool, the teams to advance (default: all). The
                others stand still in simulated time: their world, pans, step
                counters, faults, channels, sensing draws and events are
                untouched (their rows of ``commands`` are ignored), so a
                team's episode is the same whichever teams step with it.

        Returns:
            The readings of every team (those of the teams not advanced are
            their last step's).
        """
        self._advance(commands, running)
        return self.readings

    def _advance(self, commands: FloatArray, running: BoolArray | None = None) -> None:
        """:meth:`advance` without building the readings (the front ends read the arrays)."""
        opts = self.options
        rows = None if running is None or running.all() else np.flatnonzero(running)
        teams = range(self.num_teams) if rows is None else rows.tolist()
        for t in teams:
            self.channels[t].step()
        if self.has_faults:
            for t in teams:
                faults = self.faults[t]
                faults.step(float(self._steps[t]) * opts.dt, self._pans[t], self.graphs.sensors[t])
                self.channels[t].set_muted(faults.muted())
        b, n = self.num_teams, self.n
        forward, turn, rates = np.empty((b, n)), np.empty((b, n)), np.empty((b, n))
        split_commands(
            commands, self.max_speed, self.max_turn, self.max_pan_rate, forward, turn, rates
        )
        if not opts.leader_agent:
            self._drive_leaders(forward, turn, None if rows is None else running)
        stuck = self._free
        if self.has_faults:
            sensors = self.graphs.sensors
            stuck = np.stack([f.stuck_pan(sensors[t]) for t, f in enumerate(self.faults)])
        # What clip_pan does (the one home of the rule), without its argument checks.
        pans = np.empty_like(self._pans)
        limits = self.graphs.limits
        move_pans(
            self._pans,
            rates,
            self.max_pan_rate,
            opts.dt,
            limits.pan_min,
            limits.pan_max,
            stuck,
            pans,
        )
        if running is not None and rows is not None:
            pans[~running] = self._pans[~running]
        self._pans = pans
        self.world.advance(forward, turn, rows)
        if rows is None:
            self._steps += 1
            self._sense()
            self.events.step(self.world._positions, self.sensing.flags)
        else:
            self._steps[rows] += 1
            self._sense(rows)
            self.events.step(self.world._positions, self.sensing.flags, np.asarray(running))

    def _sense_rngs(self) -> Any:
        """The teams' sensing generators as a numba typed list (rebuilt after a reset)."""
        if self._rng_list is None:
            self._rng_list = generator_list([r.sense for r in self._random if r is not None])
        return self._rng_list

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_rng_list"] = None  # rebuilt from the generators, which pickle
        return state

    def _drive_leaders(
        self, forward: FloatArray, turn: FloatArray, running: BoolArray | None = None
    ) -> None:
        """The leaders' commands: the path follower's, or standing still while paused.

        Teams not ``running`` (default: all run) keep their progress along the path.
        """
        drive = ~self._paused if running is None else ~self._paused & running
        self.leaders.command(
            drive,
            self.world._positions,
            self.world.headings,
            self.graphs.leader,
            forward,
            turn,
        )
        if (self._speed_scale != 1.0).any():  # both scaled: the path's curvature is kept
            rows = np.arange(self.num_teams)
            forward[rows, self.graphs.leader] *= self._speed_scale
            turn[rows, self.graphs.leader] *= self._speed_scale

    def _sense(self, rows: npt.NDArray[np.intp] | None = None) -> None:
        """Sense every team, or only the teams ``rows`` (:meth:`BatchSensing.sense`)."""
        self.sensing.sense(
            self._sense_rngs(),
            self.world._positions,
            self.world.headings,
            self._pans,
            self.faults if self.has_faults else None,
            rows,
        )
        self._metrics: TeamMetrics | None = None

    # ------------------------------------------------------------ team edits
    def set_target(self, team: int, v: int, u: int, sensor: str | int | None = None) -> None:
        """In ``team``, robot ``v`` follows ``u`` with ``sensor`` (default: its cheapest).

        A new target starts a fresh loss count and forgets the last reading.
        Before the first :meth:`reset` only the graph changes (and a reset
        starts from the initial graph again).
        """
        self.graphs.set_target(team, v, u, sensor)
        if self._built:
            self.sensing.forget(team, v)
            self._metrics = None

    def set_leader(self, team: int, v: int) -> None:
        """In ``team``, robot ``v`` leads: it stops following and drives the course from there.

        Raises:
            ScenarioError: ``v``'s robot type says ``can_lead: false`` (field ``leader``).
        """
        self.graphs.set_leader(team, v)
        if self._built:
            offset = self.start[v] - self.start[self.graphs.initial.leader]
            follower = PathFollower(self.options.course, offset, 0.0)
            follower.skip_to(self.world._positions[team, v])
            self.leaders.set(team, follower)
            self._metrics = None

    def set_paused(self, team: int, paused: bool) -> None:
        """Hold team ``team``'s leader where it is (``True``) or let it drive on."""
        self._paused[team] = paused

    def set_leader_speed(self, team: int, scale: float) -> None:
        """Drive team ``team``'s leader at ``scale`` (in [0, 1]) times its course speed.

        The path follower's forward speed and turn rate are both scaled, so
        the leader keeps to the same path; a reset restores 1. Checked by
        :meth:`~formation_env.core.team.TeamControls.set_leader_speed`.
        """
        self._speed_scale[team] = scale
