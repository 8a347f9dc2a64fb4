"""Leader selection (Algorithms 5 and 6) and the socially optimal control graph.

Every robot is tried as leader at once: one multi-source Dijkstra gives every
robot's label toward every candidate, only robots in the single sink component
of the monitoring graph can be legal leaders, and the tie-break pass runs once,
for the winner. The leader minimises the sum of path costs ``C(v)``, then the
sum of hops ``H(v)``, then its id (README, *Scenario format*).

The socially optimal graph is the minimum-cost spanning arborescence into the
leader (Chu-Liu/Edmonds, :mod:`formation_env.graphs.arborescence`), computed on
exact integer weights.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import numpy as np

from formation_env.errors import NoLegalControlGraphError
from formation_env.graphs.arborescence import minimum_arborescence
from formation_env.graphs.control import (
    ControlGraph,
    _assemble,
    control_graph_from_labels,
    resolve_robot,
)
from formation_env.graphs.labels import all_pairs_labels, label_matrix
from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = ["LeaderSelection", "legal_leaders", "select_leader", "social_control_graph"]


@dataclass(frozen=True, eq=False)
class LeaderSelection:
    """The outcome of leader selection.

    Attributes:
        leader: Chosen leader id.
        control_graph: Its individually optimal control graph.
        candidates: Ids of the robots that can lead a legal control graph.
        path_cost_sums: Per candidate, the sum of ``C(v)`` (numerators over
            ``control_graph.multigraph.scale``).
        hop_sums: Per candidate, the sum of ``H(v)``.
    """

    leader: int
    control_graph: ControlGraph
    candidates: tuple[int, ...]
    path_cost_sums: tuple[int, ...]
    hop_sums: tuple[int, ...]

    @cached_property
    def costs(self) -> dict[int, tuple[Fraction, int]]:
        """Per candidate leader id, ``(sum of C(v), sum of H(v))``, exact."""
        scale = self.control_graph.multigraph.scale
        return {
            c: (Fraction(sc, scale), sh)
            for c, sc, sh in zip(self.candidates, self.path_cost_sums, self.hop_sums, strict=True)
        }


def _components(multigraph: MonitoringMultigraph) -> tuple[int, np.ndarray]:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    s, t, _, _ = multigraph.pair_minimum
    n = multigraph.num_robots
    graph = csr_matrix((np.ones(len(s)), (s, t)), shape=(n, n))
    count, label = connected_components(graph, directed=True, connection="strong")
    return count, label


def legal_leaders(multigraph: MonitoringMultigraph) -> list[int]:
    """Ids of the robots that every other robot can monitor, directly or through others.

    These are the members of the sink strongly connected component when the
    condensation of the monitoring graph has exactly one sink; otherwise none.
    """
    n = multigraph.num_robots
    if n == 1:
        return [0]
    dense = all_pairs_labels(multigraph)
    if dense is not None:
        return np.nonzero((dense >= 0).all(axis=0))[0].tolist()
    count, label = _components(multigraph)
    s, t, _, _ = multigraph.pair_minimum
    leaves = np.ones(count, dtype=bool)
    crossing = label[s] != label[t]
    leaves[label[s][crossing]] = False
    sinks = np.nonzero(leaves)[0]
    if len(sinks) != 1:
        return []
    return np.nonzero(label == sinks[0])[0].tolist()


def _no_leader_error(multigraph: MonitoringMultigraph) -> NoLegalControlGraphError:
    """An error naming the robots that cannot reach the most widely reachable robot."""
    n = multigraph.num_robots
    names = multigraph.names
    reach = label_matrix(multigraph, list(range(n)))
    reached = (reach >= 0).sum(axis=1).tolist()
    best = max(range(n), key=lambda c: (reached[c], -c))
    unreachable = [names[v] for v, d in enumerate(reach[best].tolist()) if d < 0]
    return NoLegalControlGraphError(
        "leader",
        names[best],
        unreachable,
        f"no robot can lead a legal control graph; the best candidate, {names[best]}, "
        f"cannot be monitored by {', '.join(unreachable)}",
    )


def select_leader(multigraph: MonitoringMultigraph) -> LeaderSelection:
    """Try every robot as leader and keep the cheapest legal one (Algorithms 5, 6).

    Raises:
        NoLegalControlGraphError: No robot gives a legal control graph; the
            message names the robots that cannot be connected.
    """
    candidates = legal_leaders(multigraph)
    if not candidates:
        raise _no_leader_error(multigraph)
    n = multigraph.num_robots
    table = label_matrix(multigraph, candidates)
    sum_c = (table // n).sum(axis=1).tolist()
    sum_h = (table % n).sum(axis=1).tolist()
    best = min(range(len(candidates)), key=lambda r: (sum_c[r], sum_h[r], candidates[r]))
    graph = control_graph_from_labels(multigraph, candidates[best], table[best])
    return LeaderSelection(
        leader=candidates[best],
        control_graph=graph,
        candidates=tuple(candidates),
        path_cost_sums=tuple(int(c) for c in sum_c),
        hop_sums=tuple(int(h) for h in sum_h),
    )


def social_control_graph(
    multigraph: MonitoringMultigraph, leader: int | str | None = None
) -> ControlGraph:
    """The legal control graph with the least sum of edge weights (Edmonds/Chu-Liu).

    Without a leader, the robot whose cheapest such graph costs least is chosen
    (ties: lowest id), in a single arborescence computation: a virtual root
    links to every robot at a cost that dominates every real weight and, in its
    lowest digits, encodes the robot id.

    Raises:
        NoLegalControlGraphError: No legal control graph exists.
    """
    mg = multigraph
    n = mg.num_robots
    s, t, w, k = mg.pair_minimum
    lead = None if leader is None else resolve_robot(mg, leader)
    candidates = legal_leaders(mg)
    if (lead is None and not candidates) or (lead is not None and lead not in candidates):
        if lead is None:
            raise _no_leader_error(mg)
        return control_graph_from_labels(mg, lead, label_matrix(mg, [lead])[0])
    if n == 1:
        return _assemble(mg, candidates[0], "social", {})
    # Arborescence out of the root on reversed edges (target -> follower).
    pairs = [
        (v, u, int(weight), sensor)
        for v, u, weight, sensor in zip(s.tolist(), t.tolist(), w.tolist(), k.tolist(), strict=True)
        if v != lead
    ]
    edges = [(u, v, weight * n) for v, u, weight, _ in pairs]
    root = n if lead is None else lead
    if lead is None:
        big = n * (sum(weight for _, _, weight, _ in pairs) + 1) * n + n
        edges += [(root, c, big + c) for c in candidates]
    picked = minimum_arborescence(n + (lead is None), edges, root)
    if picked is None:
        raise _no_leader_error(mg)
    chosen: dict[int, tuple[int, int, int]] = {}
    for e in picked:
        if e >= len(pairs):
            lead = edges[e][1]
            continue
        v, u, weight, sensor = pairs[e]
        chosen[v] = (u, sensor, weight)
    assert lead is not None
    return _assemble(mg, lead, "social", chosen)
