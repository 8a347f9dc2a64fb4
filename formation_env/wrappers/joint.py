"""``JointControlEnv``: the whole team as one Gymnasium agent (centralised control).

One action moves every robot, one observation shows every robot's own
observation: the single-agent view that stable-baselines3 and Gymnasium's
wrappers expect, for centralised-control baselines. Registered as
``formation_env/JointControl-v0``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from formation_env.envs.formation_v0 import FormationEnv
from formation_env.errors import ScenarioError
from formation_env.scenario import Scenario

__all__ = ["JointControlEnv"]

# gymnasium.Env declares ``metadata`` an instance attribute (so no ClassVar);
# gymnasium.make reads it from the class before building an env.
_METADATA: dict[str, Any] = {
    "render_modes": ["human", "rgb_array"],
    "render_fps": FormationEnv.metadata["render_fps"],
}


class JointControlEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Every robot of ``formation_v0`` driven by one flat action.

    Action: ``Box(-1, 1, (3 N,))``, float32: robot ``i``'s forward speed, turn
    rate and pan rate (the per-agent action of ``formation_v0``) at indices
    ``3 i .. 3 i + 2``, robots in the scenario's order.

    Observation: ``Box`` of ``22 N`` float32 values: robot ``i``'s
    ``formation_v0`` observation at indices ``22 i .. 22 i + 21`` (the table in
    :mod:`formation_env.envs.formation_v0`).

    Reward: the mean of the robots' rewards, i.e. minus the mean position
    error of the team in metres (the leader counts 0), so that its scale does
    not grow with the team. Termination and truncation are the team's.
    ``info`` holds ``agents`` (every robot's ``formation_v0`` info) and
    ``team``.

    The wrapped env is :attr:`parallel_env`, whose control-graph API
    (``set_target``, ``set_leader``, ...) works as usual.

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        course: A course name or :class:`~formation_env.world.config.Course`.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        max_cycles: Steps before truncation.
        **options: Options of ``formation_v0``.

    Example:
        >>> import gymnasium, formation_env
        >>> env = gymnasium.make("formation_env/JointControl-v0", scenario="aibo-diamond")
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, env.action_space.shape
        ((88,), (12,))
    """

    metadata = _METADATA

    def __init__(
        self,
        scenario: str | Path | Scenario = "aibo-diamond",
        course: Any = None,
        render_mode: str | None = None,
        max_cycles: int = 1500,
        **options: Any,
    ) -> None:
        self.parallel_env = FormationEnv(scenario, course, render_mode, max_cycles, **options)
        self.render_mode = render_mode
        names = self.parallel_env.possible_agents
        self._names = names
        one = self.parallel_env.observation_space(names[0])
        n = len(names)
        self.observation_space = spaces.Box(
            np.tile(one.low, n), np.tile(one.high, n), dtype=np.float32
        )
        self.action_space = spaces.Box(-1.0, 1.0, (3 * n,), dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; the same ``seed`` gives the same episode.

        Raises:
            ScenarioError: A bad ``seed`` or ``options`` (checked by the parallel env first).
        """
        observations, infos = self.parallel_env.reset(seed=seed, options=options)
        super().reset(seed=seed)
        return self._flatten(observations), self._info(infos)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply robot ``i``'s part ``action[3 i : 3 i + 3]`` to every robot ``i``.

        Raises:
            ScenarioError: ``action`` does not have shape ``(3 N,)`` or leaves [-1, 1]
                (field ``action``, or ``actions['A'][j]`` for value ``j`` of robot A's part).
        """
        flat = np.asarray(action, dtype=np.float64)
        if flat.shape != self.action_space.shape:
            raise ScenarioError(
                "action", f"expected shape {self.action_space.shape}, got {flat.shape}"
            )
        parts = flat.reshape(-1, 3)
        actions = {name: parts[i] for i, name in enumerate(self._names)}
        observations, rewards, terminations, truncations, infos = self.parallel_env.step(actions)
        reward = float(np.mean([rewards[name] for name in self._names]))
        terminated = any(terminations.values())
        truncated = any(truncations.values()) and not terminated
        return self._flatten(observations), reward, terminated, truncated, self._info(infos)

    def render(self) -> Any:
        """Render the team (see :meth:`FormationEnv.render`): an ``(H, W, 3)`` uint8 frame or None.

        Typed ``Any`` because :meth:`gymnasium.Env.render` returns an unbound type variable.
        """
        return self.parallel_env.render()

    def close(self) -> None:
        """Close the render window, if any."""
        self.parallel_env.close()

    def _flatten(self, observations: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([observations[name] for name in self._names])

    def _info(self, infos: dict[str, dict[str, Any]]) -> dict[str, Any]:
        team = infos[self._names[0]]["team"] if infos else {}
        return {"agents": infos, "team": team}
