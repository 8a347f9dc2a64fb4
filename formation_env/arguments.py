"""Checks of the plain arguments of the library's entry points (seeds, counts).

Each raises a :class:`~formation_env.errors.ScenarioError` whose message
starts with the argument's name, before any work is done.

>>> check_seed(3)
3
>>> check_seed(-1)
Traceback (most recent call last):
...
formation_env.errors.ScenarioError: seed: expected a whole number >= 0, got -1
"""

from __future__ import annotations

from typing import Any

from formation_env.errors import ScenarioError

__all__ = ["check_seed", "check_whole"]


def check_whole(value: Any, field: str, *, minimum: int = 1) -> int:
    """``value`` when it is a whole number ``>= minimum`` (not a bool).

    Raises:
        ScenarioError: Anything else (field ``field``).
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ScenarioError(field, f"expected a whole number >= {minimum}, got {value!r}")
    return value


def check_seed(value: Any, field: str = "seed") -> int:
    """``value`` when it is a valid seed: a whole number ``>= 0`` (numpy refuses negative seeds).

    Raises:
        ScenarioError: Anything else (field ``field``).
    """
    return check_whole(value, field, minimum=0)
