"""Step throughput of ``formation_v0`` against a pymunk floor and other PettingZoo envs.

Run as ``.venv/bin/python benchmarks/bench_env.py [--quick] [--steps N] [--rounds R]
[--budget S]``: about two minutes by default (5 rounds of ~2 s per case), about
30 s with ``--quick`` (3 rounds of ~0.5 s).

What is measured: agent-steps per second, i.e. env steps per second times the
number of agents, of ``env.step`` in the parallel API with random actions.
The actions are sampled from each env's action spaces (seeded) before timing,
into a pool of dicts that the timed loop cycles through, so sampling is not
timed. Cases:

- ``formation_v0`` (this env) for N = 4 (``aibo-diamond``), 9 (``stairs-9``)
  and 50 (``grid-50-type4``) on the ``straight-6m`` course, ``max_cycles`` far
  beyond the episode: an episode ends when the leader (driven by the built-in
  path follower whatever its action says) finishes the course, after about
  500 steps; the followers move at random.
- ``pymunk floor``: a bare ``pymunk.Space`` with the same number of circle
  bodies of the same radii and masses at the same start positions, no walls,
  no joints. Each step sets every body's velocity (random, within the robots'
  top speed), takes one ``space.step(dt)`` and reads the positions back into a
  numpy array, with pymunk's batch API where it has one (the fastest way)
  and per-body attributes otherwise. This is the least any pymunk env must
  do per step; ``formation_v0`` does two physics substeps with a kinematic
  drive and a pivot joint per robot, then senses, scores and builds
  observations and infos.
- ``pistonball_v6`` (PettingZoo butterfly, pymunk and pygame; 20 pistons by
  default; its observations are rendered images).
- ``mpe2 simple_formation`` (numpy point-mass physics) with ``N`` = 4, 9
  and 50 agents, continuous actions, ``max_cycles`` far beyond the run.
  mpe2 1.2 renamed ``simple_formation_v1`` to ``simple_formation_v2`` (only
  the episode end on success changed, and ``terminate_on_success`` is off
  here, so the step is the same); the bench takes ``v2`` where it exists and
  ``v1`` otherwise, and names the one it ran in the row.

A comparison env that cannot be imported is not dropped: its row says why
(``not installed: ...``), and one that fails to build says ``failed: ...``.

Episode ends: when an env reports the episode over (no agents left), the
clock is stopped, the env is reset, and the clock restarts. Resets are
neither timed nor counted as steps; the ``resets`` column says how many
happened in the timed rounds.

How it runs: one process pinned to one core, with ``OMP_NUM_THREADS=1`` and
the other BLAS thread variables set before numpy is imported. The run is
interleaved: every case is built and warmed up once, and its steps per round
are calibrated to ``--budget`` seconds (or fixed by ``--steps``); then the
cases run round-robin for ``--rounds`` rounds (each round starting one case
further on), so that machine noise hits all cases alike. The table reports
the median over the rounds.

How to read the table: ``agent-steps/s`` is the median throughput;
``spread`` is (max - min) / median over the rounds (a large spread means a
noisy measurement). ``ratio`` compares with this env: for a comparison row it
is that row's agent-steps/s over ours at the nearest N (``x ours(9)`` means
against ``formation_v0`` at N = 9; pistonball's 20 is compared with 9, nearest
in ratio), so above 1 the other env is faster; for a ``formation_v0`` row it
is ours over the pymunk floor of the same N, the fraction of the bare physics
speed that the env keeps. Agent-steps/s grows with N for vectorised envs (a
step costs a fixed overhead plus a per-agent part), so compare rows of
similar N. The envs do different work per step; this measures the cost of
using each as a training environment, not the quality of its simulation.
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"
os.environ["NUMEXPR_NUM_THREADS"] = "1"
os.environ["VECLIB_MAXIMUM_THREADS"] = "1"
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import argparse
import gc
import math
import platform
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np

POOL = 512
"""Pre-sampled action dicts per case, cycled through by the timed loop."""

OUR_SCENARIOS = (("aibo-diamond", 4), ("stairs-9", 9), ("grid-50-type4", 50))
MPE_SIZES = (4, 9, 50)
COURSE = "straight-6m"
NEVER = 10**9  # max_cycles beyond any run


Runner = Callable[[int], tuple[float, int]]
"""Steps a case ``k`` times; returns (seconds spent stepping, resets)."""


@dataclass
class Case:
    """One row of the table: how to build it, and what it measured."""

    name: str
    n: int
    build: Callable[[], tuple[Runner, int]] | None
    group: str  # "ours", "floor" or "other"
    missing: str = ""
    run: Runner | None = None
    steps: int = 0
    rates: list[float] = field(default_factory=list)
    resets: int = 0


def _episode_runner(env: Any, pool: list[dict[str, Any]]) -> tuple[Runner, int]:
    """A function stepping a parallel env ``k`` times: (seconds spent in steps, resets)."""
    state = {"i": 0}
    size = len(pool)

    def run(k: int) -> tuple[float, int]:
        step = env.step
        i = state["i"]
        done = 0
        resets = 0
        elapsed = 0.0
        while done < k:
            start = time.perf_counter()
            while done < k:
                step(pool[i % size])
                i += 1
                done += 1
                if not env.agents:
                    break
            elapsed += time.perf_counter() - start
            if not env.agents:
                env.reset()
                resets += 1
        state["i"] = i
        return elapsed, resets

    return run, len(env.possible_agents)


def _pool(env: Any, seed: int) -> list[dict[str, Any]]:
    """Random actions sampled from the env's action spaces, seeded."""
    agents = list(env.possible_agents)
    for k, agent in enumerate(agents):
        env.action_space(agent).seed(seed + k)
    return [{a: env.action_space(a).sample() for a in agents} for _ in range(POOL)]


