"""``JointControlVectorEnv``: ``B`` teams of ``JointControl-v0`` as a Gymnasium ``VectorEnv``.

A thin view of :class:`~formation_env.vector.FormationVectorEnv`: team
``b`` is exactly a :class:`~formation_env.wrappers.joint.JointControlEnv`
reset with seed ``s + b`` and given the same actions, step for step.
``gymnasium.make_vec("formation_env/JointControl-v0", num_envs=B,
vectorization_mode="vector_entry_point", ...)`` builds one.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from formation_env.errors import ScenarioError
from formation_env.scenario import Scenario
from formation_env.vector import vector_env

__all__ = ["JointControlVectorEnv"]

FloatArray = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]

_MODES: dict[str, AutoresetMode] = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,
}

# VectorEnv declares ``metadata`` an instance attribute (so no ClassVar); the
# class's is the default mode's, each instance gets its own.
_METADATA: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}


def _mode(autoreset_mode: AutoresetMode | str) -> AutoresetMode:
    """``autoreset_mode`` as an :class:`AutoresetMode` (enum, its value or ``"next_step"`` form)."""
    if isinstance(autoreset_mode, AutoresetMode):
        return autoreset_mode
    for name, mode in _MODES.items():
        if autoreset_mode in (name, mode.value):
            return mode
    raise ScenarioError(
        "autoreset_mode",
        f"must be an AutoresetMode or one of {list(_MODES)}, got {autoreset_mode!r}",
    )


class JointControlVectorEnv(gymnasium.vector.VectorEnv[FloatArray, npt.NDArray[Any], Any]):
    """``num_envs`` teams, each driven by one flat action (centralised control).

    Per team, as :class:`~formation_env.wrappers.joint.JointControlEnv`:
    observation ``22 N`` float32 values (robot ``i``'s at ``22 i .. 22 i + 21``),
    action ``3 N`` values in [-1, 1] (robot ``i``'s forward speed, turn rate
    and pan rate at ``3 i .. 3 i + 2``), reward the mean of the robots'
    rewards (minus the mean position error, in metres), computed in float64
    exactly as the single env does.

    :meth:`step` returns ``obs (B, 22 N) float32``, ``rewards (B,) float64``,
    ``terminations (B,)``, ``truncations (B,)`` and ``infos``: the arrays of
    :meth:`FormationVectorEnv.step <formation_env.vector.FormationVectorEnv.step>`
    (``infos[key][b]`` is team ``b``'s). Autoreset follows Gymnasium's
    ``metadata["autoreset_mode"]``:

    * ``NEXT_STEP`` (default): the step after a team ends ignores its action
      and returns its first observation, reward 0 and both flags False.
    * ``SAME_STEP``: the ending step returns the new episode's first
      observation (and infos) with the old episode's reward and flags;
      ``infos["final_obs"][b]`` is the last observation (an object array,
      ``None`` for teams that go on, as Gymnasium's ``SyncVectorEnv``) and
      ``infos["final_info"]`` the ending step's infos, masked by
      ``infos["_final_obs"]`` and ``infos["_final_info"]``.
    * ``DISABLED``: ended teams wait for ``reset(options={"reset_mask": mask})``.

    Teams reset by autoreset continue their generators (seed ``None``), as
    ``JointControlEnv.reset()`` does.

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        num_envs: Number of teams ``B`` (>= 1).
        course: A course name or :class:`~formation_env.world.config.Course`.
        max_cycles: Steps before a team's episode is truncated.
        autoreset_mode: An :class:`AutoresetMode`, or ``"next_step"``,
            ``"same_step"`` or ``"disabled"``.
        render_mode: Must be ``None``: the batched view does not render.
        **options: Options of ``formation_v0``, the same for every team.

    Raises:
        ScenarioError: A bad argument, named in the message.

    Example:
        >>> import gymnasium, formation_env
        >>> envs = gymnasium.make_vec("formation_env/JointControl-v0", num_envs=3,
        ...     vectorization_mode="vector_entry_point", scenario="aibo-diamond")
        >>> obs, infos = envs.reset(seed=0)
        >>> obs.shape, envs.action_space.shape
        ((3, 88), (3, 12))
    """

    metadata = _METADATA

    def __init__(
        self,
        scenario: str | Path | Scenario = "aibo-diamond",
        num_envs: int = 1,
        course: Any = None,
        max_cycles: int = 1500,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        mode = _mode(autoreset_mode)
        if render_mode is not None:
            raise ScenarioError(
                "render_mode", f"the vector env does not render, got {render_mode!r}"
            )
        # SAME_STEP resets ended teams here, after reading the ending step's float64
        # errors, which the core's own same-step reset would replace.
        inner = "next_step" if mode is AutoresetMode.NEXT_STEP else "disabled"
        self.venv = vector_env(scenario, num_envs, course, max_cycles, inner, **options)
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.num_envs = self.venv.num_envs
        self.possible_agents = list(self.venv.possible_agents)
        self.n = n = len(self.possible_agents)
        one = self.venv.single_observation_space
        self.single_observation_space = spaces.Box(
            np.tile(one.low, n), np.tile(one.high, n), dtype=np.float32
        )
        self.single_action_space = spaces.Box(-1.0, 1.0, (3 * n,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._restart = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start every team (or those of ``options["reset_mask"]``) on a new episode.

        Args:
            seed: ``None``, an int ``s`` (team ``b`` gets ``s + b``) or one int per team.
            options: ``{"reset_mask": (B,) bool}`` resets only those teams.

        Returns:
            ``obs (B, 22 N) float32`` and the infos arrays.

        Raises:
            ScenarioError: A bad seed, mask or option.
        """
        if isinstance(seed, int):
            super().reset(seed=seed)
        obs, infos = self.venv.reset(seed=seed, options=options)
        if options and "reset_mask" in options:
            self._restart &= ~np.asarray(options["reset_mask"], dtype=np.bool_)
        else:
            self._restart[:] = False
        return self._flatten(obs), infos

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[FloatArray, npt.NDArray[np.float64], BoolArray, BoolArray, dict[str, Any]]:
        """Apply team ``b``'s action ``actions[b]`` (robot ``i``'s part at ``3 i .. 3 i + 2``).

        Args:
            actions: ``(B, 3 N)`` in [-1, 1].

        Returns:
            ``(obs (B, 22 N) float32, rewards (B,) float64, terminations (B,),
            truncations (B,), infos)``; see the class docstring for autoreset.

        Raises:
            ScenarioError: ``actions`` does not have shape ``(B, 3 N)``, leaves
                [-1, 1], or :meth:`reset` was not called.
        """
        try:
            flat = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ScenarioError("actions", f"expected numbers: {error}") from None
        shape = (self.num_envs, 3 * self.n)
        if flat.shape != shape:
            raise ScenarioError("actions", f"expected shape {shape}, got {flat.shape}")
        obs, _, terminated, truncated, infos = self.venv.step(
            flat.reshape(self.num_envs, self.n, 3)
        )
        # JointControlEnv: float(np.mean([reward of each robot])), rewards in float64.
        rewards = np.mean(-infos["position_error_m"], axis=1)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            rewards[self._restart] = 0.0
            self._restart = terminated | truncated
        flat_obs = self._flatten(obs)
        ended = terminated | truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP and ended.any():
            new_obs, new_infos = self.venv.reset(options={"reset_mask": ended})
            final_obs = np.full(self.num_envs, None, dtype=object)
            for b in np.flatnonzero(ended):
                final_obs[b] = flat_obs[b]
            flat_obs = np.where(ended[:, None], self._flatten(new_obs), flat_obs)
            new_infos.update(
                final_obs=final_obs,
                _final_obs=ended.copy(),
                final_info=infos,
                _final_info=ended.copy(),
            )
            infos = new_infos
        return flat_obs, rewards, terminated, truncated, infos

    def state(self) -> FloatArray:
        """``(B, 10 N + 1)`` every team's global state (``formation_v0``'s ``state()``)."""
        return self.venv.state()

    def render(self) -> None:
        """Nothing to render: the batched view has no render mode."""
        return None

    def close_extras(self, **kwargs: Any) -> None:
        """Release the core (nothing to close in the batched view)."""
        venv = getattr(self, "venv", None)  # None: __init__ raised, then __del__ closes
        if venv is not None:
            venv.close()

    def _flatten(self, obs: FloatArray) -> FloatArray:
        return np.ascontiguousarray(obs.reshape(self.num_envs, -1), dtype=np.float32)
