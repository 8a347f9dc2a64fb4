"""Scripted choices at a decision point of learned target reassignment, for comparison."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.switching import reassign_targets
from formation_env.wrappers.features import true_geometry

if TYPE_CHECKING:
    from formation_env.wrappers.decisions import DecisionPoints

__all__ = ["CHOOSERS", "choose"]

CHOOSERS: tuple[str, ...] = ("keep", "random", "nearest", "cost")
"""Scripted choices at a decision point: ``keep`` the edge (as the thesis's
static condition), a uniformly ``random`` legal slot, the ``nearest`` target
in reach now (else the nearest at all), and ``cost``: the thesis's choice, the
individually optimal edge on the multi-graph re-weighted by the
impossible-monitoring table (Algorithm 9)."""


def choose(name: str, process: DecisionPoints, rng: np.random.Generator) -> int:
    """The slot that the scripted chooser ``name`` (one of :data:`CHOOSERS`) picks now.

    Raises:
        ScenarioError: An unknown chooser (field ``policy``).
    """
    mask = process.mask()
    v = process.robot
    if name == "keep":
        return process.keep
    if name == "random":
        return int(rng.choice(np.flatnonzero(mask)))
    if name == "nearest":
        legal = np.flatnonzero(mask[: process.keep])
        if legal.size == 0:
            return process.keep
        distance, reachable = true_geometry(process, v)
        reach = reachable[legal]
        pool = legal[reach] if reach.any() else legal
        # float32, as the distances this chooser has always compared (ties break as before)
        return int(pool[np.argmin(distance[pool].astype(np.float32))])
    if name == "cost":
        try:
            graph = reassign_targets(process.base, process.env.control_graph(), [v], process.table)
        except NoLegalControlGraphError:  # the table left no legal graph: nothing better to do
            return process.keep
        u, k = graph.target[v], graph.sensor[v]
        if u is None or k is None:
            return process.keep
        slot = int(u) * process.sensors + int(k)
        return slot if mask[slot] else process.keep
    raise ScenarioError("policy", f"expected one of {', '.join(CHOOSERS)}, got {name!r}")
