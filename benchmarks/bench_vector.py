"""Batched step throughput: ``formation_env.vector_env`` against VMAS, on one CPU core.

Run as ``.venv/bin/python benchmarks/bench_vector.py [--quick] [--steps N]
[--rounds R] [--budget S]``: about two minutes by default (5 rounds of ~3 s
per case), about 30 s with ``--quick`` (3 rounds of ~1 s).

What is measured: agent-steps per second, i.e. batched steps per second times
the number of environments in the batch times the number of agents, with
random continuous actions generated (seeded) before timing into a pool that the
timed loop cycles through. Cases:

- ``vmas navigation`` (VMAS, PyTorch on the CPU): ``num_envs`` = 256,
  ``n_agents`` = 4 and 10, ``continuous_actions=True``, ``max_steps=500``
  (about the length of a ``straight-6m`` episode below, so both reset about
  as often), actions a list of one ``(num_envs, 2)`` float32 tensor per agent,
  uniform in each agent's ``u_range``; ``env.step(actions)`` is timed. VMAS
  does not reset by itself: after each step the sub-environments whose
  ``dones`` are set are reset with ``env.reset_at(i)`` (``env.reset()`` when all
  are), inside the timed loop, like an autoreset.
- ``formation vector_env``: ``formation_env.vector_env(scenario=...,
  num_envs=256, course="straight-6m", max_cycles=1500)`` for N = 4
  (``aibo-diamond``) and N = 10 (``grid-10-type4``: no thesis preset has 10
  robots, so a generated grid), actions a ``(256, N, 3)`` float32 numpy array
  uniform in [-1, 1]; ``venv.step(actions)`` is timed, with its own autoreset.
  Until ``formation_env.vector_env`` exists the rows say ``not available``.
- ``formation parallel_env`` (one env, ``aibo-diamond``, ``straight-6m``) and
  ``pistonball_v6`` with ``n_pistons=4`` (PettingZoo butterfly, pymunk), both
  through the PettingZoo parallel API as in ``bench_env.py``: there the
  resets between episodes are neither timed nor counted as steps.
- ``formation scripted dynamic``: the scripted baseline (policy ``dynamic``:
  the thesis's controller and switching protocol) on ``aibo-diamond`` and
  ``straight-6m``: ``parallel_env`` is one team through the PettingZoo dict API
  (``make_policy``, ``policy.act``, ``env.step``: the way it ran before the
  batched core); ``batch`` drives 256 teams (per step the protocols of the
  teams with a loss or a message, one call of the batched controller, one
  step of the core; ended teams are reset in the timed loop) with the env's
  default detection model; ``batch, switching`` the same with the
  ``blob-bursts`` noise and a big-loss threshold of 4 frames (the
  ``switching`` experiment's hardest setting, where about one team in six
  runs the protocol's graph recomputation at any time); ``batch,
  formation_aids`` the default model with ``formation_aids=true`` (every team
  then runs its aids and protocol in Python every step: the leader broadcasts
  each step).

The ``resets`` column counts sub-environment (team) resets in the timed rounds.

How it runs: one process pinned to one core, with ``OMP_NUM_THREADS=1``, the
other BLAS thread variables set before numpy is imported, and
``torch.set_num_threads(1)``. Every case is built, warmed up and calibrated to
``--budget`` seconds per round (or fixed by ``--steps``), then the cases run
round-robin for ``--rounds`` rounds (each round starting one case further on),
so that machine noise hits all cases alike; the table reports the median over
the rounds, and ``spread`` is (max - min) / median.

``ratio``: for a ``formation vector_env`` row, its agent-steps/s over the VMAS
row of the same N (above 1 ours is faster); for the single ``parallel_env``
row, ours over ``pistonball_v6`` with 4 pistons. The envs simulate different
things (VMAS: point masses with collisions and lidar; ours: pymunk robots with
sensing, scoring and control graphs), so this is the cost of each as a
training environment, not a comparison of simulation quality.

Other cases plug in as ``Case(name, n_agents, num_envs, build)``: ``build()``
returns ``(run, agents)``, where ``run(k)`` takes ``k`` (batched) steps and
returns ``(seconds spent stepping, resets)``, and ``agents`` is the number of
agents per environment.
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
import contextlib
import platform
import statistics
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# The sibling script (this folder is sys.path[0] when run as a script).
from bench_env import (
    _episode_runner,
    _import_message,
    _ours,
    _pin_to_one_core,
    _pool,
    _version,
    calibrate,
    round_robin,
)

NUM_ENVS = 256
COURSE = "straight-6m"
MAX_CYCLES = 1500  # formation vector_env's episode limit (episodes end at ~500 steps)
VMAS_MAX_STEPS = 500  # about one straight-6m episode
VECTOR_POOL = 64
"""Pre-generated batched actions per vector case, cycled through by the timed loop."""

FORMATION_SCENARIOS = (("aibo-diamond", 4), ("grid-10-type4", 10))
VMAS_SIZES = (4, 10)


Runner = Callable[[int], tuple[float, int]]
"""Takes ``k`` (batched) steps; returns (seconds spent stepping, resets)."""


class UnavailableError(Exception):
    """A case that cannot run here, for a reason the table shows."""


@dataclass
class Case:
    """One row of the table: how to build it, and what it measured.

    ``kind`` names the row for ratios; ``versus`` is the kind whose row of the
    same ``n_agents`` this row's ratio is taken against (none if empty).
    """

    name: str
    n_agents: int
    num_envs: int
    build: Callable[[], tuple[Runner, int]]
    kind: str = ""
    versus: str = ""
    missing: str = ""
    run: Runner | None = None
    steps: int = 0
    rates: list[float] = field(default_factory=list)
    resets: int = 0


def _vmas(n_agents: int, num_envs: int) -> tuple[Runner, int]:
    import torch
    import vmas

    env = vmas.make_env(
        scenario="navigation",
        num_envs=num_envs,
        device="cpu",
        continuous_actions=True,
        max_steps=VMAS_MAX_STEPS,
        seed=0,
        n_agents=n_agents,
    )
    env.reset()
    generator = torch.Generator().manual_seed(0)
    pool = []
    for _ in range(VECTOR_POOL):
        actions = []
        for agent in env.agents:
            size = env.get_agent_action_size(agent)
            u_range = agent.action.u_range_tensor
            unit = torch.rand(num_envs, size, generator=generator, dtype=torch.float32)
            actions.append(((unit * 2 - 1) * u_range[:size]).to(torch.float32))
        pool.append(actions)
    state = {"i": 0}

    def run(k: int) -> tuple[float, int]:
        step, reset, reset_at = env.step, env.reset, env.reset_at
        i = state["i"]
        resets = 0
        start = time.perf_counter()
        for _ in range(k):
            _, _, dones, _ = step(pool[i % VECTOR_POOL])
            i += 1
            ended = dones.nonzero().flatten()
            if len(ended):
                resets += len(ended)
                if len(ended) == num_envs:
                    reset()
                else:
                    for index in ended.tolist():
                        reset_at(index)
        elapsed = time.perf_counter() - start
        state["i"] = i
        return elapsed, resets

    return run, len(env.agents)


def _ended(terminations: Any, truncations: Any, num_envs: int) -> int:
    """Teams whose episode ended in this step, from (B, N) / (B,) arrays or per-agent dicts."""
    if isinstance(terminations, dict):
        terminations = np.stack([np.asarray(v) for v in terminations.values()], axis=-1)
        truncations = np.stack([np.asarray(v) for v in truncations.values()], axis=-1)
    done = np.logical_or(terminations, truncations).reshape(num_envs, -1)
    return int(np.count_nonzero(done.any(axis=1)))


def _formation_vector(scenario: str, num_envs: int) -> tuple[Runner, int]:
    import formation_env

    make = getattr(formation_env, "vector_env", None)
    if make is None:
        raise UnavailableError("formation_env.vector_env missing")
    venv = make(scenario=scenario, num_envs=num_envs, course=COURSE, max_cycles=MAX_CYCLES)
    venv.reset(seed=0)
    batch = venv.num_envs
    n = len(venv.possible_agents)
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1.0, 1.0, (VECTOR_POOL, batch, n, 3)).astype(np.float32)
    state = {"i": 0}

    def run(k: int) -> tuple[float, int]:
        step = venv.step
        i = state["i"]
        resets = 0
        start = time.perf_counter()
        for _ in range(k):
            _, _, terminations, truncations, _ = step(pool[i % VECTOR_POOL])
            i += 1
            resets += _ended(terminations, truncations, batch)
        elapsed = time.perf_counter() - start
        state["i"] = i
        return elapsed, resets

    return run, n


def _formation_scripted(
    scenario: str, num_envs: int, policy: str, switching: bool, aids: bool = False
) -> tuple[Runner, int]:
    """The scripted baseline driving a batch: protocol per team, controller and core batched."""
    from formation_env.baselines.batch import ScriptedTeams
    from formation_env.core import TeamBatch
    from formation_env.envs.options import resolve_options
    from formation_env.world.noise import noise_model

    noisy = {"detection": noise_model("blob-bursts"), "big_loss": 4} if switching else {}
    options = resolve_options(scenario, COURSE, None, MAX_CYCLES, noisy)
    core = TeamBatch(options, num_envs)
    core.reset(list(range(num_envs)))
    teams = ScriptedTeams(core, policy, {"formation_aids": True} if aids else {})
    everyone = np.ones(num_envs, dtype=bool)

    def run(k: int) -> tuple[float, int]:
        resets = 0
        start = time.perf_counter()
        for _ in range(k):
            teams.step(everyone)
            ended = np.flatnonzero(core.finished | core.truncated).tolist()
            if ended:
                core.reset([None] * len(ended), ended)
                teams.restart(ended)
                resets += len(ended)
        return time.perf_counter() - start, resets

    return run, core.n


def _scripted_single(scenario: str, policy: str) -> tuple[Runner, int]:
    """The scripted baseline on one ``parallel_env`` through its dict API, as before batching."""
    import formation_env
    from formation_env.baselines import make_policy

    env = formation_env.parallel_env(scenario, course=COURSE, max_cycles=MAX_CYCLES)
    scripted = make_policy(policy, env)
    state: dict[str, Any] = {"obs": env.reset(seed=0)[0]}
    scripted.reset()

    def run(k: int) -> tuple[float, int]:
        resets = 0
        obs = state["obs"]
        start = time.perf_counter()
        for _ in range(k):
            if not env.agents:
                obs, _ = env.reset()
                scripted.reset()
                resets += 1
            obs, *_ = env.step(scripted.act(obs))
        state["obs"] = obs
        return time.perf_counter() - start, resets

    return run, len(env.possible_agents)


def _pistonball(n_pistons: int) -> tuple[Runner, int]:
    from pettingzoo.butterfly import pistonball_v6

    env = pistonball_v6.parallel_env(n_pistons=n_pistons)
    env.reset(seed=0)
    return _episode_runner(env, _pool(env, 0))


def cases() -> list[Case]:
    """Every row, in table order (not yet built)."""
    result = []
    for n in VMAS_SIZES:
        result.append(
            Case(
                "vmas navigation",
                n,
                NUM_ENVS,
                lambda n=n: _vmas(n, NUM_ENVS),
                kind="vmas",
            )
        )
    for scenario, n in FORMATION_SCENARIOS:
        result.append(
            Case(
                f"formation vector_env {scenario}",
                n,
                NUM_ENVS,
                lambda s=scenario: _formation_vector(s, NUM_ENVS),
                versus="vmas",
            )
        )
    result.append(
        Case(
            "formation scripted dynamic, parallel_env",
            4,
            1,
            lambda: _scripted_single("aibo-diamond", "dynamic"),
            kind="scripted",
        )
    )
    result.append(
        Case(
            "formation scripted dynamic, batch",
            4,
            NUM_ENVS,
            lambda: _formation_scripted("aibo-diamond", NUM_ENVS, "dynamic", False),
            versus="scripted",
        )
    )
    result.append(
        Case(
            "formation scripted dynamic, batch, switching",
            4,
            NUM_ENVS,
            lambda: _formation_scripted("aibo-diamond", NUM_ENVS, "dynamic", True),
            versus="scripted",
        )
    )
    result.append(
        Case(
            "formation scripted dynamic, batch, formation_aids",
            4,
            NUM_ENVS,
            lambda: _formation_scripted("aibo-diamond", NUM_ENVS, "dynamic", False, aids=True),
            versus="scripted",
        )
    )
    result.append(
        Case(
            "formation parallel_env aibo-diamond",
            4,
            1,
            lambda: _ours("aibo-diamond"),
            versus="pistonball",
        )
    )
    result.append(
        Case("pistonball_v6 n_pistons=4", 4, 1, lambda: _pistonball(4), kind="pistonball"),
    )
    return result


def _build(case: Case) -> None:
    """Build one case, or record in ``case.missing`` why it cannot run."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            case.run, case.n_agents = case.build()
    except UnavailableError as error:
        case.missing = f"not available: {error}"
    except ImportError as error:
        case.missing = f"not installed: {_import_message(error)}"
    except Exception as error:  # one broken case must not take the table down
        case.missing = f"failed: {type(error).__name__}: {error}"


