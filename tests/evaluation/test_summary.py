from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import pytest
from scipy import stats

from formation_env.baselines import METRIC_KEYS
from formation_env.errors import ScenarioError
from formation_env.evaluation import mean_ci, summarise, write_csv

DATA = {
    ("static", 3): [1.0, 2.0, 3.0],
    ("static", 11): [2.0, 4.0, 9.0],
    ("dynamic", 3): [4.0, 5.0, 7.0],
    ("dynamic", 11): [3.0, 3.5, 4.0],
    ("fixed", 3): [10.0],
}


def _rows() -> list[dict[str, Any]]:
    rows = []
    for (policy, big_loss), values in DATA.items():
        for seed, v in enumerate(values):
            row: dict[str, Any] = {"policy": policy, "big_loss": big_loss, "seed": seed}
            row.update({k: v for k in METRIC_KEYS})
            row["switches"] = math.nan if seed == 0 else 2.0 * v
            rows.append(row)
    return rows


def _group(out: dict[str, Any], policy: str, big_loss: int) -> dict[str, Any]:
    key = {"policy": policy, "big_loss": big_loss}
    groups: list[dict[str, Any]] = [g for g in out["groups"] if g["key"] == key]
    assert len(groups) == 1
    return groups[0]


def _comparison(out: dict[str, Any], a: str, b: str, within: dict[str, Any]) -> dict[str, Any]:
    found: list[dict[str, Any]] = [
        c for c in out["comparisons"] if (c["a"], c["b"], c["within"]) == (a, b, within)
    ]
    assert len(found) == 1
    return found[0]


def test_groups() -> None:
    out = summarise(_rows())
    assert [tuple(g["key"].values()) for g in out["groups"]] == list(DATA)
    g = _group(out, "static", 11)
    assert g["n"] == 3
    m = g["metrics"]["position_error_mm"]
    assert m["mean"] == pytest.approx(5.0) and m["n"] == 3
    lo, hi = stats.t.interval(0.95, 2, loc=5.0, scale=stats.sem([2.0, 4.0, 9.0]))
    assert (m["ci_low"], m["ci_high"]) == pytest.approx((lo, hi))
    # NaN dropped: switches are 8, 18
    s = g["metrics"]["switches"]
    assert s["n"] == 2 and s["mean"] == pytest.approx(13.0)
    assert (s["ci_low"], s["ci_high"]) == pytest.approx(mean_ci([8.0, 18.0])[1:])
    # one value: no interval, JSON null
    f = _group(out, "fixed", 3)["metrics"]["course_time_s"]
    assert f == {"mean": 10.0, "ci_low": None, "ci_high": None, "n": 1}


def test_comparisons() -> None:
    out = summarise(_rows())
    pairs = {(c["a"], c["b"]) for c in out["comparisons"]}
    assert pairs == {("static", "dynamic"), ("static", "fixed"), ("dynamic", "fixed")}
    # per threshold
    c = _comparison(out, "static", "dynamic", {"big_loss": 11})
    expected = stats.ttest_ind([2.0, 4.0, 9.0], [3.0, 3.5, 4.0], equal_var=False).pvalue
    assert c["p"]["angle_error_deg"] == pytest.approx(expected)
    assert (c["n_a"], c["n_b"]) == (3, 3)
    # pooled over thresholds
    c = _comparison(out, "static", "dynamic", {})
    expected = stats.ttest_ind(
        [1.0, 2.0, 3.0, 2.0, 4.0, 9.0], [4.0, 5.0, 7.0, 3.0, 3.5, 4.0], equal_var=False
    ).pvalue
    assert c["p"]["connected_pct"] == pytest.approx(expected)
    assert (c["n_a"], c["n_b"]) == (6, 6)
    # switches drop the NaN of seed 0
    expected = stats.ttest_ind([4.0, 6.0, 8.0, 18.0], [10.0, 14.0, 7.0, 8.0], equal_var=False)
    assert c["p"]["switches"] == pytest.approx(expected.pvalue)
    # fixed has one value at threshold 3 and none at 11: no test
    assert _comparison(out, "static", "fixed", {"big_loss": 3})["p"]["switches"] is None
    assert _comparison(out, "static", "fixed", {"big_loss": 11})["n_b"] == 0


def test_json_ready() -> None:
    out = summarise(_rows())
    text = json.dumps(out, allow_nan=False)
    assert json.loads(text) == out


def test_single_key_and_missing_values() -> None:
    rows = [{"policy": "a", "switches": v} for v in (1.0, 2.0, None)] + [
        {"policy": "b", "switches": v} for v in ("3.0", "4.5", "")
    ]
    out = summarise(rows, by=("policy",), metrics=("switches",))
    assert [c["within"] for c in out["comparisons"]] == [{}]
    p = stats.ttest_ind([1.0, 2.0], [3.0, 4.5], equal_var=False).pvalue
    assert out["comparisons"][0]["p"]["switches"] == pytest.approx(p)
    assert out["groups"][1]["metrics"]["switches"]["mean"] == pytest.approx(3.75)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"compare": "seed"}, "compare"),
        ({"by": ()}, "by"),
        ({"by": ("policy", "policy")}, "by"),
        ({"by": ("policy", "course")}, "rows[0]"),
    ],
)
def test_bad_arguments(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(ScenarioError) as err:
        summarise(_rows(), **kwargs)
    assert err.value.field == field


def test_write_csv(tmp_path: Path) -> None:
    rows: list[dict[str, Any]] = [{"b": 1, "a": None, "c": math.nan}, {"b": 2, "d": "x"}]
    path = write_csv(rows, tmp_path / "rows.csv")
    assert path == tmp_path / "rows.csv"
    with path.open(newline="") as handle:
        read = list(csv.reader(handle))
    assert read == [["b", "a", "c", "d"], ["1", "", "nan", ""], ["2", "", "", "x"]]
    write_csv(rows[:1], path)  # replaces
    assert path.read_text().splitlines()[0] == "b,a,c"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.csv"]


def test_write_csv_cleans_up_on_error(tmp_path: Path) -> None:
    class Bad:
        def __str__(self) -> str:
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        write_csv([{"a": Bad()}], tmp_path / "rows.csv")
    assert list(tmp_path.iterdir()) == []
