"""Mutation testing of the modules that decide results, group by group (``make mutation``).

mutmut 3 runs, for each mutant, every test that reached the mutated function
in its statistics run. The graph algorithms are reached by almost every test
of the suite (the env builds a control graph at each reset), so one run over
the whole suite spends ~5 minutes of tests on each surviving mutant. Here each
group of modules is mutated against the tests written for it (its own test
files, plus the protocol tests that drive the switching algorithms); a
mutant those tests miss counts as survived even if some other test would
kill it, so the scores printed are lower bounds.

Each group runs in ``.mutation/<group>/``, a copy of the committed tree
(``git archive HEAD``: uncommitted edits are not measured) whose
``[tool.mutmut]`` names the group's modules and tests. A group whose copy was
made from the current commit resumes where it stopped; any other is rebuilt.
The table at the end is :mod:`mutation_score`'s, over all groups.

Usage: ``python .ci/mutation.py [--group NAME ...] [--max-children N] [--report]``.
"""

from __future__ import annotations

import argparse
import random
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutation_score import MUTANT, equivalent, mark_equivalent, print_table, tally

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"

# group: (modules to mutate, tests that judge them)
GROUPS: dict[str, tuple[list[str], list[str]]] = {
    "graphs": (
        [
            "formation_env/graphs/labels.py",
            "formation_env/graphs/control.py",
            "formation_env/graphs/control_types.py",
            "formation_env/graphs/leader.py",
            "formation_env/graphs/switching.py",
            "formation_env/graphs/multigraph.py",
        ],
        ["tests/graphs", "tests/baselines/test_protocol.py"],
    ),
    "protocol": (
        [
            "formation_env/baselines/robot_protocol.py",
            "formation_env/baselines/robot_switch.py",
            "formation_env/baselines/protocol_team.py",
            "formation_env/baselines/protocol.py",
            "formation_env/baselines/protocol_variants.py",
        ],
        [
            "tests/baselines/test_protocol.py",
            "tests/baselines/test_ack_losses.py",
            "tests/baselines/test_scripted.py",
            "tests/baselines/test_episode.py",
            "tests/baselines/test_protocol_paths.py",
        ],
    ),
    "world": (
        ["formation_env/world/sensing.py", "formation_env/world/sight.py"],
        ["tests/world", "tests/kernels/test_sensing_kernel.py"],
    ),
    "evaluation": (
        ["formation_env/evaluation/report.py", "formation_env/evaluation/stats.py"],
        ["tests/evaluation"],
    ),
    "metrics": (["formation_env/envs/metrics.py"], ["tests/envs"]),
}

_TABLE = re.compile(r"^\[tool\.mutmut\]\n(?:(?!\[).*\n?)*", re.M)


def _toml_list(items: list[str]) -> str:
    return "[" + ", ".join(f'"{item}"' for item in items) + "]"


def group_config(pyproject: str, modules: list[str], tests: list[str]) -> str:
    """``pyproject`` with its ``[tool.mutmut]`` table replaced by one for a group."""
    table = (
        "[tool.mutmut]\n"
        'source_paths = ["formation_env"]\n'
        f"only_mutate = {_toml_list(modules)}\n"
        "pytest_add_cli_args = "
        """["-q", "-p", "no:cacheprovider", "-o", "addopts=-m 'not slow'"]\n"""
        f"pytest_add_cli_args_test_selection = {_toml_list(tests)}\n"
    )
    stripped = _TABLE.sub("", pyproject).rstrip("\n")
    return f"{stripped}\n\n{table}"


def sample(names: list[str], per_module: int, seed: int) -> list[str]:
    """A seeded random sample of ``per_module`` mutant names of each module (all if fewer).

    The sample of a module depends only on its mutants' names and ``seed``, so
    the same tree gives the same sample. Estimating a module's score from a
    sample keeps a full run's hours to minutes; the table then shows a 95%
    interval (Wilson) beside each score.
    """
    by_module: dict[str, list[str]] = {}
    for name in names:
        match = MUTANT.match(name)
        if match:
            by_module.setdefault(match["module"], []).append(name)
    chosen: list[str] = []
    for module in sorted(by_module):
        group = sorted(by_module[module])
        rng = random.Random(f"{seed}:{module}")
        chosen += group if len(group) <= per_module else sorted(rng.sample(group, per_module))
    return chosen


