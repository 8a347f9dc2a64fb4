"""A literal, pure-Python transcription of the thesis algorithms (Chapter 3).

This module is the baseline that the vectorised implementation
(:mod:`formation_env.graphs.multigraph`, :mod:`~formation_env.graphs.control`,
:mod:`~formation_env.graphs.leader`) is measured against, and an independent
oracle for its tests. It follows the pseudo-code line by line, with nested
Python loops and no numpy:

- Algorithm 1 (``MultiGraphGenerate``): the region each coverage option
  ``(D, F, P)`` of a sensor covers is computed once (distance range ``D``, arc
  ``P + F``; Section 3.1); then for each robot ``i``, for each robot ``j``, the
  distance and bearing, and for each sensor ``k`` of ``i`` and each of its
  options a membership test; the cheapest covering option is the weight.
- Algorithm 2 (``RemoveOcclusion``): for each bag of edges ``E_ij``, for each
  third robot ``h``, the occlusion test of the scenario format (README).
- Algorithm 3 (``ModifiedDijkstraAlgorithm``): a heap Dijkstra toward the
  leader on labels ``(C(v), H(v))`` with the format's edge tie-breaks.
- Algorithms 5 and 6 (``LeaderSelection``, ``EvaluateGraphWeight``): one such
  Dijkstra per candidate leader, then the least sum of path costs, then of
  hops, then the lowest id.

The scenario format's extensions of the thesis's future work are written in
the same loops: Algorithm 1 skips targets behind (``|theta| > 90``) a robot
that cannot reverse and adds the sensor's weighted marker cost of the target
(``inf``: no edge); Algorithm 5 tries only robots that may lead and adds each
candidate's lead cost to its sum of path costs.

Everything is exact. Costs and coordinates are :class:`~fractions.Fraction`
values of the scenario's decimals; distances are compared through squared
distances; occlusion uses exact dot and cross products. A bearing is a
multiple of 45 degrees exactly when its offsets say so (``dy == 0``,
``dx == 0`` or ``|dx| == |dy|``) and is then exact; otherwise it is the
``math.atan2`` value of the exact offsets, itself turned exactly into a
fraction. By Niven's theorem a point with rational offsets lies on a ray at a
rational number of degrees only when that angle is a multiple of 45, so such
a bearing never equals a (decimal) range bound and the float value decides
the comparison, unless it lies within about 1e-13 degrees of the bound.

``sources`` and ``leaders`` restrict the outer loops of Algorithms 1/2 and 5
to a sample, so that the cost of the literal method on a large formation can
be measured on a sample and extrapolated (``benchmarks/bench_graph.py``).

Example:
    >>> from formation_env.presets import preset
    >>> edges = reference_multigraph(preset("aibo-diamond"))
    >>> [(i, j, k, str(w)) for i, j, k, w in edges[:2]]
    [(1, 0, 0, '11/10'), (1, 2, 0, '8/5')]
    >>> leader, sum_c, sum_h = reference_select_leader(preset("aibo-diamond"))
    >>> leader, str(sum_c), sum_h
    (0, '33/10', 3)
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Collection, Mapping, Sequence
from decimal import Decimal
from fractions import Fraction
from typing import NamedTuple

from formation_env.scenario import AttributeWeights, Scenario, Sensor

__all__ = [
    "ControlEntry",
    "Edge",
    "reference_control_graph",
    "reference_leader_costs",
    "reference_multigraph",
    "reference_select_leader",
]

Edge = tuple[int, int, int, Fraction]
"""A multi-graph edge: (source id, target id, sensor position, exact weight)."""

ControlEntry = tuple[int, int, Fraction, Fraction, int]
"""A follower's chosen edge: (target id, sensor position, weight, path cost, hops)."""

Point = tuple[Fraction, Fraction]

_OCTANTS: dict[tuple[int, int], int] = {(1, 0): 0, (1, 1): 45, (0, 1): 90, (-1, 1): 135}
_OCTANTS |= {(-1, 0): 180, (-1, -1): -135, (0, -1): -90, (1, -1): -45}
"""Bearing of the eight exact directions, keyed by the signs of (dx, dy)."""


def _sign(value: Fraction) -> int:
    return (value > 0) - (value < 0)


def _bearing(dx: Fraction, dy: Fraction) -> Fraction:
    """Bearing ``atan2(dy, dx)`` in degrees in (-180, 180], exact on multiples of 45."""
    if dx == 0 or dy == 0 or abs(dx) == abs(dy):
        return Fraction(_OCTANTS[(_sign(dx), _sign(dy))])
    return Fraction(math.degrees(math.atan2(float(dy), float(dx))))


