"""The observation of learned target reassignment: what a deciding robot is told.

Per slot (``target * S + sensor``, then ``keep``) the :data:`SLOT_FEATURES`,
then the deciding robot's :data:`ROBOT_FEATURES`; see
:mod:`~formation_env.wrappers.reassignment` for slots and decision points.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from formation_env.graphs.control import evaluate_control_graph
from formation_env.world.sensing import SensorGeometry

if TYPE_CHECKING:
    from formation_env.wrappers.decisions import DecisionPoints

__all__ = [
    "FEATURE_INDEX",
    "ROBOT_FEATURES",
    "SLOT_FEATURES",
    "Limits",
    "observe",
    "sensor_limits",
    "true_geometry",
]

SLOT_FEATURES: tuple[str, ...] = (
    "legal",  # 1 when the slot is an allowed action
    "edge",  # 1 when the edge is in the base monitoring multi-graph
    "weight",  # edge weight after the impossible-monitoring table (0: no edge)
    "path_cost",  # weight + the target's path cost to the leader (both after the table)
    "hops",  # target's hops to the leader + 1
    "current",  # 1 for the robot's current edge
    "table",  # impossible-monitoring entry of the edge, [0, 1]
    "desired_separation_m",  # separation the edge asks for, m
    "desired_bearing_sin",  # sine of the bearing the edge asks for
    "desired_bearing_cos",  # cosine of it
    "in_reach",  # 1 when the target's place is within the sensor's range and pan + view
    "is_leader",  # 1 when the target is the leader
    "target_losses",  # the robot's big losses on edges to this target this episode / 10
    "colour_losses",  # its big losses on targets wearing this target's colour / 10
    "since_loss",  # exp(-s / 10 s), s since its last big loss on this target (0: none yet)
    "followed_min",  # minutes it has followed this target this episode
    "same_colour",  # 1 when the target wears the colour of the robot's current target
)
"""Features of each slot, in order (the comments give units).

No feature reads where the robots truly are: the geometry is the formation's
(the places a robot is given, seen from its own place facing the formation's
heading), and what a robot has seen comes from its own losses. The
``nearest`` chooser, a scripted heuristic with the simulator's knowledge,
reads the true geometry through :func:`true_geometry` instead."""

ROBOT_FEATURES: tuple[str, ...] = (
    "frames_lost",  # the deciding robot's current loss run / big-loss threshold
    "big_losses",  # its big losses so far / 10
    "progress",  # the leader's progress along the course, [0, 1]
    "interval",  # 1 when the decision is a periodic one, 0 after a big loss
)
"""Features of the deciding robot, after the slots."""

FEATURE_INDEX: dict[str, int] = {name: i for i, name in enumerate(SLOT_FEATURES)}
"""Column of each slot feature in a slot row."""


def observe(p: DecisionPoints, robot: int | None = None) -> npt.NDArray[np.float32]:
    """The features of ``robot`` (default: the deciding one) in ``p``, flat float32."""
    v = p.robot if robot is None else robot
    interval = next((periodic for u, periodic in p.pending if u == v), False)
    rows = np.zeros((p.num_slots, len(SLOT_FEATURES)))
    legal = p.mask(v)
    rows[:, FEATURE_INDEX["legal"]] = legal
    g, base = p.current, p.base
    assignment = {a: e for a, e in p.env.assignment.items() if e is not None}
    graph = evaluate_control_graph(g, assignment, p.env.leader)
    leader = p.names.index(p.env.leader)
    unit = 1.0 / g.scale
    current = p.env.assignment[p.names[v]]
    positions = p.env.formation_positions
    lo, hi = np.searchsorted(base.source, [v, v + 1])
    for e in range(int(lo), int(hi)):
        u, k = int(base.target[e]), int(base.sensor[e])
        row = rows[u * p.sensors + k]
        row[FEATURE_INDEX["edge"]] = 1.0
        row[FEATURE_INDEX["table"]] = float(p.table.entry(v, u, k))
        now = g.find_edge(v, u, k)
        if now is not None:
            w = float(g.edge_weight(now))
            row[FEATURE_INDEX["weight"]] = w
            cost = graph.path_cost_units[u]
            row[FEATURE_INDEX["path_cost"]] = w + (float(cost) * unit if cost is not None else 1e3)
            hops = graph.hops[u]
            row[FEATURE_INDEX["hops"]] = (hops if hops is not None else p.n) + 1
    for u in range(p.n):
        if u == v:
            continue
        want = positions[u] - positions[v]
        angle = math.atan2(want[1], want[0])
        separation = math.hypot(want[0], want[1])
        for k in range(p.sensors):
            row = rows[u * p.sensors + k]
            row[FEATURE_INDEX["desired_separation_m"]] = separation
            row[FEATURE_INDEX["desired_bearing_sin"]] = math.sin(angle)
            row[FEATURE_INDEX["desired_bearing_cos"]] = math.cos(angle)
            row[FEATURE_INDEX["in_reach"]] = _reachable(p._limits[v][k], separation, angle)
            row[FEATURE_INDEX["is_leader"]] = float(u == leader)
    _history(p, v, rows, None if current is None else p.names.index(current[0]))
    if current is not None:
        slot = p.slot(current[0], current[1], v)
        rows[slot, FEATURE_INDEX["current"]] = 1.0
        rows[p.keep] = rows[slot]
        rows[p.keep, FEATURE_INDEX["legal"]] = 1.0
    info = p.infos[p.names[v]]
    own = np.array(
        [
            info["frames_lost"] / max(p.env.options.big_loss, 1),
            info["big_losses"] / 10.0,
            float(info["team"]["progress"]),
            float(interval),
        ]
    )
    return np.concatenate([rows.ravel(), own]).astype(np.float32)


def true_geometry(
    p: DecisionPoints, v: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Where ``v``'s targets truly are now: per slot, the distance (m) and whether it is in reach.

    The simulator's knowledge, for scripted heuristics (``nearest``); a
    learned policy is not given it. The ``keep`` slot gets ``inf`` and ``False``.
    """
    state = p.env.state()[:-1].reshape(p.n, -1)
    xy, cos_h, sin_h = state[:, :2], state[v, 2], state[v, 3]
    rel = xy - xy[v]
    distance = np.hypot(rel[:, 0], rel[:, 1])
    bearing = np.arctan2(rel[:, 1], rel[:, 0]) - math.atan2(sin_h, cos_h)
    far = np.full(p.num_slots, np.inf)
    reach = np.zeros(p.num_slots, dtype=bool)
    for u in range(p.n):
        if u == v:
            continue
        for k in range(p.sensors):
            far[u * p.sensors + k] = distance[u]
            reach[u * p.sensors + k] = _reachable(p._limits[v][k], distance[u], bearing[u]) > 0.5
    return far, reach


