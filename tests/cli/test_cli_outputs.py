"""Every writer of the command line: parents created, or one line (exit 2) and nothing left."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from formation_env.cli import main

FAST_COMPARE = ["--trials", "1", "--thresholds", "4", "--max-cycles", "5", "--no-figures"]

WRITERS = {
    "draw": ["draw", "aibo-diamond", "-o", "{}/x.png"],
    "run": ["run", "--max-cycles", "3", "--video", "{}/x.gif"],
    "evaluate": ["evaluate", "--experiment", "fixed", "--trials", "1", "--out", "{}/e"],
    "compare": ["compare", "--policies", "dynamic", *FAST_COMPARE, "--out", "{}/c"],
    "train": ["train", "--algo", "maskable-ppo", "--timesteps", "8", "--out", "{}"],
    "demo": ["demo", "--no-draw", "--out", "{}/d"],
}
OPTION = dict.fromkeys(WRITERS, "--out") | {"draw": "--output", "run": "--video"}


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("command", list(WRITERS))
def test_an_output_under_a_file_is_one_line_and_nothing_written(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, command: str
) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("")
    argv = [a.replace("{}", str(blocker)) for a in WRITERS[command]]
    status, out, err = _cli(capsys, *argv)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"formation-env: error: {OPTION[command]}:")
    assert "is a file" in err
    assert _tree(tmp_path) == ["afile"]


@pytest.mark.parametrize(
    "argv",
    [
        ["draw", "aibo-diamond", "-o", "{}/new/deeper/x.png"],
        ["run", "--max-cycles", "3", "--video", "{}/new/deeper/x.gif"],
    ],
)
def test_missing_parents_are_created(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str]
) -> None:
    pytest.importorskip("imageio")
    status, _, err = _cli(capsys, *[a.replace("{}", str(tmp_path)) for a in argv])
    assert status == 0, err
    written = next((tmp_path / "new" / "deeper").iterdir())
    assert written.stat().st_size > 0
    assert _tree(tmp_path) == ["new", "new/deeper", f"new/deeper/{written.name}"]


def test_a_failed_write_removes_the_parents_it_created(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import formation_env.graphs.drawing as drawing

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(drawing, "save_drawing", broken)
    status, _, err = _cli(capsys, "draw", "aibo-diamond", "-o", str(tmp_path / "a" / "b.png"))
    assert status == 2 and err == "formation-env: error: No space left on device\n"
    assert _tree(tmp_path) == []


def test_a_bad_train_option_leaves_no_directory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pytest.importorskip("sb3_contrib")
    out = tmp_path / "models"
    argv = ["train", "--algo", "maskable-ppo", "--timesteps", "8", "--out", str(out)]
    status, _, err = _cli(capsys, *argv, "--no-progress", "--param", "batch_size=1")
    assert status == 2 and "Traceback" not in err
    assert err.splitlines()[-1].startswith("formation-env: error: --param batch_size:")
    assert _tree(tmp_path) == []


def test_an_interrupted_train_leaves_no_directory(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sb3_contrib = pytest.importorskip("sb3_contrib")

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(sb3_contrib.MaskablePPO, "learn", interrupted)
    out = tmp_path / "models"
    argv = ["train", "--algo", "maskable-ppo", "--timesteps", "8", "--out", str(out)]
    status, _, err = _cli(capsys, *argv)
    assert status == 130 and err.splitlines()[-1] == "formation-env: interrupted"
    assert _tree(tmp_path) == []


def test_results_get_the_modes_of_a_normal_write(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    old = os.umask(0o022)
    try:
        status, _, err = _cli(
            capsys, "compare", "--policies", "dynamic", *FAST_COMPARE, "--out", str(tmp_path / "c")
        )
    finally:
        os.umask(old)
    assert status == 0, err
    folder = tmp_path / "c"
    assert stat.S_IMODE(folder.stat().st_mode) == 0o755
    for name in ("trials.csv", "summary.json", "report.md"):
        assert stat.S_IMODE((folder / name).stat().st_mode) == 0o644, name
    json.loads((folder / "summary.json").read_text(), parse_constant=_no_constants)


def _no_constants(name: str) -> None:
    raise AssertionError(f"{name} in JSON")
