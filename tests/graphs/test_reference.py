"""The fast graph code agrees with the literal transcription of the thesis algorithms.

`formation_env.graphs.reference` follows Algorithms 1-6 line by line with exact
fractions; here the vectorised multigraph, control graph and leader selection
are checked against it on hand-made cases (several of which binary floats get
wrong) and on random small scenarios whose coordinates and range bounds sit on
a 0.1 grid, so that exact boundary hits are frequent.
"""

from __future__ import annotations

import dataclasses
from decimal import Decimal
from fractions import Fraction
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.control import control_graph
from formation_env.graphs.leader import select_leader
from formation_env.graphs.multigraph import MonitoringMultigraph, monitoring_multigraph
from formation_env.graphs.reference import (
    Edge,
    reference_control_graph,
    reference_leader_costs,
    reference_multigraph,
    reference_select_leader,
)
from formation_env.intervals import Interval
from formation_env.scenario import (
    AttributeWeights,
    CostEntry,
    Formation,
    Robot,
    RobotType,
    Scenario,
    Sensor,
    SensorTable,
)

Rows = list[tuple[str, str]]


# --- building scenarios ------------------------------------------------------------------------


def table(attribute: str, rows: Rows) -> SensorTable:
    entries = tuple(CostEntry(Interval.parse(r, attribute), Decimal(c)) for r, c in rows)
    return SensorTable(attribute, entries)


def sensor(name: str, distance: Rows, field_of_view: Rows, pan: Rows) -> Sensor:
    return Sensor(
        name,
        table("distance", distance),
        table("field_of_view", field_of_view),
        table("pan", pan),
    )


def scenario(
    types: dict[str, RobotType],
    robots: list[tuple[str, Any, Any]],
    weights: tuple[str, str, str] = ("1", "1", "1"),
) -> Scenario:
    return Scenario(
        "test",
        types,
        Formation(
            tuple(
                Robot(f"r{i}", t, (Decimal(str(x)), Decimal(str(y))))
                for i, (t, x, y) in enumerate(robots)
            )
        ),
        attribute_weights=AttributeWeights(*(Decimal(w) for w in weights)),
    )


def omni(radius: str = "0", reach: str = "10") -> RobotType:
    """A robot type that sees everything within ``reach`` at cost 1."""
    rows = [("[-180, 180]", "1")]
    return RobotType(
        (sensor("s0", [(f"[0, {reach}]", "0")], [("[0, 0]", "0")], rows),), Decimal(radius)
    )


# --- comparing ---------------------------------------------------------------------------------


def fast_edges(mg: MonitoringMultigraph) -> list[Edge]:
    names = mg.names
    sensors = [[s.name for s in mg.scenario.robot_type(i).sensors] for i in range(len(names))]
    result = []
    for e in mg.edges():
        i = names.index(e.source)
        result.append((i, names.index(e.target), sensors[i].index(e.sensor), e.weight))
    return result


def fast_control(mg: MonitoringMultigraph, leader: int | None) -> tuple[int, dict[int, Any]]:
    names = mg.names
    cg = control_graph(mg, leader=None if leader is None else names[leader])
    entries = {}
    for e in cg.edges():
        v = names.index(e.follower)
        k = [s.name for s in mg.scenario.robot_type(v).sensors].index(e.sensor)
        entries[v] = (names.index(e.target), k, e.weight, e.path_cost, e.hops)
    return names.index(cg.leader_name), entries


