"""Summaries of trial rows: means with confidence intervals and Welch p-values, and CSV output.

>>> rows = [{"policy": p, "big_loss": 11, "switches": float(v)}
...         for p, vs in (("static", (1, 2, 3)), ("dynamic", (4, 5, 6))) for v in vs]
>>> out = summarise(rows)
>>> out["groups"][1]["metrics"]["switches"]["mean"]
5.0
>>> [(c["a"], c["b"], c["within"], round(c["p"]["switches"], 4)) for c in out["comparisons"]]
[('static', 'dynamic', {'big_loss': 11}, 0.0213), ('static', 'dynamic', {}, 0.0213)]
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from itertools import combinations
from pathlib import Path
from typing import Any

from formation_env.baselines import METRIC_KEYS
from formation_env.errors import ScenarioError
from formation_env.evaluation.stats import mean_ci, welch
from formation_env.files import replaced_file
from formation_env.jsonable import json_ready

__all__ = ["metric_values", "summarise", "write_csv"]

Row = Mapping[str, Any]


def summarise(
    rows: Sequence[Row],
    by: Sequence[str] = ("policy", "big_loss"),
    compare: str = "policy",
    *,
    metrics: Sequence[str] = METRIC_KEYS,
    confidence: float = 0.95,
) -> dict[str, Any]:
    """Summarise trial rows per condition group and compare the values of ``compare``.

    Groups are the distinct values of the ``by`` columns, in order of first
    appearance. Comparisons are Welch t-tests (:func:`~.stats.welch`) of each
    metric between every pair of ``compare`` values (in order of first
    appearance), once per value of the other ``by`` columns (``within`` names
    them, e.g. ``{"big_loss": 11}``) and once pooled over all of them
    (``within`` is ``{}``). A missing or ``None`` metric counts as NaN.

    Args:
        rows: Rows of :func:`~.trials.run_trials` (or loaded back from CSV/JSON).
        by: Columns that define a condition group.
        compare: The column whose values are compared; one of ``by``.
        metrics: Metric columns to summarise.
        confidence: Coverage of the confidence intervals.

    Returns:
        JSON-ready (NaN is ``None``)::

            {"by": [...], "compare": "policy", "confidence": 0.95,
             "groups": [{"key": {"policy": ..., "big_loss": ...}, "n": rows,
                         "metrics": {metric: {"mean", "ci_low", "ci_high", "n"}}}],
             "comparisons": [{"a": ..., "b": ..., "within": {...}, "n_a": .., "n_b": ..,
                              "p": {metric: p}}]}

        ``n`` of a metric counts its non-NaN values.

    Raises:
        ScenarioError: ``by`` is empty or repeats a column, ``compare`` is not
            in ``by``, or a row lacks a ``by`` column.
    """
    by = list(by)
    if not by or len(set(by)) != len(by):
        raise ScenarioError("by", f"must be distinct column names, got {by!r}")
    if compare not in by:
        raise ScenarioError("compare", f"must be one of by {by!r}, got {compare!r}")
    for i, row in enumerate(rows):
        for column in by:
            if column not in row:
                raise ScenarioError(f"rows[{i}]", f"has no column {column!r}")
    others = [column for column in by if column != compare]

    groups: dict[tuple[Any, ...], list[Row]] = {}
    for row in rows:
        groups.setdefault(tuple(row[column] for column in by), []).append(row)
    group_out = []
    for key, members in groups.items():
        summary = {}
        for metric in metrics:
            values = metric_values(members, metric)
            mean, low, high = mean_ci(values, confidence)
            n = sum(not math.isnan(v) for v in values)
            summary[metric] = {"mean": mean, "ci_low": low, "ci_high": high, "n": n}
        group_out.append({"key": dict(zip(by, key, strict=True)), "n": len(members)})
        group_out[-1]["metrics"] = summary

    compared = list(dict.fromkeys(row[compare] for row in rows))
    strata: dict[tuple[Any, ...], list[Row]] = {}
    for row in rows:
        strata.setdefault(tuple(row[column] for column in others), []).append(row)
    comparisons = []
    for a, b in combinations(compared, 2):
        cases = [(dict(zip(others, key, strict=True)), members) for key, members in strata.items()]
        if others:
            cases.append(({}, list(rows)))
        for within, members in cases:
            side_a = [row for row in members if row[compare] == a]
            side_b = [row for row in members if row[compare] == b]
            p = {m: welch(metric_values(side_a, m), metric_values(side_b, m)) for m in metrics}
            comparisons.append(
                {"a": a, "b": b, "within": within, "n_a": len(side_a), "n_b": len(side_b), "p": p}
            )
    out = {
        "by": by,
        "compare": compare,
        "confidence": confidence,
        "groups": group_out,
        "comparisons": comparisons,
    }
    result: dict[str, Any] = json_ready(out)
    return result


def metric_values(rows: Iterable[Row], metric: str) -> list[float]:
    """The ``metric`` of each row as floats, NaN where missing, ``None`` or empty."""
    values = []
    for row in rows:
        value = row.get(metric)
        values.append(math.nan if value is None or value == "" else float(value))
    return values


def write_csv(rows: Sequence[Row], path: str | os.PathLike[str]) -> Path:
    """Write one line per row to ``path`` atomically (a temporary file, then a replace).

    Columns are the union of the rows' keys in order of first appearance, so
    rows of :func:`~.trials.run_trials` keep their column order; a missing
    value or ``None`` is an empty cell.

    Args:
        rows: The rows.
        path: The CSV file; its directory must exist.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    target = Path(path)
    columns = list(dict.fromkeys(column for row in rows for column in row))
    with replaced_file(target) as temp, open(temp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return target
