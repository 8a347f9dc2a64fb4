"""Trials of the evaluation: one scripted episode each, run serially, in processes or on Ray.

A :class:`Trial` fixes everything an episode depends on, its seed included, so
:func:`run_trials` gives the same rows whatever the worker count or backend;
rows come back in the order of the trials.

>>> row = run_trial(Trial("demo", "dynamic", "aibo-diamond", None, seed=1, max_cycles=20))
>>> row["condition"], row["seed"], row["steps"]
('demo', 1, 20)
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from formation_env.baselines import LEADER_KEYS, METRIC_KEYS, run_scripted
from formation_env.baselines.batch import run_scripted_batch
from formation_env.baselines.episode import EpisodeResult
from formation_env.errors import ScenarioError
from formation_env.evaluation.workers import BACKENDS, check_backend, map_rows
from formation_env.scenario import Scenario
from formation_env.world.config import DetectionModel
from formation_env.world.noise import NOISE_MODELS, noise_model

__all__ = [
    "BACKENDS",
    "NOISE_MODELS",
    "PER_ROBOT_KEYS",
    "TRIAL_COLUMNS",
    "Trial",
    "check_backend",
    "map_rows",
    "robot_columns",
    "run_trial",
    "run_trial_batch",
    "run_trials",
]

PER_ROBOT_KEYS: tuple[str, ...] = (
    "position_error_mm",
    "distance_error_mm",
    "angle_error_deg",
    "formation_pct_distance",
    "formation_pct_angle",
    "formation_pct_both",
    "little_losses",
    "big_losses",
    *LEADER_KEYS,
)
"""Per-robot measures copied into a row for the ``focus`` robot (or every follower)."""


TRIAL_COLUMNS: tuple[str, ...] = (
    "condition",
    "policy",
    "scenario",
    "course",
    "seed",
    "big_loss",
    "faults",
    "message_loss",
    "noise",
    "max_cycles",
    "policy_params",
    "focus",
)
"""The columns of a row that describe its trial, in row order."""


@dataclass(frozen=True)
class Trial:
    """One episode of the evaluation.

    Attributes:
        condition: Label of the experimental condition (free text, e.g. ``"loss-11"``).
        policy: Scripted policy name (see :data:`~formation_env.baselines.POLICIES`).
        scenario: Preset name, scenario file or Scenario (the row records its name).
        course: Course name (``None``: the scenario's).
        seed: Seed of the episode.
        big_loss: Big-loss threshold in frames (``None``: the env's default).
        faults: Faults in the syntax of :meth:`~formation_env.world.config.Fault.from_spec`.
        message_loss: Probability that one receiver misses one message.
        noise: A name of :data:`NOISE_MODELS`.
        max_cycles: Steps before the episode is truncated.
        policy_params: Controller gains and protocol settings as ``(name, value)`` pairs
            (a tuple, so that the trial stays hashable).
        focus: A robot whose per-robot measures get their own columns,
            ``<name lowercased>_<measure>`` (the thesis measured Shayke); NaN
            when the robot has no per-robot measures (the leader, or no such robot).
        all_robots: Give every follower's per-robot measures their own columns
            the same way (what the per-robot figures need).
        labels: Extra ``(column, value)`` pairs that describe the condition
            (e.g. ``("formation", "triangle")``); they follow ``condition`` in the row.
        detection: A detection model to run under instead of ``noise``'s
            (``None``: ``noise``'s); the row still records ``noise``, so name
            the model's origin there.
    """

    condition: str
    policy: str
    scenario: str | Scenario
    course: str | None
    seed: int
    big_loss: int | None = None
    faults: tuple[str, ...] = ()
    message_loss: float = 0.0
    noise: str = "default"
    max_cycles: int = 3000
    policy_params: tuple[tuple[str, Any], ...] = ()
    focus: str | None = None
    all_robots: bool = False
    labels: tuple[tuple[str, Any], ...] = ()
    detection: DetectionModel | None = None


def run_trial(trial: Trial, **video: Any) -> dict[str, Any]:
    """Run one trial and flatten it into a row.

    Args:
        trial: The trial.
        **video: ``video`` (a path) and the options that shape it, as
            :func:`~formation_env.baselines.run.run_scripted` takes them (the
            episode is the same with or without).

    Returns:
        The columns :data:`TRIAL_COLUMNS` (``faults`` joined by ``;``,
        ``policy_params`` as sorted JSON), every metric of
        :data:`~formation_env.baselines.METRIC_KEYS`, ``finished``, ``steps``
        and, with a ``focus`` or ``all_robots``, :data:`PER_ROBOT_KEYS` columns.

    Raises:
        ScenarioError: A bad setting of the trial, named.
    """
    _check_labels(trial)
    result = run_scripted(
        trial.policy,
        trial.scenario,
        trial.course,
        faults=trial.faults,
        message_loss=trial.message_loss,
        seed=trial.seed,
        big_loss=trial.big_loss,
        max_cycles=trial.max_cycles,
        policy_params=dict(trial.policy_params) or None,
        **_noise(trial),
        **video,
    )
    return _row(trial, result)


def run_trial_batch(trials: Sequence[Trial]) -> list[dict[str, Any]]:
    """Run trials that differ only in their seeds and row labels as one batch of teams.

    The rows are exactly those of :func:`run_trial` for each trial, in order:
    team ``b`` of the batch is the single episode with its seed.

    Raises:
        ScenarioError: A bad setting, named, or trials whose settings differ
            in more than seed and labels (field ``trials``).
    """
    if not trials:
        return []
    first = trials[0]
    if any(_settings(t) != _settings(first) for t in trials):
        raise ScenarioError("trials", "a batch must share every setting but seeds and labels")
    for trial in trials:
        _check_labels(trial)
    results = run_scripted_batch(
        first.policy,
        first.scenario,
        first.course,
        [t.seed for t in trials],
        faults=first.faults,
        message_loss=first.message_loss,
        big_loss=first.big_loss,
        max_cycles=first.max_cycles,
        policy_params=dict(first.policy_params) or None,
        **_noise(first),
    )
    return [_row(t, r) for t, r in zip(trials, results, strict=True)]


def _settings(trial: Trial) -> tuple[Any, ...]:
    """Everything an episode depends on but its seed."""
    return (
        trial.policy,
        trial.scenario,
        trial.course,
        trial.big_loss,
        trial.faults,
        trial.message_loss,
        trial.noise,
        trial.detection,
        trial.max_cycles,
        trial.policy_params,
    )


def _check_labels(trial: Trial) -> None:
    for column, _ in trial.labels:
        if column in TRIAL_COLUMNS:
            raise ScenarioError("labels", f"{column!r} is already a column of every row")


def _noise(trial: Trial) -> dict[str, Any]:
    detection = noise_model(trial.noise) if trial.detection is None else trial.detection
    return {} if detection is None else {"detection": detection}


def _row(trial: Trial, result: EpisodeResult) -> dict[str, Any]:
    """The row of ``trial`` from its episode's result."""
    params = dict(trial.policy_params)
    scenario = trial.scenario
    name = scenario.name if isinstance(scenario, Scenario) else str(scenario)
    row: dict[str, Any] = {"condition": trial.condition, **dict(trial.labels)}
    row |= {
        "policy": trial.policy,
        "scenario": name,
        "course": trial.course,
        "seed": trial.seed,
        "big_loss": trial.big_loss,
        "faults": ";".join(trial.faults),
        "message_loss": trial.message_loss,
        "noise": trial.noise,
        "max_cycles": trial.max_cycles,
        "policy_params": json.dumps(params, sort_keys=True, default=str, allow_nan=False),
        "focus": trial.focus,
    }
    for key in METRIC_KEYS:
        row[key] = float(result.metrics.get(key, math.nan))
    row["finished"] = bool(result.finished)
    row["steps"] = int(result.steps)
    robots = [trial.focus] if trial.focus is not None else []
    if trial.all_robots:
        robots += [r for r in result.per_robot if r != trial.focus]
    return row | robot_columns(result.per_robot, robots)


def robot_columns(
    per_robot: Mapping[str, Mapping[str, float]], robots: Sequence[str]
) -> dict[str, float]:
    """The :data:`PER_ROBOT_KEYS` of each of ``robots`` as ``<name lowercased>_<key>`` columns.

    NaN for a robot without per-robot measures (the leader, or no such robot).
    """
    return {
        f"{name.lower()}_{key}": float(per_robot.get(name, {}).get(key, math.nan))
        for name in robots
        for key in PER_ROBOT_KEYS
    }


def run_trials(
    trials: Sequence[Trial],
    workers: int = 1,
    backend: str = "local",
    progress: bool | None = True,
    *,
    ray_address: str | None = None,
    batch_size: int = 64,
) -> list[dict[str, Any]]:
    """Run ``trials`` and return their rows in the same order.

    Args:
        trials: The trials.
        workers: Processes (local backend; 1 runs in this process) or, when
            this call starts Ray itself, the CPUs Ray gets.
        backend: ``"local"`` (:class:`~concurrent.futures.ProcessPoolExecutor`
            with spawned processes) or ``"ray"`` (one Ray task per trial; Ray
            is imported only here and initialised only when it is not yet).
        progress: Show a tqdm progress bar over the trials (``None``: only when
            standard error is a terminal).
        ray_address: Address of a Ray cluster to join (``None``: start a local one).
        batch_size: Trials of the same settings (all but seed and labels) run
            as one batch of up to this many teams (:func:`run_trial_batch`);
            1 runs every trial alone. The rows are the same either way.

    Returns:
        One row of :func:`run_trial` per trial, in the order of ``trials``.

    Raises:
        ScenarioError: ``workers`` below 1, an unknown ``backend``, or a bad trial.
    """
    check_backend(workers, backend)
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ScenarioError("batch_size", f"must be an integer of at least 1, got {batch_size!r}")
    for i, trial in enumerate(trials):
        if not isinstance(trial, Trial):
            raise ScenarioError(f"trials[{i}]", f"must be a Trial, got {type(trial).__name__}")
    if batch_size == 1:
        return map_rows(
            run_trial, list(trials), workers, backend, progress, ray_address=ray_address
        )
    chunks = _batches(list(trials), batch_size, workers)
    rows = map_rows(
        run_trial_batch, [[trials[i] for i in c] for c in chunks], workers, backend,
        progress, ray_address=ray_address, unit="batch",
    )  # fmt: skip
    ordered: list[dict[str, Any]] = [{} for _ in trials]
    for chunk, chunk_rows in zip(chunks, rows, strict=True):
        for i, row in zip(chunk, chunk_rows, strict=True):
            ordered[i] = row
    return ordered


def _batches(trials: list[Trial], size: int, workers: int) -> list[list[int]]:
    """Indices of ``trials`` grouped by settings, in chunks of at most ``size``.

    Chunks are cut smaller when that gives every worker something to do.
    """
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, trial in enumerate(trials):
        groups.setdefault(_settings(trial), []).append(i)
    if workers > 1 and len(groups) < workers:
        size = min(size, max(1, math.ceil(len(trials) / workers)))
    return [ids[k : k + size] for ids in groups.values() for k in range(0, len(ids), size)]
