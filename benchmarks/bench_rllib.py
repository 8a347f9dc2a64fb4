"""Decisions per second of RLlib PPO training: one team per env against the batched core.

Run as ``.venv/bin/python benchmarks/bench_rllib.py [--quick] [--iterations N]
[--batch T]``: a few minutes on the training settings, about one with ``--quick``.

What is measured: RLlib's PPO (new API stack, Ray 2.61, a local Ray instance
of 2 CPUs) trained ``N`` iterations of ``T`` env steps each, after one
iteration of warm-up (the env runners' first reset and the first update),
as decisions (env steps) over wall time, network updates included:

- ``single team``: the single-agent ``TargetReassignmentEnv`` (its flat
  observation, ``invalid_action="keep"``), one env per env runner
  (``gym_env_vectorize_mode="sync"``): one decision per policy call;
- ``batched, B``: ``formation_env.learning.rllib_batch.GymBatchReassignment``,
  ``B`` teams of one batched core per env runner
  (``gym_env_vectorize_mode="vector_entry_point"``, ``num_envs_per_env_runner=B``).

``runners`` is ``num_env_runners``: 0 samples in the driver, 1 or 2 in Ray
actors. ``ratio`` is against the single team in the driver, measured in the
same run. The settings are ``formation_env.learning.DEFAULT_ENV`` (big loss
4, ``blob-bursts``, 3000 steps per episode); ``--quick`` adds a decision
every 5 steps and cuts episodes to 400 steps.

Also printed: the share of forced ``keep`` samples (a robot with nothing to
choose) in the parallel PettingZoo env, over 3 episodes (at most 1000 steps)
of random legal choices on three scenarios, with every robot an agent, with
``only_deciding=True``, and with ``auto_keep=True`` as well. ``--forced-only``
prints only those.

Torch runs on one thread (``OMP_NUM_THREADS=1``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time
from typing import Any

import numpy as np

from formation_env.learning import DEFAULT_ENV

SCENARIO = "aibo-diamond"


def _single_env(env_config: dict[str, Any]) -> Any:
    from formation_env.wrappers.target_reassignment import TargetReassignmentEnv

    return TargetReassignmentEnv(SCENARIO, invalid_action="keep", **env_config["env"])


def _batch_env(env_config: dict[str, Any]) -> Any:
    from formation_env.learning.rllib_batch import make_batch_env

    return make_batch_env({"scenario": SCENARIO, **env_config})


def rate(env: dict[str, Any], b: int | None, runners: int, iterations: int, batch: int) -> float:
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    name = "bench_single" if b is None else "bench_batch"
    register_env(name, _single_env if b is None else _batch_env)
    config = (
        PPOConfig()
        .environment(name, env_config={"env": env})
        .env_runners(
            num_env_runners=runners,
            num_envs_per_env_runner=b or 1,
            gym_env_vectorize_mode="sync" if b is None else "vector_entry_point",
        )
        .training(train_batch_size_per_learner=batch, minibatch_size=min(128, batch), num_epochs=1)
        .rl_module(model_config={"fcnet_hiddens": [64, 64]})
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = algo.train()  # warm-up
        before = _steps(result)
        start = time.perf_counter()
        for _ in range(iterations):
            result = algo.train()
        return (_steps(result) - before) / (time.perf_counter() - start)
    finally:
        algo.stop()


def _steps(result: dict[str, Any]) -> float:
    runners = result.get("env_runners", {})
    return float(runners.get("num_env_steps_sampled_lifetime", 0))


def forced_share(
    scenario: str, env: dict[str, Any], mode: dict[str, bool], episodes: int = 3
) -> tuple[int, float]:
    from formation_env.wrappers.target_reassignment import ParallelTargetReassignmentEnv

    par = ParallelTargetReassignmentEnv(scenario, invalid_action="keep", **mode, **env)
    rng = np.random.default_rng(0)
    samples = forced = 0
    for episode in range(episodes):
        observations, _ = par.reset(seed=episode)
        while par.agents:
            actions = {}
            for agent, obs in observations.items():
                legal = np.flatnonzero(obs["action_mask"])
                samples += 1
                forced += len(legal) == 1
                actions[agent] = int(rng.choice(legal))
            observations, *_ = par.step(actions)
    return samples, 100.0 * forced / max(samples, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short episodes, frequent decisions")
    parser.add_argument("--iterations", type=int, default=2, help="timed training iterations")
    parser.add_argument("--batch", type=int, default=512, help="env steps per iteration")
    parser.add_argument("--sizes", default="16", help="batch sizes B, e.g. 4,16")
    parser.add_argument("--forced-only", action="store_true", help="only the forced-keep shares")
    args = parser.parse_args()
    env = dict(DEFAULT_ENV)
    if args.quick:
        env.update(decision_interval=5, max_cycles=400)

    if args.forced_only:
        _forced(env)
        return
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        cases: list[tuple[str, int | None, int]] = [("single team", None, r) for r in (0, 2)]
        for b in (int(x) for x in args.sizes.split(",")):
            cases += [(f"batched, B = {b}", b, r) for r in (0, 1, 2)]
        print(f"settings: {env}, {args.iterations} x {args.batch} env steps per case")
        print("| case | runners | decisions/s | ratio |")
        print("|---|---|---|---|")
        base = None
        for label, b, runners in cases:
            value = rate(env, b, runners, args.iterations, args.batch)
            base = base or value
            print(f"| {label} | {runners} | {value:.1f} | {value / base:.2f} |", flush=True)
    finally:
        ray.shutdown()
    _forced(env)


def _forced(env: dict[str, Any]) -> None:
    modes: dict[str, dict[str, bool]] = {
        "every robot": {},
        "only_deciding": {"only_deciding": True},
        "only_deciding + auto_keep": {"only_deciding": True, "auto_keep": True},
    }
    short = {**env, "max_cycles": min(int(env["max_cycles"]), 1000)}
    print(f"forced keep samples, 3 episodes of random legal choices, {short}:")
    for scenario in (SCENARIO, "square-8-mixed", "stairs-9-type4"):
        for label, mode in modes.items():
            samples, share = forced_share(scenario, short, mode)
            print(f"  {scenario}, {label}: {samples} samples, {share:.1f}% forced keep")


if __name__ == "__main__":
    main()
