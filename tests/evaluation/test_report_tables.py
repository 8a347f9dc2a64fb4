"""The Markdown tables of a report, cell by cell."""

from __future__ import annotations

import math
from typing import Any

import pytest

from formation_env.evaluation.report import markdown_table, means_table, p_table, verdict_table


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "-"),
        (math.nan, "-"),
        (0.0, "0"),
        (3.14159, "3.14"),
        (-3.14159, "-3.14"),
        (9.5, "9.5"),
        (10.0, "10.0"),
        (12.345, "12.3"),
        (-12.345, "-12.3"),
        (99999.0, "99999.0"),
        (1e5, "1e+05"),
        (-2.5e6, "-2.5e+06"),
        (0.001, "0.001"),
        (0.00012345, "0.00012"),
        (-0.0005, "-0.0005"),
        (7, "7"),
        ("text", "text"),
    ],
)
def test_cells(value: Any, text: str) -> None:
    assert markdown_table(["h"], [[value]]) == f"| h |\n|---|\n| {text} |"


def test_markdown_table() -> None:
    table = markdown_table(["a", "b", "c"], [[1, 2.5, None], ["x", math.nan, 0.5]])
    assert table == "| a | b | c |\n|---|---|---|\n| 1 | 2.5 | - |\n| x | - | 0.5 |"
    assert markdown_table(["a"], []) == "| a |\n|---|"


def _group(key: dict[str, Any], n: int, metrics: dict[str, Any]) -> dict[str, Any]:
    return {"key": key, "n": n, "metrics": metrics}


def test_means_table() -> None:
    summary = {
        "by": ["policy", "big_loss"],
        "groups": [
            _group(
                {"policy": "static", "big_loss": 4},
                3,
                {
                    "m": {"mean": 2.0, "ci_low": 1.25, "ci_high": 2.75},
                    "k": {"mean": 12.5, "ci_low": None, "ci_high": None},
                },
            ),
            _group({"policy": "dynamic", "big_loss": 20}, 1, {"m": {"mean": None}}),
        ],
    }
    assert means_table(summary, ["m", "k"]).splitlines() == [
        "| policy | big_loss | n | m | k |",
        "|---|---|---|---|---|",
        "| static | 4 | 3 | 2 [1.25, 2.75] | 12.5 |",
        "| dynamic | 20 | 1 | - | - |",
    ]


def test_p_table() -> None:
    summary = {
        "comparisons": [
            {
                "a": "static",
                "b": "dynamic",
                "within": {"big_loss": 4, "course": "x"},
                "p": {"m": 0.01},
            },
            {"a": "fixed", "b": "dynamic", "within": {}, "p": {"m": math.nan, "k": 0.5}},
        ]
    }
    assert p_table(summary, ["m", "k"]).splitlines() == [
        "| pair | within | m | k |",
        "|---|---|---|---|",
        "| static vs dynamic | big_loss = 4, course = x | 0.01 | - |",
        "| fixed vs dynamic | total | - | 0.5 |",
    ]


def _verdict(
    where: dict[str, Any], stratum: dict[str, Any], better: str, pooled: bool = False
) -> dict[str, Any]:
    return {
        "pooled": pooled,
        "metric": "m",
        "a": "static",
        "b": "dynamic",
        "mean_a": 2.0,
        "mean_b": 1.5,
        "effect": {"estimate": -0.5, "ci_low": -1.25, "ci_high": 0.25},
        "hedges_g": {"estimate": -0.8, "ci_low": None, "ci_high": None},
        "p": 0.25,
        "p_holm": 0.5,
        "margin": 1.0 if better == "same" else None,
        "equivalence_p_holm": 0.04 if better == "same" else None,
        "verdict": "agrees",
        "where": where,
        "stratum": stratum,
        "better": better,
        "significant": better != "same",
        "thesis": "Fig. 5.9",
    }


def test_verdict_table_names_where_each_line_holds() -> None:
    found = [
        _verdict({}, {}, "lower"),
        _verdict({"formation": "triangle"}, {}, "higher"),
        _verdict({}, {"big_loss": 4}, "same"),
        _verdict({"course": "turns"}, {"big_loss": 4, "seed": 1}, "differs"),
        _verdict({"course": "turns", "big_loss": 4}, {}, "higher", pooled=True),
    ]
    found[1]["significant"] = False
    numbers = "| 2 | 1.5 | -0.5 [-1.25, 0.25] | -0.8 | 0.25 | 0.5 |"
    assert verdict_table(found).splitlines() == [
        "| metric | where | thesis | mean static | mean dynamic | b - a [95% CI] "
        "| Hedges' g [95% CI] | p (Welch) | p (Holm) | equivalence p (Holm) | verdict | source |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| m | all | dynamic < static * {numbers} - | **agrees** | Fig. 5.9 |",
        f"| m | formation = triangle | dynamic > static {numbers} - | **agrees** | Fig. 5.9 |",
        f"| m | big_loss = 4 | dynamic ≈ static (±1) {numbers} 0.04 | **agrees** | Fig. 5.9 |",
        f"| m | course = turns, big_loss = 4, seed = 1 | dynamic ≠ static * {numbers} - "
        "| **agrees** | Fig. 5.9 |",
        f"| m | course = turns, big_loss = 4 (total) | dynamic > static * {numbers} - "
        "| **agrees** | Fig. 5.9 |",
    ]


def test_verdict_table_names_the_sides_only_when_one_pair_is_compared() -> None:
    one = _verdict({}, {}, "lower")
    other = {**one, "a": "Gavri", "b": "Poli"}
    assert "| mean static | mean dynamic |" in verdict_table([one]).splitlines()[0]
    assert "| mean a | mean b |" in verdict_table([one, other]).splitlines()[0]
