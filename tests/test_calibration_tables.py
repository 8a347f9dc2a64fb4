"""Measurement plan and table writing, with a synthetic probe in place of the world."""

from __future__ import annotations

import itertools
import math
from decimal import Decimal

import numpy as np
import pytest

from formation_env.calibration import calibrate
from formation_env.envs.options import team_markers
from formation_env.presets import preset
from formation_env.scenario import ATTRIBUTES, LENGTH_UNITS, CostEntry, Sensor, SensorTable
from formation_env.scenario_io import scenario_from_dict, scenario_to_dict

KNOWN_PAN = ("0.3", "0", "0.5")
"""Known pan costs of the AIBO's three pan rows (cheapest 0, as the convention puts it)."""
KNOWN_DISTANCE = "0.2"
KNOWN_MARKERS = {"pink": "0.4", "yellow": "0", "sky blue": "0.1", "orange": "0.25"}


def _known_sensor(sensor: Sensor) -> Sensor:
    pan = SensorTable(
        "pan",
        tuple(
            CostEntry(e.range, Decimal(c))
            for e, c in zip(sensor.pan.entries, KNOWN_PAN, strict=True)
        ),
    )
    distance = SensorTable(
        "distance",
        tuple(CostEntry(e.range, Decimal(KNOWN_DISTANCE)) for e in sensor.distance.entries),
    )
    fov = SensorTable(
        "field_of_view", tuple(CostEntry(e.range, 0) for e in sensor.field_of_view.entries)
    )
    markers = {k: Decimal(v) for k, v in KNOWN_MARKERS.items()}
    return Sensor(sensor.name, distance, fov, pan, markers)


def _cost(table: SensorTable, value: float) -> float:
    """The cheapest row containing ``value`` (scenario units), ``inf`` outside every row."""
    costs = [float(e.cost) for e in table.entries if Decimal(repr(float(value))) in e.range]
    return min(costs, default=math.inf)


def synthetic_probe(known: Sensor, colours: dict[str, str], metres: float):
    """A probe whose detection probability is exp(-cost) of the ``known`` tables, exactly."""
    calls = []

    def probe(options, observer, sensor, target, distances, angles, pans, *, frames, seed):
        calls.append((observer, sensor, target, seed))
        c_d = [_cost(known.distance, d / metres) for d in distances]
        c_f = [_cost(known.field_of_view, math.degrees(a)) for a in angles]
        c_p = [_cost(known.pan, math.degrees(p)) for p in pans]
        total = np.add.outer(np.add.outer(c_d, c_f), c_p)
        total += float(known.marker_costs.get(colours[target], 0))
        return np.round(np.exp(-total) * frames) / frames

    return probe, calls


def test_calibration_recovers_known_tables_through_the_measurement_plan():
    hand = preset("aibo-diamond")
    known = _known_sensor(hand.robot_types["aibo"].sensors[0])
    colours = dict(zip(hand.names, team_markers(hand), strict=True))
    probe, calls = synthetic_probe(known, colours, LENGTH_UNITS[hand.length_unit])
    result = calibrate(hand, frames=10**6, points=2, seed=7, probe=probe)
    # One call per colour; orange is only Gavri's (the first AIBO), so Ubu looks at it.
    assert [c[:3] for c in calls] == [
        ("Ubu", "head", "Gavri"),
        ("Gavri", "head", "Ubu"),
        ("Gavri", "head", "Poli"),
        ("Gavri", "head", "Shayke"),
    ]
    assert [c[3] for c in calls] == [7, 8, 9, 10]
    sensor = result.scenario.robot_types["aibo"].sensors[0]
    # Marker costs are fitted relative to the cheapest colour (yellow, 0): the level
    # of the others moves into distance.
    assert [str(e.cost) for e in sensor.pan.entries] == list(KNOWN_PAN)
    assert [str(e.cost) for e in sensor.field_of_view.entries] == ["0"]
    assert [str(e.cost) for e in sensor.distance.entries] == [KNOWN_DISTANCE]
    assert {k: str(v) for k, v in sensor.marker_costs.items()} == KNOWN_MARKERS
    assert [r.marker for r in result.scenario.robots] == list(team_markers(hand))
    assert result.scenario.attribute_weights.marker == 1
    assert result.kept == ()
    assert result.fits[("aibo", "head")].residual < 1e-4


def test_the_calibrated_scenario_is_a_scenario_file():
    hand = preset("aibo-diamond")
    known = _known_sensor(hand.robot_types["aibo"].sensors[0])
    colours = dict(zip(hand.names, team_markers(hand), strict=True))
    probe, _ = synthetic_probe(known, colours, LENGTH_UNITS[hand.length_unit])
    result = calibrate(hand, frames=1000, points=1, probe=probe)
    data = scenario_to_dict(result.scenario)
    assert scenario_from_dict(data) == result.scenario
    for table in ATTRIBUTES:
        for row in data["robot_types"]["aibo"]["sensors"][0][table]:
            assert Decimal(str(row["cost"])) == Decimal(str(row["cost"])).quantize(Decimal("0.001"))


def test_rows_that_cannot_be_probed_keep_their_cost():
    hand = preset("triangle-7-type1")
    sensor = hand.robot_types["type1"].sensors[0]
    open_row = CostEntry("(600, inf)", Decimal("1.5"))
    wide = Sensor(
        sensor.name,
        SensorTable("distance", (*sensor.distance.entries, open_row)),
        sensor.field_of_view,
        sensor.pan,
    )
    types = {"type1": hand.robot_types["type1"].__class__(sensors=(wide,), radius=100)}
    scenario = hand.with_changes(robot_types=types)

    def probe(options, observer, name, target, distances, angles, pans, *, frames, seed):
        return np.ones((len(distances), len(angles), len(pans)))

    result = calibrate(scenario, frames=50, points=1, probe=probe)
    last = len(wide.distance.entries) - 1
    assert result.kept == (("type1", sensor.name, "distance", last),)
    assert result.scenario.robot_types["type1"].sensors[0].distance.entries[last].cost == Decimal(
        "1.5"
    )
    assert math.isnan(result.fits[("type1", sensor.name)].distance[last])


