"""Trained models on the command line: trained as asked, run, recorded, compared."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

import pytest

from formation_env.cli import main
from formation_env.errors import ScenarioError
from formation_env.learning import load_policy, model_directory, read_config, train

pytest.importorskip("sb3_contrib")

FAST_ENV: dict[str, Any] = {"max_cycles": 400, "decision_interval": 5}
TINY: dict[str, Any] = {"policy_kwargs": {"net_arch": [16]}}


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models")
    return train("maskable-ppo", timesteps=200, out=out, progress=False, env=FAST_ENV, **TINY)


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("algo", ["maskable-ppo", "ppo"])
def test_train_trains_the_timesteps_asked_and_records_them(tmp_path: Path, algo: str) -> None:
    lines: list[str] = []
    folder = train(
        algo, timesteps=200, out=tmp_path, progress=False, env=FAST_ENV, log=lines.append, **TINY
    )
    assert read_config(folder).timesteps == 200
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(folder.stat().st_mode) == 0o777 & ~umask  # not mkdtemp's 0o700
    assert load_policy(folder).model.num_timesteps == 200  # type: ignore[attr-defined]
    assert len(lines) == 1 and lines[0].startswith("training 200 timesteps; expect at least")
    assert "estimate" in lines[0] and "decisions/s" in lines[0]


def test_train_refuses_an_existing_model_directory_without_overwrite(
    capsys: pytest.CaptureFixture[str], model: Path
) -> None:
    before = (model / "model.zip").read_bytes()
    argv = ["train", "--algo", "maskable-ppo", "--timesteps", "8", "--out", str(model.parent)]
    status, out, err = _cli(capsys, *argv, "--name", model.name)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("formation-env: error: --out:")
    assert "--overwrite" in err and (model / "model.zip").read_bytes() == before


def test_the_model_zip_names_its_directory(model: Path, tmp_path: Path) -> None:
    assert model_directory(model) == model
    assert model_directory(model / "model.zip") == model
    assert model_directory(tmp_path) is None


@pytest.mark.parametrize("which", ["directory", "model.zip"])
def test_run_plays_records_and_scores_a_model(
    capsys: pytest.CaptureFixture[str], model: Path, tmp_path: Path, which: str
) -> None:
    pytest.importorskip("imageio")
    policy = str(model if which == "directory" else model / "model.zip")
    video = tmp_path / "clips" / "model.gif"
    argv = ["run", "--policy", policy, "--max-cycles", "30", "--noise", "default"]
    status, out, err = _cli(capsys, *argv, "--video", str(video))
    assert status == 0, err
    assert out.startswith(f"{policy} on aibo-diamond / straight-6m, seed 0: truncated after 30")
    assert video.read_bytes()[:6] == b"GIF89a"
    assert [p.name for p in video.parent.iterdir()] == ["model.gif"]
    status, out, _ = _cli(capsys, *argv, "--json")
    data = json.loads(out)
    assert status == 0 and data["steps"] == 30 and data["scenario"] == "aibo-diamond"
    assert set(data["metrics"]) >= {"connected_pct", "switches"}


def test_a_models_video_takes_the_camera_and_labels(
    capsys: pytest.CaptureFixture[str], model: Path, tmp_path: Path
) -> None:
    pytest.importorskip("imageio")
    argv = ["run", "--policy", str(model), "--max-cycles", "12", "--noise", "default"]
    videos = {}
    for view in (["--camera", "arena"], ["--camera", "follow"], ["--labels", "none"]):
        video = tmp_path / f"{'-'.join(view)}.gif"
        status, _, err = _cli(capsys, *argv, *view, "--video", str(video))
        assert status == 0, err
        videos[tuple(view)] = video.read_bytes()
    assert len(set(videos.values())) == 3  # each option changes the frames
    status, _, err = _cli(capsys, *argv, "--camera", "zoom")
    assert status == 2 and err.count("\n") == 1 and "--camera" in err


def test_run_refuses_another_scenario_than_the_models(
    capsys: pytest.CaptureFixture[str], model: Path
) -> None:
    status, _, err = _cli(capsys, "run", "--policy", str(model), "--scenario", "aibo-triangle")
    assert status == 2 and err.count("\n") == 1
    assert err.startswith("formation-env: error: --scenario: model") and "aibo-diamond" in err


def test_compare_takes_the_model_zip(
    capsys: pytest.CaptureFixture[str], model: Path, tmp_path: Path
) -> None:
    out = tmp_path / "c"
    argv = ["compare", "--policies", f"cost,{model / 'model.zip'}", "--trials", "1"]
    argv += ["--thresholds", "4", "--max-cycles", "40", "--no-figures", "--out", str(out)]
    status, _, err = _cli(capsys, *argv)
    assert status == 0, err
    rows = (out / "trials.csv").read_text().splitlines()
    assert len(rows) == 3 and "model" in rows[2]


def test_compare_refuses_a_model_of_another_scenario_before_running(
    model: Path, tmp_path: Path
) -> None:
    from formation_env.evaluation.compare import compare

    with pytest.raises(ScenarioError, match="trained on aibo-diamond") as error:
        compare([str(model)], "aibo-triangle", out=tmp_path / "c")
    assert error.value.field == "policies" and list(tmp_path.iterdir()) == []


def test_train_resume_goes_on_and_names_what_disagrees(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # the default model directory under --out is the one resumed: no --overwrite needed
    folder = train("maskable-ppo", timesteps=16, out=tmp_path, progress=False,
                   env=FAST_ENV, n_steps=16, batch_size=16)  # fmt: skip
    base = ["train", "--algo", "maskable-ppo", "--timesteps", "16", "--max-cycles", "400",
            "--decision-interval", "5", "--out", str(tmp_path),
            "--resume", str(folder), "--no-progress"]  # fmt: skip
    status, out, err = _cli(capsys, *base, "--big-loss", "20")
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("formation-env: error: --big-loss:")
    status, out, err = _cli(capsys, *base[:-3], "--resume", str(tmp_path / "none"))
    assert status == 2 and err.startswith("formation-env: error: --resume:")
    status, out, err = _cli(capsys, *base)
    assert status == 0 and str(folder) in out
    assert read_config(folder).timesteps == 32
