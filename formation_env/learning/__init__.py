"""Training and loading learned target-reassignment policies (extras ``rl``, ``distributed``).

:func:`train` trains one of :data:`ALGOS` on the reassignment wrappers of
:mod:`formation_env.wrappers.target_reassignment` and writes a model
directory; :func:`load_policy` reads one back as a :class:`LearnedPolicy`
that picks a slot from an observation and a mask, which is what
``formation-env compare`` and ``formation-env run`` run
(:func:`formation_env.learning.episode.run_learned`); both take a model
directory or its ``model.zip``.

======================  ========================================================
``maskable-ppo``        sb3-contrib ``MaskablePPO`` on the single-agent
                        ``TargetReassignmentEnv`` (masks from ``action_masks()``);
                        with ``n_envs`` > 1 on the batched
                        ``BatchReassignmentVecEnv`` (one core for every team)
``ppo``                 stable-baselines3 ``PPO`` with one policy shared by every
                        robot of ``ParallelTargetReassignmentEnv`` (a VecEnv with
                        one slot per robot); masked choices keep the edge
``rllib-ppo``           Ray RLlib multi-agent PPO, one shared policy, on the
                        parallel variant (``only_deciding``: the deciding robots
                        only), on a local Ray instance or a cluster; with
                        ``n_envs`` > 1 single-agent PPO on the batched core
                        (:mod:`formation_env.learning.rllib_batch`)
======================  ========================================================

``train(..., resume=DIR)`` goes on training a model directory with the same
settings (:func:`resumed_config` checks them), adding timesteps.

A model directory holds the model files and ``config.json``::

    {"algo": "maskable-ppo", "scenario": "aibo-diamond", "course": null,
     "env": {"big_loss": 4, "noise": "blob-bursts", "decision_interval": null,
             "max_cycles": 3000},
     "timesteps": 50000, "seed": 0, "train_time_s": 812.4}

Everything here imports torch, stable-baselines3 or Ray lazily, on first use.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from formation_env.arguments import check_seed
from formation_env.errors import ScenarioError
from formation_env.files import check_output

__all__ = [
    "ALGOS",
    "DEFAULT_ENV",
    "LearnedPolicy",
    "TrainConfig",
    "load_policy",
    "model_directory",
    "read_config",
    "resumed_config",
    "train",
]

ALGOS: tuple[str, ...] = ("maskable-ppo", "ppo", "rllib-ppo")
"""Algorithms of :func:`train`."""

DEFAULT_ENV: dict[str, Any] = {
    "big_loss": 4,
    "noise": "blob-bursts",
    "decision_interval": None,
    "max_cycles": 3000,
}
"""Settings of the reassignment process used for training unless given: the
conditions of the evaluation's ``switching`` experiment at its noisiest
threshold (4 frames)."""


@dataclass(frozen=True)
class TrainConfig:
    """What a model was trained on; stored as ``config.json`` beside the model.

    Attributes:
        algo: One of :data:`ALGOS`.
        scenario: Preset name or scenario file.
        course: Course name (``None``: the scenario's).
        env: Options of :class:`~formation_env.wrappers.reassignment.Reassignment`.
        timesteps: Decisions (env steps of the wrapper) trained on.
        seed: Training seed.
        train_time_s: Wall-clock training time, s.
        task: A task of :data:`formation_env.tasks.TASKS` trained on (its
            markers, faults and channel apply; ``scenario`` and ``course``
            are its own), or ``None``.
    """

    algo: str
    scenario: str
    course: str | None = None
    env: Mapping[str, Any] = field(default_factory=lambda: dict(DEFAULT_ENV))
    timesteps: int = 0
    seed: int = 0
    train_time_s: float = 0.0
    task: str | None = None

    def process_args(self) -> tuple[Any, str | None, dict[str, Any]]:
        """Scenario, course and keyword options that build this config's reassignment process.

        Without a task, the scenario name, the course and :attr:`env`; with
        one, the task's scenario (with its markers), its course, and
        :attr:`env` plus the task's faults and channel.
        """
        if self.task is None:
            return self.scenario, self.course, dict(self.env)
        from formation_env.tasks import task

        spec = task(self.task)
        return spec.build_scenario(), spec.course, {**self.env, **spec.env_options()}

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "algo": self.algo,
            "scenario": self.scenario,
            "course": self.course,
            "env": dict(self.env),
            "timesteps": self.timesteps,
            "seed": self.seed,
            "train_time_s": self.train_time_s,
            "task": self.task,
        }


class LearnedPolicy(Protocol):
    """A trained chooser: the slot to take for one robot's observation and mask."""

    config: TrainConfig

    def choose(self, observation: npt.NDArray[np.float32], mask: npt.NDArray[np.bool_]) -> int:
        """The slot (deterministic: the most likely legal one)."""


def model_directory(path: str | Path) -> Path | None:
    """The model directory that ``path`` names: the directory itself or its ``model.zip``.

    Returns:
        The directory holding ``config.json``, or ``None`` when ``path`` is neither.
    """
    folder = Path(path)
    if folder.suffix.lower() == ".zip" and folder.is_file():
        folder = folder.parent
    return folder if (folder / "config.json").is_file() else None


def read_config(path: str | Path) -> TrainConfig:
    """The :class:`TrainConfig` of the model directory ``path`` (or of its ``model.zip``).

    Raises:
        ScenarioError: No such directory or no valid ``config.json`` (field ``model``).
    """
    folder = model_directory(path) or Path(path)
    file = folder / "config.json"
    if not file.is_file():
        raise ScenarioError("model", f"{folder} is not a model directory (no config.json)")
    try:
        data = json.loads(file.read_text())
        config = TrainConfig(**data)
    except (ValueError, TypeError) as error:
        raise ScenarioError("model", f"{file}: {error}") from None
    if config.algo not in ALGOS:
        raise ScenarioError("model", f"{file}: unknown algo {config.algo!r}")
    return config


def train(
    algo: str,
    scenario: str = "aibo-diamond",
    course: str | None = None,
    *,
    timesteps: int = 50_000,
    out: str | Path = "models",
    name: str | None = None,
    seed: int = 0,
    env: Mapping[str, Any] | None = None,
    progress: bool | None = True,
    ray_address: str | None = None,
    overwrite: bool = False,
    log: Callable[[str], None] | None = None,
    task: str | None = None,
    resume: str | Path | None = None,
    **algo_options: Any,
) -> Path:
    """Train ``algo`` and write its model directory ``out/<name>``.

    The directory is built under a temporary name and swapped in when
    complete; a failed or interrupted training leaves nothing behind.

    Args:
        algo: One of :data:`ALGOS`.
        scenario: Preset name or scenario file.
        course: Course name (``None``: the scenario's).
        timesteps: Decisions to train on (SB3 trains whole rollouts; ``config.json``
            records the timesteps actually trained).
        out: Parent directory of model directories (created if missing).
        name: Directory name (default ``<algo>-<scenario>-<seed>``).
        seed: Training seed (episodes, network initialisation), a whole number >= 0.
        env: Options of the reassignment process (default :data:`DEFAULT_ENV`).
        progress: Show a progress bar (``None``: only when standard error is a terminal).
        ray_address: ``rllib-ppo`` only: a Ray cluster to join.
        overwrite: Replace an existing model directory (else it is an error).
        log: Given a line to tell the user (the expected duration); ``None``: silent.
        task: Train on this task of :data:`formation_env.tasks.TASKS`: its
            scenario, course, markers, faults, channel, noise, big-loss
            threshold and episode length (``env`` may still override the
            last three); ``scenario`` and ``course`` must then be left as
            they are.
        resume: A model directory (or its ``model.zip``) to go on training:
            ``timesteps`` more, from its latest model or checkpoint, written
            back into that directory (``out``, ``name`` and ``overwrite`` are
            not used). Its ``config.json`` must agree with ``algo``,
            ``scenario``, ``course``, ``env`` and ``seed``; ``config.json``
            then records the timesteps and training time of both runs together.
        **algo_options: Passed to the algorithm (e.g. ``n_steps``, ``learning_rate``;
            when resuming, they replace the saved model's settings).

    Returns:
        The model directory.

    Raises:
        ScenarioError: An unknown ``algo``, a bad setting, or an existing model
            directory without ``overwrite``, named; with ``resume``, not a model
            directory (field ``resume``) or a config that disagrees (the field
            that differs).
    """
    if algo not in ALGOS:
        raise ScenarioError("algo", f"expected one of {', '.join(ALGOS)}, got {algo!r}")
    if isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1:
        raise ScenarioError("timesteps", f"expected a whole number >= 1, got {timesteps!r}")
    check_seed(seed)
    if name is not None and (not name or Path(name).name != name or name in (".", "..")):
        raise ScenarioError("name", f"expected a directory name without '/', got {name!r}")
    settings = {**DEFAULT_ENV, **(env or {})}
    stem = Path(str(scenario)).stem
    if task is not None:
        scenario, course, settings = _task_settings(task, scenario, course, env)
        stem = task
    folder = check_output(Path(out) / (name or f"{algo}-{stem}-{seed}"), "out", directory=True)
    if folder.exists() and not overwrite and resume is None:
        raise ScenarioError(
            "out", f"{folder} exists; pass overwrite=True (--overwrite) to replace it"
        )
    config = TrainConfig(algo, str(scenario), course, settings, timesteps, seed, task=task)
    if algo == "rllib-ppo":
        from formation_env.learning.rllib import train_rllib

        if resume is not None:  # back into the resumed directory, not out/name
            if name is not None:
                raise ScenarioError("name", "resume writes back into its own directory")
            previous = resumed_config(resume, config)
            return train_rllib(
                config,
                model_directory(resume) or Path(resume),
                progress=progress,
                ray_address=ray_address,
                resume=previous,
                **algo_options,
            )

        return train_rllib(
            config, folder, progress=progress, ray_address=ray_address, **algo_options
        )
    from formation_env.learning.sb3 import train_sb3

    if resume is not None:  # back into the resumed directory, not out/name
        if name is not None:
            raise ScenarioError("name", "resume writes back into its own directory; give no name")
        previous = resumed_config(resume, config)
        folder = model_directory(resume) or Path(resume)
        return train_sb3(
            config, folder, progress=progress, log=log, resume=previous, **algo_options
        )
    return train_sb3(config, folder, progress=progress, log=log, **algo_options)


def _task_settings(
    name: str, scenario: str, course: str | None, env: Mapping[str, Any] | None
) -> tuple[str, str | None, dict[str, Any]]:
    """The scenario, course and process settings of training on task ``name``.

    Raises:
        ScenarioError: An unknown task (field ``task``), or a scenario or
            course other than the task's (field ``scenario``/``course``).
    """
    from formation_env.tasks import TASKS

    if name not in TASKS:
        raise ScenarioError("task", f"expected one of {', '.join(TASKS)}, got {name!r}")
    spec = TASKS[name]
    if str(scenario) not in ("aibo-diamond", spec.scenario):
        raise ScenarioError(
            "scenario", f"task {name} is on {spec.scenario}; leave the scenario out"
        )
    if course is not None and course != spec.course:
        raise ScenarioError("course", f"task {name} is on {spec.course}; leave the course out")
    own = {"big_loss": spec.big_loss, "noise": spec.noise, "max_cycles": spec.max_cycles}
    return spec.scenario, spec.course, {**DEFAULT_ENV, **own, **(env or {})}


_NOT_COMPARED = ("timesteps", "train_time_s")
"""Fields of :class:`TrainConfig` that a resumed training adds to rather than repeats."""


def resumed_config(path: str | Path, config: TrainConfig) -> TrainConfig:
    """The :class:`TrainConfig` of the model directory ``path``, checked against ``config``.

    Every field but the timesteps and training time must be equal: going on
    training a model on other conditions would be another experiment, under
    the old model's name.

    Raises:
        ScenarioError: ``path`` is not a model directory (field ``resume``), or
            a field of its ``config.json`` differs from ``config`` (that field,
            e.g. ``scenario`` or ``env.big_loss``).
    """
    try:
        previous = read_config(path)
    except ScenarioError as error:
        raise ScenarioError("resume", str(error).removeprefix(f"{error.field}: ")) from None
    for item in dataclasses.fields(TrainConfig):
        if item.name in _NOT_COMPARED:
            continue
        old, new = getattr(previous, item.name), getattr(config, item.name)
        pairs = [(item.name, old, new)]
        if isinstance(old, Mapping) and isinstance(new, Mapping):
            keys = [*old, *(k for k in new if k not in old)]
            pairs = [(f"{item.name}.{k}", old.get(k), new.get(k)) for k in keys]
        for name, was, now in pairs:
            if was != now:
                raise ScenarioError(
                    name,
                    f"the model in {path} was trained with {was!r}, not {now!r}; "
                    "resume it with the same settings",
                )
    return previous


def load_policy(path: str | Path) -> LearnedPolicy:
    """Load the model directory ``path`` (or its ``model.zip``) as a :class:`LearnedPolicy`.

    Raises:
        ScenarioError: Not a model directory, or a model that does not load (field ``model``).
    """
    config = read_config(path)
    folder = model_directory(path) or Path(path)
    if config.algo == "rllib-ppo":
        from formation_env.learning.rllib import load_rllib

        return load_rllib(folder, config)
    from formation_env.learning.sb3 import load_sb3

    return load_sb3(folder, config)
