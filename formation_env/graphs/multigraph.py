"""The monitoring multi-graph (thesis Section 3.1, Algorithms 1 and 2).

Vertices are robots; an edge ``(i -> j, k)`` says that robot ``i`` can monitor
robot ``j`` with its sensor ``k``, weighted by the cheapest coverage option
``w_distance cost(D) + w_field_of_view cost(F) + w_pan cost(P)`` whose distance
range holds the distance and whose ``P + F`` arc holds the bearing (mod 360).
Edges whose sight line passes within the body radius of a third robot that
lies strictly between the two are removed (occlusion).

Two extensions of the thesis's future work change edges: a sensor's marker
cost for the target's marker colour, times the marker weight, is added to the
edge weight (an infinite one removes the edge), and a robot type that cannot
drive backwards has no edge to a target behind it (bearing beyond ±90°,
decided exactly as ``dx < 0`` on the scaled coordinates).

Weights are exact: every weight is the integer ``weight[e]`` in units of
``1 / scale``. Everything is vectorised with numpy; for large formations only
pairs within sensor reach are examined (a k-d tree finds them).

Example:
    >>> from formation_env.presets import preset
    >>> mg = monitoring_multigraph(preset("aibo-diamond"))
    >>> [(e.source, e.target, e.sensor, str(e.weight)) for e in mg.edges()][:2]
    [('Ubu', 'Gavri', 'head', '11/10'), ('Ubu', 'Poli', 'head', '8/5')]
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from functools import cached_property
from math import lcm
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.graphs.geometry import (
    FormationGeometry,
    SensorOptions,
    bearings,
    compile_scenario,
)
from formation_env.graphs.occlusion import occluded
from formation_env.scenario import Scenario

__all__ = ["MonitoringEdge", "MonitoringMultigraph", "monitoring_multigraph"]

IntArray = npt.NDArray[np.int64]
Part = tuple[IntArray, IntArray, IntArray, npt.NDArray[Any]]
"""Edges of one robot type: source, target, sensor position, weight numerators."""
_DENSE_LIMIT = 64
_CAP = 2**62


class MonitoringEdge(NamedTuple):
    """One edge of the monitoring multi-graph, with names and an exact weight."""

    source: str
    target: str
    sensor: str
    weight: Fraction


@dataclass(frozen=True, eq=False)
class MonitoringMultigraph:
    """A directed weighted multi-graph of who can monitor whom, with which sensor.

    Edges are sorted by (source id, target id, sensor position); there is at
    most one edge per (source, target, sensor).

    Attributes:
        scenario: The scenario it was built from.
        source: Monitoring robot id of each edge.
        target: Monitored robot id of each edge.
        sensor: Position of the sensor in the source's robot type.
        weight: Exact weight numerators (int64, or Python ints when large).
        scale: Common denominator: edge ``e`` weighs ``weight[e] / scale``.
        geometry: Exact coordinates of the formation.
    """

    scenario: Scenario
    source: IntArray
    target: IntArray
    sensor: IntArray
    weight: npt.NDArray[Any]
    scale: int
    geometry: FormationGeometry

    def __repr__(self) -> str:
        """A one-line summary; the scenario is in :attr:`scenario`."""
        return (
            f"MonitoringMultigraph(scenario={self.scenario.name!r}, "
            f"robots={self.num_robots}, edges={self.num_edges})"
        )

    @property
    def num_robots(self) -> int:
        """Number of robots (vertices)."""
        return len(self.scenario.robots)

    @property
    def num_edges(self) -> int:
        """Number of edges."""
        return len(self.source)

    @property
    def names(self) -> tuple[str, ...]:
        """Robot names in id order."""
        return self.scenario.names

    def sensor_name(self, robot: int, k: int) -> str:
        """Name of sensor ``k`` of robot ``robot``."""
        return self.scenario.robot_type(robot).sensors[k].name

    def edge_weight(self, e: int) -> Fraction:
        """Exact weight of edge ``e``."""
        return Fraction(int(self.weight[e]), self.scale)

    def edges(self) -> list[MonitoringEdge]:
        """Every edge with robot and sensor names and its exact weight."""
        names = self.names
        return [
            MonitoringEdge(names[s], names[t], self.sensor_name(s, k), Fraction(int(w), self.scale))
            for s, t, k, w in zip(
                self.source.tolist(),
                self.target.tolist(),
                self.sensor.tolist(),
                self.weight.tolist(),
                strict=True,
            )
        ]

    def find_edge(self, source: int, target: int, sensor: int) -> int | None:
        """Index of edge ``(source -> target, sensor)``, or ``None`` when absent."""
        lo = int(np.searchsorted(self.source, source, side="left"))
        hi = int(np.searchsorted(self.source, source, side="right"))
        for e in range(lo, hi):
            if self.target[e] == target and self.sensor[e] == sensor:
                return e
        return None

    @cached_property
    def pair_minimum(self) -> tuple[IntArray, IntArray, npt.NDArray[Any], IntArray]:
        """One edge per ordered pair: its cheapest weight and, among those, the first sensor.

        Returns:
            ``(source, target, weight, sensor)`` arrays sorted by (source, target).
        """
        if self.num_edges == 0:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, self.weight[:0], empty
        order = np.lexsort((self.sensor, self.weight, self.target, self.source))
        s, t = self.source[order], self.target[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = (s[1:] != s[:-1]) | (t[1:] != t[:-1])
        keep = order[first]
        return self.source[keep], self.target[keep], self.weight[keep], self.sensor[keep]

    def reweighted(
        self, changes: Mapping[tuple[int, int, int], Fraction | None]
    ) -> MonitoringMultigraph:
        """A copy with some edge weights replaced; ``None`` removes the edge.

        Args:
            changes: New exact weights keyed by (source id, target id, sensor position).
                Keys that are not edges are ignored (such an edge never existed).
        """
        index = {
            (s, t, k): e
            for e, (s, t, k) in enumerate(
                zip(self.source.tolist(), self.target.tolist(), self.sensor.tolist(), strict=True)
            )
        }
        updates = {index[key]: value for key, value in changes.items() if key in index}
        if not updates:
            return self
        scale = lcm(self.scale, *(v.denominator for v in updates.values() if v is not None))
        weights = [int(w) * (scale // self.scale) for w in self.weight.tolist()]
        keep = np.ones(self.num_edges, dtype=bool)
        for e, value in updates.items():
            if value is None:
                keep[e] = False
            else:
                if value < 0:
                    raise ScenarioError(
                        "weight", f"an edge weight must be non-negative, got {value}"
                    )
                weights[e] = int(value * scale)
        array = _int_array(weights)
        return MonitoringMultigraph(
            scenario=self.scenario,
            source=self.source[keep],
            target=self.target[keep],
            sensor=self.sensor[keep],
            weight=array[keep],
            scale=scale,
            geometry=self.geometry,
        )


def _int_array(values: list[int]) -> npt.NDArray[Any]:
    big = max((abs(v) for v in values), default=0) >= _CAP // 2**20
    return np.array(values, dtype=object if big else np.int64)


def monitoring_multigraph(scenario: Scenario, *, occlusion: bool = True) -> MonitoringMultigraph:
    """Build the monitoring multi-graph of a scenario (Algorithm 1, then Algorithm 2).

    Args:
        scenario: Formation, robot types and attribute weights.
        occlusion: Whether to remove edges blocked by a third robot's body.

    Returns:
        The multi-graph, with exact weights.
    """
    geometry = FormationGeometry.of(scenario)
    compiled = compile_scenario(scenario)
    places = compiled.cost_places
    robots = scenario.robots
    markers = sorted({r.marker for r in robots if r.marker is not None})
    marker_of = np.array(
        [len(markers) if r.marker is None else markers.index(r.marker) for r in robots],
        dtype=np.int64,
    )
    parts: list[Part] = []
    for type_name in dict.fromkeys(r.type for r in robots):
        options = compiled.options[type_name]
        if len(options.sensor) == 0:
            continue
        members = np.array([i for i, r in enumerate(robots) if r.type == type_name], dtype=np.int64)
        i, j = _candidate_pairs(geometry, members, options.max_reach)
        if not scenario.robot_types[type_name].reverse:
            # |bearing| > 90 degrees exactly when the target is behind: dx < 0 (exact integers).
            ahead = geometry.coords[j, 0] >= geometry.coords[i, 0]
            i, j = i[ahead], j[ahead]
        if len(i):
            part = _edges_of_type(geometry, options, i, j)
            extra = _marker_extras(scenario, type_name, places, markers)
            parts.append(part if extra is None else _add_marker_costs(part, extra, marker_of))
    if parts:
        source = np.concatenate([p[0] for p in parts])
        target = np.concatenate([p[1] for p in parts])
        sensor = np.concatenate([p[2] for p in parts])
        weight = np.concatenate([p[3] for p in parts])
        if len(parts) > 1:
            order = np.lexsort((sensor, target, source))
            source, target, sensor, weight = (
                source[order],
                target[order],
                sensor[order],
                weight[order],
            )
    else:
        source = target = sensor = np.zeros(0, dtype=np.int64)
        weight = np.zeros(0, dtype=np.int64)
    if occlusion and len(source) and len(robots) > 2:
        keep = ~occluded(geometry, source, target)
        source, target, sensor, weight = source[keep], target[keep], sensor[keep], weight[keep]
    return MonitoringMultigraph(scenario, source, target, sensor, weight, 10**places, geometry)


def _candidate_pairs(
    geometry: FormationGeometry, members: IntArray, reach: Decimal
) -> tuple[IntArray, IntArray]:
    """Ordered pairs (i, j), i in ``members``, j != i, sorted, that a sensor might reach."""
    n = len(geometry.coords)
    if n <= _DENSE_LIMIT or not reach.is_finite():
        i = np.repeat(members, n)
        j = np.tile(np.arange(n, dtype=np.int64), len(members))
        keep = i != j
        return i[keep], j[keep]
    from scipy.spatial import cKDTree

    tree = cKDTree(geometry.positions)
    radius = float(reach) * (1 + 1e-9) + 1e-9
    neighbours = tree.query_ball_point(geometry.positions[members], r=radius, return_sorted=True)
    counts = np.array([len(nb) for nb in neighbours], dtype=np.int64)
    i = np.repeat(members, counts)
    j = np.concatenate(neighbours).astype(np.int64) if counts.sum() else np.zeros(0, dtype=np.int64)
    keep = i != j
    return i[keep], j[keep]


def _edges_of_type(
    geometry: FormationGeometry, options: SensorOptions, i: IntArray, j: IntArray
) -> tuple[IntArray, IntArray, IntArray, npt.NDArray[Any]]:
    """Cheapest covering option per (pair, sensor) for robots of one type."""
    coords = geometry.coords
    dx = coords[j, 0] - coords[i, 0]
    dy = coords[j, 1] - coords[i, 1]
    d2 = (dx * dx + dy * dy)[:, None]
    theta = bearings(dx, dy)[:, None]
    lo2, hi2 = options.squared_bounds(geometry.places, exact=coords.dtype == object)
    a1, b1, a2, b2 = options.arcs.T
    covered = (
        (d2 >= lo2)
        & (d2 <= hi2)
        & (((theta >= a1) & (theta <= b1)) | ((theta >= a2) & (theta <= b2)))
    )
    sentinel = _CAP if options.cost.dtype != object else 4**400
    costs = np.where(covered, options.cost[None, :], sentinel)
    best = np.minimum.reduceat(costs, options.starts, axis=1)
    pair, column = np.nonzero(best < sentinel)
    weight = best[pair, column]
    if weight.dtype != object:
        weight = weight.astype(np.int64)
    return i[pair], j[pair], options.present[column], weight


def _marker_extras(
    scenario: Scenario, type_name: str, places: int, markers: list[str]
) -> npt.NDArray[Any] | None:
    """Per (sensor, marker) the weighted marker cost in units of ``10**-places``; -1 removes.

    The last column is for robots without a marker (0). ``None`` when no
    sensor of the type prices a marker that some robot carries.
    """
    sensors = scenario.robot_types[type_name].sensors
    if not any(m in s.marker_costs for s in sensors for m in markers):
        return None
    w = scenario.attribute_weights.marker * Decimal(10) ** places
    rows = [
        [
            -1 if not (c := s.marker_costs.get(m, Decimal(0))).is_finite() else int(w * c)
            for m in markers
        ]
        + [0]
        for s in sensors
    ]
    return _int_array([v for row in rows for v in row]).reshape(len(sensors), len(markers) + 1)


def _add_marker_costs(part: Part, extra: npt.NDArray[Any], marker_of: IntArray) -> Part:
    """Add each edge's marker cost (by sensor and target marker) to its weight; drop ``inf``."""
    source, target, sensor, weight = part
    add = extra[sensor, marker_of[target]]
    keep = add >= 0
    if weight.dtype == object or add.dtype == object:
        total = _int_array([int(a) + int(b) for a, b in zip(weight[keep], add[keep], strict=True)])
    else:
        total = _int_array((weight[keep] + add[keep]).tolist())
    return source[keep], target[keep], sensor[keep], total
