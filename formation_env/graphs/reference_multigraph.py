"""Algorithms 1 and 2 of the thesis, literally: the monitoring multi-graph in pure Python.

Part of the literal transcription of Chapter 3 in
:mod:`formation_env.graphs.reference` (which re-exports
:func:`reference_multigraph` and :data:`Edge`), the baseline and oracle of
:mod:`formation_env.graphs.multigraph`. The multi-graph is a step of its own:
its geometry (coverage regions, exact bearings, sight lines) is needed by none
of the later algorithms, which read only its edges.

- Algorithm 1 (``MultiGraphGenerate``): the region each coverage option
  ``(D, F, P)`` of a sensor covers is computed once (distance range ``D``, arc
  ``P + F``; Section 3.1); then for each robot ``i``, for each robot ``j``, the
  distance and bearing, and for each sensor ``k`` of ``i`` and each of its
  options a membership test; the cheapest covering option is the weight.
- Algorithm 2 (``RemoveOcclusion``): for each bag of edges ``E_ij``, for each
  third robot ``h``, the occlusion test of the scenario format (README).

The scenario format's extensions of the thesis's future work are written in
the same loops: Algorithm 1 skips targets behind (``|theta| > 90``) a robot
that cannot reverse and adds the sensor's weighted marker cost of the target
(``inf``: no edge).

Everything is exact. Costs and coordinates are :class:`~fractions.Fraction`
values of the scenario's decimals; distances are compared through squared
distances; occlusion uses exact dot and cross products. A bearing is a
multiple of 45 degrees exactly when its offsets say so (``dy == 0``,
``dx == 0`` or ``|dx| == |dy|``) and is then exact; otherwise it is the
``math.atan2`` value of the exact offsets, itself turned exactly into a
fraction. By Niven's theorem a point with rational offsets lies on a ray at a
rational number of degrees only when that angle is a multiple of 45, so such
a bearing never equals a (decimal) range bound and the float value decides
the comparison, unless it lies within about 1e-13 degrees of the bound.

Example:
    >>> from formation_env.presets import preset
    >>> edges = reference_multigraph(preset("aibo-diamond"))
    >>> len(edges), [(j, str(w)) for i, j, k, w in edges if i == 1]
    (7, [(0, '11/10'), (2, '8/5')])
"""

from __future__ import annotations

import math
from collections.abc import Collection
from decimal import Decimal
from fractions import Fraction
from typing import NamedTuple

from formation_env.scenario import AttributeWeights, Scenario, Sensor

__all__ = ["Edge", "reference_multigraph"]

Edge = tuple[int, int, int, Fraction]
"""A multi-graph edge: (source id, target id, sensor position, exact weight)."""

Point = tuple[Fraction, Fraction]

_OCTANTS: dict[tuple[int, int], int] = {(1, 0): 0, (1, 1): 45, (0, 1): 90, (-1, 1): 135}
_OCTANTS |= {(-1, 0): 180, (-1, -1): -135, (0, -1): -90, (1, -1): -45}
"""Bearing of the eight exact directions, keyed by the signs of (dx, dy)."""


def _sign(value: Fraction) -> int:
    return (value > 0) - (value < 0)


def _bearing(dx: Fraction, dy: Fraction) -> Fraction:
    """Bearing ``atan2(dy, dx)`` in degrees in (-180, 180], exact on multiples of 45."""
    if dx == 0 or dy == 0 or abs(dx) == abs(dy):
        return Fraction(_OCTANTS[(_sign(dx), _sign(dy))])
    return Fraction(math.degrees(math.atan2(float(dy), float(dx))))


class _Bound(NamedTuple):
    """One end of a range: its value (``None`` when unbounded) and whether it is closed."""

    value: Fraction | None
    closed: bool


class _Region(NamedTuple):
    """The area one coverage option (D, F, P) of a sensor covers, and its cost (Section 3.1).

    Distance ends are squared; the arc is ``P + F`` with ``turns``, the integers
    ``n`` for which ``theta + 360 n`` (``theta`` in (-180, 180]) may reach it.
    """

    near: _Bound
    far: _Bound
    start: _Bound
    end: _Bound
    turns: range
    cost: Fraction


def _squared(value: Decimal, closed: bool) -> _Bound:
    return _Bound(None if not value.is_finite() else Fraction(value) ** 2, closed)


def _regions(sensor: Sensor, weights: AttributeWeights) -> list[_Region]:
    """Every coverage option of ``sensor`` as a region: distance range and arc ``P + F``."""
    w_d, w_f, w_p = (Fraction(getattr(weights, a)) for a in ("distance", "field_of_view", "pan"))
    regions = []
    for d in sensor.distance.usable:
        if d.range.hi < 0:
            continue  # no distance lies in it
        near = _squared(max(d.range.lo, Decimal(0)), d.range.lo_closed or d.range.lo < 0)
        far = _squared(d.range.hi, d.range.hi_closed)
        for f in sensor.field_of_view.usable:
            for p in sensor.pan.usable:
                arc = p.range + f.range  # closed at an end only when both summed ends are
                lo, hi = Fraction(arc.lo), Fraction(arc.hi)
                turns = range(math.floor((lo - 180) / 360), math.ceil((hi + 180) / 360) + 1)
                cost = w_d * Fraction(d.cost) + w_f * Fraction(f.cost) + w_p * Fraction(p.cost)
                start, end = _Bound(lo, arc.lo_closed), _Bound(hi, arc.hi_closed)
                regions.append(_Region(near, far, start, end, turns, cost))
    return regions


