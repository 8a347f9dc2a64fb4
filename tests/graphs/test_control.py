"""Individually optimal control graphs and leader selection against brute force."""

from __future__ import annotations

from fractions import Fraction

import networkx as nx
import pytest
from brute import all_graphs, brute_labels
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import scenarios

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs import (
    control_graph,
    evaluate_control_graph,
    labels,
    legal_leaders,
    monitoring_multigraph,
    select_leader,
)
from formation_env.graphs.control import has_cycle
from formation_env.scenario_io import scenario_from_dict

PROPERTY = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _expected_choice(mg, v, lab):
    """The edge the format document prescribes for follower v, from brute-force labels."""
    options = []
    for e in range(mg.num_edges):
        if int(mg.source[e]) != v:
            continue
        u, k = int(mg.target[e]), int(mg.sensor[e])
        c, h = lab[u]
        options.append((c + mg.edge_weight(e), h + 1, u, k))
    return min(options)


@PROPERTY
@given(scenarios(max_robots=6))
def test_individually_optimal_and_tie_breaks_against_brute_force(scenario):
    mg = monitoring_multigraph(scenario)
    for leader in range(mg.num_robots):
        expected = brute_labels(mg, leader)
        if expected is None:
            with pytest.raises(NoLegalControlGraphError):
                control_graph(mg, leader)
            continue
        graph = control_graph(mg, leader)
        assert graph.legal
        assert labels(mg, leader) == expected
        for v in range(mg.num_robots):
            assert (graph.path_cost[v], graph.hops[v]) == expected[v]
            if v == leader:
                assert graph.target[v] is None
                continue
            cost, hops, u, k = _expected_choice(mg, v, expected)
            assert (graph.target[v], graph.sensor[v]) == (u, k)
            assert (cost, hops) == expected[v]


@PROPERTY
@given(scenarios(max_robots=6))
def test_leader_selection_against_brute_force(scenario):
    mg = monitoring_multigraph(scenario)
    keys = []
    for leader in range(mg.num_robots):
        lab = brute_labels(mg, leader)
        if lab is not None:
            keys.append((sum(c for c, _ in lab), sum(h for _, h in lab), leader))
    assert sorted(k[2] for k in keys) == legal_leaders(mg)
    if not keys:
        with pytest.raises(NoLegalControlGraphError) as info:
            select_leader(mg)
        assert info.value.unreachable
        return
    selection = select_leader(mg)
    assert selection.leader == min(keys)[2]
    assert selection.costs == {k[2]: (k[0], k[1]) for k in keys}
    assert control_graph(mg).leader == selection.leader


@PROPERTY
@given(scenarios(max_robots=6))
def test_social_graph_is_a_minimum_arborescence(scenario):
    mg = monitoring_multigraph(scenario)
    best_overall = None
    for leader in range(mg.num_robots):
        graphs = all_graphs(mg, leader)
        if not graphs:
            continue
        cheapest = min(g.edge_weight_sum for g in graphs)
        social = control_graph(mg, leader, "social")
        assert social.legal and social.leader == leader
        assert social.edge_weight_sum == cheapest == social.total_cost
        if best_overall is None or cheapest < best_overall[0]:
            best_overall = (cheapest, leader)
    if best_overall is not None:
        social = control_graph(mg, None, "social")
        assert (social.edge_weight_sum, social.leader) == best_overall
        again = control_graph(mg, None, "social")
        assert again.target == social.target and again.sensor == social.sensor


@PROPERTY
@given(scenarios(max_robots=7, max_sensors=3))
def test_labels_match_networkx_shortest_paths(scenario):
    mg = monitoring_multigraph(scenario)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(mg.num_robots))
    for e in range(mg.num_edges):
        v, u, w = int(mg.source[e]), int(mg.target[e]), mg.edge_weight(e)
        if not graph.has_edge(v, u) or graph[v][u]["weight"] > w:
            graph.add_edge(v, u, weight=w)
    for leader in range(mg.num_robots):
        costs = nx.single_source_dijkstra_path_length(graph.reverse(), leader, weight="weight")
        ours = labels(mg, leader)
        for v in range(mg.num_robots):
            assert (ours[v] is None) == (v not in costs)
            if ours[v] is not None:
                assert ours[v][0] == costs[v]


