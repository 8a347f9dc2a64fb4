"""The thesis's measures of an episode (Section 5.2), accumulated step by step.

:class:`EpisodeRecorder` accumulates, from the env's ``infos`` of each step,
what the evaluation reports. The measures are their own concept, apart from
running a policy through an episode (:mod:`formation_env.baselines.episode`,
which re-exports :class:`EpisodeRecorder`, :data:`METRIC_KEYS` and
:data:`LEADER_KEYS`): the batched runner, the reassignment wrappers and the
learned policies' episodes score with the same recorder. Metric keys (shared
with the evaluation and the comparison of learned policies, see
:data:`METRIC_KEYS`):

=========================  =====  ====================================================
key                        unit   meaning
=========================  =====  ====================================================
``position_error_mm``      mm     mean over follower-steps of the distance from where
                                  the current edge puts the follower
``distance_error_mm``      mm     mean over follower-steps of ``|separation - desired|``
``angle_error_deg``        deg    mean over follower-steps of ``|bearing - desired|``
``course_time_s``          s      time until the leader finished the course (the
                                  episode length when it did not: see ``finished``)
``connected_pct``          %      steps in which the team was connected: a legal
                                  graph and no follower past the big-loss threshold
``formation_pct_distance`` %      follower-steps within the distance tolerance
``formation_pct_angle``    %      follower-steps within the angle tolerance
``formation_pct_both``     %      follower-steps within both
``switches``               count  completed control-graph recomputations
``little_losses``          count  runs of lost frames longer than the little-loss threshold
``big_losses``             count  runs longer than the big-loss threshold
``cycle_steps``            steps  steps in which the robots' edges held a cycle
``disagreements``          count  switches after which robots held different graphs
``leader_slowdown``        1      mean over steps of ``1 - env.leader_speed``: the
                                  fraction of course speed given up (formation aids)
``hidden_target_steps``    count  follower-steps whose target was within the sensor's
                                  range and field of view but hidden by a robot's
                                  body or an obstacle
``collisions``             count  contacts begun between two robots or a robot and an
                                  obstacle or wall (a contact held over steps counts
                                  once; see :mod:`formation_env.core.events`)
=========================  =====  ====================================================

Errors and the formation percentages are over followers (the leader has no
edge); the thesis measured them for one robot (Shayke), which ``per_robot``
in :class:`~formation_env.baselines.episode.EpisodeResult` gives.
``per_robot`` also measures each robot against the *leader*, whoever it
follows, as Section 5.2 measured Shayke against Gavri (keys
:data:`LEADER_KEYS`): ``leader_distance_error_mm``
(``|separation to the leader - ideal|``), ``leader_angle_error_deg`` (bearing
of the leader in the leader's frame against the ideal), ``leader_position_error_mm``
(distance from the ideal place relative to the leader) and ``leader_offset_x_mm`` /
``leader_offset_y_mm`` (the mean place relative to the leader, x ahead, y left:
the points of the average-formation figures 5.6 and 5.10).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["LEADER_KEYS", "METRIC_KEYS", "EpisodeRecorder"]

METRIC_KEYS: tuple[str, ...] = (
    "position_error_mm",
    "distance_error_mm",
    "angle_error_deg",
    "course_time_s",
    "connected_pct",
    "formation_pct_distance",
    "formation_pct_angle",
    "formation_pct_both",
    "switches",
    "little_losses",
    "big_losses",
    "cycle_steps",
    "disagreements",
    "leader_slowdown",
    "hidden_target_steps",
    "collisions",
)
"""The metric keys of every episode, in report order."""

LEADER_KEYS: tuple[str, ...] = (
    "leader_distance_error_mm",
    "leader_angle_error_deg",
    "leader_position_error_mm",
    "leader_offset_x_mm",
    "leader_offset_y_mm",
)
"""Per-robot measures against the leader (see the module docstring)."""


@dataclass
class _Sums:
    """Running sums of one robot's per-step measures while it follows."""

    steps: int = 0
    position: float = 0.0
    distance: float = 0.0
    angle: float = 0.0
    in_distance: int = 0
    in_angle: int = 0
    in_both: int = 0


@dataclass
class _LeaderSums:
    """Running sums of one robot's place relative to the leader while it is not the leader."""

    steps: int = 0
    distance: float = 0.0
    angle: float = 0.0
    position: float = 0.0
    x: float = 0.0
    y: float = 0.0


