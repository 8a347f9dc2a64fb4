"""Affected set, target reassignment and the impossible-monitoring table (Chapter 4)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import scenarios

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs import (
    ImpossibleMonitoringTable,
    additive_update,
    affected_set,
    control_graph,
    monitoring_multigraph,
    reassign_targets,
    select_leader,
)
from formation_env.graphs.control import evaluate_control_graph
from formation_env.presets import preset
from formation_env.scenario_io import scenario_from_dict


def _same(a, b):
    return (a.leader, a.target, a.sensor, a.path_cost, a.hops) == (
        b.leader,
        b.target,
        b.sensor,
        b.path_cost,
        b.hops,
    )


def test_affected_set_follows_edges_backwards():
    mg = monitoring_multigraph(preset("aibo-diamond"))
    chain = evaluate_control_graph(
        mg, {"Shayke": ("Ubu", 0), "Ubu": ("Poli", 0), "Poli": ("Gavri", 0)}, "Gavri"
    )
    ids = {name: i for i, name in enumerate(mg.names)}
    assert affected_set(chain, ["Poli"]) == {ids["Poli"], ids["Ubu"], ids["Shayke"]}
    assert affected_set(chain, ["Ubu"]) == {ids["Ubu"], ids["Shayke"]}
    assert affected_set(chain, ["Shayke"]) == {ids["Shayke"]}
    assert affected_set(chain, []) == frozenset()
    assert chain.followers_of(ids["Ubu"]) == [ids["Shayke"]]
    assert chain.followers_of(ids["Shayke"]) == []


def test_affected_set_names_the_argument_of_an_unknown_robot():
    chain = control_graph(monitoring_multigraph(preset("aibo-diamond")))
    for robot in ("Nobody", 9):
        with pytest.raises(ScenarioError) as info:
            affected_set(chain, [robot])
        assert info.value.field == "robots"


def test_table_keeps_its_own_frozen_copy_of_the_entries():
    given = {(0, 1, 0): Fraction(1, 4)}
    table = ImpossibleMonitoringTable(given)
    given[(0, 1, 0)] = Fraction(1, 2)
    given[(2, 1, 0)] = Fraction(1)
    assert dict(table.entries) == {(0, 1, 0): Fraction(1, 4)}
    assert table.entry(0, 1, 0) == Fraction(1, 4) and table.entry(2, 1, 0) == 0
    with pytest.raises(TypeError):
        table.entries[(0, 1, 0)] = Fraction(1)  # type: ignore[index]


def test_reassignment_keeps_the_edges_of_unaffected_robots_even_when_not_optimal():
    """Algorithm 9 re-chooses only the affected robots: a given (non-optimal) edge of a
    robot the loss does not reach stays, and the result is an individual-objective graph."""
    mg = monitoring_multigraph(preset("aibo-diamond"))
    ids = {name: i for i, name in enumerate(mg.names)}
    # Shayke follows Ubu (optimal: Gavri); Poli, which loses Gavri, is the only one affected
    given = evaluate_control_graph(
        mg, {"Ubu": ("Gavri", 0), "Poli": ("Gavri", 0), "Shayke": ("Ubu", 0)}, "Gavri"
    )
    assert given.legal and control_graph(mg, "Gavri").target[ids["Shayke"]] == ids["Gavri"]
    table = ImpossibleMonitoringTable().record_loss(ids["Poli"], ids["Gavri"], 0)
    new = reassign_targets(mg, given, ["Poli"], table)
    assert new.objective == "individual" and new.legal
    assert new.target[ids["Shayke"]] == ids["Ubu"] and new.sensor[ids["Shayke"]] == 0
    assert new.target[ids["Ubu"]] == ids["Gavri"]
    # Shayke sees Ubu and Poli at equal cost and hops: the tie-break would pick Ubu (lower
    # id), but with no loss no one is affected and the given Poli stays
    tie = evaluate_control_graph(
        mg, {"Ubu": ("Gavri", 0), "Poli": ("Gavri", 0), "Shayke": ("Poli", 0)}, "Gavri"
    )
    assert tie.path_cost[ids["Shayke"]] == control_graph(mg, "Gavri").path_cost[ids["Ubu"]] * 2
    again = reassign_targets(mg, tie, [], ImpossibleMonitoringTable())
    assert _same(again, tie) and again.target[ids["Shayke"]] == ids["Poli"]


def test_table_grows_with_losses_and_one_removes_the_edge():
    mg = monitoring_multigraph(preset("aibo-diamond"))
    s, g = mg.names.index("Shayke"), mg.names.index("Gavri")
    table = ImpossibleMonitoringTable(update=additive_update(Fraction(1, 2)))
    once = table.record_loss(s, g, 0)
    assert once.entry(s, g, 0) == Fraction(1, 2) and table.entry(s, g, 0) == 0
    e = mg.find_edge(s, g, 0)
    assert once.apply(mg).edge_weight(once.apply(mg).find_edge(s, g, 0)) == 2 * mg.edge_weight(e)
    twice = once.record_loss(s, g, 0)
    assert twice.entry(s, g, 0) == 1
    assert twice.apply(mg).find_edge(s, g, 0) is None
    assert twice.record_loss(s, g, 0).entry(s, g, 0) == 1


def test_table_rejects_entries_outside_unit_interval():
    with pytest.raises(ScenarioError, match=r"entries\[\(0, 1, 0\)\]"):
        ImpossibleMonitoringTable({(0, 1, 0): Fraction(3, 2)})
    with pytest.raises(ScenarioError, match="update"):
        ImpossibleMonitoringTable(update=lambda p: p + 2).record_loss(0, 1, 0)
    with pytest.raises(ScenarioError, match="step"):
        additive_update(Fraction(0))
    with pytest.raises(ScenarioError, match="update"):
        ImpossibleMonitoringTable(update=lambda p: p - 1).record_loss(0, 1, 0)


def test_table_update_may_reach_both_ends_of_the_unit_interval():
    """An update is any map into [0, 1]: one that forgives (back to 0) or removes at once (1)."""
    forgive = ImpossibleMonitoringTable({(0, 1, 0): Fraction(1, 2)}, update=lambda p: Fraction(0))
    assert forgive.record_loss(0, 1, 0).entry(0, 1, 0) == 0
    remove = ImpossibleMonitoringTable(update=lambda p: Fraction(1))
    assert remove.record_loss(0, 1, 0).entry(0, 1, 0) == 1


def test_shayke_switches_target_after_repeated_losses():
    mg = monitoring_multigraph(preset("aibo-diamond"))
    graph = control_graph(mg, "Gavri")
    s, g = mg.names.index("Shayke"), mg.names.index("Gavri")
    table = ImpossibleMonitoringTable()  # +1/4 per loss, weight / (1 - entry)
    for losses in range(1, 5):
        table = table.record_loss(s, g, 0)
        graph = reassign_targets(mg, graph, [s], table)
        assert graph.leader == g
        assert _same(graph, control_graph(table.apply(mg), "Gavri"))
        # 1.1 / (1 - p) ties the 2.2 of the two-hop path via Ubu at p = 1/2 (fewer hops
        # keep Gavri) and exceeds it from p = 3/4 on.
        expected = "Gavri" if losses < 3 else "Ubu"
        assert mg.names[graph.target[s]] == expected, losses


def test_a_reweighted_current_edge_counts_as_lost_unreported():
    """The table alone (no robot reported) moves Shayke off Gavri once the edge costs too much."""
    mg = monitoring_multigraph(preset("aibo-diamond"))
    graph = control_graph(mg, "Gavri")
    s, g = mg.names.index("Shayke"), mg.names.index("Gavri")
    table = ImpossibleMonitoringTable()
    for _ in range(3):
        table = table.record_loss(s, g, 0)
    new = reassign_targets(mg, graph, [], table)
    assert mg.names[new.target[s]] == "Ubu"
    assert _same(new, control_graph(table.apply(mg), "Gavri"))


def test_leader_is_reselected_when_no_legal_graph_remains():
    omni = {
        "name": "omni",
        "distance": [{"range": "[0, 10000]", "cost": 0.1}],
        "field_of_view": [{"range": "[-180, 180]", "cost": 0.1}],
        "pan": [{"range": "[0, 0]", "cost": 0}],
    }
    scenario = scenario_from_dict(
        {
            "name": "trio",
            "robot_types": {"t": {"sensors": [omni]}},
            "robots": [
                {"name": f"r{i}", "type": "t", "position": [x, y]}
                for i, (x, y) in enumerate([(0, 0), (-300, 200), (-300, -200)])
            ],
        }
    )
    mg = monitoring_multigraph(scenario)
    graph = control_graph(mg)
    table = ImpossibleMonitoringTable(update=additive_update(Fraction(1)))
    lost = []
    for e in range(mg.num_edges):
        if int(mg.target[e]) == graph.leader:
            lost.append(int(mg.source[e]))
            table = table.record_loss(int(mg.source[e]), graph.leader, int(mg.sensor[e]))
    new = reassign_targets(mg, graph, lost, table)
    assert new.legal and new.leader != graph.leader
    assert _same(new, select_leader(table.apply(mg)).control_graph)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios(max_robots=7, max_sensors=2), st.data())
def test_incremental_reassignment_equals_full_recomputation(scenario, data):
    mg = monitoring_multigraph(scenario)
    try:
        graph = control_graph(mg)
    except NoLegalControlGraphError:
        return
    followers = [v for v in range(mg.num_robots) if v != graph.leader]
    lost = (
        data.draw(st.lists(st.sampled_from(followers), unique=True, max_size=3))
        if followers
        else []
    )
    table = ImpossibleMonitoringTable(
        update=additive_update(
            data.draw(st.sampled_from([Fraction(1, 4), Fraction(1, 3), Fraction(1)]))
        )
    )
    for v in lost:
        # The robot loses its current target, and perhaps others it could use.
        table = table.record_loss(v, graph.target[v], graph.sensor[v])
        for e in range(mg.num_edges):
            if int(mg.source[e]) == v and data.draw(st.booleans()):
                table = table.record_loss(v, int(mg.target[e]), int(mg.sensor[e]))
    new_mg = table.apply(mg)
    try:
        full = control_graph(new_mg, graph.leader)
    except NoLegalControlGraphError:
        try:
            full = select_leader(new_mg).control_graph
        except NoLegalControlGraphError:
            with pytest.raises(NoLegalControlGraphError):
                reassign_targets(mg, graph, lost, table)
            with pytest.raises(NoLegalControlGraphError):
                reassign_targets(mg, graph, [], table)
            return
    # A robot whose current edge the table re-weighted has lost its target even
    # when nobody reports it, so reporting nobody must give the same graph.
    reported = lost if data.draw(st.booleans()) else []
    incremental = reassign_targets(mg, graph, reported, table)
    assert _same(incremental, full)


@pytest.mark.parametrize(
    ("args", "field", "fragment"),
    [
        (("Shayke", "Gavri", 0), "robot", "names.index('Shayke')"),
        ((3, "Gavri", 0), "target", "names.index('Gavri')"),
        ((3, 0, "head"), "sensor", "sensor positions"),
        ((3, 0, -1), "sensor", "-1"),
        ((3.0, 0, 0), "robot", "3.0"),
        ((True, 0, 0), "robot", "True"),
    ],
)
def test_table_rejects_names_and_non_ids(args, field, fragment):
    table = ImpossibleMonitoringTable()
    for call in (table.record_loss, table.entry):
        with pytest.raises(ScenarioError) as info:
            call(*args)
        assert info.value.field == field
        assert fragment in str(info.value)
    with pytest.raises(ScenarioError, match=r"^entries\["):
        ImpossibleMonitoringTable({args: Fraction(1, 4)})


def test_table_ids_from_numpy_count_as_the_same_edge():
    import numpy as np

    table = ImpossibleMonitoringTable().record_loss(np.int64(3), np.int32(0), np.intp(0))
    assert table.entry(3, 0, 0) == Fraction(1, 4)
    assert all(type(i) is int for key in table.entries for i in key)


def test_table_with_an_id_beyond_the_scenario_is_an_error():
    mg = monitoring_multigraph(preset("aibo-diamond"))
    with pytest.raises(ScenarioError, match=r"entries\[\(9, 0, 0\)\]: robot id 9 is out of range"):
        ImpossibleMonitoringTable().record_loss(9, 0, 0).apply(mg)


def test_a_lone_name_is_not_read_letter_by_letter():
    mg = monitoring_multigraph(preset("aibo-diamond"))
    graph = control_graph(mg)
    for call in (lambda: affected_set(graph, "Shayke"), lambda: reassign_targets(mg, graph, "Ubu")):
        with pytest.raises(ScenarioError, match=r"^robots: expected a list of robots"):
            call()


def test_reassigning_a_graph_of_another_scenario_is_an_error():
    graph = control_graph(monitoring_multigraph(preset("aibo-diamond")))
    other = monitoring_multigraph(preset("aibo-triangle"))
    with pytest.raises(ScenarioError, match=r"^control_graph: belongs to scenario 'aibo-diamond'"):
        reassign_targets(other, graph, ["Shayke"])