@PROPERTY
@given(scenarios(max_robots=6))
def test_social_cost_matches_networkx_arborescence(scenario):
    mg = monitoring_multigraph(scenario)
    for leader in legal_leaders(mg):
        graph = nx.DiGraph()
        graph.add_nodes_from(range(mg.num_robots))
        for e in range(mg.num_edges):
            v, u, w = int(mg.source[e]), int(mg.target[e]), mg.edge_weight(e)
            if v != leader and (not graph.has_edge(u, v) or graph[u][v]["weight"] > w):
                graph.add_edge(u, v, weight=w)
        if mg.num_robots == 1:
            continue
        try:
            tree = nx.minimum_spanning_arborescence(graph)
        except nx.NetworkXException:
            # networkx 3.6 wrongly finds none on some graphs (see test_networkx_misses_...)
            continue
        cost = sum(d["weight"] for _, _, d in tree.edges(data=True))
        assert control_graph(mg, leader, "social").edge_weight_sum == cost


def test_networkx_misses_an_arborescence_that_ours_finds():
    # Reversed monitoring edges (target -> follower) of a 5-robot team found by
    # hypothesis, in the order the pair edges come, root 1.
    import itertools

    from formation_env.graphs.arborescence import minimum_arborescence

    edges = [(2, 0, 5), (3, 0, 0), (0, 2, 0), (4, 2, 5), (0, 3, 5), (1, 4, 0), (2, 4, 0)]
    best = None
    for pick in itertools.product(*[[e for e in edges if e[1] == v] for v in (0, 2, 3, 4)]):
        parent = {v: u for u, v, _ in pick}
        reaches = all(_reaches_root(parent, v, 1) for v in parent)
        if reaches and (best is None or sum(w for _, _, w in pick) < best):
            best = sum(w for _, _, w in pick)
    ours = minimum_arborescence(5, edges, 1)
    assert best is not None and ours is not None
    assert sum(edges[e][2] for e in ours) == best
    graph = nx.DiGraph()
    graph.add_nodes_from(range(5))
    for u, v, w in edges:
        graph.add_edge(u, v, weight=w)
    try:
        tree = nx.minimum_spanning_arborescence(graph)
    except nx.NetworkXException:
        return  # the networkx defect that formation_env.graphs.arborescence works around
    assert sum(d["weight"] for _, _, d in tree.edges(data=True)) == best


def _reaches_root(parent, v, root):
    seen = set()
    while v != root:
        if v in seen or v not in parent:
            return False
        seen.add(v)
        v = parent[v]
    return True


def _two_sensor_scenario(first_costs, second_costs):
    def sensor(name, costs):
        d, f, p = costs
        return {
            "name": name,
            "distance": [{"range": "[0, 1000]", "cost": d}],
            "field_of_view": [{"range": "[-90, 90]", "cost": f}],
            "pan": [{"range": "[0, 0]", "cost": p}],
        }

    return scenario_from_dict(
        {
            "name": "ties",
            "robot_types": {
                "t": {"sensors": [sensor("a", first_costs), sensor("b", second_costs)]}
            },
            "robots": [
                {"name": "L", "type": "t", "position": [500, 0]},
                {"name": "F", "type": "t", "position": [0, 0]},
            ],
            "leader": "L",
        }
    )


def test_exact_costs_tie_where_floats_would_not():
    # 0.1 + 0.2 is exactly 0.3, so the sensors tie and the first one wins;
    # in binary floats 0.1 + 0.2 > 0.3 and the second sensor would be chosen.
    assert 0.1 + 0.2 > 0.3
    scenario = _two_sensor_scenario((0.1, 0.2, 0), (0.3, 0, 0))
    graph = control_graph(monitoring_multigraph(scenario))
    (edge,) = graph.edges()
    assert (edge.sensor, edge.weight) == ("a", Fraction(3, 10))


