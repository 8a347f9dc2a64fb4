"""Allocation of robots to places against brute force over every permutation."""

from __future__ import annotations

import dataclasses
import json
from decimal import Decimal
from fractions import Fraction

import pytest
from brute import brute_allocation
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import MARKERS, marker_costs, sensors

import formation_env as fe
from formation_env.cli import main
from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.allocation import allocate, allocate_by_permutations
from formation_env.graphs.allocation_tables import AllocationTables
from formation_env.presets import preset
from formation_env.scenario import CostEntry, Formation, Robot, RobotType, Scenario, Sensor

PROPERTY = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def teams(draw: st.DrawFn) -> tuple[Scenario, str | None]:
    """2-5 robots of 1-3 types on a coarse grid (many collinear triples), maybe a leader."""
    n = draw(st.integers(2, 5))
    cells = draw(
        st.lists(
            st.tuples(st.integers(-3, 3), st.integers(-3, 3)), min_size=n, max_size=n, unique=True
        )
    )
    type_count = draw(st.integers(1, 3))
    types = {}
    for t in range(type_count):
        kinds = tuple(draw(sensors(f"s{j}")) for j in range(draw(st.integers(1, 2))))
        if draw(st.booleans()):  # the format's extensions, on some types
            kinds = tuple(dataclasses.replace(k, marker_costs=marker_costs(draw)) for k in kinds)
            extra = {
                "reverse": draw(st.booleans()),
                "can_lead": draw(st.booleans()),
                "lead_cost": Decimal(draw(st.sampled_from(["0", "0.25", "1", "-0.5"]))),
            }
        else:
            extra = {}
        types[f"t{t}"] = RobotType(
            kinds,
            radius=draw(st.sampled_from([0, 20, 60, 150])),
            **extra,  # type: ignore[arg-type]
        )
    kinds_of = [f"t{draw(st.integers(0, type_count - 1))}" for _ in cells]
    if not any(types[t].can_lead for t in kinds_of):
        types[kinds_of[0]] = dataclasses.replace(types[kinds_of[0]], can_lead=True)
    robots = tuple(
        Robot(f"r{i}", kinds_of[i], (x * 100, y * 100), draw(st.sampled_from([None, *MARKERS])))
        for i, (x, y) in enumerate(cells)
    )
    able = [r.name for r in robots if types[r.type].can_lead]
    leader = draw(st.one_of(st.none(), st.sampled_from(able)))
    return Scenario("random", types, Formation(robots)), leader


def _check(result: fe.graphs.allocation.Allocation, expected, scenario: Scenario) -> None:
    (objective, places) = expected
    assert list(result.places.values()) == places
    lead_cost = Fraction(scenario.robot_type(result.leader).lead_cost)
    assert (result.total_cost + lead_cost, result.total_hops) == objective
    graph = result.control_graph
    assert graph.legal and graph.path_cost_sum == result.total_cost
    assert [r.position for r in result.scenario.robots] == [
        scenario.robots[p].position for p in places
    ]
    assert result.scenario.names == scenario.names


@PROPERTY
@given(teams(), st.booleans())
def test_exact_allocation_is_the_brute_force_one(team, in_file):
    scenario, leader = team
    if in_file:
        scenario, leader = scenario.with_changes(leader=leader), None
    expected = brute_allocation(scenario, leader or scenario.leader)
    if expected is None:
        with pytest.raises(NoLegalControlGraphError) as error:
            allocate(scenario, leader=leader)
        assert error.value.field == "robots"
        return
    result = allocate(scenario, leader=leader)
    assert result.exact
    _check(result, expected, scenario)
    if leader or scenario.leader:
        assert result.leader == (leader or scenario.leader)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(teams())
def test_the_permutation_loop_is_the_brute_force_one(team):
    scenario, leader = team
    expected = brute_allocation(scenario, leader)
    if expected is None:
        with pytest.raises(NoLegalControlGraphError):
            allocate_by_permutations(scenario, leader=leader)
    else:
        _check(allocate_by_permutations(scenario, leader=leader), expected, scenario)


@PROPERTY
@given(teams())
def test_local_search_finds_a_legal_allocation_no_better_than_the_best(team):
    scenario, leader = team
    expected = brute_allocation(scenario, leader)
    try:
        result = allocate(scenario, leader=leader, exact=False)
    except NoLegalControlGraphError:
        return
    assert not result.exact and result.control_graph.legal
    assert sorted(result.places.values()) == list(range(len(scenario.robots)))
    lead_cost = Fraction(scenario.robot_type(result.leader).lead_cost)
    assert expected is not None
    assert (result.total_cost + lead_cost, result.total_hops) >= expected[0]


