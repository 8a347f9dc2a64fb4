"""The documentation's code blocks run, and its shown command output is the real output.

Blocks of each page run in order, in a fresh temporary directory:

* `` ```python `` blocks run in one namespace per page;
* a block with ``title="NAME"`` (a YAML or JSON file) is written to ``NAME``;
* `` ```console `` blocks hold ``$ formation-env ...`` commands, each followed by
  its output, which must match the real output (``...`` stands for anything,
  runs of whitespace are equal); they may only use the quick subcommands;
* in `` ```sh `` blocks, the lines that call a quick subcommand run and must
  succeed; other lines (installs, long runs) are instructions only.
"""

from __future__ import annotations

import contextlib
import doctest
import importlib.util
import io
import re
import shlex
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from formation_env.cli import build_parser, main

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
QUICK = {"presets", "show", "graph", "allocate", "tasks"}

_BLOCK = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```", re.S | re.M)
_TITLE = re.compile(r'title="([^"]+)"')
_CHECKER = doctest.OutputChecker()
_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def blocks(text: str) -> list[tuple[str, str, str]]:
    """``(language, info after the language, body)`` of every fenced block, in order."""
    return [(m.group(1), m.group(2), m.group(3)) for m in _BLOCK.finditer(text)]


def run_cli(command: str) -> tuple[int, str]:
    """Run one ``formation-env ...`` line in-process: exit status and stdout + stderr.

    ``> FILE`` at the end writes the standard output to ``FILE`` instead.
    """
    words = shlex.split(command, comments=True)
    assert words[0] == "formation-env", command
    target = None
    if ">" in words:
        at = words.index(">")
        words, target = words[:at], words[at + 1]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(words[1:])
        except SystemExit as stop:
            status = stop.code if isinstance(stop.code, int) else 1
    if target is not None:
        Path(target).write_text(out.getvalue())
        return status, err.getvalue()
    return status, out.getvalue() + err.getvalue()


def _commands(body: str) -> list[str]:
    """The lines of a shell block, with ``\\`` continuations joined."""
    return body.replace("\\\n", " ").splitlines()


def _console(body: str) -> list[tuple[str, str]]:
    """``(command, shown output)`` pairs of a console block."""
    pairs: list[tuple[str, list[str]]] = []
    for line in _commands(body):
        if line.startswith("$ "):
            pairs.append((line[2:], []))
        else:
            assert pairs, f"console block output before any command: {line!r}"
            pairs[-1][1].append(line)
    return [(command, "\n".join(shown) + "\n") for command, shown in pairs]


def _subcommand(command: str) -> str | None:
    words = shlex.split(command, comments=True)
    if len(words) > 1 and words[0] == "formation-env":
        return words[1]
    return None


def run_page(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Run every block of the page ``path`` in ``tmp_path``; return the Python namespace."""
    found = blocks(path.read_text())
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, Any] = {"__name__": "__docs__"}
    for language, info, body in found:
        title = _TITLE.search(info)
        if title:
            (tmp_path / title.group(1)).write_text(body)
        if language == "python":
            exec(compile(body, str(path), "exec"), namespace)
        elif language == "console":
            for command, shown in _console(body):
                assert _subcommand(command) in QUICK, f"not a quick command: {command}"
                status, real = run_cli(command)
                expected = 2 if "error:" in shown else 0
                assert status == expected, f"{command} exited with {status}:\n{real}"
                assert _CHECKER.check_output(shown, real, _FLAGS), (
                    f"{path.name}: the output shown for `{command}` is not the real one:\n"
                    f"--- shown\n{shown}--- real\n{real}"
                )
        elif language == "sh":
            for line in _commands(body):
                if _subcommand(line) in QUICK:
                    status, real = run_cli(line.strip())
                    assert status == 0, f"{path.name}: `{line.strip()}` exited {status}: {real}"
    return namespace


# ----------------------------------------------------------------------- pages


def _diamond(namespace: dict[str, Any], tmp_path: Path) -> None:
    from formation_env.presets import preset
    from formation_env.scenario_io import load_scenario, scenario_to_dict

    shown = scenario_to_dict(load_scenario(tmp_path / "aibo-diamond.yaml"))
    assert shown["robots"] == scenario_to_dict(preset("aibo-diamond"))["robots"]
    assert shown["robot_types"] == scenario_to_dict(preset("aibo-diamond"))["robot_types"]
    assert namespace["graph"].leader_name == "Gavri"
    assert [(e.source, e.target) for e in namespace["narrow"].edges()] == [
        ("a", "b"),
        ("b", "a"),
        ("c", "b"),
    ]


def _getting_started(namespace: dict[str, Any], tmp_path: Path) -> None:
    assert namespace["env"].agents == []  # the loop ran to the episode's end
    assert (tmp_path / "my_team.yaml").read_text().startswith("name: aibo-diamond")


def _environment(namespace: dict[str, Any], tmp_path: Path) -> None:
    assert namespace["frame"].shape == (480, 640, 3)
    assert namespace["obs"].shape == (4 * 22,)


def _vector(namespace: dict[str, Any], tmp_path: Path) -> None:
    assert namespace["obs"].shape == (8, 4, 22)
    assert namespace["venv"].core.graphs.targets[3, 2] == 0


def _baseline(namespace: dict[str, Any], tmp_path: Path) -> None:
    # Shayke's stuck head leaves it Ubu only.
    assert namespace["env"].assignment["Shayke"] == ("Ubu", "head")
    assert namespace["result"].metrics["switches"] >= 1


def _evaluation(namespace: dict[str, Any], tmp_path: Path) -> None:
    assert namespace["reports"]["switching"].read_text().startswith("# Dynamic switching")
    assert (tmp_path / "results" / "switching" / "summary.json").exists()
    assert len(namespace["EXPERIMENTS"]["switching"].trials(15)) == 90


def _learning(namespace: dict[str, Any], tmp_path: Path) -> None:
    assert namespace["info"]["decisions"] == 1


CHECKS: dict[str, Callable[[dict[str, Any], Path], None]] = {
    "scenario-format.md": _diamond,
    "getting-started.md": _getting_started,
    "environment.md": _environment,
    "vector.md": _vector,
    "baseline.md": _baseline,
    "evaluation.md": _evaluation,
    "learning.md": _learning,
}

PAGES = sorted(p.name for p in DOCS.glob("*.md"))


@pytest.mark.parametrize("page", PAGES)
def test_page_blocks_run(page, tmp_path, monkeypatch):
    namespace = run_page(DOCS / page, tmp_path, monkeypatch)
    if page in CHECKS:
        CHECKS[page](namespace, tmp_path)


def test_every_checked_page_exists():
    assert set(CHECKS) <= set(PAGES)


def test_a_wrong_shown_output_fails(tmp_path, monkeypatch):
    page = tmp_path / "page.md"
    page.write_text("```console\n$ formation-env graph aibo-diamond\nleader Ubu ...\n```\n")
    with pytest.raises(AssertionError, match="not the real one"):
        run_page(page, tmp_path, monkeypatch)


def test_only_quick_commands_in_console_blocks(tmp_path, monkeypatch):
    page = tmp_path / "page.md"
    page.write_text("```console\n$ formation-env evaluate --experiment all\n```\n")
    with pytest.raises(AssertionError, match="not a quick command"):
        run_page(page, tmp_path, monkeypatch)


# ------------------------------------------------------------ generated parts


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"docs_{name}", DOCS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _hooks() -> ModuleType:
    return _load("hooks")


def test_docstring_doctests_become_code_and_roles_code_spans():
    pytest.importorskip("griffe")
    extension = _load("docstrings")
    text = "Intro.\n\nExample:\n    >>> xs = [1, 2]\n    >>> xs[:1]\n    [1]\n\nAfter."
    assert extension.fence_doctests(text).splitlines() == [
        "Intro.",
        "",
        "Example:",
        "    ```pycon",
        "    >>> xs = [1, 2]",
        "    >>> xs[:1]",
        "    [1]",
        "    ```",
        "",
        "After.",
    ]
    table = "Ids:\n\n==  ===\nid  cls\n==  ===\na   A\n==  ===\n\nEnd."
    fenced = extension.fence_tables(table).splitlines()
    assert fenced[2] == "```text" and fenced[8] == "```" and fenced[-1] == "End."
    roles = "See :class:`~formation_env.errors.ScenarioError` and :func:`formation_env.preset`."
    assert extension.strip_roles(roles) == "See `ScenarioError` and `formation_env.preset`."


