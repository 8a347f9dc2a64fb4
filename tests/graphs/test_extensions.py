"""The scenario-format extensions (markers, reverse, can_lead, lead_cost) against brute force.

The oracle of the multi-graph is the multi-graph of the same scenario without
the extensions, filtered and re-weighted by the rules of the format; the oracle
of leader selection is the enumeration of every legal control graph.
"""

from __future__ import annotations

import dataclasses
from decimal import Decimal
from fractions import Fraction

import pytest
from brute import all_graphs, brute_labels
from hypothesis import HealthCheck, given, settings
from strategies import scenarios

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs import (
    control_graph,
    evaluate_control_graph,
    monitoring_multigraph,
    select_leader,
)
from formation_env.graphs.export import control_graph_to_json
from formation_env.graphs.switching import ImpossibleMonitoringTable, reassign_targets
from formation_env.scenario import AttributeWeights, Scenario
from formation_env.scenario_io import scenario_from_text

PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def plain(sc: Scenario) -> Scenario:
    """``sc`` without any extension: no markers or marker costs, every type reverses and leads."""
    types = {
        name: dataclasses.replace(
            t,
            sensors=tuple(dataclasses.replace(s, marker_costs={}) for s in t.sensors),
            reverse=True,
            can_lead=True,
            lead_cost=Decimal(0),
        )
        for name, t in sc.robot_types.items()
    }
    robots = tuple(dataclasses.replace(r, marker=None) for r in sc.robots)
    weights = dataclasses.replace(sc.attribute_weights, marker=Decimal(1))
    return sc.with_changes(robot_types=types, formation=robots, attribute_weights=weights)


def edge_tuples(sc: Scenario) -> list[tuple[int, int, int, Fraction]]:
    mg = monitoring_multigraph(sc)
    return [
        (int(s), int(t), int(k), mg.edge_weight(e))
        for e, (s, t, k) in enumerate(
            zip(mg.source.tolist(), mg.target.tolist(), mg.sensor.tolist(), strict=True)
        )
    ]


def expected_edges(sc: Scenario) -> list[tuple[int, int, int, Fraction]]:
    """The format's rules applied to the plain scenario's edges."""
    result = []
    for i, j, k, w in edge_tuples(plain(sc)):
        robot_type = sc.robot_type(i)
        if not robot_type.reverse and sc.robots[j].position[0] < sc.robots[i].position[0]:
            continue
        marker = sc.robots[j].marker
        cost = robot_type.sensors[k].marker_costs.get(marker, Decimal(0)) if marker else Decimal(0)
        if cost.is_infinite():
            continue
        result.append((i, j, k, w + Fraction(sc.attribute_weights.marker) * Fraction(cost)))
    return result


def lead(sc: Scenario, robot: int) -> Fraction:
    return Fraction(sc.robot_type(robot).lead_cost)


@PROPERTY
@given(scenarios(max_robots=6, extensions=True))
def test_multigraph_extensions_against_the_rules(sc):
    assert edge_tuples(sc) == expected_edges(sc)


@PROPERTY
@given(scenarios(max_robots=6, extensions=True))
def test_leader_selection_with_extensions_against_brute_force(sc):
    mg = monitoring_multigraph(sc)
    keys = {}
    for leader in range(mg.num_robots):
        if not sc.robot_type(leader).can_lead:
            with pytest.raises(ScenarioError, match=r"^leader: .*can_lead: false"):
                control_graph(mg, leader)
            continue
        lab = brute_labels(mg, leader)
        if lab is not None:
            keys[leader] = (sum(c for c, _ in lab), sum(h for _, h in lab))
    if not keys:
        with pytest.raises(NoLegalControlGraphError):
            select_leader(mg)
        return
    best = min(keys, key=lambda c: (keys[c][0] + lead(sc, c), keys[c][1], c))
    selection = select_leader(mg)
    assert selection.leader == best
    assert selection.costs == {c: (sc_ + lead(sc, c), sh) for c, (sc_, sh) in keys.items()}
    graph = control_graph(mg)
    assert graph.leader == best
    assert graph.total_cost == keys[best][0] == selection.control_graph.total_cost
    assert control_graph_to_json(graph)["total_cost"] == pytest.approx(float(keys[best][0]))


