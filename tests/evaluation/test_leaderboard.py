"""The task suite and the leaderboard: every task builds and runs, the table ranks honestly."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import formation_env
from formation_env import tasks as task_module
from formation_env.cli import main
from formation_env.envs.options import team_markers
from formation_env.errors import ScenarioError
from formation_env.evaluation import leaderboard as board
from formation_env.evaluation.leaderboard import (
    LeaderboardTrial,
    _table,
    leaderboard,
    run_leaderboard_trial,
)
from formation_env.tasks import TASKS, task, task_names


@pytest.fixture
def short_tasks(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every task truncated at 150 steps, so that a test episode takes a fraction of a second."""
    short = {name: dataclasses.replace(t, max_cycles=150) for name, t in TASKS.items()}
    monkeypatch.setattr(task_module, "TASKS", short)


@pytest.mark.parametrize("name", list(TASKS))
def test_every_task_builds_and_its_heuristics_run(name: str, short_tasks: None) -> None:
    spec = task(name)
    assert spec.why and spec.title
    scenario = spec.build_scenario()
    env = formation_env.parallel_env(scenario, spec.course, **spec.env_options())
    env.reset(seed=0)
    for policy in ("dynamic", "nearest", "cost"):
        row = run_leaderboard_trial(LeaderboardTrial(name, policy, 3))
        assert row["task"] == name and row["policy"] == policy
        assert 0.0 <= row["connected_pct"] <= 100.0
        again = run_leaderboard_trial(LeaderboardTrial(name, policy, 3))
        assert row == again  # the same seed, the same episode


def test_the_colour_blind_task_hides_shaykes_nearest_targets() -> None:
    spec = task("colour-blind")
    scenario = spec.build_scenario()
    colours = dict(zip([r.name for r in scenario.robots], team_markers(scenario), strict=True))
    assert colours["Ubu"] == colours["Poli"] == "red" and colours["Gavri"] != "red"
    shayke = np.array([float(v) for v in scenario.robots[3].position])
    distance = {
        r.name: np.hypot(*(np.array([float(v) for v in r.position]) - shayke))
        for r in scenario.robots[:3]
    }
    assert max(distance["Ubu"], distance["Poli"]) < distance["Gavri"]
    assert spec.faults == ("colour-blind:Shayke:red@1",)


def test_task_names_are_checked() -> None:
    assert task_names("all") == list(TASKS)
    assert task_names(" stuck-pan , pillars ") == ["stuck-pan", "pillars"]
    for bad in ("", "nope", "stuck-pan,nope"):
        with pytest.raises(ScenarioError) as info:
            task_names(bad)
        assert str(info.value).startswith("tasks:")


def _rows(values: dict[tuple[str, str], list[float]]) -> list[dict[str, float | str]]:
    return [
        {"task": t, "policy": p, "connected_pct": v, "formation_pct_both": 50.0 + k}
        for (t, p), vs in values.items()
        for k, v in enumerate(vs)
    ]


def test_the_table_compares_with_the_best_scripted_policy_and_holm_adjusts() -> None:
    rng = np.random.default_rng(0)
    values = {
        ("a", "dynamic"): list(60 + rng.normal(0, 1, 20)),
        ("a", "nearest"): list(70 + rng.normal(0, 1, 20)),
        ("a", "models/x"): list(90 + rng.normal(0, 1, 20)),
        ("b", "dynamic"): list(80 + rng.normal(0, 1, 20)),
        ("b", "nearest"): list(40 + rng.normal(0, 1, 20)),
        ("b", "models/x"): list(80 + rng.normal(0, 1, 20)),
    }
    kinds = {"dynamic": "scripted", "nearest": "chooser", "models/x": "model"}
    table = _table(_rows(values), ["a", "b"], list(kinds), kinds)
    by = {(e["task"], e["policy"]): e for e in table}
    assert by["a", "dynamic"]["best"] == "nearest"  # the model is never the reference
    assert by["b", "dynamic"]["best"] == "dynamic"
    assert by["a", "models/x"]["verdict"] == "beats"
    assert by["a", "dynamic"]["verdict"] == "worse"
    assert by["b", "models/x"]["verdict"] in ("no detectable difference", "worse", "beats")
    assert by["b", "nearest"]["verdict"] == "worse"
    assert by["a", "nearest"]["verdict"] == by["b", "dynamic"]["verdict"] == "best scripted"
    raw = [e["p_connected_pct"] for e in table if e["p_connected_pct"] is not None]
    held = [e["holm_connected_pct"] for e in table if e["holm_connected_pct"] is not None]
    assert len(raw) == len(held) == 4
    assert all(h >= p for p, h in zip(sorted(raw), sorted(held), strict=True))
    assert max(held) <= 1.0 and min(held) == pytest.approx(min(raw) * (2 * len(raw)))


