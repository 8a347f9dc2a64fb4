"""Occlusion (thesis Algorithm 2): which sight lines a third robot's body blocks.

Every test is exact on the integer-scaled coordinates of
:class:`~formation_env.graphs.geometry.FormationGeometry`; for large
formations only robots near the source are examined (a k-d tree finds them).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.graphs.geometry import FormationGeometry

__all__ = ["blocks", "occluded"]

IntArray = npt.NDArray[np.int64]
_DENSE_LIMIT = 64


def occluded(
    geometry: FormationGeometry, source: IntArray, target: IntArray
) -> npt.NDArray[np.bool_]:
    """For each edge, whether a third robot's body blocks the sight line (Algorithm 2)."""
    first = np.ones(len(source), dtype=bool)
    first[1:] = (source[1:] != source[:-1]) | (target[1:] != target[:-1])
    pair_of_edge = np.cumsum(first) - 1
    pi, pj = source[first], target[first]
    c, radii = geometry.coords, geometry.radii
    if len(c) <= _DENSE_LIMIT:
        # Every robot against every pair: (pairs, robots) arrays.
        ox, oy = c[pi, 0][:, None], c[pi, 1][:, None]
        blocked = blocks(
            c[None, :, 0] - ox,
            c[None, :, 1] - oy,
            c[pj, 0][:, None] - ox,
            c[pj, 1][:, None] - oy,
            radii[None, :],
        )
        blocked_pair = blocked.any(axis=1)
    else:
        rep, h = _nearby_occluders(geometry, pi, pj)
        i, j = pi[rep], pj[rep]
        blocked = blocks(
            c[h, 0] - c[i, 0], c[h, 1] - c[i, 1], c[j, 0] - c[i, 0], c[j, 1] - c[i, 1], radii[h]
        )
        blocked_pair = np.zeros(len(pi), dtype=bool)
        blocked_pair[rep[blocked]] = True
    result: npt.NDArray[np.bool_] = np.asarray(blocked_pair)[pair_of_edge]
    return result


def _nearby_occluders(
    geometry: FormationGeometry, pi: IntArray, pj: IntArray
) -> tuple[IntArray, IntArray]:
    """(pair index, robot) combinations with the robot close enough to the source to block."""
    from scipy.spatial import cKDTree

    pos = geometry.positions
    length = np.hypot(*(pos[pj] - pos[pi]).T)
    reach = np.zeros(len(pos))
    np.maximum.at(reach, pi, length)
    max_radius = float(max(geometry.radii.tolist())) / 10**geometry.places
    sources = np.unique(pi)
    tree = cKDTree(pos)
    radius = (reach[sources] + max_radius) * (1 + 1e-9) + 1e-9
    neighbours = tree.query_ball_point(pos[sources], r=radius)
    lists: list[npt.NDArray[np.int64]] = [np.zeros(0, dtype=np.int64)] * len(pos)
    for s, nb in zip(sources.tolist(), neighbours, strict=True):
        lists[s] = np.asarray(nb, dtype=np.int64)
    counts = np.array([len(lists[s]) for s in pi.tolist()], dtype=np.int64)
    rep = np.repeat(np.arange(len(pi)), counts)
    h = (
        np.concatenate([lists[s] for s in pi.tolist()])
        if counts.sum()
        else np.zeros(0, dtype=np.int64)
    )
    return rep, h


def blocks(
    ax: npt.NDArray[Any],
    ay: npt.NDArray[Any],
    bx: npt.NDArray[Any],
    by: npt.NDArray[Any],
    r: npt.NDArray[Any],
) -> npt.NDArray[np.bool_]:
    """Whether a robot at offset ``a`` from the source blocks the sight line to offset ``b``.

    It blocks when its projection falls strictly inside the segment and its
    centre is closer than its radius ``r`` to the line (exactly on it when
    ``r`` is 0). Offsets are exact scaled integers; arrays broadcast.
    """
    dot = ax * bx + ay * by
    length2 = bx * bx + by * by
    cross = ax * by - ay * bx
    between = (dot > 0) & (dot < length2)
    # distance < r  <=>  cross^2 < r^2 |b|^2, decided in floats and re-checked exactly near ties.
    lhs = cross.astype(np.float64) ** 2
    rhs = r.astype(np.float64) ** 2 * length2.astype(np.float64)
    close = np.where(r > 0, lhs < rhs, cross == 0)
    near = between & (r > 0) & (np.abs(lhs - rhs) <= 1e-9 * np.maximum(lhs, rhs))
    if near.any():
        shape = close.shape
        cross_b, r_b, length2_b = (np.broadcast_to(x, shape) for x in (cross, r, length2))
        for index in zip(*np.nonzero(near), strict=True):
            close[index] = int(cross_b[index]) ** 2 < int(r_b[index]) ** 2 * int(length2_b[index])
    return np.asarray(between & close, dtype=bool)
