"""Exact decimal numbers and interval strings of the scenario format.

Costs, attribute weights, positions and range bounds are exact decimals
(``0.1 + 0.2 == 0.3``), because ties between costs decide the control graph.
A number read from YAML or JSON as a binary float is turned back into the
decimal it was written as through its shortest round-trip ``repr``.

Ranges are interval strings such as ``"[200, 1500]"`` or ``"(40, 90]"``: ``[``
and ``]`` close an end, ``(`` and ``)`` open it (README, *Scenario format*).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any

from formation_env.errors import ScenarioError

__all__ = ["INF", "Interval", "decimal_places", "format_decimal", "parse_cost", "to_decimal"]

INF = Decimal("Infinity")

_INF_WORDS = {"inf", "+inf", ".inf", "+.inf", "infinity", "+infinity"}
_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|infinity)"
_INTERVAL = re.compile(rf"^\s*([\[(])\s*({_NUMBER})\s*,\s*({_NUMBER})\s*([\])])\s*$", re.IGNORECASE)


def to_decimal(value: Any, field: str, *, allow_inf: bool = False) -> Decimal:
    """Return ``value`` as an exact :class:`~decimal.Decimal`.

    Args:
        value: An int, a float (read back through its shortest ``repr``, so that
            ``0.1`` means one tenth), a numeric string or a Decimal.
        field: Field path used in the error message.
        allow_inf: Whether ``inf`` (positive infinity) is acceptable.

    Raises:
        ScenarioError: ``value`` is not a number, is NaN, or is infinite when
            ``allow_inf`` is false.

    Example:
        >>> to_decimal(0.1, "cost") + to_decimal(0.2, "cost") == to_decimal("0.3", "cost")
        True
    """
    if isinstance(value, bool) or not isinstance(value, int | float | str | Decimal):
        raise ScenarioError(field, f"expected a number, got {value!r}")
    if isinstance(value, str) and value.strip().lower() in _INF_WORDS:
        result = INF
    elif isinstance(value, float):
        if math.isnan(value):
            raise ScenarioError(field, f"expected a number, got {value!r}")
        result = INF if value == math.inf else -INF if value == -math.inf else Decimal(repr(value))
    else:
        try:
            result = Decimal(value.strip() if isinstance(value, str) else value)
        except InvalidOperation:
            raise ScenarioError(field, f"expected a number, got {value!r}") from None
    if result.is_nan():
        raise ScenarioError(field, f"expected a number, got {value!r}")
    if result.is_infinite() and not (allow_inf and result > 0):
        raise ScenarioError(field, f"expected a finite number, got {value!r}")
    return result


def parse_cost(value: Any, field: str) -> Decimal:
    """Return a table cost: a non-negative exact decimal or :data:`INF`.

    Raises:
        ScenarioError: The cost is negative or not a number.
    """
    cost = to_decimal(value, field, allow_inf=True)
    if cost < 0:
        raise ScenarioError(field, f"a cost must be non-negative, got {value!r}")
    return cost


def decimal_places(value: Decimal) -> int:
    """Number of digits after the decimal point needed to write ``value`` exactly.

    Example:
        >>> decimal_places(Decimal("651.04")), decimal_places(Decimal("1E+3"))
        (2, 0)
    """
    if not value.is_finite():
        return 0
    exponent = value.normalize().as_tuple().exponent
    assert isinstance(exponent, int)  # finite decimals have an integer exponent
    return max(0, -exponent)


def format_decimal(value: Decimal) -> str:
    """Write ``value`` without exponent, e.g. ``1E+3`` as ``1000``; infinity as ``inf``."""
    if value.is_infinite():
        return "inf" if value > 0 else "-inf"
    text = format(value.normalize(), "f")
    return text


@dataclass(frozen=True)
class Interval:
    """An interval of the real line with open or closed ends.

    Attributes:
        lo: Lower end (may be ``-inf`` only for distance ranges).
        hi: Upper end (may be ``inf``).
        lo_closed: Whether ``lo`` belongs to the interval.
        hi_closed: Whether ``hi`` belongs to the interval.
    """

    lo: Decimal
    hi: Decimal
    lo_closed: bool = True
    hi_closed: bool = True

    @classmethod
    def parse(cls, text: Any, field: str) -> Interval:
        """Parse an interval string such as ``"[-90, -40)"``.

        Raises:
            ScenarioError: The string is malformed or the interval is empty.

        Example:
            >>> Interval.parse("(40, 90]", "pan[2].range")
            Interval(lo=Decimal('40'), hi=Decimal('90'), lo_closed=False, hi_closed=True)
        """
        match = _INTERVAL.match(text) if isinstance(text, str) else None
        if match is None:
            raise ScenarioError(
                field,
                f'expected an interval string such as "[-35, 35]" or "(40, 90]", got {text!r}',
            )
        opening, lo_text, hi_text, closing = match.groups()
        lo = _bound(lo_text)
        hi = _bound(hi_text)
        interval = cls(lo, hi, opening == "[", closing == "]")
        if lo > hi or (lo == hi and not (interval.lo_closed and interval.hi_closed)):
            raise ScenarioError(field, f"the interval {text!r} is empty")
        if (lo.is_infinite() and interval.lo_closed) or (hi.is_infinite() and interval.hi_closed):
            raise ScenarioError(field, f"an infinite end must be open in {text!r}")
        return interval

    def __str__(self) -> str:
        return (
            f"{'[' if self.lo_closed else '('}{format_decimal(self.lo)}, "
            f"{format_decimal(self.hi)}{']' if self.hi_closed else ')'}"
        )

    def __add__(self, other: Interval) -> Interval:
        """Minkowski sum, closed at an end only when both summed ends are closed."""
        return Interval(
            self.lo + other.lo,
            self.hi + other.hi,
            self.lo_closed and other.lo_closed,
            self.hi_closed and other.hi_closed,
        )

    def __contains__(self, value: object) -> bool:
        if not isinstance(value, int | float | Decimal):
            return False
        number = Decimal(value) if not isinstance(value, Decimal) else value
        above = number >= self.lo if self.lo_closed else number > self.lo
        below = number <= self.hi if self.hi_closed else number < self.hi
        return above and below

    @property
    def is_finite(self) -> bool:
        """Whether both ends are finite."""
        return self.lo.is_finite() and self.hi.is_finite()


def _bound(text: str) -> Decimal:
    lowered = text.lower().lstrip("+")
    if lowered in ("inf", "infinity"):
        return INF
    if lowered in ("-inf", "-infinity"):
        return -INF
    return Decimal(text)
