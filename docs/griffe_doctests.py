"""Griffe extension: show the docstrings' doctest examples as code in the API reference.

The docstrings give examples as ``>>>`` sessions, which pytest runs
(``--doctest-modules``). Griffe renders the text around them as Markdown, where
a line such as ``>>> edges()[:2]`` would read as a link; this wraps every
session (its ``>>>`` and ``...`` lines and the output up to a blank line) in a
``pycon`` code fence instead, at the session's indentation.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_PROMPT = re.compile(r"^(\s*)>>> ")


def fence_doctests(text: str) -> str:
    """``text`` with each doctest session fenced as a ``pycon`` code block."""
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        match = _PROMPT.match(lines[i])
        if match is None:
            out.append(lines[i])
            i += 1
            continue
        indent = match.group(1)
        out.append(f"{indent}```pycon")
        while i < len(lines) and lines[i].strip():
            out.append(lines[i])
            i += 1
        out.append(f"{indent}```")
    return "\n".join(out)


class DoctestFences(griffe.Extension):
    """Fence the doctest sessions of every object's docstring."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Rewrite ``obj``'s docstring when it has a doctest session."""
        if obj.docstring is not None and ">>> " in obj.docstring.value:
            obj.docstring.value = fence_doctests(obj.docstring.value)
