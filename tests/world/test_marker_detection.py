"""Detection follows the target's colour as the tables say, and a world can follow the tables."""

from __future__ import annotations

import dataclasses
import math
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_env
from formation_env.core.teams import TeamBatch
from formation_env.envs.options import MARKER_PALETTE, resolve_options, team_markers
from formation_env.errors import ScenarioError
from formation_env.presets import preset
from formation_env.scenario import Scenario
from formation_env.world.config import DetectionModel
from formation_env.world.courses import course
from formation_env.world.detection import (
    CostTables,
    cost_of_rate,
    factor_of_cost,
    marker_factors,
    table_factors,
)
from formation_env.world.probe import detection_rates
from formation_env.world.sensing import marker_visibility

SURE = DetectionModel(base_probability=1.0, knee=10.0, bearing_noise=0.0, distance_noise=0.0)


def marked(costs: dict[str, str], markers: tuple[str | None, ...], weight: str = "1") -> Scenario:
    """The diamond with ``markers`` on its robots and ``costs`` on every head."""
    scenario = preset("aibo-diamond")
    robots = tuple(
        dataclasses.replace(r, marker=m)
        for r, m in zip(scenario.formation.robots, markers, strict=True)
    )
    types = {
        name: dataclasses.replace(
            t,
            sensors=tuple(
                dataclasses.replace(s, marker_costs={k: Decimal(v) for k, v in costs.items()})
                for s in t.sensors
            ),
        )
        for name, t in scenario.robot_types.items()
    }
    weights = dataclasses.replace(scenario.attribute_weights, marker=Decimal(weight))
    return dataclasses.replace(
        scenario,
        robot_types=types,
        formation=dataclasses.replace(scenario.formation, robots=robots),
        attribute_weights=weights,
    )


def probabilities(scenario: Scenario, detection: DetectionModel) -> np.ndarray:
    """Each follower's detection probability of its target at the start (NaN: leader)."""
    options = resolve_options(scenario, course("straight-6m"), None, 10, {"detection": detection})
    batch = TeamBatch(options, 1)
    batch.reset([0])
    readings = batch.readings
    p = np.where(batch.graphs.targets[0] >= 0, readings.probability[0], np.nan)
    assert readings.visible[0][batch.graphs.targets[0] >= 0].all()
    return p


def test_the_mapping_goes_both_ways() -> None:
    assert factor_of_cost(0.0) == 1.0
    assert factor_of_cost(math.inf) == 0.0
    assert cost_of_rate(0.0) == math.inf
    for cost in (0.0, 0.1, 0.7, 3.0):
        assert cost_of_rate(factor_of_cost(cost)) == pytest.approx(cost)


def test_a_marker_cost_scales_detection_by_exp_of_minus_its_weighted_cost() -> None:
    scenario = marked({"red": "0.5", "blue": "inf"}, ("red", "blue", "red", None), weight="2")
    p = probabilities(scenario, SURE)
    graph_targets = TeamBatch(
        resolve_options(scenario, course("straight-6m"), None, 10, {"detection": SURE}), 1
    ).graphs.targets[0]
    for i, t in enumerate(graph_targets):
        if t < 0:
            continue
        marker = scenario.formation.robots[t].marker
        expected = {"red": math.exp(-1.0), "blue": 0.0, None: 1.0}[marker]
        assert p[i] == pytest.approx(expected)


def test_marker_visibility_is_keyed_by_colour_and_checked() -> None:
    scenario = marked({}, ("red", "blue", "red", "blue"))
    p = probabilities(scenario, dataclasses.replace(SURE, marker_visibility={"red": 0.25}))
    targets = TeamBatch(
        resolve_options(scenario, course("straight-6m"), None, 10, {"detection": SURE}), 1
    ).graphs.targets[0]
    for i, t in enumerate(targets):
        if t >= 0:
            colour = scenario.formation.robots[t].marker
            assert p[i] == pytest.approx(0.25 if colour == "red" else 1.0)
    with pytest.raises(ScenarioError) as info:
        formation_env.parallel_env(
            scenario=scenario, detection=DetectionModel(marker_visibility={"green": 0.5})
        )
    assert str(info.value).startswith("detection.marker_visibility:")
    assert "['blue', 'red']" in str(info.value)


def test_unmarked_robots_keep_the_palette_colours_and_no_marker_cost() -> None:
    scenario = marked({"orange": "inf"}, (None, None, None, None))
    colours = team_markers(scenario)
    table = marker_factors(scenario, np.ones(len(colours)))
    assert (table == 1.0).all()  # the graph adds no cost to unmarked robots: nor does the world


