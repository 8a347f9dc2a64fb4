"""What a team's protocol instances share (see :mod:`formation_env.baselines.protocol`).

:class:`Team` holds the env (the instances' radio and actuators), the
bookkeeping of the switch under way, and the memos of the pure parts of a
switch: Algorithms 8 and 9 and the table update depend only on the old graph,
the table and the losses, so robots that saw the same losses compute them once
per team.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

from formation_env.baselines.diagnosis import rule_out
from formation_env.baselines.messages import LostEdge, ProtocolConfig
from formation_env.core.team import TeamControls
from formation_env.errors import NoLegalControlGraphError
from formation_env.graphs.control import ControlGraph
from formation_env.graphs.switching import (
    ImpossibleMonitoringTable,
    affected_set,
    reassign_targets,
)

__all__ = ["ReassignMemo", "Recomputed", "Team"]

ReassignMemo = dict[tuple[object, ...], ControlGraph | None]
"""Algorithm 9's results by input (see :meth:`Team.reassign`); teams of one batch may share one."""

_MEMO_SIZE = 4096  # entries kept before a memo starts afresh


class Recomputed(NamedTuple):
    """What a robot's switch computes from its graph, its table and the losses it knows."""

    table: ImpossibleMonitoringTable
    """The table with the losses recorded (unchanged for ``static``)."""
    robots: list[int]
    """The ids of the robots that lost their targets, ascending."""
    affected: frozenset[int]
    """Algorithm 8's affected set in the old graph."""
    graph: ControlGraph | None
    """Algorithm 9's new graph (``None``: no legal graph is left)."""


class Team:
    """What the instances share: the env (their radio and actuators) and the bookkeeping."""

    def __init__(
        self,
        env: TeamControls,
        config: ProtocolConfig,
        coordinator: str,
        reassigned: ReassignMemo | None = None,
    ) -> None:
        self.env = env
        self.config = config
        self.names: tuple[str, ...] = tuple(env.possible_agents)
        self.index = {name: i for i, name in enumerate(self.names)}
        self.multigraph = env.monitoring_multigraph
        scenario = self.multigraph.scenario
        self.sensors = [
            {s.name: k for k, s in enumerate(scenario.robot_type(i).sensors)}
            for i in range(len(self.names))
        ]
        self.coordinator = coordinator
        self.step = 0
        self.initiators: list[str] = []
        self.affected: set[int] = set()
        self.recomputed = False
        # ``dynamic-diagnose``: per lost edge, the edges its loss report rules out
        # (what the "wait" carries; a robot that records the loss records these).
        self.diagnoses: dict[LostEdge, tuple[LostEdge, ...]] = {}
        # Algorithm 9 is a pure function of the multi-graph, the old graph, the
        # lost robots and the table: robots that saw the same losses compute the
        # same graph, so each distinct recomputation is done once (None: no legal
        # graph), by the team or by every team sharing ``reassigned``.
        self.reassigned: ReassignMemo = reassigned if reassigned is not None else {}
        self._recomputed: dict[
            tuple[object, ...], tuple[ControlGraph, ImpossibleMonitoringTable, Recomputed]
        ] = {}

    def held_edge(self, v: int) -> LostEdge | None:
        """Robot ``v``'s edge in the env now, as the protocol names edges (``None``: it leads)."""
        edge = self.env.assignment[self.names[v]]
        if edge is None:
            return None
        return LostEdge(v, self.index[edge[0]], self.sensors[v][edge[1]])

    def reassign(
        self, old: ControlGraph, robots: list[int], table: ImpossibleMonitoringTable
    ) -> ControlGraph | None:
        """:func:`reassign_targets` of the team's multi-graph, once per distinct input.

        The key holds everything the function reads: the multi-graph (by
        identity), the old graph's edges, weights, labels and scale, the lost
        robots, and the table's entries and weight map (its update rule plays
        no part in Algorithm 9).
        """
        key = (
            self.multigraph,  # compared by identity (eq=False), kept alive by the key
            old.leader,
            tuple(old.target),
            tuple(old.sensor),
            tuple(old.weight_units),
            tuple(old.path_cost_units),
            tuple(old.hops),
            old.multigraph.scale,
            tuple(robots),
            frozenset(table.entries.items()),
            table.weight_map,  # a function: by identity
        )
        memo = self.reassigned
        if key not in memo:
            if len(memo) >= _MEMO_SIZE:
                memo.clear()  # a pure function's memo: dropping it changes nothing
            try:
                memo[key] = reassign_targets(self.multigraph, old, robots, table)
            except NoLegalControlGraphError:
                memo[key] = None  # no robot can lead any more
        return memo[key]

    def recompute(
        self, old: ControlGraph, table: ImpossibleMonitoringTable, losses: Mapping[str, LostEdge]
    ) -> Recomputed:
        """Record ``losses`` in ``table`` and recompute from ``old`` (Algorithms 8, 9).

        ``dynamic-diagnose`` also sets to 1 the entries of the edges each
        loss's report rules out (:attr:`diagnoses`).

        Memoised on the identity of ``old`` and ``table`` (the entry keeps
        both alive, so their ids are not reused): robots that share both
        objects and know the same losses get the same result objects, which
        keeps them sharing after the switch. Robots with equal but distinct
        objects still share Algorithm 9 through :meth:`reassign`.
        """
        edges = tuple(sorted(losses.values()))
        robots = sorted(self.index[s] for s in losses)
        ruled = tuple(self.diagnoses.get(edge, ()) for edge in edges)
        key = (id(old), id(table), edges, tuple(robots), ruled)
        hit = self._recomputed.get(key)
        if hit is not None and hit[0] is old and hit[1] is table:
            return hit[2]
        new_table = table
        if self.config.variant != "static":
            for edge in edges:
                new_table = new_table.record_loss(*edge)
            if any(ruled):
                new_table = rule_out(new_table, (e for edges_out in ruled for e in edges_out))
        result = Recomputed(
            new_table,
            robots,
            affected_set(old, robots),
            self.reassign(old, robots, new_table),
        )
        self._recomputed[key] = (old, table, result)
        return result
