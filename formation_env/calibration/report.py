"""The calibration report: the mapping, the verdicts, both control graphs, the tables, the fit.

:func:`report_markdown` writes the Markdown that ``formation-env calibrate``
puts next to the calibrated scenario; :func:`report_json` the same content as
plain data; :func:`write_report` writes both to files.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_env.calibration.compare import ALPHA, SIDES, Comparison
from formation_env.calibration.diagnostics import (
    SPREAD_HINT,
    control_graph_json,
    same_graph,
    within_row,
)
from formation_env.calibration.fit import FACTORS, corrected_rate
from formation_env.calibration.run import CalibrationResult
from formation_env.evaluation.report import markdown_table
from formation_env.files import new_file
from formation_env.intervals import format_decimal
from formation_env.jsonable import json_ready
from formation_env.scenario import ATTRIBUTES, CostEntry, Scenario, Sensor

__all__ = [
    "MAPPING",
    "report_json",
    "report_markdown",
    "write_report",
]

FloatArray = NDArray[np.float64]

MAPPING = (
    "cost = -ln(p), p the per-frame detection probability. An edge's weight "
    "c_d + c_f + c_p + c_m (attribute weights 1) is then -ln of the probability that "
    "its sensor detects its target in a frame, and a path's cost -ln of the probability "
    "that every link of it detects in a frame; for p near 1, -ln p is about 1 - p, the "
    "expected fraction of frames lost. Costs are in nats."
)
"""The mapping from detection rate to cost, as the report states it."""

_CONVENTIONS = (
    "- Calibration refits the costs, not the brackets: every row keeps its hand-made range.",
    "- Fit: weighted least squares of -ln p = c_d[row] + c_f[row] + c_p[row] + c_m[colour] "
    "over the grid cells. A cell with k detections in n frames is read as "
    "p = (k + 0.5) / (n + 1) (continuity correction: 0 and n detections stay finite); its "
    "log rate has the binomial variance v = (1 - p) / ((n + 1) p) and weighs "
    "1 / (v + tau^2), tau^2 the variance between cells that the additive model does not "
    "explain (Paule-Mandel: 0 unless the cells scatter more than binomially, as they do "
    "when detection varies inside a row or misses come in bursts). Without tau^2, the "
    "cells of a wide row that never miss would decide its cost alone.",
    "- Only sums are determined per sensor: the cheapest fitted field-of-view row, pan "
    "row and colour cost 0 and the distance rows carry the level (a distance cost below "
    "0 is raised to 0).",
    "- Costs are written as exact decimals rounded to 3 places. A row the world never "
    "detected in keeps its continuity-corrected cost, about ln(2 (n + 1)) (6 nats at 200 "
    "frames), large but finite: `inf` would remove its edges and could leave no legal "
    "control graph, and the measurement shows only that p is below about 1/n.",
    "- attribute_weights are written as 1: with every cost in nats a weight times a cost "
    "cannot be told apart from the cost, so weights have nothing to fit.",
    "- Every robot's world colour is written as its `marker`, so that the fitted marker "
    "costs apply to it. A colour a sensor had at `inf` (never detected) stays `inf`, as do "
    "`inf` rows and rows of unbounded range, which are not probed.",
)


_SAME = (
    "Both scenarios choose the same control graph (the same leader and edges), so their "
    "episodes can differ only by the remaining difference between the two worlds (above); "
    "under this noise, with the brackets kept, calibration does not move this team to "
    "another graph."
)


def _cost(value: Any) -> str:
    return format_decimal(value)


def _sensor(scenario: Scenario, robot_type: str, name: str) -> Sensor:
    return next(s for s in scenario.robot_types[robot_type].sensors if s.name == name)


def _spread(value: float) -> Any:
    if math.isnan(value):
        return math.nan
    return f"{value:.3g} (varies)" if value > SPREAD_HINT else value


def _hand_rows(
    hand: Sequence[CostEntry], new: Sequence[CostEntry]
) -> list[tuple[CostEntry, CostEntry]]:
    """Each calibrated row with the hand-made row it came from (a cut row: the one holding it)."""
    if len(hand) == len(new):
        return list(zip(hand, new, strict=True))
    pairs = []
    for b in new:
        inside = b.range.lo if b.range.lo.is_finite() else b.range.hi
        if b.range.is_finite:
            inside = (b.range.lo + b.range.hi) / 2
        pairs.append((next(a for a in hand if inside in a.range), b))
    return pairs


def _table_rows(result: CalibrationResult) -> list[list[Any]]:
    rows: list[list[Any]] = []
    for m in result.measurements:
        fit = result.fits[(m.robot_type, m.sensor)]
        spread = within_row(m, fit)
        hand = _sensor(result.original, m.robot_type, m.sensor)
        new = _sensor(result.scenario, m.robot_type, m.sensor)
        for attribute in ATTRIBUTES:
            pairs = _hand_rows(getattr(hand, attribute).entries, getattr(new, attribute).entries)
            for r, (a, b) in enumerate(pairs):
                fitted = not math.isnan(float(fit.factor(attribute)[r]))
                rows.append(
                    [m.robot_type, m.sensor, attribute, str(b.range), _cost(a.cost), _cost(b.cost),
                     _spread(float(spread[attribute][r])), "fitted" if fitted else "kept"]
                )  # fmt: skip
        for colour in m.colours:
            before = hand.marker_costs.get(colour)
            old = "-" if before is None else _cost(before)
            rows.append(
                [m.robot_type, m.sensor, "marker", colour, old, _cost(new.marker_costs[colour]),
                 "-", "fitted"]
            )  # fmt: skip
    return rows


def _fit_rows(result: CalibrationResult) -> list[list[Any]]:
    rows: list[list[Any]] = []
    for m in result.measurements:
        fit = result.fits[(m.robot_type, m.sensor)]
        _, detected, frames = m.cells()
        rates = corrected_rate(detected, frames)
        never = "; ".join(f"{k} rows {list(v)}" for k, v in fit.never_detected.items() if v)
        rows.append(
            [m.robot_type, m.sensor, fit.cells, float(np.mean(rates)) if rates.size else math.nan,
             fit.residual, fit.max_residual, fit.model_error, "yes" if fit.clipped else "no",
             never or "-"]
        )  # fmt: skip
    return rows


def _verdict_rows(comparison: Comparison) -> list[list[Any]]:
    return [
        [r.course, r.metric, r.hand_made, r.calibrated, r.difference,
         f"[{r.low:.3g}, {r.high:.3g}]", r.p, r.p_holm, r.verdict]
        for r in comparison.rows
    ]  # fmt: skip


_VERDICT_COLUMNS = (
    "course", "metric", "hand-made", "calibrated", "difference", "95% CI", "p", "p (Holm)",
    "verdict",
)  # fmt: skip

DIAGNOSTICS = ("hidden_target_steps", "little_losses", "collisions")
"""Metrics shown beside the verdicts, untested, to read them by (see :func:`report_markdown`)."""

_READING = (
    "Reading the verdicts: calibration prices what the probe measures, a sensor's "
    "detection of a target at a fixed pose with nothing in between. What a hand-made table "
    "may price besides (a margin to the range limit or the edges of the field of view, "
    "that keeps a target in view while the team turns; short edges that no body crosses) "
    "costs nothing there. Where every row detects nearly always, the calibrated costs tie "
    "and the graph falls to fewer hops and lower ids: long edges across the formation or "
    "near a limit, which episodes then lose (hidden_target_steps counts the steps a "
    "follower's target was in range and view but hidden)."
)


def _comparison_section(comparison: Comparison) -> list[str]:
    """The verdict table of the episodes, with how it was run and the diagnostics."""
    seeds, world = comparison.seeds, comparison.world
    diagnostics = [
        [course, *(_mean(comparison, course, side, m) for m in DIAGNOSTICS for side in SIDES)]
        for course in dict.fromkeys(r.course for r in comparison.rows)
    ]
    return [
        "## Do calibrated costs lose their targets less?",
        "",
        f"Scripted policy `{comparison.policy}`, noise `{comparison.noise}`, "
        f"{len(seeds)} seeds per scenario and course ({seeds[0]}..{seeds[-1]}), the same "
        "seeds for both. Difference = calibrated - hand-made, with its 95% Welch "
        "interval; p: Welch t-test; p (Holm): adjusted over every course and metric; "
        f"verdict at {ALPHA} on the Holm-adjusted p. `connected_pct`: % of steps the team "
        "was connected (higher is better); `big_losses`: runs of lost frames past the "
        "big-loss threshold (lower is better).",
        "",
        "Both sides run in one world: the env reads marker costs as physics (a cost c "
        "scales detection by exp(-c)), and the calibrated marker costs carry the colours' "
        "visibility measured in the hand-made world, so each side runs with the colour "
        "visibilities that give both the same detection of every colour. Where a "
        "calibrated marker cost exceeds what its colour loses in the measured world (a "
        "sampling error; a visibility cannot exceed 1), both sides lose that little more: "
        f"at most {world.shift:.3g} nats below the measured world. Largest difference "
        f"between the two sides: {world.mismatch:.3g} nats.",
        "",
        markdown_table(_VERDICT_COLUMNS, _verdict_rows(comparison)),
        "",
        "Diagnostics (means per episode, hand-made / calibrated; not tested):",
        "",
        markdown_table(
            ["course", *(f"{m} ({side})" for m in DIAGNOSTICS for side in SIDES)], diagnostics
        ),
        "",
        _READING,
        "",
    ]


def _mean(comparison: Comparison, course: str, side: str, metric: str) -> float:
    values = [r[metric] for r in comparison.trials if r["course"] == course and r["side"] == side]
    return float(np.mean(values)) if values else math.nan


def report_markdown(result: CalibrationResult, comparison: Comparison | None) -> str:
    """The Markdown report of a calibration and (when run) its comparison in episodes."""
    lines = [
        f"# Calibration of {result.original.name}",
        "",
        f"Detection noise `{result.noise}`; {result.frames} frames per grid cell, "
        f"{result.points} sample points per row, probe seed {result.seed}.",
        "",
        "## Mapping",
        "",
        MAPPING,
        "",
        "## Conventions",
        "",
        *_CONVENTIONS,
        "",
    ]
    if comparison is not None:
        lines += _comparison_section(comparison)
    if same_graph(result):
        lines += [_SAME, ""]
    for title, scenario in (("hand-made", result.original), ("calibrated", result.scenario)):
        lines += [f"## Control graph, {title}", "", control_graph_json(scenario)[1], ""]
    lines += [
        "## Tables",
        "",
        "Costs in nats. spread: how much -ln p varies inside the row's bracket (the RMS over "
        "its sample points of their mean residual); above "
        f"{SPREAD_HINT} nats it is marked (varies): one cost cannot price that row, and a "
        "finer bracket would let calibration do it.",
        "",
        markdown_table(
            [
                "type",
                "sensor",
                "attribute",
                "range / colour",
                "hand-made",
                "calibrated",
                "spread",
                "",
            ],
            _table_rows(result),
        ),
        "",
        "## Fit",
        "",
        "Per sensor: cells fitted, their mean corrected detection rate, the weighted RMS and "
        "the largest residual of -ln p (nats), tau (the model error, nats), whether a "
        "distance cost was raised to 0, and rows the world never detected in.",
        "",
        markdown_table(
            [
                "type",
                "sensor",
                "cells",
                "mean rate",
                "RMS residual",
                "max residual",
                "model error",
                "clipped",
                "never detected",
            ],
            _fit_rows(result),
        ),
        "",
    ]
    if result.kept:
        lines += ["Rows that kept their hand-made cost (not probed, or never seeable):", ""]
        lines += [f"- {t} / {s} / {a} row {r}" for t, s, a, r in result.kept]
        lines.append("")
    return "\n".join(lines)


def report_json(result: CalibrationResult, comparison: Comparison | None) -> dict[str, Any]:
    """The report's content as JSON-ready data (NaN as ``null``)."""
    data: dict[str, Any] = {
        "scenario": result.original.name,
        "noise": result.noise,
        "frames": result.frames,
        "points": result.points,
        "seed": result.seed,
        "mapping": MAPPING,
        "control_graphs": {
            "hand_made": control_graph_json(result.original)[0],
            "calibrated": control_graph_json(result.scenario)[0],
        },
        "fits": [
            {
                "type": t,
                "sensor": s,
                **{name: fit.factor(name).tolist() for name in FACTORS},
                "residual": fit.residual,
                "max_residual": fit.max_residual,
                "model_error": fit.model_error,
                "cells": fit.cells,
                "never_detected": fit.never_detected,
                "clipped": fit.clipped,
            }
            for (t, s), fit in result.fits.items()
        ],
        "kept": [list(k) for k in result.kept],
        "measurements": [
            {
                "type": m.robot_type,
                "sensor": m.sensor,
                "colours": m.colours,
                "observers": m.observers,
                "targets": m.targets,
                "values": m.values,
                "rows": m.rows,
                "frames": m.frames,
                "rates": m.rates.tolist(),
            }
            for m in result.measurements
        ],
        "same_control_graph": same_graph(result),
    }
    if comparison is not None:
        data["comparison"] = {
            "policy": comparison.policy,
            "noise": comparison.noise,
            "seeds": list(comparison.seeds),
            "world": {"shift": comparison.world.shift, "mismatch": comparison.world.mismatch},
            "rows": list(comparison.rows),
        }
    ready: dict[str, Any] = json_ready(data)
    return ready


def write_report(
    result: CalibrationResult,
    comparison: Comparison | None,
    path: str | Path,
    field: str = "report",
) -> tuple[Path, Path]:
    """Write the Markdown report to ``path`` and its data as JSON beside it (``.json``).

    Both are written whole or not at all (:func:`~formation_env.files.new_file`).

    Returns:
        The two paths written.

    Raises:
        ScenarioError: A path cannot be written (field ``field``).
    """
    markdown, data = Path(path), Path(path).with_suffix(".json")
    text = json.dumps(report_json(result, comparison), indent=2, allow_nan=False) + "\n"
    with new_file(markdown, field) as report_file, new_file(data, field) as data_file:
        report_file.write_text(report_markdown(result, comparison), encoding="utf-8")
        data_file.write_text(text, encoding="utf-8")
    return markdown, data
