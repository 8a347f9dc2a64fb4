"""The check of a number field that every world configuration shares.

:func:`_finite` validates one numeric field of a frozen configuration
(:mod:`formation_env.world.config`, :mod:`formation_env.world.fault_config`)
and names the field in its :class:`~formation_env.errors.ScenarioError`; it
is its own module so that both configurations use the one check without
importing each other.
"""

from __future__ import annotations

import math

from formation_env.errors import ScenarioError

__all__: list[str] = []


def _finite(
    owner: str,
    name: str,
    value: float,
    *,
    low: float | None = None,
    high: float | None = None,
    strict_low: bool = False,
) -> float:
    """Check that ``value`` is a finite real within bounds; return it as float."""
    field_name = f"{owner}.{name}"
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(field_name, f"expected a finite number, got {value!r}")
    if low is not None and (value <= low if strict_low else value < low):
        relation = ">" if strict_low else ">="
        raise ScenarioError(field_name, f"must be {relation} {low}, got {value!r}")
    if high is not None and value > high:
        raise ScenarioError(field_name, f"must be <= {high}, got {value!r}")
    return float(value)
