"""stable-baselines3 ``VecEnv`` views of the batched core.

* :class:`TeamVecEnv`: one env per team in the ``JointControl-v0`` view
  (observation ``22 N``, action ``3 N``, reward the team's mean): the same
  as ``DummyVecEnv`` over ``B`` :class:`~formation_env.wrappers.joint.JointControlEnv`
  with seeds ``s + b``, on one batched core.
* :class:`AgentVecEnv`: one env per robot (``B N`` envs, observation 22,
  action 3, the robot's own reward), parameter sharing as SuperSuit's
  ``pettingzoo_env_to_vec_env_v1`` gives for PettingZoo; a team's ``done``
  is broadcast to its robots.

Both view a :class:`~formation_env.vector.joint.JointControlVectorEnv` in
``SAME_STEP`` autoreset and follow SB3's conventions: an ended episode is
reset in the same step; ``infos[k]`` is the ending step's, with the last
observation in ``infos[k]["terminal_observation"]``, and
``infos[k]["TimeLimit.truncated"]`` is True for a truncation (not a
termination); the new episode's infos go to ``reset_infos[k]``.

Importing this module imports stable-baselines3 (an optional extra);
:mod:`formation_env.vector` does not.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from formation_env.errors import ScenarioError
from formation_env.scenario import Scenario
from formation_env.vector.joint import JointControlVectorEnv

__all__ = ["AgentVecEnv", "TeamVecEnv"]

_FINAL_KEYS = ("final_obs", "final_info")


def _team_infos(infos: dict[str, Any], b: int) -> dict[str, Any]:
    """Team ``b``'s slice of the batched ``infos`` (mask and final keys left out)."""
    return {
        key: value[b]
        for key, value in infos.items()
        if not key.startswith("_") and key not in _FINAL_KEYS
    }