def _head() -> str:
    out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, check=True, capture_output=True)
    return out.stdout.decode().strip()


def _prepare(name: str, head: str) -> Path:
    """The group's copy of the committed tree, rebuilt unless it is of ``head``."""
    where = WORK / name
    stamp = where / ".commit"
    if stamp.is_file() and stamp.read_text() == head:
        return where
    shutil.rmtree(where, ignore_errors=True)
    where.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", head], cwd=ROOT, check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(where)], input=archive.stdout, check=True)
    modules, tests = GROUPS[name]
    pyproject = where / "pyproject.toml"
    pyproject.write_text(group_config(pyproject.read_text(), modules, tests))
    stamp.write_text(head)
    return where


def _results(where: Path) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-m", "mutmut", "results", "--all", "true"],
        cwd=where,
        check=True,
        capture_output=True,
        text=True,
    )
    return out.stdout.splitlines()


def _status(lines: list[str]) -> dict[str, str]:
    """Mutant name -> status, from ``mutmut results`` lines."""
    pairs = (line.strip().rpartition(": ") for line in lines)
    return {name: status for name, _, status in pairs if MUTANT.match(name)}


def _mutmut_run(where: Path, max_children: int, names: list[str]) -> None:
    command = [sys.executable, "-m", "mutmut", "run", "--max-children", str(max_children)]
    subprocess.run([*command, *names], cwd=where, check=True)


def _run_group(where: Path, modules: list[str], args: argparse.Namespace) -> list[str]:
    """Run a group's mutants (all, or a seeded sample of each module); their result lines."""
    if not args.sample:
        _mutmut_run(where, args.max_children, [])
        return _results(where)
    status = _status(_results(where)) if (where / "mutants").is_dir() else {}
    if not status:  # generate the mutants (and the statistics) by running a few
        first = modules[0].removesuffix(".py").replace("/", ".")
        _mutmut_run(where, args.max_children, [f"{first}.*__mutmut_1"])
        status = _status(_results(where))
    picked = sample(sorted(status), args.sample, args.seed)
    todo = [n for n in picked if status[n] == "not checked"]
    if todo:
        _mutmut_run(where, args.max_children, todo)
    status = _status(_results(where))
    return [f"{n}: {status[n]}" for n in picked]


def main(argv: list[str] | None = None) -> int:
    """Run the groups, print the table; 1 if a module is below the aim, 2 without results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--group", action="append", choices=sorted(GROUPS), help="default: all")
    parser.add_argument("--max-children", type=int, default=2, help="mutants run at once")
    parser.add_argument("--aim", type=float, default=90.0, help="minimum score, percent")
    parser.add_argument("--sample", type=int, default=0, help="mutants per module (0: all)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample")
    parser.add_argument("--report", action="store_true", help="only print the last results")
    args = parser.parse_args(argv)
    head = _head()
    lines: list[str] = []
    for name in args.group or list(GROUPS):
        modules = GROUPS[name][0]
        if args.report:
            where = WORK / name
            if not (where / "mutants").is_dir():
                continue
            found = _results(where)
            if args.sample:
                status = _status(found)
                picked = sample(sorted(status), args.sample, args.seed)
                found = [f"{n}: {status[n]}" for n in picked]
            lines += found
        else:
            where = _prepare(name, head)
            print(f"== {name}: {', '.join(modules)}", flush=True)
            lines += _run_group(where, modules, args)
    counts = tally(mark_equivalent(lines, equivalent()))
    if not counts:
        print("no mutmut results: run `make mutation` first", file=sys.stderr)
        return 2
    return print_table(counts, args.aim, interval=args.sample > 0)


if __name__ == "__main__":
    sys.exit(main())
