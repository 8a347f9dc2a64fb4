"""MkDocs hook: replace ``<!-- generated: NAME -->`` markers with tables built from the code.

The observation and state tables come from :mod:`formation_env.envs.layout`
(the table the env builds its spaces and vectors from), the action table from
the default limits of :class:`formation_env.world.config.Dynamics`, and the
command-line reference from :func:`formation_env.cli.build_parser`, so the
pages cannot drift from the code. An unknown marker fails the build.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

# The pages describe this checkout's code, whatever copy of the package is installed.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

_MARKER = re.compile(r"<!-- generated: ([a-z-]+) -->")

# Column k of an action in [-1, 1] is scaled by this limit of the robot's type
# (formation_env.kernels.drive.split_commands).
_ACTION = (
    (
        "forward",
        "max_speed",
        "m/s",
        "forward (negative: backward) speed; a robot whose type says `reverse: false`"
        " stops instead of reversing",
    ),
    ("turn", "max_turn_rate", "rad/s", "turn rate, positive to the left"),
    ("pan", "max_pan_rate", "rad/s", "pan rate of the active sensor"),
)


def _number(value: float) -> str:
    return f"{value:g}" if math.isfinite(value) else str(value)


def observation_table() -> str:
    """The per-agent observation vector, one row per index, with bounds and units."""
    from formation_env.envs.layout import OBSERVATION

    rows = ["| index | name | low | high | unit | meaning |", "|---|---|---|---|---|---|"]
    rows += [
        f"| {i} | `{f.name}` | {_number(f.low)} | {_number(f.high)} | {f.unit} | {f.meaning} |"
        for i, f in enumerate(OBSERVATION)
    ]
    return "\n".join(rows)


def state_table() -> str:
    """The per-robot block of the global state."""
    from formation_env.envs.layout import STATE_PER_ROBOT

    rows = ["| offset in the robot's block | value |", "|---|---|"]
    rows += [f"| {k} | {name} |" for k, name in enumerate(STATE_PER_ROBOT)]
    return "\n".join(rows)


def action_table() -> str:
    """The per-agent action, with each column's default limit."""
    from formation_env.world.config import Dynamics

    defaults = {f.name: f.default for f in dataclasses.fields(Dynamics)}
    rows = ["| index | name | times | default limit | meaning |", "|---|---|---|---|---|"]
    for k, (name, limit, unit, meaning) in enumerate(_ACTION):
        value = defaults[limit]
        assert isinstance(value, float)
        rows.append(f"| {k} | `{name}` | `{limit}` | {value:.4g} {unit} | {meaning} |")
    return "\n".join(rows)


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_reference() -> str:
    """Every subcommand's help text, as ``formation-env SUBCOMMAND --help`` prints it."""
    from formation_env.cli import build_parser

    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal width
    try:
        parser = build_parser()
        parts = ["```text", parser.format_help().rstrip(), "```"]
        for name, sub in _subcommands(parser).items():
            parts += ["", f"### {name}", "", "```text", sub.format_help().rstrip(), "```"]
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved
    return "\n".join(parts)


GENERATORS: dict[str, Callable[[], str]] = {
    "observation": observation_table,
    "state": state_table,
    "action": action_table,
    "cli": cli_reference,
}


def expand(markdown: str) -> str:
    """``markdown`` with every marker replaced by its generated text.

    Raises:
        KeyError: A marker names no generator.
    """
    return _MARKER.sub(lambda m: GENERATORS[m.group(1)](), markdown)


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """MkDocs event: expand the markers of every page."""
    return expand(markdown)