@dataclass
class EpisodeRecorder:
    """Accumulate an episode's metrics from the env's ``infos``, one step at a time.

    Args:
        dt: Seconds per step.
        formation: Per robot, its formation position ``(x, y)`` in m (as
            ``env.formation_positions``): the ideal places that the measures
            against the leader use; ``None`` skips those measures.

    Attributes:
        collisions: Contacts begun so far, as the last ``infos`` counted them
            (``infos[agent]["team"]["collisions"]``).
        slowdown: Sum over the steps of ``1 - leader_speed`` (see :meth:`record`).
    """

    dt: float
    formation: Mapping[str, tuple[float, float]] | None = None
    steps: int = 0
    connected_steps: int = 0
    collisions: int = 0
    slowdown: float = 0.0
    finished: bool = False
    _robots: dict[str, _Sums] = field(default_factory=dict)
    _leader: dict[str, _LeaderSums] = field(default_factory=dict)
    _last: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def record(self, infos: Mapping[str, Mapping[str, Any]], leader_speed: float = 1.0) -> None:
        """Add one step's ``infos`` (as ``env.step`` returned them) and ``env.leader_speed``."""
        if not infos:
            return
        self.steps += 1
        if leader_speed != 1.0:
            self.slowdown += 1.0 - leader_speed
        team = next(iter(infos.values()))["team"]
        self.connected_steps += bool(team["connected"])
        self.collisions = int(team.get("collisions", 0))
        if self.formation is not None and "leader" in team:
            self._record_leader(infos, team["leader"])
        for name, info in infos.items():
            sums = self._robots.setdefault(name, _Sums())
            if info["target"] is None:
                continue
            sums.steps += 1
            sums.position += info["position_error_m"]
            sums.distance += info["distance_error_m"]
            sums.angle += info["angle_error_deg"]
            sums.in_distance += bool(info["in_distance"])
            sums.in_angle += bool(info["in_angle"])
            sums.in_both += bool(info["in_distance"] and info["in_angle"])
        self._last = infos

    def _record_leader(self, infos: Mapping[str, Mapping[str, Any]], leader: str) -> None:
        """Add each robot's place relative to ``leader`` against its ideal place."""
        assert self.formation is not None
        lx, ly = self.formation[leader]
        for name, info in infos.items():
            if name == leader:
                continue
            x, y = info["leader_offset_m"]
            fx, fy = self.formation[name]
            ix, iy = fx - lx, fy - ly
            sums = self._leader.setdefault(name, _LeaderSums())
            sums.steps += 1
            sums.distance += abs(math.hypot(x, y) - math.hypot(ix, iy))
            turn = math.atan2(-y, -x) - math.atan2(-iy, -ix)
            sums.angle += abs(math.remainder(turn, math.tau))
            sums.position += math.hypot(x - ix, y - iy)
            sums.x += x
            sums.y += y

    def metrics(self, protocol_stats: Any = None) -> dict[str, float]:
        """The metrics so far, keys :data:`METRIC_KEYS`; switch counts from ``protocol_stats``.

        ``protocol_stats`` is a :class:`~formation_env.baselines.protocol.ProtocolStats`
        (or anything with ``switches``, ``cycle_steps`` and ``disagreements``);
        ``None`` counts no switches.
        """
        total = _Sums()
        for sums in self._robots.values():
            for name in vars(total):
                setattr(total, name, getattr(total, name) + getattr(sums, name))
        return {
            **_summary(total),
            "course_time_s": self.steps * self.dt,
            "connected_pct": _pct(self.connected_steps, self.steps),
            "switches": float(getattr(protocol_stats, "switches", 0)),
            "little_losses": float(sum(i["little_losses"] for i in self._last.values())),
            "big_losses": float(sum(i["big_losses"] for i in self._last.values())),
            "cycle_steps": float(getattr(protocol_stats, "cycle_steps", 0)),
            "disagreements": float(getattr(protocol_stats, "disagreements", 0)),
            "leader_slowdown": self.slowdown / self.steps if self.steps else math.nan,
            "hidden_target_steps": float(sum(_hidden(i) for i in self._last.values())),
            "collisions": float(self.collisions),
        }

    def per_robot(self) -> dict[str, dict[str, float]]:
        """Per follower: its error means, formation percentages, loss and hidden-target counts.

        With a ``formation``, also its :data:`LEADER_KEYS` over the steps it
        was not the leader.
        """
        out: dict[str, dict[str, float]] = {}
        for name, sums in self._robots.items():
            if sums.steps:
                out[name] = {
                    **_summary(sums),
                    "little_losses": float(self._last[name]["little_losses"]),
                    "big_losses": float(self._last[name]["big_losses"]),
                    "hidden_target_steps": float(_hidden(self._last[name])),
                }
        for name, lead in self._leader.items():
            if lead.steps and name in out:
                k = 1000.0 / lead.steps
                out[name].update(
                    leader_distance_error_mm=lead.distance * k,
                    leader_angle_error_deg=math.degrees(lead.angle / lead.steps),
                    leader_position_error_mm=lead.position * k,
                    leader_offset_x_mm=lead.x * k,
                    leader_offset_y_mm=lead.y * k,
                )
        return out


def _hidden(info: Mapping[str, Any]) -> int:
    """A robot's ``hidden_target_steps`` so far (0 in infos that do not count them)."""
    return int(info.get("hidden_target_steps", 0))


def _pct(part: int, whole: int) -> float:
    return 100.0 * part / whole if whole else math.nan


def _summary(s: _Sums) -> dict[str, float]:
    mean = (lambda x: x / s.steps) if s.steps else (lambda x: math.nan)
    return {
        "position_error_mm": 1000.0 * mean(s.position),
        "distance_error_mm": 1000.0 * mean(s.distance),
        "angle_error_deg": mean(s.angle),
        "formation_pct_distance": _pct(s.in_distance, s.steps),
        "formation_pct_angle": _pct(s.in_angle, s.steps),
        "formation_pct_both": _pct(s.in_both, s.steps),
    }