def test_exact_path_sums_break_ties_by_target_id():
    # F can follow A (id 0) at 0.1 + 0.2 or B (id 1) at 0.3, and A and B see the
    # leader at the same cost. Exactly, the two paths tie and the lower id, A, wins;
    # in binary floats the path through A costs 0.6000000000000001 and B would win.
    def sensor(distance):
        return {
            "name": "s",
            "distance": distance,
            "field_of_view": [
                {"range": "[0, 0]", "cost": 0},
                {"range": "[-180, 180]", "cost": 0.2},
            ],
            "pan": [{"range": "[0, 0]", "cost": 0}],
        }

    near = [{"range": "[0, 150]", "cost": 0.1}, {"range": "(150, 2000]", "cost": 0.3}]
    follower = [{"range": "[0, 150]", "cost": 0.1}, {"range": "[300, 310]", "cost": 0.3}]
    scenario = scenario_from_dict(
        {
            "name": "ties",
            "robot_types": {"t": {"sensors": [sensor(near)]}, "f": {"sensors": [sensor(follower)]}},
            "robots": [
                {"name": "A", "type": "t", "position": [100, 100]},  # from F: 141 mm at 45 deg
                {"name": "B", "type": "t", "position": [300, 0]},  # from F: 300 mm straight ahead
                {"name": "L", "type": "t", "position": [200, 50]},  # 112 mm from A and from B
                {"name": "F", "type": "f", "position": [0, 0]},  # 206 mm from L: out of range
            ],
            "leader": "L",
        }
    )
    mg = monitoring_multigraph(scenario)
    weights = {(e.source, e.target): e.weight for e in mg.edges()}
    assert weights[("F", "A")] == weights[("F", "B")] == Fraction(3, 10)
    assert ("F", "L") not in weights
    assert labels(mg, "L")[0] == labels(mg, "L")[1] == (Fraction(3, 10), 1)
    graph = control_graph(mg)
    follow = {e.follower: e.target for e in graph.edges()}
    assert follow["F"] == "A"
    assert 0.1 + 0.2 + 0.3 > 0.3 + 0.3


def test_evaluate_reports_illegal_graphs():
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    good = evaluate_control_graph(
        mg, {"Shayke": ("Ubu", "head"), "Ubu": ("Gavri", 0), "Poli": ("Gavri", 0)}, "Gavri"
    )
    assert good.legal
    assert good.path_cost[mg.names.index("Shayke")] == 2 * good.weight[mg.names.index("Ubu")]
    assert good.hops[mg.names.index("Shayke")] == 2
    cycle = evaluate_control_graph(
        mg, {"Shayke": ("Ubu", 0), "Ubu": ("Poli", 0), "Poli": ("Ubu", 0)}, "Gavri"
    )
    assert not cycle.legal
    assert cycle.problems == ("robots without a path to the leader Gavri: Ubu, Poli, Shayke",)
    missing = evaluate_control_graph(mg, {"Gavri": ("Ubu", 0), "Ubu": ("Gavri", 0)}, "Gavri")
    assert not missing.legal
    assert any("must not follow" in p for p in missing.problems)
    assert any("Poli, Shayke" in p for p in missing.problems)
    with pytest.raises(ScenarioError, match=r"Shayke\.sensor"):
        evaluate_control_graph(mg, {"Shayke": ("Ubu", "eye")}, "Gavri")


