"""The experiments, their verdicts and `formation-env evaluate` end to end."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest

from formation_env.baselines import METRIC_KEYS
from formation_env.cli import main
from formation_env.errors import ScenarioError
from formation_env.evaluation import EXPERIMENTS, Trial, evaluate, experiment
from formation_env.evaluation.evaluate import experiment_names, run_experiment
from formation_env.evaluation.report import judge, verdicts
from formation_env.evaluation.spec import Expectation, Experiment
from formation_env.evaluation.trials import run_trials
from formation_env.evaluation.variants import (
    THESIS_VARIANTS,
    forced_graph,
    thesis_variant,
    with_pan,
)
from formation_env.presets import preset


@pytest.mark.parametrize(("formation", "target"), list(THESIS_VARIANTS))
def test_variants_force_shaykes_target(formation: str, target: str) -> None:
    scenario = thesis_variant(formation, target)
    graph = forced_graph(scenario)
    assert graph["Shayke"] == target
    # only Shayke changed: every other robot keeps its edge and Gavri leads
    base = forced_graph(preset(f"aibo-{formation}"))
    assert {k: v for k, v in graph.items() if k != "Shayke"} == {
        k: v for k, v in base.items() if k != "Shayke"
    }
    assert graph["Gavri"] is None


def test_with_pan_changes_one_robot_and_names_errors() -> None:
    base = preset("aibo-triangle")
    changed = with_pan(base, "Shayke", "[-90, -60] 0.7")
    types = {r.name: r.type for r in changed.formation.robots}
    assert types == {"Gavri": "aibo", "Poli": "aibo", "Shayke": "aibo-shayke"}
    assert changed.robot_types["aibo"] == base.robot_types["aibo"]
    marked = base.with_changes(
        formation=tuple(dataclasses.replace(r, marker="red") for r in base.formation.robots)
    )
    assert with_pan(marked, "Shayke", "[-90, -60] 0.7").robots[-1].marker == "red"
    with pytest.raises(ScenarioError, match="robot"):
        with_pan(base, "Nobody", "[0, 10] 0.1")
    with pytest.raises(ScenarioError, match=r"pan\[0\]"):
        with_pan(base, "Shayke", "[0, 10]")
    with pytest.raises(ScenarioError, match="variant"):
        thesis_variant("square", "Poli")


def test_experiment_trials_cover_the_thesis_design() -> None:
    switching = EXPERIMENTS["switching"].trials(15)
    assert len(switching) == 90  # 2 policies x 3 thresholds x 15, as Section 5.2
    assert {(t.policy, t.big_loss) for t in switching} == {
        (p, b) for p in ("static", "dynamic") for b in (4, 20, 40)
    }
    assert sorted({t.seed for t in switching}) == list(range(15))
    assert len(EXPERIMENTS["fixed"].trials(15)) == 75  # 5 graphs x 15
    assert len(EXPERIMENTS["courses"].trials(2, seed=7)) == 2 * 5 * 3 * 2
    assert {t.seed for t in EXPERIMENTS["courses"].trials(2, seed=7)} == {7, 8}
    heterogeneous = EXPERIMENTS["heterogeneous"].trials(1)
    assert len(heterogeneous) == 66  # 11 teams x 2 courses x 3 baselines
    baselines = {(dict(t.labels)["baseline"], t.policy, t.policy_params) for t in heterogeneous}
    assert baselines == {
        ("fixed", "fixed", ()),
        ("dynamic", "dynamic", ()),
        ("dynamic + aids", "dynamic", (("formation_aids", True),)),
    }
    assert EXPERIMENTS["heterogeneous"].compare == "baseline"
    with pytest.raises(ScenarioError, match="trials"):
        EXPERIMENTS["fixed"].trials(-1)
    with pytest.raises(ScenarioError, match="experiment"):
        experiment("nope")
    assert experiment_names("all") == list(EXPERIMENTS)
    assert experiment_names("switching, fixed,switching") == ["switching", "fixed"]


def _rows(a: list[float], b: list[float]) -> list[dict[str, Any]]:
    return [{"policy": "static", "m": v} for v in a] + [{"policy": "dynamic", "m": v} for v in b]


@pytest.mark.parametrize(
    ("a", "b", "better", "margin", "verdict"),
    [
        ([9, 10, 11], [1, 2, 3], "lower", None, "agrees"),
        ([9, 10, 11], [1, 2, 3], "higher", None, "disagrees"),
        ([1, 5, 9], [2, 4, 8], "lower", None, "inconclusive"),  # right way, not significant
        ([1, 5, 9], [2, 6, 10], "lower", None, "inconclusive"),  # wrong way, not significant
        ([1, 5, 9], [2, 4, 8], "same", 20.0, "agrees"),  # equivalence within 20 shown
        ([1, 5, 9], [2, 4, 8], "same", 0.5, "inconclusive"),  # neither shown
        ([9, 10, 11], [1, 2, 3], "same", 1.0, "disagrees"),
        ([9, 10, 11], [1, 2, 3], "differs", None, "agrees"),
        ([1, 5, 9], [2, 4, 8], "differs", None, "inconclusive"),
        ([math.nan, math.nan], [1, 2], "lower", None, "no data"),
    ],
)
def test_judge_each_verdict(
    a: list[float], b: list[float], better: Any, margin: float | None, verdict: str
) -> None:
    e = Expectation("m", "static", "dynamic", better, "", margin=margin)
    assert judge(_rows(a, b), e, "policy")["verdict"] == verdict


def test_verdicts_per_stratum_and_total() -> None:
    rows = [
        {"policy": p, "big_loss": t, "m": v + (5 if p == "static" else 0)}
        for t in (4, 20)
        for p in ("static", "dynamic")
        for v in (1.0, 2.0, 3.0)
    ]
    spec = Experiment(
        "x",
        "",
        "",
        lambda n, s: [],
        ("policy", "big_loss"),
        "policy",
        strata=("big_loss",),
        expectations=(Expectation("m", "static", "dynamic", "lower", "t"),),
    )
    found = verdicts(rows, spec)
    assert [v["stratum"] for v in found] == [{"big_loss": 4}, {"big_loss": 20}, {}]
    assert [v["n_a"] for v in found] == [3, 3, 6]
    assert all(v["verdict"] == "agrees" and v["mean_a"] - v["mean_b"] == 5 for v in found)


@pytest.fixture(scope="module")
def switching(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("results")
    evaluate("switching", trials=2, workers=1, out=out, progress=False)
    return out / "switching"


def test_switching_writes_every_artefact(switching: Path) -> None:
    with open(switching / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 12
    assert {(r["policy"], r["big_loss"], r["seed"]) for r in rows} == {
        (p, str(b), str(s)) for p in ("static", "dynamic") for b in (4, 20, 40) for s in (0, 1)
    }
    summary = json.loads((switching / "summary.json").read_text())
    assert summary["experiment"] == "switching" and summary["trials_per_condition"] == 2
    assert len(summary["groups"]) == 6
    for group in summary["groups"]:
        assert set(METRIC_KEYS) <= set(group["metrics"])
        assert "shayke_leader_angle_error_deg" in group["metrics"]
        assert group["metrics"]["course_time_s"]["n"] == 2
    within = [c["within"] for c in summary["comparisons"]]
    assert within == [{"big_loss": 4}, {"big_loss": 20}, {"big_loss": 40}, {}]
    assert all(set(METRIC_KEYS) <= set(c["p"]) for c in summary["comparisons"])
    assert {v["metric"] for v in summary["verdicts"]} >= {"course_time_s", "switches"}
    report = (switching / "report.md").read_text()
    figures = sorted(p.name for p in (switching / "figures").glob("*.png"))
    assert "fig5_10_average_formation.png" in figures and "fig5_12_course_time.png" in figures
    for name in figures:
        assert f"figures/{name}" in report
        assert (switching / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "## Against the thesis" in report and "agrees" in report
    assert not list(switching.parent.glob(".*partial"))


def test_same_numbers_whatever_the_workers(switching: Path, tmp_path: Path) -> None:
    evaluate("switching", trials=2, workers=2, out=tmp_path, progress=False, figures=False)
    for name in ("trials.csv", "summary.json"):
        assert (tmp_path / "switching" / name).read_bytes() == (switching / name).read_bytes()


def test_bad_arguments_write_nothing(tmp_path: Path) -> None:
    out = tmp_path / "never"
    for kwargs in ({"workers": 0}, {"backend": "slurm"}, {"trials": 0}):
        with pytest.raises(ScenarioError):
            evaluate("switching", out=out, progress=False, **kwargs)
    with pytest.raises(ScenarioError, match="experiment"):
        evaluate("switching,nope", out=out)
    assert not out.exists()


def test_graphs_section_of_a_small_custom_experiment(tmp_path: Path) -> None:
    def build(n: int, seed: int) -> list[Trial]:
        return [
            Trial(f"{name}/dynamic", "dynamic", name, "turns", seed, max_cycles=15)
            for name in ("triangle-7-type3", "triangle-7-type4")
        ]

    spec = Experiment(
        "tiny",
        "Tiny",
        "two teams",
        build,
        ("scenario", "policy"),
        "policy",
        graphs=("triangle-7-type3", "triangle-7-type4"),
    )
    rows = run_trials(spec.trials(1), progress=False)
    report = run_experiment(spec, rows, tmp_path, trials=1, seed=0).read_text()
    assert "### triangle-7-type4 (leader r0)" in report
    assert "![triangle-7-type3](graphs/triangle-7-type3.png)" in report
    assert (tmp_path / "tiny" / "graphs" / "triangle-7-type4.json").exists()
    assert "- triangle-7: 2 teams (type3, type4)" in report


def test_cli_evaluate_and_its_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["evaluate", "--experiment", "fixed", "--trials", "1", "--out", str(tmp_path)]
    assert main([*args, "--no-progress", "--no-figures"]) == 0
    assert "fixed: wrote" in capsys.readouterr().out
    with open(tmp_path / "fixed" / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["shayke_target"] for r in rows] == ["Gavri", "Poli", "Gavri", "Ubu", "Poli"]
    assert rows[1]["scenario"] == "aibo-triangle-shayke-poli"
    assert main(["evaluate", "--experiment", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "experiment" in err
