"""The ``train`` subcommand: a learned target-reassignment policy (the ``rl`` extras)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from formation_env.cli.common import (
    PROG,
    add_progress,
    add_seed,
    as_param_error,
    param,
    progress,
    whole_numbers,
)
from formation_env.errors import ScenarioError

__all__ = ["add_training_commands"]


_RESUMED = ("resume", "name", "algo", "scenario", "course", "seed", "env")
"""Fields that ``train(resume=...)`` names, each an option of ``train``
(``env.big_loss`` is ``--big-loss``)."""


def _tell(line: str) -> None:
    print(f"{PROG}: {line}", file=sys.stderr)


def _train(args: argparse.Namespace) -> int:
    from formation_env.learning import train

    given = {"noise": args.noise, "max_cycles": args.max_cycles}
    if args.big_loss is not None:
        thresholds = whole_numbers(args.big_loss, "--big-loss")
        given["big_loss"] = thresholds[0] if len(thresholds) == 1 else thresholds
    # what is not given, train() fills in: DEFAULT_ENV, or a task's own settings
    env = {
        **{key: value for key, value in given.items() if value is not None},
        "decision_interval": args.decision_interval,
    }
    params = dict(args.param)
    if args.num_envs is not None:
        if "n_envs" in params:
            raise ScenarioError("--num-envs", "give --num-envs or --param n_envs=..., not both")
        params["n_envs"] = args.num_envs
    try:
        folder = train(
            args.algo,
            args.scenario,
            args.course,
            timesteps=args.timesteps,
            out=args.out,
            name=args.name,
            seed=args.seed,
            env=env,
            progress=progress(args),
            ray_address=args.ray_address,
            overwrite=args.overwrite,
            log=_tell,
            task=args.task,
            resume=args.resume,
            **params,
        )
    except ScenarioError as error:
        if error.field == "n_envs" and args.num_envs is not None:
            message = str(error).removeprefix("n_envs: ")
            raise ScenarioError("--num-envs", message) from None
        if args.resume is not None and error.field.split(".")[0] in _RESUMED:
            message = str(error).removeprefix(f"{error.field}: ")
            option = error.field.removeprefix("env.").replace("_", "-")
            raise ScenarioError(f"--{option}", message) from None
        raise as_param_error(error, args.param) from None
    print(f"wrote the model to {folder}/")
    return 0


def add_training_commands(sub: Any) -> None:
    """Add ``train`` to the subparsers ``sub``."""
    train = sub.add_parser("train", help="train a learned target-reassignment policy")
    train.add_argument("--algo", required=True, help="maskable-ppo, ppo or rllib-ppo")
    train.add_argument("--scenario", default="aibo-diamond", help="preset name or scenario file")
    train.add_argument("--course", help="course name (default: the scenario's)")
    train.add_argument(
        "--task",
        help="train on a task of `formation-env tasks`: its scenario, course, markers, faults, "
        "channel, noise, threshold and episode length (the last three unless given)",
    )
    train.add_argument(
        "--timesteps",
        type=int,
        default=50_000,
        help="decisions to train on (rounded up to whole rollouts; config.json records "
        "what was trained)",
    )
    train.add_argument("--out", default="models", help="parent of the model directory")
    train.add_argument("--name", help="model directory name (default: ALGO-SCENARIO-SEED)")
    add_seed(train, 0, "training seed, a whole number >= 0")
    train.add_argument(
        "--overwrite", action="store_true", help="replace an existing model directory"
    )
    train.add_argument(
        "--big-loss",
        help="lost frames that make a decision; a list such as 4,20,40 draws one per episode "
        "(default 4, or the task's)",
    )
    train.add_argument(
        "--noise",
        help="detection noise: default, blob-bursts, blob-near, blob-independent, view-edge, "
        "pan-limited (default blob-bursts, or the task's)",
    )
    train.add_argument("--decision-interval", type=int, help="also decide every N steps")
    train.add_argument(
        "--max-cycles", type=int, help="env steps per episode (default 3000, or the task's)"
    )
    train.add_argument(
        "--num-envs",
        type=int,
        help="maskable-ppo, ppo: env copies stepped per rollout step (default 1); maskable-ppo "
        "steps that many teams as one batch (formation_env.learning.batch_vec_env), and so "
        "does rllib-ppo in each env runner (formation_env.learning.rllib_batch)",
    )
    train.add_argument("--ray-address", help="rllib-ppo: join this Ray cluster")
    train.add_argument(
        "--resume",
        metavar="DIR",
        help="go on training the model directory DIR for --timesteps more, from its latest "
        "model or checkpoint, with the same settings (written back into DIR)",
    )
    add_progress(train)
    train.add_argument(
        "--param",
        action="append",
        default=[],
        type=param,
        metavar="KEY=VALUE",
        help="algorithm setting, e.g. learning_rate=0.0003 (repeatable)",
    )
    train.set_defaults(func=_train)