@PROPERTY
@given(scenarios(max_robots=5, extensions=True))
def test_social_selection_with_extensions_against_brute_force(sc):
    mg = monitoring_multigraph(sc)
    cheapest = {}
    for leader in range(mg.num_robots):
        if not sc.robot_type(leader).can_lead:
            with pytest.raises(ScenarioError, match=r"^leader: "):
                control_graph(mg, leader, "social")
            continue
        graphs = all_graphs(mg, leader)
        if graphs:
            cheapest[leader] = min(g.edge_weight_sum for g in graphs)
            assert control_graph(mg, leader, "social").total_cost == cheapest[leader]
    if not cheapest:
        with pytest.raises(NoLegalControlGraphError):
            control_graph(mg, None, "social")
        return
    best = min(cheapest, key=lambda c: (cheapest[c] + lead(sc, c), c))
    social = control_graph(mg, None, "social")
    assert (social.leader, social.total_cost) == (best, cheapest[best])
    assert social.legal


# --- hand-made cases ---------------------------------------------------------------------------

ROUND_EYE = """
      - name: eye
        distance: [{range: "[0, 2000]", cost: 0.1}]
        field_of_view: [{range: "[0, 0]", cost: 0}]
        pan: [{range: "[-180, 180]", cost: 0}]
"""


def text(types: str, robots: str, extra: str = "") -> str:
    return f"name: ext\n{extra}robot_types:\n{types}robots:\n{robots}"


def test_a_robot_that_cannot_reverse_keeps_targets_at_exactly_90_degrees():
    types = f"  cam:\n    reverse: false\n    sensors:{ROUND_EYE}"
    robots = (
        "  - {name: a, type: cam, position: [0.1, 0]}\n"
        "  - {name: left, type: cam, position: [0.1, 500]}\n"
        "  - {name: right, type: cam, position: [0.1, -500]}\n"
        "  - {name: behind, type: cam, position: [0.09999, 800]}\n"
        "  - {name: ahead, type: cam, position: [0.10001, -800]}\n"
    )
    mg = monitoring_multigraph(scenario_from_text(text(types, robots)))
    targets = {e.target for e in mg.edges() if e.source == "a"}
    assert targets == {"left", "right", "ahead"}
    # The same robots reversing see everyone.
    sc = scenario_from_text(text(types.replace("reverse: false", "reverse: true"), robots))
    assert {e.target for e in monitoring_multigraph(sc).edges() if e.source == "a"} == {
        "left",
        "right",
        "ahead",
        "behind",
    }


def test_marker_costs_add_times_the_marker_weight_and_inf_removes():
    eye = ROUND_EYE + "        marker_costs: {red: 0.3, blue: inf}\n"
    types = f"  cam:\n    sensors:{eye}"
    robots = (
        "  - {name: a, type: cam, position: [0, 0]}\n"
        "  - {name: r, type: cam, position: [500, 0], marker: red}\n"
        "  - {name: b, type: cam, position: [0, 500], marker: blue}\n"
        "  - {name: g, type: cam, position: [0, -500], marker: green}\n"
        "  - {name: n, type: cam, position: [-500, 0]}\n"
    )
    weights = "attribute_weights: {marker: 2}\n"
    mg = monitoring_multigraph(scenario_from_text(text(types, robots, weights)))
    out_of_a = {e.target: e.weight for e in mg.edges() if e.source == "a"}
    assert out_of_a == {"r": Fraction(7, 10), "g": Fraction(1, 10), "n": Fraction(1, 10)}
    assert "b" not in {e.target for e in mg.edges()}


TWINS = (
    "  - {name: p, type: TYPE_P, position: [0, 0]}\n"
    "  - {name: q, type: TYPE_Q, position: [500, 0]}\n"
)


def twins(lead_p: str = "0", lead_q: str = "0", can_lead_p: bool = True, extra: str = "") -> str:
    """Two robots that see each other at the same cost: leader p by id unless told otherwise."""
    types = (
        f"  tp:\n    lead_cost: {lead_p}\n    can_lead: {str(can_lead_p).lower()}\n"
        f"    sensors:{ROUND_EYE}"
        f"  tq:\n    lead_cost: {lead_q}\n    sensors:{ROUND_EYE}"
    )
    return text(types, TWINS.replace("TYPE_P", "tp").replace("TYPE_Q", "tq"), extra)


