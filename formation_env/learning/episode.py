"""One episode of a trained model, scored and recorded like a scripted one (``formation-env run``).

The model chooses the new target of each robot at the decision points of
the reassignment process it was trained with
(:class:`~formation_env.wrappers.reassignment.Reassignment`); the result is
an :class:`~formation_env.baselines.episode.EpisodeResult` with the same
metrics as :func:`~formation_env.baselines.run.run_scripted`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from formation_env.arguments import check_seed
from formation_env.baselines.episode import METRIC_KEYS, EpisodeResult, write_video
from formation_env.baselines.run import check_video
from formation_env.errors import ScenarioError
from formation_env.learning import load_policy, read_config
from formation_env.world.config import ChannelConfig, Fault

__all__ = ["run_learned"]


def run_learned(
    model: str | Path,
    scenario: str | None = None,
    course: str | None = None,
    *,
    faults: Sequence[Fault | str] = (),
    message_loss: float = 0.0,
    latency: int = 1,
    seed: int | None = 0,
    noise: str | None = None,
    big_loss: int | None = None,
    max_cycles: int = 1500,
    video: str | Path | None = None,
    render_camera: str | None = None,
    render_labels: str | None = None,
) -> EpisodeResult:
    """Run one episode of the trained ``model`` and score it.

    Args:
        model: A model directory written by :func:`~formation_env.learning.train`,
            or its ``model.zip``.
        scenario: The scenario (``None``: the model's); it must be the model's.
        course: Course name (``None``: the model's, else the scenario's).
        faults: Scheduled faults, as for :func:`~formation_env.baselines.run.run_scripted`.
        message_loss: Probability that one receiver misses one message.
        latency: Steps a message takes.
        seed: Seed of the episode (a whole number >= 0, or ``None``).
        noise: Detection-noise name (``None``: the one the model was trained with).
        big_loss: Lost frames that make a decision point (``None``: the model's
            training threshold, the first of several).
        max_cycles: Steps before the episode is truncated.
        video: Write a video of the episode here (``.mp4`` or ``.gif``).
        render_camera: The video's camera, ``follow`` or ``arena`` (``None``: the env's default).
        render_labels: Which robots the video names, ``all``, ``key`` or ``none``
            (``None``: the env's default).

    Raises:
        ScenarioError: Not a model, another scenario than the model's, or a bad setting, named.
    """
    from formation_env.wrappers.play import play
    from formation_env.wrappers.reassignment import Reassignment

    config = read_config(model)
    if scenario is not None and str(scenario) != config.scenario:
        raise ScenarioError(
            "scenario", f"model {model} was trained on {config.scenario}, not {scenario}"
        )
    if seed is not None:
        check_seed(seed)
    if video is not None:
        check_video(video)
    trained = config.env.get("big_loss", 11)
    threshold = big_loss if big_loss is not None else _first(trained)
    learned = load_policy(model)
    view: dict[str, Any] = {
        key: value
        for key, value in (("render_camera", render_camera), ("render_labels", render_labels))
        if value is not None
    }
    process = Reassignment(
        config.scenario,
        course if course is not None else config.course,
        big_loss=threshold,
        noise=noise if noise is not None else str(config.env.get("noise", "default")),
        max_cycles=max_cycles,
        render_mode="rgb_array" if video is not None else None,
        faults=tuple(f if isinstance(f, Fault) else Fault.from_spec(f) for f in faults),
        channel=ChannelConfig(latency=latency, loss=message_loss),
        **view,
    )
    frames: list[np.ndarray] = []
    if video is not None:
        process.on_step = lambda: frames.append(process.env.render())
    play(process, lambda p: learned.choose(p.observation(), p.mask()), seed)
    if video is not None:
        write_video(video, frames, process.env.metadata["render_fps"])
    metrics = process.metrics()
    env = process.env
    return EpisodeResult(
        metrics={key: float(metrics.get(key, math.nan)) for key in METRIC_KEYS},
        per_robot=process.per_robot(),
        finished=bool(process.finished),
        steps=int(process.steps),
        seed=seed,
        final_assignment=dict(env.assignment),
        leader=env.leader,
        scenario=env.scenario.name,
        course=env.options.course.name,
    )


def _first(big_loss: Any) -> int:
    """A training threshold, or the first of a list of them."""
    return int(big_loss[0]) if isinstance(big_loss, list | tuple) else int(big_loss)