def _ours(scenario: str) -> tuple[Runner, int]:
    import formation_env

    env = formation_env.parallel_env(scenario=scenario, course=COURSE, max_cycles=NEVER)
    env.reset(seed=0)
    return _episode_runner(env, _pool(env, 0))


def _floor(scenario: str) -> tuple[Runner, int]:
    """Bare pymunk: the robots' discs, velocities in, one step, positions out."""
    import pymunk

    import formation_env

    env = formation_env.parallel_env(scenario=scenario, course=COURSE)
    env.reset(seed=0)
    snap = env.snapshot()  # the start positions and radii of the real robots
    positions, radii = snap.positions, snap.radii
    masses = [d.mass for d in env.options.dynamics]
    top_speed = max(d.max_speed for d in env.options.dynamics)
    dt = env.options.dt
    n = len(radii)
    space = pymunk.Space()
    bodies = []
    for i in range(n):
        body = pymunk.Body(masses[i], pymunk.moment_for_circle(masses[i], 0.0, float(radii[i])))
        body.position = (float(positions[i, 0]), float(positions[i, 1]))
        shape = pymunk.Circle(body, float(radii[i]))
        space.add(body, shape)
        bodies.append(body)
    velocities = np.random.default_rng(0).uniform(-top_speed, top_speed, (POOL, n, 2))
    state = {"i": 0}
    batch: Any = None
    try:
        import pymunk.batch as batch
    except ImportError:  # pragma: no cover - pymunk < 7
        batch = None

    if batch is not None:
        fields = batch.BodyFields
        ids = batch.Buffer()
        batch.get_space_bodies(space, fields.BODY_ID, ids)
        if len(memoryview(ids.int_buf()).cast("P")) != n:  # pragma: no cover
            batch = None
    if batch is not None:
        vbuf = np.zeros((n, 2))
        setter, getter = batch.Buffer(), batch.Buffer()
        setter.set_float_buf(vbuf)
        vel, pos = fields.VELOCITY, fields.POSITION

        def run(k: int) -> tuple[float, int]:
            i = state["i"]
            start = time.perf_counter()
            for _ in range(k):
                vbuf[:] = velocities[i % POOL]
                batch.set_space_bodies(space, vel, setter)
                space.step(dt)
                getter.clear()
                batch.get_space_bodies(space, pos, getter)
                _ = np.frombuffer(getter.float_buf(), dtype=np.float64).reshape(n, 2).copy()
                i += 1
            state["i"] = i
            return time.perf_counter() - start, 0

        return run, n

    lists = [v.tolist() for v in velocities]  # pragma: no cover - pymunk without batch

    def run_plain(k: int) -> tuple[float, int]:  # pragma: no cover
        i = state["i"]
        start = time.perf_counter()
        for _ in range(k):
            for body, v in zip(bodies, lists[i % POOL], strict=True):
                body.velocity = v
            space.step(dt)
            _ = np.array([tuple(b.position) for b in bodies])
            i += 1
        state["i"] = i
        return time.perf_counter() - start, 0

    return run_plain, n


