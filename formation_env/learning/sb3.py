"""Training and loading stable-baselines3 policies: ``maskable-ppo`` and ``ppo``.

``maskable-ppo`` trains sb3-contrib's ``MaskablePPO`` on the single-agent
:class:`~formation_env.wrappers.target_reassignment.TargetReassignmentEnv`
(in SB3's ``Monitor``): one timestep is one decision, and masked slots are
never sampled. ``ppo`` trains stable-baselines3's ``PPO`` on
:class:`~formation_env.wrappers.target_reassignment.ParallelTargetReassignmentEnv`
through :class:`~formation_env.learning.vec_env.ParallelVecEnv` (in
``VecMonitor``): every robot is a slot of one VecEnv and they all share the
policy; one timestep is one robot's choice at one decision point of the team
(so ``N`` timesteps per parallel step), and a masked choice keeps the edge
(``invalid_action="keep"``). At evaluation :func:`load_sb3`'s policy takes
the most likely *legal* slot, so neither ever picks a masked one.

Defaults for a small budget (each overridden by an option of the same name
given to :func:`~formation_env.learning.train`):

=================  ==========  =====================================================
``n_steps``        512 / 128   rollout length per VecEnv slot (``ppo``: per robot,
                               so a rollout is ``128 * N`` choices, a multiple of
                               ``batch_size`` whatever ``N``)
``batch_size``     64          minibatch size
``n_epochs``       10          passes over a rollout
``gamma``          0.99        discount per decision
``gae_lambda``     0.95        GAE parameter
``ent_coef``       0.01        entropy bonus (keeps exploring the few legal slots)
``learning_rate``  3e-4        Adam step size
``device``         ``"cpu"``   a small MLP gains nothing from a GPU
=================  ==========  =====================================================

Unless ``n_steps`` is given it is lowered to fit the timesteps asked for (and
``batch_size`` to fit the rollout), so a short run trains what was asked; the
timesteps trained are recorded in ``config.json``.

Options of this module, not of the algorithm: ``n_envs`` (env copies, default
1; for ``maskable-ppo`` with more than one, the teams of one
:class:`~formation_env.learning.batch_vec_env.BatchReassignmentVecEnv`, stepped
as one batch, unless ``big_loss`` lists several thresholds, which takes
``DummyVecEnv`` copies) and ``checkpoint_every`` (save ``checkpoints/model_<steps>_steps.zip``
every this many timesteps, default ``None``: never), ``eval_every`` (score the
policy on held-out seeds every this many timesteps and write
``learning_curve.csv`` and ``learning_curve.png``, :mod:`formation_env.learning.curves`;
default ``None``: never) with ``eval_episodes`` episodes per point (default 3). Progress bars need
``rich`` and ``tqdm``, TensorBoard logs (``tb/``, :data:`TENSORBOARD`; the ``rl`` extra
installs it) need ``tensorboard``; without them training runs without. Everything is
written to a hidden sibling directory first and renamed to the model directory at the end.

Resuming (``train(..., resume=DIR)``, ``formation-env train --resume DIR``)
loads the latest model of a model directory (:func:`latest_model`) with its
saved settings (options given replace them), trains the timesteps asked for
more, with the step count going on (``reset_num_timesteps=False``: checkpoints,
TensorBoard curves and the learning curve continue), and writes the directory
back; ``config.json`` records both runs' timesteps and training time. The
random generators are reseeded with the seed plus the timesteps already
trained, so the episodes of the first run are not replayed.

Torch and stable-baselines3 are imported when first used.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import json
import re
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from formation_env.errors import ScenarioError
from formation_env.files import check_output, new_directory
from formation_env.interrupts import kept_interrupts, raise_if_interrupted
from formation_env.learning import TrainConfig
from formation_env.learning.sb3_policy import SB3Policy, algorithm_class, load_sb3

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["DEFAULTS", "TENSORBOARD", "SB3Policy", "latest_model", "load_sb3", "train_sb3"]

TENSORBOARD = "tb"
"""Subdirectory of a model directory with SB3's TensorBoard logs (when tensorboard is installed)."""

_COMMON: dict[str, Any] = {
    "batch_size": 64,
    "n_epochs": 10,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "ent_coef": 0.01,
    "learning_rate": 3e-4,
    "device": "cpu",
}

