"""Scenario files: loading, saving, and errors that name the field."""

from __future__ import annotations

import copy
import json
from decimal import Decimal

import pytest
import yaml

from formation_env.errors import ScenarioError
from formation_env.intervals import Interval
from formation_env.presets import preset
from formation_env.scenario_io import (
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_from_text,
    scenario_to_dict,
    scenario_to_yaml,
)


@pytest.fixture
def diamond_dict():
    return scenario_to_dict(preset("aibo-diamond"))


def test_the_format_pages_example_loads(pytestconfig):
    path = pytestconfig.rootpath / "docs" / "scenario-format.md"
    text = path.read_text().split("```yaml")[1].split("\n", 1)[1].split("```")[0]
    scenario = scenario_from_text(text)
    assert scenario.leader == "Gavri"
    assert (
        scenario_to_dict(scenario)["robots"] == scenario_to_dict(preset("aibo-diamond"))["robots"]
    )


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_save_and_load_round_trip(tmp_path, suffix):
    scenario = preset("stairs-9-mixed")
    path = tmp_path / f"s{suffix}"
    save_scenario(scenario, path)
    assert scenario_to_dict(load_scenario(path)) == scenario_to_dict(scenario)
    if suffix == ".json":
        json.loads(path.read_text())
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_decimals_survive_round_trips():
    data = scenario_to_dict(preset("aibo-diamond"))
    data["robot_types"]["aibo"]["sensors"][0]["distance"][0]["cost"] = "0.1000000000000000055511"
    scenario = scenario_from_dict(data)
    cost = scenario.robot_types["aibo"].sensors[0].distance.entries[0].cost
    assert cost == Decimal("0.1000000000000000055511")
    assert scenario_from_dict(scenario_to_dict(scenario)) == scenario


@pytest.mark.parametrize(
    ("mutate", "field", "fragment"),
    [
        (lambda d: d["robots"][2].update(position=[1, float("nan")]), "robots[2].position", "nan"),
        (lambda d: d["robots"][2].update(position=[1]), "robots[2].position", "[1]"),
        (lambda d: d["robots"][1].update(type="nosuch"), "robots[1].type", "'nosuch'"),
        (
            lambda d: d["robots"][3].update(position=[651.04, -236.96]),
            "robots[3].position",
            "Gavri",
        ),
        (lambda d: d["robots"][3].update(name="Gavri"), "robots[3].name", "Gavri"),
        (lambda d: d["robots"][0].update(colour="red"), "robots[0].colour", "unknown key"),
        (lambda d: d.update(leader="Nobody"), "leader", "Nobody"),
        (lambda d: d.update(length_unit="inch"), "length_unit", "inch"),
        (lambda d: d.update(objective="greedy"), "objective", "greedy"),
        (lambda d: d.update(extra=1), "extra", "unknown key"),
        (lambda d: d.pop("robots"), "robots", "required"),
        (lambda d: d["attribute_weights"].update(pan=-1), "attribute_weights.pan", "-1"),
        (lambda d: d["robot_types"]["aibo"].update(radius=-5), "robot_types.aibo.radius", "-5"),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["pan"][1].update(range="[-40, 40"),
            "robot_types.aibo.sensors[0].pan[1].range",
            "[-40, 40",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["pan"][1].update(range="[40, -40]"),
            "robot_types.aibo.sensors[0].pan[1].range",
            "empty",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["field_of_view"][0].update(cost=-0.5),
            "robot_types.aibo.sensors[0].field_of_view[0].cost",
            "-0.5",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["distance"][0].update(cost="cheap"),
            "robot_types.aibo.sensors[0].distance[0].cost",
            "cheap",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["distance"][0].update(
                range="[-10, 5]"
            ),
            "robot_types.aibo.sensors[0].distance[0].range",
            "negative",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0]["pan"][0].update(range="[0, inf)"),
            "robot_types.aibo.sensors[0].pan[0].range",
            "finite",
        ),
        (
            lambda d: d["robot_types"]["aibo"]["sensors"][0].pop("pan"),
            "robot_types.aibo.sensors[0].pan",
            "required",
        ),
    ],
)
def test_bad_scenarios_name_the_field(diamond_dict, mutate, field, fragment):
    data = copy.deepcopy(diamond_dict)
    mutate(data)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")
    assert fragment in str(info.value)


