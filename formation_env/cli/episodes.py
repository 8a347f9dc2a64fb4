"""The ``run`` subcommand: one episode of a scripted policy or a trained model."""

from __future__ import annotations

import argparse
from typing import Any

from formation_env.cli.common import (
    add_seed,
    as_param_error,
    json_text,
    param,
    table,
    value_text,
)
from formation_env.errors import ScenarioError

__all__ = ["add_episode_commands"]


def _run(args: argparse.Namespace) -> int:
    from formation_env.baselines.episode import METRIC_KEYS
    from formation_env.baselines.policy import POLICIES
    from formation_env.baselines.run import run_scripted
    from formation_env.learning import model_directory

    view = _view(args)
    common: dict[str, Any] = {
        "faults": args.fault,
        "message_loss": args.message_loss,
        "latency": args.latency,
        "seed": args.seed,
        "big_loss": args.big_loss,
        "max_cycles": args.max_cycles,
        "video": args.video,
    }
    if args.policy in POLICIES:
        try:
            result = run_scripted(
                args.policy,
                args.scenario or "aibo-diamond",
                args.course,
                noise=args.noise or "default",
                policy_params=dict(args.param),
                **common,
                **view,
            )
        except ScenarioError as error:
            raise as_param_error(error, args.param) from None
    elif model_directory(args.policy) is not None:
        from formation_env.learning.episode import run_learned

        if args.param:
            raise ScenarioError("--param", "sets scripted policies' gains, not a model's")
        result = run_learned(
            args.policy, args.scenario, args.course, noise=args.noise, **common, **view
        )
    else:
        raise ScenarioError(
            "--policy",
            f"unknown policy {args.policy!r}; expected one of {', '.join(POLICIES)}, "
            "a model directory or its model.zip",
        )
    if args.json:
        print(json_text({"policy": args.policy, **result.to_json()}))
        return 0
    ending = "finished the course" if result.finished else "truncated"
    print(
        f"{args.policy} on {result.scenario} / {result.course}, seed {result.seed}: "
        f"{ending} after {result.steps} steps; leader {result.leader}"
    )
    rows = [[k, value_text(result.metrics[k])] for k in METRIC_KEYS]
    print(table(rows, ["metric", "value"]))
    if args.video:
        print(f"wrote {args.video}")
    return 0


def _view(args: argparse.Namespace) -> dict[str, Any]:
    """The env options of ``--camera`` and ``--labels`` that were given, checked."""
    from formation_env.envs.camera import CAMERA_MODES
    from formation_env.envs.labels import LABEL_MODES

    view: dict[str, Any] = {}
    for option, value, modes, name in (
        ("--camera", args.camera, CAMERA_MODES, "render_camera"),
        ("--labels", args.labels, LABEL_MODES, "render_labels"),
    ):
        if value is None:
            continue
        if value not in modes:
            raise ScenarioError(option, f"must be one of {', '.join(modes)}, got {value!r}")
        view[name] = value
    return view


def add_episode_commands(sub: Any) -> None:
    """Add ``run`` to the subparsers ``sub``."""
    run = sub.add_parser(
        "run", help="run one episode of a scripted policy or a trained model; print its metrics"
    )
    run.add_argument(
        "--policy",
        default="dynamic",
        help="fixed, static, dynamic, dynamic-diagnose, dynamic-ack, centralized, or a model "
        "directory (or its model.zip) written by train",
    )
    run.add_argument(
        "--scenario",
        help="preset name or scenario file (default: aibo-diamond; a model's own scenario)",
    )
    run.add_argument(
        "--course", help="straight-6m, turns, obstacles or pillars (default: the scenario's)"
    )
    run.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="KIND:ROBOT[/SENSOR][:ANGLE][@START[+DURATION]], e.g. stuck-pan:Shayke:60 "
        "or colour-blind:ROBOT[/SENSOR]:COLOUR (repeatable; kinds: stuck-pan, blind, "
        "dead-sensor, mute, colour-blind)",
    )
    run.add_argument(
        "--message-loss", type=float, default=0.0, help="per-receiver message loss, in [0, 1]"
    )
    run.add_argument("--latency", type=int, default=1, help="message latency, steps")
    add_seed(run, 0, "seed of the episode, a whole number >= 0")
    run.add_argument(
        "--noise",
        help="detection noise: default, blob-bursts, blob-near, blob-independent, view-edge, "
        "pan-limited (default: default; a model's training noise)",
    )
    run.add_argument(
        "--big-loss",
        type=int,
        help="lost frames that start a switch (default: 11; a model's training threshold)",
    )
    run.add_argument("--max-cycles", type=int, default=1500, help="steps before truncation")
    run.add_argument(
        "--video", help="write the episode to this .mp4 or .gif (directories are created)"
    )
    run.add_argument(
        "--camera",
        help="the video's view: follow (the team, zoomed in, with a mini-map; the default) or "
        "arena (the whole arena)",
    )
    run.add_argument(
        "--labels",
        help="robots named in the video: all (the default, where names fit), key (the leader, "
        "lost and faulty robots) or none",
    )
    run.add_argument(
        "--param",
        action="append",
        default=[],
        type=param,
        metavar="KEY=VALUE",
        help="controller gain or protocol setting of a scripted policy, e.g. timeout=15 "
        "(repeatable)",
    )
    run.add_argument(
        "--json", action="store_true", help="print one JSON object (the same facts as the text)"
    )
    run.set_defaults(func=_run)
