"""Allocation of robots to places: exact branch and bound against the permutation loop.

Run as ``.venv/bin/python benchmarks/bench_allocation.py [--full-limit 7] [--sample 400]
[--teams 20]``.

Part 1, speed. For each N from 5 to 9 the team stands on the first N places
of the ``stairs-9-mixed`` preset with types ``type1``-``type4`` in turn
(``type1, type2, type3, type4, type1, ...``: 9 robots are 3 + 2 + 2 + 2), plus
the preset itself (4 + 2 + 2 + 1). ``exact`` is
:func:`~formation_env.graphs.allocation.allocate` (seconds, median of 3,
compiled kernels already loaded; the first call of the process, which loads
them, is reported once below the table), ``naive`` the permutation loop
:func:`~formation_env.graphs.allocation.allocate_by_permutations` (build the
scenario, the multi-graph, select the leader, for each of the ``N!``
permutations). Up to ``--full-limit`` robots the loop runs in full and
``same`` says whether both found the same places, leader, cost and hops;
beyond, it runs its first ``--sample`` permutations and the time is
extrapolated linearly (every permutation does the same work), marked ``~``.
``visited`` is the number of allocations the exact search evaluated: of the
``distinct`` ones (``N!`` over the classes' factorials), those the bound
does not cut.

Part 2, the local search (``exact=False``) on ``--teams`` random teams per N
in 7-9: N distinct cells of a 6 x 6 grid 250 mm apart, each robot of a random
type among ``type1``-``type4`` (seeded; teams without a legal allocation are
drawn again). ``exact`` is the fraction of teams where it finds the optimal
(cost, hops); the gap is (its cost - the best cost) / best cost.
"""

from __future__ import annotations

import argparse
import itertools
import math
import random
import statistics
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from formation_env.errors import NoLegalControlGraphError
from formation_env.graphs import allocation
from formation_env.graphs.allocation import allocate, allocate_by_permutations
from formation_env.graphs.allocation_tables import AllocationTables
from formation_env.presets import preset, robot_type
from formation_env.scenario import Formation, Robot, Scenario

TYPES = ("type1", "type2", "type3", "type4")


def _team(name: str, points: list[tuple[Any, Any]], types: list[str]) -> Scenario:
    robots = tuple(Robot(f"r{i}", t, p) for i, (p, t) in enumerate(zip(points, types, strict=True)))
    return Scenario(name, {t: robot_type(t) for t in set(types)}, Formation(robots))


def _seconds(call: Callable[[], object], repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _summary(result: allocation.Allocation) -> tuple[object, ...]:
    return dict(result.places), result.leader, result.total_cost, result.total_hops


def _naive_sample(scenario: Scenario, count: int) -> float:
    """Seconds per permutation of the permutation loop, over its first ``count``."""
    start = time.perf_counter()
    done = 0
    for perm in itertools.islice(itertools.permutations(range(len(scenario.robots))), count):
        allocation._graph_of(allocation._moved(scenario, perm), None)
        done += 1
    return (time.perf_counter() - start) / done


def _format(seconds: float) -> str:
    return f"{seconds * 1000:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def speed(full_limit: int, sample: int) -> None:
    stairs = preset("stairs-9-mixed")
    points = [r.position for r in stairs.robots]
    cases = [
        _team(f"stairs-{n}-cycled", points[:n], [TYPES[i % 4] for i in range(n)])
        for n in range(5, 10)
    ]
    cases.append(stairs)
    start = time.perf_counter()
    allocate(cases[0])
    first = time.perf_counter() - start
    header = (
        "team               N  types    distinct  visited     exact        naive  speed-up  same"
    )
    print(header)
    print("-" * len(header))
    for scenario in cases:
        n = len(scenario.robots)
        sizes = sorted(Counter(r.type for r in scenario.robots).values(), reverse=True)
        distinct = math.factorial(n) // math.prod(math.factorial(s) for s in sizes)
        visited = AllocationTables.of(scenario, None).search()[2]
        exact_time = _seconds(lambda s=scenario: allocate(s))
        if n <= full_limit:
            start = time.perf_counter()
            naive = allocate_by_permutations(scenario)
            naive_time = time.perf_counter() - start
            same = str(_summary(naive) == _summary(allocate(scenario)))
            naive_text = _format(naive_time)
        else:
            naive_time = _naive_sample(scenario, sample) * math.factorial(n)
            same = "(not run)"
            naive_text = "~" + _format(naive_time)
        print(
            f"{scenario.name:<17} {n:>2}  {'+'.join(map(str, sizes)):<7} {distinct:>9} "
            f"{visited:>8} {_format(exact_time):>9} {naive_text:>12} "
            f"{naive_time / exact_time:>9.0f}  {same}"
        )
    print(f"\nfirst exact call of the process (loads the compiled kernels): {_format(first)}")


def _random_team(rng: random.Random, n: int) -> Scenario:
    while True:
        cells = rng.sample([(x, y) for x in range(6) for y in range(6)], n)
        team = _team(
            f"random-{n}",
            [(250 * x, 250 * y) for x, y in cells],
            [rng.choice(TYPES) for _ in range(n)],
        )
        try:
            allocate(team)
        except NoLegalControlGraphError:
            continue
        return team


def local_search_gap(teams: int) -> None:
    rng = random.Random(15)
    header = "N  teams  exact  mean gap  max gap  exact time  local time"
    print(header)
    print("-" * len(header))
    for n in (7, 8, 9):
        gaps, hits, exact_times, local_times = [], 0, [], []
        for _ in range(teams):
            team = _random_team(rng, n)
            start = time.perf_counter()
            best = allocate(team)
            exact_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            found = allocate(team, exact=False)
            local_times.append(time.perf_counter() - start)
            hits += (found.total_cost, found.total_hops) == (best.total_cost, best.total_hops)
            excess = found.total_cost - best.total_cost
            gaps.append(float(excess / best.total_cost) if excess else 0.0)
        print(
            f"{n}  {teams:>5}  {hits / teams:>5.0%}  {statistics.mean(gaps):>8.2%}  "
            f"{max(gaps):>7.2%}  {_format(statistics.mean(exact_times)):>10}  "
            f"{_format(statistics.mean(local_times)):>10}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full-limit", type=int, default=7, help="run the loop in full up to N")
    parser.add_argument("--sample", type=int, default=400, help="permutations timed beyond")
    parser.add_argument("--teams", type=int, default=20, help="random teams per N in part 2")
    args = parser.parse_args()
    speed(args.full_limit, args.sample)
    print()
    local_search_gap(args.teams)


if __name__ == "__main__":
    main()