def measure(all_cases: list[Case], rounds: int, budget: float, steps: int | None) -> None:
    """Build, warm up and calibrate every case, then run them round-robin."""
    live = []
    for case in all_cases:
        _build(case)
        if case.missing:
            continue
        assert case.run is not None
        try:
            case.steps = calibrate(case.run, budget, steps, 3)
        except Exception as error:
            case.missing = f"failed: {type(error).__name__}: {error}"
            continue
        live.append(case)
    round_robin(live, rounds, lambda case: case.num_envs * case.n_agents)


def report(all_cases: list[Case]) -> str:
    """The table as text."""
    median = {id(c): statistics.median(c.rates) for c in all_cases if c.rates}
    by_kind = {(c.kind, c.n_agents): median[id(c)] for c in all_cases if c.kind and c.rates}
    header = (
        f"{'case':<38} {'N':>3} {'envs':>4} {'steps/round':>11} {'resets':>6} "
        f"{'agent-steps/s':>14} {'spread':>7}  ratio"
    )
    lines = [header, "-" * len(header)]
    for c in all_cases:
        if not c.rates:
            lines.append(f"{c.name:<38} {c.n_agents:>3} {c.num_envs:>4}  {c.missing}")
            continue
        rate = median[id(c)]
        spread = (max(c.rates) - min(c.rates)) / rate
        ratio = ""
        if c.versus:
            other = by_kind.get((c.versus, c.n_agents))
            if other:
                ratio = f"{rate / other:.3g} x {c.versus}({c.n_agents})"
            else:
                ratio = f"no {c.versus}({c.n_agents}) row"
        lines.append(
            f"{c.name:<38} {c.n_agents:>3} {c.num_envs:>4} {c.steps:>11} {c.resets:>6} "
            f"{rate:>14,.0f} {spread:>6.0%}  {ratio}"
        )
    return "\n".join(lines)