@pytest.mark.parametrize("objective", ["individual", "social"])
def test_lead_cost_changes_the_leader_but_not_the_total(objective):
    base = control_graph(monitoring_multigraph(scenario_from_text(twins())), None, objective)
    assert base.leader_name == "p"
    dear = control_graph(
        monitoring_multigraph(scenario_from_text(twins(lead_p="0.05"))), None, objective
    )
    assert dear.leader_name == "q"
    assert dear.total_cost == base.total_cost == Fraction(1, 10)
    assert control_graph_to_json(dear)["total_cost"] == 0.1
    # A lead cost smaller than a real difference does not outweigh it; equal ones tie by id.
    even = control_graph(
        monitoring_multigraph(scenario_from_text(twins("0.05", "0.05"))), None, objective
    )
    assert even.leader_name == "p"


def test_selection_costs_include_the_lead_cost():
    selection = select_leader(monitoring_multigraph(scenario_from_text(twins(lead_q="0.25"))))
    assert selection.costs == {0: (Fraction(1, 10), 1), 1: (Fraction(7, 20), 1)}
    assert selection.lead_costs == (Fraction(0), Fraction(1, 4))
    assert selection.control_graph.total_cost == Fraction(1, 10)


def test_a_robot_that_cannot_lead_is_skipped_and_refused():
    sc = scenario_from_text(twins(can_lead_p=False))
    mg = monitoring_multigraph(sc)
    assert select_leader(mg).candidates == (1,)
    assert control_graph(mg).leader_name == "q"
    assert control_graph(mg, None, "social").leader_name == "q"
    for objective in ("individual", "social"):
        with pytest.raises(ScenarioError, match=r"^leader: 'p' cannot lead"):
            control_graph(mg, "p", objective)
    with pytest.raises(ScenarioError, match=r"^leader: 'p' cannot lead"):
        scenario_from_text(twins(can_lead_p=False) + "leader: p\n")


def test_no_robot_that_may_lead_reaches_everyone():
    blind = "  tq:\n    sensors: []\n"
    types = f"  tp:\n    can_lead: false\n    sensors:{ROUND_EYE}" + blind
    sc = scenario_from_text(text(types, TWINS.replace("TYPE_P", "tp").replace("TYPE_Q", "tq")))
    mg = monitoring_multigraph(sc)  # only q can be led to (p sees q), and q may lead
    assert control_graph(mg).leader_name == "q"
    # Now only q can be led to, and q may not lead.
    types = f"  tp:\n    sensors:{ROUND_EYE}  tq:\n    can_lead: false\n    sensors: []\n"
    sc = scenario_from_text(text(types, TWINS.replace("TYPE_P", "tp").replace("TYPE_Q", "tq")))
    with pytest.raises(NoLegalControlGraphError, match="can_lead: false"):
        select_leader(monitoring_multigraph(sc))


def test_leader_reselection_after_failures_skips_robots_that_cannot_lead():
    robots = (
        "  - {name: a, type: boss, position: [0, 0]}\n"
        "  - {name: b, type: grunt, position: [500, 0]}\n"
        "  - {name: c, type: cam, position: [1000, 0]}\n"
    )
    types = (
        f"  boss:\n    sensors:{ROUND_EYE}  grunt:\n    can_lead: false\n    sensors:{ROUND_EYE}"
        f"  cam:\n    lead_cost: 0.5\n    sensors:{ROUND_EYE}"
    )
    sc = scenario_from_text(text(types, robots))
    mg = monitoring_multigraph(sc)
    graph = control_graph(mg)
    assert graph.leader_name == "a"  # c's lead cost outweighs nothing here: a is cheapest
    # b loses its edge into a (b hides a from c): a new leader is needed; b may not lead.
    ids = {name: i for i, name in enumerate(sc.names)}
    entries = {(ids["b"], ids["a"], 0): Fraction(1)}
    new = reassign_targets(mg, graph, ["b"], ImpossibleMonitoringTable(entries))
    assert new.leader_name == "c" and new.legal


def test_extensions_default_to_the_plain_meaning():
    sc = scenario_from_text(twins())
    assert sc.attribute_weights == AttributeWeights()
    assert all(t.reverse and t.can_lead and t.lead_cost == 0 for t in sc.robot_types.values())
    assert all(r.marker is None for r in sc.robots)
    assert all(not s.marker_costs for t in sc.robot_types.values() for s in t.sensors)


def test_a_given_graph_led_by_a_robot_that_cannot_lead_is_not_legal():
    mg = monitoring_multigraph(scenario_from_text(twins(can_lead_p=False)))
    given = evaluate_control_graph(mg, {"q": ("p", "eye")}, "p")
    assert not given.legal
    assert given.problems == ("the leader p may not lead (tp has can_lead: false)",)
    assert evaluate_control_graph(mg, {"p": ("q", "eye")}, "q").legal
