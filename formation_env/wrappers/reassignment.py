"""Decision points, candidate edges, masks and features of learned target reassignment.

:class:`Reassignment` runs ``formation_v0`` with the thesis's scripted
controller driving every robot, and stops at *decision points*: when a
follower's loss run passes the big-loss threshold (where the thesis's
switching protocol would start), again each further ``big_loss + 1`` frames
that the same run goes on (a choice that did not bring the target back is
another big loss of that edge), and optionally every ``decision_interval``
steps for the follower that has lost its target longest. There someone (a
learned policy, or one of :data:`CHOOSERS`) picks the robot's new
``(target, sensor)``; the wrappers of this package expose that choice.

The team does not stop to wait (nobody broadcasts "wait for me"): the choice
is centralised and instantaneous, so every chooser, the thesis's own
(``cost``, Algorithm 9 on the impossible-monitoring table) included, works
under the same mechanics and only the choice differs.

Actions are *slots*: ``slot = target_id * S + sensor`` with ``S`` the most
sensors any robot has, and one last slot, ``keep`` (``N * S``), that leaves
the edge as it is. A slot is legal (:meth:`Reassignment.mask`) when its edge
is in the current monitoring multi-graph (the impossible-monitoring table
removes an edge whose entry reaches 1) and following it keeps the graph legal:
the target reaches the leader without passing through the deciding robot
(no cycle). ``keep`` is always legal.

Observation of the deciding robot (:meth:`Reassignment.observation`): per slot
the :data:`SLOT_FEATURES`, then :data:`ROBOT_FEATURES`; float32, flat, of
length ``(N * S + 1) * len(SLOT_FEATURES) + len(ROBOT_FEATURES)`` (the keep
slot's row describes the current edge).

Reward between two decision points: the sum over the env steps in between of
``connected_weight * connected + formation_weight * share of followers within
both tolerances`` (Section 5.2's connectivity and formation-maintenance
measures), so an episode's return is about
``steps * (connected_pct + formation_pct_both) / 200`` with the default weights.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.controller import FormationController
from formation_env.baselines.episode import EpisodeRecorder
from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.control import evaluate_control_graph
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.graphs.switching import (
    ImpossibleMonitoringTable,
    additive_update,
    reassign_targets,
)
from formation_env.world.noise import noise_model
from formation_env.world.sensing import SensorGeometry

__all__ = ["CHOOSERS", "ROBOT_FEATURES", "SLOT_FEATURES", "Reassignment", "as_slot", "choose"]

SLOT_FEATURES: tuple[str, ...] = (
    "legal",  # 1 when the slot is an allowed action
    "edge",  # 1 when the edge is in the base monitoring multi-graph
    "weight",  # edge weight after the impossible-monitoring table (0: no edge)
    "path_cost",  # weight + the target's path cost to the leader (both after the table)
    "hops",  # target's hops to the leader + 1
    "current",  # 1 for the robot's current edge
    "table",  # impossible-monitoring entry of the edge, [0, 1]
    "distance_m",  # true distance to the target now, m
    "bearing_sin",  # sine of the target's true bearing from the robot's heading now
    "bearing_cos",  # cosine of it
    "desired_separation_m",  # separation the edge asks for, m
    "desired_bearing_sin",  # sine of the bearing the edge asks for
    "desired_bearing_cos",  # cosine of it
    "reachable",  # 1 when the target is now within the sensor's range and pan + view
    "is_leader",  # 1 when the target is the leader
)
"""Features of each slot, in order (the comments give units)."""

ROBOT_FEATURES: tuple[str, ...] = (
    "frames_lost",  # the deciding robot's current loss run / big-loss threshold
    "big_losses",  # its big losses so far / 10
    "progress",  # the leader's progress along the course, [0, 1]
    "interval",  # 1 when the decision is a periodic one, 0 after a big loss
)
"""Features of the deciding robot, after the slots."""

CHOOSERS: tuple[str, ...] = ("keep", "random", "nearest", "cost")
"""Scripted choices at a decision point: ``keep`` the edge (as the thesis's
static condition), a uniformly ``random`` legal slot, the ``nearest`` target
in reach now (else the nearest at all), and ``cost``: the thesis's choice, the
individually optimal edge on the multi-graph re-weighted by the
impossible-monitoring table (Algorithm 9)."""

_F = {name: i for i, name in enumerate(SLOT_FEATURES)}


class Reassignment:
    """The decision process behind the reassignment wrappers (see the module docstring).

    Args:
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        big_loss: Consecutive lost frames that make a decision point (frames);
            a sequence draws one of them per episode (from the episode's seed),
            to train one policy across thresholds.
        noise: A detection-noise name of :data:`~formation_env.world.noise.NOISE_MODELS`.
        decision_interval: Also decide every this many steps (``None``: only after losses).
        table_step: Impossible-monitoring entry added per big loss of an edge.
        max_cycles: Env steps before the episode is truncated.
        connected_weight: Reward per step the team is connected.
        formation_weight: Reward per step for the share of followers in formation.
        **env_options: Further options of ``formation_v0``.

    Raises:
        ScenarioError: A bad setting, named.
    """

    def __init__(
        self,
        scenario: Any = "aibo-diamond",
        course: Any = None,
        *,
        big_loss: int | Sequence[int] = 11,
        noise: str = "blob-bursts",
        decision_interval: int | None = None,
        table_step: float = 0.25,
        max_cycles: int = 3000,
        connected_weight: float = 0.5,
        formation_weight: float = 0.5,
        **env_options: Any,
    ) -> None:
        from formation_env.envs import parallel_env

        if decision_interval is not None and (
            isinstance(decision_interval, bool)
            or not isinstance(decision_interval, int)
            or decision_interval < 1
        ):
            raise ScenarioError(
                "decision_interval",
                f"expected None or a whole number >= 1, got {decision_interval!r}",
            )
        if not 0.0 < table_step <= 1.0:
            raise ScenarioError("table_step", f"must be in (0, 1], got {table_step!r}")
        for name, w in (
            ("connected_weight", connected_weight),
            ("formation_weight", formation_weight),
        ):
            if not math.isfinite(w):
                raise ScenarioError(name, f"must be finite, got {w!r}")
        detection = noise_model(noise)
        options = dict(env_options)
        if detection is not None:
            options.setdefault("detection", detection)
        thresholds = (big_loss,) if isinstance(big_loss, int | np.integer) else tuple(big_loss)
        if not thresholds:
            raise ScenarioError("big_loss", "names no threshold")
        self._envs: dict[int, Any] = {}
        for threshold in thresholds:
            if threshold not in self._envs:
                self._envs[threshold] = parallel_env(
                    scenario, course, max_cycles=max_cycles, big_loss=threshold, **options
                )
        self.thresholds: tuple[int, ...] = tuple(self._envs)
        self.env: Any = self._envs[self.thresholds[0]]
        self._draw = np.random.default_rng()
        self.controller = FormationController(self.env)
        self.decision_interval = decision_interval
        self.weights = (float(connected_weight), float(formation_weight))
        self._update = additive_update(Fraction(table_step).limit_denominator(10**6))
        self.base: MonitoringMultigraph = self.env.monitoring_multigraph
        self.names: tuple[str, ...] = tuple(self.env.possible_agents)
        self.n = len(self.names)
        scenario_ = self.env.scenario
        self.sensors = max(len(scenario_.robot_type(i).sensors) for i in range(self.n))
        self.num_slots = self.n * self.sensors + 1
        self.keep = self.num_slots - 1
        self.observation_size = self.num_slots * len(SLOT_FEATURES) + len(ROBOT_FEATURES)
        self._limits = _sensor_limits(scenario_, self.n, self.sensors)
        self.done = True

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> float:
        """Start an episode and run to its first decision point; return the reward so far."""
        if len(self.thresholds) > 1:
            if seed is not None:
                self._draw = np.random.default_rng([seed, 7])
            self.env = self._envs[self.thresholds[int(self._draw.integers(len(self.thresholds)))]]
        self.observations, self.infos = self.env.reset(seed=seed)
        self.controller.reset()
        self.table = ImpossibleMonitoringTable(update=self._update)
        self.current: MonitoringMultigraph = self.base
        self.pending: deque[tuple[int, bool]] = deque()
        self.recorder = EpisodeRecorder(
            self.env.options.dt,
            {
                a: (float(x), float(y))
                for a, (x, y) in zip(self.names, self.env.formation_positions, strict=True)
            },
        )
        self.decisions = 0
        self.switches = 0
        self.finished = False
        self.truncated = False
        self.done = False
        self.steps = 0
        return self.advance()

    @property
    def robot(self) -> int:
        """Id of the robot that decides now."""
        if not self.pending:
            raise ScenarioError("step", "no decision is pending (the episode is over)")
        return self.pending[0][0]

    def advance(self) -> float:
        """Run the scripted team until a decision is pending or the episode ends.

        Returns:
            The reward accrued over the env steps run.
        """
        reward = 0.0
        big = self.env.options.big_loss
        wc, wf = self.weights
        while not self.pending and not self.done:
            actions = self.controller.act(self.observations)
            self.observations, _, terms, truncs, self.infos = self.env.step(actions)
            self.recorder.record(self.infos)
            self.steps += 1
            team = next(iter(self.infos.values()))["team"]
            followers = [i for i in self.infos.values() if i["target"] is not None]
            share = (
                sum(bool(i["in_distance"] and i["in_angle"]) for i in followers) / len(followers)
                if followers
                else 0.0
            )
            reward += wc * bool(team["connected"]) + wf * share
            for v, name in enumerate(self.names):
                info = self.infos[name]
                if info["target"] is not None and _big_loss_now(info["frames_lost"], big):
                    self._record_loss(v, info["target"], info["sensor"])
                    self.pending.append((v, False))
            if self.decision_interval and self.steps % self.decision_interval == 0:
                self._periodic()
            self.finished = any(terms.values())
            self.truncated = any(truncs.values()) and not self.finished
            self.done = not self.env.agents
        if self.done:
            self.pending.clear()
        return reward

    def _periodic(self) -> None:
        pending = {v for v, _ in self.pending}
        lost = [
            (self.infos[a]["frames_lost"], -v)
            for v, a in enumerate(self.names)
            if self.infos[a]["target"] is not None and v not in pending
        ]
        if lost:
            self.pending.append((-max(lost)[1], True))

    def _record_loss(self, v: int, target: str, sensor: str) -> None:
        u = self.names.index(target)
        k = [s.name for s in self.env.scenario.robot_type(v).sensors].index(sensor)
        self.table = self.table.record_loss(v, u, k)
        self.current = self.table.apply(self.base)

    # ------------------------------------------------------------------ choices
    def _targets(self) -> list[int]:
        assignment = self.env.assignment
        return [
            -1 if assignment[a] is None else self.names.index(assignment[a][0]) for a in self.names
        ]

    def _reaches_leader(self, u: int, avoid: int, targets: list[int], leader: int) -> bool:
        seen = set()
        while u != leader:
            if u == avoid or u < 0 or u in seen:
                return False
            seen.add(u)
            u = targets[u]
        return True

    def mask(self, robot: int | None = None) -> npt.NDArray[np.bool_]:
        """Legal slots of ``robot`` (default: the deciding one), shape ``(num_slots,)``."""
        v = self.robot if robot is None else robot
        out = np.zeros(self.num_slots, dtype=bool)
        out[self.keep] = True
        targets = self._targets()
        leader = self.names.index(self.env.leader)
        if v == leader:
            return out
        g = self.current
        lo, hi = np.searchsorted(g.source, [v, v + 1])
        for e in range(int(lo), int(hi)):
            u, k = int(g.target[e]), int(g.sensor[e])
            if self._reaches_leader(u, v, targets, leader):
                out[u * self.sensors + k] = True
        return out

    def slot(self, target: str, sensor: str, robot: int | None = None) -> int:
        """The slot of ``(target, sensor)`` for ``robot`` (default: the deciding one)."""
        v = self.robot if robot is None else robot
        k = [s.name for s in self.env.scenario.robot_type(v).sensors].index(sensor)
        return self.names.index(target) * self.sensors + k

    def decode(self, slot: int, robot: int | None = None) -> tuple[str, str] | None:
        """``(target, sensor)`` of ``slot`` for ``robot``; ``None`` for ``keep``."""
        if slot == self.keep:
            return None
        v = self.robot if robot is None else robot
        u, k = divmod(int(slot), self.sensors)
        return self.names[u], self.env.scenario.robot_type(v).sensors[k].name

    def apply(self, slot: Any, robot: int | None = None, *, check: bool = True) -> bool:
        """Give ``robot`` (default: the deciding one, then dequeued) the edge of ``slot``.

        Returns:
            Whether the edge changed.

        Raises:
            ScenarioError: ``slot`` is not a whole number in range, or (with
                ``check``) it is masked; the message names the slot, its edge
                and the robot.
        """
        deciding = robot is None
        v = self.robot if robot is None else int(robot)
        index = as_slot(slot)
        if index is None:
            raise ScenarioError("action", f"expected a whole number, got {slot!r}")
        slot = index
        if not 0 <= slot < self.num_slots:
            raise ScenarioError("action", f"must be in [0, {self.num_slots}), got {slot}")
        if check and not self.mask(v)[slot]:
            target, sensor = self.decode(slot, v) or ("keep", "")
            raise ScenarioError(
                "action",
                f"slot {slot} ({self.names[v]} -> {target} with {sensor}) is masked: not an edge "
                "of the current monitoring multi-graph, or it would leave the graph illegal",
            )
        if deciding:
            self.pending.popleft()
            self.decisions += 1
        edge = self.decode(slot, v)
        if edge is None or self.env.assignment[self.names[v]] == edge:
            return False
        self.env.set_target(self.names[v], edge[0], edge[1])
        self.switches += 1
        return True

    # ------------------------------------------------------------- observation
    def observation(self, robot: int | None = None) -> npt.NDArray[np.float32]:
        """The features of ``robot`` (default: the deciding one), flat float32."""
        v = self.robot if robot is None else robot
        interval = next((periodic for u, periodic in self.pending if u == v), False)
        rows = np.zeros((self.num_slots, len(SLOT_FEATURES)))
        legal = self.mask(v)
        rows[:, _F["legal"]] = legal
        state = self.env.state()[:-1].reshape(self.n, -1)
        xy, cos_h, sin_h = state[:, :2], state[v, 2], state[v, 3]
        rel = xy - xy[v]
        distance = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.arctan2(rel[:, 1], rel[:, 0]) - math.atan2(sin_h, cos_h)
        g, base = self.current, self.base
        assignment = {a: e for a, e in self.env.assignment.items() if e is not None}
        graph = evaluate_control_graph(g, assignment, self.env.leader)
        leader = self.names.index(self.env.leader)
        unit = 1.0 / g.scale
        current = self.env.assignment[self.names[v]]
        positions = self.env.formation_positions
        lo, hi = np.searchsorted(base.source, [v, v + 1])
        for e in range(int(lo), int(hi)):
            u, k = int(base.target[e]), int(base.sensor[e])
            row = rows[u * self.sensors + k]
            row[_F["edge"]] = 1.0
            row[_F["table"]] = float(self.table.entry(v, u, k))
            now = g.find_edge(v, u, k)
            if now is not None:
                w = float(g.edge_weight(now))
                row[_F["weight"]] = w
                cost = graph.path_cost[u]
                row[_F["path_cost"]] = w + (float(cost) * unit if cost is not None else 1e3)
                hops = graph.hops[u]
                row[_F["hops"]] = (hops if hops is not None else self.n) + 1
        for u in range(self.n):
            if u == v:
                continue
            want = positions[u] - positions[v]
            angle = math.atan2(want[1], want[0])
            for k in range(self.sensors):
                row = rows[u * self.sensors + k]
                row[_F["distance_m"]] = distance[u]
                row[_F["bearing_sin"]] = math.sin(bearing[u])
                row[_F["bearing_cos"]] = math.cos(bearing[u])
                row[_F["desired_separation_m"]] = math.hypot(want[0], want[1])
                row[_F["desired_bearing_sin"]] = math.sin(angle)
                row[_F["desired_bearing_cos"]] = math.cos(angle)
                row[_F["reachable"]] = self._reachable(v, k, distance[u], bearing[u])
                row[_F["is_leader"]] = float(u == leader)
        if current is not None:
            slot = self.slot(current[0], current[1], v)
            rows[slot, _F["current"]] = 1.0
            rows[self.keep] = rows[slot]
            rows[self.keep, _F["legal"]] = 1.0
        info = self.infos[self.names[v]]
        own = np.array(
            [
                info["frames_lost"] / max(self.env.options.big_loss, 1),
                info["big_losses"] / 10.0,
                float(info["team"]["progress"]),
                float(interval),
            ]
        )
        return np.concatenate([rows.ravel(), own]).astype(np.float32)

    def _reachable(self, v: int, k: int, distance: float, bearing: float) -> float:
        limits = self._limits[v][k]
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

    # ----------------------------------------------------------------- metrics
    def metrics(self) -> dict[str, float]:
        """The episode's metrics (keys of :data:`~formation_env.baselines.METRIC_KEYS`)."""

        class _Stats:
            switches = self.switches
            cycle_steps = 0
            disagreements = 0

        return self.recorder.metrics(_Stats())

    def per_robot(self) -> dict[str, dict[str, float]]:
        """Per-robot measures of the episode, as ``EpisodeResult.per_robot``."""
        return self.recorder.per_robot()


def _big_loss_now(frames_lost: int, big: int) -> bool:
    """Whether a loss run of ``frames_lost`` frames completes a big loss now.

    At ``big + 1`` frames, and at every ``big + 1`` frames more while it goes on.
    """
    return frames_lost > big and (frames_lost - big - 1) % (big + 1) == 0


def as_slot(action: Any) -> int | None:
    """``action`` as a slot index, or ``None`` when it is not one.

    A whole number, or a NumPy integer array of one element (what a
    single-observation ``predict`` returns).
    """
    if isinstance(action, np.ndarray) and action.size == 1 and action.dtype.kind in "iu":
        return int(action.reshape(()))
    if isinstance(action, bool) or not isinstance(action, int | np.integer):
        return None
    return int(action)


_Limits = tuple[float, float, float, float, float, float]


def _sensor_limits(scenario: Any, n: int, sensors: int) -> list[list[_Limits | None]]:
    """Per robot and sensor position: pan, view (rad) and range (m) limits, ``None`` if absent."""
    per_robot = [len(scenario.robot_type(i).sensors) for i in range(n)]
    table: list[list[_Limits | None]] = [[None] * sensors for _ in range(n)]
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


def choose(name: str, process: Reassignment, rng: np.random.Generator) -> int:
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
        obs = process.observation().reshape(-1)[: process.num_slots * len(SLOT_FEATURES)]
        rows = obs.reshape(process.num_slots, len(SLOT_FEATURES))
        legal = np.flatnonzero(mask[: process.keep])
        if legal.size == 0:
            return process.keep
        reach = rows[legal, _F["reachable"]] > 0.5
        pool = legal[reach] if reach.any() else legal
        return int(pool[np.argmin(rows[pool, _F["distance_m"]])])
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