def test_evaluate_lists_every_problem_and_names_bad_fields():
    """Each bad edge is reported on its own (the ones after it are still checked), the
    graph says it was given, and a bad name or sensor raises naming the field."""
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    names = mg.names
    ubu_head = mg.scenario.robot_type(names.index("Ubu")).sensors[0].name
    # the leader's edge and an edge the multi-graph lacks come first; the rest are good
    given = {
        "Gavri": ("Ubu", 0),
        "Ubu": ("Shayke", 0),
        "Poli": ("Gavri", 0),
        "Shayke": ("Ubu", "head"),
    }
    assert mg.find_edge(names.index("Ubu"), names.index("Shayke"), 0) is None
    graph = evaluate_control_graph(mg, given, "Gavri")
    assert graph.objective == "given"
    assert list(graph.problems[:3]) == [
        "the leader Gavri must not follow anyone",
        f"Ubu cannot monitor Shayke with {ubu_head}",
        "followers without a usable edge: Ubu",
    ]
    assert graph.target[names.index("Poli")] == names.index("Gavri")
    assert graph.target[names.index("Shayke")] == names.index("Ubu")
    ok = evaluate_control_graph(mg, {k: v for k, v in given.items() if k != "Gavri"}, "Gavri")
    assert list(ok.problems[:2]) == [
        f"Ubu cannot monitor Shayke with {ubu_head}",
        "followers without a usable edge: Ubu",
    ]
    cases = [
        ({"Nobody": ("Gavri", 0)}, "follower"),
        ({"Ubu": ("Nobody", 0)}, "Ubu.target"),
        ({4: ("Gavri", 0)}, "follower"),
        ({"Ubu": (7, 0)}, "Ubu.target"),
    ]
    for assignment, field in cases:
        with pytest.raises(ScenarioError) as info:
            evaluate_control_graph(mg, assignment, "Gavri")
        assert info.value.field == field
    with pytest.raises(ScenarioError) as info:
        evaluate_control_graph(mg, {"Shayke": ("Ubu", "eye")}, "Gavri")
    assert str(info.value) == "Shayke.sensor: Shayke has no sensor 'eye'"


def _line(count: int, isolated: bool, cost: str = "0.1") -> object:
    """``count`` robots 300 mm apart on a line, each seeing only the one ahead of it
    (one-way edges); with ``isolated``, one more robot far away that sees no one."""
    from formation_env.scenario import CostEntry, Formation, Robot, RobotType, Scenario, Sensor

    eye = Sensor(
        "eye",
        [CostEntry("[0, 400]", cost)],  # type: ignore[arg-type]
        [CostEntry("[-10, 10]", "0")],  # type: ignore[arg-type]
        [CostEntry("[0, 0]", "0")],  # type: ignore[arg-type]
    )
    robots = [Robot(f"r{i}", "t", (300 * i, 0)) for i in range(count)]
    if isolated:
        robots.append(Robot("far", "t", (0, 5000)))
    return Scenario("line", {"t": RobotType((eye,))}, Formation(tuple(robots)))


@pytest.mark.parametrize("isolated", [False, True])
def test_legal_leaders_of_a_large_one_way_chain_match_networkx(isolated):
    """Past the dense all-pairs limit (41+ robots), leaders come from strongly connected
    components: in a one-way chain only its head is reachable from everyone, and a robot
    that monitors no one and is monitored by no one leaves no legal leader."""
    mg = monitoring_multigraph(_line(45, isolated))  # type: ignore[arg-type]
    s, t, _, _ = mg.pair_minimum
    graph = nx.DiGraph()
    graph.add_nodes_from(range(mg.num_robots))
    graph.add_edges_from(zip(s.tolist(), t.tolist(), strict=True))
    assert graph.number_of_edges() == 44
    expected = [v for v in graph if len(nx.ancestors(graph, v)) == mg.num_robots - 1]
    assert legal_leaders(mg) == expected == ([] if isolated else [44])


def test_edges_measure_separation_and_bearing_from_follower_to_target():
    """Separation (mm) and bearing (degrees, to the left) of each edge, from the scenario's
    positions; Poli sees Gavri 400 mm away at 10 degrees in the thesis's diamond."""
    import math

    from formation_env.presets import preset

    scenario = preset("aibo-diamond")
    at = {r.name: (float(r.position[0]), float(r.position[1])) for r in scenario.formation.robots}
    edges = control_graph(monitoring_multigraph(scenario)).edges()
    assert [e.follower for e in edges] == ["Ubu", "Poli", "Shayke"]
    for e in edges:
        dx, dy = at[e.target][0] - at[e.follower][0], at[e.target][1] - at[e.follower][1]
        assert e.separation == pytest.approx(math.hypot(dx, dy), abs=1e-9)
        assert e.bearing == pytest.approx(math.degrees(math.atan2(dy, dx)), abs=1e-9)
    poli = edges[1]
    assert poli.separation == pytest.approx(400.0, abs=0.01)
    assert poli.bearing == pytest.approx(10.0, abs=0.001)