DEFAULTS: dict[str, dict[str, Any]] = {
    "maskable-ppo": {"n_steps": 512, **_COMMON},
    "ppo": {"n_steps": 128, **_COMMON},
}
"""Algorithm options used unless given, per algo (see the module docstring)."""

_RESERVED = ("policy", "env", "seed")


def _importable(*modules: str) -> bool:
    return all(importlib.util.find_spec(m) is not None for m in modules)


def _whole(name: str, value: Any, *, optional: bool = False) -> int | None:
    if optional and value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        expected = "None or a whole number >= 1" if optional else "a whole number >= 1"
        raise ScenarioError(name, f"expected {expected}, got {value!r}")
    return value


def _check_options(cls: type[BaseAlgorithm], options: dict[str, Any]) -> None:
    parameters = inspect.signature(cls).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        known = None
    else:
        known = [p for p in parameters if not p.startswith("_") and p not in _RESERVED]
    for name in options:
        if name in _RESERVED:
            raise ScenarioError(name, f"is set by train(), not an option of {cls.__name__}")
        if known is not None and name not in known:
            raise ScenarioError(
                name,
                f"not an option of {cls.__name__} (options: n_envs, checkpoint_every, eval_every, "
                "eval_episodes, "
                f"{', '.join(known)})",
            )


def _named(message: str, options: dict[str, Any]) -> str:
    """The first of ``options`` that ``message`` mentions, else ``algo_options``."""
    for name in options:
        if re.search(rf"\b{re.escape(name)}\b", message):
            return name
    return "algo_options"