def check_agreement(sc: Scenario, leaders: list[int] | None = None) -> None:
    """Multigraph (with and without occlusion), each leader's control graph, leader selection.

    Args:
        sc: The scenario.
        leaders: The leaders whose control graphs are compared (default: every robot).
    """
    n = len(sc.robots)
    for occlusion in (False, True):
        mg = monitoring_multigraph(sc, occlusion=occlusion)
        edges = fast_edges(mg)
        assert edges == reference_multigraph(sc, occlusion), f"occlusion={occlusion}"
    # From here on both sides start from the fast multigraph, to test Algorithms 3-6 alone.
    types = [sc.robot_type(i) for i in range(n)]
    able = [i for i in range(n) if types[i].can_lead]
    lead_costs = {i: Fraction(t.lead_cost) for i, t in enumerate(types)}
    for leader in range(n) if leaders is None else leaders:
        if leader not in able:
            with pytest.raises(ScenarioError, match=r"^leader: "):
                control_graph(mg, leader=sc.names[leader])
            continue
        expected = reference_control_graph(edges, leader, num_robots=n)
        if len(expected) == n - 1:
            assert fast_control(mg, leader) == (leader, expected), f"leader {leader}"
        else:
            with pytest.raises(NoLegalControlGraphError):
                control_graph(mg, leader=sc.names[leader])
    terms = {"leaders": able, "lead_costs": lead_costs}
    chosen = reference_select_leader(edges, num_robots=n, **terms)
    assert chosen == reference_select_leader(sc)
    if chosen is None:
        with pytest.raises(NoLegalControlGraphError):
            select_leader(mg)
        return
    selection = select_leader(mg)
    assert selection.costs == reference_leader_costs(edges, num_robots=n, **terms)
    assert (selection.leader, *selection.costs[selection.leader]) == chosen
    assert fast_control(mg, None) == (
        chosen[0],
        reference_control_graph(edges, chosen[0], num_robots=n),
    )


# --- hand-made cases ---------------------------------------------------------------------------


def test_aibo_diamond_preset() -> None:
    presets = pytest.importorskip("formation_env.presets")
    sc = presets.preset("aibo-diamond")
    assert reference_select_leader(sc) == (0, Fraction(33, 10), 3)
    check_agreement(sc)


def test_grid_preset() -> None:
    presets = pytest.importorskip("formation_env.presets")
    check_agreement(presets.grid(9, robot_type="type4"))


def test_cost_tie_exact_decimal_sum() -> None:
    """Routes 0.1 + 0.2 and 0.15 + 0.15 tie exactly; the lower target id wins.

    In binary floats 0.1 + 0.2 > 0.3 == 0.15 + 0.15, so a float implementation
    sends r3 through r2 instead of r1.
    """
    pan = {"left": [("[40, 50]", "0.1")], "right": [("[-50, -40]", "0.15")]}
    near = [("[0, 1.5]", "0")]
    fov = [("[0, 0]", "0")]
    types = {
        "V": RobotType((sensor("s0", near, fov, [*pan["left"], *pan["right"]]),)),
        "A": RobotType((sensor("s0", near, fov, [("[-50, -40]", "0.2")]),)),
        "B": RobotType((sensor("s0", near, fov, [("[40, 50]", "0.15")]),)),
    }
    sc = scenario(types, [("A", 0, 0), ("A", -1, 1), ("B", -1, -1), ("V", -2, 0)])
    cg = reference_control_graph(sc, 0)
    assert cg[3] == (1, 0, Fraction(1, 10), Fraction(3, 10), 2)
    check_agreement(sc)


def test_leader_tie_exact_decimal_sum() -> None:
    """Both leaders cost 0.3 exactly (one as 0.1 + 0.2 attribute costs): the lower id leads.

    In binary floats leader r0 would cost 0.30000000000000004 and lose to r1.
    """
    front = sensor("s0", [("[0, 5]", "0.3")], [("[0, 0]", "0")], [("[180, 180]", "0")])
    back = sensor("s0", [("[0, 5]", "0.1")], [("[0, 0]", "0.2")], [("[0, 0]", "0")])
    types = {"front": RobotType((front,)), "back": RobotType((back,))}
    sc = scenario(types, [("front", 1, 0), ("back", 0, 0)])
    assert reference_leader_costs(sc) == {0: (Fraction(3, 10), 1), 1: (Fraction(3, 10), 1)}
    assert reference_select_leader(sc) == (0, Fraction(3, 10), 1)
    check_agreement(sc)


def test_bearing_exactly_45_from_decimal_offsets() -> None:
    """0.3 - 0.1 is exactly 0.2, so r1 is exactly at 45 degrees: in [-10, 45], not in (45, 90]."""
    fov = [("[0, 0]", "0")]
    types = {
        "t": RobotType(
            (sensor("s0", [("[0, 1]", "0")], fov, [("[-10, 45]", "1"), ("(45, 90]", "2")]),)
        )
    }
    sc = scenario(types, [("t", "0.1", "0"), ("t", "0.3", "0.2")])
    assert reference_multigraph(sc) == [(0, 1, 0, Fraction(1))]
    check_agreement(sc)


