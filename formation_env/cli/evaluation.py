"""The evaluation subcommands: ``evaluate``, ``compare``, ``tasks`` and ``leaderboard``.

``evaluate`` re-runs the thesis's experiments; ``compare`` and ``leaderboard`` score
reassignment policies (the latter on the task suite of :mod:`formation_env.tasks`).
"""

from __future__ import annotations

import argparse
from typing import Any

from formation_env.cli.common import add_progress, add_seed, progress, whole_numbers

__all__ = ["add_evaluation_commands"]

_BACKEND_HELP = "local (processes) or ray"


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
        progress=progress(args),
        figures=not args.no_figures,
        sweep=args.sweep,
        videos=not args.no_videos,
    )
    for name, report in reports.items():
        print(f"{name}: wrote {report.parent}/ (report: {report})")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from formation_env.evaluation.compare import compare

    report = compare(
        args.policies.split(","),
        args.scenario,
        args.course,
        trials=args.trials,
        seed=args.seed,
        thresholds=whole_numbers(args.thresholds, "--thresholds"),
        noise=args.noise,
        max_cycles=args.max_cycles,
        focus=args.focus,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        out=args.out,
        progress=progress(args),
        figures=not args.no_figures,
        videos=not args.no_videos,
    )
    print(f"wrote {report.parent}/ (report: {report})")
    return 0


def _tasks(args: argparse.Namespace) -> int:
    import json

    from formation_env.tasks import TASKS

    if args.json:
        print(json.dumps([t.describe() for t in TASKS.values()], indent=1))
        return 0
    for t in TASKS.values():
        setting = [f"{t.scenario} on {t.course}", f"noise {t.noise}", f"big loss {t.big_loss}"]
        setting += [f"fault {f}" for f in t.faults]
        setting += [f"{int(t.message_loss * 100)}% messages lost"] if t.message_loss else []
        setting += [f"{robot} wears {colour}" for robot, colour in t.markers]
        print(f"{t.name}: {t.title}")
        print(f"  {'; '.join(setting)}")
        print(f"  why: {t.why}")
    return 0


def _leaderboard(args: argparse.Namespace) -> int:
    from formation_env.evaluation.leaderboard import DEFAULT_POLICIES, leaderboard

    report = leaderboard(
        args.tasks,
        args.policies.split(",") if args.policies is not None else DEFAULT_POLICIES,
        trials=args.trials,
        seed=args.seed,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        out=args.out,
        progress=progress(args),
        figures=not args.no_figures,
    )
    print(f"wrote {report.parent}/ (table: {report})")
    return 0


def _add_workers(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--workers", type=int, default=1, help="parallel processes (or Ray CPUs) running trials"
    )
    parser.add_argument("--backend", default="local", help=_BACKEND_HELP)
    parser.add_argument("--ray-address", help="join this Ray cluster (default: start one)")


def add_evaluation_commands(sub: Any) -> None:
    """Add ``evaluate``, ``compare``, ``tasks`` and ``leaderboard`` to the subparsers ``sub``."""
    evaluate = sub.add_parser(
        "evaluate", help="re-run the thesis's experiments and write tables, figures and a report"
    )
    evaluate.add_argument(
        "--experiment",
        default="all",
        help="fixed, switching, courses, heterogeneous, a comma-separated list, or all",
    )
    evaluate.add_argument("--trials", type=int, default=15, help="trials per condition")
    add_seed(evaluate, 0, "seed of each condition's first trial, a whole number >= 0")
    _add_workers(evaluate)
    evaluate.add_argument(
        "--out",
        default="results",
        help="output directory; OUT/EXPERIMENT/ is replaced when complete",
    )
    add_progress(evaluate)
    evaluate.add_argument("--no-figures", action="store_true", help="no PNG figures")
    evaluate.add_argument(
        "--no-videos",
        action="store_true",
        help="no animation of each condition's median trial (GIFs under animations/)",
    )
    evaluate.add_argument(
        "--sweep",
        help="noise: run every trial under each model of the pre-registered noise family and "
        "give each verdict its robustness",
    )
    evaluate.set_defaults(func=_evaluate)

    compare = sub.add_parser("compare", help="compare learned and scripted reassignment")
    compare.add_argument(
        "--policies",
        required=True,
        help="comma-separated: scripted policies (static, dynamic, ...), choosers (keep, "
        "random, nearest, cost) and model directories (or their model.zip)",
    )
    compare.add_argument("--scenario", default="aibo-diamond", help="preset name or scenario file")
    compare.add_argument("--course", help="course name (default: the scenario's)")
    compare.add_argument("--trials", type=int, default=15, help="trials per policy and threshold")
    add_seed(compare, 1_000_000, "first held-out seed, a whole number >= 0")
    compare.add_argument(
        "--thresholds", default="4,20,40", help="big-loss thresholds, frames, comma-separated"
    )
    compare.add_argument(
        "--noise",
        default="blob-bursts",
        help="detection noise: default, blob-bursts, blob-near, blob-independent, view-edge, "
        "pan-limited",
    )
    compare.add_argument("--max-cycles", type=int, default=3000, help="env steps per episode")
    compare.add_argument("--focus", help="a robot whose per-robot measures get columns")
    _add_workers(compare)
    compare.add_argument(
        "--out", default="results/compare", help="output directory (replaced when complete)"
    )
    add_progress(compare)
    compare.add_argument("--no-figures", action="store_true", help="no PNG figures")
    compare.add_argument(
        "--no-videos",
        action="store_true",
        help="no animation of each condition's median trial (GIFs under animations/)",
    )
    compare.set_defaults(func=_compare)

    tasks = sub.add_parser("tasks", help="list the reassignment tasks the leaderboard runs")
    tasks.add_argument("--json", action="store_true", help="print the tasks as JSON")
    tasks.set_defaults(func=_tasks)

    board = sub.add_parser(
        "leaderboard", help="score reassignment policies on the task suite (held-out seeds)"
    )
    board.add_argument("--tasks", default="all", help="comma-separated task names, or all")
    board.add_argument(
        "--policies",
        help="comma-separated: scripted policies, choosers and model directories "
        "(default: static, dynamic, dynamic-diagnose, cost, nearest and random)",
    )
    board.add_argument("--trials", type=int, default=30, help="episodes per task and policy")
    add_seed(board, 1_000_000, "first held-out seed, a whole number >= 0")
    _add_workers(board)
    board.add_argument(
        "--out", default="results/leaderboard", help="output directory (replaced when complete)"
    )
    add_progress(board)
    board.add_argument("--no-figures", action="store_true", help="no PNG figure")
    board.set_defaults(func=_leaderboard)
