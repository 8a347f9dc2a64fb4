"""Failure diagnosis (thesis Chapter 6): which monitoring edges a loss's cause rules out.

The ``dynamic-diagnose`` variant of the switching protocol is ``dynamic``
plus this: when a robot declares a big loss over ``(robot, target, sensor)``
and its own knowledge shows a cause, its loss report names every edge the
cause rules out, and every robot that records the loss sets those entries of
its impossible-monitoring table to 1 (the most the table allows: the edge is
removed), on top of the usual update of the lost edge. Two causes:

* **Stuck pan.** The robot compares, every step, the pan it commanded with
  the pan it measures: from last step's measured pan ``p`` and pan-rate
  command ``r`` (a fraction of the head's largest rate ``w``, rad/s) it
  expects ``clip(p + r w dt, pan_min, pan_max)``. A step is *informative*
  when that expected change exceeds :data:`PAN_TOLERANCE`, and a
  *disagreement* when it is informative and the measured pan is further than
  :data:`PAN_TOLERANCE` from the expected one; an informative agreement
  resets the count. With at least :data:`STUCK_STEPS` disagreements in a row
  at the loss, the head is stuck at its measured pan and
  :func:`outside_stuck_view` rules out every edge of that sensor whose
  target's bearing in the formation lies outside the field of view there.
* **Colour.** A loss the stuck pan explains says nothing of colour and is
  not counted here. Otherwise a loss is *unseen* when the robot never detected its target
  since it took the edge (its last reading is empty: the env forgets it when
  a target is set). Per sensor and marker colour the robot keeps a *run* of
  losses: a seen loss of a colour-``c`` target with sensor ``k`` starts a new
  run, an unseen one extends it. When the run holds at least 2 losses on
  ``min(2, carriers)`` distinct targets (``carriers``: the colour-``c``
  targets of the robot's sensor-``k`` edges), :func:`colour_ruled_out` rules
  out every sensor-``k`` edge to a colour-``c`` target
  (:func:`colour_run_complete`).

Everything is computed from what the robot can know: the formation's places
(the scenario), its sensor tables (the multi-graph), its own pan commands and
readings; never from the world's truth.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_env.baselines.messages import LostEdge
from formation_env.envs import layout
from formation_env.envs.options import team_markers
from formation_env.graphs.multigraph import MonitoringMultigraph
from formation_env.graphs.switching import ImpossibleMonitoringTable

__all__ = [
    "DIAGNOSE",
    "PAN_TOLERANCE",
    "STUCK_STEPS",
    "Diagnosis",
    "PanWatch",
    "colour_ruled_out",
    "colour_run_complete",
    "outside_stuck_view",
    "rule_out",
]

FloatArray = NDArray[np.float64]

DIAGNOSE = "dynamic-diagnose"
"""The protocol variant that diagnoses its losses."""

PAN_TOLERANCE = math.radians(1.0)
"""Pan difference that counts, rad (1 degree; float32 readings are far finer)."""
STUCK_STEPS = 5
"""Disagreements in a row after which the head counts as stuck."""

_PAN = layout.obs_index("pan")
_PAN_MIN = layout.obs_index("pan_min")
_PAN_MAX = layout.obs_index("pan_max")
_FOV_MIN = layout.obs_index("fov_min")
_FOV_MAX = layout.obs_index("fov_max")
_LAST_SEPARATION = layout.obs_index("last_separation")


def _edges_of(multigraph: MonitoringMultigraph, robot: int, sensor: int) -> list[int]:
    """Targets of ``robot``'s edges with ``sensor``, ascending."""
    mask = (multigraph.source == robot) & (multigraph.sensor == sensor)
    return [int(u) for u in multigraph.target[mask].tolist()]


