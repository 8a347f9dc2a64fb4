"""`formation-env calibrate`: end to end on a small setting; bad input is one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from formation_env.cli import main
from formation_env.cli.calibration import report_path
from formation_env.graphs.control import control_graph
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.scenario_io import load_scenario


def run(capsys, *argv):
    try:
        status = main(list(argv))
    except SystemExit as stop:  # argparse's own errors
        status = stop.code
    out, err = capsys.readouterr()
    return status, out, err


SMALL = [
    "--frames", "20", "--points", "1", "--trials", "2", "--courses", "straight-6m",
    "--max-cycles", "60", "--no-progress",
]  # fmt: skip


def test_calibrate_writes_a_scenario_that_loads_and_a_report(capsys, tmp_path):
    out = tmp_path / "deep" / "diamond-calibrated.yaml"
    status, stdout, err = run(
        capsys, "calibrate", "--scenario", "aibo-diamond", "--noise", "blob-bursts",
        "--out", str(out), *SMALL,
    )  # fmt: skip
    assert status == 0, err
    calibrated = load_scenario(out)
    graph = control_graph(monitoring_multigraph(calibrated))
    assert graph.legal and calibrated.attribute_weights.distance == 1
    assert all(r.marker for r in calibrated.robots)
    report = out.with_name("diamond-calibrated-report.md")
    text = report.read_text()
    assert "cost = -ln(p)" in text and "## Control graph, calibrated" in text
    assert text.count("| straight-6m |") == 3  # two verdict rows, one of diagnostics
    data = json.loads(report.with_suffix(".json").read_text())
    assert [r["metric"] for r in data["comparison"]["rows"]] == ["connected_pct", "big_losses"]
    assert {r["verdict"] for r in data["comparison"]["rows"]} <= {
        "better", "worse", "no detectable difference",
    }  # fmt: skip
    measured = data["measurements"][0]
    assert (measured["type"], measured["sensor"], measured["frames"]) == ("aibo", "head", 20)
    assert len(measured["rates"]) == len(measured["colours"]) == 4
    assert "straight-6m: connected_pct" in stdout
    assert sorted(p.name for p in out.parent.iterdir()) == [
        "diamond-calibrated-report.json", "diamond-calibrated-report.md",
        "diamond-calibrated.yaml",
    ]  # fmt: skip


def test_report_option_and_json_out(capsys, tmp_path):
    out, report = tmp_path / "c.json", tmp_path / "notes" / "r.md"
    status, _, err = run(
        capsys, "calibrate", "--out", str(out), "--report", str(report), *SMALL[:4],
        "--trials", "0",
    )  # fmt: skip
    assert status == 0, err
    assert json.loads(out.read_text())["name"] == "aibo-diamond"
    assert "Do calibrated costs" not in report.read_text()
    assert report.with_suffix(".json").exists()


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


def test_ctrl_c_during_the_episodes_writes_nothing(capsys, tmp_path, monkeypatch):
    import formation_env.calibration as calibration

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(calibration, "compare_scenarios", interrupted)
    status, _, err = run(capsys, "calibrate", "--out", str(tmp_path / "c.yaml"), *SMALL)
    assert status == 130 and err.strip().endswith("interrupted")
    assert list(tmp_path.iterdir()) == []
