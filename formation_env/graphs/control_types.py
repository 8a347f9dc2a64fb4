"""The control graph as a value: each follower's chosen edge and its costs (Section 3.2).

:class:`ControlGraph` holds one chosen multi-graph edge per follower, the
leader, and the exact path costs and hops the builders computed;
:class:`ControlEdge` is one such edge with names, costs and geometry. Every
graph module passes these values around (control, leader selection,
enumeration, switching, export, drawing), so they are kept apart from the
algorithms of :mod:`formation_env.graphs.control` that build and check them,
which re-exports both.

Example:
    >>> from formation_env.graphs.control import control_graph
    >>> from formation_env.graphs.multigraph import monitoring_multigraph
    >>> from formation_env.presets import preset
    >>> cg = control_graph(monitoring_multigraph(preset("aibo-diamond")), leader="Gavri")
    >>> cg.leader_name, str(cg.total_cost), cg.followers_of(0), cg.legal
    ('Gavri', '33/10', [1, 2, 3], True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import NamedTuple

from formation_env.graphs.multigraph import MonitoringMultigraph

__all__ = ["ControlEdge", "ControlGraph"]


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
