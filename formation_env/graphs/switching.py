"""The graph side of dynamic control-graph switching (thesis Chapter 4).

* :func:`affected_set` is Algorithm 8: the robots that lost their targets and
  every robot upstream of them (following them, directly or transitively).
* :class:`ImpossibleMonitoringTable` is Section 4.2: per (robot, target,
  sensor) an entry in [0, 1] that grows each time that monitoring fails and
  causes a switch; a mapping turns entries into edge weights, and an entry of
  1 removes the edge.
* :func:`reassign_targets` is Algorithm 9: re-weight the affected robots'
  edges, recompute only their choices (everyone else keeps target and label),
  and re-select the leader when no legal graph toward the old one remains.

Because failures only make edges dearer, recomputing the affected set gives
exactly the graph that recomputing everyone would (Section 4.1): a robot
outside the set uses no changed edge, so its label and its choice stand.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from formation_env.errors import ScenarioError
from formation_env.frozen import FrozenMapping
from formation_env.graphs.control import ControlGraph, _assemble, resolve_robot
from formation_env.graphs.labels import UNREACHABLE, _heap_dijkstra, choose_edges
from formation_env.graphs.leader import select_leader
from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = [
    "ImpossibleMonitoringTable",
    "additive_update",
    "affected_set",
    "inverse_complement",
    "reassign_targets",
]

Key = tuple[int, int, int]
WeightMap = Callable[[Fraction, Fraction], Fraction | None]
Update = Callable[[Fraction], Fraction]


def affected_set(control_graph: ControlGraph, robots: Iterable[int | str]) -> frozenset[int]:
    """Robots that must look for a new target (Algorithm 8).

    Args:
        control_graph: The current control graph.
        robots: Robots (ids or names) that lost their targets.

    Returns:
        Those robots and every robot that follows one of them, transitively.
    """
    mg = control_graph.multigraph
    queue = [resolve_robot(mg, r, "robots") for r in _robot_list(robots)]
    followers: dict[int, list[int]] = {}
    for v, u in enumerate(control_graph.target):
        if u is not None:
            followers.setdefault(u, []).append(v)
    found: set[int] = set()
    while queue:
        v = queue.pop()
        if v in found:
            continue
        found.add(v)
        queue.extend(followers.get(v, ()))
    return frozenset(found)


def _robot_list(robots: Iterable[int | str]) -> Iterable[int | str]:
    """``robots``, refusing a lone name (a string would be read letter by letter)."""
    if isinstance(robots, str):
        raise ScenarioError(
            "robots", f"expected a list of robots, got {robots!r}; pass [{robots!r}]"
        )
    return robots


def inverse_complement(weight: Fraction, entry: Fraction) -> Fraction | None:
    """Default weight mapping: ``weight / (1 - entry)``; an entry of 1 removes the edge.

    With ``entry`` read as the probability that monitoring fails, this is the
    expected cost of monitoring until it succeeds.
    """
    if entry >= 1:
        return None
    return weight / (1 - entry)


def additive_update(step: Fraction = Fraction(1, 4)) -> Update:
    """Table update that adds ``step`` per loss, reaching 1 (removal) after ``1/step`` losses."""
    if not 0 < step <= 1:
        raise ScenarioError("step", f"must be in (0, 1], got {step}")

    def update(entry: Fraction) -> Fraction:
        return min(Fraction(1), entry + step)

    return update


@dataclass(frozen=True)
class ImpossibleMonitoringTable:
    """How often each monitoring edge failed (thesis Section 4.2).

    Immutable: :meth:`record_loss` returns a new table, so that every robot can
    hold its own copy and robots that saw the same losses hold equal tables.

    Attributes:
        entries: Entry per (robot id, target id, sensor position), in [0, 1].
        update: New entry from the old one after a loss.
        weight_map: Edge weight from the base weight and the entry (``None``
            removes the edge).
    """

    entries: Mapping[Key, Fraction] = field(default_factory=dict)
    update: Update = field(default=additive_update(), compare=False)
    weight_map: WeightMap = field(default=inverse_complement, compare=False)

    def __post_init__(self) -> None:
        entries: dict[Key, Fraction] = {}
        for key, value in self.entries.items():
            if not 0 <= value <= 1:
                raise ScenarioError(f"entries[{key}]", f"must be in [0, 1], got {value}")
            entries[_check_key(key, f"entries[{key!r}]")] = value
        object.__setattr__(self, "entries", FrozenMapping(entries))

    def entry(self, robot: int, target: int, sensor: int) -> Fraction:
        """The entry of ``<robot, target, sensor>`` (0 when never lost).

        Raises:
            ScenarioError: An argument is not a whole number >= 0 (see :meth:`record_loss`).
        """
        return self.entries.get(_check_key((robot, target, sensor)), Fraction(0))

    def record_loss(self, robot: int, target: int, sensor: int) -> ImpossibleMonitoringTable:
        """A table in which ``<robot, target, sensor>`` has grown by one loss.

        The table takes ids only (robot ids, and the sensor's position in its
        robot type), because it does not know the scenario: get them with
        ``multigraph.names.index(name)``. A name is rejected rather than
        stored, since :func:`reassign_targets` would never look it up.

        Raises:
            ScenarioError: An argument is not a whole number >= 0 (field
                ``robot``, ``target`` or ``sensor``), or the update left [0, 1].
        """
        key = _check_key((robot, target, sensor))
        new = Fraction(self.update(self.entry(*key)))
        if not 0 <= new <= 1:
            raise ScenarioError("update", f"the table update must stay in [0, 1], got {new}")
        entries = dict(self.entries)
        entries[key] = new
        return ImpossibleMonitoringTable(entries, self.update, self.weight_map)

    def apply(
        self, multigraph: MonitoringMultigraph, robots: Iterable[int] | None = None
    ) -> MonitoringMultigraph:
        """The multi-graph with the edges of ``robots`` (default all) re-weighted by the table."""
        wanted = None if robots is None else set(robots)
        changes: dict[Key, Fraction | None] = {}
        for (i, j, k), value in self.entries.items():
            if max(i, j) >= multigraph.num_robots:
                raise ScenarioError(
                    f"entries[{(i, j, k)!r}]",
                    f"robot id {max(i, j)} is out of range 0..{multigraph.num_robots - 1}",
                )
            if value == 0 or (wanted is not None and i not in wanted):
                continue
            e = multigraph.find_edge(i, j, k)
            if e is not None:
                changes[(i, j, k)] = self.weight_map(multigraph.edge_weight(e), value)
        return multigraph.reweighted(changes)


def _check_key(key: object, field: str | None = None) -> Key:
    """``key`` as three ``int`` ids ``(robot, target, sensor)``, or an error naming the bad one."""
    if not isinstance(key, tuple) or len(key) != 3:
        raise ScenarioError(field or "key", f"expected (robot, target, sensor) ids, got {key!r}")
    for name, value in zip(("robot", "target", "sensor"), key, strict=True):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            hint = ""
            if isinstance(value, str):
                hint = (
                    "; the table takes sensor positions (the index in the robot type's sensors)"
                    if name == "sensor"
                    else f"; the table takes ids: multigraph.names.index({value!r})"
                )
            raise ScenarioError(
                field or name, f"{name} must be a whole number >= 0, got {value!r}{hint}"
            )
    robot, target, sensor = (int(v) for v in key)
    return robot, target, sensor


def reassign_targets(
    multigraph: MonitoringMultigraph,
    control_graph: ControlGraph,
    robots: Iterable[int | str],
    table: ImpossibleMonitoringTable | None = None,
) -> ControlGraph:
    """New targets for the robots affected by failures (Algorithm 9).

    Args:
        multigraph: The monitoring multi-graph with the base weights.
        control_graph: The current (individually optimal) control graph.
        robots: Robots that lost their targets.
        table: Impossible-monitoring table whose entries re-weight edges.

    Returns:
        The new control graph. Robots outside the affected set keep their edges;
        when some affected robot can no longer reach the leader, the leader is
        selected anew (Algorithm 5) on the re-weighted multi-graph. A robot whose
        current edge the table changed counts as having lost its target.

    Raises:
        NoLegalControlGraphError: No robot can lead a legal control graph any more.
        ScenarioError: ``robots`` is a lone name or names no robot, or
            ``control_graph`` belongs to another scenario.
    """
    old = control_graph.multigraph
    if old.names != multigraph.names:
        raise ScenarioError(
            "control_graph",
            f"belongs to scenario {old.scenario.name!r}, not to the multi-graph's "
            f"{multigraph.scenario.name!r} (their robots differ)",
        )
    new = table.apply(multigraph) if table is not None else multigraph
    n = new.num_robots
    lost = {resolve_robot(old, r, "robots") for r in _robot_list(robots)}
    kept: dict[int, tuple[int, int, int]] = {}
    for v, (u, k, w) in enumerate(
        zip(control_graph.target, control_graph.sensor, control_graph.weight_units, strict=True)
    ):
        if u is None or k is None or w is None:
            continue
        e = new.find_edge(v, u, k)
        if e is None or new.edge_weight(e) != Fraction(w, old.scale):
            lost.add(v)
        else:
            kept[v] = (u, k, int(new.weight[e]))
    affected = affected_set(control_graph, lost)
    combined = [UNREACHABLE] * n
    for v in range(n):
        cost, hops = control_graph.path_cost_units[v], control_graph.hops[v]
        if v in affected:
            continue
        if cost is None or hops is None:
            return select_leader(new).control_graph
        scaled = Fraction(cost, old.scale) * new.scale
        if scaled.denominator != 1:
            return select_leader(new).control_graph
        combined[v] = int(scaled) * n + hops
    # Dijkstra over the affected robots, seeded by everyone else's (unchanged) labels.
    sources, targets, weights, _ = new.pair_minimum
    incoming: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for v, u, weight in zip(sources.tolist(), targets.tolist(), weights.tolist(), strict=True):
        if v in affected:
            incoming[u].append((v, int(weight) * n + 1))
    seeds = {v: d for v, d in enumerate(combined) if d >= 0}
    for v, d in _heap_dijkstra(incoming, seeds).items():
        combined[v] = d
    if any(c < 0 for c in combined):
        return select_leader(new).control_graph
    chosen = {v: edge for v, edge in kept.items() if v not in affected}
    chosen.update(choose_edges(new, control_graph.leader, combined, sorted(affected)))
    return _assemble(new, control_graph.leader, "individual", chosen)
