"""What the allocation of robots to places precomputes: tables per robot class and place.

Robots of one *class* (one type and one marker; a given leader is a class of
its own, since it must lead) are interchangeable. Edge weights come from the
public :func:`~formation_env.graphs.multigraph.monitoring_multigraph`, built
without occlusion on teams whose robots are copies of the class
representatives at the places; occlusion from the exact test of that module
on the places' integer coordinates, per body radius. The kernels of
:mod:`formation_env.kernels.allocation` read the tables.

Example:
    >>> from formation_env.presets import preset
    >>> tables = AllocationTables.of(preset("aibo-diamond"), None)
    >>> tables.robot_class.tolist(), tables.weight.shape, tables.fits
    ([0, 0, 0, 0], (1, 1, 4, 4), True)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction

import numpy as np
import numpy.typing as npt

from formation_env.graphs.geometry import FormationGeometry
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.graphs.occlusion import blocks
from formation_env.kernels.allocation import allocation_key, best_allocation
from formation_env.scenario import Formation, Scenario

__all__ = ["AllocationTables", "extension_fields"]

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
_KEY_LIMIT = 2**61


def extension_fields(scenario: Scenario, robot: int) -> tuple[bool, Fraction, str | None]:
    """``(can_lead, lead_cost, marker)`` of robot id ``robot``: its type's and its own."""
    robot_entry = scenario.robots[robot]
    robot_type = scenario.robot_types[robot_entry.type]
    return robot_type.can_lead, Fraction(robot_type.lead_cost), robot_entry.marker


@dataclass(frozen=True, eq=False)
class AllocationTables:
    """Per-class tables of a scenario, in integer units of ``1 / unit`` of cost.

    Attributes:
        robot_class: Class of each robot (classes numbered by first member).
        previous_mate: Per robot, the previous robot of its class (``-1``: none).
        weight: ``(C, C, N, N)`` cheapest edge weight from a class-``c`` robot at
            place ``p`` to a class-``d`` robot at place ``q``, before occlusion
            (``-1``: no edge).
        lower: ``(C, N)`` least weight of an edge out of place ``p`` for class ``c``
            (0 when there is none).
        blocks: ``(N, N, N, R)`` whether a body of radius number ``k`` at place
            ``r`` blocks the sight line from place ``p`` to place ``q``.
        radius_index: Radius number of each class.
        lead_cost: Lead cost of each class.
        can_lead: Whether a class may lead (with a given leader: only its class).
        unit: The cost of one unit, as a fraction ``1 / unit``.
        fits: Whether every packed key fits in int64 (else the kernels cannot run).
    """

    robot_class: IntArray
    previous_mate: IntArray
    weight: IntArray
    lower: IntArray
    blocks: BoolArray
    radius_index: IntArray
    lead_cost: IntArray
    can_lead: BoolArray
    unit: int
    fits: bool

    def key(self, place_of: IntArray, scratch: IntArray) -> int:
        """The packed key of one allocation (see ``allocation_key``)."""
        return int(
            allocation_key(
                place_of,
                self.robot_class,
                self.weight,
                self.blocks,
                self.radius_index,
                self.lead_cost,
                self.can_lead,
                scratch,
            )
        )

    def search(self) -> tuple[int, IntArray, int]:
        """The best key, its allocation and the number of allocations evaluated.

        See :func:`~formation_env.kernels.allocation.best_allocation`.
        """
        key, place_of, visited = best_allocation(
            self.robot_class,
            self.previous_mate,
            self.weight,
            self.lower,
            self.blocks,
            self.radius_index,
            self.lead_cost,
            self.can_lead,
        )
        return int(key), place_of, int(visited)

    def canonical(self, place_of: npt.NDArray[np.int64]) -> list[int]:
        """The allocation with the same key whose interchangeable robots have increasing places."""
        result: list[int] = place_of.tolist()
        classes = self.robot_class.tolist()
        for c in set(classes):
            members = [i for i, k in enumerate(classes) if k == c]
            for i, p in zip(members, sorted(result[i] for i in members), strict=True):
                result[i] = p
        return result

    @classmethod
    def of(cls, scenario: Scenario, leader: int | None) -> AllocationTables:
        """Precompute the tables of ``scenario``; ``leader`` is the id of a given leader."""
        robots = scenario.robots
        n = len(robots)
        keys = [
            ("leader",) if i == leader else (r.type, extension_fields(scenario, i)[2])
            for i, r in enumerate(robots)
        ]
        index = {k: c for c, k in enumerate(dict.fromkeys(keys))}
        robot_class = [index[k] for k in keys]
        members: dict[int, int] = {}
        previous = []
        for i, c in enumerate(robot_class):
            previous.append(members.get(c, -1))
            members[c] = i
        representative = [robot_class.index(c) for c in range(len(index))]
        weights = _class_weights(scenario, representative)
        leads = [extension_fields(scenario, r) for r in representative]
        unit = math.lcm(
            *(w.denominator for w in weights.values()), *(f.denominator for _, f, _ in leads)
        )
        count = len(representative)
        weight = np.full((count, count, n, n), -1, dtype=np.int64)
        largest = max(
            [int(w * unit) for w in weights.values()] + [int(f * unit) for _, f, _ in leads]
        )
        fits = (n * n * largest + 1) * n**3 < _KEY_LIMIT
        if fits:
            for (c, d, p, q), w in weights.items():
                weight[c, d, p, q] = int(w * unit)
        present = np.where(weight >= 0, weight, np.iinfo(np.int64).max).min(axis=(1, 3))
        lower = np.where(present == np.iinfo(np.int64).max, 0, present)
        radii, radius_index = _radii(scenario, representative)
        return cls(
            robot_class=np.array(robot_class, dtype=np.int64),
            previous_mate=np.array(previous, dtype=np.int64),
            weight=weight,
            lower=np.ascontiguousarray(lower, dtype=np.int64),
            blocks=_occlusion_table(scenario, radii),
            radius_index=np.array(radius_index, dtype=np.int64),
            lead_cost=np.array([int(f * unit) if fits else 0 for _, f, _ in leads], dtype=np.int64),
            can_lead=np.array(
                [
                    c == robot_class[leader] if leader is not None else ok
                    for c, (ok, _, _) in enumerate(leads)
                ],
                dtype=np.bool_,
            ),
            unit=unit,
            fits=fits,
        )


