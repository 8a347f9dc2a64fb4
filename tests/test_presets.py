from __future__ import annotations

import dataclasses
import math
from decimal import Decimal

import pytest

from formation_env.errors import ScenarioError
from formation_env.intervals import Interval
from formation_env.presets import (
    GENERATORS,
    ROBOT_TYPES,
    describe,
    preset,
    preset_names,
    robot_type,
)
from formation_env.scenario import Scenario
from formation_env.scenario_io import scenario_from_text, scenario_to_dict, scenario_to_yaml

FIXED = [n for n in preset_names() if not n.startswith(tuple(GENERATORS))]


def points(scenario: Scenario) -> list[tuple[float, float]]:
    return [(float(r.position[0]), float(r.position[1])) for r in scenario.robots]


def bearing(scenario: Scenario, source: str, target: str) -> float:
    (x0, y0), (x1, y1) = (
        scenario.robots[scenario.formation.index(n)].position for n in (source, target)
    )
    return math.degrees(math.atan2(float(y1 - y0), float(x1 - x0)))


def nearest_distances(scenario: Scenario) -> list[float]:
    ps = points(scenario)
    return [min(math.dist(p, q) for j, q in enumerate(ps) if j != i) for i, p in enumerate(ps)]


def test_fixed_presets_are_listed() -> None:
    expected = {"aibo-diamond", "aibo-triangle", "triangle-7", "square-8", "stairs-9"}
    for shape in ("triangle-7", "square-8", "stairs-9"):
        expected |= {f"{shape}-type{k}" for k in range(1, 5)}
    expected |= {"square-8-mixed", "stairs-9-mixed", "stairs-9-type4-printed"}
    expected -= {"square-8-type2"}  # no legal control graph exists: see the presets docstring
    assert set(FIXED) == expected
    assert "grid-16-type4" in preset_names()


@pytest.mark.parametrize("name", preset_names())
def test_preset_round_trips_through_yaml(name: str) -> None:
    scenario = preset(name)
    assert scenario.name == name
    assert scenario.length_unit == "mm"
    assert scenario.description
    assert set(scenario.robot_types) == {r.type for r in scenario.robots}
    again = scenario_from_text(scenario_to_yaml(scenario))
    assert scenario_to_dict(again) == scenario_to_dict(scenario)
    assert again.formation == scenario.formation


@pytest.mark.parametrize("name", preset_names())
def test_describe_is_one_line(name: str) -> None:
    text = describe(name)
    assert text and "\n" not in text


@pytest.mark.parametrize(
    "name", [n for n in FIXED if n.split("-")[0] in ("triangle", "square", "stairs")]
)
def test_section_5_3_presets_are_reconstructions(name: str) -> None:
    scenario = preset(name)
    assert "reconstruction" in scenario.description
    assert scenario.names == tuple(f"r{i}" for i in range(len(scenario.robots)))


def test_aibo_diamond_matches_format_document() -> None:
    scenario = preset("aibo-diamond")
    assert scenario.leader is None
    assert [(r.name, r.type, r.position) for r in scenario.robots] == [
        ("Gavri", "aibo", (Decimal("651.04"), Decimal("-236.96"))),
        ("Ubu", "aibo", (Decimal("393.92"), Decimal("69.46"))),
        ("Poli", "aibo", (Decimal("257.12"), Decimal("-306.42"))),
        ("Shayke", "aibo", (Decimal("0"), Decimal("0"))),
    ]
    (gx, gy), (sx, sy) = points(scenario)[0], points(scenario)[3]
    assert math.hypot(gx - sx, gy - sy) == pytest.approx(692.82, abs=0.01)
    assert bearing(scenario, "Shayke", "Ubu") == pytest.approx(10, abs=0.01)
    assert bearing(scenario, "Shayke", "Gavri") == pytest.approx(-20, abs=0.01)
    assert bearing(scenario, "Shayke", "Poli") == pytest.approx(-50, abs=0.01)


