"""Ctrl-C and mistakes through the real entry point: one line, the right status, nothing left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

LONG = {
    "evaluate": ["evaluate", "--experiment", "heterogeneous"],
    "compare": ["compare", "--policies", "static,dynamic", "--trials", "50"],
}


def _start(argv: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen(
        [sys.executable, "-m", "formation_env.cli", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )


def _as_from_a_terminal() -> None:
    """Give the command the SIGINT a terminal's command gets (the default action).

    A shell starts its background commands with SIGINT ignored when job
    control is off, a child inherits that, and Python then leaves it ignored:
    pytest run that way would otherwise test a command that cannot be
    interrupted at all.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize(("command", "workers"), [("evaluate", 1), ("evaluate", 2), ("compare", 2)])
def test_ctrl_c_stops_with_130_one_line_and_nothing_written(
    tmp_path: Path, command: str, workers: int
) -> None:
    process = _start([*LONG[command], "--workers", str(workers), "--out", "res/x"], tmp_path)
    time.sleep(6)  # past start-up, into the trials
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert (out, err) == ("", "formation-env: interrupted\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (["run", "--seed", "-1"], "formation-env run: error: argument --seed:"),
        (["draw", "aibo-diamond", "-o", "afile/x.png"], "formation-env: error: --output:"),
        (["run", "--policy", "models/none"], "formation-env: error: --policy:"),
    ],
)
def test_mistakes_end_in_one_line_without_traceback(
    tmp_path: Path, argv: list[str], start: str
) -> None:
    (tmp_path / "afile").write_text("")
    process = _start(argv, tmp_path)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(start), err
    assert [p.name for p in tmp_path.iterdir()] == ["afile"]
