"""Brute force over every legal control graph, the oracle of the property tests."""

from __future__ import annotations

from fractions import Fraction

from formation_env.graphs.control import ControlGraph
from formation_env.graphs.enumeration import enumerate_control_graphs
from formation_env.graphs.multigraph import MonitoringMultigraph


def all_graphs(mg: MonitoringMultigraph, leader: int) -> list[ControlGraph]:
    return list(enumerate_control_graphs(mg, leader))


def brute_labels(mg: MonitoringMultigraph, leader: int) -> list[tuple[Fraction, int]] | None:
    """Each robot's least (path cost, hops) over all legal control graphs; None if none."""
    graphs = all_graphs(mg, leader)
    if not graphs:
        return None
    result = []
    for v in range(mg.num_robots):
        best = min((g.path_cost[v], g.hops[v]) for g in graphs)  # type: ignore[type-var]
        result.append(best)  # type: ignore[arg-type]
    return result