def test_distance_exactly_on_closed_and_open_bound() -> None:
    """(0.4 - 0.1, 0.4) has length exactly 0.5: inside [0, 0.5], outside (0.5, 1]."""
    types = {
        "t": RobotType(
            (
                sensor(
                    "s0",
                    [("[0, 0.5]", "0.1"), ("(0.5, 1]", "0.5")],
                    [("[-90, 90]", "0")],
                    [("[0, 0]", "0")],
                ),
                sensor("s1", [("(0.5, 1]", "0.2")], [("[-90, 90]", "0")], [("[0, 0]", "0")]),
            )
        )
    }
    sc = scenario(types, [("t", "0.1", "0"), ("t", "0.4", "0.4")])
    assert reference_multigraph(sc) == [(0, 1, 0, Fraction(1, 10))]
    check_agreement(sc)


def test_pan_past_180_modulo_360() -> None:
    """Pan [160, 195] and field of view [-5, 5] cover 155..200 degrees: 155..180, -180..-160."""
    sees_back = RobotType(
        (sensor("s0", [("[0, 10]", "0")], [("[-5, 5]", "0.1")], [("[160, 195]", "0.2")]),)
    )
    blind = RobotType((sensor("s0", [("[0, 0]", "0")], [("[0, 0]", "0")], [("[0, 0]", "0")]),))
    robots = [
        ("back", 0, 0),
        ("blind", -1, 0),
        ("blind", -1, "-0.3"),
        ("blind", -1, -1),
        ("blind", -2, -5),
    ]
    sc = scenario({"back": sees_back, "blind": blind}, robots)
    # r1 at 180, r2 at about -163.3, r3 at -135 (out), r4 at about -111.8 (out).
    assert [(i, j) for i, j, _, _ in reference_multigraph(sc)] == [(0, 1), (0, 2)]
    check_agreement(sc)


@pytest.mark.parametrize(
    ("pan", "fov", "inside"),
    [
        ("[140, 175]", "[-5, 5]", True),
        ("[140, 175)", "[-5, 5]", False),
        ("[140, 175]", "[-5, 5)", False),
        ("[185, 220]", "[-5, 5]", True),
        ("(185, 220]", "[-5, 5]", False),
        ("[185, 220]", "(-5, 5]", False),
        ("[-200, -185]", "[-5, 5]", True),
        ("[-200, -185)", "[-5, 5]", False),
        ("[174.9, 174.9]", "[-4.9, 5.1]", True),
    ],
)
def test_sum_interval_closed_only_when_both_ends_closed(pan: str, fov: str, inside: bool) -> None:
    """The robot straight behind (bearing 180, i.e. -180) is on an end of P + F."""
    types = {"t": RobotType((sensor("s0", [("[0, 100]", "0")], [(fov, "0")], [(pan, "0")]),))}
    sc = scenario(types, [("t", 0, 0), ("t", -1, 0)])
    assert bool(reference_multigraph(sc)) == inside
    check_agreement(sc)


def test_bearing_on_upper_bound_of_wide_arc() -> None:
    """P + F = [-127.8, 45] holds the robot at exactly 45 degrees.

    ``lo + (theta - lo) mod 360`` in floats gives 44.99999999999999 or
    45.00000000000001 for such bounds; the end must be compared directly.
    """
    eye = sensor("eye", [("[0, 10]", "1")], [("[-37.8, 35]", "1")], [("[-90, 10]", "1")])
    sc = scenario({"t": RobotType((eye,))}, [("t", 0, 0), ("t", 1, 1)])
    assert reference_multigraph(sc) == [(0, 1, 0, Fraction(3))]
    check_agreement(sc)


def test_many_decimal_places_in_positions() -> None:
    """Exact decimals with ten places: the scaled squared distance exceeds int64 (1e20)."""
    eye = sensor("eye", [("[0, 2]", "1")], [("[-10, 10]", "0")], [("[0, 0]", "0")])
    sc = scenario({"t": RobotType((eye,))}, [("t", 0, 0), ("t", 1, "0.0000000001")])
    assert reference_multigraph(sc) == [(0, 1, 0, Fraction(1))]
    check_agreement(sc)


def test_many_decimal_places_in_the_thesis_diamond() -> None:
    """The AIBO diamond with one coordinate written to 1e-7 mm keeps all its edges."""
    presets = pytest.importorskip("formation_env.presets")
    base = presets.preset("aibo-diamond")
    first, *rest = base.robots
    moved = Robot(first.name, first.type, (first.position[0] + Decimal("1e-7"), first.position[1]))
    sc = base.with_changes(formation=Formation((moved, *rest)))
    assert len(reference_multigraph(sc)) == len(reference_multigraph(base)) == 7
    check_agreement(sc)