def test_the_default_visibility_is_the_palette_by_robot_id() -> None:
    scenario = preset("aibo-diamond")
    options = resolve_options(scenario, course("straight-6m"), None, 10, {})
    colours = team_markers(scenario)
    got = marker_visibility(options.detection, colours)
    assert got.tolist() == [MARKER_PALETTE[i][1] for i in range(len(colours))]


def brute_factor(scenario: Scenario, robot: int, sensor: int, d_m: float, a: float, p: float):
    """exp(-(w_d c_d + w_f c_f + w_p c_p)) from the scenario's rows, by Interval membership."""
    s = scenario.robot_type(robot).sensors[sensor]
    w = scenario.attribute_weights
    unit = {"mm": 1e3, "cm": 1e2, "m": 1.0}[scenario.length_unit]
    total = 0.0
    for table, value, weight in (
        (s.distance, d_m * unit, w.distance),
        (s.field_of_view, math.degrees(a), w.field_of_view),
        (s.pan, math.degrees(p), w.pan),
    ):
        costs = [float(e.cost) for e in table.entries if value in e.range]
        if not costs or min(costs) == math.inf:
            return 0.0
        total += float(weight) * min(costs)
    return math.exp(-total)


@settings(max_examples=60, deadline=None)
@given(
    d=st.floats(0.0, 2.0),
    a=st.floats(-1.0, 1.0),
    p=st.floats(-1.7, 1.7),
    robot=st.integers(0, 3),
)
def test_table_factors_match_the_rows_by_brute_force(d, a, p, robot) -> None:
    scenario = preset("aibo-diamond")
    got = table_factors(CostTables.of(scenario), robot, 0, d, a, p)
    assert float(got) == pytest.approx(brute_factor(scenario, robot, 0, d, a, p), abs=1e-12)


def test_a_world_built_from_the_costs_detects_as_the_tables_say() -> None:
    scenario = preset("aibo-diamond")
    model = dataclasses.replace(SURE, from_costs=True)
    p = probabilities(scenario, model)
    plain = probabilities(scenario, SURE)
    options = resolve_options(scenario, course("straight-6m"), None, 10, {"detection": model})
    batch = TeamBatch(options, 1)
    batch.reset([0])
    g = batch.graphs
    positions = batch.world.positions[0]
    for i, t in enumerate(g.targets[0]):
        if t < 0:
            continue
        dx, dy = positions[t] - positions[i]
        heading = batch.world.headings[0, i]
        pan = batch.pans[0, i]
        bearing = math.atan2(dy, dx) - heading
        axis = math.remainder(bearing - pan, 2 * math.pi)
        want = brute_factor(scenario, i, int(g.sensors[0, i]), math.hypot(dx, dy), axis, pan)
        assert p[i] == pytest.approx(plain[i] * want)
        assert p[i] < plain[i]  # the diamond's tables cost something on every edge


def test_probe_measures_the_probability_and_repeats() -> None:
    scenario = marked({"red": "0.7"}, ("red", None, None, None))
    options = resolve_options(scenario, course("straight-6m"), None, 10, {"detection": SURE})
    grid = ([0.5, 1.0, 1.8], np.radians([-20.0, 0.0, 50.0]), np.radians([0.0, 95.0]))
    rates = detection_rates(options, "Ubu", "head", "Gavri", *grid, frames=400, seed=3)
    assert rates.shape == (3, 3, 2)
    assert np.isnan(rates[2]).all()  # beyond 1.5 m
    assert np.isnan(rates[:, 2]).all()  # outside the field of view
    assert np.isnan(rates[:, :, 1]).all()  # beyond the pan limits
    seen = rates[:2, :2, 0]
    assert np.abs(seen - math.exp(-0.7)).max() < 0.1
    again = detection_rates(options, "Ubu", "head", "Gavri", *grid, frames=400, seed=3)
    assert np.array_equal(rates, again, equal_nan=True)
    unmarked = detection_rates(options, "Ubu", "head", "Poli", *grid, frames=50, seed=3)
    assert (unmarked[:2, :2, 0] == 1.0).all()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"observer": "Nobody"}, "observer"),
        ({"target": "Ubu"}, "target"),
        ({"sensor": "tail"}, "sensor"),
        ({"frames": 0}, "frames"),
        ({"seed": -1}, "seed"),
        ({"distances": []}, "distances"),
        ({"angles": [math.nan]}, "angles"),
    ],
)
def test_probe_names_a_bad_argument(kwargs, field) -> None:
    options = resolve_options(preset("aibo-diamond"), course("straight-6m"), None, 10, {})
    args = {
        "observer": "Ubu",
        "sensor": "head",
        "target": "Gavri",
        "distances": [0.5],
        "angles": [0.0],
        "pans": [0.0],
        "frames": 5,
        "seed": 0,
    }
    args.update(kwargs)
    with pytest.raises(ScenarioError) as info:
        detection_rates(options, **args)
    assert str(info.value).startswith(f"{field}:")