def _class_weights(
    scenario: Scenario, representative: list[int]
) -> dict[tuple[int, int, int, int], Fraction]:
    """Exact weights per (source class, target class, source place, target place).

    One multi-graph without occlusion for each class alone at every place, and
    one for each pair of classes with the first at one place and the second at
    the others: every (class, class, place, place) appears in one of them.
    """
    robots = scenario.robots
    n = len(robots)
    count = len(representative)
    result: dict[tuple[int, int, int, int], Fraction] = {}
    # Who may lead does not change the multi-graph; every type may lead in these
    # teams of representatives, which could otherwise hold only robots that may not.
    leading = scenario.with_changes(
        robot_types={
            name: dataclasses.replace(kind, can_lead=True)
            for name, kind in scenario.robot_types.items()
        },
        leader=None,
    )

    def record(class_at: list[int]) -> None:
        team = tuple(
            dataclasses.replace(
                robots[representative[c]], name=f"place{q}", position=robots[q].position
            )
            for q, c in enumerate(class_at)
        )
        mg = monitoring_multigraph(leading.with_changes(formation=Formation(team)), occlusion=False)
        source, target, weight, _ = mg.pair_minimum
        for p, q, w in zip(source.tolist(), target.tolist(), weight.tolist(), strict=True):
            result[class_at[p], class_at[q], p, q] = Fraction(int(w), mg.scale)

    for d in range(count):
        record([d] * n)
        for c in range(count):
            if c != d:
                for p in range(n):
                    record([c if q == p else d for q in range(n)])
    return result


def _radii(scenario: Scenario, representative: list[int]) -> tuple[list[Decimal], list[int]]:
    """The distinct body radii of the classes, and each class's radius number."""
    values = [scenario.robot_type(r).radius for r in representative]
    distinct = list(dict.fromkeys(values))
    return distinct, [distinct.index(v) for v in values]


def _occlusion_table(scenario: Scenario, radii: list[Decimal]) -> BoolArray:
    """``blocks[p, q, r, k]``: a body of radius ``radii[k]`` at place ``r`` blocks ``p -> q``."""
    geometry = FormationGeometry.of(scenario)
    c = geometry.coords
    ox, oy = c[:, None, None, 0], c[:, None, None, 1]
    ax, ay = c[None, None, :, 0] - ox, c[None, None, :, 1] - oy
    bx, by = c[None, :, None, 0] - ox, c[None, :, None, 1] - oy
    n = len(c)
    table = np.zeros((n, n, n, len(radii)), dtype=np.bool_)
    for k, radius in enumerate(radii):
        scaled = np.full((1, 1, 1), int(radius.scaleb(geometry.places)), dtype=c.dtype)
        table[..., k] = blocks(ax, ay, bx, by, scaled)
    return table