class _Bound(NamedTuple):
    """One end of a range: its value (``None`` when unbounded) and whether it is closed."""

    value: Fraction | None
    closed: bool


class _Region(NamedTuple):
    """The area one coverage option (D, F, P) of a sensor covers, and its cost (Section 3.1).

    Distance ends are squared; the arc is ``P + F`` with ``turns``, the integers
    ``n`` for which ``theta + 360 n`` (``theta`` in (-180, 180]) may reach it.
    """

    near: _Bound
    far: _Bound
    start: _Bound
    end: _Bound
    turns: range
    cost: Fraction


def _squared(value: Decimal, closed: bool) -> _Bound:
    return _Bound(None if not value.is_finite() else Fraction(value) ** 2, closed)


def _regions(sensor: Sensor, weights: AttributeWeights) -> list[_Region]:
    """Every coverage option of ``sensor`` as a region: distance range and arc ``P + F``."""
    w_d, w_f, w_p = (Fraction(getattr(weights, a)) for a in ("distance", "field_of_view", "pan"))
    regions = []
    for d in sensor.distance.usable:
        if d.range.hi < 0:
            continue  # no distance lies in it
        near = _squared(max(d.range.lo, Decimal(0)), d.range.lo_closed or d.range.lo < 0)
        far = _squared(d.range.hi, d.range.hi_closed)
        for f in sensor.field_of_view.usable:
            for p in sensor.pan.usable:
                arc = p.range + f.range  # closed at an end only when both summed ends are
                lo, hi = Fraction(arc.lo), Fraction(arc.hi)
                turns = range(math.floor((lo - 180) / 360), math.ceil((hi + 180) / 360) + 1)
                cost = w_d * Fraction(d.cost) + w_f * Fraction(f.cost) + w_p * Fraction(p.cost)
                start, end = _Bound(lo, arc.lo_closed), _Bound(hi, arc.hi_closed)
                regions.append(_Region(near, far, start, end, turns, cost))
    return regions


def _above(value: Fraction, bound: _Bound) -> bool:
    return bound.value is None or (value >= bound.value if bound.closed else value > bound.value)


def _below(value: Fraction, bound: _Bound) -> bool:
    return bound.value is None or (value <= bound.value if bound.closed else value < bound.value)


def _covers(region: _Region, squared: Fraction, theta: Fraction) -> bool:
    """Whether the robot at squared distance ``squared`` and bearing ``theta`` is in ``region``."""
    if not (_above(squared, region.near) and _below(squared, region.far)):
        return False
    for n in region.turns:
        value = theta + 360 * n
        if _above(value, region.start) and _below(value, region.end):
            return True
    return False


def _positions(scenario: Scenario) -> list[Point]:
    return [(Fraction(r.position[0]), Fraction(r.position[1])) for r in scenario.robots]


def _multigraph_generate(scenario: Scenario, sources: Collection[int] | None) -> list[Edge]:
    """Algorithm 1: one edge per (i, j, k) with the cheapest covering option."""
    robots = scenario.robots
    positions = _positions(scenario)
    weights = scenario.attribute_weights
    regions = {
        name: [_regions(sensor, weights) for sensor in robot_type.sensors]
        for name, robot_type in scenario.robot_types.items()
    }
    w_marker = Fraction(weights.marker)
    edges: list[Edge] = []
    for i in range(len(robots)):
        if sources is not None and i not in sources:
            continue
        robot_type = scenario.robot_types[robots[i].type]
        sensors = regions[robots[i].type]
        for j in range(len(robots)):
            if j == i:
                continue
            dx = positions[j][0] - positions[i][0]
            dy = positions[j][1] - positions[i][1]
            theta = _bearing(dx, dy)
            if not robot_type.reverse and abs(theta) > 90:
                continue  # it cannot drive backwards to follow a robot behind it
            squared = dx * dx + dy * dy
            marker = robots[j].marker
            for k, options in enumerate(sensors):
                best: Fraction | None = None
                for option in options:
                    if _covers(option, squared, theta) and (best is None or option.cost < best):
                        best = option.cost
                extra = robot_type.sensors[k].marker_costs.get(marker, 0) if marker else 0
                if best is not None and Decimal(extra).is_finite():
                    edges.append((i, j, k, best + w_marker * Fraction(extra)))
    return edges


def _occludes(a: Point, b: Point, h: Point, radius: Fraction) -> bool:
    """Whether a body of ``radius`` at ``h`` blocks the sight line from ``a`` to ``b``."""
    bx, by = b[0] - a[0], b[1] - a[1]
    hx, hy = h[0] - a[0], h[1] - a[1]
    dot = hx * bx + hy * by
    length2 = bx * bx + by * by
    if not 0 < dot < length2:
        return False
    cross = hx * by - hy * bx
    if radius == 0:
        return cross == 0
    # distance(h, line) = |cross| / |b| < radius
    return cross * cross < radius * radius * length2


