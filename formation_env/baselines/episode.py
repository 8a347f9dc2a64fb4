"""Run one episode with a policy and score it with the thesis's measures (Section 5.2).

:func:`run_episode` runs a policy through one episode and returns
:class:`EpisodeResult`; :func:`write_video` saves its frames. The measures
(:class:`EpisodeRecorder`, :data:`METRIC_KEYS`, :data:`LEADER_KEYS`) are
:mod:`formation_env.baselines.episode_metrics`'s, which this module re-exports.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from formation_env.baselines.episode_metrics import LEADER_KEYS, METRIC_KEYS, EpisodeRecorder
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


class Policy(Protocol):
    """What :func:`run_episode` needs of a policy."""

    def reset(self) -> None:
        """Forget the last episode (called after ``env.reset``)."""

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Actions of every agent for the observations of this step."""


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
    every: int = 1,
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
        every: Keep one frame in ``every`` steps (and the last), for a shorter video.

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
        frames.append(_frame(env, policy))
    terminated = False
    while env.agents:
        actions = policy.act(observations)
        speed = float(getattr(env, "leader_speed", 1.0))  # what the leader drives at this step
        observations, _, terminations, _, infos = env.step(actions)
        recorder.record(infos, speed)
        terminated = terminated or any(terminations.values())
        if video is not None and (recorder.steps % every == 0 or not env.agents):
            frames.append(_frame(env, policy))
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


def _frame(env: Any, policy: Policy) -> np.ndarray:
    """``env``'s frame, showing who waits for a switch when ``policy`` runs the protocol."""
    protocol = getattr(policy, "protocol", None)
    if protocol is not None and hasattr(env, "annotate"):
        waiting = [name for name, robot in protocol.robots.items() if robot.waiting]
        env.annotate(waiting, protocol.stats.switches)
    frame: np.ndarray = env.render()
    return frame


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
            _write_gif(partial, frames, fps)
        else:
            with imageio.get_writer(partial, fps=fps, macro_block_size=16) as writer:
                for frame in frames:
                    writer.append_data(frame)


def _write_gif(path: Path, frames: Sequence[np.ndarray], fps: int) -> None:
    """A looping GIF with one palette for every frame, taken from a sample of them.

    The frames are flat drawings of few colours, so one shared 128-colour
    palette without dithering keeps them sharp, the file small and the
    writing fast (several times faster than a palette per frame).
    """
    from PIL import Image

    if not frames:
        raise ScenarioError("video", "no frames to write")
    sample = np.concatenate(list(frames[:: max(1, len(frames) // 6)]), axis=0)
    palette = Image.fromarray(sample).quantize(
        colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )
    images = [
        Image.fromarray(np.asarray(f)).quantize(palette=palette, dither=Image.Dither.NONE)
        for f in frames
    ]
    duration = round(1000.0 / fps)
    images[0].save(
        path, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
    )
