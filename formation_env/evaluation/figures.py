"""Figures of the evaluation, as in thesis Figures 5.5-5.14: bar charts and average formations.

* :func:`bar_chart`: one metric's group means from :func:`~.summary.summarise`
  as grouped bars with confidence-interval error bars.
* :func:`formation_chart`: each condition's average formation (every robot's
  mean place relative to the leader) over the ideal one.
* :func:`save_figure`: the atomic PNG save both use.

matplotlib (the ``viz`` extra) is imported only when a figure is drawn, and only
its object API (:class:`matplotlib.figure.Figure`) is used: no pyplot, so no
global state and no window.
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from formation_env.errors import ScenarioError
from formation_env.files import save_figure_file

__all__ = ["bar_chart", "formation_chart", "save_figure"]

Row = Mapping[str, Any]
Cell = tuple[float | None, float | None, float | None]
"""A bar's (mean, ci_low, ci_high); ``None`` where unknown."""
Grid = list[list[float | None]]
"""One value per hue (outer) and category (inner)."""


def _figure(**options: Any) -> Any:
    """A new :class:`matplotlib.figure.Figure`, with an install hint when matplotlib is missing."""
    try:
        module = importlib.import_module("matplotlib.figure")
    except ImportError as exc:
        raise ScenarioError(
            "figures", "needs matplotlib: pip install 'formation-env[viz]'"
        ) from exc
    return module.Figure(**options)