def test_aibo_diamond_yaml_matches_format_document() -> None:
    data = scenario_to_dict(preset("aibo-diamond"))
    assert data["robot_types"] == {
        "aibo": {
            "radius": 150,
            "sensors": [
                {
                    "name": "head",
                    "distance": [{"range": "[200, 1500]", "cost": 0.4}],
                    "field_of_view": [{"range": "[-35, 35]", "cost": 0.5}],
                    "pan": [
                        {"range": "[-90, -40)", "cost": 0.7},
                        {"range": "[-40, 40]", "cost": 0.2},
                        {"range": "(40, 90]", "cost": 0.7},
                    ],
                }
            ],
        }
    }


def test_aibo_triangle_geometry() -> None:
    scenario = preset("aibo-triangle")
    assert scenario.names == ("Gavri", "Poli", "Shayke")
    gavri, poli, shayke = points(scenario)
    assert shayke == (0.0, 0.0)
    for a, b in ((gavri, poli), (gavri, shayke), (poli, shayke)):
        assert math.dist(a, b) == pytest.approx(350, abs=0.02)
    assert bearing(scenario, "Shayke", "Gavri") == pytest.approx(-20, abs=0.01)
    assert bearing(scenario, "Shayke", "Poli") == pytest.approx(-80, abs=0.01)
    assert gavri[0] > poli[0]


def test_robot_types_follow_thesis_tables() -> None:
    assert set(ROBOT_TYPES) == {"type1", "type2", "type3", "type4", "type4-printed", "aibo"}
    (sensor,) = robot_type("type1").sensors
    assert [(str(e.range), e.cost) for e in sensor.field_of_view.entries] == [
        ("[-30, 30]", Decimal("0.2")),
        ("(30, 50]", Decimal("0.4")),
        ("[-50, -30)", Decimal("0.4")),
    ]
    assert [str(e.range) for e in robot_type("type3").sensors[0].pan.entries] == [
        "[-90, -5)",
        "[-5, 5]",
        "(5, 90]",
    ]
    assert robot_type("type2").sensors[0].distance.entries[0].cost == 0
    printed = robot_type("type4-printed")  # Table 5.8 as printed, the thesis's frame
    assert [str(s.pan.entries[0].range) for s in printed.sensors] == [
        "[0, 10]",
        "[-180, -170]",
        "[-82, -72]",
        "[-36, -26]",
        "[36, 46]",
        "[72, 82]",
        "[108, 118]",
        "[114, 124]",
    ]
    type4 = robot_type("type4")  # mirrored into the format's frame, positive to the left
    assert [s.name for s in type4.sensors] == [f"s{k}" for k in range(1, 9)]
    for mirrored, original in zip(type4.sensors, printed.sensors, strict=True):
        m, o = mirrored.pan.entries[0].range, original.pan.entries[0].range
        if o.lo == -180:  # -180 is no angle of the format: [-180, -170] is [170, 180]
            assert (m.lo, m.hi) == (170, 180)
        else:
            assert (m.lo, m.hi, m.lo_closed, m.hi_closed) == (
                -o.hi,
                -o.lo,
                o.hi_closed,
                o.lo_closed,
            )
        assert mirrored.field_of_view == original.field_of_view  # symmetric: unchanged
    for s in type4.sensors:
        assert [(e.range, e.cost) for e in s.distance.entries] == [
            (Interval.parse("[0, 400]", "r"), Decimal("0.1")),
            (Interval.parse("(400, 900]", "r"), Decimal("0.2")),
        ]
        assert s.pan.entries[0].cost == Decimal("0.1")
    assert robot_type("aibo").radius == 150
    assert robot_type("type1").radius == 100


