"""The ``formation-env`` command line.

Subcommands:

* ``graph SCENARIO [--leader NAME] [--objective individual|social] [--json]``:
  the control graph and monitoring multi-graph, as a table or as the JSON
  object the README's *Scenario format* section describes.
* ``presets``: list the presets and robot types; ``show NAME``: print a
  preset's YAML, or a robot type's (as in a scenario's ``robot_types``).
* ``draw SCENARIO -o graph.png``: draw the control graph.
* ``demo [--out results]``: the control graphs of every thesis preset.
* ``run --policy dynamic|models/X --scenario aibo-diamond --course straight-6m
  [--fault SPEC ...] [--message-loss P] [--noise NAME] [--seed N] [--video out.mp4]
  [--json]``: one episode of a scripted policy or a trained model, and its metrics.
* ``evaluate --experiment fixed|switching|courses|heterogeneous|all [--trials 15]
  [--seed 0] [--workers N] [--backend local|ray] [--ray-address ADDR] [--out results]``:
  re-run the thesis's experiments and write ``<out>/<experiment>/`` (rows,
  ``summary.json``, figures, ``report.md``).
* ``train --algo maskable-ppo|ppo|rllib-ppo --scenario aibo-diamond --timesteps N
  [--out models] [--seed 0] [--big-loss 4] [--param KEY=VALUE] [--overwrite]``: train a
  learned target-reassignment policy (the ``rl`` / ``distributed`` extras).
* ``compare --policies static,dynamic,random,nearest,models/X [--scenario]
  [--trials 15] [--out results/compare]``: learned against scripted
  reassignment on held-out seeds, with the evaluation's statistics.
* ``tasks [--json]``: the reassignment task suite; ``leaderboard --tasks all
  --policies static,dynamic,nearest,models/X [--trials 30] [--out
  results/leaderboard]``: every policy on every task, against the task's best
  scripted policy.
* ``calibrate --scenario aibo-diamond --out calibrated.yaml [--noise NAME] [--frames 200]
  [--trials 10] [--report PATH]``: fit the sensor tables to the world's detection rates
  (cost = -ln p), write the calibrated scenario and a report comparing both control graphs.

``SCENARIO`` is a scenario file (YAML or JSON) or a preset name. Bad input
(and an output that cannot be written) ends with exit status 2 and one line
on standard error naming the offending field; Ctrl-C stops the workers,
removes what was half-written and ends with exit status 130 and one line.
Missing output directories are created; nothing is left behind on failure.
The modules of this package group the subcommands by concept.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from formation_env.cli.calibration import add_calibration_commands
from formation_env.cli.common import PROG, Parser
from formation_env.cli.episodes import add_episode_commands
from formation_env.cli.evaluation import add_evaluation_commands
from formation_env.cli.graphs import add_graph_commands
from formation_env.cli.training import add_training_commands
from formation_env.errors import ScenarioError
from formation_env.interrupts import kept_interrupts

__all__ = ["PROG", "build_parser", "main"]

INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT), as shells report it."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``formation-env`` (the CLI reference is generated from it)."""
    from formation_env import __version__

    parser = Parser(prog=PROG, description="Robust multi-robot formations (thesis tools).")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", required=True, parser_class=Parser
    )
    add_graph_commands(sub)
    add_episode_commands(sub)
    add_evaluation_commands(sub)
    add_training_commands(sub)
    add_calibration_commands(sub)
    for command in sub.choices.values():
        options = {o for action in command._actions for o in action.option_strings}
        command.set_defaults(options=frozenset(options))
    return parser


def _as_option(error: ScenarioError, options: frozenset[str]) -> ScenarioError:
    """``error`` with its field named as the command's option (``out`` as ``--out``), if one."""
    option = f"--{error.field.replace('_', '-')}"
    if error.field.startswith("-") or option not in options:
        return error
    return ScenarioError(option, str(error).removeprefix(f"{error.field}: "))


def _fail(message: str, status: int = 2) -> int:
    print(f"{PROG}: {message}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (2: bad input, 130: interrupted).

    Without arguments it prints the usage and returns 2.
    """
    options: frozenset[str] = frozenset()
    try:
        parser = build_parser()
        arguments = list(sys.argv[1:] if argv is None else argv)
        if not arguments:
            parser.print_help()
            return 2
        args = parser.parse_args(arguments)
        options = args.options
        with kept_interrupts():
            status: int = args.func(args)
    except ScenarioError as error:
        return _fail(f"error: {_as_option(error, options)}")
    except BrokenPipeError:
        return 0
    except OSError as error:
        where = f"{error.filename}: " if error.filename else ""
        return _fail(f"error: {where}{error.strerror or error}")
    except KeyboardInterrupt:
        return _fail("interrupted", INTERRUPTED)
    return status
