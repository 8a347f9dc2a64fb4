"""Verdicts against the thesis: which rows each finding is judged on, and every verdict."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from scipy import stats

from formation_env.evaluation import EXPERIMENTS
from formation_env.evaluation.evaluate import run_experiment
from formation_env.evaluation.report import ALPHA, judge, verdicts
from formation_env.evaluation.spec import Expectation, Experiment
from formation_env.evaluation.trials import run_trials


def _rows(a: list[Any], b: list[Any], **labels: Any) -> list[dict[str, Any]]:
    return [{"policy": "static", "m": v, **labels} for v in a] + [
        {"policy": "dynamic", "m": v, **labels} for v in b
    ]


def _e(better: Any = "lower", significant: bool = True, **kw: Any) -> Expectation:
    return Expectation(
        "m", "static", "dynamic", better, "thesis text", significant=significant, **kw
    )


def test_judge_returns_the_numbers_of_both_sides() -> None:
    # a third policy and missing values must not count on either side
    rows = _rows([9.0, 10.0, 11.0, None, ""], [1.0, 2.0, 3.0, math.nan])
    rows += [{"policy": "other", "m": 100.0}]
    out = judge(rows, _e(), "policy")
    test = stats.ttest_ind([1, 2, 3], [9, 10, 11], equal_var=False)
    ci = test.confidence_interval(0.95)
    assert out["effect"] == {
        "estimate": -8.0,
        "ci_low": pytest.approx(ci.low),
        "ci_high": pytest.approx(ci.high),
    }
    # pooled s = 1, J = 1 - 3 / (4 * 6 - 9) = 0.8
    assert out["hedges_g"]["estimate"] == pytest.approx(-8.0 * 0.8)
    assert out["hedges_g"]["ci_low"] < -6.4 < out["hedges_g"]["ci_high"] < 0
    del out["effect"], out["hedges_g"]
    assert out == {
        "metric": "m",
        "a": "static",
        "b": "dynamic",
        "mean_a": 10.0,
        "mean_b": 2.0,
        "n_a": 3,
        "n_b": 3,
        "p": pytest.approx(test.pvalue),
        "margin": None,
        "equivalence_p": None,
        "verdict": "agrees",
    }
    assert test.pvalue < ALPHA


@pytest.mark.parametrize(
    ("a", "b", "better", "margin", "verdict"),
    [
        # equal means: nothing significant either way
        ([0, 0, 0], [0, 0, 0], "lower", None, "inconclusive"),  # p NaN
        ([0, 0, 0], [0, 0, 0], "same", 0.5, "agrees"),  # constant and equal: equivalent
        ([1, 2, 3], [3, 2, 1], "lower", None, "inconclusive"),  # p = 1
        ([1, 2, 3], [3, 2, 1], "same", 0.5, "inconclusive"),  # too few trials for equivalence
        ([1, 2, 3], [3, 2, 1], "same", 10.0, "agrees"),
        ([1, 2, 3], [4, 5, 6], "higher", None, "agrees"),  # p = 0.021
        ([1, 5, 9], [2, 6, 10], "higher", None, "inconclusive"),
        ([4, 5, 6], [1, 2, 3], "higher", None, "disagrees"),
        ([4, 5, 6], [1, 2, 3], "same", 1.0, "disagrees"),
        ([4, 5, 6], [1, 2, 3], "differs", None, "agrees"),
        ([2, 6, 10], [1, 5, 9], "higher", None, "inconclusive"),
        ([1, 2, 3], [7], "lower", None, "inconclusive"),  # one value: p NaN
        ([1, 2, 3], [None, ""], "lower", None, "no data"),  # b side empty
        ([], [1, 2], "lower", None, "no data"),  # a side has no row
        ([], [], "same", 1.0, "no data"),
    ],
)
def test_judge_verdicts(
    a: list[Any], b: list[Any], better: Any, margin: float | None, verdict: str
) -> None:
    assert judge(_rows(a, b), _e(better, margin=margin), "policy")["verdict"] == verdict


def test_judge_significance_is_p_below_alpha() -> None:
    # a barely significant and a barely not significant pair, both in the expected direction
    low = ([0.0, 1.0, 2.0], [2.3, 3.3, 4.3])  # p = 0.048
    high = ([0.0, 1.0, 2.0], [2.2, 3.2, 4.2])  # p = 0.054
    p_low = stats.ttest_ind(*low, equal_var=False).pvalue
    p_high = stats.ttest_ind(*high, equal_var=False).pvalue
    assert p_low < ALPHA < p_high < 0.06
    assert judge(_rows(*low), _e("higher"), "policy")["verdict"] == "agrees"
    assert judge(_rows(*high), _e("higher"), "policy")["verdict"] == "inconclusive"
    assert judge(_rows(*low), _e("same", margin=0.5), "policy")["verdict"] == "disagrees"
    assert judge(_rows(*high), _e("same", margin=0.5), "policy")["verdict"] == "inconclusive"


def test_verdicts_adjust_over_the_table_with_holm() -> None:
    # three findings at raw p = 0.021 each: Holm multiplies the smallest by 3
    rows = _rows([1, 2, 3], [4, 5, 6], course="a") + _rows([1, 2, 3], [4, 5, 6], course="b")
    rows += _rows([1, 2, 3], [4, 5, 6], course="c")
    spec = _spec(*(_e("higher", where=(("course", c),)) for c in "abc"))
    found = verdicts(rows, spec)
    p = stats.ttest_ind([1, 2, 3], [4, 5, 6], equal_var=False).pvalue
    assert [v["p"] for v in found] == pytest.approx([p] * 3)
    assert [v["p_holm"] for v in found] == pytest.approx([3 * p] * 3)
    assert [v["verdict"] for v in found] == ["inconclusive"] * 3  # alone, each would agree
    assert judge(rows[:6], spec.expectations[0], "policy")["verdict"] == "agrees"


def test_equivalence_is_adjusted_over_the_equivalence_tests_only() -> None:
    rows = _rows([1.0, 1.1, 0.9, 1.0], [1.0, 1.05, 0.95, 1.0], course="a")
    rows += _rows([9, 10, 11], [1, 2, 3], course="b")
    same = _e("same", margin=0.5, where=(("course", "a"),))
    lower = _e("lower", where=(("course", "b"),))
    found = verdicts(rows, _spec(same, lower))
    assert found[0]["equivalence_p_holm"] == pytest.approx(found[0]["equivalence_p"])
    assert found[1]["equivalence_p"] is None and found[1]["equivalence_p_holm"] is None
    assert [v["verdict"] for v in found] == ["agrees", "agrees"]


def test_a_same_finding_needs_a_margin() -> None:
    from formation_env.errors import ScenarioError

    for margin in (None, 0.0, -1.0, math.inf):
        with pytest.raises(ScenarioError) as err:
            _e("same", margin=margin)
        assert err.value.field == "margin"
    with pytest.raises(ScenarioError) as err:
        _e("bigger")
    assert err.value.field == "better"


def _spec(*expectations: Expectation, strata: tuple[str, ...] = ()) -> Experiment:
    return Experiment(
        "x",
        "",
        "",
        lambda n, s: [],
        ("policy",),
        "policy",
        strata=strata,
        expectations=expectations,
    )


def test_a_finding_is_judged_on_its_where_rows_only() -> None:
    # As in the fixed experiment: the triangle finding must not see the diamond rows,
    # where the reference side is far worse.
    rows = _rows([5.0, 6.0, 7.0], [12.0, 13.0, 14.0], formation="triangle")
    rows += _rows([500.0, 600.0, 700.0], [10.0, 11.0, 12.0], formation="diamond")
    triangle = _e("higher", where=(("formation", "triangle"),))
    diamond = _e("lower", where=(("formation", "diamond"),))
    found = verdicts(rows, _spec(triangle, diamond, strata=("formation",)))
    assert [(v["where"], v["stratum"]) for v in found] == [
        ({"formation": "triangle"}, {}),
        ({"formation": "diamond"}, {}),
    ]
    assert [(v["n_a"], v["n_b"]) for v in found] == [(3, 3), (3, 3)]
    assert [(v["mean_a"], v["mean_b"]) for v in found] == [(6.0, 13.0), (600.0, 11.0)]
    assert [v["verdict"] for v in found] == ["agrees", "agrees"]
    # judged on every row, the triangle finding would point the other way
    everything = judge(rows, triangle, "policy")
    assert everything["mean_b"] < everything["mean_a"] and everything["verdict"] != "agrees"


def test_where_on_two_columns_and_values_that_match_none() -> None:
    rows = _rows([1, 2, 3], [4, 5, 6], course="turns", big_loss=4)
    rows += _rows([10, 20, 30], [0, 0, 1], course="turns", big_loss=20)
    rows += _rows([10, 20, 30], [0, 0, 1], course="straight", big_loss=4)
    both = _e("higher", where=(("course", "turns"), ("big_loss", 4)))
    nothing = _e("higher", where=(("course", "hills"),))
    found = verdicts(rows, _spec(both, nothing))
    assert [(v["n_a"], v["mean_a"], v["verdict"]) for v in found[:1]] == [(3, 2.0, "agrees")]
    assert found[0]["where"] == {"course": "turns", "big_loss": 4}
    assert (found[1]["n_a"], found[1]["n_b"], found[1]["verdict"]) == (0, 0, "no data")


def test_strata_are_the_columns_where_does_not_fix() -> None:
    rows = []
    for course, big_loss, shift in (("turns", 4, 1), ("straight", 4, 2), ("turns", 20, 3)):
        rows += _rows(
            [shift + 10, shift + 11], [shift, shift + 1], course=course, big_loss=big_loss
        )
    free = _e("lower")
    turns = Expectation("m", "static", "dynamic", "higher", "t2", where=(("course", "turns"),))
    found = verdicts(rows, _spec(free, turns, strata=("course", "big_loss")))
    assert [(v["thesis"], v["stratum"]) for v in found] == [
        ("thesis text", {"course": "turns", "big_loss": 4}),
        ("thesis text", {"course": "straight", "big_loss": 4}),
        ("thesis text", {"course": "turns", "big_loss": 20}),
        ("thesis text", {}),
        ("t2", {"big_loss": 4}),
        ("t2", {"big_loss": 20}),
        ("t2", {}),
    ]
    assert [v["mean_b"] for v in found] == [1.5, 2.5, 3.5, 2.5, 1.5, 3.5, 2.5]
    assert [v["n_b"] for v in found] == [2, 2, 2, 6, 2, 2, 4]
    assert [v["better"] for v in found] == ["lower"] * 4 + ["higher"] * 3
    assert {v["where"]["course"] for v in found[4:]} == {"turns"}
    assert all(v["where"] == {} for v in found[:4])
    assert [v["verdict"] for v in found] == ["agrees"] * 4 + ["disagrees"] * 3


def test_no_strata_gives_the_total_only() -> None:
    found = verdicts(_rows([3, 4], [1, 2], course="turns"), _spec(_e()))
    assert [(v["stratum"], v["n_a"], v["metric"], v["a"], v["b"]) for v in found] == [
        ({}, 2, "m", "static", "dynamic")
    ]


@pytest.fixture(scope="module")
def fixed_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict[str, Any]], str]:
    spec = EXPERIMENTS["fixed"]
    rows = run_trials(spec.trials(2), progress=False)
    path = run_experiment(spec, rows, tmp_path_factory.mktemp("fixed"), trials=2, seed=0)
    return verdicts(rows, spec), Path(path).read_text()


def test_real_fixed_triangle_findings(fixed_report: tuple[list[dict[str, Any]], str]) -> None:
    found, report = fixed_report
    triangle = [v for v in found if v["where"] == {"formation": "triangle"}]
    # 5.9 vs 13.2 mm on the triangle alone: p = 0.019, but Holm over the table's tests
    # (the loss counts are 0 vs 0, no test) lifts it above 0.05: two trials cannot show it
    assert [(v["metric"], v["verdict"]) for v in triangle] == [
        ("shayke_position_error_mm", "inconclusive"),
        ("shayke_little_losses", "inconclusive"),  # 0 vs 0: Shayke never loses Gavri or Poli
        ("shayke_big_losses", "inconclusive"),
        ("poli_position_error_mm", "agrees"),  # within 50 mm whoever Shayke follows
    ]
    first, poli = triangle[0], triangle[3]
    assert first["p"] < 0.05 < first["p_holm"]
    assert first["effect"]["estimate"] == pytest.approx(first["mean_b"] - first["mean_a"])
    assert poli["equivalence_p_holm"] < 0.05 and abs(poli["effect"]["estimate"]) < 5.0
    assert all(v["stratum"] == {} for v in found)  # the where fixes the only stratum
    assert all((v["n_a"], v["n_b"]) == (2, 2) for v in found)  # 2 trials per side, one formation
    lines = [line for line in report.splitlines() if "| formation = triangle | Poli >" in line]
    assert len(lines) == 3
    assert "**inconclusive**" in lines[0] and "shayke_position_error_mm" in lines[0]
    assert all(
        "| 0 | 0 | 0 [0, 0] | - | - | - | - | **inconclusive** |" in line for line in lines[1:]
    )
    assert "agrees 1" in report and "Power: with 2 and 2 trials" in report


def test_every_finding_names_its_source_and_is_judged_somewhere() -> None:
    """Each finding cites a figure, table or section of the thesis (or says it goes beyond
    it), and the rows of its experiment have the columns it restricts and compares."""
    import re

    source = re.compile(r"(Fig\. \d|Table \d|Section \d|beyond the thesis)")
    for spec in EXPERIMENTS.values():
        columns = set(spec.by) | set(spec.strata)
        for e in spec.expectations:
            assert source.search(e.thesis), (spec.name, e.thesis)
            assert {c for c, _ in e.where} <= columns | {"policy"}, (spec.name, e.where)
            assert (e.compare or spec.compare) in columns, (spec.name, e.compare)
