"""Run one episode with a policy and score it with the thesis's measures (Section 5.2).

:class:`EpisodeRecorder` accumulates, step by step, what the evaluation
reports; :func:`run_episode` runs a policy through one episode and returns
:class:`EpisodeResult`. Metric keys (shared with the evaluation and the
comparison of learned policies, see :data:`METRIC_KEYS`):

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
edge); the thesis measured them for one robot (Shayke), which
``per_robot`` in :class:`EpisodeResult` gives. ``per_robot`` also measures
each robot against the *leader*, whoever it follows, as Section 5.2 measured
Shayke against Gavri (keys :data:`LEADER_KEYS`): ``leader_distance_error_mm``
(``|separation to the leader - ideal|``), ``leader_angle_error_deg`` (bearing
of the leader in the leader's frame against the ideal), ``leader_position_error_mm``
(distance from the ideal place relative to the leader) and ``leader_offset_x_mm`` /
``leader_offset_y_mm`` (the mean place relative to the leader, x ahead, y left:
the points of the average-formation figures 5.6 and 5.10).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from formation_env.errors import ScenarioError
from formation_env.files import new_file
from formation_env.jsonable import json_ready

__all__ = [
    "LEADER_KEYS",
    "METRIC_KEYS",
    "EpisodeRecorder",
    "EpisodeResult",
    "Policy",
    "run_episode",
    "write_video",
]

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


class Policy(Protocol):
    """What :func:`run_episode` needs of a policy."""

    def reset(self) -> None:
        """Forget the last episode (called after ``env.reset``)."""

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Actions of every agent for the observations of this step."""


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


@dataclass(frozen=True)
class EpisodeResult:
    """One episode's outcome.

    Attributes:
        metrics: The metrics of :data:`METRIC_KEYS`.
        per_robot: Per follower, its own errors, formation percentages and losses.
        finished: Whether the leader finished the course (else truncated).
        steps: Steps taken.
        seed: The seed of ``env.reset``.
        events: What the switching protocol recorded (empty without one).
        final_assignment: Each robot's ``(target, sensor)`` at the end (``None``: leader).
        leader: The leader at the end.
        scenario: Name of the scenario run.
        course: Name of the course driven.
    """

    metrics: dict[str, float]
    per_robot: dict[str, dict[str, float]]
    finished: bool
    steps: int
    seed: int | None
    events: tuple[Any, ...] = ()
    final_assignment: dict[str, tuple[str, str] | None] = field(default_factory=dict)
    leader: str = ""
    scenario: str = ""
    course: str = ""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN metrics become ``None``)."""
        result: dict[str, Any] = json_ready(
            {
                "scenario": self.scenario,
                "course": self.course,
                "seed": self.seed,
                "steps": self.steps,
                "finished": self.finished,
                "leader": self.leader,
                "metrics": self.metrics,
                "per_robot": self.per_robot,
                "final_assignment": self.final_assignment,
                "switch_events": self.events,
            }
        )
        return result


def run_episode(
    env: Any,
    policy: Policy,
    seed: int | None = None,
    video: str | Path | None = None,
    fps: int | None = None,
) -> EpisodeResult:
    """Run ``policy`` in ``env`` for one episode and score it.

    Args:
        env: A ``formation_v0`` parallel env.
        policy: Anything with ``reset()`` and ``act(observations)``, such as
            :func:`formation_env.baselines.make_policy`'s result.
        seed: Seed of ``env.reset``.
        video: Write the episode as a video here (``.mp4``, ``.gif``; needs the
            ``viz`` extra and an env made with ``render_mode="rgb_array"``).
        fps: Frames per second of the video (default: the env's ``render_fps``).

    Raises:
        ScenarioError: ``video`` is given but the env does not render frames
            (field ``video``).
    """
    if video is not None and getattr(env, "render_mode", None) != "rgb_array":
        raise ScenarioError("video", "needs an env made with render_mode='rgb_array'")
    observations, infos = env.reset(seed=seed)
    policy.reset()
    formation = {
        name: (float(x), float(y))
        for name, (x, y) in zip(env.possible_agents, env.formation_positions, strict=True)
    }
    recorder = EpisodeRecorder(env.options.dt, formation)
    frames: list[np.ndarray] = []
    if video is not None:
        frames.append(env.render())
    terminated = False
    while env.agents:
        actions = policy.act(observations)
        speed = float(getattr(env, "leader_speed", 1.0))  # what the leader drives at this step
        observations, _, terminations, _, infos = env.step(actions)
        recorder.record(infos, speed)
        terminated = terminated or any(terminations.values())
        if video is not None:
            frames.append(env.render())
    stats = getattr(policy, "stats", None)
    if video is not None:
        write_video(video, frames, fps or env.metadata["render_fps"])
    return EpisodeResult(
        metrics=recorder.metrics(stats),
        per_robot=recorder.per_robot(),
        finished=terminated,
        steps=recorder.steps,
        seed=seed,
        events=tuple(getattr(stats, "events", ())),
        final_assignment=dict(env.assignment),
        leader=env.leader,
        scenario=env.scenario.name,
        course=env.options.course.name,
    )


def write_video(path: str | Path, frames: Sequence[np.ndarray], fps: int) -> None:
    """Write ``frames`` (RGB arrays) as a ``.mp4`` or ``.gif`` at ``fps`` frames per second.

    The file is written under a temporary name and renamed (nothing
    half-written); missing directories are created.

    Raises:
        ScenarioError: ``path`` cannot be written, or imageio is missing (field ``video``).
    """
    try:
        # Typed Any: imageio's stubs do not know its writers' methods.
        imageio: Any = importlib.import_module("imageio.v2")
    except ImportError as exc:  # pragma: no cover - the viz extra is installed in CI
        raise ScenarioError("video", "needs imageio: pip install 'formation-env[viz]'") from exc
    with new_file(path, "video") as partial:
        if partial.suffix.lower() == ".gif":
            imageio.mimsave(partial, list(frames), duration=1000.0 / fps, loop=0)
        else:
            with imageio.get_writer(partial, fps=fps, macro_block_size=16) as writer:
                for frame in frames:
                    writer.append_data(frame)