def test_mixed_teams_follow_thesis() -> None:
    square = preset("square-8-mixed")
    assert [r.type for r in square.robots] == [
        "type1", "type2", "type1", "type3", "type2", "type1", "type2", "type2"
    ]  # fmt: skip
    stairs = preset("stairs-9-mixed")
    assert [r.type for r in stairs.robots] == [
        "type2", "type1", "type2", "type3", "type1", "type2", "type3", "type2", "type4"
    ]  # fmt: skip


def test_bare_section_5_3_names() -> None:
    assert {r.type for r in preset("triangle-7").robots} == {"type3"}
    assert {r.type for r in preset("square-8").robots} == {"type1"}
    assert {r.type for r in preset("stairs-9").robots} == {"type4"}
    assert preset("triangle-7").formation == preset("triangle-7-type3").formation


@pytest.mark.parametrize(
    ("name", "count", "longest"),
    [("triangle-7", 7, 300), ("square-8", 8, 300), ("stairs-9", 9, 300)],
)
def test_section_5_3_geometry(name: str, count: int, longest: float) -> None:
    scenario = preset(name)
    assert len(scenario.robots) == count
    ps = points(scenario)
    assert max(ps, key=lambda p: p[0]) == ps[0]  # r0 is (one of) the frontmost
    for distance in nearest_distances(scenario):
        assert 100 < distance <= longest + 0.02  # inside every type's distance ranges


def test_square_8_goes_around_the_perimeter() -> None:
    ps = points(preset("square-8"))
    for a, b in zip(ps, ps[1:] + ps[:1], strict=True):
        assert math.dist(a, b) == pytest.approx(300)
    xs, ys = {p[0] for p in ps}, {p[1] for p in ps}
    assert len(xs) == len(ys) == 3
    assert ((sum(xs) / 3), (sum(ys) / 3)) not in ps


@pytest.mark.parametrize("kind", list(GENERATORS))
@pytest.mark.parametrize("count", [1, 2, 5, 9, 10])
@pytest.mark.parametrize("spacing", [250, 400, 512.5])
def test_generators_give_count_robots_at_spacing(kind: str, count: int, spacing: float) -> None:
    scenario = GENERATORS[kind](count, spacing=spacing, robot_type="type2")
    assert len(scenario.robots) == count
    assert len(set(scenario.formation.robots)) == count
    assert len({r.position for r in scenario.robots}) == count
    assert {r.type for r in scenario.robots} == {"type2"}
    assert set(scenario.robot_types) == {"type2"}
    assert scenario.names == tuple(f"r{i}" for i in range(count))
    for value in (v for r in scenario.robots for v in r.position):
        assert value == round(value, 2)
    if count > 1:
        for distance in nearest_distances(scenario):
            assert distance == pytest.approx(spacing, abs=0.02)
    assert points(scenario)[0][0] == max(x for x, _ in points(scenario))


def test_generator_shapes() -> None:
    line = points(GENERATORS["line"](3, spacing=200))
    assert line == [(0.0, 200.0), (0.0, 0.0), (0.0, -200.0)]
    column = points(GENERATORS["column"](3, spacing=200))
    assert column == [(0.0, 0.0), (-200.0, 0.0), (-400.0, 0.0)]
    grid = points(GENERATORS["grid"](5, spacing=200))
    assert grid == [(0.0, 200.0), (0.0, 0.0), (0.0, -200.0), (-200.0, 200.0), (-200.0, 0.0)]
    wedge = points(GENERATORS["wedge"](5, spacing=200))
    assert wedge[0] == (0.0, 0.0)
    assert wedge[1][1] > 0 > wedge[2][1] and wedge[1][0] == wedge[2][0] < 0
    assert wedge[3][1] > wedge[1][1] and wedge[4][1] < wedge[2][1]
    diamond = points(GENERATORS["diamond"](9, spacing=200))
    assert diamond[0] == (0.0, 0.0)
    assert sorted(x for x, _ in diamond)[0] == pytest.approx(-2 * 200 * math.sqrt(2), abs=0.01)
    assert [y for _, y in diamond[1:3]] == pytest.approx([141.42, -141.42])


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_generators_reject_a_spacing_that_overlaps_bodies(kind) -> None:
    GENERATORS[kind](9, spacing=200)  # type4 bodies (radius 100 mm) touch: fine
    with pytest.raises(ScenarioError, match=r"^spacing: 199.9 mm is less than two type4 radii"):
        GENERATORS[kind](9, spacing=199.9)


