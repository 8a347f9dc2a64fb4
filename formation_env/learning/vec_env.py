"""A stable-baselines3 VecEnv over PettingZoo parallel reassignment envs, one slot per robot.

:class:`ParallelVecEnv` turns one
:class:`~formation_env.wrappers.target_reassignment.ParallelTargetReassignmentEnv`
(or several copies) into a :class:`~stable_baselines3.common.vec_env.VecEnv`
whose sub-environments are the robots: slot ``j * N + k`` is robot ``k`` of
copy ``j``. One SB3 policy then drives every robot (parameter sharing), which
is what ``formation-env train ppo`` trains.

Why not SuperSuit: its ``pettingzoo_env_to_vec_env_v1`` needs Box
observations, and ours follow PettingZoo's masking convention (a dict of
``observation`` and ``action_mask``); flattening the dict away would drop the
masks, and its ``concat_vec_envs_v1`` pulls in its own vector machinery
(Markov vector envs, SB3 and Gymnasium adapters) on top. The hundred lines
here keep the masks: :meth:`ParallelVecEnv.action_masks` (and
``env_method("action_masks")``, which sb3-contrib's ``MaskablePPO`` calls)
returns them stacked, one row per slot.

A subclass needs its base class at definition time, so this module imports
stable-baselines3 at top level; :mod:`formation_env.learning.sb3` imports it
only when it trains, so ``formation_env.learning`` itself loads without SB3.

Every slot of a copy ends its episode together (the parallel episode ends
for the whole team); the copy is then reset at once, the last observation of
each slot goes to ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` tells a truncation (``max_cycles``) from
the end of the course, as SB3 expects.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from formation_env.errors import ScenarioError

__all__ = ["ParallelVecEnv"]

_SLOT_METHODS = ("action_masks",)
"""Methods answered per slot by the adapter itself, not by the parallel env."""


class ParallelVecEnv(VecEnv):
    """One VecEnv slot per agent of PettingZoo parallel envs with masking observations.

    Args:
        envs: A parallel env, or several (copies), whose agents all have the
            same spaces: a ``Dict`` of a ``Box`` ``"observation"`` and an
            ``"action_mask"``, and a ``Discrete`` action; every agent lives
            for the whole episode (as in ``ParallelTargetReassignmentEnv``).

    Raises:
        ScenarioError: No env, or spaces that differ or do not fit (field ``env``).
    """

    def __init__(self, envs: Any | Sequence[Any]) -> None:
        self.envs: list[Any] = list(envs) if isinstance(envs, Sequence) else [envs]
        if not self.envs:
            raise ScenarioError("env", "expected at least one parallel env")
        first = self.envs[0]
        agent = first.possible_agents[0]
        obs_space, act_space = first.observation_space(agent), first.action_space(agent)
        for env in self.envs:
            for a in env.possible_agents:
                if env.observation_space(a) != obs_space or env.action_space(a) != act_space:
                    raise ScenarioError("env", f"agent {a!r} has other spaces than {agent!r}")
        box = obs_space.spaces.get("observation") if isinstance(obs_space, spaces.Dict) else None
        if not (
            isinstance(box, spaces.Box)
            and "action_mask" in obs_space.spaces
            and isinstance(act_space, spaces.Discrete)
        ):
            raise ScenarioError(
                "env",
                "expected Dict(observation=Box, action_mask=...) observations and "
                f"Discrete actions, got {obs_space} and {act_space}",
            )
        self.agents_per_env = len(first.possible_agents)
        if any(len(env.possible_agents) != self.agents_per_env for env in self.envs):
            raise ScenarioError("env", "every copy must have the same number of agents")
        n = len(self.envs) * self.agents_per_env
        super().__init__(n, box, act_space)
        self._obs = np.zeros((n, *box.shape), dtype=box.dtype)
        self._masks = np.ones((n, int(act_space.n)), dtype=bool)
        self._actions = np.zeros(n, dtype=np.int64)
        self._env_seeds: list[int | None] = [None] * len(self.envs)

    # ------------------------------------------------------------------ slots
    def _slots(self, j: int) -> range:
        return range(j * self.agents_per_env, (j + 1) * self.agents_per_env)

    def _store(self, j: int, observations: dict[str, dict[str, np.ndarray]]) -> None:
        for i, agent in zip(self._slots(j), self.envs[j].possible_agents, strict=True):
            self._obs[i] = observations[agent]["observation"]
            self._masks[i] = np.asarray(observations[agent]["action_mask"], dtype=bool)

    def _reset_env(self, j: int) -> None:
        options = self._options[j * self.agents_per_env] or None
        observations, infos = self.envs[j].reset(seed=self._env_seeds[j], options=options)
        self._env_seeds[j] = None
        self._store(j, observations)
        for i, agent in zip(self._slots(j), self.envs[j].possible_agents, strict=True):
            self.reset_infos[i] = dict(infos.get(agent, {}))

    # -------------------------------------------------------------- VecEnv API
    def reset(self) -> VecEnvObs:
        """Reset every copy (with the seeds of :meth:`seed`, once) and return all slots."""
        for j in range(len(self.envs)):
            self._reset_env(j)
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Remember one action per slot for :meth:`step_wait`."""
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy; a copy whose episode ended is reset at once."""
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for j, env in enumerate(self.envs):
            slots = self._slots(j)
            actions = {
                a: int(self._actions[i]) for i, a in zip(slots, env.possible_agents, strict=True)
            }
            observations, rews, terms, truncs, step_infos = env.step(actions)
            done = not env.agents
            for i, agent in zip(slots, env.possible_agents, strict=True):
                rewards[i] = rews[agent]
                infos[i] = dict(step_infos[agent])
                if done:
                    dones[i] = True
                    infos[i]["terminal_observation"] = observations[agent]["observation"].copy()
                    infos[i]["TimeLimit.truncated"] = bool(truncs[agent] and not terms[agent])
            if done:
                self._reset_env(j)
            else:
                self._store(j, observations)
        return self._obs.copy(), rewards, dones, infos

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """Legal actions of every slot now, shape ``(num_envs, n_actions)``."""
        return self._masks.copy()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next :meth:`reset`: copy ``j`` gets ``seed + j`` (its slots share it)."""
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._env_seeds = [seed + j for j in range(len(self.envs))]
        return [self._env_seeds[i // self.agents_per_env] for i in range(self.num_envs)]

    def close(self) -> None:
        """Close every copy."""
        for env in self.envs:
            env.close()

    def _envs_of(self, indices: VecEnvIndices) -> list[tuple[list[int], Any]]:
        """The copies behind ``indices``, each once, with the requested slots of it."""
        groups: dict[int, list[int]] = {}
        for i in self._get_indices(indices):
            groups.setdefault(int(i) // self.agents_per_env, []).append(int(i))
        return [(slots, self.envs[j]) for j, slots in groups.items()]

    def _slot_masks(self, i: int) -> npt.NDArray[np.bool_]:
        row: npt.NDArray[np.bool_] = self._masks[i].copy()
        return row

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each slot's parallel env (``action_masks``: the slot's own)."""
        if attr_name in _SLOT_METHODS:
            return [functools.partial(self._slot_masks, int(i)) for i in self._get_indices(indices)]
        out: list[Any] = []
        for slots, env in self._envs_of(indices):
            out.extend([getattr(env, attr_name)] * len(slots))
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute on the parallel env of the slots (once per copy)."""
        for _, env in self._envs_of(indices):
            setattr(env, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call the method once per copy, its result repeated for each slot of the copy.

        ``action_masks`` is answered per slot (each robot's own mask).
        """
        if method_name in _SLOT_METHODS:
            return [self._slot_masks(int(i)) for i in self._get_indices(indices)]
        out: list[Any] = []
        for slots, env in self._envs_of(indices):
            result = getattr(env, method_name)(*method_args, **method_kwargs)
            out.extend([result] * len(slots))
        return out

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Never: the slots are PettingZoo agents, not wrapped Gymnasium envs."""
        return [False for _ in self._get_indices(indices)]
