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

Both sides run in the same world. The env reads a sensor's marker costs as
physics (a cost ``c`` scales detection by ``exp(-c)``), and the calibrated
scenario's marker costs are the colours' visibility measured in the
hand-made world, so run as they are they would count it twice. Each side
therefore runs with the colour visibilities that give both the same
detection of every colour (:func:`same_world`), so that only the control
graphs differ.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from formation_env.arguments import check_seed, check_whole
from formation_env.calibration.run import world_options
from formation_env.envs.options import team_markers
from formation_env.evaluation.stats import holm, mean_ci, mean_difference, welch
from formation_env.evaluation.trials import Trial, run_trials
from formation_env.scenario import Scenario
from formation_env.world.config import DetectionModel
from formation_env.world.courses import course_names
from formation_env.world.detection import marker_factors
from formation_env.world.sensing import marker_visibility

__all__ = [
    "ALPHA",
    "METRICS",
    "SIDES",
    "Comparison",
    "ComparisonRow",
    "SharedWorld",
    "compare_scenarios",
    "same_world",
]

METRICS: tuple[tuple[str, int], ...] = (("connected_pct", 1), ("big_losses", -1))
"""The metrics compared, with the sign of a better value (+1: higher is better)."""

ALPHA = 0.05
"""Family-wise error rate of the verdicts (Holm)."""

SIDES = ("hand-made", "calibrated")
"""The two sides of the comparison, as the trial rows' ``side`` column names them."""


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
        world: The detection models both sides ran under (:func:`same_world`).
    """

    rows: tuple[ComparisonRow, ...]
    trials: tuple[dict[str, Any], ...]
    policy: str
    noise: str
    seeds: tuple[int, ...]
    world: SharedWorld


@dataclass(frozen=True, eq=False)
class SharedWorld:
    """The detection models under which both scenarios see the same colours.

    Attributes:
        hand_made: The hand-made side's detection model.
        calibrated: The calibrated side's detection model.
        shift: How far the shared world lowers a colour's detection below
            the measured world, nats (the largest over sensors and colours; 0:
            the measured world itself).
        mismatch: The largest difference between the two sides' detection of
            any colour by any sensor, nats (0: the same world).
    """

    hand_made: DetectionModel
    calibrated: DetectionModel
    shift: float
    mismatch: float


def same_world(hand_made: Scenario, calibrated: Scenario, noise: str) -> SharedWorld:
    """Detection models under which both scenarios see each colour alike, as measured.

    In the env a target's colour scales detection twice: by the model's
    visibility of the colour and by the sensor's marker cost ``c`` of it
    (``exp(-c)``, for scenario markers). The calibrated marker costs carry
    the visibility measured in the hand-made world, so run as they are they
    would count it twice. Per colour, with ``T`` the measured world's factor
    (visibility times ``exp(-c)`` of the hand-made costs) and ``K = exp(-c)``
    of the calibrated costs, both sides get the factor ``min(T, K)``: the
    calibrated side the visibility ``min(T / K, 1)``, the hand-made side
    ``min(T, K)`` divided by its own marker factor. That is the measured
    world except where a calibrated cost exceeds what the colour loses
    there (a sampling error: a visibility cannot exceed 1), where both sides
    lose the same little more. Factors are geometric means over the sensors
    that see the colour, so both sides agree exactly when every sensor's
    calibrated costs differ from the hand-made ones alike (one robot type).
    """
    base = world_options(hand_made, noise).detection
    colours = team_markers(hand_made)
    measured = marker_factors(hand_made, marker_visibility(base, colours))
    hand_own = marker_factors(hand_made, np.ones(len(colours)))
    cal_own = marker_factors(calibrated, np.ones(len(colours)))
    n = len(colours)
    pairs = [
        (i, k, j)
        for i in range(n)
        for k in range(len(hand_made.robot_type(i).sensors))
        for j in range(n)
        if j != i
    ]

    def mean(values: list[float]) -> float:
        kept = [v for v in values if v > 0]
        return float(np.exp(np.mean(np.log(kept)))) if kept else 0.0

    seen_by: dict[str, list[tuple[int, int, int]]] = {}
    for i, k, j in pairs:
        seen_by.setdefault(colours[j], []).append((i, k, j))
    hand_vis, cal_vis = {}, {}
    for colour, where in seen_by.items():
        truth = mean([measured[p] for p in where])
        own = mean([cal_own[p] for p in where])
        shared = min(truth, own)
        cal_vis[colour] = min(1.0, shared / own) if own > 0 else 0.0
        hand = mean([hand_own[p] for p in where])
        hand_vis[colour] = min(1.0, shared / hand) if hand > 0 else 0.0
    world = SharedWorld(
        hand_made=dataclasses.replace(base, marker_visibility=hand_vis),
        calibrated=dataclasses.replace(base, marker_visibility=cal_vis),
        shift=max((_gap(hand_vis[colours[j]] * hand_own[i, k, j], measured[i, k, j])
                   for i, k, j in pairs), default=0.0),
        mismatch=max((_gap(cal_vis[colours[j]] * cal_own[i, k, j],
                           hand_vis[colours[j]] * hand_own[i, k, j])
                      for i, k, j in pairs), default=0.0),
    )  # fmt: skip
    return world


def _gap(a: float, b: float) -> float:
    """``|ln(a / b)|`` in nats, 0 for equal values, ``inf`` when only one is 0."""
    if math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0):
        return 0.0
    return math.inf if min(a, b) == 0.0 else abs(math.log(a / b))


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
    world = same_world(hand_made, calibrated, noise)
    sides = ((hand_made, world.hand_made), (calibrated, world.calibrated))
    plan = [
        Trial(
            side,
            policy,
            scenario,
            name,
            seed=s,
            noise=noise,
            max_cycles=max_cycles,
            detection=detection,
        )
        for name in names
        for side, (scenario, detection) in zip(SIDES, sides, strict=True)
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
                for side in SIDES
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
    return Comparison(rows, tuple(rows_out), policy, noise, seeds, world)