def test_generated_preset_names() -> None:
    scenario = preset("grid-100-type4")
    assert len(scenario.robots) == 100
    assert {r.type for r in scenario.robots} == {"type4"}
    assert scenario.robots[-1].position == (Decimal(-3150), Decimal(-1575))
    assert preset("grid-100").formation == scenario.formation
    assert preset("grid-100").name == "grid-100"
    assert {r.type for r in preset("line-3-type1").robots} == {"type1"}


@pytest.mark.parametrize(
    ("kwargs", "field", "shown"),
    [
        ({"count": 0}, "count", "0"),
        ({"count": -3}, "count", "-3"),
        ({"count": 2.5}, "count", "2.5"),
        ({"count": True}, "count", "True"),
        ({"count": 3, "spacing": 0}, "spacing", "0"),
        ({"count": 3, "spacing": -1.5}, "spacing", "-1.5"),
        ({"count": 3, "spacing": float("nan")}, "spacing", "nan"),
        ({"count": 3, "robot_type": "type9"}, "robot_type", "type9"),
    ],
)
@pytest.mark.parametrize("kind", list(GENERATORS))
def test_bad_generator_arguments(
    kind: str, kwargs: dict[str, object], field: str, shown: str
) -> None:
    with pytest.raises(ScenarioError) as info:
        GENERATORS[kind](**kwargs)
    assert info.value.field == field
    assert shown in str(info.value)


@pytest.mark.parametrize("name", ["nope", "grid", "grid-x", "grid-4-type9", "square-8-type5", ""])
def test_unknown_preset_names(name: str) -> None:
    with pytest.raises(ScenarioError) as info:
        preset(name)
    assert info.value.field == "preset"
    assert "aibo-diamond" in str(info.value) and "grid-16-type4" in str(info.value)
    with pytest.raises(ScenarioError):
        describe(name)


def test_generated_name_with_zero_count() -> None:
    with pytest.raises(ScenarioError) as info:
        preset("grid-0")
    assert info.value.field == "count"


def test_unknown_robot_type() -> None:
    with pytest.raises(ScenarioError) as info:
        robot_type("type9")
    assert info.value.field == "robot_type"
    assert "type9" in str(info.value)


def test_only_the_staircase_of_type4_depends_on_the_angle_convention() -> None:
    """Mirroring every table leaves each symmetric formation's graph the same up to the
    mirrored sensor; the staircase of type4 robots gets another leader."""
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.multigraph import monitoring_multigraph

    def targets(name: str) -> tuple[object, ...]:
        g = control_graph(monitoring_multigraph(preset(name)))
        return g.leader, g.target

    assert targets("stairs-9-type4") != targets("stairs-9-type4-printed")
    assert targets("stairs-9-type4")[0] == 4 and targets("stairs-9-type4-printed")[0] == 3
    for shape in ("triangle-7", "square-8"):
        mirrored = preset(f"{shape}-type4")
        printed = dataclasses.replace(mirrored, robot_types={"type4": robot_type("type4-printed")})
        a = control_graph(monitoring_multigraph(mirrored))
        b = control_graph(monitoring_multigraph(printed))
        assert (a.leader, a.target) == (b.leader, b.target)


def test_a_preset_name_must_be_a_string() -> None:
    with pytest.raises(ScenarioError, match=r"^preset: expected a preset name, got 3"):
        preset(3)  # type: ignore[arg-type]
