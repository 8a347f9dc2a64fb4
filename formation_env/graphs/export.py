"""Interop: networkx graphs and the JSON object of ``formation-env graph --json``.

Example:
    >>> from formation_env.graphs.control import control_graph
    >>> from formation_env.graphs.multigraph import monitoring_multigraph
    >>> from formation_env.presets import preset
    >>> mg = monitoring_multigraph(preset("aibo-diamond"))
    >>> g = multigraph_to_networkx(mg)
    >>> g.number_of_nodes(), g.number_of_edges()
    (4, 7)
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from formation_env.graphs.control import ControlGraph
from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = [
    "EDGE_COLUMNS",
    "control_graph_to_json",
    "control_graph_to_networkx",
    "edge_rows",
    "format_exact",
    "multigraph_to_networkx",
]

EDGE_COLUMNS: tuple[str, ...] = ("follower", "target", "sensor", "weight", "path cost", "hops")
"""Headers of :func:`edge_rows`' columns."""


def _nodes(graph: Any, multigraph: MonitoringMultigraph) -> None:
    for i, robot in enumerate(multigraph.scenario.robots):
        graph.add_node(
            robot.name,
            id=i,
            type=robot.type,
            pos=tuple(float(v) for v in robot.position),
        )


def multigraph_to_networkx(multigraph: MonitoringMultigraph) -> Any:
    """The monitoring multi-graph as a :class:`networkx.MultiDiGraph`.

    Nodes are robot names with ``id``, ``type`` and ``pos`` (scenario units);
    each edge is keyed by its sensor name and carries ``sensor``, ``sensor_index``
    and ``weight`` (an exact :class:`~fractions.Fraction`; ``float(weight)`` for plotting).
    """
    import networkx as nx

    graph = nx.MultiDiGraph(name=multigraph.scenario.name)
    _nodes(graph, multigraph)
    for e, edge in enumerate(multigraph.edges()):
        graph.add_edge(
            edge.source,
            edge.target,
            key=edge.sensor,
            sensor=edge.sensor,
            sensor_index=int(multigraph.sensor[e]),
            weight=edge.weight,
        )
    return graph


def control_graph_to_networkx(control_graph: ControlGraph) -> Any:
    """The control graph as a :class:`networkx.MultiDiGraph` (one out-edge per follower).

    Edges carry ``sensor``, ``weight``, ``path_cost``, ``hops``, ``separation``
    and ``bearing``; the graph attribute ``leader`` names the leader and the
    leader node has ``leader=True``.
    """
    import networkx as nx

    mg = control_graph.multigraph
    graph = nx.MultiDiGraph(
        name=mg.scenario.name, leader=control_graph.leader_name, objective=control_graph.objective
    )
    _nodes(graph, mg)
    graph.nodes[control_graph.leader_name]["leader"] = True
    for edge in control_graph.edges():
        graph.add_edge(edge.follower, edge.target, key=edge.sensor, **edge._asdict())
    return graph


def _number(value: Fraction) -> int | float:
    return int(value) if value.denominator == 1 else float(value)


def control_graph_to_json(control_graph: ControlGraph) -> dict[str, Any]:
    """The object that ``formation-env graph --json`` prints (README, *Scenario format*).

    Exact values are rounded only here, to the nearest binary float.
    """
    mg = control_graph.multigraph
    return {
        "leader": control_graph.leader_name,
        "objective": control_graph.objective,
        "total_cost": _number(control_graph.total_cost),
        "control_graph": [
            {
                "follower": e.follower,
                "target": e.target,
                "sensor": e.sensor,
                "weight": _number(e.weight),
                "path_cost": _number(e.path_cost),
                "hops": e.hops,
                "separation": e.separation,
                "bearing": e.bearing,
            }
            for e in control_graph.edges()
        ],
        "multigraph": [
            {
                "source": e.source,
                "target": e.target,
                "sensor": e.sensor,
                "weight": _number(e.weight),
            }
            for e in mg.edges()
        ],
    }


def edge_rows(control_graph: ControlGraph) -> list[list[str]]:
    """One text row per chosen edge, in follower id order (columns :data:`EDGE_COLUMNS`).

    Weights and path costs are exact (:func:`format_exact`).
    """
    return [
        [
            e.follower,
            e.target,
            e.sensor,
            format_exact(e.weight),
            format_exact(e.path_cost),
            str(e.hops),
        ]
        for e in control_graph.edges()
    ]


def format_exact(value: Fraction) -> str:
    """An exact value as a decimal when it has a finite one (``1.1``), else ``p/q``."""
    if value.denominator == 1:
        return str(value.numerator)
    d = value.denominator
    twos = fives = 0
    while d % 2 == 0:
        d, twos = d // 2, twos + 1
    while d % 5 == 0:
        d, fives = d // 5, fives + 1
    if d != 1:
        return f"{value.numerator}/{value.denominator}"
    places = max(twos, fives)
    scaled = abs(value.numerator) * 10**places // value.denominator
    sign = "-" if value < 0 else ""
    text = f"{scaled:0{places + 1}d}"
    return f"{sign}{text[:-places]}.{text[-places:]}"
