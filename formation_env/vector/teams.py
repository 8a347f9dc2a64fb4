"""``vector_env``: ``B`` teams of ``formation_v0`` stepped together on arrays.

The batched front end of the core (:class:`formation_env.core.TeamBatch`):
observations ``(B, N, 22)``, actions ``(B, N, 3)``, rewards ``(B, N)``,
terminations and truncations ``(B,)``, robots in ``possible_agents`` order.
Team ``b`` is exactly the ``formation_v0`` env with the same seed and the
same actions, step for step.

Autoreset (Gymnasium 1.x's modes, :class:`gymnasium.vector.AutoresetMode`):

* ``"next_step"`` (the default, as in Gymnasium): the step at which a team
  ends returns its last observation with ``terminations[b]`` or
  ``truncations[b]`` set; the **next** step ignores that team's actions,
  resets it (seed ``None``: its generator goes on) and returns its first
  observation, reward 0 and both flags False.
* ``"same_step"``: the team is reset in the step at which it ends; the step
  returns the new episode's first observation with the flags of the old
  one, whose last observation is ``infos["final_obs"][b]`` (with
  ``infos["_final_obs"][b]`` True).
* ``"disabled"``: ended teams stay ended until ``reset`` (stepping them is
  an error); ``reset(options={"reset_mask": mask})`` resets some of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from formation_env.core.observe import observations, states
from formation_env.core.teams import TeamBatch
from formation_env.envs import layout
from formation_env.envs.actions import ACTION_NAMES, ACTION_TOLERANCE
from formation_env.envs.options import EnvOptions, resolve_options
from formation_env.errors import ResetNeededError, ScenarioError
from formation_env.kernels.drive import in_unit_box
from formation_env.scenario import Scenario

__all__ = ["AUTORESET_MODES", "FormationVectorEnv"]

AUTORESET_MODES: tuple[str, ...] = ("next_step", "same_step", "disabled")
"""Autoreset modes :class:`FormationVectorEnv` accepts (Gymnasium's, lower case)."""

Observations = npt.NDArray[np.float32]


def _seeds(seed: object, b: int) -> list[int | None]:
    """Per team seeds: ``None`` for all, ``s`` -> ``s + b``, or one each."""
    if seed is None:
        return [None] * b
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        if seed < 0:
            raise ScenarioError("seed", f"expected a whole number >= 0, got {seed!r}")
        return [int(seed) + k for k in range(b)]
    if isinstance(seed, list | tuple | np.ndarray):
        values: list[int | None] = list(seed)
        if len(values) != b:
            raise ScenarioError("seed", f"expected {b} seeds, one per team, got {len(values)}")
        return values
    raise ScenarioError("seed", f"expected None, an int or {b} ints, got {seed!r}")


class FormationVectorEnv:
    """``num_envs`` teams of one scenario (see the module docstring).

    Build it with :func:`formation_env.vector_env`.

    Attributes:
        num_envs: ``B``.
        possible_agents: The robots' names, in the order of axis 1.
        single_observation_space: One robot's observation, ``Box`` of 22 float32.
        single_action_space: One robot's action, ``Box(-1, 1, (3,))``.
        observation_space: ``Box`` of shape ``(B, N, 22)``.
        action_space: ``Box(-1, 1, (B, N, 3))``.
        state_space: One team's global state (see :meth:`state`).
        core: The :class:`~formation_env.core.TeamBatch` it views; its
            per-team control-graph and messaging methods take a team index.
        autoreset_mode: One of :data:`AUTORESET_MODES`.

    Example:
        >>> import numpy as np, formation_env
        >>> venv = formation_env.vector_env("aibo-diamond", num_envs=3, course="straight-6m")
        >>> obs, infos = venv.reset(seed=0)
        >>> obs.shape, obs.dtype
        ((3, 4, 22), dtype('float32'))
        >>> obs, rewards, terminations, truncations, infos = venv.step(np.zeros((3, 4, 3)))
        >>> rewards.shape, terminations.shape
        ((3, 4), (3,))
    """

    def __init__(
        self,
        scenario: str | Path | Scenario = "aibo-diamond",
        num_envs: int = 1,
        course: Any = None,
        max_cycles: int = 1500,
        autoreset_mode: str = "next_step",
        **options: Any,
    ) -> None:
        if autoreset_mode not in AUTORESET_MODES:
            raise ScenarioError(
                "autoreset_mode", f"must be one of {list(AUTORESET_MODES)}, got {autoreset_mode!r}"
            )
        self.options: EnvOptions = resolve_options(scenario, course, None, max_cycles, options)
        self.core = TeamBatch(self.options, num_envs)
        self.num_envs = self.core.num_teams
        self.possible_agents = list(self.core.names)
        self.autoreset_mode = autoreset_mode
        self.metadata = {"autoreset_mode": autoreset_mode}
        n = self.core.n
        self.single_observation_space = layout.observation_space()
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        one = self.single_observation_space
        b = self.num_envs
        self.observation_space = spaces.Box(
            np.broadcast_to(one.low, (b, n, one.shape[0])),
            np.broadcast_to(one.high, (b, n, one.shape[0])),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-1.0, 1.0, (b, n, 3), dtype=np.float32)
        self.state_space = layout.state_space(n)
        self._ended = np.zeros(b, dtype=np.bool_)
        self._started = False

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: Mapping[str, Any] | None = None,
    ) -> tuple[Observations, dict[str, Any]]:
        """Start every team (or those of ``options["reset_mask"]``) on a new episode.

        Args:
            seed: ``None`` (fresh or continued generators), an int ``s``
                (team ``b`` gets ``s + b``) or one int per team.
            options: ``{"reset_mask": (B,) bool}`` resets only those teams.

        Raises:
            ScenarioError: A bad seed, mask or option.
        """
        teams = list(range(self.num_envs))
        if options:
            unknown = set(options) - {"reset_mask"}
            if unknown:
                raise ScenarioError("options", f"unknown option {sorted(unknown)[0]!r}")
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ScenarioError("reset_mask", f"expected {self.num_envs} booleans")
            if not self._started and not mask.all():
                raise ScenarioError("reset_mask", "the first reset must start every team")
            teams = np.flatnonzero(mask).tolist()
        seeds = _seeds(seed, self.num_envs)
        self.core.reset([seeds[t] for t in teams], teams)
        self._ended[teams] = False
        self._started = True
        return observations(self.core), self._infos()

    # ------------------------------------------------------------------- step
    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        Observations,
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Advance every team one step of ``dt`` seconds.

        Args:
            actions: ``(B, N, 3)`` in [-1, 1]: each robot's forward speed,
                turn rate and pan rate (fractions of its limits).

        Raises:
            ScenarioError: ``actions`` has the wrong shape or leaves [-1, 1]
                (naming the first bad team and robot), or ``reset`` was not called.
        """
        if not self._started:
            raise ResetNeededError("step", "call reset() first")
        commands = self._commands(actions)
        core = self.core
        restart = self._ended.copy() if self.autoreset_mode == "next_step" else None
        if self.autoreset_mode == "disabled" and self._ended.any():
            raise ScenarioError(
                "step", f"team {int(np.argmax(self._ended))} has ended; reset it first"
            )
        if restart is not None and restart.any():
            commands[restart] = 0.0
        core.advance(commands)
        metrics = core.metrics
        rewards = (-metrics.position_error_m).astype(np.float32)
        terminated = core.finished.copy()
        truncated = core.truncated & ~terminated
        if restart is not None and restart.any():
            rows = np.flatnonzero(restart).tolist()
            core.reset([None] * len(rows), rows)
            rewards[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        ended = terminated | truncated
        final: Observations | None = None
        if self.autoreset_mode == "same_step" and ended.any():
            final = observations(core)
            rows = np.flatnonzero(ended).tolist()
            core.reset([None] * len(rows), rows)
        else:
            self._ended = ended
        obs = observations(core)
        infos = self._infos()
        if final is not None:
            infos["final_obs"] = np.where(ended[:, None, None], final, 0.0).astype(np.float32)
            infos["_final_obs"] = ended
        return obs, rewards, terminated, truncated, infos

    def _commands(self, actions: npt.ArrayLike) -> npt.NDArray[np.float64]:
        try:
            commands = np.array(actions, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ScenarioError("actions", f"expected numbers: {error}") from None
        shape = (self.num_envs, self.core.n, 3)
        if commands.shape != shape:
            raise ScenarioError("actions", f"expected shape {shape}, got {commands.shape}")
        if in_unit_box(commands):
            return commands
        # As formation_v0 (formation_env.envs.actions): the leaders' forward speed
        # and turn rate are ignored unless they drive themselves; rounding
        # errors past the box are clipped, anything further is an error.
        if not self.core.options.leader_agent:
            commands[np.arange(self.num_envs), self.core.graphs.leader, :2] = 0.0
        bad = ~(np.abs(commands) <= 1.0 + ACTION_TOLERANCE)  # True for NaN
        if bad.any():
            b, i, j = (int(k) for k in np.argwhere(bad)[0])
            raise ScenarioError(
                f"actions[{b}, {i}, {j}]",
                f"robot {self.possible_agents[i]} of team {b}: the {ACTION_NAMES[j]} must be "
                f"a number in [-1, 1], got {float(commands[b, i, j])!r}",
            )
        clipped: npt.NDArray[np.float64] = np.clip(commands, -1.0, 1.0)
        return clipped

    # ------------------------------------------------------------------ reading
    def state(self) -> npt.NDArray[np.float32]:
        """``(B, 10 N + 1)`` every team's global state (``formation_v0``'s ``state()``)."""
        if not self._started:
            raise ResetNeededError("state", "call reset() first")
        return states(self.core)

    def _infos(self) -> dict[str, Any]:
        """Per team and robot arrays: ``infos[key][b]`` is team ``b``'s."""
        core = self.core
        m = core.metrics
        return {
            "connected": m.connected.copy(),
            "legal": m.legal.copy(),
            "leader": core.graphs.leader.copy(),
            "progress": core.leaders.progress.copy(),
            "step": core.steps.copy(),
            "targets": core.graphs.targets.copy(),
            "detected": core.readings.detected.copy(),
            "frames_lost": core.frames_lost.copy(),
            "little_losses": core.little_losses.copy(),
            "big_losses": core.big_losses.copy(),
            "hidden_target_steps": core.events.hidden_target_steps.copy(),
            "collisions": core.events.collisions.copy(),
            "position_error_m": m.position_error_m.copy(),
            "distance_error_m": m.distance_error_m.copy(),
            "angle_error_deg": np.degrees(m.angle_error_rad),
            "in_distance": m.in_distance.copy(),
            "in_angle": m.in_angle.copy(),
        }

    def close(self) -> None:
        """Nothing to release (no rendering in the batched view)."""

    def __repr__(self) -> str:
        return (
            f"FormationVectorEnv({self.options.scenario.name!r}, num_envs={self.num_envs}, "
            f"course={self.options.course.name!r}, autoreset_mode={self.autoreset_mode!r})"
        )
