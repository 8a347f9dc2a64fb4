"""Do control graphs from calibrated costs lose their targets less? Episodes of both scenarios.

The scripted baseline runs the hand-made and the calibrated scenario on each
course, the same seeds for both, under one detection-noise model, through the
evaluation's trials (:func:`~formation_env.evaluation.trials.run_trials`).
Two metrics of :data:`~formation_env.baselines.METRIC_KEYS` are compared:
``connected_pct`` (the percentage of steps in which the team was connected:
a legal graph and no follower past the big-loss threshold; higher is better)
and ``big_losses`` (runs of lost frames past the big-loss threshold; lower is
better). Per course and metric: both means, the difference calibrated minus
hand-made with its 95% Welch interval, the Welch p-value, and Holm's
adjustment over the whole family of courses times metrics
(:mod:`~formation_env.evaluation.stats`). A row's verdict is ``better`` or
``worse`` when its Holm-adjusted p-value is below 0.05, else ``no detectable
difference``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from formation_env.arguments import check_seed, check_whole
from formation_env.evaluation.stats import holm, mean_ci, mean_difference, welch
from formation_env.evaluation.trials import Trial, run_trials
from formation_env.scenario import Scenario
from formation_env.world.courses import course_names

__all__ = ["ALPHA", "METRICS", "Comparison", "ComparisonRow", "compare_scenarios"]

METRICS: tuple[tuple[str, int], ...] = (("connected_pct", 1), ("big_losses", -1))
"""The metrics compared, with the sign of a better value (+1: higher is better)."""

ALPHA = 0.05
"""Family-wise error rate of the verdicts (Holm)."""

_SIDES = ("hand-made", "calibrated")


@dataclass(frozen=True)
class ComparisonRow:
    """One course and metric of the comparison.

    Attributes:
        course: The course.
        metric: The metric key.
        hand_made: Mean over the hand-made scenario's trials.
        calibrated: Mean over the calibrated scenario's trials.
        difference: ``calibrated - hand_made``.
        low: Lower end of the difference's 95% Welch interval.
        high: Upper end.
        p: Two-tailed Welch p-value (NaN when nothing can be told apart).
        p_holm: Holm-adjusted over the family of every course and metric.
        verdict: ``better``, ``worse`` or ``no detectable difference`` (for the calibrated).
    """

    course: str
    metric: str
    hand_made: float
    calibrated: float
    difference: float
    low: float
    high: float
    p: float
    p_holm: float
    verdict: str


@dataclass(frozen=True, eq=False)
class Comparison:
    """The episodes of both scenarios and their statistics.

    Attributes:
        rows: One :class:`ComparisonRow` per course and metric, courses in order.
        trials: The trial rows of :func:`~formation_env.evaluation.trials.run_trial`
            with a ``side`` column (``hand-made`` or ``calibrated``).
        policy: The scripted policy.
        noise: The detection-noise model.
        seeds: The seeds of each side's trials.
    """

    rows: tuple[ComparisonRow, ...]
    trials: tuple[dict[str, Any], ...]
    policy: str
    noise: str
    seeds: tuple[int, ...]


def _verdict(difference: float, p_holm: float, sign: int) -> str:
    if math.isnan(p_holm) or p_holm >= ALPHA:
        return "no detectable difference"
    return "better" if difference * sign > 0 else "worse"


def compare_scenarios(
    hand_made: Scenario,
    calibrated: Scenario,
    *,
    courses: Sequence[str] | None = None,
    trials: int = 10,
    seed: int = 0,
    noise: str = "default",
    policy: str = "fixed",
    max_cycles: int = 3000,
    workers: int = 1,
    progress: bool | None = None,
) -> Comparison:
    """Run the scripted ``policy`` on both scenarios on every course and compare them.

    Args:
        hand_made: The hand-made scenario.
        calibrated: The calibrated scenario.
        courses: Course names (default: every built-in course).
        trials: Seeds per scenario and course (``seed``, ``seed + 1``, ...).
        seed: The first seed.
        noise: The detection-noise model of every episode.
        policy: The scripted policy (default ``fixed``: the initial control
            graph throughout, so the comparison is of the graphs alone).
        max_cycles: Steps before an episode is truncated.
        workers: Processes running trials.
        progress: Show a progress bar (``None``: only on a terminal).

    Raises:
        ScenarioError: A bad setting, named.
    """
    check_whole(trials, "trials", minimum=2)
    check_seed(seed)
    names = list(course_names() if courses is None else courses)
    seeds = tuple(range(seed, seed + trials))
    plan = [
        Trial(side, policy, scenario, name, seed=s, noise=noise, max_cycles=max_cycles)
        for name in names
        for side, scenario in zip(_SIDES, (hand_made, calibrated), strict=True)
        for s in seeds
    ]
    results = run_trials(plan, workers=workers, progress=progress)
    rows_out: list[dict[str, Any]] = [
        {"side": t.condition, **row} for t, row in zip(plan, results, strict=True)
    ]
    raw = []
    for name in names:
        for metric, sign in METRICS:
            a, b = (
                [r[metric] for r in rows_out if r["course"] == name and r["side"] == side]
                for side in _SIDES
            )
            d, low, high = mean_difference(a, b)
            raw.append(
                (name, metric, sign, mean_ci(a)[0], mean_ci(b)[0], d, low, high, welch(a, b))
            )
    adjusted = holm(r[-1] for r in raw)
    rows = tuple(
        ComparisonRow(
            course=name,
            metric=metric,
            hand_made=ma,
            calibrated=mb,
            difference=d,
            low=low,
            high=high,
            p=p,
            p_holm=q,
            verdict=_verdict(d, q, sign),
        )
        for (name, metric, sign, ma, mb, d, low, high, p), q in zip(raw, adjusted, strict=True)
    )
    return Comparison(rows, tuple(rows_out), policy, noise, seeds)