def test_observation_table_is_the_layout():
    from formation_env.envs.layout import OBSERVATION, OBSERVATION_SIZE

    rows = _hooks().observation_table().splitlines()[2:]
    assert len(rows) == OBSERVATION_SIZE
    for i, (row, field) in enumerate(zip(rows, OBSERVATION, strict=True)):
        assert row.startswith(f"| {i} | `{field.name}` |")
        assert field.meaning in row


def test_action_table_has_one_row_per_action_column():
    import formation_env

    env = formation_env.parallel_env("aibo-diamond")
    rows = _hooks().action_table().splitlines()[2:]
    assert len(rows) == env.action_space("Gavri").shape[0]
    assert "0.3 m/s" in rows[0]


def test_cli_reference_lists_every_subcommand_and_option():
    text = _hooks().cli_reference()
    parser = build_parser()
    subcommands = _hooks()._subcommands(parser)
    assert {"graph", "presets", "show", "evaluate", "train", "compare"} <= set(subcommands)
    for name, sub in subcommands.items():
        assert f"\n### {name}\n" in text
        for action in sub._actions:
            for option in action.option_strings:
                assert option in text, (name, option)


def test_markers_are_expanded_and_unknown_ones_fail():
    hooks = _hooks()
    page = (DOCS / "environment.md").read_text()
    for marker in ("observation", "action", "state"):
        assert f"<!-- generated: {marker} -->" in page
    assert "<!-- generated" not in hooks.expand(page)
    assert "<!-- generated: cli -->" in (DOCS / "cli.md").read_text()
    with pytest.raises(KeyError):
        hooks.expand("<!-- generated: nothing -->")


# ----------------------------------------------------------------- pointers


def test_nothing_a_user_reads_points_outside_the_repository():
    texts = [ROOT / "README.md", *DOCS.glob("**/*.md"), *(ROOT / "notebooks").glob("*.ipynb")]
    texts += [*(ROOT / "formation_env").glob("**/*.py"), *(ROOT / "baselines").glob("*.py")]
    texts += [*(ROOT / "benchmarks").glob("*.py")]
    for path in texts:
        text = path.read_text()
        assert "../shared" not in text, path
        assert "shared/scenario-format" not in text, path
        assert "seeds/" not in text, path


def test_readme_links_to_docs_resolve():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\((docs/[^)#]+)", text)
    assert links
    for link in links:
        assert (ROOT / link).is_file(), link


def test_building_the_generated_parts_imports_no_optional_heavy_package():
    import subprocess
    import sys

    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('h', {str(DOCS / 'hooks.py')!r})\n"
        "hooks = importlib.util.module_from_spec(spec); spec.loader.exec_module(hooks)\n"
        "for make in hooks.GENERATORS.values(): make()\n"
        "print(sorted(m for m in ('torch', 'ray', 'stable_baselines3') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
