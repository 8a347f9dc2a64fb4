"""The command line: output per the format document, exit status 2 on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction

import pytest

from formation_env.cli import main
from formation_env.graphs.export import format_exact
from formation_env.presets import preset
from formation_env.scenario_io import save_scenario, scenario_to_dict


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_graph_json_matches_the_format_document(capsys):
    status, out, err = run(capsys, "graph", "aibo-diamond", "--json")
    assert status == 0 and err == ""
    data = json.loads(out)
    assert set(data) == {"leader", "objective", "total_cost", "control_graph", "multigraph"}
    assert (data["leader"], data["objective"], data["total_cost"]) == ("Gavri", "individual", 3.3)
    shayke = next(e for e in data["control_graph"] if e["follower"] == "Shayke")
    assert {k: shayke[k] for k in ("target", "sensor", "weight", "path_cost", "hops")} == {
        "target": "Gavri",
        "sensor": "head",
        "weight": 1.1,
        "path_cost": 1.1,
        "hops": 1,
    }
    assert shayke["separation"] == pytest.approx(692.82, abs=0.01)
    assert shayke["bearing"] == pytest.approx(-20.0, abs=0.01)
    assert {"source": "Shayke", "target": "Gavri", "sensor": "head", "weight": 1.1} in data[
        "multigraph"
    ]
    assert sum(e["path_cost"] for e in data["control_graph"]) == pytest.approx(data["total_cost"])


def test_graph_social_total_is_the_sum_of_weights(capsys):
    status, out, _ = run(capsys, "graph", "square-8-type1", "--json", "--objective", "social")
    data = json.loads(out)
    assert status == 0 and data["objective"] == "social"
    assert data["total_cost"] == pytest.approx(sum(e["weight"] for e in data["control_graph"]))
    assert len(data["control_graph"]) == 7


def test_graph_with_a_given_leader_and_a_file(capsys, tmp_path):
    path = tmp_path / "diamond.yaml"
    save_scenario(preset("aibo-diamond"), path)
    status, out, _ = run(capsys, "graph", str(path), "--leader", "Gavri", "--json")
    assert status == 0 and json.loads(out)["leader"] == "Gavri"


def test_graph_table(capsys):
    status, out, _ = run(capsys, "graph", "aibo-diamond")
    assert status == 0
    assert "leader Gavri (selected)" in out and "total cost 3.3" in out
    assert "Shayke  Gavri   head    1.1" in out


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["graph", "no-such-preset"], "preset: unknown preset 'no-such-preset'"),
        (["graph", "missing.yaml"], "scenario: no such scenario file"),
        (["graph", "aibo-diamond", "--leader", "Nobody"], "leader: no robot is called 'Nobody'"),
        (
            ["graph", "aibo-diamond", "--leader", "Shayke"],
            "leader: no legal control graph with leader Shayke",
        ),
        (["graph", "aibo-diamond", "--objective", "greedy"], "invalid choice"),
        (["show", "nope"], "preset: unknown preset"),
        (["draw", "aibo-diamond", "-o", "graph.txt"], "--output"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, fragment):
    try:
        status = main(argv)
    except SystemExit as exit_:  # argparse's own errors
        status = exit_.code
    _, err = capsys.readouterr()
    assert status == 2
    assert err.count("\n") == 1 and fragment in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["robots"][1].update(type="nosuch"), "robots[1].type"),
        (lambda d: d["robots"][2].update(position=[0, ".nan"]), "robots[2].position"),
        (
            lambda d: d["robots"][3].update(position=d["robots"][0]["position"]),
            "robots[3].position",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["pan"][0].update(range="(1, 2"),
            "pan[0].range",
        ),
    ],
)
def test_bad_files_exit_2_naming_the_field(tmp_path, mutate, field):
    import yaml

    data = scenario_to_dict(preset("aibo-diamond"))
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data).replace("'.nan'", ".nan"))
    result = subprocess.run(
        [sys.executable, "-m", "formation_env.cli", "graph", str(path), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr.count("\n") == 1 and field in result.stderr, result.stderr


def test_no_legal_leader_names_the_robots(tmp_path, capsys):
    data = scenario_to_dict(preset("aibo-diamond"))
    data["robots"][3]["position"] = [-5000, 0]  # Shayke far out of range
    path = tmp_path / "far.yaml"
    import yaml

    path.write_text(yaml.safe_dump(data))
    status, _, err = run(capsys, "graph", str(path))
    assert status == 2 and "Shayke" in err and err.startswith("formation-env: error: --leader:")


def test_presets_show_and_draw(capsys, tmp_path):
    status, out, _ = run(capsys, "presets")
    assert status == 0 and "aibo-diamond" in out and "stairs-9-mixed" in out
    status, out, _ = run(capsys, "show", "aibo-diamond")
    assert status == 0 and "Gavri" in out and "length_unit: mm" in out
    target = tmp_path / "graph.png"
    status, out, _ = run(capsys, "draw", "aibo-diamond", "-o", str(target))
    assert status == 0 and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_show_output_loads_back(capsys, tmp_path):
    _, out, _ = run(capsys, "show", "stairs-9-mixed")
    path = tmp_path / "s.yaml"
    path.write_text(out)
    status, graph_out, _ = run(capsys, "graph", str(path), "--json")
    _, preset_out, _ = run(capsys, "graph", "stairs-9-mixed", "--json")
    assert status == 0 and json.loads(graph_out) == json.loads(preset_out)


def test_demo_writes_graphs(capsys, tmp_path):
    status, out, _ = run(capsys, "demo", "--out", str(tmp_path), "--no-draw")
    assert status == 0 and str(tmp_path / "graphs") in out
    data = json.loads((tmp_path / "graphs" / "aibo-diamond.json").read_text())
    assert data["individual"]["leader"] == "Gavri"
    assert "| aibo-diamond | 4 |" in (tmp_path / "graphs" / "index.md").read_text()


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (Fraction(11, 10), "1.1"),
        (Fraction(3), "3"),
        (Fraction(1, 3), "1/3"),
        (Fraction(-1, 8), "-0.125"),
        (Fraction(1, 100), "0.01"),
    ],
)
def test_format_exact(value, text):
    assert format_exact(value) == text


@pytest.mark.parametrize(
    ("suffix", "magic"), [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")]
)
def test_draw_writes_the_format_its_suffix_names(capsys, tmp_path, suffix, magic):
    target = tmp_path / f"graph{suffix}"
    status, _, _ = run(capsys, "draw", "aibo-diamond", "-o", str(target))
    assert status == 0 and target.read_bytes()[: len(magic)] == magic
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def test_draw_refuses_other_suffixes_leaving_nothing(capsys, tmp_path):
    status, _, err = run(capsys, "draw", "aibo-diamond", "-o", str(tmp_path / "graph.jpg"))
    assert status == 2 and err.startswith("formation-env: error: --output:")
    assert not list(tmp_path.iterdir())


EYE = """    sensors:
      - name: eye
        distance: [{range: "[0, 2000]", cost: 0.1}]
        field_of_view: [{range: "[0, 0]", cost: 0}]
        pan: [{range: "[-180, 180]", cost: 0}]
