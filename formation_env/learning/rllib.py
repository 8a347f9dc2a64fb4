"""Ray RLlib multi-agent PPO with one shared policy (``rllib-ppo``, the ``distributed`` extra).

:func:`train_rllib` trains RLlib's PPO (new API stack: RLModule, Learner,
EnvRunner) on :class:`~formation_env.wrappers.target_reassignment.ParallelTargetReassignmentEnv`
with every robot mapped to one module, ``"shared"``; :func:`load_rllib`
reads that module back from the checkpoint as a
:class:`~formation_env.learning.LearnedPolicy`, with no Ray instance.

Observations: RLlib's default PPO module wants a flat ``Box``, so RLlib sees
the env through :class:`_FlatObservations`, which keeps only the
``"observation"`` part. The mask is not lost: the slots' ``legal`` features
are inside the observation, and ``invalid_action="keep"`` makes a masked
choice keep the current edge (as the plain ``ppo`` of stable-baselines3 does),
while :meth:`RLlibPolicy.choose` takes the best *allowed* slot. RLlib's
action-masking module was not used: in 2.61 it is an example
(``ray.rllib.examples.rl_modules.classes.action_masking_rlm``), not part of the
library, expects a different key (``"observations"``), and its class would be
needed again to load a checkpoint.

A model directory holds ``checkpoint/`` (``Algorithm.save_to_path``),
``config.json`` and, with tensorboard installed, ``tb/`` (the returns and
losses of every training iteration, by env steps sampled). The shared module is
``checkpoint/learner_group/learner/rl_module/shared``.

With ``n_envs`` > 1 (``formation-env train --algo rllib-ppo --num-envs B``)
RLlib trains a single-agent PPO on the batched core instead
(:mod:`formation_env.learning.rllib_batch`: ``B`` teams per env runner, one
step per decision); the module is then ``.../rl_module/default_policy``,
which :func:`load_rllib` finds as well.

Ray is imported on first use. Training starts a local Ray instance (2 CPUs,
no dashboard) unless one is running or ``ray_address`` names a cluster, and
leaves it running for later calls (``ray.shutdown()`` ends it). Sampling runs
in the driver (``num_env_runners=0``) unless ``num_env_runners`` says otherwise
(remote env runners, e.g. on a cluster, need formation-env installed there:
they build the env from :func:`_make_env`, registered as :data:`ENV_NAME`).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import json
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.files import new_directory
from formation_env.learning import TrainConfig

__all__ = ["DEFAULT_OPTIONS", "ENV_NAME", "RLlibPolicy", "load_rllib", "train_rllib"]

ENV_NAME = "formation_env_target_reassignment"
"""Name under which the parallel reassignment env is registered with Ray Tune."""

MODULE_ID = "shared"
"""Id of the one RLModule every robot maps to."""

CHECKPOINT = "checkpoint"
"""Subdirectory of a model directory holding the RLlib checkpoint."""

MODULE_PATH = ("learner_group", "learner", "rl_module", MODULE_ID)
"""Path of the shared module inside the checkpoint (RLlib 2.61 layout)."""

DEFAULT_OPTIONS: dict[str, Any] = {
    "train_batch_size_per_learner": 1000,
    "minibatch_size": 125,
    "num_epochs": 5,
    "lr": 3e-4,
    "gamma": 0.99,
    "num_env_runners": 0,
    "only_deciding": False,
    "auto_keep": False,
    "n_envs": 1,
}
"""``algo_options`` of :func:`train_rllib` and their defaults (small, for a
2-core CPU; the batch is capped at ``timesteps`` and the minibatch at the batch
unless given). Batch sizes count env steps (decisions). ``only_deciding``
steps the env with ``only_deciding=True``
(:class:`~formation_env.wrappers.target_reassignment.ParallelTargetReassignmentEnv`):
the samples are the deciding robots' choices only, not every robot's forced
``keep`` as well; ``auto_keep`` (with ``only_deciding``) also leaves out the
deciding robots whose only legal choice is ``keep``. ``n_envs`` > 1 trains on
the batched core instead: each env runner steps ``n_envs`` teams of one
:class:`~formation_env.learning.rllib_batch.GymBatchReassignment`, a
single-agent env whose step is the deciding robot's choice (the same
observation as a robot's in the parallel env), so one policy, module
:data:`BATCH_MODULE_ID`, learns from the decisions alone."""

BATCH_ENV_NAME = "formation_env_batch_reassignment"
"""Name under which the batched reassignment vector env is registered with Ray Tune."""

BATCH_MODULE_ID = "default_policy"
"""Id of the module of a single-agent (``n_envs`` > 1) run: RLlib's default."""

