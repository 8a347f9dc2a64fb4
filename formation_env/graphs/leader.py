"""Leader selection (Algorithms 5 and 6) and the socially optimal control graph.

Every robot is tried as leader at once: one multi-source Dijkstra gives every
robot's label toward every candidate, only robots in the single sink component
of the monitoring graph can be legal leaders, and the tie-break pass runs once,
for the winner. The leader minimises the sum of path costs ``C(v)``, then the
sum of hops ``H(v)``, then its id (README, *Scenario format*).

Robots whose type says ``can_lead: false`` are never candidates, and a
candidate's ``lead_cost`` is added to its sum of ``C(v)`` (socially: to its
sum of edge weights) for the comparison only; a control graph's total cost
never includes it.

The socially optimal graph is the minimum-cost spanning arborescence into the
leader (Chu-Liu/Edmonds, :mod:`formation_env.graphs.arborescence`), computed on
exact integer weights.
"""

from __future__ import annotations

import math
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
    resolve_leader,
)
from formation_env.graphs.labels import all_pairs_labels, label_matrix
from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = [
    "LeaderSelection",
    "lead_costs",
    "legal_leaders",
    "select_leader",
    "social_control_graph",
]


@dataclass(frozen=True, eq=False)
class LeaderSelection:
    """The outcome of leader selection.

    Attributes:
        leader: Chosen leader id.
        control_graph: Its individually optimal control graph.
        candidates: Ids of the robots that may lead (``can_lead``) and can lead
            a legal control graph.
        path_cost_sums: Per candidate, the sum of ``C(v)`` (numerators over
            ``control_graph.multigraph.scale``), without the lead cost.
        hop_sums: Per candidate, the sum of ``H(v)``.
        lead_costs: Per candidate, the exact ``lead_cost`` of its robot type.
    """

    leader: int
    control_graph: ControlGraph
    candidates: tuple[int, ...]
    path_cost_sums: tuple[int, ...]
    hop_sums: tuple[int, ...]
    lead_costs: tuple[Fraction, ...]

    @cached_property
    def costs(self) -> dict[int, tuple[Fraction, int]]:
        """What was compared: per candidate, ``(sum of C(v) + lead cost, sum of H(v))``, exact.

        The lead cost is included; the chosen control graph's ``total_cost``
        (the sum of ``C(v)``) is not.
        """
        scale = self.control_graph.multigraph.scale
        return {
            c: (Fraction(sc, scale) + lead, sh)
            for c, sc, sh, lead in zip(
                self.candidates, self.path_cost_sums, self.hop_sums, self.lead_costs, strict=True
            )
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


def lead_costs(multigraph: MonitoringMultigraph) -> tuple[Fraction, ...] | None:
    """Each robot's exact ``lead_cost`` (by id), or ``None`` when every one is 0."""
    scenario = multigraph.scenario
    costs = tuple(Fraction(scenario.robot_types[r.type].lead_cost) for r in scenario.robots)
    return costs if any(costs) else None


def _leading_candidates(multigraph: MonitoringMultigraph) -> list[int]:
    """The legal leaders that may lead (``can_lead``).

    Raises:
        NoLegalControlGraphError: There is none.
    """
    legal = legal_leaders(multigraph)
    if not legal:
        raise _no_leader_error(multigraph)
    scenario = multigraph.scenario
    types = [scenario.robot_types[r.type] for r in scenario.robots]
    candidates = [c for c in legal if types[c].can_lead]
    if not candidates:
        names = [multigraph.names[c] for c in legal]
        raise NoLegalControlGraphError(
            "leader",
            names[0],
            [],
            f"no robot that may lead can lead a legal control graph: only "
            f"{', '.join(names)} could, and their robot types say can_lead: false",
        )
    return candidates


def select_leader(multigraph: MonitoringMultigraph) -> LeaderSelection:
    """Try every robot as leader and keep the cheapest legal one (Algorithms 5, 6).

    Candidates are the robots that may lead (``can_lead``); they are compared
    by (sum of ``C(v)`` + their type's ``lead_cost``, sum of ``H(v)``, id).

    Raises:
        NoLegalControlGraphError: No robot that may lead gives a legal control
            graph; the message names the robots that cannot be connected.
    """
    candidates = _leading_candidates(multigraph)
    n, scale = multigraph.num_robots, multigraph.scale
    table = label_matrix(multigraph, candidates)
    sum_c = (table // n).sum(axis=1).tolist()
    sum_h = (table % n).sum(axis=1).tolist()
    extra = lead_costs(multigraph)
    lead = [Fraction(0) if extra is None else extra[c] for c in candidates]
    if extra is None:
        best = min(range(len(candidates)), key=lambda r: (sum_c[r], sum_h[r], candidates[r]))
    else:
        best = min(
            range(len(candidates)),
            key=lambda r: (Fraction(int(sum_c[r]), scale) + lead[r], sum_h[r], candidates[r]),
        )
    graph = control_graph_from_labels(multigraph, candidates[best], table[best])
    return LeaderSelection(
        leader=candidates[best],
        control_graph=graph,
        candidates=tuple(candidates),
        path_cost_sums=tuple(int(c) for c in sum_c),
        hop_sums=tuple(int(h) for h in sum_h),
        lead_costs=tuple(lead),
    )


def social_control_graph(
    multigraph: MonitoringMultigraph, leader: int | str | None = None
) -> ControlGraph:
    """The legal control graph with the least sum of edge weights (Edmonds/Chu-Liu).

    Without a leader, the robot that may lead (``can_lead``) whose cheapest
    such graph costs least, plus its type's ``lead_cost``, is chosen (ties:
    lowest id), in a single arborescence computation: a virtual root links to
    every candidate at a cost that dominates every real weight, holds the
    lead cost and, in its lowest digits, encodes the robot id.

    Raises:
        NoLegalControlGraphError: No legal control graph exists.
        ScenarioError: ``leader`` is unknown or may not lead (field ``leader``).
    """
    mg = multigraph
    n = mg.num_robots
    s, t, w, k = mg.pair_minimum
    lead = None if leader is None else resolve_leader(mg, leader)
    if lead is not None and lead not in legal_leaders(mg):
        return control_graph_from_labels(mg, lead, label_matrix(mg, [lead])[0])
    candidates = [lead] if lead is not None else _leading_candidates(mg)
    if n == 1:
        return _assemble(mg, candidates[0], "social", {})
    # Arborescence out of the root on reversed edges (target -> follower).
    pairs = [
        (v, u, int(weight), sensor)
        for v, u, weight, sensor in zip(s.tolist(), t.tolist(), w.tolist(), k.tolist(), strict=True)
        if v != lead
    ]
    # Lead costs in units of 1 / (scale * unit), so that every cost is an integer.
    extra = [Fraction(0)] * n if lead is not None else (lead_costs(mg) or [Fraction(0)] * n)
    unit = math.lcm(*((c * mg.scale).denominator for c in extra))
    edges = [(u, v, weight * unit * n) for v, u, weight, _ in pairs]
    root = n if lead is None else lead
    if lead is None:
        # Shifted so that the least is 0: a constant added to every root edge
        # changes no comparison, and the root edges must stay the heaviest.
        lead_units = [int(c * mg.scale * unit) for c in extra]
        lead_units = [u - min(lead_units) for u in lead_units]
        total = sum(weight for _, _, weight, _ in pairs) * unit + max(lead_units)
        big = n * (total + 1) * n + n
        edges += [(root, c, big + lead_units[c] * n + c) for c in candidates]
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
