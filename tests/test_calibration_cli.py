"""`formation-env calibrate`: end to end on a small setting; bad input is one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from formation_env.cli import main
from formation_env.cli.calibration import report_path


def run(capsys, *argv):
    try:
        status = main(list(argv))
    except SystemExit as stop:  # argparse's own errors
        status = stop.code
    out, err = capsys.readouterr()
    return status, out, err


def test_report_path_sits_next_to_out():
    assert report_path(Path("a/S-calibrated.yaml")) == Path("a/S-calibrated-report.md")


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--noise", "loud"], "noise"),
        (["--seed", "-1"], "--seed"),
        (["--scenario", "no-such-preset"], "no-such-preset"),
        (["--scenario", "missing.yaml"], "missing.yaml"),
        (["--frames", "0"], "--frames"),
        (["--trials", "1"], "--trials"),
        (["--courses", "moon"], "moon"),
        (["--policy", "teleport"], "--policy"),
        (["--report", "r.txt"], "--report"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(capsys, tmp_path, monkeypatch, extra, fragment):
    monkeypatch.chdir(tmp_path)
    status, out, err = run(capsys, "calibrate", "--out", "out/c.yaml", "--trials", "0", *extra)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_unwritable_out_is_refused_before_any_work(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    status, _, err = run(capsys, "calibrate", "--out", str(blocker / "c.yaml"), "--trials", "0")
    assert status == 2 and "--out" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_out_needs_a_scenario_suffix(capsys, tmp_path):
    status, _, err = run(capsys, "calibrate", "--out", str(tmp_path / "c.txt"))
    assert status == 2 and "--out" in err
    assert list(tmp_path.iterdir()) == []


def test_out_is_required(capsys):
    status, _, err = run(capsys, "calibrate")
    assert status == 2 and "--out" in err