"""
EXTENDED = f"""
name: ext
attribute_weights: {{marker: 2}}
robot_types:
  free:
{EYE}  cam:
    lead_cost: LEAD
{EYE}        marker_costs: {{red: 0.3, blue: inf}}
  slow:
    reverse: false
    can_lead: false
{EYE}robots:
  - {{name: a, type: free, position: [1000, 0], marker: red}}
  - {{name: b, type: free, position: [1000, 600], marker: blue}}
  - {{name: c, type: slow, position: [0, 0]}}
  - {{name: d, type: cam, position: [0, 600]}}
"""


def test_graph_on_a_file_with_the_extensions(capsys, tmp_path):
    """Markers, reverse, can_lead and lead_cost: same JSON shape, totals without the lead cost."""
    path = tmp_path / "ext.yaml"
    path.write_text(EXTENDED.replace("LEAD", "0"))
    status, out, _ = run(capsys, "graph", str(path), "--json")
    assert status == 0
    cheap = json.loads(out)
    _, plain, _ = run(capsys, "graph", "aibo-diamond", "--json")
    assert set(cheap) == set(json.loads(plain))
    edges = {(e["source"], e["target"]): e["weight"] for e in cheap["multigraph"]}
    assert ("d", "b") not in edges  # b is blue: inf for d's eye
    assert edges[("d", "a")] == pytest.approx(0.7)  # 0.1 + 2 * 0.3
    assert ("c", "d") in edges  # c cannot reverse, but d is exactly at 90 degrees
    assert cheap["leader"] == "d" and cheap["total_cost"] == pytest.approx(0.3)
    path.write_text(EXTENDED.replace("LEAD", "0.45"))
    status, out, _ = run(capsys, "graph", str(path), "--json")
    dear = json.loads(out)
    assert status == 0 and dear["leader"] == "a"  # d's lead cost outweighs its 0.2 advantage
    total = sum(Fraction(str(e["path_cost"])) for e in dear["control_graph"])
    assert Fraction(str(dear["total_cost"])) == total
    status, out, _ = run(capsys, "graph", str(path))
    assert status == 0 and f"leader {dear['leader']} (selected)" in out
    assert f"total cost {format_exact(total)}" in out
