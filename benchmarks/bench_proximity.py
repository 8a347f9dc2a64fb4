"""What the proximity ring costs a batched step: its kernel against the whole step, same run.

Run as ``.venv/bin/python benchmarks/bench_proximity.py [--rounds R] [--steps K]``
(about 20 s). For ``formation_env.vector_env`` with 256 teams on the
``pillars`` course (8 obstacles with the arena's walls), N = 4
(``aibo-diamond``) and N = 9 (``stairs-9-mixed``), it times ``venv.step`` with
random actions, and separately the proximity kernel
(:func:`formation_env.kernels.events.fill_proximity`) on the same batch's
poses, and prints microseconds per batched step, per team-step, and the
kernel's share of the step. The median of the rounds is reported.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import formation_env
from formation_env.envs import layout
from formation_env.kernels.events import fill_proximity

TEAMS = 256


def _case(scenario: str, rounds: int, steps: int) -> tuple[str, float, float]:
    venv = formation_env.vector_env(scenario=scenario, num_envs=TEAMS, course="pillars")
    venv.reset(seed=0)
    n = len(venv.possible_agents)
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1.0, 1.0, (16, TEAMS, n, 3)).astype(np.float32)
    for k in range(20):  # compile and warm up
        venv.step(pool[k % 16])
    core = venv.core
    shapes, world = core.events.shapes, core.world
    columns = np.array(
        [
            layout.obs_index(f)
            for f in ("obstacle_gap", "obstacle_bearing", "robot_gap", "robot_bearing")
        ]
    )
    out = np.zeros((TEAMS, n, layout.OBSERVATION_SIZE), dtype=np.float32)
    step_times, ring_times = [], []
    for _ in range(rounds):
        start = time.perf_counter()
        for k in range(steps):
            venv.step(pool[k % 16])
        step_times.append((time.perf_counter() - start) / steps)
        start = time.perf_counter()
        for _ in range(steps):
            fill_proximity(
                world._positions, world._headings, core.radii, shapes.edges, shapes.parts,
                shapes.boxes, layout.PROXIMITY_RANGE, columns, out,
            )  # fmt: skip
        ring_times.append((time.perf_counter() - start) / steps)
    return f"{scenario} (N = {n})", statistics.median(step_times), statistics.median(ring_times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--rounds", type=int, default=5, help="rounds (median reported)")
    parser.add_argument("--steps", type=int, default=200, help="batched steps per round")
    args = parser.parse_args(argv)
    rows = [_case(s, args.rounds, args.steps) for s in ("aibo-diamond", "stairs-9-mixed")]
    print(f"| case ({TEAMS} teams) | step us | ring us | ring us / team-step | ring share |")
    print("|---|---|---|---|---|")
    for name, step, ring in rows:
        print(
            f"| {name} | {step * 1e6:.0f} | {ring * 1e6:.0f} | {ring * 1e6 / TEAMS:.2f} "
            f"| {ring / step:.1%} |"
        )


if __name__ == "__main__":
    main()