def _remove_occlusion(scenario: Scenario, edges: list[Edge]) -> list[Edge]:
    """Algorithm 2: drop every edge of a bag ``E_ij`` whose sight line a third robot blocks."""
    robots = scenario.robots
    positions = _positions(scenario)
    radii = [Fraction(scenario.robot_types[r.type].radius) for r in robots]
    blocked: set[tuple[int, int]] = set()
    bags = list(dict.fromkeys((i, j) for i, j, _, _ in edges))
    for i, j in bags:
        for h in range(len(robots)):
            if h in (i, j):
                continue
            if _occludes(positions[i], positions[j], positions[h], radii[h]):
                blocked.add((i, j))
                break
    return [e for e in edges if (e[0], e[1]) not in blocked]


def reference_multigraph(
    scenario: Scenario, occlusion: bool = True, *, sources: Collection[int] | None = None
) -> list[Edge]:
    """The monitoring multi-graph by Algorithms 1 and 2, literally.

    Args:
        scenario: Formation, robot types and attribute weights.
        occlusion: Whether to run Algorithm 2 (occlusion removal).
        sources: Only the edges out of these robot ids (the outer loop of
            Algorithms 1 and 2 runs over them only); ``None`` for all robots.

    Returns:
        ``(source id, target id, sensor position, weight)`` tuples sorted by
        source, target and sensor, at most one per (source, target, sensor).
    """
    edges = _multigraph_generate(scenario, None if sources is None else set(sources))
    if occlusion:
        edges = _remove_occlusion(scenario, edges)
    return sorted(edges)


def _as_graph(
    graph: Scenario | Sequence[Edge], num_robots: int | None, occlusion: bool
) -> tuple[int, list[Edge]]:
    if isinstance(graph, Scenario):
        return len(graph.robots), reference_multigraph(graph, occlusion)
    if num_robots is None:
        raise ValueError("num_robots is required when the multi-graph is given as edges")
    return num_robots, list(graph)


def _incoming(num_robots: int, edges: Sequence[Edge]) -> list[list[tuple[int, int, Fraction]]]:
    """For each robot ``u``, the bag of edges ``(v, k, w)`` into it."""
    bags: list[list[tuple[int, int, Fraction]]] = [[] for _ in range(num_robots)]
    for v, u, k, w in edges:
        bags[u].append((v, k, w))
    return bags


def _modified_dijkstra(
    num_robots: int, incoming: list[list[tuple[int, int, Fraction]]], leader: int
) -> dict[int, tuple[int, int, Fraction]]:
    """Algorithm 3: each reachable follower's chosen ``(target, sensor, weight)``.

    Labels ``(C, H)`` grow from the leader; a follower ``v`` keeps the edge
    ``(v -> u, k)`` that minimises ``(C(u) + w, H(u) + 1, u, k)``.
    """
    best: dict[int, tuple[Fraction, int, int, int, Fraction]] = {}
    done = [False] * num_robots
    queue: list[tuple[Fraction, int, int]] = [(Fraction(0), 0, leader)]
    while queue:
        cost, hops, u = heapq.heappop(queue)
        if done[u]:
            continue
        done[u] = True
        for v, k, w in incoming[u]:
            if v == leader:
                continue
            candidate = (cost + w, hops + 1, u, k, w)
            if v not in best or candidate < best[v]:
                best[v] = candidate
                if not done[v]:
                    heapq.heappush(queue, (cost + w, hops + 1, v))
    return {v: (u, k, w) for v, (_, _, u, k, w) in best.items()}


def _evaluate_graph_weight(
    chosen: dict[int, tuple[int, int, Fraction]], leader: int, num_robots: int
) -> dict[int, tuple[Fraction, int]]:
    """Algorithm 6, per follower: walk the chosen edges to the leader, summing weights and hops."""
    walks: dict[int, tuple[Fraction, int]] = {}
    for j in range(num_robots):
        if j == leader or j not in chosen:
            continue
        total, hops, v = Fraction(0), 0, j
        while v != leader:
            v, _, w = chosen[v]
            total, hops = total + w, hops + 1
        walks[j] = (total, hops)
    return walks