def test_social_graph_toward_an_illegal_leader_fails_as_the_individual_one_does():
    """A leader that some robot cannot reach: both objectives raise, naming that leader
    and the robots that cannot monitor it (not the best leader's)."""
    from formation_env.graphs import social_control_graph
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    assert legal_leaders(mg) == [mg.names.index("Gavri")]
    for build in (control_graph, social_control_graph):
        with pytest.raises(NoLegalControlGraphError) as info:
            build(mg, "Shayke")
        assert (info.value.leader, info.value.unreachable) == ("Shayke", ["Gavri", "Ubu", "Poli"])
        assert str(info.value) == (
            "leader: no legal control graph with leader Shayke: "
            "Gavri, Ubu, Poli cannot monitor it, directly or through others"
        )


@pytest.mark.parametrize("cost", ["0.1", "1000.000000000001", "100000000.000000000001"])
def test_label_matrix_of_a_large_chain_is_exact_in_both_arithmetics(cost):
    """Past 40 robots the labels come from Dijkstra: in floats when the packed labels fit
    (0.1) and in exact integers when they do not (a cost with 12 decimals); robot v of the
    chain is 44 - v hops from its head, and the isolated robot is UNREACHABLE exactly."""
    from formation_env.graphs.labels import UNREACHABLE, exact_in_float, label_matrix

    mg = monitoring_multigraph(_line(45, True, cost))  # type: ignore[arg-type]
    n, (w,) = mg.num_robots, set(mg.weight.tolist())
    assert exact_in_float(mg) == (cost == "0.1")
    row = label_matrix(mg, [44])[0].tolist()
    assert row[:45] == [(44 - v) * w * n + (44 - v) for v in range(45)]
    assert row[45] == UNREACHABLE


def test_a_lone_robot_leads_itself_under_both_objectives():
    from formation_env.graphs import social_control_graph

    lone = _line(1, isolated=False)
    mg = monitoring_multigraph(lone)  # type: ignore[arg-type]
    assert legal_leaders(mg) == [0]
    assert mg.source.dtype == mg.target.dtype == mg.sensor.dtype == "int64"
    for build, objective in ((control_graph, "individual"), (social_control_graph, "social")):
        graph = build(mg)
        assert (graph.leader, graph.objective, graph.legal) == (0, objective, True)
        assert graph.edges() == [] and graph.total_cost == 0


def test_a_formation_without_edges_has_typed_empty_arrays_and_no_leader():
    import numpy as np

    from formation_env.scenario import Formation, Robot, Scenario

    line = _line(2, isolated=False)
    apart = Formation((Robot("a", "t", (0, 0)), Robot("b", "t", (0, 3000))))
    mg = monitoring_multigraph(Scenario("apart", line.robot_types, apart))  # type: ignore[attr-defined]
    assert mg.num_edges == 0 and mg.edges() == []
    assert mg.source.dtype == mg.target.dtype == mg.sensor.dtype == np.int64
    assert legal_leaders(mg) == []
    with pytest.raises(NoLegalControlGraphError):
        control_graph(mg)


def test_all_pairs_labels_of_a_small_team_are_every_leaders_labels():
    """Up to 40 robots the packed labels toward every leader come from min-plus squaring;
    each column equals the labels toward that leader, and the result is cached."""
    from formation_env.graphs.labels import all_pairs_labels
    from formation_env.presets import preset

    for name in ("aibo-diamond", "stairs-9-mixed"):
        mg = monitoring_multigraph(preset(name))
        n = mg.num_robots
        dense = all_pairs_labels(mg)
        assert dense is not None and dense.shape == (n, n)
        for leader in range(n):
            packed = [
                -1 if lab is None else int(lab[0] * mg.scale) * n + lab[1]
                for lab in labels(mg, leader)
            ]
            assert dense[:, leader].tolist() == packed
        assert all_pairs_labels(mg) is dense


