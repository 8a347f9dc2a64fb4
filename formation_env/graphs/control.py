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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from formation_env.errors import NoLegalControlGraphError, ScenarioError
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


class ControlEdge(NamedTuple):
    """A follower's monitoring rule: whom it follows, with which sensor, at what cost.

    ``separation`` (scenario length unit) and ``bearing`` (degrees, positive to
    the left) are measured from the follower to its target in the formation.
    """

    follower: str
    target: str
    sensor: str
    weight: Fraction
    path_cost: Fraction
    hops: int
    separation: float
    bearing: float


@dataclass(frozen=True, eq=False)
class ControlGraph:
    """A control graph: one chosen multi-graph edge per follower, and the leader.

    Attributes:
        multigraph: The monitoring multi-graph the edges come from.
        leader: Leader id.
        objective: ``individual``, ``social`` or ``given`` (chosen by someone else).
        target: Target id per robot (``None`` for the leader or a follower without an edge).
        sensor: Sensor position per robot (``None`` likewise).
        weight_units: Edge weight numerators per robot, integers in units of
            ``1 / multigraph.scale`` (exact integer arithmetic; :attr:`weight`
            gives the weights themselves).
        path_cost_units: Numerator of each robot's path cost to the leader, in
            the same units (``None`` when it does not reach the leader;
            :attr:`path_cost` gives the costs).
        hops: Hops to the leader (``None`` when it does not reach the leader).
        problems: Why the graph is not legal (empty when it is).
    """

    multigraph: MonitoringMultigraph
    leader: int
    objective: str
    target: tuple[int | None, ...]
    sensor: tuple[int | None, ...]
    weight_units: tuple[int | None, ...]
    path_cost_units: tuple[int | None, ...]
    hops: tuple[int | None, ...]
    problems: tuple[str, ...] = ()

    def __repr__(self) -> str:
        """A one-line summary; the scenario is in ``multigraph.scenario``."""
        return (
            f"ControlGraph(scenario={self.multigraph.scenario.name!r}, "
            f"leader={self.leader_name!r}, objective={self.objective!r}, "
            f"edges={sum(u is not None for u in self.target)}, "
            f"total_cost={self.total_cost}, legal={self.legal})"
        )

    @property
    def weight(self) -> tuple[Fraction | None, ...]:
        """Exact weight of each robot's chosen edge (``None`` for the leader or no edge)."""
        scale = self.multigraph.scale
        return tuple(None if w is None else Fraction(w, scale) for w in self.weight_units)

    @property
    def path_cost(self) -> tuple[Fraction | None, ...]:
        """Exact cost of each robot's path to the leader (0 for the leader, ``None`` if none)."""
        scale = self.multigraph.scale
        return tuple(None if c is None else Fraction(c, scale) for c in self.path_cost_units)

    @property
    def legal(self) -> bool:
        """Whether every follower has exactly one edge and a path to the leader."""
        return not self.problems

    @property
    def leader_name(self) -> str:
        """Name of the leader."""
        return self.multigraph.names[self.leader]

    @property
    def total_cost(self) -> Fraction:
        """Sum of path costs (``individual``, ``given``) or of edge weights (``social``)."""
        values = self.weight_units if self.objective == "social" else self.path_cost_units
        return Fraction(sum(v for v in values if v is not None), self.multigraph.scale)

    @property
    def edge_weight_sum(self) -> Fraction:
        """Sum of the chosen edges' weights (the social cost)."""
        return Fraction(sum(v for v in self.weight_units if v is not None), self.multigraph.scale)

    @property
    def path_cost_sum(self) -> Fraction:
        """Sum of the followers' path costs (the individual cost, Algorithm 6)."""
        return Fraction(
            sum(v for v in self.path_cost_units if v is not None), self.multigraph.scale
        )

    def followers_of(self, robot: int) -> list[int]:
        """Ids of the robots that follow ``robot`` directly."""
        return [v for v, u in enumerate(self.target) if u == robot]

    def edges(self) -> list[ControlEdge]:
        """The chosen edges in follower id order, with names and exact costs."""
        mg = self.multigraph
        names, pos, scale = mg.names, mg.geometry.positions, mg.scale
        result = []
        for v, u in enumerate(self.target):
            k, w, c = self.sensor[v], self.weight_units[v], self.path_cost_units[v]
            h = self.hops[v]
            if u is None or k is None or w is None:
                continue
            dx, dy = pos[u] - pos[v]
            bearing = math.degrees(math.atan2(dy, dx))
            result.append(
                ControlEdge(
                    follower=names[v],
                    target=names[u],
                    sensor=mg.sensor_name(v, k),
                    weight=Fraction(w, scale),
                    path_cost=Fraction(c, scale) if c is not None else Fraction(math.inf),
                    hops=h if h is not None else -1,
                    separation=math.hypot(dx, dy),
                    bearing=180.0 if bearing == -180.0 else bearing,
                )
            )
        return result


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
