"""Options of the command line: help, version, seeds, names, undefined metrics, show and presets."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from formation_env import __version__
from formation_env.cli import build_parser, main
from formation_env.errors import ScenarioError
from formation_env.presets import ROBOT_TYPES
from formation_env.scenario_io import scenario_to_dict

FAST_COMPARE = ["--trials", "1", "--thresholds", "4", "--max-cycles", "5", "--no-figures"]


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        status = main(list(argv))
    except SystemExit as exit_:  # argparse's own exits (--version, --help, its errors)
        status = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return status, out, err


def _strict(text: str) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in JSON")

    return json.loads(text, parse_constant=refuse)


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_version_and_bare_usage(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = _cli(capsys, "--version")
    assert status == 0 and out == f"formation-env {__version__}\n"
    status, out, err = _cli(capsys)
    assert status == 2 and out.startswith("usage: formation-env") and "compare" in out
    assert err == ""


@pytest.mark.parametrize("command", list(_subcommands()))
def test_every_option_has_help_and_shows_its_default(command: str) -> None:
    parser = _subcommands()[command]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help and action.help.strip(), (command, action.dest)
    text = parser.format_help()
    for action in parser._actions:
        default = action.default
        hidden = default is None or default is False or default == [] or default == "==SUPPRESS=="
        if action.option_strings and not hidden:
            assert f"(default: {default})" in " ".join(text.split()), (command, action.dest)


@pytest.mark.parametrize("command", ["run", "evaluate", "compare", "train"])
def test_negative_seeds_are_one_line_naming_seed(
    capsys: pytest.CaptureFixture[str], command: str
) -> None:
    extra = {"compare": ["--policies", "dynamic"], "train": ["--algo", "ppo"]}.get(command, [])
    status, out, err = _cli(capsys, command, *extra, "--seed", "-1")
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and "--seed: expected a whole number >= 0, got -1" in err


def test_library_entry_points_name_a_negative_seed(tmp_path: Path) -> None:
    from formation_env.baselines import run_scripted
    from formation_env.evaluation.compare import compare
    from formation_env.evaluation.evaluate import evaluate
    from formation_env.learning import train

    calls = [
        lambda: run_scripted(seed=-1, max_cycles=3),
        lambda: evaluate("fixed", seed=-1, out=tmp_path),
        lambda: compare(["dynamic"], seed=-1, out=tmp_path / "c"),
        lambda: train("ppo", seed=-1, out=tmp_path),
    ]
    for call in calls:
        with pytest.raises(ScenarioError) as error:
            call()
        assert error.value.field == "seed"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "start", "accepted"),
    [
        (["graph", "aibo-diamond", "--leader", "Nobody"], "--leader", "Gavri"),
        (["run", "--policy", "clever"], "--policy", "dynamic-ack"),
        (["run", "--scenario", "nowhere"], "preset", "aibo-diamond"),
        (["run", "--course", "nowhere"], "--course", "straight-6m"),
        (["run", "--noise", "loud"], "--noise", "blob-bursts"),
        (["run", "--fault", "stuck-pan:Nobody:60"], "faults[0].robot", "Shayke"),
        (["run", "--param", "nokey=1"], "--param nokey", "timeout"),
        (["run", "--camera", "zoom"], "--camera", "follow, arena"),
        (["run", "--labels", "some"], "--labels", "all, key, none"),
        (["evaluate", "--experiment", "nope"], "--experiment", "switching"),
        (["evaluate", "--backend", "nope"], "--backend", "ray"),
        (["train", "--algo", "nope"], "--algo", "maskable-ppo"),
        (["train", "--algo", "ppo", "--param", "nokey=1"], "--param nokey", "learning_rate"),
        (
            ["train", "--algo", "ppo", "--num-envs", "2", "--param", "n_envs=2"],
            "--num-envs",
            "both",
        ),
        (["compare", "--policies", "dynamic", "--noise", "loud"], "--noise", "view-edge"),
        (["compare", "--policies", "clever"], "--policies", "nearest"),
        (["compare", "--policies", "dynamic", "--focus", "Nobody"], "--focus", "Shayke"),
        (["compare", "--policies", "dynamic", "--course", "nowhere"], "--course", "turns"),
        (["compare", "--policies", "dynamic", "--backend", "nope"], "--backend", "local"),
    ],
)
def test_unknown_names_are_one_line_naming_the_option_and_the_choices(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], start: str, accepted: str
) -> None:
    if argv[0] in ("evaluate", "compare", "train"):
        argv = [*argv, "--out", str(tmp_path / "out")]
    status, out, err = _cli(capsys, *argv)
    assert status == 2 and out == "", err
    assert err.count("\n") == 1 and err.startswith(f"formation-env: error: {start}:"), err
    assert accepted in err
    assert not (tmp_path / "out").exists()


def test_a_one_robot_team_shows_undefined_metrics_as_n_a_and_null(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["run", "--scenario", "line-1-type4", "--max-cycles", "5"]
    status, out, _ = _cli(capsys, *argv)
    assert status == 0
    assert "position_error_mm       n/a" in out and "nan" not in out
    status, out, _ = _cli(capsys, *argv, "--json")
    data = _strict(out)
    assert status == 0 and data["metrics"]["position_error_mm"] is None


def test_run_json_and_text_report_the_same_facts(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", "--max-cycles", "5", "--seed", "3"]
    _, text, _ = _cli(capsys, *argv)
    _, out, _ = _cli(capsys, *argv, "--json")
    data = _strict(out)
    assert (data["scenario"], data["course"], data["seed"], data["leader"]) == (
        "aibo-diamond",
        "straight-6m",
        3,
        "Gavri",
    )
    assert text.startswith("dynamic on aibo-diamond / straight-6m, seed 3: ")
    assert text.splitlines()[0].endswith("leader Gavri")


def test_compare_json_is_strict_when_a_focus_robot_has_no_measures(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "c"
    argv = [
        "compare",
        "--policies",
        "dynamic",
        *FAST_COMPARE,
        "--focus",
        "Gavri",
        "--out",
        str(out),
    ]
    status, _, err = _cli(capsys, *argv)
    assert status == 0 and err == ""  # no progress bar: standard error is not a terminal
    summary = _strict((out / "summary.json").read_text())
    means = summary["groups"][0]["metrics"]["gavri_position_error_mm"]
    assert means["mean"] is None and means["n"] == 0


def test_presets_lists_robot_types_and_show_prints_each(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from formation_env.presets import preset

    status, out, _ = _cli(capsys, "presets")
    assert status == 0 and out.startswith("aibo-diamond ")
    listed = out.split("robot types: ", 1)[1].splitlines()[0].split(", ")
    assert listed == list(ROBOT_TYPES)
    reference = scenario_to_dict(preset("aibo-diamond"))["robot_types"]
    for name in ROBOT_TYPES:
        status, out, err = _cli(capsys, "show", name)
        assert status == 0, err
        data = yaml.safe_load(out)
        assert list(data) == [name] and set(data[name]) == set(reference["aibo"])
    status, out, _ = _cli(capsys, "show", "aibo")
    assert yaml.safe_load(out) == reference


def test_show_an_unknown_name_lists_presets_and_robot_types(
    capsys: pytest.CaptureFixture[str],
) -> None:
    status, _, err = _cli(capsys, "show", "robot")
    assert status == 2 and err.count("\n") == 1
    assert "aibo-diamond" in err and "robot types are type1" in err


def test_no_nan_reaches_json(capsys: pytest.CaptureFixture[str]) -> None:
    from formation_env.cli.common import json_text

    assert json_text({"a": None}) == '{"a": null}'
    with pytest.raises(ValueError):
        json_text({"a": math.nan})