def test_interchangeable_robots_take_increasing_places():
    scenario = preset("stairs-9-mixed")
    result = allocate(scenario)
    places = result.places
    for kind in {r.type for r in scenario.robots}:
        mates = [places[r.name] for r in scenario.robots if r.type == kind]
        assert mates == sorted(mates)
    assert (
        result.exact
        and result.total_cost <= fe.control_graph(fe.monitoring_multigraph(scenario)).total_cost
    )


def test_a_given_leader_is_a_class_of_its_own():
    tables = AllocationTables.of(preset("aibo-diamond"), 2)
    assert tables.robot_class.tolist() == [0, 0, 1, 0]
    assert tables.can_lead.tolist() == [False, True]
    result = allocate(preset("aibo-diamond"), leader="Poli")
    assert result.leader == "Poli" and result.places["Poli"] == 0


def _sensor(distance: str, cost: str) -> Sensor:
    return Sensor(
        "eye",
        [CostEntry(distance, cost)],  # type: ignore[list-item]
        [CostEntry("[-180, 180]", "0")],  # type: ignore[list-item]
        [CostEntry("[0, 0]", "0")],  # type: ignore[list-item]
    )


def _pair_team(cost: str = "1") -> Scenario:
    """Three robots on a line; a sees up to 150 mm, b and c (interchangeable) up to 1000 mm."""
    types = {
        "near": RobotType((_sensor("[0, 150]", cost),)),
        "far": RobotType((_sensor("[0, 1000]", cost),)),
    }
    robots = (
        Robot("a", "near", (0, 0)),
        Robot("b", "far", (100, 0)),
        Robot("c", "far", (600, 0)),
    )
    return Scenario("pair", types, Formation(robots))


def test_huge_weights_fall_back_to_the_permutation_loop():
    scenario = _pair_team("100000000000000000")
    assert not AllocationTables.of(scenario, None).fits
    result = allocate(scenario)
    expected = allocate_by_permutations(scenario)
    assert dict(result.places) == dict(expected.places)
    assert result.total_cost == expected.total_cost == 2 * 10**17


def test_no_legal_allocation_names_the_robots():
    scenario = _pair_team().with_changes(
        formation=Formation(
            (Robot("a", "near", (0, 0)), Robot("b", "far", (5000, 0)), Robot("c", "far", (9000, 0)))
        )
    )
    with pytest.raises(NoLegalControlGraphError) as error:
        allocate(scenario)
    assert error.value.field == "robots" and error.value.unreachable
    assert str(error.value).startswith("robots: no allocation of the robots to the places")
    with pytest.raises(ScenarioError, match=r"^leader: no robot is called 'z'"):
        allocate(scenario, leader="z")


def test_larger_teams_use_the_local_search():
    result = allocate(preset("grid-16-type4").with_changes(name="grid"))
    assert not result.exact and result.control_graph.legal
    assert fe.allocate is allocate


def test_cli_allocate_json_and_table(capsys):
    assert main(["allocate", "aibo-diamond", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == ["places", "leader", "total_cost", "total_hops", "exact", "control_graph"]
    assert data["places"] == {"Gavri": 0, "Ubu": 1, "Poli": 2, "Shayke": 3}
    assert (data["leader"], data["total_cost"], data["total_hops"], data["exact"]) == (
        "Gavri",
        3.3,
        3,
        True,
    )
    assert sum(e["path_cost"] for e in data["control_graph"]) == pytest.approx(3.3)
    assert main(["allocate", "aibo-diamond", "--leader", "Poli"]) == 0
    out = capsys.readouterr().out
    assert "leader Poli (given)" in out and "Poli" in out.splitlines()[3]


def test_cli_allocate_without_a_legal_allocation_exits_2(capsys, tmp_path):
    path = tmp_path / "far.yaml"
    scenario = _pair_team().with_changes(
        formation=Formation(
            (Robot("a", "near", (0, 0)), Robot("b", "far", (5000, 0)), Robot("c", "far", (9000, 0)))
        )
    )
    fe.save_scenario(scenario, path)
    assert main(["allocate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("formation-env: error: robots: no allocation") and err.count("\n") == 1
