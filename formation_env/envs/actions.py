"""Checking ``formation_v0``'s actions: every agent acts, with three numbers in [-1, 1].

An action is ``(forward speed, turn rate, pan rate)`` as fractions of the robot
type's limits, the same box for every agent: a robot whose type cannot reverse
(``reverse: false``) stops instead of driving backwards.

Policies that sample from a Gaussian and squash or clip in float32 produce
values a rounding error outside the box (``1 + 1e-7``); like Stable-Baselines3,
which clips actions to the space, the env clips values within
:data:`ACTION_TOLERANCE` of the box and rejects anything further out, and
anything that is not a finite number, naming the agent and the index.

The leader's forward speed and turn rate are ignored unless the env was built
with ``leader_agent=True`` (its path follower drives it), so they are not
checked: a stale or random action for it cannot break an episode. Its pan
rate does pan its sensor, and is checked; the leader may also be left out of
a step's actions, and then holds its pan.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError, UnknownAgentError
from formation_env.kernels.drive import in_unit_box

__all__ = ["ACTION_NAMES", "ACTION_TOLERANCE", "check_action", "commands"]

FloatArray = npt.NDArray[np.float64]

ACTION_NAMES = ("forward speed", "turn rate", "pan rate")
"""What each of an action's three numbers sets, as a fraction of the robot's limit."""

ACTION_TOLERANCE = 1e-6
"""How far outside [-1, 1] a value may lie and still be clipped (float rounding)."""


def check_action(agent: str, action: Any, *, drives: bool = True) -> FloatArray:
    """``agent``'s action as three float64 values in [-1, 1].

    Values within :data:`ACTION_TOLERANCE` outside the box are clipped to it.
    With ``drives=False`` (the leader under its path follower) the forward
    speed and turn rate are not checked and come back as 0; the pan rate is.

    Raises:
        ScenarioError: The action is not three numbers (field ``actions['A']``),
            or a value is not finite or lies further outside [-1, 1] (field
            ``actions['A'][j]``, naming what the value sets).
    """
    try:
        value = np.asarray(action, dtype=np.float64)
    except (ValueError, TypeError):
        raise ScenarioError(
            f"actions[{agent!r}]", f"expected 3 numbers in [-1, 1], got {action!r}"
        ) from None
    if value.shape != (3,):
        raise ScenarioError(f"actions[{agent!r}]", f"expected shape (3,), got {value.shape}")
    if not drives:
        value = np.array([0.0, 0.0, value[2]])
    if in_unit_box(value):
        return value
    for j, x in enumerate(value.tolist()):
        if not abs(x) <= 1.0 + ACTION_TOLERANCE:  # True for NaN
            raise ScenarioError(
                f"actions[{agent!r}][{j}]",
                f"the {ACTION_NAMES[j]} must be a number in [-1, 1], got {x!r}",
            )
    clipped: FloatArray = np.clip(value, -1.0, 1.0)
    return clipped


def commands(
    actions: Mapping[str, Any], agents: Sequence[str], index: Mapping[str, int], ignored: int
) -> FloatArray:
    """A step's actions as an ``(N, 3)`` array in robot id order.

    Args:
        actions: Action per agent name.
        agents: The agents that must act (the live ones).
        index: Robot id per agent name (every possible agent).
        ignored: Id of the robot that does not drive itself (the leader under
            its path follower), or -1: its action may be missing (a zero row)
            and only its pan rate is checked and used.

    Raises:
        UnknownAgentError: An action for an agent the env does not have.
        ScenarioError: An agent's action is missing (field ``actions``, listing
            them), or is bad (see :func:`check_action`).
    """
    command = np.zeros((len(index), 3))
    for agent, action in actions.items():
        i = index.get(agent, -1)
        if i < 0:
            raise UnknownAgentError("actions", f"unknown agent {agent!r}; agents are {list(index)}")
        command[i] = check_action(agent, action, drives=i != ignored)
    if len(actions) < len(agents):
        missing = [a for a in agents if a not in actions and index[a] != ignored]
        if missing:
            raise ScenarioError(
                "actions",
                f"no action for {', '.join(missing)}; every agent acts at every step "
                "(the leader may be left out unless leader_agent=True)",
            )
    return command
