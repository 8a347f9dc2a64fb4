"""The AEC form of ``formation_v0``: PettingZoo's conversion, checking each action in its turn.

PettingZoo's :class:`~pettingzoo.utils.conversions.parallel_to_aec_wrapper`
collects the cycle's actions and hands them to the parallel env at the last
agent, so a bad action would be reported at that agent's ``step``, not at the
one that gave it. :class:`FormationAEC` checks each action in its own turn.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec_wrapper

from formation_env.envs.formation_v0 import FormationEnv

__all__ = ["FormationAEC"]


class FormationAEC(parallel_to_aec_wrapper):  # type: ignore[misc]  # untyped in PettingZoo
    """``parallel_to_aec_wrapper`` of a :class:`FormationEnv` that checks actions in turn."""

    env: FormationEnv

    def __init__(self, parallel_env: FormationEnv) -> None:
        super().__init__(parallel_env)

    def step(self, action: Any) -> None:
        """Take the selected agent's action, checked now (see :meth:`FormationEnv.check_action`).

        Raises:
            ScenarioError: A bad action, at the agent that gave it; the cycle's
                other actions are kept, so the same agent may try again.
        """
        agent = self.agent_selection
        dead = self.terminations.get(agent, False) or self.truncations.get(agent, False)
        if not dead:
            self.env.check_action(agent, action)
        super().step(action)
