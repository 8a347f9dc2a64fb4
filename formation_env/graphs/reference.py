"""A literal, pure-Python transcription of the thesis algorithms (Chapter 3).

This module is the baseline that the vectorised implementation
(:mod:`formation_env.graphs.multigraph`, :mod:`~formation_env.graphs.control`,
:mod:`~formation_env.graphs.leader`) is measured against, and an independent
oracle for its tests. It follows the pseudo-code line by line, with nested
Python loops and no numpy:

- Algorithms 1 and 2 (``MultiGraphGenerate``, ``RemoveOcclusion``): the
  monitoring multi-graph, in :mod:`formation_env.graphs.reference_multigraph`
  (:func:`reference_multigraph` and :data:`Edge` are re-exported here).
- Algorithm 3 (``ModifiedDijkstraAlgorithm``): a heap Dijkstra toward the
  leader on labels ``(C(v), H(v))`` with the format's edge tie-breaks.
- Algorithms 5 and 6 (``LeaderSelection``, ``EvaluateGraphWeight``): one such
  Dijkstra per candidate leader, then the least sum of path costs, then of
  hops, then the lowest id.

The scenario format's extensions of the thesis's future work are written in
the same loops: Algorithm 5 tries only robots that may lead and adds each
candidate's lead cost to its sum of path costs (Algorithm 1's are described
in its module).

Everything is exact: costs and path sums are :class:`~fractions.Fraction`
values of the scenario's decimals (the multi-graph's exact geometry is
described in its module).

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
from collections.abc import Collection, Mapping, Sequence
from fractions import Fraction

from formation_env.graphs.reference_multigraph import Edge, reference_multigraph
from formation_env.scenario import Scenario

__all__ = [
    "ControlEntry",
    "Edge",
    "reference_control_graph",
    "reference_leader_costs",
    "reference_multigraph",
    "reference_select_leader",
]

ControlEntry = tuple[int, int, Fraction, Fraction, int]
"""A follower's chosen edge: (target id, sensor position, weight, path cost, hops)."""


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
