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
from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.controller import FormationController
from formation_env.baselines.episode import EpisodeRecorder
from formation_env.baselines.messages import ProtocolStats
from formation_env.errors import ResetNeededError, ScenarioError
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.graphs.switching import (
    ImpossibleMonitoringTable,
    additive_update,
)
from formation_env.world.noise import noise_model
from formation_env.wrappers.choosers import CHOOSERS, choose
from formation_env.wrappers.features import ROBOT_FEATURES, SLOT_FEATURES, observe, sensor_limits

__all__ = ["CHOOSERS", "ROBOT_FEATURES", "SLOT_FEATURES", "Reassignment", "as_slot", "choose"]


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
        self.on_step: Callable[[], None] | None = None
        """Called after every env step (e.g. to grab a rendered frame); ``None``: nothing."""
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
        self._limits = sensor_limits(scenario_, self.n, self.sensors)
        self.done = True
        self._pending: deque[tuple[int, bool]] | None = None  # None until the first reset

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
        self._pending = deque()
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
    def pending(self) -> deque[tuple[int, bool]]:
        """Decisions due, oldest first: ``(robot id, whether a big loss caused it)``.

        Raises:
            ResetNeededError: Before the first :meth:`reset` (everything that
                reads the episode goes through here).
        """
        self._require_episode()
        assert self._pending is not None
        return self._pending

    def _require_episode(self) -> None:
        if self._pending is None:
            raise ResetNeededError("reset", "no episode yet; call reset() first")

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
            if self.on_step is not None:
                self.on_step()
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
        self._require_episode()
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
        """The features of ``robot`` (default: the deciding one): :func:`.features.observe`."""
        self._require_episode()
        return observe(self, robot)

    # ----------------------------------------------------------------- metrics
    def metrics(self) -> dict[str, float]:
        """The episode's metrics (keys of :data:`~formation_env.baselines.METRIC_KEYS`)."""
        self._require_episode()
        return self.recorder.metrics(ProtocolStats(switches=self.switches))

    def per_robot(self) -> dict[str, dict[str, float]]:
        """Per-robot measures of the episode, as ``EpisodeResult.per_robot``."""
        self._require_episode()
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