def test_malformed_yaml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="line 1"):
        scenario_from_text("name: [unclosed")
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.yaml")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        scenario_from_text("- just\n- a list\n")


def test_save_writes_nothing_half_way(tmp_path, monkeypatch):
    path = tmp_path / "out.yaml"

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(yaml, "dump", boom)
    with pytest.raises(RuntimeError):
        save_scenario(preset("aibo-diamond"), path)
    assert not path.exists()


@pytest.mark.parametrize(
    ("text", "value", "inside"),
    [
        ("[0, 1]", 1, True),
        ("[0, 1)", 1, False),
        ("(0, 1]", 0, False),
        ("[-inf, 1]", 0, None),
        ("(5, 5]", 5, None),
    ],
)
def test_interval_parsing(text, value, inside):
    if inside is None:
        with pytest.raises(ScenarioError):
            Interval.parse(text, "range")
        return
    assert (value in Interval.parse(text, "range")) is inside
    assert str(Interval.parse(text, "range")) == text


def test_a_course_in_the_scenario_file_in_its_length_unit(tmp_path):
    import formation_env

    data = scenario_to_dict(preset("aibo-diamond"))
    data["course"] = {
        "name": "hall",
        "waypoints": [[3000, 0], [3000, 1500]],
        "speed": 100,
        "obstacles": [{"vertices": [[1500, 500], [2000, 500]], "thickness": 40}],
    }
    scenario = scenario_from_dict(data)
    course = scenario.course
    assert course is not None and course.waypoints == ((3.0, 0.0), (3.0, 1.5))
    assert course.speed == pytest.approx(0.1) and course.obstacles[0].thickness == pytest.approx(
        0.04
    )
    path = tmp_path / "with_course.yaml"
    save_scenario(scenario, path)
    assert load_scenario(path).course == course
    env = formation_env.parallel_env(scenario=str(path))
    assert env.options.course == course  # the scenario's course unless course= is given
    assert (
        formation_env.parallel_env(scenario=str(path), course="turns").options.course.name
        == "turns"
    )


@pytest.mark.parametrize(
    ("course", "field"),
    [
        ({"waypoints": []}, "course.waypoints"),
        ({"waypoints": [[1, 2, 3]]}, "course.waypoints[0]"),
        ({"waypoints": [[1, 0]], "speed": -1}, "course.speed"),
        ({"waypoints": [[1, 0]], "laps": 2}, "course.laps"),
        (
            {"waypoints": [[1, 0]], "obstacles": [{"vertices": [[0, 0]]}]},
            "course.obstacles[0].vertices",
        ),
    ],
)
def test_bad_courses_name_the_field(course, field):
    data = scenario_to_dict(preset("aibo-diamond"))
    data["course"] = course
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.field == field, str(info.value)


# --- the extensions of the thesis's future work ------------------------------------------------


def _aibo(d):
    return d["robot_types"]["aibo"]


def _eye(d):
    return _aibo(d)["sensors"][0]


