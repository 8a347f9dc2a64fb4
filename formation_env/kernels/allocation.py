"""Compiled kernels of the allocation of robots to places (:mod:`formation_env.graphs.allocation`).

A *class* is a set of interchangeable robots; the tables are precomputed per
class and place, so that an allocation only assembles its edges:

* ``weight[c, d, p, q]``: weight (integer units) of the cheapest edge from a
  robot of class ``c`` at place ``p`` to a robot of class ``d`` at place ``q``,
  before occlusion; ``-1`` when there is none;
* ``blocks[p, q, r, k]``: whether a body of radius number ``k`` at place ``r``
  blocks the sight line from place ``p`` to place ``q``;
* ``radius_index[c]``, ``lead_cost[c]`` (integer units) and ``can_lead[c]``.

An allocation is ``place_of[i]``, the place of robot ``i``. Its *key* packs the
objective ``(sum of C(v) + lead cost, sum of H(v))`` of its best legal leader
into ``cost * N**2 + hops`` (``N`` robots, so ``hops < N**2``); a key of at
least :data:`NO_KEY` means that no leader gives a legal control graph. Labels toward every leader
come from one Floyd-Warshall pass on the packed weights ``w * N + 1``, as in
:mod:`formation_env.graphs.labels`; the caller checks beforehand that every key
fits in int64.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["NO_KEY", "allocation_key", "best_allocation"]

NO_KEY = 2**62
"""The least key of an allocation without a legal control graph."""

_NO_PATH = 2**61

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@njit(cache=True)
def allocation_key(
    place_of: IntArray,
    robot_class: IntArray,
    weight: IntArray,
    blocks: BoolArray,
    radius_index: IntArray,
    lead_cost: IntArray,
    can_lead: BoolArray,
    scratch: IntArray,
) -> int:
    """The packed objective of one allocation.

    Without a legal leader, the key is :data:`NO_KEY` plus the fewest robots
    that cannot reach a robot that may lead (``N`` when none may), so that a
    local search can move towards legal allocations.

    Args:
        place_of: Place of each robot.
        robot_class: Class of each robot.
        weight: Edge weights per (class, class, place, place), ``-1`` for none.
        blocks: Occlusion per (place, place, place, radius number).
        radius_index: Radius number of each class.
        lead_cost: Lead cost of each class, in the units of ``weight``.
        can_lead: Whether a robot of each class may lead.
        scratch: An ``(N, N)`` int64 work array.
    """
    n = len(place_of)
    at = np.empty(n, dtype=np.int64)
    for i in range(n):
        at[place_of[i]] = robot_class[i]
    d = scratch
    for p in range(n):
        for q in range(n):
            d[p, q] = _NO_PATH
        d[p, p] = 0
        for q in range(n):
            w = weight[at[p], at[q], p, q]
            if q == p or w < 0:
                continue
            blocked = False
            for r in range(n):
                if r != p and r != q and blocks[p, q, r, radius_index[at[r]]]:
                    blocked = True
                    break
            if not blocked:
                d[p, q] = w * n + 1
    for k in range(n):
        for p in range(n):
            dpk = d[p, k]
            if dpk >= _NO_PATH:
                continue
            for q in range(n):
                via = dpk + d[k, q]
                if via < d[p, q]:
                    d[p, q] = via
    best = NO_KEY + n
    for leader in range(n):
        c = at[leader]
        if not can_lead[c]:
            continue
        cost = lead_cost[c]
        hops = 0
        missing = 0
        for v in range(n):
            x = d[v, leader]
            if x >= _NO_PATH:
                missing += 1
            else:
                cost += x // n
                hops += x % n
        key = NO_KEY + missing if missing else cost * n * n + hops
        if key < best:
            best = key
    return best


@njit(cache=True)
def best_allocation(
    robot_class: IntArray,
    previous_mate: IntArray,
    weight: IntArray,
    lower: IntArray,
    blocks: BoolArray,
    radius_index: IntArray,
    lead_cost: IntArray,
    can_lead: BoolArray,
) -> tuple[int, IntArray, int]:
    """The least key over every allocation, by depth-first branch and bound.

    Robot 0 is placed first, then robot 1, and so on, each trying the free
    places in increasing order: allocations come in the lexicographic order
    of ``place_of``, so the first one that reaches the least key is the
    tie-break's. A robot takes a place after that of ``previous_mate`` (the
    previous robot of its class, ``-1`` for none): of the allocations that
    only swap interchangeable robots, which share their key, only the least
    is visited. A partial allocation is dropped when a lower bound of its
    key is no better than the best key so far. The bound counts for every
    placed robot ``lower[c, p]`` (its cheapest edge from its place, which
    its path cost cannot undercut), for every other its class's least
    ``lower``, less the largest of these (the leader pays none), plus the
    least lead cost and one hop per follower.

    Returns:
        ``(key, place_of, visited)``: the best key (:data:`NO_KEY` if none is legal), its
        allocation and the number of complete allocations evaluated.
    """
    n = len(robot_class)
    classes = len(lead_cost)
    least = np.zeros(classes, dtype=np.int64)
    for c in range(classes):
        least[c] = lower[c].min()
    least_lead = NO_KEY
    for c in range(classes):
        if can_lead[c] and lead_cost[c] < least_lead:
            least_lead = lead_cost[c]
    place_of = np.full(n, -1, dtype=np.int64)
    best_place = np.full(n, -1, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    scratch = np.empty((n, n), dtype=np.int64)
    best = NO_KEY
    visited = 0
    if least_lead == NO_KEY:
        return best, best_place, visited
    i = 0
    while i >= 0:
        start = place_of[i] + 1
        if place_of[i] >= 0:
            used[place_of[i]] = False
        mate = previous_mate[i]
        if mate >= 0 and start <= place_of[mate]:
            start = place_of[mate] + 1
        p = start
        while p < n and used[p]:
            p += 1
        if p >= n:
            place_of[i] = -1
            i -= 1
            continue
        place_of[i] = p
        used[p] = True
        total = 0
        largest = 0
        for j in range(n):
            term = lower[robot_class[j], place_of[j]] if j <= i else least[robot_class[j]]
            total += term
            if term > largest:
                largest = term
        bound = (total - largest + least_lead) * n * n + n - 1
        if bound >= best:
            continue
        if i < n - 1:
            i += 1
            place_of[i] = -1
            continue
        visited += 1
        key = allocation_key(
            place_of, robot_class, weight, blocks, radius_index, lead_cost, can_lead, scratch
        )
        if key < best:
            best = key
            best_place[:] = place_of
    return best, best_place, visited
