"""The monitoring multi-graph: brackets, wrapping, exact geometry and occlusion."""

from __future__ import annotations

from fractions import Fraction

import pytest

from formation_env.graphs import monitoring_multigraph, multigraph_to_networkx
from formation_env.scenario_io import scenario_from_dict


def pair(distance, fov, pan, target, *, unit="mm", source=(0, 0), weights=None, radius=0, extra=()):
    """A scenario where robot F at ``source`` may see robot T at ``target``."""

    def rows(table):
        return [{"range": r, "cost": c} for r, c in table]

    data = {
        "name": "pair",
        "length_unit": unit,
        "robot_types": {
            "t": {
                "radius": radius,
                "sensors": [
                    {
                        "name": "s",
                        "distance": rows(distance),
                        "field_of_view": rows(fov),
                        "pan": rows(pan),
                    }
                ],
            }
        },
        "robots": [
            {"name": "T", "type": "t", "position": list(target)},
            {"name": "F", "type": "t", "position": list(source)},
            *({"name": f"X{i}", "type": "t", "position": list(p)} for i, p in enumerate(extra)),
        ],
    }
    if weights:
        data["attribute_weights"] = weights
    return scenario_from_dict(data)


def weight(scenario, source="F", target="T"):
    found = [
        e.weight
        for e in monitoring_multigraph(scenario).edges()
        if (e.source, e.target) == (source, target)
    ]
    return found[0] if found else None


WIDE = [("[-180, 180]", 0)]
ANY = [("[0, 10000]", 0)]


@pytest.mark.parametrize(
    ("range_", "expected"),
    [
        ("[0, 500]", Fraction(1)),
        ("[0, 500)", None),
        ("[500, 600]", Fraction(1)),
        ("(500, 600]", None),
    ],
)
def test_distance_brackets_hit_exactly(range_, expected):
    # (300, 400) is exactly 500 mm away.
    assert weight(pair([(range_, 1)], WIDE, [("[0, 0]", 0)], (300, 400))) == expected


@pytest.mark.parametrize(
    ("range_", "expected"), [("[0, 0.5]", Fraction(1, 10)), ("[0, 0.5)", None)]
)
def test_distance_exact_where_binary_floats_miss(range_, expected):
    # 0.4 - 0.1 is 0.30000000000000004 in floats; exactly, the distance is 0.5 m.
    assert (0.4 - 0.1) ** 2 + 0.4**2 > 0.25
    scenario = pair([(range_, 0.1)], WIDE, [("[0, 0]", 0)], (0.4, 0.4), unit="m", source=(0.1, 0))
    assert weight(scenario) == expected


@pytest.mark.parametrize(
    ("fov", "expected"), [("[-45, 45]", Fraction(1)), ("[-45, 45)", None), ("(45, 90]", None)]
)
def test_bearing_brackets_exact_where_binary_floats_miss(fov, expected):
    # The offset is exactly (0.2, 0.2): a bearing of exactly 45 degrees. In floats
    # 0.3 - 0.1 = 0.19999999999999998 and atan2 gives slightly more than 45.
    import math

    assert math.degrees(math.atan2(0.2, 0.3 - 0.1)) > 45
    scenario = pair(ANY, [(fov, 1)], [("[0, 0]", 0)], (0.3, 0.2), unit="m", source=(0.1, 0))
    assert weight(scenario) == expected


def test_pan_plus_field_of_view_closes_only_where_both_ends_close():
    # P + F = [-40 + -5, 40 + 5) = [-45, 45): +45 is outside, -45 inside.
    fov, pan = [("[-5, 5)", 0.5)], [("[-40, 40]", 0.2)]
    assert weight(pair(ANY, fov, pan, (100, 100))) is None
    assert weight(pair(ANY, fov, pan, (100, -100))) == Fraction(7, 10)


@pytest.mark.parametrize(
    ("target", "expected"),
    [
        ((-100, 0), True),
        ((-100, -17.6327), True),
        ((-100, 17.6327), True),
        ((-100, -36.3970), False),
        ((100, 0), False),
    ],
)
def test_pan_range_wraps_past_180(target, expected):
    # Pan [160, 195] with field of view [0, 0] covers bearings 160..180 and -180..-165.
    # (-100, 17.6327) is at about 170 deg; (-100, -17.6327) at about -170 (= 190);
    # (-100, -36.397) at about -160 (= 200, outside).
    scenario = pair(ANY, [("[0, 0]", 0)], [("[160, 195]", 0.1)], target)
    assert (weight(scenario) is not None) is expected