def test_a_tie_goes_to_the_first_listed_scripted_policy() -> None:
    values = {("a", "cost"): [50.0, 50.0], ("a", "nearest"): [50.0, 50.0]}
    kinds = {"cost": "chooser", "nearest": "chooser"}
    table = _table(_rows(values), ["a"], ["cost", "nearest"], kinds)
    assert {e["best"] for e in table} == {"cost"}


def test_the_leaderboard_writes_every_artefact(tmp_path, short_tasks: None) -> None:
    out = tmp_path / "board"
    code = main(
        [
            "leaderboard",
            "--tasks",
            "stuck-pan,colour-blind",
            "--policies",
            "dynamic,nearest",
            "--trials",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "leaderboard.json",
        "leaderboard.md",
        "leaderboard.png",
        "trials.csv",
    ]
    document = json.loads((out / "leaderboard.json").read_text())
    assert document["tasks"] == ["stuck-pan", "colour-blind"]
    assert len(document["rows"]) == 4
    assert all(r["best"] in ("dynamic", "nearest") for r in document["rows"])
    text = (out / "leaderboard.md").read_text()
    assert "| colour-blind | nearest |" in text and "leaderboard.png" in text
    assert len((out / "trials.csv").read_text().splitlines()) == 1 + 2 * 2 * 2


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--tasks", "nope"], "--tasks"),
        (["--trials", "1"], "--trials"),
        (["--policies", "bogus"], "--policies"),
        (["--seed", "-1"], "--seed"),
        (["--policies", "dynamic,dynamic"], "--policies"),
    ],
)
def test_bad_leaderboard_input_is_one_line_and_writes_nothing(
    tmp_path, capsys: pytest.CaptureFixture[str], argv: list[str], field: str
) -> None:
    out = tmp_path / "board"
    try:
        code = main(["leaderboard", "--trials", "2", *argv, "--out", str(out), "--no-progress"])
    except SystemExit as stop:  # argparse's own checks (a negative --seed)
        code = int(stop.code or 0)
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and field in err
    assert not out.exists()


def test_the_tasks_command_lists_every_task(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [t["name"] for t in listed] == list(TASKS)
    assert main(["tasks"]) == 0
    text = capsys.readouterr().out
    assert all(f"{name}:" in text for name in TASKS) and text.count("why:") == len(TASKS)


def test_the_leaderboard_level_is_strict() -> None:
    assert board.LEVEL == 0.01 and math.isfinite(board.LEVEL)
    with pytest.raises(ScenarioError, match="policies"):
        leaderboard("stuck-pan", [], trials=2)


def test_models_trained_per_task_run_on_the_leaderboard(tmp_path, short_tasks: None) -> None:
    pytest.importorskip("sb3_contrib")
    from formation_env.learning import read_config, train

    for name in ("stuck-pan", "colour-blind"):
        folder = train(
            "maskable-ppo",
            task=name,
            timesteps=16,
            out=tmp_path / "models",
            name=f"m-{name}",
            progress=False,
        )
        config = read_config(folder)
        assert config.task == name and config.env["big_loss"] == task(name).big_loss
        _, course, options = config.process_args()
        assert course == task(name).course
        assert [str(f) for f in options["faults"]] == [
            str(f) for f in task(name).env_options()["faults"]
        ]
    colours = team_markers(read_config(tmp_path / "models" / "m-colour-blind").process_args()[0])
    assert colours[1] == colours[2] == "red"  # the task's markers, not the preset's
    template = str(tmp_path / "models" / "m-{task}")
    out = tmp_path / "board"
    leaderboard("stuck-pan,colour-blind", ["nearest", template], trials=2, out=out, progress=False)
    document = json.loads((out / "leaderboard.json").read_text())
    rows = {(r["task"], r["policy"]) for r in document["rows"]}
    assert rows == {(t, p) for t in ("stuck-pan", "colour-blind") for p in ("nearest", template)}
    with pytest.raises(ScenarioError, match="policies"):
        leaderboard("bursty-far", ["nearest", template], trials=2, out=tmp_path / "none")
    assert not (tmp_path / "none").exists()


def test_training_on_a_task_checks_its_arguments(tmp_path) -> None:
    from formation_env.learning import train

    for kwargs, field in (
        ({"task": "nope"}, "task"),
        ({"task": "pillars", "course": "turns"}, "course"),
        ({"task": "pillars", "scenario": "square-8-mixed"}, "scenario"),
    ):
        with pytest.raises(ScenarioError) as info:
            train("maskable-ppo", timesteps=16, out=tmp_path, progress=False, **kwargs)
        assert info.value.field == field
    assert not any(tmp_path.iterdir())