def _pistonball() -> tuple[Runner, int]:
    from pettingzoo.butterfly import pistonball_v6

    env = pistonball_v6.parallel_env()
    env.reset(seed=0)
    return _episode_runner(env, _pool(env, 0))


MPE_MODULES = ("mpe2.simple_formation_v2", "mpe2.simple_formation_v1")
"""mpe2's simple_formation, newest first: mpe2 1.2 has v2 only, older releases v1."""


def _mpe_module() -> str:
    """The simple_formation module this mpe2 has (the newest), else the newest name."""
    for module in MPE_MODULES:
        if not _installed(module):
            return module
    return MPE_MODULES[0]


def _mpe(module: str, n: int) -> tuple[Runner, int]:
    import importlib

    simple_formation = importlib.import_module(module)
    env = simple_formation.parallel_env(N=n, max_cycles=NEVER, continuous_actions=True)
    env.reset(seed=0)
    return _episode_runner(env, _pool(env, 0))


def _installed(*modules: str) -> str:
    """Empty when every module can be found, else ``not installed: <the first missing>``.

    Finding ``a.b`` imports ``a``, which may itself fail on a missing dependency:
    that counts as missing too, with the error's message.
    """
    import importlib.util

    for module in modules:
        try:
            if importlib.util.find_spec(module) is None:
                return f"not installed: {module}"
        except ImportError as error:  # ModuleNotFoundError of a parent, or its own imports
            return f"not installed: {module} ({_import_message(error)})"
        except ValueError:  # a module in sys.modules without __spec__
            continue
    return ""


def _import_message(error: ImportError) -> str:
    """The error's message, without the path to the file it names."""
    message = str(error)
    if error.path:
        message = message.replace(f" ({error.path})", "")
    return message


def cases() -> list[Case]:
    """Every row, in table order (not yet built)."""
    result = []
    for scenario, n in OUR_SCENARIOS:
        result.append(
            Case(f"formation_v0 {scenario}", n, lambda s=scenario: _ours(s), "ours"),
        )
    for scenario, n in OUR_SCENARIOS:
        result.append(Case("pymunk floor", n, lambda s=scenario: _floor(s), "floor"))
    missing = _installed("pettingzoo.butterfly", "pygame", "pymunk")
    # 20 pistons by default; measure() takes N from the env once built.
    result.append(Case("pistonball_v6", 20, _pistonball, "other", missing))
    module = _mpe_module()
    missing = _installed(module)
    for n in MPE_SIZES:
        result.append(
            Case(
                module.replace(".", " "),
                n,
                lambda m=module, n=n: _mpe(m, n),
                "other",
                missing,
            ),
        )
    return result


def _version(package: str) -> str:
    try:
        return version(package)
    except PackageNotFoundError:
        return "not installed"


def _pin_to_one_core() -> str:
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    allowed = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {allowed[-1]})
    return f"pinned to CPU {allowed[-1]} of {len(allowed)} allowed"


def _nearest_ours(n: int, ours: dict[int, float]) -> int:
    """N of our case nearest to ``n`` in ratio (log scale)."""
    return min(ours, key=lambda m: (abs(math.log(n / m)), m))


def _format(rate: float) -> str:
    return f"{rate:,.0f}"


def measure(all_cases: list[Case], rounds: int, budget: float, steps: int | None) -> None:
    """Build, warm up and calibrate every case, then run them round-robin."""
    live = [c for c in all_cases if not c.missing]
    for case in live:
        assert case.build is not None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                case.run, case.n = case.build()
        except ImportError as error:
            case.missing = f"not installed: {_import_message(error)}"
            continue
        except Exception as error:  # a peer that breaks must not take the table down
            case.missing = f"failed: {type(error).__name__}: {error}"
            continue
        case.steps = calibrate(case.run, budget, steps, 5)
    live = [c for c in live if not c.missing]
    round_robin(live, rounds, lambda case: case.n)