def reference_control_graph(
    graph: Scenario | Sequence[Edge],
    leader: int | str,
    *,
    num_robots: int | None = None,
    occlusion: bool = True,
) -> dict[int, ControlEntry]:
    """The individually optimal control graph for ``leader`` (Algorithms 3, 4 and 6).

    Args:
        graph: A scenario (its multi-graph is built by :func:`reference_multigraph`)
            or the multi-graph edges themselves.
        leader: Leader id (or name, when ``graph`` is a scenario).
        num_robots: Number of robots; required when ``graph`` is a list of edges.
        occlusion: Whether occlusion is removed when ``graph`` is a scenario.

    Returns:
        For every follower that has a path to the leader, its
        ``(target id, sensor position, weight, path cost, hops)``. The graph is
        legal exactly when every one of the ``num_robots - 1`` followers appears.
    """
    if isinstance(leader, str):
        if not isinstance(graph, Scenario):
            raise ValueError("a leader given by name needs a scenario")
        leader = graph.formation.index(leader, "leader")
    n, edges = _as_graph(graph, num_robots, occlusion)
    chosen = _modified_dijkstra(n, _incoming(n, edges), leader)
    walks = _evaluate_graph_weight(chosen, leader, n)
    return {v: (u, k, w, *walks[v]) for v, (u, k, w) in sorted(chosen.items())}


def _leader_terms(
    graph: Scenario | Sequence[Edge],
    leaders: Collection[int] | None,
    lead_costs: Mapping[int, Fraction] | None,
) -> tuple[Collection[int] | None, Mapping[int, Fraction]]:
    """Candidates and lead costs: given ones, else those of the scenario's robot types."""
    if isinstance(graph, Scenario):
        types = [graph.robot_types[r.type] for r in graph.robots]
        able = [i for i, t in enumerate(types) if t.can_lead]
        leaders = able if leaders is None else [i for i in able if i in leaders]
        if lead_costs is None:
            lead_costs = {i: Fraction(t.lead_cost) for i, t in enumerate(types)}
    return leaders, lead_costs or {}


def reference_leader_costs(
    graph: Scenario | Sequence[Edge],
    *,
    num_robots: int | None = None,
    occlusion: bool = True,
    leaders: Collection[int] | None = None,
    lead_costs: Mapping[int, Fraction] | None = None,
) -> dict[int, tuple[Fraction, int]]:
    """Algorithm 5's loop: ``(sum of C(v) + lead cost, sum of H(v))`` of every legal candidate.

    Args:
        graph: A scenario or the multi-graph edges (as :func:`reference_control_graph`).
        num_robots: Number of robots; required when ``graph`` is a list of edges.
        occlusion: Whether occlusion is removed when ``graph`` is a scenario.
        leaders: Candidate leader ids to try (the outer loop); ``None`` for all
            (for a scenario: only robots whose type may lead, ``can_lead``).
        lead_costs: Cost added to each candidate's sum of C (default: none;
            for a scenario: the ``lead_cost`` of each robot's type).

    Returns:
        The sums for each candidate whose control graph is legal, by id.
    """
    n, edges = _as_graph(graph, num_robots, occlusion)
    leaders, extra = _leader_terms(graph, leaders, lead_costs)
    incoming = _incoming(n, edges)
    costs: dict[int, tuple[Fraction, int]] = {}
    for i in range(n):
        if leaders is not None and i not in leaders:
            continue
        chosen = _modified_dijkstra(n, incoming, i)
        if len(chosen) != n - 1:
            continue
        walks = _evaluate_graph_weight(chosen, i, n)
        costs[i] = (
            sum((c for c, _ in walks.values()), extra.get(i, Fraction(0))),
            sum(h for _, h in walks.values()),
        )
    return costs


def reference_select_leader(
    graph: Scenario | Sequence[Edge],
    *,
    num_robots: int | None = None,
    occlusion: bool = True,
    leaders: Collection[int] | None = None,
    lead_costs: Mapping[int, Fraction] | None = None,
) -> tuple[int, Fraction, int] | None:
    """Algorithm 5: the legal leader with the least sum of C (+ lead cost), then of H, then id.

    Args:
        graph: A scenario or the multi-graph edges (as :func:`reference_control_graph`).
        num_robots: Number of robots; required when ``graph`` is a list of edges.
        occlusion: Whether occlusion is removed when ``graph`` is a scenario.
        leaders: Candidate leader ids to try (as :func:`reference_leader_costs`).
        lead_costs: Cost added to each candidate's sum of C (as
            :func:`reference_leader_costs`).

    Returns:
        ``(leader id, sum of C(v) + lead cost, sum of H(v))``, or ``None`` when
        no candidate gives a legal control graph.
    """
    costs = reference_leader_costs(
        graph, num_robots=num_robots, occlusion=occlusion, leaders=leaders, lead_costs=lead_costs
    )
    if not costs:
        return None
    leader = min(costs, key=lambda i: (costs[i][0], costs[i][1], i))
    return leader, costs[leader][0], costs[leader][1]