def test_straight_behind_is_180_not_minus_180():
    assert weight(pair(ANY, [("[0, 0]", 0)], [("[180, 180]", 0.1)], (-500, 0))) == Fraction(1, 10)
    assert weight(pair(ANY, [("[0, 0]", 0)], [("[-180, -180]", 0.1)], (-500, 0))) == Fraction(1, 10)


def test_cheapest_option_wins_and_attribute_weights_apply():
    fov = [("[-90, 90]", 0.5), ("[-10, 10]", 0.1)]
    pan = [("[-90, 90]", 0.3), ("[-5, 5]", 0.2)]
    scenario = pair(
        [("[0, 1000]", 0.4)], fov, pan, (500, 0), weights={"distance": 2, "field_of_view": 0.5}
    )
    assert weight(scenario) == Fraction(2 * 4, 10) + Fraction(1, 2) * Fraction(1, 10) + Fraction(
        2, 10
    )


def test_infinite_cost_is_as_if_absent():
    scenario = pair([("[0, 1000]", "inf")], WIDE, [("[0, 0]", 0)], (500, 0))
    assert weight(scenario) is None


def test_occlusion_by_a_robot_exactly_on_the_sight_line():
    blocked = pair(ANY, WIDE, [("[0, 0]", 0)], (0.3, 0.3), unit="m", extra=[(0.1, 0.1)])
    assert weight(blocked) is None and weight(blocked, "T", "F") is None
    aside = pair(ANY, WIDE, [("[0, 0]", 0)], (0.3, 0.3), unit="m", extra=[(0.1, 0.1001)])
    assert weight(aside) == 0


def test_occlusion_requires_strictly_between():
    beyond = pair(ANY, WIDE, [("[0, 0]", 0)], (300, 0), extra=[(400, 0)], radius=50)
    assert weight(beyond) == 0
    assert weight(beyond, "F", "X0") is None  # but T now hides X0 from F


@pytest.mark.parametrize(("offset", "blocked"), [(49, True), (50, False), (51, False)])
def test_occlusion_by_body_radius_is_strict(offset, blocked):
    scenario = pair(ANY, WIDE, [("[0, 0]", 0)], (1000, 0), extra=[(500, offset)], radius=50)
    assert (weight(scenario) is None) is blocked


def test_occlusion_can_be_switched_off():
    scenario = pair(ANY, WIDE, [("[0, 0]", 0)], (300, 0), extra=[(100, 0)])
    assert len(monitoring_multigraph(scenario, occlusion=False).edges()) > len(
        monitoring_multigraph(scenario).edges()
    )


def test_large_formations_use_the_same_semantics():
    # Above the dense limit the k-d tree path is used; compare with a copy forced dense.
    from formation_env.graphs import multigraph as module
    from formation_env.presets import grid

    scenario = grid(81, spacing=300, robot_type="type4")
    fast = monitoring_multigraph(scenario).edges()
    limit = module._DENSE_LIMIT
    module._DENSE_LIMIT = 10**6
    try:
        dense = monitoring_multigraph(scenario).edges()
    finally:
        module._DENSE_LIMIT = limit
    assert fast == dense and len(fast) > 0


def test_networkx_export_keeps_sensors_and_exact_weights():
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("aibo-diamond"))
    graph = multigraph_to_networkx(mg)
    assert graph.number_of_edges() == mg.num_edges
    assert graph["Shayke"]["Gavri"]["head"]["weight"] == Fraction(11, 10)
    assert graph.nodes["Shayke"]["pos"] == (0.0, 0.0)


def test_multigraph_repr_is_one_short_line():
    from formation_env.presets import preset

    mg = monitoring_multigraph(preset("square-8-mixed"))
    assert (
        repr(mg)
        == f"MonitoringMultigraph(scenario='square-8-mixed', robots=8, edges={mg.num_edges})"
    )