def _above(value: Fraction, bound: _Bound) -> bool:
    return bound.value is None or (value >= bound.value if bound.closed else value > bound.value)


def _below(value: Fraction, bound: _Bound) -> bool:
    return bound.value is None or (value <= bound.value if bound.closed else value < bound.value)


def _covers(region: _Region, squared: Fraction, theta: Fraction) -> bool:
    """Whether the robot at squared distance ``squared`` and bearing ``theta`` is in ``region``."""
    if not (_above(squared, region.near) and _below(squared, region.far)):
        return False
    for n in region.turns:
        value = theta + 360 * n
        if _above(value, region.start) and _below(value, region.end):
            return True
    return False


def _positions(scenario: Scenario) -> list[Point]:
    return [(Fraction(r.position[0]), Fraction(r.position[1])) for r in scenario.robots]


def _multigraph_generate(scenario: Scenario, sources: Collection[int] | None) -> list[Edge]:
    """Algorithm 1: one edge per (i, j, k) with the cheapest covering option."""
    robots = scenario.robots
    positions = _positions(scenario)
    weights = scenario.attribute_weights
    regions = {
        name: [_regions(sensor, weights) for sensor in robot_type.sensors]
        for name, robot_type in scenario.robot_types.items()
    }
    w_marker = Fraction(weights.marker)
    edges: list[Edge] = []
    for i in range(len(robots)):
        if sources is not None and i not in sources:
            continue
        robot_type = scenario.robot_types[robots[i].type]
        sensors = regions[robots[i].type]
        for j in range(len(robots)):
            if j == i:
                continue
            dx = positions[j][0] - positions[i][0]
            dy = positions[j][1] - positions[i][1]
            theta = _bearing(dx, dy)
            if not robot_type.reverse and abs(theta) > 90:
                continue  # it cannot drive backwards to follow a robot behind it
            squared = dx * dx + dy * dy
            marker = robots[j].marker
            for k, options in enumerate(sensors):
                best: Fraction | None = None
                for option in options:
                    if _covers(option, squared, theta) and (best is None or option.cost < best):
                        best = option.cost
                extra = robot_type.sensors[k].marker_costs.get(marker, 0) if marker else 0
                if best is not None and Decimal(extra).is_finite():
                    edges.append((i, j, k, best + w_marker * Fraction(extra)))
    return edges


def _occludes(a: Point, b: Point, h: Point, radius: Fraction) -> bool:
    """Whether a body of ``radius`` at ``h`` blocks the sight line from ``a`` to ``b``."""
    bx, by = b[0] - a[0], b[1] - a[1]
    hx, hy = h[0] - a[0], h[1] - a[1]
    dot = hx * bx + hy * by
    length2 = bx * bx + by * by
    if not 0 < dot < length2:
        return False
    cross = hx * by - hy * bx
    if radius == 0:
        return cross == 0
    # distance(h, line) = |cross| / |b| < radius
    return cross * cross < radius * radius * length2


def _remove_occlusion(scenario: Scenario, edges: list[Edge]) -> list[Edge]:
    """Algorithm 2: drop every edge of a bag ``E_ij`` whose sight line a third robot blocks."""
    robots = scenario.robots
    positions = _positions(scenario)
    radii = [Fraction(scenario.robot_types[r.type].radius) for r in robots]
    blocked: set[tuple[int, int]] = set()
    bags = list(dict.fromkeys((i, j) for i, j, _, _ in edges))
    for i, j in bags:
        for h in range(len(robots)):
            if h in (i, j):
                continue
            if _occludes(positions[i], positions[j], positions[h], radii[h]):
                blocked.add((i, j))
                break
    return [e for e in edges if (e[0], e[1]) not in blocked]


def reference_multigraph(
    scenario: Scenario, occlusion: bool = True, *, sources: Collection[int] | None = None
) -> list[Edge]:
    """The monitoring multi-graph by Algorithms 1 and 2, literally.

    Args:
        scenario: Formation, robot types and attribute weights.
        occlusion: Whether to run Algorithm 2 (occlusion removal).
        sources: Only the edges out of these robot ids (the outer loop of
            Algorithms 1 and 2 runs over them only); ``None`` for all robots.

    Returns:
        ``(source id, target id, sensor position, weight)`` tuples sorted by
        source, target and sensor, at most one per (source, target, sensor).
    """
    edges = _multigraph_generate(scenario, None if sources is None else set(sources))
    if occlusion:
        edges = _remove_occlusion(scenario, edges)
    return sorted(edges)
