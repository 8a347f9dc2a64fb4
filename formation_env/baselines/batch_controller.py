"""The scripted follower controller for ``B`` teams at once, vectorised over ``(B, N)``.

:class:`BatchFormationController` implements the laws of
:mod:`~formation_env.baselines.controller` (l-psi, vtp, align; view keeping,
saturation, pan) for ``B`` teams of the same ``N`` robots. Every robot's state
(its :class:`~formation_env.baselines.estimator.TrackerBank` entry and the edge
it last saw) lives in ``(B, N, ...)`` arrays, and one numba kernel loops over
teams and robots. Each scalar operation is the one a plain Python
implementation performs, in the same order, so the actions are bit-identical
to it (see :mod:`~formation_env.baselines.kernels`), and a team's actions do
not depend on the other teams. :class:`~formation_env.baselines.controller.FormationController`
is this controller with ``B = 1``. Units are SI: metres, radians, seconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines import kernels as k
from formation_env.baselines.estimator import TargetTracker, TrackerBank
from formation_env.baselines.gains import ControllerGains, resolve_gains
from formation_env.envs import layout
from formation_env.world.config import Dynamics

__all__ = ["BatchFormationController"]

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Ints = npt.NDArray[np.int64]


class BatchFormationController:
    """Scripted separation-bearing control of the followers of ``num_teams`` teams.

    Args:
        agents: The robots' names, in observation order (the env's ``possible_agents``).
        dt: Control step, s (the env's ``options.dt``).
        dynamics: Per robot, its limits (the env's ``options.dynamics``).
        num_teams: ``B``, the number of teams (>= 1).
        gains: The gains (default :class:`~formation_env.baselines.gains.ControllerGains`).
        reverse: Per robot, whether it can drive backwards (the env's
            ``options.can_reverse``); ``None``: every robot can. One that
            cannot is never commanded a backward speed, whatever
            ``max_reverse`` says: where its law asks for one it stands and turns.
        **overrides: Fields of ``gains`` to replace, e.g. ``law="vtp"``.

    Raises:
        ScenarioError: A bad gain or an unknown field, named in the message.
        ValueError: ``num_teams < 1``, or fewer ``dynamics`` or ``reverse``
            flags than agents.

    Attributes:
        gains: The gains in use.
        agents: The robots' names.
        dt: Control step, s.
        num_teams: ``B``.
        observation_size: Length of one robot's observation vector (22).
        bank: Every robot's tracker state, ``(B, N, ...)`` arrays.
        edges: ``(B, N, 6)`` float64, the edge each robot saw last.
        has_edge: ``(B, N)`` bool, whether ``edges`` holds one (False after a reset).

    Example:
        >>> import formation_env
        >>> env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
        >>> controller = BatchFormationController.from_env(env, num_teams=2)
        >>> obs, _ = env.reset(seed=0)
        >>> batch = np.stack([np.stack([obs[a] for a in env.possible_agents])] * 2)
        >>> actions = controller.act(batch)
        >>> actions.shape, actions.dtype, bool(np.array_equal(actions[0], actions[1]))
        ((2, 4, 3), dtype('float32'), True)
    """

    def __init__(
        self,
        agents: Sequence[str],
        dt: float,
        dynamics: Sequence[Dynamics],
        num_teams: int,
        gains: ControllerGains | None = None,
        *,
        reverse: Sequence[bool] | None = None,
        **overrides: Any,
    ) -> None:
        self.gains: ControllerGains = resolve_gains(gains, overrides)
        self.agents: list[str] = list(agents)
        self.dt = float(dt)
        self.num_teams = int(num_teams)
        n = len(self.agents)
        if self.num_teams < 1:
            raise ValueError(f"num_teams must be >= 1, got {num_teams!r}")
        if len(dynamics) < n:
            raise ValueError(f"expected dynamics for {n} agents, got {len(dynamics)}")
        backwards = [True] * n if reverse is None else list(reverse)
        if len(backwards) < n:
            raise ValueError(f"expected reverse flags for {n} agents, got {len(backwards)}")
        g = self.gains
        self._law = k.LAW_CODES[g.law]
        self._gains: Floats = np.array(
            [float(getattr(g, name)) for name in k.GAIN_FIELDS], dtype=np.float64
        )
        self._limits: Floats = np.array(
            [
                [float(d.max_speed), float(d.max_turn_rate), float(d.max_pan_rate), float(r)]
                for d, r in zip(dynamics[:n], backwards[:n], strict=True)
            ],
            dtype=np.float64,
        ).reshape(-1, k.NUM_LIMITS)
        self._fields: Ints = np.array([layout.obs_index(f) for f in k.OBS_FIELDS], dtype=np.int64)
        self.observation_size = len(layout.OBSERVATION)
        params = [self.dt, g.alpha, g.beta, g.heading_speed, g.turn_smoothing, g.coast_time]
        params += [g.stale_decay, g.reset_distance, g.course_alpha, g.course_beta]
        params += [g.speed_smoothing, g.prior_speed]
        shape = (self.num_teams, n)
        self.bank = TrackerBank(shape, params)
        self.edges: Floats = np.zeros((*shape, k.NUM_EDGE), dtype=np.float64)
        self.has_edge: Flags = np.zeros(shape, dtype=np.bool_)
        self._all: Flags = np.ones(shape, dtype=np.bool_)
        self._none: Flags = np.zeros(shape, dtype=np.bool_)
        self._no_feed: Floats = np.zeros((*shape, k.NUM_FEED), dtype=np.float64)

    @classmethod
    def from_env(
        cls, env: Any, num_teams: int = 1, gains: ControllerGains | None = None, **overrides: Any
    ) -> BatchFormationController:
        """The controller of ``num_teams`` teams like ``env``'s (agents, dt, dynamics, reverse)."""
        o = env.options
        return cls(
            env.possible_agents, o.dt, o.dynamics, num_teams, gains,
            reverse=o.can_reverse, **overrides,
        )  # fmt: skip

    def reset(self, teams: Sequence[int] | None = None) -> None:
        """Forget estimates, odometry and edges of every team, or of the team indices ``teams``.

        Call for a team at the start of each of its episodes.
        """
        index = slice(None) if teams is None else np.asarray(teams, dtype=np.intp)
        self.bank.reset(teams)
        self.edges[index] = 0.0
        self.has_edge[index] = False

    def tracker(self, team: int, agent: str) -> TargetTracker:
        """A live view of ``agent``'s tracker in team ``team``."""
        return TargetTracker.view(self.bank, team, self.agents.index(agent))

    def act(
        self,
        observations: npt.ArrayLike,
        halted: npt.ArrayLike | None = None,
        active: npt.ArrayLike | None = None,
        feed: npt.ArrayLike | None = None,
    ) -> npt.NDArray[np.float32]:
        """Actions of every robot of every team; call once per env step.

        Args:
            observations: ``(B, N, 22)`` observation vectors (float32 as the env gives them).
            halted: ``(B, N)`` bool, robots told to stop and wait (they keep panning).
            active: ``(B, N)`` bool, robots to act for (default all); the others
                keep their state untouched and get zeros.
            feed: ``(B, N, 6)`` float64, per robot the course its law assumes
                instead of its tracker's when the first column is 1: heading
                (rad, odometry frame), turn rate (rad/s), speed and lateral
                speed (m/s) of its target, and the tilt (rad) of its
                off-axle point's goal (the formation aids,
                :mod:`~formation_env.baselines.aids`); default none.

        Returns:
            ``(B, N, 3)`` float32 actions in [-1, 1]: forward, turn, pan rate.

        Raises:
            ValueError: An array of the wrong shape.
        """
        shape = self.has_edge.shape
        obs = np.ascontiguousarray(observations, dtype=np.float64)
        if obs.shape != (*shape, self.observation_size):
            raise ValueError(
                f"observations must have shape {(*shape, self.observation_size)}, got {obs.shape}"
            )
        halt = self._flags(halted, self._none, "halted")
        live = self._flags(active, self._all, "active")
        course = self._no_feed
        if feed is not None:
            course = np.ascontiguousarray(feed, dtype=np.float64)
            if course.shape != self._no_feed.shape:
                raise ValueError(f"feed must have shape {self._no_feed.shape}, got {course.shape}")
        out = np.zeros((*shape, 3), dtype=np.float32)
        b = self.bank
        k.act_all(
            obs, halt, live, self._fields, self._law, self._gains, self._limits,
            b.params, b.state, b.has_track, b.updates, self.edges, self.has_edge, course, out,
        )  # fmt: skip
        return out

    def _flags(self, value: npt.ArrayLike | None, default: Flags, name: str) -> Flags:
        if value is None:
            return default
        flags = np.ascontiguousarray(value, dtype=np.bool_)
        if flags.shape != default.shape:
            raise ValueError(f"{name} must have shape {default.shape}, got {flags.shape}")
        return flags
