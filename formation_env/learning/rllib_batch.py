"""The batched reassignment core as a Gymnasium vector env, for RLlib's env runners.

RLlib's new API stack (2.61) samples a single-agent env through a Gymnasium
``VectorEnv`` per env runner: ``num_envs_per_env_runner`` copies, built with
``gym.make_vec``. With ``gym_env_vectorize_mode="vector_entry_point"`` and an
env registered with Ray Tune, the env runner calls the registered creator
with ``env_config | {"num_envs": B}`` and takes whatever ``VectorEnv`` it
returns. :class:`GymBatchReassignment` is that: the ``B`` teams of one
:class:`~formation_env.learning.batch_vec_env.BatchReassignmentVecEnv`
(one batched core, one batched controller), so each env runner steps ``B``
teams as one batch instead of ``B`` separate processes.

What differs from the SB3 VecEnv is the auto-reset: RLlib expects
Gymnasium's ``NEXT_STEP`` mode (a step that ends an episode returns its last
observation; the sub-env's next step returns the new episode's first
observation, reward 0, and ignores its action), while the SB3 VecEnv resets
in the same step. So a team whose episode ended is held for one step: its
action is not applied (it stands still at its new episode's first decision,
as a team waiting for a choice does in the batch), and the reward its new
episode accrued before that decision is paid with its first real step, as
:class:`~formation_env.wrappers.target_reassignment.TargetReassignmentEnv`
pays it. The last observation of an episode is a zero vector, as the single
env's is.

Observations are the flat ``observation`` Box (the slots' ``legal`` features
are in it) and a masked choice keeps the edge (``invalid_action="keep"``),
as in :mod:`formation_env.learning.rllib`: RLlib's default PPO module has no
action mask.

:func:`make_batch_env` is the creator to register (``env_config``: ``scenario``,
``course``, ``env`` as :mod:`~formation_env.learning.rllib` passes them,
and ``num_envs``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from formation_env.learning.batch_vec_env import BatchReassignmentVecEnv
from formation_env.wrappers.batch_reassignment import TeamDecisions

__all__ = ["GymBatchReassignment", "make_batch_env"]


class _HeldVecEnv(BatchReassignmentVecEnv):
    """The SB3 VecEnv, but the teams in ``held`` are not given their action this step."""

    held: frozenset[int] = frozenset()

    def _apply(self, team: TeamDecisions, action: int) -> bool:
        if any(team is self.process.teams[j] for j in self.held):
            return False  # it waits at its first decision; the batch runs the others
        return super()._apply(team, action)


class GymBatchReassignment(gym.vector.VectorEnv[Any, Any, Any]):
    """``num_envs`` teams of one batched reassignment process, a Gymnasium ``VectorEnv``.

    Args:
        num_envs: Teams (>= 1).
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        **options: Options of the reassignment process
            (:class:`~formation_env.wrappers.batch_reassignment.BatchReassignment`).

    Raises:
        ScenarioError: A bad setting, named.
    """

    metadata: dict[str, Any] = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self, num_envs: int, scenario: Any = "aibo-diamond", course: Any = None, **options: Any
    ) -> None:
        self.venv = _HeldVecEnv(num_envs, scenario, course, invalid_action="keep", **options)
        self.num_envs = self.venv.num_envs
        self.single_observation_space = self.venv.observation_space
        self.single_action_space = self.venv.action_space
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = spaces.MultiDiscrete(
            np.full(self.num_envs, int(getattr(self.single_action_space, "n", 1)))
        )
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)
        self._owed = np.zeros(self.num_envs, dtype=np.float64)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start every team; team ``j`` gets ``seed + j`` (a list: its own)."""
        if isinstance(seed, list):
            seed = seed[0]
        if seed is not None:
            self.venv.seed(int(seed))
        self._ended[:] = False
        self._owed[:] = 0.0
        self.venv.held = frozenset()
        return np.asarray(self.venv.reset(), dtype=np.float32), {}

    def step(
        self, actions: Any
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Apply each team's choice (not a just-ended team's) and run to the next decisions."""
        held = self._ended.copy()
        self.venv.held = frozenset(np.flatnonzero(held).tolist())
        obs, rewards, dones, infos = self.venv.step(np.asarray(actions).reshape(self.num_envs))
        obs = np.asarray(obs, dtype=np.float32)
        out = np.zeros(self.num_envs, dtype=np.float64)
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        truncated = np.zeros(self.num_envs, dtype=np.bool_)
        for j in range(self.num_envs):
            if held[j]:  # the new episode's first observation; its reward so far is owed
                self._owed[j] += float(rewards[j])
                continue
            out[j] = float(rewards[j]) + self._owed[j]
            self._owed[j] = 0.0
            if dones[j]:
                info = infos[j]
                obs[j] = info["terminal_observation"]
                truncated[j] = bool(info.get("TimeLimit.truncated", False))
                terminated[j] = not truncated[j]
        self._ended = dones & ~held
        return obs, out, terminated, truncated, {}

    def close_extras(self, **kwargs: Any) -> None:
        """Close the SB3 VecEnv (nothing to release)."""
        self.venv.close()


def make_batch_env(env_config: Mapping[str, Any]) -> GymBatchReassignment:
    """Env creator for Ray: ``env_config`` has ``scenario``, ``course``, ``env``, ``num_envs``."""
    return GymBatchReassignment(
        int(env_config.get("num_envs", 1)),
        env_config["scenario"],
        env_config.get("course"),
        **dict(env_config.get("env", {})),
    )
