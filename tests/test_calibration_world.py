"""Calibration through the world: a world built from known tables gives them back."""

from __future__ import annotations

import dataclasses
import itertools
import time
from decimal import Decimal

import numpy as np
import pytest

from formation_env.calibration import calibrate
from formation_env.envs.options import resolve_options, team_markers
from formation_env.presets import preset
from formation_env.scenario import ATTRIBUTES, CostEntry, Scenario, Sensor, SensorTable
from formation_env.world.config import DetectionModel

RECOVERY_TOLERANCE = 0.05
"""Nats: every fitted sum c_d + c_f + c_p + c_m is within this of the known one, with
2000 frames per cell and 2 points per row. One cell's log rate has a binomial error of
at most about 0.07 (at the lowest rate, exp(-2.1)); the fit pools 8 cells per
combination and more across them, and the worst sum comes back within about 0.01
(0.005 to 0.012 over seeds 3 to 9)."""

FRAMES = 2000

KNOWN = {
    "distance": (("[200, 600]", "0.05"), ("(600, 1000]", "0.3"), ("(1000, 1500]", "0.8")),
    "field_of_view": (("[-35, -12)", "0.25"), ("[-12, 12]", "0"), ("(12, 35]", "0.15")),
    "pan": (("[-90, -40)", "0.6"), ("[-40, 40]", "0"), ("(40, 90]", "0.4")),
}
MARKERS = {"red": "0", "green": "0.3", "blue": "0.55"}


def _sensor(costs: dict[str, tuple[tuple[str, str], ...]], markers: dict[str, str]) -> Sensor:
    tables = {
        a: SensorTable(a, tuple(CostEntry(r, Decimal(c)) for r, c in costs[a])) for a in ATTRIBUTES
    }
    return Sensor("head", **tables, marker_costs={m: Decimal(c) for m, c in markers.items()})


def _scenario(sensor: Sensor) -> Scenario:
    hand = preset("aibo-diamond")
    aibo = dataclasses.replace(hand.robot_types["aibo"], sensors=(sensor,))
    colours = ("red", "green", "blue", "green")
    robots = tuple(
        dataclasses.replace(r, marker=c) for r, c in zip(hand.robots, colours, strict=True)
    )
    return hand.with_changes(robot_types={"aibo": aibo}, formation=robots)


def _sums(scenario: Scenario) -> dict[tuple[int, int, int, str], float]:
    sensor = scenario.robot_types["aibo"].sensors[0]
    rows = [range(len(getattr(sensor, a).entries)) for a in ATTRIBUTES]
    return {
        (d, f, p, m): float(
            sensor.distance.entries[d].cost
            + sensor.field_of_view.entries[f].cost
            + sensor.pan.entries[p].cost
            + sensor.marker_costs.get(m, Decimal(0))
        )
        for d, f, p in itertools.product(*rows)
        for m in MARKERS
    }


@pytest.fixture(scope="module")
def recovered():
    known = _scenario(_sensor(KNOWN, MARKERS))
    zeros = {a: tuple((r, "0") for r, _ in rows) for a, rows in KNOWN.items()}
    blank = _scenario(_sensor(zeros, {}))
    model = DetectionModel(base_probability=1.0, knee=10.0, miss_correlation=0.0, from_costs=True)
    world = resolve_options(known, None, None, 1, {"detection": model})
    start = time.perf_counter()
    result = calibrate(blank, frames=FRAMES, points=2, seed=3, world=world)
    return known, result, time.perf_counter() - start


def test_a_world_built_from_known_tables_gives_their_sums_back(recovered):
    known, result, seconds = recovered
    truth, fitted = _sums(known), _sums(result.scenario)
    worst = max(abs(fitted[key] - truth[key]) for key in truth)
    assert worst < RECOVERY_TOLERANCE, worst
    assert seconds < 20, seconds
    assert result.noise == "custom" and result.kept == ()


def test_the_convention_puts_the_level_on_distance(recovered):
    known, result, _ = recovered
    sensor = result.scenario.robot_types["aibo"].sensors[0]
    # The known tables already follow the convention (cheapest row and colour 0),
    # so each row comes back on its own, not only in sums.
    for attribute in ATTRIBUTES:
        fitted = [float(e.cost) for e in getattr(sensor, attribute).entries]
        truth = [float(c) for _, c in KNOWN[attribute]]
        assert np.allclose(fitted, truth, atol=RECOVERY_TOLERANCE), (attribute, fitted)
    markers = {m: float(c) for m, c in sensor.marker_costs.items()}
    assert markers == pytest.approx({m: float(c) for m, c in MARKERS.items()}, abs=0.05)
    assert list(team_markers(result.scenario)) == ["red", "green", "blue", "green"]
    assert all(
        e.range == k.range
        for e, k in zip(
            sensor.pan.entries, known.robot_types["aibo"].sensors[0].pan.entries, strict=True
        )
    )


def test_a_world_with_other_robots_is_refused():
    from formation_env.errors import ScenarioError

    world = resolve_options(preset("aibo-triangle"), None, None, 1, {})
    with pytest.raises(ScenarioError, match="world"):
        calibrate(preset("aibo-diamond"), frames=10, points=1, world=world)
