"""Angle helpers shared by the world's modules (radians)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["wrap", "wrap_angle"]

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles in radians to the interval (-pi, pi].

    Example:
        >>> wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi / 2])).round(4).tolist()
        [3.1416, 3.1416, -1.5708]
    """
    wrapped: NDArray[np.float64] = math.pi - np.mod(math.pi - angle, _TWO_PI)
    return wrapped


def wrap(angle: float) -> float:
    """Wrap one angle in radians to (-pi, pi]: :func:`wrap_angle` for a Python float.

    Example:
        >>> round(wrap(3 * math.pi / 2), 4)
        -1.5708
    """
    return math.pi - (math.pi - angle) % _TWO_PI
