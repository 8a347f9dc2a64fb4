"""The noise sweep: one row set per model, and each verdict's robustness across the family."""

from __future__ import annotations

import csv
import json
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from formation_env.cli import main
from formation_env.errors import ScenarioError
from formation_env.evaluation.evaluate import evaluate
from formation_env.evaluation.report import verdicts
from formation_env.evaluation.spec import Expectation, Experiment
from formation_env.evaluation.sweep import add_robustness, robustness_of, swept_trials
from formation_env.evaluation.trials import Trial
from formation_env.world.noise import NOISE_FAMILY


def _rows(noise: str, a: list[float], b: list[float]) -> list[dict[str, Any]]:
    return [{"policy": "static", "noise": noise, "m": v} for v in a] + [
        {"policy": "dynamic", "noise": noise, "m": v} for v in b
    ]


def test_robustness_is_the_share_of_models_that_agree_by_hand() -> None:
    spec = Experiment(
        "x", "", "", lambda n, s: [], ("policy",), "policy",
        expectations=(Expectation("m", "static", "dynamic", "lower", "t"),),
    )  # fmt: skip
    rows = _rows("one", [9, 10, 11, 10], [1, 2, 3, 2])  # clearly lower: agrees
    rows += _rows("two", [1, 2, 3, 2], [9, 10, 11, 10])  # clearly higher: disagrees
    rows += _rows("three", [1, 5, 9, 5], [2, 4, 8, 5])  # inconclusive
    rows += _rows("four", [19, 20, 21, 20], [1, 2, 3, 2])  # agrees
    found = verdicts([r for r in rows if r["noise"] == "one"], spec)
    add_robustness(found, rows, spec, ["one", "two", "three", "four"])
    (entry,) = found
    assert {m: v["verdict"] for m, v in entry["by_noise"].items()} == {
        "one": "agrees",
        "two": "disagrees",
        "three": "inconclusive",
        "four": "agrees",
    }
    assert entry["robustness"] == 0.5
    assert entry["by_noise"]["four"]["effect"]["estimate"] == pytest.approx(-18.0)
    assert robustness_of({"a": "agrees", "b": "no data", "c": "disagrees"}) == pytest.approx(1 / 3)


def test_swept_trials_repeat_the_plan_once_per_model() -> None:
    plan = [Trial("c", "dynamic", "aibo-diamond", None, seed) for seed in (0, 1)]
    swept = swept_trials(plan, NOISE_FAMILY)
    assert len(swept) == 2 * len(NOISE_FAMILY)
    assert Counter(t.noise for t in swept) == {m: 2 for m in NOISE_FAMILY}
    assert {(t.condition, t.seed) for t in swept} == {("c", 0), ("c", 1)}
    assert swept_trials(plan, ()) == plan


@pytest.fixture(scope="module")
def fixed_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sweep")
    evaluate("fixed", trials=2, out=out, progress=False, figures=True, sweep="noise")
    return out / "fixed"


def test_the_sweep_writes_one_row_set_per_model(fixed_sweep: Path) -> None:
    with open(fixed_sweep / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    counts = Counter(r["noise"] for r in rows)
    assert set(counts) == set(NOISE_FAMILY) and len(set(counts.values())) == 1
    per_model = {m: sorted((r["condition"], r["seed"]) for r in rows if r["noise"] == m)
                 for m in NOISE_FAMILY}  # fmt: skip
    assert len({tuple(v) for v in per_model.values()}) == 1  # the same trials under each
    summary = json.loads((fixed_sweep / "summary.json").read_text())
    assert [m["name"] for m in summary["noise_models"]] == list(NOISE_FAMILY)
    assert [m["default"] for m in summary["noise_models"]] == [True] + [False] * 4
    for v in summary["verdicts"]:
        assert list(v["by_noise"]) == list(NOISE_FAMILY)
        shares = [v["by_noise"][m]["verdict"] == "agrees" for m in NOISE_FAMILY]
        assert v["robustness"] == pytest.approx(sum(shares) / len(shares))
        assert v["by_noise"][NOISE_FAMILY[0]]["verdict"] == v["verdict"]
    # the tables are the default model's: 2 trials per condition, not 10
    assert all(g["n"] == 2 for g in summary["groups"])
    report = (fixed_sweep / "report.md").read_text()
    assert "robustness (per noise model)" in report
    assert (fixed_sweep / "figures" / "sensitivity.png").stat().st_size > 0


def test_a_bad_sweep_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ScenarioError) as err:
        evaluate("fixed", trials=1, out=tmp_path, progress=False, sweep="colour")
    assert err.value.field == "sweep"
    code = main(["evaluate", "--experiment", "fixed", "--sweep", "colour", "--out", str(tmp_path)])
    assert code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())  # nothing written