@pytest.mark.parametrize("field", ["frames", "points", "seed"])
def test_bad_arguments_are_named(field):
    from formation_env.errors import ScenarioError

    with pytest.raises(ScenarioError, match=field):
        calibrate(preset("aibo-diamond"), **{field: -1})


def test_the_report_flags_a_row_whose_detection_varies_inside_its_bracket():
    from formation_env.calibration.diagnostics import SPREAD_HINT, same_graph, within_row
    from formation_env.calibration.report import MAPPING, report_json, report_markdown

    hand = preset("aibo-diamond")

    def fading(options, observer, name, target, distances, angles, pans, *, frames, seed):
        # Sure up to 0.6 m, then fading by e every 0.3 m: the AIBO's one distance row hides it.
        p = np.exp(-np.maximum(0.0, np.asarray(distances) - 0.6) / 0.3)
        return np.broadcast_to(p[:, None, None], (len(distances), len(angles), len(pans)))

    result = calibrate(hand, frames=10**5, points=3, probe=fading)
    measurement = result.measurements[0]
    spread = within_row(measurement, result.fits[("aibo", "head")])
    assert spread["distance"][0] > SPREAD_HINT
    assert np.nanmax(spread["pan"]) < 1e-3 and spread["field_of_view"][0] < 1e-3
    # Pan makes no difference, so every pan row costs the same and the graph keeps its shape.
    assert same_graph(result)
    text = report_markdown(result, None)
    assert MAPPING in text and "(varies)" in text and "## Control graph, calibrated" in text
    data = report_json(result, None)
    assert data["same_control_graph"] is True
    assert data["fits"][0]["pan"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_calibrate_takes_a_preset_name_or_file(tmp_path):
    from formation_env.scenario_io import save_scenario

    def sure(options, observer, name, target, distances, angles, pans, *, frames, seed):
        return np.ones((len(distances), len(angles), len(pans)))

    path = tmp_path / "diamond.yaml"
    save_scenario(preset("aibo-diamond"), path)
    by_name = calibrate("aibo-diamond", frames=10, points=1, probe=sure)
    by_file = calibrate(path, frames=10, points=1, probe=sure)
    assert by_name.scenario == by_file.scenario and by_name.original == preset("aibo-diamond")


def test_a_colour_the_sensor_cannot_see_stays_unseeable():
    hand = preset("aibo-diamond")
    head = hand.robot_types["aibo"].sensors[0]
    blind = Sensor(head.name, head.distance, head.field_of_view, head.pan, {"pink": "inf"})
    robots = [
        r.__class__(r.name, r.type, r.position, c)
        for r, c in zip(hand.robots, team_markers(hand), strict=True)
    ]
    scenario = hand.with_changes(
        robot_types={"aibo": hand.robot_types["aibo"].__class__(sensors=(blind,), radius=150)},
        formation=robots,
    )

    def probe(options, observer, name, target, distances, angles, pans, *, frames, seed):
        rate = 0.0 if target == "Ubu" else 1.0  # Ubu is pink
        return np.full((len(distances), len(angles), len(pans)), rate)

    result = calibrate(scenario, frames=50, points=1, probe=probe)
    costs = result.scenario.robot_types["aibo"].sensors[0].marker_costs
    assert costs["pink"] == Decimal("inf") and costs["yellow"] == 0


def test_split_cuts_every_finite_distance_row_into_equal_rows_that_tile_it():
    from formation_env.calibration.tables import split_distance_rows

    scenario = preset("aibo-diamond")
    assert split_distance_rows(scenario, 1) is scenario
    cut = split_distance_rows(scenario, 4)
    for name, robot_type in scenario.robot_types.items():
        for before, after in zip(robot_type.sensors, cut.robot_types[name].sensors, strict=True):
            assert after.field_of_view == before.field_of_view and after.pan == before.pan
            finite = [e for e in before.distance.entries if e.range.is_finite]
            assert len(after.distance.entries) == len(before.distance.entries) + 3 * len(finite)
            for row in finite:
                pieces = [e for e in after.distance.entries if e.range.lo in row.range]
                assert len(pieces) == 4 and all(p.cost == row.cost for p in pieces)
                assert pieces[0].range.lo == row.range.lo and pieces[-1].range.hi == row.range.hi
                assert pieces[0].range.lo_closed == row.range.lo_closed
                assert pieces[-1].range.hi_closed == row.range.hi_closed
                for a, b in itertools.pairwise(pieces):
                    assert a.range.hi == b.range.lo and not a.range.hi_closed and b.range.lo_closed
                # every value of the row lies in exactly one piece
                for x in np.linspace(float(row.range.lo), float(row.range.hi), 41):
                    value = Decimal(str(round(x, 6)))
                    inside = sum(value in p.range for p in pieces)
                    assert inside == (1 if value in row.range else 0)


def test_split_rows_reach_a_fade_inside_a_wide_row():
    result = calibrate(preset("aibo-diamond"), "blob-bursts", frames=100, points=2, split=4)
    rows = result.scenario.robot_types["aibo"].sensors[0].distance.entries
    assert len(rows) == 4
    costs = [float(e.cost) for e in rows]
    assert costs[0] < costs[2] < costs[3]  # blob-bursts fades past 0.6 m
    assert result.original == preset("aibo-diamond")
