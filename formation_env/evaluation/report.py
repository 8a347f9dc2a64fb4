"""Verdicts against the thesis's findings, and the Markdown report of an experiment.

:func:`verdicts` tests each :class:`~.spec.Expectation` of an experiment on
its rows, per stratum (say, per big-loss threshold) and in total, as Tables
5.2-5.5 do. Each entry gives both sides' means and sizes, the difference of
means ``b - a`` with its 95% Welch interval (``effect``), Hedges' g with its
95% interval (``hedges_g``), the two-tailed Welch p-value ``p`` and
``p_holm``, Holm-adjusted over every entry of the experiment's table; for a
"no difference" finding also the equivalence test's p-value
(``equivalence_p``, Welch TOST within the finding's ``margin``) and its Holm
adjustment over the table's equivalence tests (``equivalence_p_holm``).
The verdict uses the adjusted values, at ``ALPHA`` = 0.05:

* a directional finding (``lower`` / ``higher``): ``agrees`` when the
  difference is significant in the thesis's direction, ``disagrees`` when it
  is significant the other way, ``inconclusive`` otherwise;
* ``same`` (no difference): ``agrees`` when equivalence within the margin is
  shown, ``disagrees`` when a difference is significant and equivalence is
  not shown, ``inconclusive`` otherwise;
* ``differs`` (a significant difference, direction not given): ``agrees``
  when significant, else ``inconclusive``;
* ``no data``: a side has no finite value.

A too small run is never read as agreement: "not significant" alone is
``inconclusive``.

>>> rows = [{"policy": p, "switches": v} for p, v in
...         [("static", 9), ("static", 11), ("static", 10), ("dynamic", 2), ("dynamic", 3),
...          ("dynamic", 2)]]
>>> from formation_env.evaluation.spec import Expectation
>>> v = judge(rows, Expectation("switches", "static", "dynamic", "lower", ""), "policy")
>>> v["verdict"], v["mean_a"], round(v["effect"]["estimate"], 2)
('agrees', 10.0, -7.67)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from formation_env.evaluation.spec import Expectation, Experiment
from formation_env.evaluation.stats import (
    finite,
    hedges_g,
    holm,
    mean_ci,
    mean_difference,
    tost,
    welch,
)
from formation_env.evaluation.summary import metric_values

__all__ = [
    "ALPHA",
    "decide",
    "judge",
    "markdown_table",
    "means_table",
    "p_table",
    "verdict_table",
    "verdicts",
]

ALPHA = 0.05
"""Significance level of the verdicts (after Holm's adjustment)."""


Row = Mapping[str, Any]


def decide(
    better: str, mean_a: float, mean_b: float, p: float, equivalence_p: float | None = None
) -> str:
    """The verdict of one finding from its means and (adjusted) p-values (module docstring)."""
    if math.isnan(mean_a) or math.isnan(mean_b):
        return "no data"
    significant = not math.isnan(p) and p < ALPHA
    if better == "same":
        eq = math.nan if equivalence_p is None else equivalence_p
        if not math.isnan(eq) and eq < ALPHA:
            return "agrees"
        return "disagrees" if significant else "inconclusive"
    if not significant:
        return "inconclusive"
    if better == "differs":
        return "agrees"
    wanted = mean_b < mean_a if better == "lower" else mean_b > mean_a
    return "agrees" if wanted else "disagrees"


def _interval(values: tuple[float, float, float]) -> dict[str, float]:
    estimate, low, high = values
    return {"estimate": estimate, "ci_low": low, "ci_high": high}


def judge(rows: Sequence[Row], expectation: Expectation, compare: str) -> dict[str, Any]:
    """Test one expectation on ``rows`` (already restricted to one stratum).

    The verdict here is the finding's own, unadjusted (a family of one);
    :func:`verdicts` adjusts over the experiment's table.

    Returns:
        ``{"metric", "a", "b", "mean_a", "mean_b", "n_a", "n_b", "effect",
        "hedges_g", "p", "margin", "equivalence_p", "verdict"}``; ``effect``
        and ``hedges_g`` are ``{"estimate", "ci_low", "ci_high"}``;
        ``margin`` and ``equivalence_p`` are ``None`` but for ``same``.
    """
    e = expectation
    column = compare if e.compare is None else e.compare
    side_a = metric_values([r for r in rows if r[column] == e.a], e.metric)
    side_b = metric_values([r for r in rows if r[column] == e.b], e.metric)
    mean_a, mean_b = mean_ci(side_a)[0], mean_ci(side_b)[0]
    p = welch(side_a, side_b)
    equivalence = None
    if e.better == "same":
        assert e.margin is not None  # Expectation checks it
        equivalence = tost(side_a, side_b, e.margin)
    return {
        "metric": e.metric,
        "a": e.a,
        "b": e.b,
        "mean_a": mean_a,
        "mean_b": mean_b,
        "n_a": int(finite(side_a).size),
        "n_b": int(finite(side_b).size),
        "effect": _interval(mean_difference(side_a, side_b)),
        "hedges_g": _interval(hedges_g(side_a, side_b)),
        "p": p,
        "margin": e.margin,
        "equivalence_p": equivalence,
        "verdict": decide(e.better, mean_a, mean_b, p, equivalence),
    }


def verdicts(rows: Sequence[Row], experiment: Experiment) -> list[dict[str, Any]]:
    """Every expectation of ``experiment``, per stratum and in total, Holm-adjusted.

    The strata are the experiment's ``strata`` columns that an expectation's
    ``where`` does not fix (none when its ``split`` is off); ``stratum`` is
    ``{}`` for the total over them (``pooled`` is then true). ``p_holm``
    adjusts ``p`` over every entry returned; ``equivalence_p_holm`` adjusts
    ``equivalence_p`` over the entries that have one; the verdicts use the
    adjusted values.
    """
    out = []
    for e in experiment.expectations:
        kept = [r for r in rows if all(r.get(c) == v for c, v in e.where)]
        fixed = {c for c, _ in e.where}
        strata = [c for c in experiment.strata if c not in fixed and c != e.compare]
        strata = strata if e.split else []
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
                    "pooled": bool(strata) and not stratum,
                    "better": e.better,
                    "significant": e.significant,
                    "thesis": e.thesis,
                }
            )
    for entry, adjusted in zip(out, holm([v["p"] for v in out]), strict=True):
        entry["p_holm"] = adjusted
    tested = [v for v in out if v["equivalence_p"] is not None]
    for entry, adjusted in zip(tested, holm([v["equivalence_p"] for v in tested]), strict=True):
        entry["equivalence_p_holm"] = adjusted
    for entry in out:
        entry.setdefault("equivalence_p_holm", None)
        entry["verdict"] = decide(
            entry["better"],
            entry["mean_a"],
            entry["mean_b"],
            entry["p_holm"],
            entry["equivalence_p_holm"],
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


def _ci(interval: Mapping[str, Any]) -> str:
    """``estimate [low, high]``, the estimate alone without an interval, ``-`` without either."""

    def number(key: str) -> float:
        value = interval.get(key)
        return math.nan if value is None else float(value)

    estimate, low, high = number("estimate"), number("ci_low"), number("ci_high")
    if math.isnan(estimate):
        return "-"
    if math.isnan(low) or math.isnan(high):
        return _fmt(estimate)
    return f"{_fmt(estimate)} [{_fmt(low)}, {_fmt(high)}]"


def verdict_table(found: Sequence[Mapping[str, Any]]) -> str:
    """The verdicts as a Markdown table, one line per expectation and stratum.

    Columns: where it holds ("(total)": pooled over the strata); the thesis's
    claim (``b < a`` with the compared values named, ``≈`` with the margin
    for "no difference", ``≠`` for a difference of unknown direction, ``*``
    where the thesis found it significant); both means, headed by the
    compared values' names when every line compares the same pair; ``b - a``
    and Hedges' g with 95% intervals; Welch p and its Holm adjustment; the
    equivalence test's Holm-adjusted p; the verdict; the thesis's source;
    after a noise sweep also the robustness (the share of noise models under
    which the finding agrees, then each model's verdict: A agrees, D
    disagrees, I inconclusive).
    """
    swept = any("robustness" in v for v in found)
    rows = []
    for v in found:
        place = {**v["where"], **v["stratum"]}
        where = ", ".join(f"{k} = {x}" for k, x in place.items()) or "all"
        if v.get("pooled"):
            where += " (total)"
        expected = {"lower": "<", "higher": ">", "same": "≈", "differs": "≠"}[v["better"]]
        claim = f"{v['b']} {expected} {v['a']}"
        if v["better"] == "same" and v.get("margin") is not None:
            claim += f" (±{_fmt(float(v['margin']))})"
        elif v.get("significant", True) and v["better"] != "same":
            claim += " *"
        rows.append(
            [
                v["metric"],
                where,
                claim,
                v["mean_a"],
                v["mean_b"],
                _ci(v.get("effect", {})),
                _ci(v.get("hedges_g", {})),
                v["p"],
                v.get("p_holm"),
                v.get("equivalence_p_holm"),
                f"**{v['verdict']}**",
                *([_robustness(v)] if swept else []),
                v["thesis"],
            ]
        )
    pairs = {(str(v["a"]), str(v["b"])) for v in found}
    (a_name, b_name), *others = sorted(pairs) if pairs else [("a", "b")]
    named = not others  # one pair throughout: name its sides in the header
    header = [
        "metric",
        "where",
        "thesis",
        f"mean {a_name}" if named else "mean a",
        f"mean {b_name}" if named else "mean b",
        "b - a [95% CI]",
        "Hedges' g [95% CI]",
        "p (Welch)",
        "p (Holm)",
        "equivalence p (Holm)",
        "verdict",
        *(["robustness (per noise model)"] if swept else []),
        "source",
    ]
    return markdown_table(header, rows)


_LETTER = {"agrees": "A", "disagrees": "D", "inconclusive": "I", "no data": "-"}


def _robustness(v: Mapping[str, Any]) -> str:
    """``60% (A A I A D)``: the share of noise models that agree, and each one's verdict."""
    letters = " ".join(_LETTER[m["verdict"]] for m in v["by_noise"].values())
    return f"{v['robustness']:.0%} ({letters})"
