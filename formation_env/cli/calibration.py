"""The ``calibrate`` subcommand: fit a scenario's costs to the simulated world and report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from formation_env.arguments import check_whole
from formation_env.cli.common import add_progress, add_seed, progress
from formation_env.errors import ScenarioError
from formation_env.files import check_output, new_file

__all__ = ["add_calibration_commands", "report_path"]

_SUFFIXES = (".yaml", ".yml", ".json")


def report_path(out: Path) -> Path:
    """The default report of ``--out S-calibrated.yaml``: ``S-calibrated-report.md`` beside it."""
    return out.with_name(f"{out.stem}-report.md")


def _checked(args: argparse.Namespace) -> dict[str, Any]:
    """Every option checked before any work; returns the paths and the parsed lists."""
    from formation_env.baselines import POLICIES
    from formation_env.scenario_io import resolve_scenario
    from formation_env.world.courses import course, course_names
    from formation_env.world.noise import noise_model

    out = Path(args.out)
    if out.suffix.lower() not in _SUFFIXES:
        raise ScenarioError("--out", f"expected a .yaml, .yml or .json file, got {args.out!r}")
    report = Path(args.report) if args.report else report_path(out)
    if report.suffix.lower() != ".md":
        raise ScenarioError("--report", f"expected a .md file, got {str(report)!r}")
    if report.absolute() == out.absolute():
        raise ScenarioError("--report", "must not be the --out file")
    check_output(out, "--out", directory=False)
    check_output(report, "--report", directory=False)
    check_output(report.with_suffix(".json"), "--report", directory=False)
    noise_model(args.noise)
    check_whole(args.frames, "--frames")
    check_whole(args.points, "--points")
    check_whole(args.split, "--split")
    check_whole(args.workers, "--workers")
    check_whole(args.max_cycles, "--max-cycles")
    if args.trials != 0:
        check_whole(args.trials, "--trials", minimum=2)
    if args.policy not in POLICIES:
        raise ScenarioError("--policy", f"must be one of {list(POLICIES)}, got {args.policy!r}")
    courses = course_names() if args.courses is None else args.courses.split(",")
    for name in courses:
        course(name)
    return {
        "scenario": resolve_scenario(args.scenario),
        "out": out,
        "report": report,
        "courses": courses,
    }


def _calibrate(args: argparse.Namespace) -> int:
    from formation_env.calibration import calibrate, compare_scenarios
    from formation_env.calibration.report import write_report
    from formation_env.scenario_io import save_scenario

    checked = _checked(args)
    result = calibrate(
        checked["scenario"],
        args.noise,
        frames=args.frames,
        points=args.points,
        seed=args.seed,
        split=args.split,
    )
    comparison = None
    if args.trials:
        comparison = compare_scenarios(
            result.original,
            result.scenario,
            courses=checked["courses"],
            trials=args.trials,
            seed=args.seed,
            noise=args.noise,
            policy=args.policy,
            max_cycles=args.max_cycles,
            workers=args.workers,
            progress=progress(args),
        )
    out = checked["out"]
    with new_file(out, "--out") as scenario_file:
        save_scenario(result.scenario, scenario_file)
        report, data = write_report(result, comparison, checked["report"], "--report")
    print(f"wrote {out} (report: {report}, data: {data})")
    for row in comparison.rows if comparison else ():
        change = f"calibrated - hand-made {row.difference:+.3g}"
        print(f"{row.course}: {row.metric} {row.verdict} ({change})")
    return 0


def add_calibration_commands(sub: Any) -> None:
    """Add ``calibrate`` to the subparsers ``sub``."""
    calibrate = sub.add_parser(
        "calibrate",
        help="fit a scenario's cost tables to the simulated world's detection rates "
        "(cost = -ln p) and compare the control graphs in episodes",
    )
    calibrate.add_argument(
        "--scenario", default="aibo-diamond", help="preset name or scenario file"
    )
    calibrate.add_argument(
        "--out", required=True, help="calibrated scenario file to write (.yaml, .yml or .json)"
    )
    calibrate.add_argument(
        "--report",
        help="Markdown report to write, with its data as JSON beside it "
        "(default: OUT's name with -report.md)",
    )
    calibrate.add_argument(
        "--noise",
        default="default",
        help="detection noise of the world: default, blob-bursts, blob-near, "
        "blob-independent, view-edge, pan-limited",
    )
    calibrate.add_argument("--frames", type=int, default=200, help="frames per grid cell")
    calibrate.add_argument("--points", type=int, default=3, help="sample points per table row")
    calibrate.add_argument(
        "--split",
        type=int,
        default=1,
        help="cut every finite distance row into this many equal rows before fitting",
    )
    calibrate.add_argument(
        "--trials",
        type=int,
        default=10,
        help="seeds per scenario and course in the comparison (0: no episodes)",
    )
    calibrate.add_argument(
        "--courses", help="comma-separated course names (default: every built-in course)"
    )
    calibrate.add_argument(
        "--policy", default="fixed", help="scripted policy of the comparison's episodes"
    )
    calibrate.add_argument("--max-cycles", type=int, default=3000, help="env steps per episode")
    add_seed(
        calibrate, 0, "seed of the first probe call and the first episode, a whole number >= 0"
    )
    calibrate.add_argument(
        "--workers", type=int, default=1, help="parallel processes running the episodes"
    )
    add_progress(calibrate)
    calibrate.set_defaults(func=_calibrate)