def _make_env(config: TrainConfig, n_envs: int) -> Any:
    """The training VecEnv of ``config.algo``, monitored."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from formation_env.wrappers.target_reassignment import (
        ParallelTargetReassignmentEnv,
        TargetReassignmentEnv,
    )

    scenario, course, options = config.process_args()
    if config.algo == "maskable-ppo":
        big_loss = config.env.get("big_loss")
        if n_envs > 1 and (isinstance(big_loss, int) or len(set(big_loss or ())) <= 1):
            from formation_env.learning.batch_vec_env import BatchReassignmentVecEnv

            return VecMonitor(BatchReassignmentVecEnv(n_envs, scenario, course, **options))

        def make() -> Any:
            return Monitor(TargetReassignmentEnv(scenario, course, **options))

        return DummyVecEnv([make for _ in range(n_envs)])
    from formation_env.learning.vec_env import ParallelVecEnv

    return VecMonitor(
        ParallelVecEnv(
            [
                ParallelTargetReassignmentEnv(scenario, course, invalid_action="keep", **options)
                for _ in range(n_envs)
            ]
        )
    )


def train_sb3(
    config: TrainConfig,
    folder: Path,
    progress: bool | None = True,
    log: Callable[[str], None] | None = None,
    resume: TrainConfig | None = None,
    **algo_options: Any,
) -> Path:
    """Train ``config.algo`` (``maskable-ppo`` or ``ppo``) and write the model directory.

    SB3 trains in whole rollouts of ``n_steps`` per VecEnv slot, so unless
    ``n_steps`` is given it is lowered to fit ``config.timesteps`` (and
    ``batch_size`` to fit the rollout): what is trained is what was asked
    whenever the timesteps are a multiple of the VecEnv's slots. The
    timesteps actually trained are recorded in ``config.json``.

    Args:
        config: What to train on (``timesteps`` and ``train_time_s`` are
            replaced by what was trained).
        folder: The model directory (replaced if it exists).
        progress: Show a tqdm progress bar over timesteps (``None``: only when
            standard error is a terminal).
        log: Given a line to tell the user (the expected duration); ``None``: silent.
        resume: The config of ``folder``, a model directory to go on training
            (checked against ``config`` by
            :func:`~formation_env.learning.resumed_config`): its latest model
            (:func:`latest_model`) is loaded with its settings, trained
            ``config.timesteps`` more, and saved back into ``folder`` with its
            checkpoints, TensorBoard logs and learning curve continued.
        **algo_options: Options of the algorithm over :data:`DEFAULTS` (when
            resuming, over the saved model's settings), and
            ``n_envs``, ``checkpoint_every``, ``eval_every`` and ``eval_episodes``.

    Returns:
        ``folder``, holding ``model.zip`` and ``config.json`` (and ``checkpoints/``,
        ``tb/``, ``learning_curve.csv`` and ``.png``).

    Raises:
        ScenarioError: An unknown algo, a missing ``rl`` extra, an unknown or
            bad option (named), a bad env setting, or ``folder`` cannot be written.
    """
    start = time.perf_counter()
    cls = algorithm_class(config.algo)
    options = dict(algo_options)
    n_envs = _whole("n_envs", options.pop("n_envs", 1)) or 1
    every = _whole("checkpoint_every", options.pop("checkpoint_every", None), optional=True)
    eval_every = _whole("eval_every", options.pop("eval_every", None), optional=True)
    eval_episodes = _whole("eval_episodes", options.pop("eval_episodes", 3)) or 3
    _check_options(cls, options)
    check_output(folder, "out", directory=True)

    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    torch.set_num_threads(1)
    env = _make_env(config, n_envs)
    try:
        if resume is None:
            kwargs = _fitted({**DEFAULTS[config.algo], **options}, options, config.timesteps, env)
            n_steps = int(kwargs["n_steps"])
        else:
            kwargs = dict(options)
            saved, _ = latest_model(folder, resume)
            n_steps = int(options.get("n_steps", _saved_n_steps(saved)))
        rollout = n_steps * env.num_envs
        total = -(-config.timesteps // rollout) * rollout
        if log is not None:
            log(_estimate(env, total, masked=config.algo == "maskable-ppo"))
        with new_directory(folder, "out" if resume is None else "resume") as tmp:
            if resume is not None:
                shutil.copytree(folder, tmp, dirs_exist_ok=True)
            # A resumed model's saved log directory is the old temporary one: always replace it.
            logs = str(tmp / TENSORBOARD) if _importable("tensorboard") else None
            kwargs.setdefault("tensorboard_log", logs)
            kwargs.setdefault("verbose", 0)
            try:
                if resume is None:
                    model = cls("MlpPolicy", env, seed=config.seed, **kwargs)
                else:
                    model = _load_to_resume(cls, saved, env, config, kwargs)
            except (TypeError, ValueError, AssertionError) as error:
                raise ScenarioError(_named(str(error), options), str(error)) from None
            callbacks: list[Any] = []
            if every is not None:
                callbacks.append(
                    CheckpointCallback(
                        save_freq=max(every // env.num_envs, 1),
                        save_path=str(tmp / "checkpoints"),
                        name_prefix="model",
                    )
                )
            if progress is not False:
                callbacks.append(
                    _progress_callback(total, disable=None if progress is None else False)
                )
            curve = None
            if eval_every is not None:
                from formation_env.evaluation.compare import HELD_OUT_SEED
                from formation_env.learning.curves import curve_callback

                curve = curve_callback(config, eval_every, eval_episodes, HELD_OUT_SEED)
                callbacks.append(curve)
            callbacks.append(_interrupt_callback())
            try:
                with kept_interrupts():
                    model.learn(
                        total_timesteps=config.timesteps,
                        callback=CallbackList(callbacks),
                        reset_num_timesteps=resume is None,
                    )
            except (ValueError, AssertionError) as error:
                if not options:
                    raise
                first = str(error).splitlines()[0] if str(error) else type(error).__name__
                field = _named(str(error), options)
                if len(options) == 1:
                    field = next(iter(options))
                raise ScenarioError(field, f"training failed with this setting: {first}") from None
            model.save(tmp / "model.zip")
            if curve is not None:
                from formation_env.learning.curves import read_curve, write_curve

                rows = curve.rows
                if resume is not None:
                    before = read_curve(tmp)
                    last = before[-1]["timesteps"] if before else -1.0
                    rows = [*before, *(r for r in rows if r["timesteps"] > last)]
                write_curve(rows, tmp)
            earlier = 0.0 if resume is None else resume.train_time_s
            done = dataclasses.replace(
                config,
                timesteps=int(model.num_timesteps),
                train_time_s=round(earlier + time.perf_counter() - start, 3),
            )
            (tmp / "config.json").write_text(
                json.dumps(done.to_json(), indent=2, allow_nan=False) + "\n"
            )
    finally:
        env.close()
    return Path(folder)


def latest_model(folder: Path, config: TrainConfig) -> tuple[Path, int]:
    """The newest model file of the model directory ``folder`` and its timesteps.

    ``model.zip`` (``config.timesteps``) or, if one is further on, the
    checkpoint ``checkpoints/model_<steps>_steps.zip`` with the most steps.

    Raises:
        ScenarioError: Neither exists (field ``resume``).
    """
    found: list[tuple[int, int, Path]] = []
    if (folder / "model.zip").is_file():
        found.append((config.timesteps, 1, folder / "model.zip"))
    for file in (folder / "checkpoints").glob("model_*_steps.zip"):
        match = re.fullmatch(r"model_(\d+)_steps\.zip", file.name)
        if match:
            found.append((int(match.group(1)), 0, file))
    if not found:
        raise ScenarioError("resume", f"{folder} has no model.zip and no checkpoint")
    steps, _, file = max(found)
    return file, steps


def _saved_n_steps(file: Path) -> int:
    """The rollout length ``n_steps`` stored in the model file ``file``."""
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, _, _ = load_from_zip_file(file, device="cpu", print_system_info=False)
    except Exception as error:
        raise ScenarioError("resume", f"{file}: {error}") from None
    return int((data or {}).get("n_steps", 1))


def _load_to_resume(
    cls: type[BaseAlgorithm], file: Path, env: Any, config: TrainConfig, kwargs: dict[str, Any]
) -> BaseAlgorithm:
    """The model in ``file`` on ``env``, with ``kwargs`` over its settings, ready to go on.

    Its random generators are reseeded with ``config.seed`` plus the
    timesteps trained, so the resumed run is reproducible and does not replay
    the first run's episodes.
    """
    try:
        model = cls.load(file, env=env, device="cpu", **kwargs)
    except ScenarioError:
        raise
    except Exception as error:  # a zip from elsewhere, or spaces of another env
        raise ScenarioError("resume", f"{file} does not load to resume: {error}") from None
    model.set_random_seed(config.seed + int(model.num_timesteps))
    return model


def _fitted(
    kwargs: dict[str, Any], given: dict[str, Any], timesteps: int, env: Any
) -> dict[str, Any]:
    """``kwargs`` with ``n_steps`` and ``batch_size`` lowered to fit ``timesteps`` unless given."""
    if "n_steps" not in given:
        kwargs["n_steps"] = max(2, min(int(kwargs["n_steps"]), timesteps // env.num_envs))
    rollout = int(kwargs["n_steps"]) * env.num_envs
    if "batch_size" not in given:
        kwargs["batch_size"] = min(int(kwargs["batch_size"]), rollout)
    return kwargs


def _estimate(env: Any, total: int, *, masked: bool, seconds: float = 0.5) -> str:
    """A line with the expected duration of ``total`` timesteps, from stepping ``env`` briefly.

    ``env`` is stepped with random (legal, when ``masked``) choices for about
    ``seconds`` s; training resets it before it starts.
    """
    rng = np.random.default_rng(0)
    env.reset()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds and steps < 256:
        if masked:
            masks = env.env_method("action_masks")
            actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        else:
            actions = np.array([env.action_space.sample() for _ in range(env.num_envs)])
        env.step(actions)
        steps += env.num_envs
    rate = steps / max(time.perf_counter() - start, 1e-9)
    seconds = total / rate
    duration = f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"
    return (
        f"training {total} timesteps; expect at least {duration} "
        f"(an estimate: the env runs {rate:.0f} decisions/s here, the network updates add to it)"
    )


def _interrupt_callback() -> Any:
    """A callback that stops training with a Ctrl-C that a C callback swallowed."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Interrupts(BaseCallback):
        def _on_step(self) -> bool:
            raise_if_interrupted()
            return True

    return _Interrupts()


def _progress_callback(total: int, disable: bool | None) -> Any:
    """A tqdm bar over timesteps (SB3's own ``progress_bar`` needs ``rich``, not a dependency)."""
    from stable_baselines3.common.callbacks import BaseCallback

    tqdm: Any = importlib.import_module("tqdm.auto").tqdm  # tqdm ships no type information

    class _Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, desc="timesteps", unit="step", disable=disable)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return _Progress()
