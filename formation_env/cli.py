"""The ``formation-env`` command line.

Subcommands:

* ``graph SCENARIO [--leader NAME] [--objective individual|social] [--json]``:
  the control graph and monitoring multi-graph, as a table or as the JSON
  object the README's *Scenario format* section describes.
* ``presets``: list the presets; ``show PRESET``: print a preset's YAML.
* ``draw SCENARIO -o graph.png``: draw the control graph.
* ``demo [--out results]``: the control graphs of every thesis preset.
* ``run --policy dynamic --scenario aibo-diamond --course straight-6m
  [--fault SPEC ...] [--message-loss P] [--seed N] [--video out.mp4] [--json]``:
  one episode of a scripted policy, and its metrics.
* ``evaluate --experiment fixed|switching|courses|heterogeneous|all [--trials 15]
  [--seed 0] [--workers N] [--backend local|ray] [--ray-address ADDR] [--out results]``:
  re-run the thesis's experiments and write ``<out>/<experiment>/`` (rows,
  ``summary.json``, figures, ``report.md``).
* ``train --algo maskable-ppo|ppo|rllib-ppo --scenario aibo-diamond --timesteps N
  [--out models] [--seed 0] [--big-loss 4] [--param KEY=VALUE]``: train a
  learned target-reassignment policy (the ``rl`` / ``distributed`` extras).
* ``compare --policies static,dynamic,random,nearest,models/X [--scenario]
  [--trials 15] [--out results/compare]``: learned against scripted
  reassignment on held-out seeds, with the evaluation's statistics.

``SCENARIO`` is a scenario file (YAML or JSON) or a preset name. Bad input ends
with exit status 2 and one line on standard error naming the offending field.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from formation_env.errors import ScenarioError
from formation_env.graphs.export import format_exact
from formation_env.scenario_io import resolve_scenario

__all__ = ["main"]

PROG = "formation-env"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(r[c]) for r in [header, *rows]) for c in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    return "\n".join(lines)


def _graph(args: argparse.Namespace) -> int:
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.export import control_graph_to_json
    from formation_env.graphs.multigraph import monitoring_multigraph

    scenario = resolve_scenario(args.scenario)
    objective = args.objective or scenario.objective
    mg = monitoring_multigraph(scenario)
    graph = control_graph(mg, args.leader, objective)
    if args.json:
        print(json.dumps(control_graph_to_json(graph)))
        return 0
    unit = scenario.length_unit
    chosen = "given" if (args.leader or scenario.leader) else "selected"
    print(
        f"{scenario.name}: leader {graph.leader_name} ({chosen}), objective {objective}, "
        f"total cost {format_exact(graph.total_cost)}"
    )
    print()
    rows = [
        [
            e.follower,
            e.target,
            e.sensor,
            format_exact(e.weight),
            format_exact(e.path_cost),
            str(e.hops),
            f"{e.separation:.2f}",
            f"{e.bearing:.2f}",
        ]
        for e in graph.edges()
    ]
    header = [
        "follower",
        "target",
        "sensor",
        "weight",
        "path cost",
        "hops",
        f"separation ({unit})",
        "bearing (deg)",
    ]
    print(_table(rows, header))
    print()
    print(f"monitoring multi-graph: {mg.num_edges} edges")
    edges = [[e.source, e.target, e.sensor, format_exact(e.weight)] for e in mg.edges()]
    print(_table(edges, ["source", "target", "sensor", "weight"]))
    return 0


def _presets(args: argparse.Namespace) -> int:
    from formation_env.presets import describe, preset_names

    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name.ljust(width)}  {describe(name)}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from formation_env.presets import preset
    from formation_env.scenario_io import scenario_to_yaml

    sys.stdout.write(scenario_to_yaml(preset(args.preset)))
    return 0


def _draw(args: argparse.Namespace) -> int:
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.drawing import save_drawing
    from formation_env.graphs.multigraph import monitoring_multigraph

    scenario = resolve_scenario(args.scenario)
    output = Path(args.output)
    if output.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ScenarioError(
            "--output", f"expected a .png, .pdf or .svg file name, got {args.output!r}"
        )
    if not output.parent.exists():
        raise ScenarioError("--output", f"directory {str(output.parent)!r} does not exist")
    graph = control_graph(
        monitoring_multigraph(scenario), args.leader, args.objective or scenario.objective
    )
    save_drawing(graph, output, coverage=args.coverage, multigraph_edges=args.multigraph)
    print(f"wrote {output}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from formation_env.graphs.gallery import write_preset_graphs

    out = Path(args.out) / "graphs"
    index = write_preset_graphs(out, draw=not args.no_draw)
    print(f"wrote the control graphs of the thesis presets to {out}/ (see {index})")
    return 0


def _param(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE read as JSON when it parses (numbers, true), else text."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def _run(args: argparse.Namespace) -> int:
    from formation_env.baselines.episode import METRIC_KEYS
    from formation_env.baselines.run import run_scripted

    if args.video is not None and Path(args.video).suffix.lower() not in (".mp4", ".gif"):
        raise ScenarioError("--video", f"expected a .mp4 or .gif file, got {args.video!r}")
    result = run_scripted(
        args.policy,
        args.scenario,
        args.course,
        faults=args.fault,
        message_loss=args.message_loss,
        latency=args.latency,
        seed=args.seed,
        big_loss=args.big_loss,
        max_cycles=args.max_cycles,
        video=args.video,
        policy_params=dict(args.param),
    )
    if args.json:
        header = {"policy": args.policy, "scenario": args.scenario, "course": args.course}
        print(json.dumps({**header, **result.to_json()}))
        return 0
    ending = "finished the course" if result.finished else "truncated"
    print(
        f"{args.policy} on {args.scenario} / {args.course or 'default course'}, seed {args.seed}: "
        f"{ending} after {result.steps} steps; leader {result.leader}"
    )
    rows = [[k, f"{result.metrics[k]:.2f}"] for k in METRIC_KEYS]
    print(_table(rows, ["metric", "value"]))
    if args.video:
        print(f"wrote {args.video}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from formation_env.evaluation.evaluate import evaluate

    reports = evaluate(
        args.experiment,
        trials=args.trials,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        out=args.out,
        progress=not args.no_progress,
        figures=not args.no_figures,
        sweep=args.sweep,
    )
    for name, report in reports.items():
        print(f"{name}: wrote {report.parent}/ (report: {report})")
    return 0


def _whole_numbers(text: str, option: str) -> list[int]:
    """``"4,20,40"`` as ``[4, 20, 40]``; anything else is an error naming ``option``."""
    try:
        numbers = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ScenarioError(option, f"expected whole numbers, got {text!r}") from None
    if not numbers:
        raise ScenarioError(option, "names no number")
    return numbers


def _train(args: argparse.Namespace) -> int:
    from formation_env.learning import train

    thresholds = _whole_numbers(args.big_loss, "--big-loss")
    env = {
        "big_loss": thresholds[0] if len(thresholds) == 1 else thresholds,
        "noise": args.noise,
        "decision_interval": args.decision_interval,
        "max_cycles": args.max_cycles,
    }
    folder = train(
        args.algo,
        args.scenario,
        args.course,
        timesteps=args.timesteps,
        out=args.out,
        name=args.name,
        seed=args.seed,
        env=env,
        progress=not args.no_progress,
        ray_address=args.ray_address,
        **dict(args.param),
    )
    print(f"wrote the model to {folder}/")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from formation_env.evaluation.compare import compare

    thresholds = _whole_numbers(args.thresholds, "--thresholds")
    report = compare(
        args.policies.split(","),
        args.scenario,
        args.course,
        trials=args.trials,
        seed=args.seed,
        thresholds=thresholds,
        noise=args.noise,
        max_cycles=args.max_cycles,
        focus=args.focus,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        out=args.out,
        progress=not args.no_progress,
        figures=not args.no_figures,
    )
    print(f"wrote {report.parent}/ (report: {report})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``formation-env``."""
    parser = _Parser(prog=PROG, description="Robust multi-robot formations (thesis tools).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    graph = sub.add_parser("graph", help="compute the control graph of a scenario or preset")
    graph.add_argument("scenario", help="scenario file (YAML/JSON) or preset name")
    graph.add_argument("--leader", help="leader name (default: the scenario's, else selected)")
    graph.add_argument(
        "--objective", choices=["individual", "social"], help="default: the scenario's"
    )
    graph.add_argument(
        "--json", action="store_true", help="print the JSON object of the format document"
    )
    graph.set_defaults(func=_graph)

    presets = sub.add_parser("presets", help="list the presets")
    presets.set_defaults(func=_presets)

    show = sub.add_parser("show", help="print a preset as YAML")
    show.add_argument("preset")
    show.set_defaults(func=_show)

    draw = sub.add_parser("draw", help="draw the control graph to an image")
    draw.add_argument("scenario", help="scenario file (YAML/JSON) or preset name")
    draw.add_argument("-o", "--output", required=True, help="image file (.png, .pdf or .svg)")
    draw.add_argument("--leader")
    draw.add_argument("--objective", choices=["individual", "social"])
    draw.add_argument("--coverage", action="store_true", help="draw the sensors' coverage wedges")
    draw.add_argument("--multigraph", action="store_true", help="draw the multi-graph underneath")
    draw.set_defaults(func=_draw)

    demo = sub.add_parser("demo", help="write the control graphs of every thesis preset")
    demo.add_argument("--out", default="results", help="output directory (default: results)")
    demo.add_argument("--no-draw", action="store_true", help="JSON and index only, no drawings")
    demo.set_defaults(func=_demo)

    run = sub.add_parser("run", help="run one episode of a scripted policy and print its metrics")
    run.add_argument(
        "--policy",
        default="dynamic",
        help="fixed, static, dynamic, dynamic-ack or centralized (default: dynamic)",
    )
    run.add_argument("--scenario", default="aibo-diamond", help="preset name or scenario file")
    run.add_argument(
        "--course", help="straight-6m, turns, obstacles or pillars (default: the scenario's)"
    )
    run.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="KIND:ROBOT[/SENSOR][:ANGLE][@START[+DURATION]], e.g. stuck-pan:Shayke:60 "
        "(repeatable; kinds: stuck-pan, blind, dead-sensor, mute)",
    )
    run.add_argument("--message-loss", type=float, default=0.0, help="per-receiver loss, [0, 1]")
    run.add_argument("--latency", type=int, default=1, help="message latency in steps")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--big-loss", type=int, help="lost frames that start a switch (default 11)")
    run.add_argument("--max-cycles", type=int, default=1500, help="steps before truncation")
    run.add_argument("--video", help="write the episode to this .mp4 or .gif")
    run.add_argument(
        "--param",
        action="append",
        default=[],
        type=_param,
        metavar="KEY=VALUE",
        help="controller gain or protocol setting, e.g. timeout=15 (repeatable)",
    )
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.set_defaults(func=_run)

    evaluate = sub.add_parser(
        "evaluate", help="re-run the thesis's experiments and write tables, figures and a report"
    )
    evaluate.add_argument(
        "--experiment",
        default="all",
        help="fixed, switching, courses, heterogeneous, a comma-separated list, or all "
        "(default: all)",
    )
    evaluate.add_argument("--trials", type=int, default=15, help="trials per condition")
    evaluate.add_argument(
        "--seed", type=int, default=0, help="seed of each condition's first trial"
    )
    evaluate.add_argument("--workers", type=int, default=1, help="parallel processes (or Ray CPUs)")
    evaluate.add_argument("--backend", default="local", help="local or ray (default: local)")
    evaluate.add_argument("--ray-address", help="join this Ray cluster (default: start one)")
    evaluate.add_argument("--out", default="results", help="output directory (default: results)")
    evaluate.add_argument("--no-progress", action="store_true", help="no progress bar")
    evaluate.add_argument("--no-figures", action="store_true", help="no PNG figures")
    evaluate.add_argument(
        "--sweep",
        help="noise: run every trial under each model of the pre-registered noise family and "
        "give each verdict its robustness",
    )
    evaluate.set_defaults(func=_evaluate)

    train = sub.add_parser("train", help="train a learned target-reassignment policy")
    train.add_argument("--algo", required=True, help="maskable-ppo, ppo or rllib-ppo")
    train.add_argument("--scenario", default="aibo-diamond", help="preset name or scenario file")
    train.add_argument("--course", help="course name (default: the scenario's)")
    train.add_argument("--timesteps", type=int, default=50_000, help="decisions to train on")
    train.add_argument("--out", default="models", help="parent of the model directory")
    train.add_argument("--name", help="model directory name (default: ALGO-SCENARIO-SEED)")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument(
        "--big-loss",
        default="4",
        help="lost frames that make a decision; a list such as 4,20,40 draws one per episode",
    )
    train.add_argument(
        "--noise", default="blob-bursts", help="detection noise: default, blob-bursts"
    )
    train.add_argument("--decision-interval", type=int, help="also decide every N steps")
    train.add_argument("--max-cycles", type=int, default=3000, help="env steps per episode")
    train.add_argument("--ray-address", help="rllib-ppo: join this Ray cluster")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.add_argument(
        "--param",
        action="append",
        default=[],
        type=_param,
        metavar="KEY=VALUE",
        help="algorithm setting, e.g. learning_rate=0.0003 (repeatable)",
    )
    train.set_defaults(func=_train)

    compare = sub.add_parser("compare", help="compare learned and scripted reassignment")
    compare.add_argument(
        "--policies",
        required=True,
        help="comma-separated: scripted policies (static, dynamic, ...), choosers (keep, "
        "random, nearest, cost) and model directories",
    )
    compare.add_argument("--scenario", default="aibo-diamond")
    compare.add_argument("--course", help="course name (default: the scenario's)")
    compare.add_argument("--trials", type=int, default=15, help="trials per policy and threshold")
    compare.add_argument("--seed", type=int, default=1_000_000, help="first held-out seed")
    compare.add_argument("--thresholds", default="4,20,40", help="big-loss thresholds, frames")
    compare.add_argument("--noise", default="blob-bursts")
    compare.add_argument("--max-cycles", type=int, default=3000)
    compare.add_argument("--focus", help="a robot whose per-robot measures get columns")
    compare.add_argument("--workers", type=int, default=1)
    compare.add_argument("--backend", default="local", help="local or ray")
    compare.add_argument("--ray-address")
    compare.add_argument("--out", default="results/compare")
    compare.add_argument("--no-progress", action="store_true")
    compare.add_argument("--no-figures", action="store_true")
    compare.set_defaults(func=_compare)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.func(args)
    except ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    return status


if __name__ == "__main__":
    sys.exit(main())
