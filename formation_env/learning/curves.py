"""Learning curves: the policy being trained, scored on held-out seeds as training goes.

Every ``eval_every`` timesteps the callback of :func:`curve_callback` runs the
current policy, deterministically (its most likely legal slot, as a trained
model runs), on ``eval_episodes`` episodes seeded from
:data:`~formation_env.evaluation.compare.HELD_OUT_SEED` on (the seeds
``formation-env compare`` and the leaderboard score on; training draws its own
episode seeds elsewhere), and records the episodes' mean time connected,
formation kept and return. At the end of training the rows go to
``learning_curve.csv`` in the model directory, and, with matplotlib (the
``viz`` extra), a figure ``learning_curve.png``. The same held-out seeds at
every point make the points comparable with one another.

Scoring costs episodes: ``eval_episodes`` full episodes (a few seconds each on
the diamond) per point, so a curve of ten points on three episodes adds about
a minute and a half to a training run.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.learning import TrainConfig

__all__ = ["CURVE_COLUMNS", "curve_callback", "held_out_scores", "read_curve", "write_curve"]

CURVE_COLUMNS: tuple[str, ...] = (
    "timesteps",
    "connected_pct",
    "formation_pct_both",
    "episode_return",
)
"""Columns of ``learning_curve.csv``: timesteps trained, then the held-out means."""

Chooser = Callable[[npt.NDArray[np.float32], npt.NDArray[np.bool_]], int]


def held_out_scores(
    choose: Chooser, config: TrainConfig, episodes: int, seed: int
) -> dict[str, float]:
    """Mean time connected (%), formation kept (%) and return of ``episodes`` episodes.

    Episode ``k`` has seed ``seed + k``; ``choose`` picks every decision's
    slot from its observation and mask, under the reassignment process of
    ``config`` (scenario, course, env options and task).
    """
    from formation_env.wrappers.play import play
    from formation_env.wrappers.reassignment import Reassignment

    scenario, course, options = config.process_args()
    process = Reassignment(scenario, course, **options)
    connected, formation, returns = [], [], []
    for k in range(episodes):
        total = play(process, lambda p: choose(p.observation(), p.mask()), seed + k)
        metrics = process.metrics()
        connected.append(metrics["connected_pct"])
        formation.append(metrics["formation_pct_both"])
        returns.append(total)
    return {
        "connected_pct": float(np.mean(connected)),
        "formation_pct_both": float(np.mean(formation)),
        "episode_return": float(np.mean(returns)),
    }


def curve_callback(config: TrainConfig, every: int, episodes: int, seed: int) -> Any:
    """An SB3 callback scoring the model every ``every`` timesteps (and at the end).

    Points are taken between rollouts, where the policy has been updated on
    every timestep collected so far (so ``every`` is rounded up to whole
    rollouts). Its ``rows`` hold one dict of :data:`CURVE_COLUMNS` per point,
    the first at 0 timesteps (the untrained policy), the last the policy saved.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    from formation_env.learning.sb3_policy import SB3Policy

    class _Curve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, float]] = []
            self._next = 0

        def _score(self) -> None:
            policy = SB3Policy(config, self.model)
            scores = held_out_scores(policy.choose, config, episodes, seed)
            self.rows.append({"timesteps": float(self.num_timesteps), **scores})
            self._next = self.num_timesteps + every

        def _on_training_start(self) -> None:
            self._score()

        def _on_rollout_start(self) -> None:
            # Between two rollouts the policy has learned from every timestep so far.
            if self.num_timesteps >= self._next and self.num_timesteps > self.rows[-1]["timesteps"]:
                self._score()

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            if self.rows[-1]["timesteps"] < self.num_timesteps:
                self._score()

    return _Curve()


def read_curve(folder: Path) -> list[dict[str, float]]:
    """The rows of ``folder/learning_curve.csv`` (none if it is missing), to extend on resuming."""
    table = folder / "learning_curve.csv"
    if not table.is_file():
        return []
    with table.open(newline="") as handle:
        return [{k: float(row[k]) for k in CURVE_COLUMNS} for row in csv.DictReader(handle)]


def write_curve(rows: list[dict[str, float]], folder: Path) -> list[Path]:
    """Write ``learning_curve.csv`` (and ``learning_curve.png`` with matplotlib) into ``folder``."""
    table = folder / "learning_curve.csv"
    with table.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(CURVE_COLUMNS))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row[k] for k in CURVE_COLUMNS})
    written = [table]
    try:
        from matplotlib.figure import Figure
    except ImportError:
        return written
    steps = [r["timesteps"] for r in rows]
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    ax.plot(steps, [r["connected_pct"] for r in rows], marker="o", label="time connected")
    ax.plot(steps, [r["formation_pct_both"] for r in rows], marker="s", label="formation kept")
    ax.set_xlabel("timesteps trained (decisions)")
    ax.set_ylabel("% on held-out seeds")
    ax.set_title("Learning curve")
    ax.legend()
    fig.tight_layout()
    figure = folder / "learning_curve.png"
    fig.savefig(figure, dpi=100)
    return [*written, figure]