@pytest.mark.parametrize("pan", ["[45.00000000000000001, 90]", "[0, 44.99999999999999999]"])
def test_angle_bound_with_many_digits_next_to_45(pan: str) -> None:
    """A bound 1e-17 degrees off 45 still leaves the robot at exactly 45 degrees out."""
    eye = sensor("eye", [("[0, 10]", "1")], [("[0, 0]", "0")], [(pan, "1")])
    sc = scenario({"t": RobotType((eye,))}, [("t", 0, 0), ("t", 1, 1)])
    assert reference_multigraph(sc) == []
    check_agreement(sc)


def test_occlusion_exactly_at_radius_does_not_block() -> None:
    """r2 is exactly 0.2 from the line r0-r1 (0.3 - 0.1): distance < radius fails, no occlusion."""
    sc = scenario(
        {"big": omni("0.2"), "small": omni()},
        [("small", "0.1", "0.1"), ("small", "0.7", "0.1"), ("big", "0.4", "0.3")],
    )
    assert (0, 1) in {(i, j) for i, j, _, _ in reference_multigraph(sc)}
    check_agreement(sc)


def test_occlusion_radius_zero_exactly_collinear() -> None:
    """r1 lies exactly on the segment r0-r2 (offsets 0.1, 0.1 and 0.3, 0.3 from decimals)."""
    sc = scenario({"t": omni()}, [("t", "0.1", "0"), ("t", "0.2", "0.1"), ("t", "0.4", "0.3")])
    pairs = {(i, j) for i, j, _, _ in reference_multigraph(sc)}
    assert (0, 2) not in pairs and (2, 0) not in pairs and (0, 1) in pairs
    check_agreement(sc)


def test_occlusion_needs_projection_strictly_inside() -> None:
    """A wide body beside the target's end does not block; one beside the middle does."""
    sc = scenario({"big": omni("1"), "t": omni()}, [("t", 0, 0), ("t", 2, 0), ("big", 2, "0.5")])
    pairs = {(i, j) for i, j, _, _ in reference_multigraph(sc)}
    assert (0, 1) in pairs
    sc = scenario({"big": omni("1"), "t": omni()}, [("t", 0, 0), ("t", 2, 0), ("big", 1, "0.9")])
    assert (0, 1) not in {(i, j) for i, j, _, _ in reference_multigraph(sc)}
    check_agreement(sc)


def test_no_legal_leader() -> None:
    blind = RobotType((sensor("s0", [("[0, 1]", "0")], [("[0, 0]", "0")], [("[0, 0]", "0")]),))
    sc = scenario({"t": blind}, [("t", 0, 0), ("t", 0, 5), ("t", 0, -5)])
    assert reference_select_leader(sc) is None
    check_agreement(sc)


def test_inf_cost_entry_is_absent_and_weights_apply() -> None:
    eye = sensor(
        "s0", [("[0, 2]", "inf"), ("[0, 5]", "0.3")], [("[-10, 10]", "0.1")], [("[0, 0]", "0.5")]
    )
    sc = scenario({"t": RobotType((eye,))}, [("t", 1, 0), ("t", 0, 0)], weights=("2", "0.5", "0"))
    assert reference_multigraph(sc) == [(1, 0, 0, Fraction(13, 20))]
    check_agreement(sc)


# --- random small scenarios --------------------------------------------------------------------


def tenths(lo: int, hi: int) -> st.SearchStrategy[Decimal]:
    """Integers or one-decimal values in [lo, hi]."""
    return st.one_of(
        st.integers(lo, hi).map(Decimal),
        st.integers(10 * lo, 10 * hi).map(lambda v: Decimal(v) / 10),
    )


def bracketed(draw: st.DrawFn, lo: Decimal, hi: Decimal) -> str:
    lo_closed, hi_closed = draw(st.booleans()), draw(st.booleans())
    if lo == hi:
        lo_closed = hi_closed = True
    return f"{'[' if lo_closed else '('}{lo}, {hi}{']' if hi_closed else ')'}"


