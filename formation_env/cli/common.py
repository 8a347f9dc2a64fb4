"""What every subcommand of ``formation-env`` shares: the parser class, tables, option types."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any, NoReturn

from formation_env.errors import ScenarioError

__all__ = [
    "PROG",
    "HelpFormatter",
    "Parser",
    "add_progress",
    "add_seed",
    "as_param_error",
    "json_text",
    "param",
    "progress",
    "table",
    "value_text",
    "whole_numbers",
]

PROG = "formation-env"


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` after an option's help, unless there is none or it gives one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        shown = action.default
        none = shown is None or shown is False or shown == [] or shown == argparse.SUPPRESS
        if none or "(default" in text:
            return text
        return super()._get_help_string(action) or text


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """An :class:`argparse.ArgumentParser` with :class:`HelpFormatter` unless told otherwise."""
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def table(rows: list[list[str]], header: list[str]) -> str:
    """``rows`` under ``header`` as left-aligned columns."""
    widths = [max(len(r[c]) for r in [header, *rows]) for c in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    return "\n".join(lines)


def value_text(value: float | None) -> str:
    """A metric with two decimals; ``n/a`` when it is undefined (NaN or ``None``)."""
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.2f}"


def json_text(data: Any) -> str:
    """``data`` as strict JSON (a NaN or infinity is a bug, so it raises)."""
    return json.dumps(data, allow_nan=False)


def param(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE read as strict JSON when it parses (numbers, true), else text."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value, parse_constant=_no_constant)
    except ValueError:  # not JSON, or NaN/Infinity: the text itself
        return key, value


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number JSON allows")


def whole_numbers(text: str, option: str) -> list[int]:
    """``"4,20,40"`` as ``[4, 20, 40]``; anything else is an error naming ``option``."""
    try:
        numbers = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ScenarioError(option, f"expected whole numbers, got {text!r}") from None
    if not numbers:
        raise ScenarioError(option, "names no number")
    return numbers


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def add_seed(parser: argparse.ArgumentParser, default: int, help: str) -> None:
    """A ``--seed`` option that refuses negative seeds with one line naming it."""
    parser.add_argument("--seed", type=_seed, default=default, help=help)


def add_progress(parser: argparse.ArgumentParser) -> None:
    """The ``--no-progress`` option of the long commands."""
    parser.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (there is none either when standard error is not a terminal)",
    )


def progress(args: argparse.Namespace) -> bool | None:
    """The ``progress`` argument of the library: ``None`` (a bar only on a terminal) or off."""
    return False if args.no_progress else None


def as_param_error(error: ScenarioError, params: list[tuple[str, Any]]) -> ScenarioError:
    """``error`` renamed ``--param KEY`` when it names one of the ``--param`` keys, else itself."""
    if error.field not in {key for key, _ in params}:
        return error
    message = str(error).removeprefix(f"{error.field}: ")
    return ScenarioError(f"--param {error.field}", message)
