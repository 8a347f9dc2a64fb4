"""Mutation score per module from mutmut's results (run by ``make mutation``).

Reads ``mutmut results --all true`` (one ``name: status`` line per mutant, the
name starting with the module's dotted path) and prints a table: per module
the mutants killed (by a failing test or a timeout), survived, and not
checked (no test reaches the function, or mutmut skipped it), and the score
killed / (killed + survived). Exit status 1 when a module scores below
``--aim`` percent (default 90), so the target can gate a job.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections import Counter, defaultdict

KILLED = {"killed", "timeout"}
SURVIVED = {"survived"}

# A mutant's name: module path, then "x_<function>" or "xǁ<Class>ǁ<method>", then "__mutmut_<k>".
_NAME = re.compile(r"^(?P<module>[\w.]+?)\.x[_ǁ].*__mutmut_\d+$")


def tally(lines: list[str]) -> dict[str, Counter[str]]:
    """Status counts per module from ``mutmut results`` lines."""
    counts: dict[str, Counter[str]] = defaultdict(Counter)
    for line in lines:
        name, _, status = line.strip().rpartition(": ")
        match = _NAME.match(name)
        if match:
            counts[match["module"]][status.strip()] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    """Print the table; 1 if a module is below the aim, 2 without results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aim", type=float, default=90.0, help="minimum score, percent")
    args = parser.parse_args(argv)
    out = subprocess.run(
        [sys.executable, "-m", "mutmut", "results", "--all", "true"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    counts = tally(out.splitlines())
    if not counts:
        print("no mutmut results: run `make mutation` first", file=sys.stderr)
        return 2
    print(f"{'module':48s} {'killed':>7s} {'survived':>9s} {'other':>6s} {'score':>7s}")
    below = []
    for module in sorted(counts):
        c = counts[module]
        killed = sum(c[s] for s in KILLED)
        survived = sum(c[s] for s in SURVIVED)
        other = sum(c.values()) - killed - survived
        score = 100.0 * killed / (killed + survived) if killed + survived else float("nan")
        print(f"{module:48s} {killed:7d} {survived:9d} {other:6d} {score:6.1f}%")
        if not score >= args.aim:
            below.append(module)
    if below:
        print(f"below {args.aim:.0f}%: {', '.join(below)}")
    return 1 if below else 0


if __name__ == "__main__":
    sys.exit(main())