COSTS = st.sampled_from(["0", "0.1", "0.2", "0.3", "0.15", "0.5", "1", "inf"])
EIGHTHS = st.integers(-5, 4).map(lambda k: Decimal(45 * k))
FRACTIONAL = st.sampled_from([Decimal(v) / 10 for v in range(-2250, 2251)])
WIDTHS = st.sampled_from([Decimal(v) / 10 for v in range(1, 3601)])


OCTANTS = {(1, 0): 0, (1, 1): 45, (0, 1): 90, (-1, 1): 135, (-1, 0): 180, (-1, -1): -135}
OCTANTS |= {(0, -1): -90, (1, -1): -45}


def exact_offsets(places: list[tuple[Decimal, Decimal]]) -> tuple[list[Decimal], list[Decimal]]:
    """Bearings that are multiples of 45 and distances that are exact decimals, between places."""
    bearings, distances = set(), set()
    for xi, yi in places:
        for xj, yj in places:
            dx, dy = xj - xi, yj - yi
            if dx == dy == 0:
                continue
            if dx == 0 or dy == 0 or abs(dx) == abs(dy):
                sign = (dx > 0) - (dx < 0), (dy > 0) - (dy < 0)
                bearings.add(Decimal(OCTANTS[sign]))
            squared = dx * dx + dy * dy
            root = squared.sqrt().quantize(Decimal("0.1"))
            if root * root == squared:
                distances.add(root)
    return sorted(bearings), sorted(distances)


@st.composite
def sensors(
    draw: st.DrawFn, name: str, bearings: list[Decimal], distances: list[Decimal]
) -> Sensor:
    """A sensor whose range ends often fall exactly on the formation's bearings and distances."""
    hit_distance = st.sampled_from(distances) if distances else tenths(0, 3)
    distance = []
    for _ in range(draw(st.integers(1, 2))):
        lo = draw(st.one_of(tenths(0, 3), hit_distance, st.just(Decimal(0))))
        if draw(st.integers(0, 5)) == 0:
            distance.append((f"{'[' if draw(st.booleans()) else '('}{lo}, inf)", draw(COSTS)))
        else:
            hi = draw(st.one_of(hit_distance, st.just(lo + draw(tenths(0, 4)))))
            distance.append((bracketed(draw, lo, max(lo, hi)), draw(COSTS)))
    fovs = []
    for _ in range(draw(st.integers(1, 2))):
        f_lo, f_hi = -draw(tenths(0, 40)), draw(tenths(0, 40))
        fovs.append((f_lo, f_hi, bracketed(draw, f_lo, f_hi)))
    hit_angle = st.sampled_from(bearings) if bearings else EIGHTHS
    lower_end = st.one_of(FRACTIONAL, hit_angle, EIGHTHS)
    upper_end = st.one_of(hit_angle, hit_angle, EIGHTHS, FRACTIONAL)
    pans = []
    for _ in range(draw(st.integers(1, 2))):
        # Aim the ends of P + F (with the first field of view) at the chosen angles.
        f_lo, f_hi, _ = fovs[0]
        lower = draw(lower_end) - draw(st.sampled_from([0, 0, 360]))
        upper = draw(upper_end) + draw(st.sampled_from([0, 0, 360]))
        while upper - f_hi < lower - f_lo:
            upper += 360
        pans.append((bracketed(draw, lower - f_lo, upper - f_hi), draw(COSTS)))
    fov_rows = [(text, draw(COSTS)) for _, _, text in fovs]
    return sensor(name, distance, fov_rows, pans)


MARKER_COSTS = st.dictionaries(st.sampled_from(["red", "blue"]), COSTS, max_size=2)


