"""Brute force over every legal control graph, the oracle of the property tests."""

from __future__ import annotations

import dataclasses
import itertools
from fractions import Fraction

from formation_env.errors import NoLegalControlGraphError
from formation_env.graphs.control import ControlGraph, control_graph
from formation_env.graphs.enumeration import enumerate_control_graphs
from formation_env.graphs.leader import select_leader
from formation_env.graphs.multigraph import MonitoringMultigraph, monitoring_multigraph
from formation_env.scenario import Formation, Scenario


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


def brute_allocation(
    scenario: Scenario, leader: str | None
) -> tuple[tuple[Fraction, int], list[int]] | None:
    """The least (sum C + the leader's lead cost, sum H) over every permutation, first in
    lexicographic order.

    Returns ``None`` when no permutation has a legal control graph.
    """
    best = None
    robots = scenario.robots
    for perm in itertools.permutations(range(len(robots))):
        team = tuple(
            dataclasses.replace(r, position=robots[p].position)
            for r, p in zip(robots, perm, strict=True)
        )
        mg = monitoring_multigraph(scenario.with_changes(formation=Formation(team)))
        try:
            if leader is None:
                costs = select_leader(mg).costs
            else:
                lead = scenario.formation.index(leader)
                graph = control_graph(mg, lead)
                extra = Fraction(scenario.robot_type(lead).lead_cost)
                costs = {lead: (graph.path_cost_sum + extra, sum(graph.hops))}  # type: ignore
        except NoLegalControlGraphError:
            continue
        objective = min(costs.values())
        if best is None or objective < best[0]:
            best = objective, list(perm)
    return best
