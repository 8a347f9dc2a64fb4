"""Line of sight between robots, blocked by robot bodies and obstacle segments.

The test is sensing's own (:func:`formation_env.kernels.sensing.clear_lines`,
compiled); this module checks the arguments. SI units (metres).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.kernels.sensing import clear_lines

__all__ = ["line_of_sight"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]


def _vector(value: object, n: int, name: str) -> FloatArray:
    """Return ``value`` as a float array of shape (n,), or raise naming ``name``."""
    array: FloatArray = np.asarray(value, dtype=np.float64)
    if array.shape != (n,):
        raise ScenarioError(name, f"expected an array of shape ({n},), got shape {array.shape}")
    return array


def _floats(array: object) -> FloatArray:
    """``array`` as a C-contiguous float64 array (the kernels' argument type)."""
    result: FloatArray = np.ascontiguousarray(array, dtype=np.float64)
    return result


def _check_targets(targets: object, n: int) -> IntArray:
    array = np.asarray(targets)
    if array.shape != (n,) or array.dtype.kind not in "iu":
        raise ScenarioError("targets", f"expected {n} integer robot indices, got {targets!r}")
    if n and (array.min() < -1 or array.max() >= n):
        raise ScenarioError("targets", f"indices must be -1 (none) or in [0, {n}), got {targets!r}")
    return array.astype(np.intp, copy=False)


def _check_segments(segments: object) -> FloatArray:
    array = np.asarray(segments, dtype=np.float64)
    if array.ndim != 3 or array.shape[1:] != (2, 2):
        raise ScenarioError("segments", f"expected shape (S, 2, 2), got {array.shape}")
    return array


def line_of_sight(
    positions: FloatArray,
    radii: FloatArray,
    targets: IntArray,
    segments: FloatArray,
) -> BoolArray:
    """Whether each robot's sight line to its target is clear, shape (N,).

    The sight line of robot ``i`` runs from its centre to the centre of
    ``targets[i]``. A third robot ``h`` (neither ``i`` nor the target) blocks
    it when its centre projects strictly between the two ends and lies closer
    than ``radii[h]`` to the line; an obstacle segment (of zero thickness)
    blocks it when the two segments cross or touch.

    Args:
        positions: Robot centres, shape (N, 2), m.
        radii: Body radii, shape (N,), m.
        targets: Index of each robot's target, shape (N,); ``-1`` for none
            (then the result is False).
        segments: Obstacle segments, shape (S, 2, 2): ``segments[s] = [[x0, y0], [x1, y1]]``, m.

    Raises:
        ScenarioError: An argument has the wrong shape or a target index is invalid.

    Example:
        >>> positions = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.05]])
        >>> line_of_sight(positions, np.full(3, 0.1), np.array([1, -1, 0]), np.zeros((0, 2, 2)))
        array([False, False,  True])
    """
    points = np.asarray(positions, dtype=np.float64)
    n = points.shape[0]
    if points.shape != (n, 2):
        raise ScenarioError("positions", f"expected shape (N, 2), got {points.shape}")
    body = _vector(radii, n, "radii")
    index = _check_targets(targets, n)
    walls = _check_segments(segments)
    out = np.empty((1, n), dtype=np.bool_)
    clear_lines(
        np.ascontiguousarray(points[None]),
        index.astype(np.int64)[None],
        np.ascontiguousarray(body),
        np.ascontiguousarray(walls),
        out,
    )
    result: BoolArray = out[0]
    return result
