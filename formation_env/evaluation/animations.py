"""One short animation per condition in the reports of ``evaluate`` and ``compare``.

After the statistics are known, each condition's representative trial, the
one whose value of the experiment's main metric (:func:`main_metric`) is
nearest the condition's median (the lowest seed on a tie), is run again by
its seed with frames kept: the same episode, since an episode depends only
on its trial and seed, now drawn by the follow camera. The animation is a
looping GIF of :data:`FRAMES` frames at most (one frame in
``ceil(steps / FRAMES)`` steps, and the last) at :data:`FPS` frames per
second, :data:`SIZE` pixels, so a few seconds and a few hundred kB; the
report links it under its condition with the trial's seed and value.
``--no-videos`` leaves them out.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from formation_env.evaluation.spec import Experiment
from formation_env.evaluation.trials import Trial, run_trial

__all__ = [
    "FPS",
    "FRAMES",
    "SIZE",
    "Animation",
    "animations_section",
    "experiment_animations",
    "frame_every",
    "keep_frames",
    "main_metric",
    "render_options",
    "representatives",
    "video_options",
    "write_animations",
]

FRAMES: Final = 32
"""Frames of an animation (besides the first): a few seconds at :data:`FPS`."""

FPS: Final = 8
"""Frames per second of an animation."""

SIZE: Final = (400, 304)
"""Width and height of an animation's frames, px (multiples of 16)."""

FOLDER: Final = "animations"
"""Where a report's animations go, beside its ``report.md``."""


@dataclass(frozen=True)
class Animation:
    """One condition's animation, as the report links it.

    Attributes:
        condition: The condition's values, column to value.
        path: The file, relative to the report.
        seed: The representative trial's seed.
        metric: The metric it represents.
        value: Its value of ``metric``; ``median`` the condition's median.
        median: The condition's median of ``metric``.
        frames: Frames written.
    """

    condition: Mapping[str, Any]
    path: str
    seed: int
    metric: str
    value: float
    median: float
    frames: int


def main_metric(spec: Experiment) -> str:
    """The metric an experiment is mainly about: its first finding's, else its first figure's."""
    if spec.expectations:
        return spec.expectations[0].metric
    if spec.bars:
        return spec.bars[0].metric
    return "position_error_mm"