def _one_torch_thread() -> str:
    try:
        import torch
    except ImportError:
        return "no torch"
    torch.set_num_threads(1)
    with contextlib.suppress(RuntimeError):  # already set, or parallel work already ran
        torch.set_num_interop_threads(1)
    return f"torch threads {torch.get_num_threads()}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="fewer, shorter rounds (~30 s)")
    parser.add_argument("--steps", type=int, help="steps per case per round (default: timed)")
    parser.add_argument("--rounds", type=int, help="rounds (default 5, 3 with --quick)")
    parser.add_argument(
        "--budget", type=float, help="seconds per case per round (default 3, 1 with --quick)"
    )
    args = parser.parse_args(argv)
    rounds = args.rounds or (3 if args.quick else 5)
    budget = args.budget or (1.0 if args.quick else 3.0)
    if args.steps is not None and args.steps < 1:
        parser.error("--steps must be >= 1")
    pinned = _pin_to_one_core()
    threads = _one_torch_thread()
    start = time.perf_counter()
    print(
        f"python {platform.python_version()}, numpy {_version('numpy')}, "
        f"torch {_version('torch')}, vmas {_version('vmas')}, pymunk {_version('pymunk')}, "
        f"pettingzoo {_version('pettingzoo')}, pygame {_version('pygame')}, "
        f"formation-env {_version('formation-env')}"
    )
    print(f"{platform.machine()} {platform.processor() or platform.system()}, {pinned}, {threads}")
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
