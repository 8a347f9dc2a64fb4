"""PettingZoo environments: ``formation_v0``.

Example:
    >>> import formation_env
    >>> env = formation_env.parallel_env(scenario="aibo-diamond", course="straight-6m")
    >>> observations, infos = env.reset(seed=1)
    >>> sorted(observations)
    ['Gavri', 'Poli', 'Shayke', 'Ubu']
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from formation_env.scenario import Scenario

if TYPE_CHECKING:
    from formation_env.envs.formation_v0 import FormationEnv

__all__ = ["ENV_ID", "FormationEnv", "env", "parallel_env", "raw_env"]

ENV_ID = "formation_v0"


def parallel_env(
    scenario: str | Path | Scenario = "aibo-diamond",
    course: Any = None,
    render_mode: str | None = None,
    max_cycles: int = 1500,
    **options: Any,
) -> FormationEnv:
    """The ``formation_v0`` PettingZoo parallel env (see :class:`FormationEnv`).

    Args:
        scenario: A preset name, a scenario file or a :class:`Scenario`.
        course: ``straight-6m``, ``turns``, ``obstacles`` or a :class:`Course`;
            ``None``: the scenario's own course, else ``straight-6m``.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        max_cycles: Steps before the episode is truncated.
        **options: Fields of :class:`formation_env.envs.options.EnvOptions`.
    """
    from formation_env.envs.formation_v0 import FormationEnv

    return FormationEnv(scenario, course, render_mode, max_cycles, **options)


def raw_env(**kwargs: Any) -> Any:
    """The AEC form without wrappers (PettingZoo's ``raw_env`` convention).

    A :class:`~formation_env.envs.aec.FormationAEC`: each action is checked
    at its agent's own ``step``.
    """
    from formation_env.envs.aec import FormationAEC

    return FormationAEC(parallel_env(**kwargs))


def env(**kwargs: Any) -> Any:
    """The AEC form of ``formation_v0``, with PettingZoo's order-enforcing checks."""
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper

    return OrderEnforcingWrapper(raw_env(**kwargs))


def __getattr__(name: str) -> Any:
    # The env class needs PettingZoo; importing this package for its options
    # and layouts (as the framework-free core does) must not.
    if name == "FormationEnv":
        from formation_env.envs.formation_v0 import FormationEnv

        return FormationEnv
    raise AttributeError(f"module 'formation_env.envs' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names, ``FormationEnv`` (imported on first use) included."""
    return sorted({*globals(), *__all__})