def test_labels_too_large_for_floats_are_not_called_exact():
    from types import SimpleNamespace

    import numpy as np

    from formation_env.graphs.labels import exact_in_float

    def fake(n: int, largest: int) -> object:
        w = np.array([largest], dtype=np.int64)
        return SimpleNamespace(num_robots=n, pair_minimum=(None, None, w, None))

    n = 10
    fits = (2**53 - 2 * n - 1) // (n * n)  # the largest w with n * (w * n + 1) + n < 2**53
    assert exact_in_float(fake(n, fits))  # type: ignore[arg-type]
    assert not exact_in_float(fake(n, fits + 1))  # type: ignore[arg-type]
    assert not exact_in_float(fake(n, 2**50))  # type: ignore[arg-type]


def test_unknown_leader_is_a_scenario_error():
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    with pytest.raises(ScenarioError, match=r"^leader: no robot is called 'Nobody'"):
        control_graph(mg, "Nobody")
    with pytest.raises(ScenarioError, match="objective"):
        control_graph(mg, None, "greedy")  # type: ignore[arg-type]


@given(st.lists(st.integers(-1, 6), min_size=1, max_size=7))
def test_has_cycle_matches_networkx(raw: list[int]) -> None:
    n = len(raw)
    target = [t if t < n and t != v else -1 for v, t in enumerate(raw)]
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from((v, t) for v, t in enumerate(target) if t >= 0)
    assert has_cycle(target) == (not nx.is_directed_acyclic_graph(graph))
    assert has_cycle([None if t < 0 else t for t in target]) == has_cycle(target)


def test_path_costs_and_weights_are_exact_decimals_as_the_readme_shows():
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    chain = evaluate_control_graph(
        mg,
        {"Shayke": ("Ubu", "head"), "Ubu": ("Gavri", "head"), "Poli": ("Gavri", "head")},
        leader="Gavri",
    )
    tenth = Fraction(1, 10)
    assert chain.path_cost == (0, 11 * tenth, 11 * tenth, 22 * tenth)
    assert chain.weight == (None, 11 * tenth, 11 * tenth, 11 * tenth)
    assert all(type(c) is Fraction for c in chain.path_cost)
    assert chain.total_cost == sum(chain.path_cost) == Fraction(44, 10)
    assert [Fraction(c, mg.scale) for c in chain.path_cost_units] == list(chain.path_cost)


def test_control_graph_repr_is_one_short_line():
    from formation_env.presets import preset

    graph = control_graph(monitoring_multigraph(preset("stairs-9-mixed")))
    text = repr(graph)
    assert "\n" not in text and len(text) < 160
    assert text.startswith("ControlGraph(scenario='stairs-9-mixed', leader=")
    assert f"edges=8, total_cost={graph.total_cost}, legal=True" in text


def test_robot_ids_may_be_numpy_integers_but_not_bools_or_floats():
    import numpy as np

    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    assert control_graph(mg, leader=np.int64(0)).leader_name == "Gavri"
    for bad in (True, 1.0):
        with pytest.raises(ScenarioError, match=r"^leader: expected a robot id or name, got"):
            control_graph(mg, leader=bad)


@pytest.mark.parametrize(
    ("edge", "field", "fragment"),
    [
        (("Ubu", 5), "Shayke.sensor", "out of range 0..0"),
        (("Ubu", -1), "Shayke.sensor", "out of range 0..0"),
        (("Ubu", 0.5), "Shayke.sensor", "got 0.5"),
        (("Ubu", "tail"), "Shayke.sensor", "no sensor 'tail'"),
        ("Ubu", "Shayke", "expected a (target, sensor) pair"),
        (("Ubu",), "Shayke", "expected a (target, sensor) pair"),
    ],
)
def test_evaluate_names_a_bad_edge(edge, field, fragment):
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    given = {"Shayke": edge, "Ubu": ("Gavri", 0), "Poli": ("Gavri", 0)}
    with pytest.raises(ScenarioError) as info:
        evaluate_control_graph(mg, given, "Gavri")
    assert info.value.field == field
    assert fragment in str(info.value)
