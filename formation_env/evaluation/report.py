"""Verdicts against the thesis's findings, and the Markdown report of an experiment.

:func:`verdicts` tests each :class:`~.experiments.Expectation` of an
experiment on its rows, per stratum (say, per big-loss threshold) and in
total, as Tables 5.2-5.5 do: means of both sides, the two-tailed Welch
p-value, and one of

* ``agrees``: the difference has the thesis's direction, and is significant
  (p < 0.05) where the thesis reported significance; for a "no difference"
  finding, p >= 0.05;
* ``same direction, not significant``: the thesis's direction, p >= 0.05,
  where the thesis reported a significant difference;
* ``opposite direction``: the other way, p >= 0.05; ``disagrees``: the other
  way and significant, or a significant difference where the thesis found none;
* ``no data``: a side has no finite value.

>>> rows = [{"policy": p, "switches": v} for p, v in
...         [("static", 9), ("static", 11), ("dynamic", 2), ("dynamic", 3)]]
>>> from formation_env.evaluation.spec import Expectation
>>> v = judge(rows, Expectation("switches", "static", "dynamic", "lower", ""), "policy")
>>> v["verdict"], v["mean_a"], v["mean_b"]
('agrees', 10.0, 2.5)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from formation_env.evaluation.spec import Expectation, Experiment
from formation_env.evaluation.stats import finite, mean_ci, welch
from formation_env.evaluation.summary import metric_values

__all__ = ["judge", "markdown_table", "means_table", "p_table", "verdict_table", "verdicts"]

ALPHA = 0.05
"""Significance level of the verdicts."""

Row = Mapping[str, Any]


def judge(rows: Sequence[Row], expectation: Expectation, compare: str) -> dict[str, Any]:
    """Test one expectation on ``rows`` (already restricted to one stratum).

    Returns:
        ``{"metric", "a", "b", "mean_a", "mean_b", "n_a", "n_b", "p", "verdict"}``.
    """
    e = expectation
    side_a = metric_values([r for r in rows if r[compare] == e.a], e.metric)
    side_b = metric_values([r for r in rows if r[compare] == e.b], e.metric)
    mean_a, mean_b = mean_ci(side_a)[0], mean_ci(side_b)[0]
    p = welch(side_a, side_b)
    out = {
        "metric": e.metric,
        "a": e.a,
        "b": e.b,
        "mean_a": mean_a,
        "mean_b": mean_b,
        "n_a": int(finite(side_a).size),
        "n_b": int(finite(side_b).size),
        "p": p,
    }
    significant = not math.isnan(p) and p < ALPHA
    if math.isnan(mean_a) or math.isnan(mean_b):
        verdict = "no data"
    elif e.better == "same":
        verdict = "disagrees" if significant else "agrees"
    else:
        wanted = mean_b < mean_a if e.better == "lower" else mean_b > mean_a
        if mean_a == mean_b:
            verdict = "no difference"
        elif wanted:
            verdict = "agrees" if significant or not e.significant else "same direction, n.s."
        else:
            verdict = "disagrees" if significant else "opposite direction"
    out["verdict"] = verdict
    return out


def verdicts(rows: Sequence[Row], experiment: Experiment) -> list[dict[str, Any]]:
    """Every expectation of ``experiment``, per stratum and in total.

    The strata are the experiment's ``strata`` columns that an expectation's
    ``where`` does not fix; ``stratum`` is ``{}`` for the total over them.
    """
    out = []
    for e in experiment.expectations:
        kept = [r for r in rows if all(r.get(c) == v for c, v in e.where)]
        fixed = {c for c, _ in e.where}
        strata = [c for c in experiment.strata if c not in fixed]
        cases: list[tuple[dict[str, Any], list[Row]]] = []
        if strata:
            groups: dict[tuple[Any, ...], list[Row]] = {}
            for r in kept:
                groups.setdefault(tuple(r[c] for c in strata), []).append(r)
            cases += [(dict(zip(strata, k, strict=True)), g) for k, g in groups.items()]
        cases.append(({}, kept))
        for stratum, members in cases:
            result = judge(members, e, experiment.compare)
            out.append(
                {
                    **result,
                    "where": dict(e.where),
                    "stratum": stratum,
                    "better": e.better,
                    "thesis": e.thesis,
                }
            )
    return out


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.2g}"
        return f"{value:.3g}" if abs(value) < 10 else f"{value:.1f}"
    return str(value)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table; floats get 3 significant digits (1 decimal from 10 on), NaN a dash."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def means_table(summary: Mapping[str, Any], metrics: Sequence[str]) -> str:
    """Per condition group, ``mean [low, high]`` of each metric (a Markdown table)."""
    by = list(summary["by"])
    rows = []
    for group in summary["groups"]:
        cells: list[Any] = [group["key"][c] for c in by] + [group["n"]]
        for metric in metrics:
            m = group["metrics"].get(metric, {})
            mean, low, high = m.get("mean"), m.get("ci_low"), m.get("ci_high")
            if mean is None:
                cells.append("-")
            elif low is None:
                cells.append(_fmt(float(mean)))
            else:
                cells.append(f"{_fmt(float(mean))} [{_fmt(float(low))}, {_fmt(float(high))}]")
        rows.append(cells)
    return markdown_table([*by, "n", *metrics], rows)


def p_table(summary: Mapping[str, Any], metrics: Sequence[str]) -> str:
    """Welch p-values of every compared pair, per stratum and pooled (a Markdown table)."""
    rows = []
    for c in summary["comparisons"]:
        within = ", ".join(f"{k} = {v}" for k, v in c["within"].items()) or "total"
        cells: list[Any] = [f"{c['a']} vs {c['b']}", within]
        cells += [c["p"].get(m) for m in metrics]
        rows.append(cells)
    return markdown_table(["pair", "within", *metrics], rows)


def verdict_table(found: Sequence[Mapping[str, Any]]) -> str:
    """The verdicts as a Markdown table, one line per expectation and stratum."""
    rows = []
    for v in found:
        place = {**v["where"], **v["stratum"]}
        where = ", ".join(f"{k} = {x}" for k, x in place.items()) if v["stratum"] else None
        where = where or ", ".join(f"{k} = {x}" for k, x in v["where"].items()) or "all"
        if not v["stratum"]:
            where += " (total)" if where != "all" else ""
        expected = {"lower": "<", "higher": ">", "same": "≈"}[v["better"]]
        rows.append(
            [
                v["metric"],
                where,
                f"{v['b']} {expected} {v['a']}",
                v["mean_a"],
                v["mean_b"],
                v["p"],
                f"**{v['verdict']}**",
                v["thesis"],
            ]
        )
    header = ["metric", "where", "thesis", "mean a", "mean b", "p (Welch)", "verdict", "source"]
    return markdown_table(header, rows)