def outside_stuck_view(
    multigraph: MonitoringMultigraph,
    robot: int,
    sensor: int,
    pan: float,
    fov: tuple[float, float],
) -> tuple[LostEdge, ...]:
    """Edges of ``robot``'s ``sensor`` to targets outside the view of a head stuck at ``pan``.

    The bearing of target ``u`` is that of its place from the robot's in the
    formation (x ahead), the one the robot holds when in formation; it is in
    view when ``wrap(bearing - pan)`` lies in ``[fov[0], fov[1]]``.

    Args:
        multigraph: The team's monitoring multi-graph (places and edges).
        robot: Id of the robot.
        sensor: Position of the stuck sensor in its robot type.
        pan: Measured pan of the stuck head from the heading, rad.
        fov: Field of view from the sensor axis, ``(lowest, highest)`` rad.

    Returns:
        The ruled-out edges, by target id.
    """
    points = multigraph.geometry.positions
    x, y = points[robot]
    ruled = []
    for u in _edges_of(multigraph, robot, sensor):
        bearing = math.atan2(points[u][1] - y, points[u][0] - x)
        off = math.pi - (math.pi - (bearing - pan)) % (2 * math.pi)  # wrap to (-pi, pi]
        if not fov[0] <= off <= fov[1]:
            ruled.append(LostEdge(robot, u, sensor))
    return tuple(ruled)


def colour_ruled_out(
    multigraph: MonitoringMultigraph, robot: int, sensor: int, colour: str, markers: Sequence[str]
) -> tuple[LostEdge, ...]:
    """Edges of ``robot``'s ``sensor`` to a target whose marker is ``colour``, by target id."""
    return tuple(
        LostEdge(robot, u, sensor)
        for u in _edges_of(multigraph, robot, sensor)
        if markers[u] == colour
    )


def colour_run_complete(run: Sequence[int], carriers: int) -> bool:
    """Whether a run of unseen losses (their target ids) rules a colour out.

    At least 2 losses, on at least ``min(2, carriers)`` distinct targets.

    Example:
        >>> colour_run_complete([3], 1), colour_run_complete([3, 3], 1)
        (False, True)
        >>> colour_run_complete([3, 3], 2), colour_run_complete([3, 5], 2)
        (False, True)
    """
    return len(run) >= 2 and len(set(run)) >= min(2, carriers)


def rule_out(
    table: ImpossibleMonitoringTable, edges: Iterable[LostEdge]
) -> ImpossibleMonitoringTable:
    """``table`` with the entry of every edge of ``edges`` set to 1 (the edge removed)."""
    entries = dict(table.entries)
    for edge in edges:
        entries[(edge.robot, edge.target, edge.sensor)] = Fraction(1)
    return ImpossibleMonitoringTable(entries, table.update, table.weight_map)


class PanWatch:
    """Commanded against measured pans of ``B`` teams of ``N`` robots, step by step.

    Call :meth:`observe` with every step's observations, then :meth:`command`
    with the actions chosen from them.

    Args:
        max_pan_rate: ``(N,)`` largest pan rate of each robot's head, rad/s.
        dt: Step length, s.
        teams: ``B``.

    Attributes:
        stuck_steps: ``(B, N)`` disagreements in a row (see the module docstring).
        observation: ``(B, N, F)`` the last observations.
    """

    def __init__(self, max_pan_rate: FloatArray, dt: float, teams: int = 1) -> None:
        n = len(max_pan_rate)
        self._step = np.asarray(max_pan_rate, dtype=np.float64) * dt
        self.stuck_steps = np.zeros((teams, n), dtype=np.int64)
        self.observation = np.zeros((teams, n, layout.OBSERVATION_SIZE), dtype=np.float32)
        self._expected = np.full((teams, n), np.nan)
        self._moved = np.zeros((teams, n), dtype=np.bool_)

    def reset(self, teams: Sequence[int] | None = None) -> None:
        """Forget the history of ``teams`` (default all)."""
        rows = slice(None) if teams is None else list(teams)
        self.stuck_steps[rows] = 0
        self._expected[rows] = np.nan
        self._moved[rows] = False

    def observe(self, observations: NDArray[np.float32]) -> None:
        """Compare the measured pans of ``(B, N, F)`` observations with the expected ones."""
        self.observation = observations
        pan = observations[..., _PAN].astype(np.float64)
        informative = self._moved & ~np.isnan(self._expected)
        disagree = informative & (np.abs(pan - self._expected) > PAN_TOLERANCE)
        self.stuck_steps[disagree] += 1
        self.stuck_steps[informative & ~disagree] = 0

    def command(self, rates: NDArray[np.floating]) -> None:
        """The ``(B, N)`` pan-rate commands (fractions of the largest rate) just chosen."""
        obs = self.observation
        pan = obs[..., _PAN].astype(np.float64)
        low = obs[..., _PAN_MIN].astype(np.float64)
        high = obs[..., _PAN_MAX].astype(np.float64)
        expected = np.clip(pan + np.asarray(rates, dtype=np.float64) * self._step, low, high)
        self._moved = np.abs(expected - pan) > PAN_TOLERANCE
        self._expected = expected


