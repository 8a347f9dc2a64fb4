"""Decisions per second of learned target reassignment: one team against a batch of teams.

Run as ``.venv/bin/python benchmarks/bench_reassignment.py [--quick]
[--seconds S] [--timesteps T] [--profile]``: a few minutes by default, about
one with ``--quick``.

What is measured, on the training settings (``formation_env.learning.DEFAULT_ENV``:
``aibo-diamond``, its own course, noise ``blob-bursts``, big loss 4 frames,
3000 steps per episode, no periodic decisions), decisions per second:

- ``single env``: one ``TargetReassignmentEnv`` stepped with random legal
  actions (seeded), reset when its episode ends (the resets are timed: they
  run the team to its first decision point).
- ``batched VecEnv, B``: ``BatchReassignmentVecEnv(B)`` stepped with random
  legal actions, ``B`` decisions per step (auto-resets inside ``step``).
- ``MaskablePPO learn``: ``MaskablePPO("MlpPolicy", env).learn(T)`` with the
  defaults of ``formation-env train`` (``formation_env.learning.sb3.DEFAULTS``,
  ``n_steps`` fitted to ``T`` as ``train`` fits it), on a ``DummyVecEnv`` of
  one monitored ``TargetReassignmentEnv`` (what ``train --num-envs 1`` builds)
  and on ``VecMonitor(BatchReassignmentVecEnv(16))`` (``train --num-envs
  16``): timesteps trained over wall time, network updates included.

``ratio`` is against the single env (the first block) and against the
single-env ``learn`` (the last block), all measured in the same run. The
``per CPU s`` columns divide by the process's CPU time instead of the wall
time (everything runs on one thread), so that they hold on a machine shared
with other work, where the wall-time rates follow the load. With
``--profile`` the batched step at B = 16 is profiled (cProfile, the 15
functions with the most own time).

Torch runs on one thread (``OMP_NUM_THREADS=1``, ``torch.set_num_threads(1)``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import cProfile
import pstats
import time

import numpy as np

from formation_env.learning import DEFAULT_ENV
from formation_env.learning.batch_vec_env import BatchReassignmentVecEnv
from formation_env.wrappers.target_reassignment import TargetReassignmentEnv

SCENARIO = "aibo-diamond"


def _legal(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(row)) for row in masks])


Rates = tuple[float, float]
"""Decisions per wall second and per CPU second."""


class _Clock:
    """Wall and CPU seconds since it was made."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def rates(self, decisions: float) -> Rates:
        wall, cpu = time.perf_counter() - self.wall, time.process_time() - self.cpu
        return decisions / wall, decisions / cpu


def single_rate(seconds: float) -> Rates:
    env = TargetReassignmentEnv(SCENARIO, **DEFAULT_ENV)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    decisions, clock = 0, _Clock()
    while time.perf_counter() - clock.wall < seconds:
        action = int(rng.choice(np.flatnonzero(env.action_masks())))
        _, _, terminated, truncated, _ = env.step(action)
        decisions += 1
        if terminated or truncated:
            env.reset()
    return clock.rates(decisions)


def batch_rate(b: int, seconds: float) -> Rates:
    env = BatchReassignmentVecEnv(b, SCENARIO, **DEFAULT_ENV)
    rng = np.random.default_rng(0)
    env.seed(0)
    env.reset()
    decisions, clock = 0, _Clock()
    while time.perf_counter() - clock.wall < seconds:
        env.step(_legal(env.action_masks(), rng))
        decisions += b
    return clock.rates(decisions)


def learn_rate(b: int, timesteps: int) -> Rates:
    import torch
    from sb3_contrib import MaskablePPO

    from formation_env.learning import TrainConfig
    from formation_env.learning.sb3 import DEFAULTS, _fitted, _make_env

    torch.set_num_threads(1)
    env = _make_env(TrainConfig("maskable-ppo", SCENARIO, env=dict(DEFAULT_ENV)), b)
    kwargs = _fitted(dict(DEFAULTS["maskable-ppo"]), {}, timesteps, env)
    model = MaskablePPO("MlpPolicy", env, seed=0, verbose=0, **kwargs)
    clock = _Clock()
    model.learn(total_timesteps=timesteps)
    rates = clock.rates(model.num_timesteps)
    env.close()
    return rates


def profile_batch(b: int, steps: int) -> None:
    env = BatchReassignmentVecEnv(b, SCENARIO, **DEFAULT_ENV)
    rng = np.random.default_rng(0)
    env.seed(0)
    env.reset()
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(steps):
        env.step(_legal(env.action_masks(), rng))
    profiler.disable()
    pstats.Stats(profiler).sort_stats("tottime").print_stats(15)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    parser.add_argument("--seconds", type=float, help="seconds per stepping case")
    parser.add_argument("--timesteps", type=int, help="timesteps per learn() case")
    parser.add_argument("--profile", action="store_true", help="profile the B = 16 step")
    args = parser.parse_args(argv)
    seconds = args.seconds or (5.0 if args.quick else 20.0)
    timesteps = args.timesteps or (512 if args.quick else 2048)
    rows: list[tuple[str, Rates, Rates]] = []
    base = single_rate(seconds)
    rows.append(("single env (TargetReassignmentEnv)", base, base))
    for b in (1, 4, 16):
        rows.append((f"batched VecEnv, B = {b}", batch_rate(b, seconds), base))
    learn_single = learn_rate(1, timesteps)
    rows.append((f"MaskablePPO learn({timesteps}), single env", learn_single, learn_single))
    learn_batch = learn_rate(16, timesteps)
    rows.append((f"MaskablePPO learn({timesteps}), B = 16", learn_batch, learn_single))
    _table(rows)
    if args.profile:
        profile_batch(16, 20)


def _table(rows: list[tuple[str, Rates, Rates]]) -> None:
    """Each case's rates and their ratios to its reference's (wall, then CPU)."""
    width = max(len(name) for name, _, _ in rows)
    head = f"{'decisions/s':>12}  {'ratio':>7}  {'per CPU s':>10}  {'ratio':>7}"
    print(f"{'case':<{width}}  {head}")
    for name, (wall, cpu), (base_wall, base_cpu) in rows:
        print(
            f"{name:<{width}}  {wall:>12.1f}  {wall / base_wall:>7.2f}"
            f"  {cpu:>10.1f}  {cpu / base_cpu:>7.2f}"
        )


if __name__ == "__main__":
    main()
