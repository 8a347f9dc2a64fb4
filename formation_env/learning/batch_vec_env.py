"""A stable-baselines3 VecEnv of ``B`` reassignment decision processes stepped as one batch.

:class:`BatchReassignmentVecEnv` is what a ``DummyVecEnv`` of ``B``
:class:`~formation_env.wrappers.target_reassignment.TargetReassignmentEnv`
copies is, decision for decision (the same observations, masks, rewards,
dones and auto-resets for the same seeds: the tests compare them), but its
``B`` teams share one :class:`~formation_env.wrappers.batch_reassignment.BatchReassignment`:
the env steps between two decisions run for every team at once, in one
core and one controller call per step, and a team waiting for its next
choice stands still (no policy call is spent on teams between decisions).

Per slot ``j`` (team ``j``): ``step`` applies its chosen slot, runs the
batch until each team has its next decision, and returns its observation
``(B, observation_size)``, the reward accrued since its last decision, and
``dones`` with auto-reset (``infos[j]["terminal_observation"]``, a zero
vector as the single env's last observation; ``"TimeLimit.truncated"`` at
every step, as ``DummyVecEnv`` sets it). :meth:`~BatchReassignmentVecEnv.action_masks` returns
``(B, num_slots)``; ``env_method("action_masks")`` gives the rows, which is
how sb3-contrib's ``get_action_masks`` (hence ``MaskablePPO``) reads them.

Seeds as SB3's vector envs take them: after :meth:`~BatchReassignmentVecEnv.seed`
(``s``), the next :meth:`~BatchReassignmentVecEnv.reset` starts team ``j``
with seed ``s + j``; later episodes (auto-resets) draw their seeds from the
team's generator seeded so, as ``TargetReassignmentEnv.reset`` does. A run
that ends before its first decision point is started again with a drawn
seed, up to 20 times.

A subclass needs its base class at definition time, so this module imports
stable-baselines3 at top level; :mod:`formation_env.learning.sb3` imports it
only when it trains.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from formation_env.errors import ScenarioError
from formation_env.wrappers.batch_reassignment import BatchReassignment, TeamDecisions
from formation_env.wrappers.reassignment import as_slot
from formation_env.wrappers.target_reassignment import step_info

__all__ = ["BatchReassignmentVecEnv"]

_MAX_EMPTY_EPISODES = 20
_INVALID_ACTIONS = ("raise", "keep")


class BatchReassignmentVecEnv(VecEnv):
    """``num_envs`` reassignment decision processes over one batch (see the module docstring).

    Args:
        num_envs: ``B``, the number of teams (>= 1).
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        invalid_action: ``"raise"`` (a masked action is an error naming it)
            or ``"keep"`` (it keeps the current edge, ``infos[j]["invalid"]``),
            as :class:`~formation_env.wrappers.target_reassignment.TargetReassignmentEnv`.
        **options: Options of :class:`~formation_env.wrappers.batch_reassignment.BatchReassignment`.

    Raises:
        ScenarioError: A bad setting, named.
    """

    def __init__(
        self,
        num_envs: int,
        scenario: Any = "aibo-diamond",
        course: Any = None,
        invalid_action: str = "raise",
        **options: Any,
    ) -> None:
        if invalid_action not in _INVALID_ACTIONS:
            raise ScenarioError(
                "invalid_action", f"expected one of {_INVALID_ACTIONS}, got {invalid_action!r}"
            )
        self.invalid_action = invalid_action
        self.render_mode = None
        self.process = p = BatchReassignment(num_envs, scenario, course, **options)
        observation = spaces.Box(-np.inf, np.inf, (p.observation_size,), np.float32)
        super().__init__(p.num_teams, observation, spaces.Discrete(p.num_slots))
        self._obs = np.zeros((self.num_envs, p.observation_size), dtype=np.float32)
        self._masks = np.zeros((self.num_envs, p.num_slots), dtype=np.bool_)
        self._carry = np.zeros(self.num_envs)
        self._actions = np.zeros(self.num_envs, dtype=np.int64)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._runs = [0] * self.num_envs  # runs started since the slot's episode ended
        self._ended: dict[int, tuple[dict[str, Any], float]] = {}

    # ------------------------------------------------------------------ episodes
    def _start(self, teams: list[int], seeds: Sequence[int | None]) -> None:
        """Start ``teams`` (with ``seeds``, ``None``: drawn) and run each to its first decision."""
        p = self.process
        for j, seed in zip(teams, seeds, strict=True):
            if seed is not None or self._rngs[j] is None:
                self._rngs[j], _ = seeding.np_random(seed)
        runs = [self._run_seed(j, s) for j, s in zip(teams, seeds, strict=True)]
        for _ in range(_MAX_EMPTY_EPISODES):
            p.reset(runs, teams)
            p.advance()
            self._carry[teams] = p.take_rewards()[teams]
            teams = [j for j in teams if not p.teams[j].pending]
            if not teams:
                return
            runs = [self._run_seed(j, None) for j in teams]
        raise ScenarioError(
            "reset", f"{_MAX_EMPTY_EPISODES} runs in a row had no decision point; raise the noise"
        )

    def _run_seed(self, j: int, seed: int | None) -> int:
        """The seed of team ``j``'s next run: ``seed``, else drawn from its generator."""
        if seed is not None:
            return int(seed)
        rng = self._rngs[j]
        assert rng is not None
        return int(rng.integers(2**31))

    def _store(self, j: int) -> None:
        team = self.process.teams[j]
        self._obs[j] = team.observation()
        self._masks[j] = team.mask()

    # -------------------------------------------------------------- VecEnv API
    def reset(self) -> VecEnvObs:
        """Start every team (with the seeds of :meth:`seed`, once) at its first decision."""
        teams = list(range(self.num_envs))
        self._start(teams, list(self._seeds))
        for j in teams:
            self._store(j)
            self.reset_infos[j] = step_info(self.process.teams[j])
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Remember one slot per team for :meth:`step_wait`."""
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        """Apply each team's choice, run the batch to the next decisions; auto-reset ended teams.

        A team whose episode ends is restarted inside the batch's run (see
        :meth:`BatchReassignment.advance`), so it reaches its next first
        decision together with the teams still on their way to theirs.
        """
        p = self.process
        actions = self._actions.tolist()
        invalid = [self._apply(team, int(a)) for team, a in zip(p.teams, actions, strict=True)]
        self._ended = {}
        p.advance(self._restart)
        accrued = p.take_rewards()
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=np.bool_)
        infos: list[dict[str, Any]] = []
        for j, team in enumerate(p.teams):
            if j in self._ended:
                info, reward = self._ended[j]
                self._carry[j] = accrued[j]  # the new episode's, before its first decision
                self.reset_infos[j] = step_info(team)
                dones[j] = True
            else:
                info = step_info(team)
                info["TimeLimit.truncated"] = False
                reward = self._carry[j] + accrued[j]
                self._carry[j] = 0.0
            if invalid[j]:
                info["invalid"] = True
            rewards[j] = reward
            infos.append(info)
            self._store(j)
        return self._obs.copy(), rewards, dones, infos

    def _restart(self, j: int) -> int:
        """Team ``j``'s episode ended in :meth:`step_wait`: note it, return its next run's seed.

        The first end of a step is the slot's episode (its info and reward are
        kept for the step's return); a later one is a run that ended before
        its first decision point, started again with a drawn seed.
        """
        p = self.process
        team = p.teams[j]
        if j not in self._ended:
            info = step_info(team)
            info["TimeLimit.truncated"] = bool(team.truncated and not team.finished)
            info["terminal_observation"] = np.zeros(p.observation_size, np.float32)
            self._ended[j] = (info, float(self._carry[j] + p.rewards[j]))
            self._carry[j] = 0.0
            self._runs[j] = 1
        elif self._runs[j] >= _MAX_EMPTY_EPISODES:
            raise ScenarioError(
                "reset",
                f"{_MAX_EMPTY_EPISODES} runs in a row had no decision point; raise the noise",
            )
        else:
            self._runs[j] += 1
        p.rewards[j] = 0.0
        return self._run_seed(j, None)

    def _apply(self, team: TeamDecisions, action: int) -> bool:
        """Apply ``action`` to ``team``'s deciding robot; whether it was an invalid one (kept)."""
        if self.invalid_action == "keep":
            index = as_slot(action)
            slot = -1 if index is None else index
            if not 0 <= slot < team.num_slots or not bool(team.mask()[slot]):
                team.apply(team.keep)
                return True
        team.apply(action)
        return False

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """Legal slots of every team now, ``(num_envs, num_slots)``."""
        return self._masks.copy()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next :meth:`reset`: team ``j`` gets ``seed + j``."""
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._seeds = [seed + j for j in range(self.num_envs)]
        return list(self._seeds)

    def close(self) -> None:
        """Nothing to close (no window, no subprocess)."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each team's decisions (``render_mode``: ``None``)."""
        rows = list(self._get_indices(indices))
        if attr_name == "render_mode":
            return [None] * len(rows)
        if attr_name == "action_masks":
            return [lambda j=j: self._masks[j].copy() for j in rows]
        return [getattr(self.process.teams[j], attr_name) for j in rows]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute on each team's decisions."""
        for j in self._get_indices(indices):
            setattr(self.process.teams[j], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call the method of each team's decisions (``action_masks``: each team's row)."""
        rows = list(self._get_indices(indices))
        if method_name == "action_masks":
            return [self._masks[j].copy() for j in rows]
        return [
            getattr(self.process.teams[j], method_name)(*method_args, **method_kwargs) for j in rows
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Never: the teams are not wrapped Gymnasium envs."""
        return [False for _ in self._get_indices(indices)]