def calibrate(run: Runner, budget: float, steps: int | None, least: int) -> int:
    """Warm ``run`` up, then the steps per round that take about ``budget`` seconds."""
    run(least)
    probe = least
    while True:
        elapsed, _ = run(probe)
        if elapsed >= min(0.25, budget / 2) or probe >= 1_000_000:
            break
        probe *= 4
    per_step = max(elapsed / probe, 1e-9)
    return steps if steps is not None else max(least, round(budget / per_step))


def round_robin(live: list[Any], rounds: int, agents: Callable[[Any], int]) -> None:
    """Run every case's ``steps`` per round, each round starting one case further on.

    Appends agent-steps per second (``agents(case)`` agents per step) to
    ``case.rates`` and counts ``case.resets``.
    """
    for r in range(rounds):
        order = live[r % len(live) :] + live[: r % len(live)]
        for case in order:
            assert case.run is not None
            gc.collect()
            elapsed, resets = case.run(case.steps)
            case.rates.append(case.steps * agents(case) / elapsed)
            case.resets += resets
        if live:
            print(f"  round {r + 1}/{rounds} done", file=sys.stderr, flush=True)


def report(all_cases: list[Case]) -> str:
    """The table as text."""
    median = {id(c): statistics.median(c.rates) for c in all_cases if c.rates}
    ours = {c.n: median[id(c)] for c in all_cases if c.group == "ours" and c.rates}
    floor = {c.n: median[id(c)] for c in all_cases if c.group == "floor" and c.rates}
    header = (
        f"{'case':<34} {'N':>3} {'steps/round':>11} {'resets':>6} "
        f"{'agent-steps/s':>14} {'spread':>7}  ratio"
    )
    lines = [header, "-" * len(header)]
    for c in all_cases:
        if not c.rates:
            lines.append(f"{c.name:<34} {c.n:>3}  {c.missing or 'not measured'}")
            continue
        rate = median[id(c)]
        spread = (max(c.rates) - min(c.rates)) / rate
        if c.group == "ours":
            ratio = f"{rate / floor[c.n]:.3g} x floor({c.n})" if c.n in floor else ""
        elif ours:
            m = _nearest_ours(c.n, ours)
            ratio = f"{rate / ours[m]:.3g} x ours({m})"
        else:
            ratio = ""
        lines.append(
            f"{c.name:<34} {c.n:>3} {c.steps:>11} {c.resets:>6} "
            f"{_format(rate):>14} {spread:>6.0%}  {ratio}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="fewer, shorter rounds (< 40 s)")
    parser.add_argument("--steps", type=int, help="steps per case per round (default: timed)")
    parser.add_argument("--rounds", type=int, help="rounds (default 5, 3 with --quick)")
    parser.add_argument(
        "--budget", type=float, help="seconds per case per round (default 2, 0.5 with --quick)"
    )
    args = parser.parse_args(argv)
    rounds = args.rounds or (3 if args.quick else 5)
    budget = args.budget or (0.5 if args.quick else 2.0)
    if args.steps is not None and args.steps < 1:
        parser.error("--steps must be >= 1")
    pinned = _pin_to_one_core()
    start = time.perf_counter()
    print(
        f"python {platform.python_version()}, numpy {_version('numpy')}, "
        f"pymunk {_version('pymunk')}, pettingzoo {_version('pettingzoo')}, "
        f"mpe2 {_version('mpe2')}, pygame {_version('pygame')}, "
        f"formation-env {_version('formation-env')}"
    )
    print(f"{platform.machine()} {platform.processor() or platform.system()}, {pinned}")
    per_round = f"{args.steps} steps" if args.steps else f"~{budget:g} s"
    print(
        f"{rounds} interleaved rounds, {per_round} per case per round, median reported",
        flush=True,
    )
    all_cases = cases()
    measure(all_cases, rounds, budget, args.steps)
    print()
    print(report(all_cases))
    print(f"\ntotal {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
