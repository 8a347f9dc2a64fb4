"""Individually optimal separation-bearing control graphs (thesis Section 3.2).

Given a leader ``L``, every follower ``v`` gets the label ``(C(v), H(v))``: the
least total weight of a monitoring path from ``v`` to ``L`` and, among those, the
fewest hops. Its chosen edge ``(v -> u, k)`` minimises, in order, ``C(u) + w``,
``H(u) + 1``, the target id ``u`` and the sensor position ``k``
(README, *Scenario format*). This is the modified Dijkstra of
Algorithms 3 and 4, computed exactly on integer weights.

Labels are found by a single-target Dijkstra on the lexicographic weight
``w * M + 1`` with ``M = N`` (so ``C * M + H`` orders exactly as ``(C, H)``),
run by :func:`scipy.sparse.csgraph.dijkstra` when every path sum is an integer
that float64 holds exactly, and by an integer heap Dijkstra otherwise.

Example:
    >>> from formation_env.graphs.multigraph import monitoring_multigraph
    >>> from formation_env.presets import preset
    >>> cg = control_graph(monitoring_multigraph(preset("aibo-diamond")), leader="Gavri")
    >>> [(e.follower, e.target, str(e.path_cost), e.hops) for e in cg.edges()]
    [('Ubu', 'Gavri', '11/10', 1), ('Poli', 'Gavri', '11/10', 1), ('Shayke', 'Gavri', '11/10', 1)]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.control_types import ControlEdge, ControlGraph
from formation_env.graphs.labels import choose_edges, label_matrix, labels_as_pairs
from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = [
    "ControlEdge",
    "ControlGraph",
    "control_graph",
    "evaluate_control_graph",
    "has_cycle",
    "labels",
    "resolve_leader",
    "resolve_robot",
]

Objective = Literal["individual", "social"]


def resolve_robot(multigraph: MonitoringMultigraph, robot: int | str, field: str = "leader") -> int:
    """Robot id from an id (an ``int`` or a NumPy integer) or a name.

    Raises:
        ScenarioError: No such robot, or neither an id nor a name (``True``, ``1.0``).
    """
    if isinstance(robot, int | np.integer) and not isinstance(robot, bool):
        if 0 <= robot < multigraph.num_robots:
            return int(robot)
        raise ScenarioError(
            field, f"robot id {robot} is out of range 0..{multigraph.num_robots - 1}"
        )
    if not isinstance(robot, str):
        raise ScenarioError(field, f"expected a robot id or name, got {robot!r}")
    return multigraph.scenario.formation.index(robot, field)


def resolve_leader(multigraph: MonitoringMultigraph, leader: int | str) -> int:
    """Id of a leader given by id or name, checking that its robot type may lead.

    Raises:
        ScenarioError: No such robot, or its type says ``can_lead: false``
            (field ``leader``).
    """
    index = resolve_robot(multigraph, leader)
    robot = multigraph.scenario.robots[index]
    if not multigraph.scenario.robot_types[robot.type].can_lead:
        raise ScenarioError(
            "leader",
            f"{robot.name!r} cannot lead: its robot type {robot.type!r} says can_lead: false",
        )
    return index


def labels(
    multigraph: MonitoringMultigraph, leader: int | str
) -> list[tuple[Fraction, int] | None]:
    """The label ``(C(v), H(v))`` of every robot toward ``leader``, ``None`` if unreachable.

    Example:
        >>> from formation_env.graphs.multigraph import monitoring_multigraph
        >>> from formation_env.presets import preset
        >>> labels(monitoring_multigraph(preset("aibo-diamond")), "Gavri")[3]
        (Fraction(11, 10), 1)
    """
    row = label_matrix(multigraph, [resolve_robot(multigraph, leader)])[0]
    return labels_as_pairs(multigraph, row.tolist())


def _assemble(
    multigraph: MonitoringMultigraph,
    leader: int,
    objective: str,
    chosen: Mapping[int, tuple[int, int, int]],
    problems: Sequence[str] = (),
) -> ControlGraph:
    """Build a :class:`ControlGraph` from chosen edges, computing path costs and hops."""
    n = multigraph.num_robots
    path: list[int | None] = [None] * n
    hops: list[int | None] = [None] * n
    path[leader], hops[leader] = 0, 0
    issues = list(problems)
    for start in range(n):
        trail: list[int] = []
        v: int | None = start
        while v is not None and path[v] is None and v not in trail:
            trail.append(v)
            v = chosen[v][0] if v in chosen else None
        if v is not None and path[v] is not None:
            cost, hop = path[v], hops[v]
            assert cost is not None and hop is not None
            for x in reversed(trail):
                cost, hop = cost + chosen[x][2], hop + 1
                path[x], hops[x] = cost, hop
    names = multigraph.names
    stuck = [names[v] for v in range(n) if path[v] is None]
    if stuck and not issues:
        issues.append(f"robots without a path to the leader {names[leader]}: {', '.join(stuck)}")
    return ControlGraph(
        multigraph=multigraph,
        leader=leader,
        objective=objective,
        target=tuple(chosen[v][0] if v in chosen else None for v in range(n)),
        sensor=tuple(chosen[v][1] if v in chosen else None for v in range(n)),
        weight_units=tuple(chosen[v][2] if v in chosen else None for v in range(n)),
        path_cost_units=tuple(path),
        hops=tuple(hops),
        problems=tuple(issues),
    )


def control_graph_from_labels(
    multigraph: MonitoringMultigraph, leader: int, combined: Sequence[int] | npt.NDArray[Any]
) -> ControlGraph:
    """The individually optimal control graph for ``leader`` given its combined labels.

    Raises:
        NoLegalControlGraphError: Some follower cannot reach the leader.
    """
    names = multigraph.names
    unreachable = [names[v] for v, d in enumerate(combined) if d < 0]
    if unreachable:
        raise NoLegalControlGraphError(
            "leader",
            names[leader],
            unreachable,
            f"no legal control graph with leader {names[leader]}: "
            f"{', '.join(unreachable)} cannot monitor it, directly or through others",
        )
    return _assemble(multigraph, leader, "individual", choose_edges(multigraph, leader, combined))


def control_graph(
    multigraph: MonitoringMultigraph,
    leader: int | str | None = None,
    objective: Objective = "individual",
) -> ControlGraph:
    """The optimal control graph (Algorithms 3-6).

    Args:
        multigraph: The monitoring multi-graph.
        leader: Leader id or name; ``None`` selects the leader (Algorithm 5), or
            uses the scenario's leader when it names one.
        objective: ``individual`` (every robot's path to the leader is cheapest,
            then shortest) or ``social`` (least sum of edge weights).

    Raises:
        NoLegalControlGraphError: No legal control graph exists.
        ScenarioError: Unknown leader or objective, or a leader whose robot
            type says ``can_lead: false``.
    """
    from formation_env.graphs.leader import select_leader, social_control_graph

    if objective not in ("individual", "social"):
        raise ScenarioError("objective", f"must be 'individual' or 'social', got {objective!r}")
    if leader is None:
        leader = multigraph.scenario.leader
    if objective == "social":
        return social_control_graph(multigraph, leader)
    if leader is None:
        return select_leader(multigraph).control_graph
    index = resolve_leader(multigraph, leader)
    return control_graph_from_labels(multigraph, index, label_matrix(multigraph, [index])[0])


def evaluate_control_graph(
    multigraph: MonitoringMultigraph,
    assignment: Mapping[int | str, tuple[int | str, int | str]],
    leader: int | str,
) -> ControlGraph:
    """Check and cost a control graph that someone else chose.

    Args:
        multigraph: The monitoring multi-graph.
        assignment: For each follower (id or name), its ``(target, sensor)``;
            the sensor is a position or a name.
        leader: Leader id or name.

    Returns:
        The control graph with per-robot exact path costs (:class:`~fractions.Fraction`,
        as :attr:`ControlGraph.path_cost`) and hops; ``problems`` lists why it
        is not legal (a missing or extra edge, an edge that is not in the
        multi-graph, a cycle, a leader whose type says ``can_lead: false``).
        Path costs are ``None`` for robots that never reach the leader.
    """
    mg = multigraph
    lead = resolve_robot(mg, leader)
    names = mg.names
    chosen: dict[int, tuple[int, int, int]] = {}
    problems: list[str] = []
    for follower, edge in assignment.items():
        v = resolve_robot(mg, follower, "follower")
        if isinstance(edge, str) or not isinstance(edge, Sequence) or len(edge) != 2:
            raise ScenarioError(names[v], f"expected a (target, sensor) pair, got {edge!r}")
        target, sensor = edge
        u = resolve_robot(mg, target, f"{names[v]}.target")
        k = _sensor_position(mg, v, sensor)
        sensors = mg.scenario.robot_type(v).sensors
        if v == lead:
            problems.append(f"the leader {names[v]} must not follow anyone")
            continue
        e = mg.find_edge(v, u, k)
        if e is None:
            problems.append(f"{names[v]} cannot monitor {names[u]} with {sensors[k].name}")
            continue
        chosen[v] = (u, k, int(mg.weight[e]))
    lead_type = mg.scenario.robots[lead].type
    if not mg.scenario.robot_types[lead_type].can_lead:
        problems.append(f"the leader {names[lead]} may not lead ({lead_type} has can_lead: false)")
    missing = [names[v] for v in range(mg.num_robots) if v != lead and v not in chosen]
    if missing:
        problems.append(f"followers without a usable edge: {', '.join(missing)}")
    return _assemble(mg, lead, "given", chosen, problems)


def _sensor_position(multigraph: MonitoringMultigraph, robot: int, sensor: object) -> int:
    """The position of ``robot``'s sensor given by name or position.

    Raises:
        ScenarioError: No such sensor (field ``NAME.sensor``).
    """
    name = multigraph.names[robot]
    sensors = multigraph.scenario.robot_type(robot).sensors
    if isinstance(sensor, str):
        for k, s in enumerate(sensors):
            if s.name == sensor:
                return k
        raise ScenarioError(f"{name}.sensor", f"{name} has no sensor {sensor!r}")
    if isinstance(sensor, int | np.integer) and not isinstance(sensor, bool):
        if 0 <= sensor < len(sensors):
            return int(sensor)
        raise ScenarioError(
            f"{name}.sensor", f"sensor position {sensor} is out of range 0..{len(sensors) - 1}"
        )
    raise ScenarioError(f"{name}.sensor", f"expected a sensor name or position, got {sensor!r}")


def has_cycle(target: Sequence[int | None]) -> bool:
    """Whether following the targets leads some robot back to itself (robots following round).

    ``target`` holds each robot's target id, ``None`` or -1 for none. Unlike the
    ``legal`` flag of a :class:`ControlGraph`, this looks at the targets alone,
    including edges the multi-graph does not have.

    Example:
        >>> has_cycle([None, 0, 1]), has_cycle([None, 2, 1]), has_cycle([-1, 0, 0])
        (False, True, False)
    """
    done: set[int] = set()
    for start in range(len(target)):
        trail: set[int] = set()
        v: int | None = start
        while v is not None and v >= 0 and v not in done:
            if v in trail:
                return True
            trail.add(v)
            v = target[v]
        done |= trail
    return False
