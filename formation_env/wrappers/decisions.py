"""One team's decision state in learned target reassignment: queue, table, masks, slots.

:class:`DecisionPoints` holds what a team's decisions need between two env
steps (the queue of pending decisions, the impossible-monitoring table and the
monitoring multi-graph it leaves) and answers the questions every front end
asks at a decision point: which slots are legal (:meth:`~DecisionPoints.mask`),
what a slot means (:meth:`~DecisionPoints.decode`), the deciding robot's
features (:meth:`~DecisionPoints.observation`), and applies a choice
(:meth:`~DecisionPoints.apply`). It is the base of the one-team process
(:class:`~formation_env.wrappers.reassignment.Reassignment`) and of each team
of the batched one (:class:`~formation_env.wrappers.batch_reassignment.BatchReassignment`),
so both decide with the same code. Slots and features are described in
:mod:`~formation_env.wrappers.reassignment`.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.envs.options import team_markers
from formation_env.errors import ResetNeededError, ScenarioError
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.graphs.switching import ImpossibleMonitoringTable, Update
from formation_env.wrappers.features import ROBOT_FEATURES, SLOT_FEATURES, observe, sensor_limits

__all__ = ["DecisionPoints", "LossHistory", "as_slot", "big_loss_now"]


class LossHistory:
    """What each robot has seen of each target this episode, kept at decision time only.

    The impossible-monitoring table forgets which losses were whose once an
    edge is out; these counts do not, and they cost nothing between
    decisions: a big loss is recorded where the process records it in the
    table, and a target's time followed when a robot leaves it.

    Attributes:
        losses: ``(N, N)``: big losses of robot ``v`` on its edges to ``u``.
        last_loss: ``(N, N)``: env step of the last of them (-1: none).
        followed: ``(N, N)``: env steps ``v`` followed ``u`` before its
            current edge (the current run is ``steps - since[v]`` more).
        since: ``(N,)``: env step at which each robot took its current edge.
    """

    def __init__(self, n: int) -> None:
        self.losses = np.zeros((n, n), dtype=np.int64)
        self.last_loss = np.full((n, n), -1, dtype=np.int64)
        self.followed = np.zeros((n, n), dtype=np.int64)
        self.since = np.zeros(n, dtype=np.int64)

    def leave(self, v: int, u: int, step: int) -> None:
        """Robot ``v`` stops following ``u`` at env step ``step``."""
        self.followed[v, u] += step - self.since[v]
        self.since[v] = step


class DecisionPoints:
    """One team's pending decisions and impossible-monitoring table (see the module docstring).

    Subclasses call :meth:`_set_up` once their :attr:`env` is set, then
    :meth:`_new_episode` at each episode's start, and put ``(robot id,
    periodic)`` pairs on :attr:`pending` (with :meth:`_record_loss` for a
    big loss). ``env`` is the team's one-team API
    (:class:`~formation_env.core.team.TeamControls`) with ``scenario`` and
    ``state()``; ``infos`` is the last env step's per-agent infos (at least
    ``frames_lost``, ``big_losses`` and ``team["progress"]``, what the
    features read).
    """

    env: Any
    infos: dict[str, dict[str, Any]]
    steps: Any  # env steps so far: an int here, a read-only property of a batched team
    table: ImpossibleMonitoringTable
    current: MonitoringMultigraph

    def _set_up(self, update: Update) -> None:
        """Read the slots' layout from :attr:`env`; ``update`` is the table's entry rule."""
        self._update = update
        self.base: MonitoringMultigraph = self.env.monitoring_multigraph
        self.names: tuple[str, ...] = tuple(self.env.possible_agents)
        self.n = len(self.names)
        scenario = self.env.scenario
        self.sensors = max(len(scenario.robot_type(i).sensors) for i in range(self.n))
        self.num_slots = self.n * self.sensors + 1
        self.keep = self.num_slots - 1
        self.observation_size = self.num_slots * len(SLOT_FEATURES) + len(ROBOT_FEATURES)
        self._limits = sensor_limits(scenario, self.n, self.sensors)
        colours = team_markers(scenario)
        self.colour_ids: npt.NDArray[np.intp] = np.array(
            [sorted(set(colours)).index(c) for c in colours], dtype=np.intp
        )
        """Each robot's marker colour as an index (robots wearing one colour share it)."""
        self._pending: deque[tuple[int, bool]] | None = None  # None until the first reset

    def _new_episode(self) -> None:
        """A fresh table, an empty queue and zero counts (an episode's start)."""
        self.table = ImpossibleMonitoringTable(update=self._update)
        self.current = self.base
        self._pending = deque()
        self.decisions = 0
        self.switches = 0
        self.history = LossHistory(self.n)

    @property
    def pending(self) -> deque[tuple[int, bool]]:
        """Decisions due, oldest first: ``(robot id, whether it is a periodic one)``.

        Raises:
            ResetNeededError: Before the first reset (everything that reads
                the episode goes through here).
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

    def _record_loss(self, v: int, target: str, sensor: str) -> None:
        """Add a big loss of ``v``'s edge to ``target`` with ``sensor`` to the table."""
        u = self.names.index(target)
        k = [s.name for s in self.env.scenario.robot_type(v).sensors].index(sensor)
        self.table = self.table.record_loss(v, u, k)
        self.current = self.table.apply(self.base)
        self.history.losses[v, u] += 1
        self.history.last_loss[v, u] = self.steps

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
        old = self.env.assignment[self.names[v]]
        if edge is None or old == edge:
            return False
        if old is not None:
            self.history.leave(v, self.names.index(old[0]), self.steps)
        self.env.set_target(self.names[v], edge[0], edge[1])
        self.switches += 1
        return True

    # ------------------------------------------------------------- observation
    def observation(self, robot: int | None = None) -> npt.NDArray[np.float32]:
        """The features of ``robot`` (default: the deciding one): :func:`.features.observe`."""
        self._require_episode()
        return observe(self, robot)


def big_loss_now(frames_lost: int, big: int) -> bool:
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