TENSORBOARD = "tb"
"""Subdirectory of a model directory with the training's TensorBoard scalars
(when tensorboard is installed)."""

HIDDEN_LAYERS = [64, 64]
"""Hidden layers of the policy and value networks (those of stable-baselines3's PPO)."""

_COUNTS = ("train_batch_size_per_learner", "minibatch_size", "num_epochs")


def _ray(module: str) -> Any:
    """Import a Ray module (the ``distributed`` extra), as :class:`Any`."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise ScenarioError(
            "algo",
            f"rllib-ppo needs Ray RLlib (pip install 'formation-env[distributed]'): {error}",
        ) from None


class _FlatObservations:
    """A PettingZoo parallel env whose observations are only the ``"observation"`` Box.

    Duck-typed (PettingZoo's ``ParallelEnv`` is untyped); enough for RLlib's
    ``ParallelPettingZooEnv``.
    """

    def __init__(self, env: Any) -> None:
        self.env = env
        self.possible_agents: list[str] = list(env.possible_agents)
        self.metadata: dict[str, Any] = dict(env.metadata)
        self.render_mode: None = None

    @property
    def agents(self) -> list[str]:
        """The live agents of the wrapped env."""
        return list(self.env.agents)

    @property
    def unwrapped(self) -> Any:
        """The wrapped env."""
        return self.env

    def observation_space(self, agent: str) -> Any:
        """The ``"observation"`` part of the wrapped env's space."""
        return self.env.observation_space(agent)["observation"]

    def action_space(self, agent: str) -> Any:
        """The wrapped env's action space."""
        return self.env.action_space(agent)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Reset the wrapped env."""
        observations, infos = self.env.reset(seed=seed, options=options)
        return _flat(observations), infos

    def step(self, actions: dict[str, Any]) -> tuple[Any, Any, Any, Any, Any]:
        """Step the wrapped env."""
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return _flat(observations), rewards, terminations, truncations, infos

    def render(self, *args: Any) -> None:
        """Nothing to render."""

    def close(self) -> None:
        """Close the wrapped env."""
        self.env.close()


def _flat(observations: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    return {agent: obs["observation"] for agent, obs in observations.items()}


def _parallel_env(env_config: Mapping[str, Any]) -> _FlatObservations:
    from formation_env.wrappers.target_reassignment import ParallelTargetReassignmentEnv

    return _FlatObservations(
        ParallelTargetReassignmentEnv(
            env_config["scenario"],
            env_config["course"],
            invalid_action="keep",
            only_deciding=bool(env_config.get("only_deciding", False)),
            auto_keep=bool(env_config.get("auto_keep", False)),
            **env_config["env"],
        )
    )


def _make_env(env_config: Mapping[str, Any]) -> Any:
    """Env creator registered with Ray (runs in the driver and in env runners)."""
    wrapper = _ray("ray.rllib.env.wrappers.pettingzoo_env")
    return wrapper.ParallelPettingZooEnv(_parallel_env(env_config))


def _shared(agent_id: Any, *args: Any, **kwargs: Any) -> str:
    """Policy mapping: every robot uses the shared module."""
    return MODULE_ID


def _options(config: TrainConfig, algo_options: Mapping[str, Any]) -> dict[str, Any]:
    """``algo_options`` checked and completed with :data:`DEFAULT_OPTIONS`."""
    for key in algo_options:
        if key not in DEFAULT_OPTIONS:
            raise ScenarioError(
                key, f"unknown rllib-ppo option; expected one of {', '.join(DEFAULT_OPTIONS)}"
            )
    options = {**DEFAULT_OPTIONS, **algo_options}
    for key in (*_COUNTS, "num_env_runners", "n_envs"):
        value = options[key]
        least = 0 if key == "num_env_runners" else 1
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ScenarioError(key, f"expected a whole number >= {least}, got {value!r}")
    for key in ("only_deciding", "auto_keep"):
        if not isinstance(options[key], bool):
            raise ScenarioError(key, f"expected true or false, got {options[key]!r}")
    for key in ("lr", "gamma"):
        value = options[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
            raise ScenarioError(key, f"expected a number > 0, got {value!r}")
    if options["gamma"] > 1:
        raise ScenarioError("gamma", f"expected a number in (0, 1], got {options['gamma']!r}")
    if "train_batch_size_per_learner" not in algo_options:
        options["train_batch_size_per_learner"] = min(
            options["train_batch_size_per_learner"], config.timesteps
        )
    if "minibatch_size" not in algo_options:
        options["minibatch_size"] = min(
            options["minibatch_size"], options["train_batch_size_per_learner"]
        )
    for key in ("only_deciding", "auto_keep"):
        if options["n_envs"] > 1 and options[key]:
            raise ScenarioError(key, "not an option of n_envs > 1 (the batched single-agent env)")
    if options["minibatch_size"] > options["train_batch_size_per_learner"]:
        raise ScenarioError(
            "minibatch_size",
            f"{options['minibatch_size']} is larger than train_batch_size_per_learner "
            f"{options['train_batch_size_per_learner']}",
        )
    return options


def _sampled(result: Mapping[str, Any]) -> int:
    """Env steps sampled so far, from a result of ``Algorithm.train()``."""
    runners = result.get("env_runners", {})
    value = runners.get("num_env_steps_sampled_lifetime")
    if value is None:
        value = result.get("num_env_steps_sampled_lifetime", 0)
    return int(value)


def _init_ray(ray_address: str | None) -> None:
    ray = _ray("ray")
    if ray.is_initialized():
        return
    if ray_address is not None:
        ray.init(address=ray_address)
    else:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)


def train_rllib(
    config: TrainConfig,
    folder: Path,
    progress: bool | None = True,
    ray_address: str | None = None,
    resume: TrainConfig | None = None,
    **algo_options: Any,
) -> Path:
    """Train multi-agent PPO with one shared policy and write the model directory ``folder``.

    Args:
        config: What to train on (``config.algo`` is ``"rllib-ppo"``).
        folder: Model directory to write (replaced if it exists).
        progress: Show a progress bar of the env steps sampled (``None``: on a terminal only).
        ray_address: A Ray cluster to join (default: a local instance).
        resume: The config of ``folder``, a model directory to go on training
            (checked by :func:`~formation_env.learning.resumed_config`): the
            algorithm is restored from its checkpoint (weights, optimizer,
            step counts), trained ``config.timesteps`` more and saved back
            into ``folder``; ``algo_options`` must build the same modules
            (``n_envs`` 1 or more than 1, as the first run).
        **algo_options: Keys of :data:`DEFAULT_OPTIONS`.

    Returns:
        ``folder``.

    Raises:
        ScenarioError: An unknown or bad option (named), a bad scenario or env
            setting, or Ray RLlib is not installed (field ``algo``).
    """
    options = _options(config, algo_options)
    scenario, course, env = config.process_args()  # a task's markers, faults and channel too
    env_config = {
        "scenario": scenario,
        "course": course,
        "env": env,
        "only_deciding": options["only_deciding"],
        "auto_keep": options["auto_keep"],
    }
    _parallel_env(env_config).close()  # bad scenario or settings: fail before Ray starts
    tune_registry = _ray("ray.tune.registry")
    ppo = _ray("ray.rllib.algorithms.ppo")
    tqdm = importlib.import_module("tqdm").tqdm
    _init_ray(ray_address)
    tune_registry.register_env(ENV_NAME, _make_env)
    if options["n_envs"] > 1:
        algo_config = _batched(ppo.PPOConfig(), env_config, options)
    else:
        algo_config = (
            ppo.PPOConfig()
            .environment(ENV_NAME, env_config=env_config)
            .multi_agent(policies={MODULE_ID}, policy_mapping_fn=_shared)
            .env_runners(num_env_runners=options["num_env_runners"])
        )
    algo_config = (
        algo_config.training(**{key: options[key] for key in (*_COUNTS, "lr", "gamma")})
        .rl_module(model_config={"fcnet_hiddens": HIDDEN_LAYERS})
        .debugging(seed=config.seed)
    )
    start = time.perf_counter()
    try:
        algo = algo_config.build_algo()
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError("algo_options", f"RLlib rejected the configuration: {error}") from None
    try:
        earlier, time_before = 0, 0.0
        if resume is not None:
            _restore(algo, folder, BATCH_MODULE_ID if options["n_envs"] > 1 else MODULE_ID)
            earlier, time_before = resume.timesteps, resume.train_time_s
        disable = None if progress is None else not progress
        with tqdm(total=config.timesteps, desc="rllib-ppo", unit="step", disable=disable) as bar:
            sampled = earlier
            scalars: list[tuple[int, dict[str, float]]] = []
            while sampled < earlier + config.timesteps:
                result = algo.train()
                sampled = _sampled(result)
                scalars.append((sampled, _scalars(result)))
                bar.update(min(sampled - earlier, config.timesteps) - bar.n)
        done = dataclasses.replace(
            config,
            timesteps=sampled,
            train_time_s=round(time_before + time.perf_counter() - start, 3),
        )
        with new_directory(folder, "out" if resume is None else "resume") as tmp:
            if resume is not None:  # keep the TensorBoard logs; the checkpoint is new
                shutil.copytree(folder, tmp, dirs_exist_ok=True, ignore=_checkpoint_of(folder))
            algo.save_to_path(str((tmp / CHECKPOINT).resolve()))
            _write_tensorboard(scalars, tmp / TENSORBOARD)
            text = json.dumps(done.to_json(), indent=2, allow_nan=False)
            (tmp / "config.json").write_text(text + "\n")
    finally:
        logdir = getattr(algo, "logdir", None)
        algo.stop()
        _remove_if_empty(logdir)
    return folder


def _restore(algo: Any, folder: Path, module: str) -> None:
    """Restore ``algo``, whose module is ``module``, from the checkpoint of ``folder``.

    RLlib restores what matches and leaves the rest as built, so a checkpoint
    without ``module`` (trained with the other kind of ``n_envs``) is refused
    here rather than resumed with a fresh module.

    Raises:
        ScenarioError: No checkpoint (field ``resume``), one without ``module``
            (field ``n_envs``), or one that does not restore (field ``resume``).
    """
    path = Path(folder, CHECKPOINT)
    if not path.is_dir():
        raise ScenarioError("resume", f"{folder} has no RLlib checkpoint ({CHECKPOINT}/)")
    if not Path(path, *MODULE_PATH[:-1], module).is_dir():
        other = "more than one" if module == MODULE_ID else "one"
        raise ScenarioError(
            "n_envs", f"{folder} was trained with n_envs {other}: resume it with that"
        )
    try:
        algo.restore_from_path(str(path.resolve()))
    except Exception as error:  # another module layout (n_envs), or a damaged checkpoint
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ScenarioError("resume", f"{path} does not restore here: {first}") from None


def _checkpoint_of(folder: Path) -> Callable[[str, list[str]], list[str]]:
    """A ``copytree`` filter leaving out ``folder``'s checkpoint directory."""

    def ignore(directory: str, names: list[str]) -> list[str]:
        return [CHECKPOINT] if Path(directory) == Path(folder) else []

    return ignore


def _batched(algo_config: Any, env_config: dict[str, Any], options: Mapping[str, Any]) -> Any:
    """``algo_config`` single-agent, on ``n_envs`` teams of the batched core per env runner."""
    from formation_env.learning.rllib_batch import make_batch_env

    _ray("ray.tune.registry").register_env(BATCH_ENV_NAME, make_batch_env)
    return algo_config.environment(BATCH_ENV_NAME, env_config=env_config).env_runners(
        num_env_runners=options["num_env_runners"],
        num_envs_per_env_runner=options["n_envs"],
        gym_env_vectorize_mode="vector_entry_point",
    )


def _scalars(result: Mapping[str, Any]) -> dict[str, float]:
    """The numbers of a result of ``Algorithm.train()`` worth a curve, by TensorBoard tag.

    The env runners' top-level numbers (returns, episode lengths, steps
    sampled) and each module's learner numbers (losses, entropy, KL).
    """
    out: dict[str, float] = {}
    groups = [("env_runners", result.get("env_runners", {}))]
    groups += [(f"learners/{k}", v) for k, v in result.get("learners", {}).items()]
    for prefix, values in groups:
        if not isinstance(values, Mapping):
            continue
        for key, value in values.items():
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if number and np.isfinite(value):
                out[f"{prefix}/{key}"] = float(value)
    return out


def _write_tensorboard(scalars: list[tuple[int, dict[str, float]]], folder: Path) -> None:
    """Write ``scalars`` (env steps sampled, tag: value) as TensorBoard events into ``folder``.

    RLlib's own loggers write elsewhere (``~/ray_results``) and need
    ``tensorboardX``; this puts the curves in the model directory, as SB3's are.
    Nothing is written without tensorboard.
    """
    if importlib.util.find_spec("tensorboard") is None:
        return
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(log_dir=str(folder))
    try:
        for step, values in scalars:
            for tag, value in values.items():
                writer.add_scalar(tag, value, step)
    finally:
        writer.close()


def _remove_if_empty(logdir: Any) -> None:
    """Remove the empty ``~/ray_results/<date>`` directory each Algorithm creates."""
    if not logdir:
        return
    path = Path(str(logdir))
    if path.is_dir() and not any(path.iterdir()):
        path.rmdir()


class RLlibPolicy:
    """The shared RLModule of an ``rllib-ppo`` model directory.

    Attributes:
        config: What the model was trained on.
        module: The RLlib ``RLModule`` (torch).
    """

    def __init__(self, module: Any, config: TrainConfig, torch: Any) -> None:
        self.module = module
        self.config = config
        self._torch = torch
        self._size = int(np.prod(module.observation_space.shape))
        self._slots = int(module.action_space.n)

    def choose(self, observation: npt.NDArray[np.float32], mask: npt.NDArray[np.bool_]) -> int:
        """The allowed slot with the largest logit.

        Raises:
            ScenarioError: An observation or mask of the wrong size, or no allowed slot.
        """
        obs = np.asarray(observation, dtype=np.float32).reshape(-1)
        allowed = np.asarray(mask, dtype=bool).reshape(-1)
        if obs.size != self._size:
            raise ScenarioError("observation", f"expected {self._size} values, got {obs.size}")
        if allowed.size != self._slots:
            raise ScenarioError("mask", f"expected {self._slots} values, got {allowed.size}")
        if not allowed.any():
            raise ScenarioError("mask", "no slot is allowed")
        torch = self._torch
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.from_numpy(obs[None])})
        logits = np.asarray(out["action_dist_inputs"][0].numpy(), dtype=np.float64)
        logits[~allowed] = -np.inf
        return int(np.argmax(logits))


def load_rllib(folder: Path, config: TrainConfig) -> RLlibPolicy:
    """The shared module of the model directory ``folder`` (no Ray instance needed).

    Raises:
        ScenarioError: Ray RLlib is missing or the checkpoint does not load (field ``model``).
    """
    path = Path(folder, CHECKPOINT, *MODULE_PATH)
    single = Path(folder, CHECKPOINT, *MODULE_PATH[:-1], BATCH_MODULE_ID)
    if not path.is_dir() and single.is_dir():  # trained with n_envs > 1
        path = single
    try:
        torch = importlib.import_module("torch")
        rl_module = importlib.import_module("ray.rllib.core.rl_module.rl_module")
    except ImportError as error:
        raise ScenarioError(
            "model",
            f"{folder}: rllib-ppo models need Ray RLlib "
            f"(pip install 'formation-env[distributed]'): {error}",
        ) from None
    if not path.is_dir():
        raise ScenarioError("model", f"{folder}: no RLlib module at {path}")
    try:
        module = rl_module.RLModule.from_checkpoint(str(path.resolve()))
        return RLlibPolicy(module, config, torch)
    except Exception as error:
        raise ScenarioError("model", f"{path}: {error}") from None
