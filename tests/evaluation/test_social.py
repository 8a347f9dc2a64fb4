"""Table 3.2's comparison on a constructed multi-graph: social against individual optimum."""

from __future__ import annotations

from decimal import Decimal
from fractions import Fraction

from formation_env.evaluation.graph_report import social_section
from formation_env.graphs.control import control_graph
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.intervals import Interval
from formation_env.scenario import (
    CostEntry,
    Formation,
    Robot,
    RobotType,
    Scenario,
    Sensor,
    SensorTable,
)


def _sensor(name: str, distance_rows: list[tuple[str, str]]) -> Sensor:
    def table(attribute: str, rows: list[tuple[str, str]]) -> SensorTable:
        entries = tuple(CostEntry(Interval.parse(r, attribute), Decimal(c)) for r, c in rows)
        return SensorTable(attribute, entries)

    return Sensor(
        name,
        table("distance", distance_rows),
        table("field_of_view", [("[-180, 180]", "0")]),
        table("pan", [("[0, 0]", "0")]),
    )


def _line_of_three() -> Scenario:
    """Leader L at (0, 0), A at (1, 0.5), B at (2, 0), in metres.

    A sees L (1.12 m) for 2.5; B sees A (1.12 m) for 1 and L (2 m) for 3. Socially B
    monitors A (edge sums 1 + 2.5 = 3.5 against 3 + 2.5 = 5.5); individually B monitors L
    (its path costs 3 against 1 + 2.5 = 3.5), as Table 3.2's two graphs differ.
    """
    seeing = RobotType((_sensor("s", [("[0, 1.5]", "1"), ("(1.5, 2.5]", "3")]),))
    near = RobotType((_sensor("s", [("[0, 1.5]", "2.5")]),))
    return Scenario(
        name="table-3-2",
        robot_types={"seeing": seeing, "near": near, "lead": near},
        formation=Formation(
            (
                Robot("L", "lead", (Decimal(0), Decimal(0))),
                Robot("A", "near", (Decimal(1), Decimal("0.5"))),
                Robot("B", "seeing", (Decimal(2), Decimal(0))),
            )
        ),
        length_unit="m",
        leader="L",
    )


def test_social_and_individual_optima_differ_as_table_3_2_says() -> None:
    mg = monitoring_multigraph(_line_of_three())
    social = control_graph(mg, 0, "social")
    individual = control_graph(mg, 0, "individual")
    names = ["L", "A", "B"]
    assert names[social.target[2]] == "A" and names[individual.target[2]] == "L"
    # the social graph is cheaper in edge weights, the individual one in path costs
    assert social.edge_weight_sum < individual.edge_weight_sum
    assert social.path_cost_sum > individual.path_cost_sum
    assert (social.edge_weight_sum, individual.edge_weight_sum) == (Fraction(7, 2), Fraction(11, 2))
    assert (social.path_cost_sum, individual.path_cost_sum) == (Fraction(6), Fraction(11, 2))


def test_the_report_compares_both_optima_per_team() -> None:
    lines = social_section(["square-8-type1", "triangle-7-type3"])
    table = [line for line in "\n".join(lines).splitlines() if line.startswith("| square-8-type1")]
    (row,) = table
    cells = [c.strip() for c in row.strip("|").split("|")]
    social_social, social_individual, individual_social, individual_individual = (
        float(c) for c in cells[1:5]
    )
    assert social_social <= social_individual  # the social graph is socially optimal
    assert individual_individual <= individual_social  # and the other individually
    assert cells[5] == "yes"
    assert any("cannot be re-run" in line for line in lines)


def test_fig_5_16_b_pattern_is_found_where_the_geometry_has_it() -> None:
    import math

    from formation_env.evaluation.graph_report import skipping_followers
    from formation_env.presets import preset

    assert skipping_followers("triangle-7-type4") == []  # the reconstruction: a plain chain
    found = skipping_followers("square-8-type1")
    assert ("r7", "r1", "r0") in found
    scenario = preset("square-8-type1")
    graph = control_graph(monitoring_multigraph(scenario))
    xy = {r.name: (float(r.position[0]), float(r.position[1])) for r in scenario.robots}
    index = {n: i for i, n in enumerate(scenario.names)}
    for v, u, w in found:
        assert graph.target[index[v]] == index[u]
        assert math.dist(xy[v], xy[w]) < math.dist(xy[v], xy[u])
        assert graph.hops[index[w]] > graph.hops[index[u]]
