"""Mutation score per module from mutmut's results (run by ``make mutation``).

Reads ``mutmut results --all true`` (one ``name: status`` line per mutant, the
name starting with the module's dotted path) and prints a table: per module
the mutants killed (by a failing test or a timeout), survived, and not
checked (no test reaches the function, or mutmut skipped it), and the score
killed / (killed + survived). A survivor listed in
``equivalent-mutants.txt`` (beside this file) with the reason it changes no
behaviour counts as equivalent. Exit status 1 when a module scores below
``--aim`` percent (default 90), so the target can gate a job.
"""

from __future__ import annotations

import argparse
import math
import re
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

KILLED = {"killed", "timeout"}
SURVIVED = {"survived"}
EQUIVALENT = Path(__file__).resolve().parent / "equivalent-mutants.txt"

# A mutant's name: module path, then "x_<function>" or "xǁ<Class>ǁ<method>", then "__mutmut_<k>".
MUTANT = re.compile(r"^(?P<module>[\w.]+?)\.x[_ǁ].*__mutmut_\d+$")


def tally(lines: list[str]) -> dict[str, Counter[str]]:
    """Status counts per module from ``mutmut results`` lines."""
    counts: dict[str, Counter[str]] = defaultdict(Counter)
    for line in lines:
        name, _, status = line.strip().rpartition(": ")
        match = MUTANT.match(name)
        if match:
            counts[match["module"]][status.strip()] += 1
    return counts


def equivalent(path: Path = EQUIVALENT) -> dict[str, str]:
    """The mutants listed as equivalent (no behaviour changes), with the reason given.

    One ``<mutant name>: <reason>`` per line; ``#`` starts a comment.
    """
    found: dict[str, str] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                name, _, reason = line.partition(": ")
                found[name.strip()] = reason.strip()
    return found


def mark_equivalent(lines: list[str], names: dict[str, str]) -> list[str]:
    """``lines`` with the status of each surviving listed mutant replaced by ``equivalent``."""
    out = []
    for line in lines:
        name, _, status = line.strip().rpartition(": ")
        if status.strip() in SURVIVED and name in names:
            line = f"{name}: equivalent"
        out.append(line)
    return out


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson 95% interval of a proportion ``k / n``, in percent (``(nan, nan)`` if ``n == 0``)."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return 100.0 * max(0.0, centre - half), 100.0 * min(1.0, centre + half)


def print_table(counts: dict[str, Counter[str]], aim: float, interval: bool = False) -> int:
    """Print the score per module; 1 if a module scores below ``aim`` percent, else 0.

    ``score`` is the mutation score, killed / (killed + survived): mutants
    listed as equivalent change no behaviour and are left out, as are those no
    test reaches (``other``). ``with eq.`` counts the equivalent ones as
    survivors, a lower bound. With ``interval`` (the mutants are a random
    sample) the score's Wilson 95% interval follows.
    """
    print(
        f"{'module':40s} {'killed':>7s} {'survived':>9s} {'equivalent':>11s} "
        f"{'other':>6s} {'score':>7s} {'with eq.':>9s}"
    )
    below = []
    for module in sorted(counts):
        c = counts[module]
        killed = sum(c[s] for s in KILLED)
        survived = sum(c[s] for s in SURVIVED)
        same = c["equivalent"]
        other = sum(c.values()) - killed - survived - same
        judged = killed + survived
        score = 100.0 * killed / judged if judged else float("nan")
        lower = 100.0 * killed / (judged + same) if judged + same else float("nan")
        row = (
            f"{module:40s} {killed:7d} {survived:9d} {same:11d} {other:6d} "
            f"{score:6.1f}% {lower:8.1f}%"
        )
        if interval:
            low, high = wilson(killed, judged)
            row += f"  [{low:.1f}, {high:.1f}]"
        print(row)
        if not score >= aim:
            below.append(module)
    if below:
        print(f"below {aim:.0f}%: {', '.join(below)}")
    return 1 if below else 0


def main(argv: list[str] | None = None) -> int:
    """Print the table of mutmut's results in this directory; 1 below the aim, 2 without results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aim", type=float, default=90.0, help="minimum score, percent")
    args = parser.parse_args(argv)
    out = subprocess.run(
        [sys.executable, "-m", "mutmut", "results", "--all", "true"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    counts = tally(mark_equivalent(out.splitlines(), equivalent()))
    if not counts:
        print("no mutmut results: run `make mutation` first", file=sys.stderr)
        return 2
    return print_table(counts, args.aim)


if __name__ == "__main__":
    sys.exit(main())
