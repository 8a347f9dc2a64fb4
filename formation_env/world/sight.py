"""Line of sight between robots, blocked by robot bodies and obstacle segments.

Vectorised over all robots: points are complex numbers ``x + iy``, so one
outer product gives every robot's dot and cross products with every sight
line at once. SI units (metres).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError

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


def _complex(points: FloatArray) -> NDArray[np.complex128]:
    """Points of shape (..., 2) as complex numbers ``x + iy`` of shape (...)."""
    return np.ascontiguousarray(points, dtype=np.float64).view(np.complex128)[..., 0]


def _clear(
    z: NDArray[np.complex128],
    v: NDArray[np.complex128],
    radii: FloatArray,
    targets: IntArray,
    has: BoolArray,
    segments: FloatArray,
) -> BoolArray:
    """Line-of-sight test for valid inputs; rows without target come out False.

    Points are complex numbers of shape ``(..., N)`` (any leading batch
    shape, one team per row); robot ``i`` looks along ``v[i] = z[t] - z[i]``.
    For every robot ``h``, ``(z[i] - z[h]) * conj(v[i])`` holds ``dot`` (real
    part) and ``cross`` (imaginary part); ``h`` blocks when
    ``-|v|^2 < dot < 0`` and ``cross^2 < r_h^2 |v|^2``. The robot itself
    (``dot == 0``) and its target (whose ``dot`` *is* ``-|v|^2``) fall out exactly.
    Every team's result is computed element by element, so it does not depend
    on the other rows of the batch.
    """
    back = np.conj(v)[..., None]
    product = (z[..., :, None] - z[..., None, :]) * back
    dot = product.real
    negative_length2 = np.take_along_axis(dot, targets[..., None], axis=-1)
    cross = product.imag
    blocking = (dot < 0) & (dot > negative_length2)
    blocking &= cross * cross < negative_length2 * -(radii * radii)
    clear: BoolArray = np.asarray(has & ~blocking.any(axis=-1))
    if segments.shape[0]:
        clear &= ~_crosses(z, back, targets, _complex(segments))
    return clear


def _crosses(
    z: NDArray[np.complex128],
    back: NDArray[np.complex128],
    targets: IntArray,
    ends: NDArray[np.complex128],
) -> BoolArray:
    """(..., N): whether the sight line ``z -> z[targets]`` meets any segment ``ends[s]``.

    Touching counts: each segment's ends must not lie strictly on one side of
    the other's line. Collinear pairs meet only if their bounding boxes overlap.
    """
    c = ends[:, 0]
    d = ends[:, 1]
    wall = np.conj(d - c)
    from_c = z[..., None] - c
    side_a = (from_c * wall).imag  # sides of the sight line's ends of segment s
    side_b = np.take_along_axis(side_a, targets[..., None], axis=-2)
    side_c = (from_c * back).imag  # sides of the segment's ends of sight line i
    side_d = ((z[..., None] - d) * back).imag
    worst = np.maximum(side_a * side_b, side_c * side_d)
    meets = worst <= 0
    touching = worst == 0  # rare: an end exactly on the other line, or collinear
    if touching.any():
        collinear = touching & (side_a == 0) & (side_b == 0)
        a = z[..., None]
        b = np.take_along_axis(z, targets, axis=-1)[..., None]
        overlap = _overlap(a.real, b.real, c.real, d.real) & _overlap(
            a.imag, b.imag, c.imag, d.imag
        )
        meets &= ~collinear | overlap
    result: BoolArray = np.asarray(meets.any(axis=-1))
    return result


def _overlap(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> BoolArray:
    """Whether intervals ``[min(a, b), max(a, b)]`` and ``[min(c, d), max(c, d)]`` overlap."""
    low = np.maximum(np.minimum(a, b), np.minimum(c, d))
    high = np.minimum(np.maximum(a, b), np.maximum(c, d))
    result: BoolArray = low <= high
    return result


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
    z = _complex(points)
    return _clear(z, z[index] - z, body, index, index >= 0, walls)