@st.composite
def extended(draw: st.DrawFn, sc: Scenario) -> Scenario:
    """``sc`` with random extensions: markers and their costs, reverse, can_lead, lead costs."""
    types = {}
    for name, kind in sc.robot_types.items():
        sensors = tuple(
            dataclasses.replace(s, marker_costs=draw(MARKER_COSTS)) for s in kind.sensors
        )
        types[name] = dataclasses.replace(
            kind,
            sensors=sensors,
            reverse=draw(st.booleans()),
            can_lead=draw(st.booleans()),
            lead_cost=Decimal(draw(st.sampled_from(["0", "0.1", "0.15", "2"]))),
        )
    first = sc.robots[0].type
    if not any(types[r.type].can_lead for r in sc.robots):
        types[first] = dataclasses.replace(types[first], can_lead=True)
    marker = st.sampled_from([None, "red", "blue"])
    weight = Decimal(draw(st.sampled_from(["1", "1", "0.5", "2", "0"])))
    return sc.with_changes(
        robot_types=types,
        formation=tuple(dataclasses.replace(r, marker=draw(marker)) for r in sc.robots),
        attribute_weights=dataclasses.replace(sc.attribute_weights, marker=weight),
    )


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    coordinate = st.one_of(st.integers(-2, 2).map(Decimal), tenths(-1, 1))
    places = draw(st.lists(st.tuples(coordinate, coordinate), min_size=2, max_size=7, unique=True))
    bearings, distances = exact_offsets(places)
    types = {}
    for t in range(draw(st.integers(1, 2))):
        count = draw(st.integers(1, 3))
        radius = draw(st.sampled_from(["0", "0", "0.1", "0.2", "0.3", "0.5", "1"]))
        kinds = tuple(draw(sensors(f"s{k}", bearings, distances)) for k in range(count))
        types[f"t{t}"] = RobotType(kinds, Decimal(radius))
    robots = [(draw(st.sampled_from(sorted(types))), x, y) for x, y in places]
    weight = st.sampled_from(["1", "1", "0.5", "2", "0"])
    return scenario(types, robots, (draw(weight), draw(weight), draw(weight)))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_random_scenarios_agree(sc: Scenario) -> None:
    check_agreement(sc)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios().flatmap(extended))
def test_random_scenarios_with_extensions_agree(sc: Scenario) -> None:
    check_agreement(sc)


@st.composite
def large_scenarios(draw: st.DrawFn) -> Scenario:
    """65-72 robots on a 0.1 grid: past the sizes where the fast code switches to k-d trees."""
    coordinate = tenths(-3, 3)
    places = draw(
        st.lists(st.tuples(coordinate, coordinate), min_size=65, max_size=72, unique=True)
    )
    bearings, distances = exact_offsets(places)
    types = {}
    for t in range(draw(st.integers(1, 2))):
        count = draw(st.integers(1, 2))
        radius = draw(st.sampled_from(["0", "0.1", "0.2", "0.3"]))
        kinds = tuple(draw(sensors(f"s{k}", bearings, distances)) for k in range(count))
        types[f"t{t}"] = RobotType(kinds, Decimal(radius))
    return scenario(types, [(draw(st.sampled_from(sorted(types))), x, y) for x, y in places])


@settings(
    max_examples=5,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(large_scenarios())
def test_random_large_scenarios_agree(sc: Scenario) -> None:
    check_agreement(sc, leaders=[0, len(sc.robots) // 2, len(sc.robots) - 1])


@settings(
    max_examples=5,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(large_scenarios().flatmap(extended))
def test_random_large_scenarios_with_extensions_agree(sc: Scenario) -> None:
    check_agreement(sc, leaders=[0, len(sc.robots) // 2, len(sc.robots) - 1])


@st.composite
def arc_end_scenarios(draw: st.DrawFn) -> Scenario:
    """Robots on the integer grid; one sensor's P + F ends exactly on one of their bearings."""
    coordinate = st.integers(-2, 2).map(Decimal)
    sx, sy = draw(st.sampled_from(sorted(OCTANTS)))
    places = [(Decimal(0), Decimal(0)), (Decimal(sx), Decimal(sy))]
    others = st.lists(st.tuples(coordinate, coordinate), max_size=2, unique=True)
    places += [p for p in draw(others) if p not in places]
    bearings, _ = exact_offsets(places)
    exact = draw(st.sampled_from(bearings)) + 360 * draw(st.integers(-1, 1))
    width = draw(WIDTHS)
    lower, upper = (exact - width, exact) if draw(st.booleans()) else (exact, exact + width)
    f_lo, f_hi = -draw(tenths(0, 40)), draw(tenths(0, 40))
    fov = bracketed(draw, f_lo, f_hi)
    pan = bracketed(draw, lower - f_lo, max(lower - f_lo, upper - f_hi))
    eye = sensor("s0", [("[0, inf)", "0")], [(fov, "0.1")], [(pan, "0.2")])
    return scenario({"t": RobotType((eye,))}, [("t", x, y) for x, y in places])


@settings(max_examples=100, deadline=None)
@given(arc_end_scenarios())
def test_random_arc_ends_on_exact_bearings_agree(sc: Scenario) -> None:
    check_agreement(sc)