@pytest.mark.parametrize(
    ("mutate", "field", "fragment"),
    [
        (lambda d: _eye(d).update(marker_costs={1: 0.3}), "aibo.sensors[0].marker_costs.1", "1"),
        (lambda d: _eye(d).update(marker_costs={"": 1}), "aibo.sensors[0].marker_costs.", "''"),
        (lambda d: _eye(d).update(marker_costs={"red": -1}), "marker_costs.red", "-1"),
        (lambda d: _eye(d).update(marker_costs={"red": "x"}), "marker_costs.red", "'x'"),
        (lambda d: _eye(d).update(marker_costs=["red"]), "sensors[0].marker_costs", "['red']"),
        (lambda d: d["robots"][2].update(marker=3), "robots[2].marker", "3"),
        (lambda d: d["robots"][2].update(marker=""), "robots[2].marker", "''"),
        (lambda d: _aibo(d).update(reverse="no"), "robot_types.aibo.reverse", "'no'"),
        (lambda d: _aibo(d).update(can_lead=0), "robot_types.aibo.can_lead", "0"),
        (lambda d: _aibo(d).update(lead_cost="cheap"), "robot_types.aibo.lead_cost", "cheap"),
        (lambda d: _aibo(d).update(lead_cost="inf"), "robot_types.aibo.lead_cost", "inf"),
        (lambda d: _aibo(d).update(can_lead=False), "leader", "can_lead: false"),
        (lambda d: d["attribute_weights"].update(marker=-1), "attribute_weights.marker", "-1"),
        (lambda d: d["attribute_weights"].update(colour=1), "attribute_weights.colour", "unknown"),
        (lambda d: _eye(d).update(markers={}), "aibo.sensors[0].markers", "unknown key"),
    ],
)
def test_bad_extensions_name_the_field(diamond_dict, mutate, field, fragment):
    data = copy.deepcopy(diamond_dict)
    mutate(data)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert info.value.field.endswith(field), info.value.field
    assert str(info.value).startswith(f"{info.value.field}: ")
    assert fragment in str(info.value)


def test_a_leader_that_cannot_lead_is_an_error(diamond_dict):
    data = copy.deepcopy(diamond_dict)
    data["robot_types"]["lazy"] = {**_aibo(data), "can_lead": False}
    data["robots"][3]["type"] = "lazy"
    name = data["robots"][3]["name"]
    data["leader"] = name
    with pytest.raises(ScenarioError, match=rf"^leader: '{name}' cannot lead"):
        scenario_from_dict(data)
    data.pop("leader")
    assert scenario_from_dict(data).robot_type(name).can_lead is False


def test_extensions_round_trip_and_are_written_only_when_set(diamond_dict):
    assert "marker" not in diamond_dict["attribute_weights"]
    assert set(_aibo(diamond_dict)) == {"radius", "sensors"}
    assert "marker_costs" not in _eye(diamond_dict)
    assert all("marker" not in r for r in diamond_dict["robots"])
    data = copy.deepcopy(diamond_dict)
    data["attribute_weights"]["marker"] = 0.5
    _aibo(data).update(reverse=False, can_lead=True, lead_cost="0.125")
    _eye(data)["marker_costs"] = {"red": 0.3, "blue": "inf"}
    data["robots"][0]["marker"] = "red"
    scenario = scenario_from_dict(data)
    assert scenario.attribute_weights.marker == Decimal("0.5")
    assert scenario.robot_types["aibo"].lead_cost == Decimal("0.125")
    assert scenario.robots[0].marker == "red"
    written = scenario_to_dict(scenario)
    assert "can_lead" not in _aibo(written)  # the default is not written
    assert _aibo(written)["reverse"] is False
    assert _eye(written)["marker_costs"] == {"red": 0.3, "blue": "inf"}
    assert scenario_from_dict(written) == scenario
    assert scenario_from_text(scenario_to_yaml(scenario)) == scenario
    assert scenario_from_text(json.dumps(written)) == scenario


def test_a_negative_lead_cost_is_an_exact_decimal_like_any_other(diamond_dict):
    data = copy.deepcopy(diamond_dict)
    _aibo(data).update(lead_cost=-0.5)
    scenario = scenario_from_dict(data)
    assert scenario.robot_types["aibo"].lead_cost == Decimal("-0.5")
    assert scenario_from_dict(scenario_to_dict(scenario)) == scenario
