"""Griffe extension: docstrings written for ``help()`` and Sphinx, read as Markdown.

* The docstrings give examples as ``>>>`` sessions, which pytest runs
  (``--doctest-modules``). Griffe renders the text around them as Markdown,
  where a line such as ``>>> edges()[:2]`` would read as a link; every session
  (its ``>>>`` and ``...`` lines and the output up to a blank line) is wrapped
  in a ``pycon`` code fence instead, at the session's indentation.
* Sphinx roles such as ``:class:`~formation_env.errors.ScenarioError``` become
  code spans (``ScenarioError``: with ``~``, the last component).
* reStructuredText simple tables (rows between ``====  ====`` rules) are
  shown as preformatted text, laid out as written.
* ``formation_v0``'s module docstring gets its observation table, which the
  module fills in when imported (griffe reads the source without importing it).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_PROMPT = re.compile(r"^(\s*)>>> ")
_RULE = re.compile(r"^(\s*)=+( +=+)+\s*$")
_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):`(~?)([^`]+)`")


def _role(match: re.Match[str]) -> str:
    name = match.group(2)
    return f"`{name.rsplit('.', 1)[-1] if match.group(1) else name}`"


def strip_roles(text: str) -> str:
    """``text`` with every Sphinx cross-reference role written as a code span."""
    return _ROLE.sub(_role, text)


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


def fence_tables(text: str) -> str:
    """``text`` with each reStructuredText simple table in a ``text`` code fence.

    A table runs from a rule line to its third rule line (top, below the
    header, bottom), or to its second when no third follows.
    """
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        match = _RULE.match(lines[i])
        if match is None:
            out.append(lines[i])
            i += 1
            continue
        rules = [k for k in range(i, len(lines)) if _RULE.match(lines[k])][:3]
        end = rules[-1] if len(rules) > 1 else i
        indent = match.group(1)
        out += [f"{indent}```text", *lines[i : end + 1], f"{indent}```"]
        i = end + 1
    return "\n".join(out)


class MarkdownDocstrings(griffe.Extension):
    """Rewrite every docstring for Markdown (see the module docstring)."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Rewrite ``obj``'s docstring."""
        if obj.docstring is None:
            return
        text = obj.docstring.value
        if obj.path == "formation_env.envs.formation_v0":
            from formation_env.envs import layout

            text = text.replace("OBSERVATION_TABLE", layout.table())
        obj.docstring.value = strip_roles(fence_tables(fence_doctests(text)))