class _CoreVecEnv(VecEnv):
    """What :class:`TeamVecEnv` and :class:`AgentVecEnv` share (see the module docstring).

    Sub-env ``k`` belongs to team :meth:`team` ``(k)``. The teams share one
    core, so attributes are those of the viewed :attr:`venv`.

    Attributes:
        venv: The :class:`JointControlVectorEnv` viewed (``SAME_STEP`` autoreset).
        possible_agents: The robots' names, in the scenario's order.
        num_teams: ``B``.
        per_team: Sub-envs per team: 1, or ``N`` for :class:`AgentVecEnv`.
    """

    per_robot = False
    """Whether each robot is a sub-env (else each team)."""

    def __init__(
        self,
        scenario: str | Path | Scenario = "aibo-diamond",
        num_envs: int = 1,
        course: Any = None,
        max_cycles: int = 1500,
        **options: Any,
    ) -> None:
        self.venv = JointControlVectorEnv(
            scenario, num_envs, course, max_cycles, AutoresetMode.SAME_STEP, **options
        )
        self.possible_agents = list(self.venv.possible_agents)
        self.num_teams = self.venv.num_envs
        self.per_team = len(self.possible_agents) if self.per_robot else 1
        self.render_mode = None
        self._actions: npt.NDArray[np.float64] | None = None
        spaces: tuple[gymnasium.Space[Any], gymnasium.Space[Any]]
        if self.per_robot:
            core = self.venv.venv
            spaces = (core.single_observation_space, core.single_action_space)
        else:
            spaces = (self.venv.single_observation_space, self.venv.single_action_space)
        super().__init__(self.num_teams * self.per_team, *spaces)

    def team(self, k: int) -> int:
        """Team index of sub-env ``k``."""
        return k // self.per_team

    # ------------------------------------------------------------- the episodes
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next :meth:`reset`: team ``b`` gets ``seed + b``.

        Args:
            seed: An int >= 0, or ``None`` for a random one.

        Returns:
            Each sub-env's seed (its team's).
        """
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._seeds = [seed + self.team(k) for k in range(self.num_envs)]
        return self._seeds

    def reset(self) -> VecEnvObs:
        """Start every team (with the seeds of :meth:`seed`, once); return ``(num_envs, D)`` obs.

        Raises:
            ScenarioError: Options were set (:meth:`set_options`; none are supported).
        """
        if any(self._options):
            raise ScenarioError("options", "reset options are not supported")
        seeds = self._seeds[:: self.per_team]
        self._reset_seeds()
        self._reset_options()
        team_seeds = [int(s) for s in seeds if s is not None]
        if team_seeds and len(team_seeds) != self.num_teams:
            raise ScenarioError("seed", "seed every sub-env or none")
        obs, infos = self.venv.reset(seed=team_seeds or None)
        self.reset_infos = self._split(infos)
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        """Store ``actions`` (one row per sub-env) for :meth:`step_wait`."""
        self._actions = np.asarray(actions, dtype=np.float64)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every team with the actions of :meth:`step_async`.

        Returns:
            ``(obs (num_envs, D) float32, rewards (num_envs,) float32, dones
            (num_envs,) bool, infos: a list of num_envs dicts)``.

        Raises:
            ScenarioError: Bad actions (shape or range), or no :meth:`step_async`.
        """
        if self._actions is None:
            raise ScenarioError("step_wait", "call step_async() first")
        actions, self._actions = self._actions, None
        shape = (self.num_envs, *self.action_space.shape)  # type: ignore[misc]
        if actions.shape != shape:
            raise ScenarioError("actions", f"expected shape {shape}, got {actions.shape}")
        obs, team_rewards, terminated, truncated, infos = self.venv.step(
            actions.reshape(self.num_teams, -1)
        )
        ended = terminated | truncated
        last = infos.get("final_info", infos)  # the step's infos, before any reset
        if self.per_robot:
            # A robot's formation_v0 reward: minus its position error (metres).
            rewards = (-last["position_error_m"]).astype(np.float32).reshape(-1)
        else:
            rewards = team_rewards.astype(np.float32)
        out = self._split(last)
        new = self._split(infos) if ended.any() else []
        d = self.observation_space.shape[0]  # type: ignore[index]
        for k in range(self.num_envs):
            b = self.team(k)
            out[k]["TimeLimit.truncated"] = bool(truncated[b] and not terminated[b])
            if ended[b]:
                offset = (k % self.per_team) * d
                out[k]["terminal_observation"] = infos["final_obs"][b][offset : offset + d].copy()
                self.reset_infos[k] = new[k]
        dones = np.repeat(ended, self.per_team)
        return obs.reshape(self.num_envs, -1), rewards, dones, out

    def close(self) -> None:
        """Release the core."""
        self.venv.close()

    def _split(self, infos: dict[str, Any]) -> list[dict[str, Any]]:
        """One info dict per sub-env: its team's slice (and, per robot, ``"agent"``)."""
        teams = [_team_infos(infos, b) for b in range(self.num_teams)]
        if not self.per_robot:
            return teams
        n, names = self.per_team, self.possible_agents
        return [{**teams[k // n], "agent": names[k % n]} for k in range(self.num_envs)]

    # -------------------------------------------------------- SB3's env access
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The viewed :attr:`venv`'s attribute ``attr_name``, once per sub-env of ``indices``.

        ``observation_space``, ``action_space`` and ``render_mode`` are one sub-env's.

        Raises:
            AttributeError: :attr:`venv` has no such attribute.
        """
        if attr_name in ("observation_space", "action_space", "render_mode"):
            value = getattr(self, attr_name)
        else:
            value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set ``attr_name`` of the shared :attr:`venv` (``indices`` must be every sub-env).

        Raises:
            ScenarioError: ``indices`` is not every sub-env.
        """
        if sorted(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ScenarioError("indices", "the sub-envs share one core: set_attr sets all")
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a per-team method of the core with each sub-env's team index first.

        For example ``env_method("set_leader", 2, indices=[0])`` calls
        ``core.set_leader(team(0), 2)`` (the per-team methods of
        :class:`~formation_env.core.teams.TeamBatch`: ``set_target``,
        ``set_leader``, ``set_paused``, ...); a team named by several
        sub-envs of ``indices`` is called once for each.
        """
        method = getattr(self.venv.venv.core, method_name)
        return [
            method(self.team(k), *method_args, **method_kwargs) for k in self._get_indices(indices)
        ]

    def env_is_wrapped(
        self,
        wrapper_class: type[gymnasium.Wrapper[Any, Any, Any, Any]],
        indices: VecEnvIndices = None,
    ) -> list[bool]:
        """False for every sub-env: they are views of a core, never wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No images: the batched core does not render."""
        return [None for _ in range(self.num_envs)]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """Not supported: always ``None``."""
        return None

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int | np.integer):
            return [int(indices)]
        return [int(k) for k in indices]


class TeamVecEnv(_CoreVecEnv):
    """``B`` teams in the ``JointControl-v0`` view, as one SB3 ``VecEnv``.

    Sub-env ``b`` is team ``b``: observation ``(22 N,)`` float32, action
    ``(3 N,)`` in [-1, 1], reward the mean of its robots' rewards (minus the
    mean position error, metres; JointControlEnv's, as float32), done when
    its episode terminates or is truncated. ``infos[b]`` holds team ``b``'s
    slice of :class:`JointControlVectorEnv`'s infos plus SB3's keys (see the
    module docstring). :meth:`seed` ``(s)`` seeds team ``b`` with ``s + b``
    at the next :meth:`reset`.

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        num_envs: Number of teams ``B`` (>= 1).
        course: A course name or :class:`~formation_env.world.config.Course`.
        max_cycles: Steps before a team's episode is truncated.
        **options: Options of ``formation_v0``, the same for every team.

    Raises:
        ScenarioError: A bad argument, named in the message.

    Example:
        >>> from formation_env.vector.sb3 import TeamVecEnv
        >>> vec = TeamVecEnv("aibo-diamond", num_envs=4)
        >>> vec.seed(0)
        [0, 1, 2, 3]
        >>> vec.reset().shape
        (4, 88)
    """


class AgentVecEnv(_CoreVecEnv):
    """Every robot of ``B`` teams as its own SB3 sub-env (shared-parameter training).

    Sub-env ``k = b N + i`` is robot ``i`` of team ``b``: observation
    ``(22,)`` float32, action ``(3,)`` in [-1, 1], reward the robot's
    ``formation_v0`` reward (float32), done when its team's episode ends.
    ``infos[k]`` holds team ``b``'s slice of :class:`JointControlVectorEnv`'s
    infos, ``"agent"`` (the robot's name) and SB3's keys (see the module
    docstring). :meth:`seed` ``(s)`` seeds team ``b`` with ``s + b``.

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        num_envs: Number of teams ``B`` (>= 1); ``self.num_envs`` is ``B N``.
        course: A course name or :class:`~formation_env.world.config.Course`.
        max_cycles: Steps before a team's episode is truncated.
        **options: Options of ``formation_v0``, the same for every team.

    Raises:
        ScenarioError: A bad argument, named in the message.

    Example:
        >>> from formation_env.vector.sb3 import AgentVecEnv
        >>> vec = AgentVecEnv("aibo-diamond", num_envs=2)
        >>> vec.num_envs, vec.reset().shape
        (8, (8, 22))
    """

    per_robot = True