def _history(p: DecisionPoints, v: int, rows: npt.NDArray[np.float64], current: int | None) -> None:
    """Fill the loss-history columns of ``v``'s slot rows (every sensor's row of a target alike)."""
    h, dt, now = p.history, p.env.options.dt, int(p.steps)
    colours = p.colour_ids
    losses = h.losses[v]
    per_colour = np.bincount(colours, weights=losses, minlength=int(colours.max()) + 1)
    followed = h.followed[v].astype(np.float64)
    if current is not None:
        followed[current] += now - h.since[v]
    last = h.last_loss[v]
    since = np.where(last >= 0, np.exp(-(now - last) * dt / 10.0), 0.0)
    same = colours == colours[current] if current is not None else np.zeros(p.n, dtype=bool)
    columns = (
        ("target_losses", losses / 10.0),
        ("colour_losses", per_colour[colours] / 10.0),
        ("since_loss", since),
        ("followed_min", followed * dt / 60.0),
        ("same_colour", same.astype(np.float64)),
    )
    view = rows[: p.n * p.sensors].reshape(p.n, p.sensors, -1)
    for name, values in columns:
        view[:, :, FEATURE_INDEX[name]] = values[:, None]
        view[v, :, FEATURE_INDEX[name]] = 0.0  # the robot's own slots describe no target


def _reachable(limits: Limits | None, distance: float, bearing: float) -> float:
    """Whether a target at ``distance`` (m) and ``bearing`` (rad) is within the sensor's reach."""
    if limits is None:
        return 0.0
    pan_lo, pan_hi, fov_lo, fov_hi, r_lo, r_hi = limits
    if not r_lo <= distance <= r_hi:
        return 0.0
    lo, hi = pan_lo + fov_lo, pan_hi + fov_hi
    if hi - lo >= 2 * math.pi:
        return 1.0
    offset = (bearing - lo) % (2 * math.pi)
    return float(offset <= hi - lo)


Limits = tuple[float, float, float, float, float, float]


def sensor_limits(scenario: Any, n: int, sensors: int) -> list[list[Limits | None]]:
    """Per robot and sensor position: pan, view (rad) and range (m) limits, ``None`` if absent."""
    per_robot = [len(scenario.robot_type(i).sensors) for i in range(n)]
    table: list[list[Limits | None]] = [[None] * sensors for _ in range(n)]
    for k in range(sensors):
        g = SensorGeometry.from_scenario(scenario, [min(k, m - 1) for m in per_robot])
        for i in range(n):
            if k < per_robot[i]:
                table[i][k] = (
                    float(g.pan_min[i]),
                    float(g.pan_max[i]),
                    float(g.fov_min[i]),
                    float(g.fov_max[i]),
                    float(g.range_min[i]),
                    float(g.range_max[i]),
                )
    return table
