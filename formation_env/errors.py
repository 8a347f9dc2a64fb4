"""Exceptions raised by formation-env.

Every error caused by bad input is a :class:`ScenarioError` (a
:class:`ValueError`) whose message starts with the path of the offending field,
such as ``robots[2].position``, and shows the bad value. The command line turns
these into exit status 2 and one line on standard error. Two kinds of misuse
of an env are ScenarioErrors that also carry the type the ecosystem expects:
:class:`ResetNeededError` (Gymnasium's ``ResetNeeded``) and
:class:`UnknownAgentError` (a ``KeyError``).
"""

from __future__ import annotations

from gymnasium.error import ResetNeeded

__all__ = [
    "FormationEnvError",
    "NoLegalControlGraphError",
    "ResetNeededError",
    "ScenarioError",
    "UnknownAgentError",
]


class FormationEnvError(Exception):
    """Base class of every exception that formation-env raises on purpose."""


class ScenarioError(FormationEnvError, ValueError):
    """A scenario, preset name or argument is malformed or inconsistent.

    Attributes:
        field: Path of the offending field, e.g. ``robots[2].position``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class NoLegalControlGraphError(ScenarioError):
    """No legal control graph exists (some follower cannot reach the leader).

    Attributes:
        leader: The leader that was tried (the best candidate when none was given).
        unreachable: Names of the robots that have no monitoring path to it.
    """

    def __init__(self, field: str, leader: str, unreachable: list[str], message: str) -> None:
        self.leader = leader
        self.unreachable = unreachable
        super().__init__(field, message)


class ResetNeededError(ScenarioError, ResetNeeded):
    """An env was used before its first ``reset()`` (or stepped after its episode ended).

    Both a :class:`ScenarioError` (the message starts with the method, e.g.
    ``state: call reset() first``) and Gymnasium's
    :class:`gymnasium.error.ResetNeeded`, which is what Gymnasium's own
    wrappers raise for the same mistake.
    """


class UnknownAgentError(ScenarioError, KeyError):
    """An agent name that the env does not have; the message lists the agents.

    Also a :class:`KeyError`, as looking the name up in PettingZoo's
    ``observation_spaces`` or ``action_spaces`` dictionaries would raise.
    """

    def __str__(self) -> str:
        # KeyError would print the message quoted, as a key.
        return ScenarioError.__str__(self)