class Diagnosis:
    """One team's diagnosis of its robots' losses (each robot uses only its own row).

    Args:
        multigraph: The team's monitoring multi-graph.
        markers: Marker colour of each robot, in id order.
        watch: The pan watch holding this team's row.
        row: The team's row in ``watch``.
    """

    def __init__(
        self, multigraph: MonitoringMultigraph, markers: Sequence[str], watch: PanWatch, row: int
    ) -> None:
        self.multigraph = multigraph
        self.markers = tuple(markers)
        self.watch = watch
        self.row = row
        self.own_watch = False
        self._runs: dict[tuple[int, int, str], list[int]] = {}

    @classmethod
    def of(cls, env: Any, pan_watch: tuple[PanWatch, int] | None = None) -> Diagnosis:
        """The diagnosis of ``env``'s team (a ``formation_v0`` env or a team view).

        Args:
            env: The team.
            pan_watch: A pan watch of several teams fed by the caller and the
                team's row in it; ``None``: its own, fed by :meth:`observe`
                and :meth:`commanded`.
        """
        own = pan_watch is None
        if pan_watch is None:
            rates = np.array([d.max_pan_rate for d in env.options.dynamics])
            pan_watch = (PanWatch(rates, env.options.dt), 0)
        multigraph = env.monitoring_multigraph
        diagnosis = cls(multigraph, team_markers(multigraph.scenario), *pan_watch)
        diagnosis.own_watch = own
        return diagnosis

    def reset(self) -> None:
        """Forget every robot's runs of losses (and the pans of its own watch)."""
        self._runs = {}
        if self.own_watch:
            self.watch.reset()

    def observe(self, rows: Sequence[NDArray[np.float32] | None]) -> None:
        """Its own watch: this step's observation of each robot (``None``: zeros)."""
        if self.own_watch:
            blank = np.zeros(layout.OBSERVATION_SIZE, np.float32)
            self.watch.observe(np.stack([blank if r is None else r for r in rows])[None])

    def commanded(self, names: Sequence[str], actions: Mapping[str, NDArray[Any]]) -> None:
        """Its own watch: the actions chosen from the observations (a missing one: no pan)."""
        if self.own_watch:
            rates = [float(actions[n][2]) if n in actions else 0.0 for n in names]
            self.watch.command(np.array([rates]))

    def diagnose(self, edge: LostEdge) -> tuple[LostEdge, ...]:
        """The edges ``edge.robot``'s loss of ``edge`` rules out, by target (empty: no cause)."""
        v, u, k = edge
        obs = self.watch.observation[self.row, v]
        if self.watch.stuck_steps[self.row, v] >= STUCK_STEPS:
            # the pan explains the loss: it says nothing of the target's colour
            fov = (float(obs[_FOV_MIN]), float(obs[_FOV_MAX]))
            return outside_stuck_view(self.multigraph, v, k, float(obs[_PAN]), fov)
        colour = self.markers[u]
        key = (v, k, colour)
        if obs[_LAST_SEPARATION] > 0:  # seen since the edge was taken: a new run
            self._runs[key] = [u]
        else:
            self._runs.setdefault(key, []).append(u)
        carriers = colour_ruled_out(self.multigraph, v, k, colour, self.markers)
        return carriers if colour_run_complete(self._runs[key], len(carriers)) else ()
