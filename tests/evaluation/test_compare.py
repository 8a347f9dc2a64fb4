"""`formation-env compare`: scripted baselines and wrapper choosers on the same seeds."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from formation_env.baselines import METRIC_KEYS
from formation_env.cli import main
from formation_env.errors import ScenarioError
from formation_env.evaluation.compare import CompareTrial, compare, run_compare_trial


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cmp") / "compare"
    return compare(
        ["dynamic", "keep", "nearest"],
        trials=2,
        thresholds=(4, 40),
        max_cycles=300,
        focus="Shayke",
        out=out,
        progress=False,
    )


def test_compare_writes_the_evaluation_format(report: Path) -> None:
    folder = report.parent
    with open(folder / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 2 * 2
    assert {r["kind"] for r in rows} == {"scripted", "chooser"}
    assert {r["seed"] for r in rows} == {"1000000", "1000001"}
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["by"] == ["policy", "big_loss"] and summary["compare"] == "policy"
    assert len(summary["groups"]) == 6
    for group in summary["groups"]:
        assert set(METRIC_KEYS) <= set(group["metrics"])
        assert "shayke_big_losses" in group["metrics"]
    pairs = {(c["a"], c["b"]) for c in summary["comparisons"]}
    assert pairs == {("dynamic", "keep"), ("dynamic", "nearest"), ("keep", "nearest")}
    text = report.read_text()
    assert "figures/connected_pct.png" in text and (folder / "figures/connected_pct.png").exists()


def test_same_seed_same_row_and_keep_never_switches() -> None:
    trial = CompareTrial("keep", "aibo-diamond", None, 3, 4, max_cycles=300)
    first, second = run_compare_trial(trial), run_compare_trial(trial)
    assert first == second and first["switches"] == 0.0
    nearest = run_compare_trial(CompareTrial("nearest", "aibo-diamond", None, 3, 4, max_cycles=300))
    assert nearest["steps"] == first["steps"] == 300


def test_bad_policies_write_nothing(tmp_path: Path) -> None:
    out = tmp_path / "never"
    with pytest.raises(ScenarioError, match="policies"):
        compare(["dynamic", "bogus"], out=out, progress=False)
    with pytest.raises(ScenarioError, match="trials"):
        compare(["dynamic"], trials=0, out=out, progress=False)
    fake = tmp_path / "fake-model"
    fake.mkdir()
    with pytest.raises(ScenarioError, match="policies"):
        compare([str(fake)], out=out, progress=False)
    assert not out.exists()
    assert main(["compare", "--policies", "bogus", "--out", str(out)]) == 2