def _number(value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return math.nan
    return number


def representatives(
    rows: Sequence[Mapping[str, Any]], by: Sequence[str], metric: str
) -> list[tuple[dict[str, Any], int, float]]:
    """Per condition (rows sharing the ``by`` columns), its representative row and median.

    Returns:
        ``(condition, row index, median)`` in the order conditions first
        appear; the row is the one nearest the median of ``metric`` (finite
        values only; the lowest seed, then the first row, on a tie; the first
        row when no value is finite).
    """
    groups: dict[tuple[Any, ...], list[int]] = {}
    for k, row in enumerate(rows):
        groups.setdefault(tuple(row.get(c) for c in by), []).append(k)
    chosen = []
    for key, members in groups.items():
        values = [(k, _number(rows[k].get(metric))) for k in members]
        finite = sorted(v for _, v in values if math.isfinite(v))
        if not finite:
            chosen.append((dict(zip(by, key, strict=True)), members[0], math.nan))
            continue
        middle = len(finite) // 2
        median = finite[middle] if len(finite) % 2 else (finite[middle - 1] + finite[middle]) / 2
        best = min(
            (k for k, v in values if math.isfinite(v)),
            key=lambda k: (abs(_number(rows[k].get(metric)) - median), rows[k].get("seed", 0), k),
        )
        chosen.append((dict(zip(by, key, strict=True)), best, median))
    return chosen


def frame_every(steps: int) -> int:
    """Keep one frame in this many steps, for at most :data:`FRAMES` frames (and the first)."""
    return max(1, math.ceil(steps / FRAMES))


def video_options(steps: int) -> dict[str, Any]:
    """The keywords of :func:`~formation_env.baselines.run.run_scripted` that make the animation."""
    width, height = SIZE
    return {
        "video_every": frame_every(steps),
        "video_fps": FPS,
        "render_width": width,
        "render_height": height,
    }


def _slug(condition: Mapping[str, Any], taken: set[str]) -> str:
    text = "-".join(str(v) for v in condition.values()) or "all"
    slug = re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-").lower()[:80] or "condition"
    name, k = slug, 2
    while name in taken:
        name, k = f"{slug}-{k}", k + 1
    taken.add(name)
    return name


def write_animations(
    rows: Sequence[Mapping[str, Any]],
    by: Sequence[str],
    metric: str,
    folder: Path,
    run: Callable[[int, Path, dict[str, Any]], Any],
) -> list[Animation]:
    """Run each condition's representative trial again and write its GIF into ``folder``.

    Args:
        rows: The experiment's rows (those its tables summarise).
        by: The columns that define a condition.
        metric: The metric whose median picks the trial (:func:`main_metric`).
        folder: The report's ``animations`` directory (created).
        run: ``run(row index, path, options)`` re-runs that row's trial with
            the video ``options`` (:func:`video_options`) writing to ``path``.

    Returns:
        The animations, in the order of the conditions.
    """
    folder.mkdir(parents=True, exist_ok=True)
    taken: set[str] = set()
    made = []
    for condition, index, median in representatives(rows, by, metric):
        row = rows[index]
        path = folder / f"{_slug(condition, taken)}.gif"
        steps = int(_number(row.get("steps")) if math.isfinite(_number(row.get("steps"))) else 1)
        run(index, path, video_options(steps))
        frames = math.ceil(steps / frame_every(steps)) + 1
        made.append(
            Animation(
                condition=condition,
                path=f"{folder.name}/{path.name}",
                seed=int(row.get("seed", 0)),
                metric=metric,
                value=_number(row.get(metric)),
                median=median,
                frames=frames,
            )
        )
    return made


def animations_section(animations: Sequence[Animation], compare: str | None = None) -> str:
    """The report's section: each condition's animation, with its seed and value.

    With ``compare`` (a column of every condition, e.g. ``policy``), the
    animations of conditions that differ only in it stand side by side in one
    table row (``static`` beside ``dynamic``); otherwise one after another.
    """
    if not animations:
        return ""
    metric = animations[0].metric
    lines = [
        "## One run per condition",
        "",
        f"Each condition's trial nearest its median `{metric}`, run again by its seed "
        "(follow camera: edges coloured by sensor, red crosses on robots that lost their "
        "target and dashed rings on the targets they lost, amber badges on robots waiting "
        f"for a switch). One frame in every few steps, at {FPS} frames per second.",
        "",
    ]

    def name_of(condition: Mapping[str, Any]) -> str:
        return ", ".join(f"{k} {v}" for k, v in condition.items()) or "all trials"

    def cell(a: Animation) -> str:
        shown = f"{a.value:.4g} (median {a.median:.4g})"
        return f"![{name_of(a.condition)}, seed {a.seed}]({a.path})<br>seed {a.seed}: {shown}"

    if compare is not None and all(compare in a.condition for a in animations):
        columns = list(dict.fromkeys(str(a.condition[compare]) for a in animations))
        rows: dict[str, dict[str, Animation]] = {}
        for a in animations:
            rest = {k: v for k, v in a.condition.items() if k != compare}
            rows.setdefault(name_of(rest), {})[str(a.condition[compare])] = a
        lines += [
            f"| | {' | '.join(f'{compare} {c}' for c in columns)} |",
            f"|---|{'---|' * len(columns)}",
        ]
        for name, cells in rows.items():
            row = [cell(cells[c]) if c in cells else "" for c in columns]
            lines.append(f"| {name} | {' | '.join(row)} |")
        return "\n".join([*lines, ""])
    for a in animations:
        lines += [
            f"### {name_of(a.condition)}",
            "",
            f"Seed {a.seed}: `{metric}` {a.value:.4g} (median {a.median:.4g}).",
            "",
            f"![{name_of(a.condition)}, seed {a.seed}]({a.path})",
            "",
        ]
    return "\n".join(lines)


def experiment_animations(
    spec: Experiment, rows: Sequence[Mapping[str, Any]], plan: Sequence[Trial], work: Path
) -> str:
    """Write an experiment's animations into ``work/animations``; the report's section.

    ``plan`` holds the trials of ``rows``, in their order.
    """

    def run(index: int, path: Path, options: dict[str, Any]) -> None:
        run_trial(plan[index], video=path, **options)

    started = time.perf_counter()
    made = write_animations(rows, spec.by, main_metric(spec), work / FOLDER, run)
    took = time.perf_counter() - started
    section = animations_section(made, spec.compare)
    return section + f"\n(The animations took {took:.1f} s to write.)\n"


def render_options(video: dict[str, Any]) -> dict[str, Any]:
    """The env options that draw the frames of ``video`` (none without one)."""
    if not video:
        return {}
    options: dict[str, Any] = {"render_mode": "rgb_array"}
    for key in ("render_width", "render_height"):
        if key in video:
            options[key] = video[key]
    return options


def keep_frames(process: Any, every: int) -> list[Any]:
    """Frames of a reassignment process's env, kept by its ``on_step`` hook.

    Set it before ``process.reset``, which already runs the first steps: the
    hook keeps the frame after the first step and one in ``every`` steps
    after it; the caller adds the last frame.
    """
    frames: list[Any] = []
    count = [0]

    def keep() -> None:
        count[0] += 1
        if (count[0] == 1 or count[0] % every == 0) and process.env.agents:
            frames.append(process.env.render())

    process.on_step = keep
    return frames
