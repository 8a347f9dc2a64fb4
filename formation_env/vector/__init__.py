"""Batched front ends of the core: many teams per step.

* :func:`vector_env` / :class:`FormationVectorEnv`: ``B`` teams of
  ``formation_v0`` on ``(B, N, ...)`` arrays (the multi-agent view).
* :class:`formation_env.vector.joint.JointControlVectorEnv`: a Gymnasium
  ``VectorEnv`` of ``JointControl-v0`` (``gymnasium.make_vec``).
* :class:`formation_env.vector.sb3.TeamVecEnv`: a stable-baselines3
  ``VecEnv`` over the same core (imported lazily: stable-baselines3 is an extra).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from formation_env.scenario import Scenario
from formation_env.vector.teams import AUTORESET_MODES, FormationVectorEnv

__all__ = ["AUTORESET_MODES", "FormationVectorEnv", "vector_env"]


def vector_env(
    scenario: str | Path | Scenario = "aibo-diamond",
    num_envs: int = 1,
    course: Any = None,
    max_cycles: int = 1500,
    autoreset_mode: str = "next_step",
    **options: Any,
) -> FormationVectorEnv:
    """``num_envs`` teams of ``formation_v0`` stepped together (see :class:`FormationVectorEnv`).

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        num_envs: Number of teams ``B`` (>= 1).
        course: A course name or :class:`~formation_env.world.config.Course`
            (``None``: the scenario's own, else ``straight-6m``).
        max_cycles: Steps before a team's episode is truncated.
        autoreset_mode: ``"next_step"`` (Gymnasium's default), ``"same_step"``
            or ``"disabled"``.
        **options: The options of :func:`formation_env.parallel_env` (faults,
            channel, detection, ...), the same for every team.

    Raises:
        ScenarioError: A bad argument, named in the message.
    """
    return FormationVectorEnv(scenario, num_envs, course, max_cycles, autoreset_mode, **options)
