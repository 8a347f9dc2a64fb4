"""Allocation of robots to places (README, *Scenario format*).

The positions in a scenario are the formation's *places*: place ``p`` is the
position of ``robots[p]``. An allocation puts every robot on one place (a
permutation; a robot keeps its name, type and marker). The best allocation
minimises, over the allocations with a legal individually optimal control
graph, the pair (sum of ``C(v)`` + lead cost of the leader, sum of ``H(v)``),
its leader selected as :func:`~formation_env.graphs.leader.select_leader`
does unless a leader is given (which fixes the robot, not the place); ties
go to the lexicographically smallest list ``[place of robot 0, place of
robot 1, ...]``. The control graph is always the individually optimal one,
whatever the scenario's ``objective``.

Teams of up to :data:`EXACT_LIMIT` robots are solved exactly by a compiled
branch and bound (:func:`formation_env.kernels.allocation.best_allocation`)
over tables precomputed per robot class and place
(:mod:`formation_env.graphs.allocation_tables`); larger teams by the local
search of :func:`allocate` (``exact=False``).

Example:
    >>> from formation_env.presets import preset
    >>> result = allocate(preset("aibo-diamond"))
    >>> dict(result.places), result.leader, str(result.total_cost), result.exact
    ({'Gavri': 0, 'Ubu': 1, 'Poli': 2, 'Shayke': 3}, 'Gavri', '33/10', True)
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from formation_env.errors import NoLegalControlGraphError
from formation_env.frozen import FrozenMapping
from formation_env.graphs.allocation_tables import AllocationTables, extension_fields
from formation_env.graphs.control import ControlGraph, control_graph
from formation_env.graphs.leader import select_leader
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.kernels.allocation import NO_KEY
from formation_env.scenario import Formation, Scenario

__all__ = ["EXACT_LIMIT", "Allocation", "allocate", "allocate_by_permutations"]

EXACT_LIMIT = 9
"""The largest team that :func:`allocate` solves exactly by default."""

Objective = tuple[Fraction, int]


@dataclass(frozen=True, eq=False)
class Allocation:
    """The best allocation of robots to places found.

    Attributes:
        places: Place (index into the file's robot list) of each robot, by name,
            in robot id order.
        scenario: The allocated scenario: every robot moved to its place.
        control_graph: Its individually optimal control graph.
        leader: Name of the leader.
        total_cost: Sum of the followers' path costs (without the lead cost).
        total_hops: Sum of the followers' hops.
        exact: Whether the allocation is proven best (``False``: the local search).
    """

    places: Mapping[str, int]
    scenario: Scenario
    control_graph: ControlGraph
    leader: str
    total_cost: Fraction
    total_hops: int
    exact: bool

    def __repr__(self) -> str:
        """A one-line summary."""
        return (
            f"Allocation(places={dict(self.places)}, leader={self.leader!r}, "
            f"total_cost={self.total_cost}, total_hops={self.total_hops}, exact={self.exact})"
        )

    def to_json(self) -> dict[str, Any]:
        """The object that ``formation-env allocate --json`` prints (exact values rounded)."""
        from formation_env.graphs.export import control_graph_to_json

        cost = self.total_cost
        return {
            "places": dict(self.places),
            "leader": self.leader,
            "total_cost": int(cost) if cost.denominator == 1 else float(cost),
            "total_hops": self.total_hops,
            "exact": self.exact,
            "control_graph": control_graph_to_json(self.control_graph)["control_graph"],
        }


def allocate(
    scenario: Scenario, *, leader: str | None = None, exact: bool | None = None
) -> Allocation:
    """The best allocation of the robots of ``scenario`` to its places.

    Args:
        scenario: Robots, their types and the places (the robots' positions, in
            the scenario's length unit).
        leader: Name of the robot that must lead (default: the scenario's
            ``leader``; without either, the leader is selected per allocation).
        exact: ``True``: branch and bound, proven best; ``False``: the local
            search; ``None`` (default): exact for teams of up to
            :data:`EXACT_LIMIT` robots. The local search starts from each of
            the ``N`` cyclic shifts of the file's allocation (robot ``i`` at
            place ``i + s`` mod ``N``) and repeatedly makes the best swap of
            the places of two robots of different classes (interchangeable
            robots: one type, one marker), ties to the least list of places,
            until no swap improves; an illegal allocation counts as worse
            than any legal one, and as better the fewer robots cannot reach
            a leader. It keeps the best end; each step costs ``O(N**5)``.

    Returns:
        The allocation; interchangeable robots always get increasing places in
        id order.

    Raises:
        NoLegalControlGraphError: No allocation (the local search: none that it
            visited) has a legal control graph; field ``robots``.
        ScenarioError: ``leader`` is not a robot of the scenario.
    """
    lead = scenario.leader if leader is None else leader
    lead_id = None if lead is None else scenario.formation.index(lead, "leader")
    tables = AllocationTables.of(scenario, lead_id)
    robots = len(scenario.robots)
    if exact is None:
        exact = robots <= EXACT_LIMIT
    if not tables.fits:
        return allocate_by_permutations(scenario, leader=lead)
    if exact:
        key, place_of, _ = tables.search()
    else:
        key, place_of = _local_search(tables)
    if key >= NO_KEY:
        raise _no_allocation_error(scenario, lead)
    return _result(scenario, place_of.tolist(), lead, exact)


def _local_search(tables: AllocationTables) -> tuple[int, np.ndarray]:
    """Best-swap descents from the ``N`` cyclic shifts of the file's allocation; the best end."""
    n = len(tables.robot_class)
    scratch = np.empty((n, n), dtype=np.int64)
    ends = [_descent(tables, (np.arange(n) + shift) % n, scratch) for shift in range(n)]
    key, places = min(ends)
    return key, np.array(places, dtype=np.int64)


def _descent(
    tables: AllocationTables, start: np.ndarray, scratch: np.ndarray
) -> tuple[int, list[int]]:
    """Best-swap descent on (key, canonical places) from ``start``."""
    classes = tables.robot_class.tolist()
    current = start.astype(np.int64)
    best = tables.key(current, scratch), tables.canonical(current)
    while True:
        moved = False
        for i, j in itertools.combinations(range(len(classes)), 2):
            if classes[i] == classes[j]:
                continue
            current[[i, j]] = current[[j, i]]
            candidate = tables.key(current, scratch), tables.canonical(current)
            current[[i, j]] = current[[j, i]]
            if candidate < best:
                best, moved = candidate, True
        if not moved:
            return best
        current = np.array(best[1], dtype=np.int64)


def _moved(scenario: Scenario, place_of: Sequence[int]) -> Scenario:
    """``scenario`` with robot ``i`` at the position of ``robots[place_of[i]]``."""
    robots = scenario.robots
    moved = [
        dataclasses.replace(r, position=robots[p].position)
        for r, p in zip(robots, place_of, strict=True)
    ]
    return scenario.with_changes(formation=Formation(tuple(moved)))


def _graph_of(scenario: Scenario, leader: str | None) -> tuple[Objective, ControlGraph] | None:
    """The objective and control graph of one allocated scenario, or ``None`` if illegal."""
    mg = monitoring_multigraph(scenario)
    try:
        if leader is not None:
            graph = control_graph(mg, leader)
            lead_cost = extension_fields(scenario, scenario.formation.index(leader))[1]
            hops = sum(h for h in graph.hops if h is not None)
            return (graph.path_cost_sum + lead_cost, hops), graph
        selection = select_leader(mg)  # skips robots that may not lead; adds lead costs
    except NoLegalControlGraphError:
        return None
    return selection.costs[selection.leader], control_graph(mg, selection.leader)


def _result(scenario: Scenario, place_of: list[int], leader: str | None, exact: bool) -> Allocation:
    moved = _moved(scenario, place_of)
    found = _graph_of(moved, leader)
    assert found is not None, "the search found an allocation that the graph functions reject"
    graph = found[1]
    return Allocation(
        places=FrozenMapping(dict(zip(scenario.names, place_of, strict=True))),
        scenario=moved,
        control_graph=graph,
        leader=graph.leader_name,
        total_cost=graph.path_cost_sum,
        total_hops=sum(h for h in graph.hops if h is not None),
        exact=exact,
    )


def _no_allocation_error(scenario: Scenario, leader: str | None) -> NoLegalControlGraphError:
    """The error of a team without a legal allocation, naming what the file's allocation lacks."""
    mg = monitoring_multigraph(scenario)
    try:
        control_graph(mg, leader) if leader is not None else select_leader(mg)
        tried, unreachable = leader or "", []
    except NoLegalControlGraphError as error:
        tried, unreachable = error.leader, error.unreachable
    detail = (
        f"; as in the file, {tried} cannot be monitored by {', '.join(unreachable)}"
        if unreachable
        else ""
    )
    return NoLegalControlGraphError(
        "robots",
        tried,
        unreachable,
        "no allocation of the robots to the places gives a legal control graph"
        + (f" with leader {leader}" if leader is not None else "")
        + detail,
    )


def allocate_by_permutations(scenario: Scenario, *, leader: str | None = None) -> Allocation:
    """The best allocation by trying every permutation with the graph functions (``N!`` of them).

    The reference of :func:`allocate` (same arguments and result), and its fallback
    when the packed keys would not fit in int64.
    """
    lead = scenario.leader if leader is None else leader
    if lead is not None:
        scenario.formation.index(lead, "leader")
    best: tuple[Objective, list[int]] | None = None
    for perm in itertools.permutations(range(len(scenario.robots))):
        found = _graph_of(_moved(scenario, perm), lead)
        if found is not None and (best is None or found[0] < best[0]):
            best = found[0], list(perm)
    if best is None:
        raise _no_allocation_error(scenario, lead)
    return _result(scenario, best[1], lead, True)