def save_figure(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save ``fig`` at 100 dpi atomically: a temporary file beside ``path``, then a replace.

    Missing parent directories are created. The format follows the suffix of
    ``path`` (PNG when it has none); nothing half-written is ever left behind.

    Args:
        fig: A :class:`matplotlib.figure.Figure`.
        path: The image file.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fmt = target.suffix[1:].lower() or "png"
    return save_figure_file(fig, target, dpi=100, format=fmt)


def _matching(
    groups: Sequence[Mapping[str, Any]], filter: Mapping[str, Any] | None
) -> list[Mapping[str, Any]]:
    """The summary groups whose key has every ``(column, value)`` of ``filter``."""
    return [g for g in groups if all(g["key"][c] == v for c, v in (filter or {}).items())]


def _bar_data(
    summary: Mapping[str, Any],
    metric: str,
    x: str | None,
    hue: str,
    filter: Mapping[str, Any] | None,
) -> tuple[list[Any], list[Any], Grid, Grid, Grid]:
    """The bars of :func:`bar_chart`: categories, hues and per-hue rows of means and bounds.

    ``means[h][c]`` is the mean of hue ``hues[h]`` at category ``categories[c]``
    (``None`` when no group or a NaN mean); likewise ``lows`` and ``highs``.
    With ``x`` ``None`` there is one category, ``None``.
    """
    groups: list[Mapping[str, Any]] = list(summary["groups"])
    if not any(metric in group["metrics"] for group in groups):
        raise ScenarioError("metric", f"no group of the summary has metric {metric!r}")
    columns = list(summary["by"])
    for field, column in (("x", x), ("hue", hue), *(("filter", c) for c in filter or {})):
        if column is not None and column not in columns:
            raise ScenarioError(field, f"{column!r} is not a column of the summary {columns!r}")
    chosen = _matching(groups, filter)
    if not chosen:
        raise ScenarioError("filter", f"{dict(filter or {})!r} matches no group")
    categories = list(dict.fromkeys(None if x is None else g["key"][x] for g in chosen))
    hues = list(dict.fromkeys(g["key"][hue] for g in chosen))
    cells: dict[tuple[int, int], Cell] = {}
    for group in chosen:
        c = categories.index(None if x is None else group["key"][x])
        h = hues.index(group["key"][hue])
        if (h, c) in cells:
            loose = [k for k in columns if k not in (x, hue, *(filter or {}))]
            raise ScenarioError("filter", f"several groups share a bar; fix the columns {loose!r}")
        stats = group["metrics"].get(metric, {})
        cells[h, c] = (stats.get("mean"), stats.get("ci_low"), stats.get("ci_high"))
    empty: Cell = (None, None, None)
    grid = [[cells.get((h, c), empty) for c in range(len(categories))] for h in range(len(hues))]
    means, lows, highs = ([[cell[i] for cell in row] for row in grid] for i in range(3))
    return categories, hues, means, lows, highs


def bar_chart(
    summary: Mapping[str, Any],
    metric: str,
    path: str | os.PathLike[str],
    *,
    x: str | None = None,
    hue: str | None = None,
    title: str = "",
    ylabel: str = "",
    filter: Mapping[str, Any] | None = None,
) -> Path:
    """Draw ``metric``'s group means as grouped bars with confidence-interval error bars.

    Bars stand at the values of ``x`` along the horizontal axis, one bar colour
    per value of ``hue`` (with a legend), both in order of first appearance. A
    group whose mean is ``None`` (NaN) has no bar, and a bar whose interval is
    ``None`` has no error bar.

    Args:
        summary: The result of :func:`~.summary.summarise`.
        metric: The metric to draw, e.g. ``"switches"``.
        path: The image file (PNG); parent directories are created.
        x: Key column of the categories, e.g. ``"big_loss"``. Default: the
            first column of ``summary["by"]`` other than ``hue``, or one
            category when there is none.
        hue: Key column of the bar colours. Default: ``summary["compare"]``.
        title: Figure title.
        ylabel: Vertical axis label, with its unit. Default: ``metric``.
        filter: Key column -> value; only matching groups are drawn, e.g.
            ``{"course": "turns"}``.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ScenarioError: No group has ``metric``; ``x``, ``hue`` or a ``filter``
            column is not in ``summary["by"]``; ``filter`` matches no group; or
            several groups would share a bar. Also when matplotlib is missing.
    """
    hue = summary["compare"] if hue is None else hue
    if x is None:
        x = next((c for c in summary["by"] if c != hue), None)
    categories, hues, means, lows, highs = _bar_data(summary, metric, x, hue, filter)
    floor, ceiling = metric_range(metric)
    lows = [[None if v is None else max(floor, v) for v in row] for row in lows]
    highs = [[None if v is None else min(ceiling, v) for v in row] for row in highs]
    fig = _figure(figsize=(min(14.0, max(4.8, 0.6 * len(categories) * len(hues) + 2.5)), 4.2))
    fig.set_layout_engine("constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(hues)
    for h, value in enumerate(hues):
        shift = (h - (len(hues) - 1) / 2) * width
        bars = [(c + shift, m) for c, m in enumerate(means[h]) if m is not None]
        ax.bar(
            [b[0] for b in bars], [b[1] for b in bars], width, color=f"C{h % 10}", label=str(value)
        )
        errs = [
            (c + shift, m, m - lo, hi - m)
            for c, (m, lo, hi) in enumerate(zip(means[h], lows[h], highs[h], strict=True))
            if m is not None and lo is not None and hi is not None
        ]
        if errs:
            ax.errorbar(
                [e[0] for e in errs],
                [e[1] for e in errs],
                yerr=[[e[2] for e in errs], [e[3] for e in errs]],
                fmt="none",
                ecolor="black",
                capsize=3,
                lw=1,
            )
    ax.set_xticks(range(len(categories)), ["" if c is None else str(c) for c in categories])
    ax.set_xlabel(x or "")
    ax.set_ylabel(ylabel or metric)
    ax.legend(title=hue, fontsize=8)
    groups = _matching(summary["groups"], filter)
    counts = sorted({int(g["metrics"][metric]["n"]) for g in groups if metric in g["metrics"]})
    n = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    caption = f"bars: means; whiskers: 95% t intervals (clipped to the metric's range); n = {n}"
    ax.set_title(f"{title}\n{caption}" if title else caption, fontsize=9)
    return save_figure(fig, path)


def metric_range(metric: str) -> tuple[float, float]:
    """The values ``metric`` can take (intervals are clipped to it when drawn).

    [0, 100] for percentages, [0, inf) for times,
    errors and counts, anything for offsets.

    >>> metric_range("connected_pct"), metric_range("leader_offset_x_mm")
    ((0.0, 100.0), (-inf, inf))
    """
    if metric.endswith("_pct"):
        return 0.0, 100.0
    if "offset" in metric:
        return -math.inf, math.inf
    return 0.0, math.inf


def _number(value: Any) -> float:
    """``value`` as a float; NaN for ``None`` and ``""``."""
    return math.nan if value is None or value == "" else float(value)


def _mean_offsets(
    rows: Sequence[Row], robots: Sequence[str], by: Sequence[str]
) -> dict[tuple[Any, ...], dict[str, tuple[float, float]]]:
    """Each condition's mean place of each robot relative to the leader (mm).

    Conditions are the distinct tuples of the ``by`` columns, in order of first
    appearance. A place is the mean of the non-NaN (non-``None``, non-empty)
    ``<robot lower>_leader_offset_x_mm`` and ``..._y_mm`` values; NaN without any.
    """
    for i, row in enumerate(rows):
        for column in by:
            if column not in row:
                raise ScenarioError(f"rows[{i}]", f"has no column {column!r}")
    conditions: dict[tuple[Any, ...], list[Row]] = {}
    for row in rows:
        conditions.setdefault(tuple(row[column] for column in by), []).append(row)
    out: dict[tuple[Any, ...], dict[str, tuple[float, float]]] = {}
    for key, members in conditions.items():
        places: dict[str, tuple[float, float]] = {}
        for robot in robots:
            mean = []
            for axis in ("x", "y"):
                values = [
                    _number(r.get(f"{robot.lower()}_leader_offset_{axis}_mm")) for r in members
                ]
                kept = [v for v in values if not math.isnan(v)]
                mean.append(sum(kept) / len(kept) if kept else math.nan)
            places[robot] = (mean[0], mean[1])
        out[key] = places
    return out


def _loop(points: list[tuple[float, float]]) -> tuple[list[float], list[float]]:
    """Plot coordinates (-y, x) of ``points``, closed into a polygon when there are over two."""
    closed = points + points[:1] if len(points) > 2 else points
    return [-p[1] for p in closed], [p[0] for p in closed]


def formation_chart(
    rows: Sequence[Row],
    robots: Sequence[str],
    ideal: Mapping[str, tuple[float, float]],
    path: str | os.PathLike[str],
    *,
    by: Sequence[str],
    panels: str | None = None,
    title: str = "",
) -> Path:
    """Draw each condition's average formation over the ideal one.

    For each condition (distinct values of the ``by`` columns, in order of first
    appearance) every robot is drawn at its mean place relative to the leader
    (the robot whose ideal place is (0, 0), drawn at the origin), the markers
    joined in the order of ``robots`` into a closed polygon. The ideal formation
    is a dashed black polygon of hollow markers named after the robots. Ahead of
    the leader (its +x) points up and its left (+y) points left, at equal scales.

    Args:
        rows: Trial rows with ``<robot lower>_leader_offset_x_mm`` and
            ``..._y_mm`` columns (mm, in the leader's frame); NaN, ``None`` and
            ``""`` are ignored.
        robots: Robot names in formation order, leader included.
        ideal: Robot name -> ideal place ``(x_mm, y_mm)`` relative to the
            leader, which is at ``(0, 0)``.
        path: The image file (PNG); parent directories are created.
        by: Columns that define a condition, e.g. ``["policy"]``.
        panels: Column with one subplot per value (in order of first
            appearance), e.g. ``"big_loss"``; ``None`` for a single plot.
        title: Figure title.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ScenarioError: No rows or robots, a robot without an ideal place, no
            leader at (0, 0), or a row without a ``by`` or ``panels`` column.
            Also when matplotlib is missing.
    """
    if not rows:
        raise ScenarioError("rows", "no rows to draw")
    if not robots:
        raise ScenarioError("robots", "no robots to draw")
    for robot in robots:
        if robot not in ideal:
            raise ScenarioError("ideal", f"has no place for robot {robot!r}")
    leader = next((r for r in robots if tuple(map(float, ideal[r])) == (0.0, 0.0)), None)
    if leader is None:
        raise ScenarioError("ideal", "no robot is at (0, 0), the leader's place")
    for i, row in enumerate(rows):
        if panels is not None and panels not in row:
            raise ScenarioError(f"rows[{i}]", f"has no column {panels!r}")
    values = [None] if panels is None else list(dict.fromkeys(row[panels] for row in rows))
    fig = _figure(figsize=(5.2 * len(values), 5.0))
    fig.set_layout_engine("constrained")
    axes = fig.subplots(1, len(values), squeeze=False)[0]
    shown = [c for c in by if c != panels]
    for ax, value in zip(axes, values, strict=True):
        subset = [r for r in rows if panels is None or r[panels] == value]
        for k, (key, places) in enumerate(_mean_offsets(subset, robots, by).items()):
            points = [(0.0, 0.0) if r == leader else places[r] for r in robots]
            parts = [f"{c}={v}" for c, v in zip(by, key, strict=True) if c in shown]
            ax.plot(
                *_loop(points), "o-", color=f"C{k % 10}", ms=5, label=", ".join(parts) or "mean"
            )
        ideal_points = [(float(ideal[r][0]), float(ideal[r][1])) for r in robots]
        ax.plot(*_loop(ideal_points), "o--", color="black", mfc="none", ms=8, label="ideal")
        for robot, (px, py) in zip(robots, ideal_points, strict=True):
            ax.annotate(robot, (-py, px), textcoords="offset points", xytext=(6, 6), fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("right of the leader (mm)")
        ax.set_ylabel("ahead of the leader (mm)")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=8)
        if panels is not None:
            ax.set_title(f"{panels} = {value}")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


_VERDICT_COLOURS = {"agrees": "C2", "disagrees": "C3", "inconclusive": "C7", "no data": "C7"}


def sensitivity_chart(
    found: Sequence[Mapping[str, Any]], models: Sequence[str], path: str | os.PathLike[str]
) -> Path:
    """Each finding's Hedges' g under every noise model of a sweep, with its 95% interval.

    One row per verdict entry (``found`` after a sweep: each has ``by_noise``),
    one marker per model (marker shape), coloured by that model's verdict
    (green agrees, red disagrees, grey inconclusive). A finding that holds
    whatever the model shows one colour along its row; a row that changes
    colour depends on the model.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ScenarioError: An entry has no ``by_noise``, or matplotlib is missing.
    """
    if any("by_noise" not in v for v in found):
        raise ScenarioError("found", "needs the verdicts of a noise sweep (by_noise)")
    markers = "osD^vP*X"
    fig = _figure(figsize=(9.0, 1.2 + 0.32 * len(found)))
    fig.set_layout_engine("constrained")
    ax = fig.add_subplot()
    labels = []
    for row, v in enumerate(found):
        place = {**v["where"], **v["stratum"]}
        where = ", ".join(f"{k}={x}" for k, x in place.items()) or "all"
        labels.append(f"{v['metric']} ({where})")
        for k, model in enumerate(models):
            entry = v["by_noise"][model]
            g = entry["hedges_g"] or {}
            mean, low, high = (_number(g.get(key)) for key in ("estimate", "ci_low", "ci_high"))
            if math.isnan(mean):
                continue
            y = row + (k - (len(models) - 1) / 2) * 0.12
            colour = _VERDICT_COLOURS[entry["verdict"]]
            if not (math.isnan(low) or math.isnan(high)):
                ax.plot([low, high], [y, y], color=colour, lw=1)
            ax.plot([mean], [y], markers[k % len(markers)], color=colour, ms=4)
    for k, model in enumerate(models):  # legend entries in black: the colour is the verdict's
        ax.plot([], [], markers[k % len(markers)], color="black", ms=4, label=model)
    ax.axvline(0.0, color="black", lw=0.6)
    ax.set_yticks(range(len(found)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(
        "Hedges' g of b against a, 95% interval (green agrees, red disagrees, grey neither)"
    )
    ax.legend(title="noise model (marker)", fontsize=7, loc="lower right")
    ax.set_title("Sensitivity of each finding to the noise model")
    return save_figure(fig, path)
