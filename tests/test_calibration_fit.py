"""The cost fitter recovers known tables from synthetic detection rates (no world)."""

from __future__ import annotations

import itertools
import math
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_env.calibration.fit import corrected_rate, fit_sensor, log_rate_weight
from formation_env.calibration.measure import probed_rows, sample_points
from formation_env.calibration.tables import exact_cost
from formation_env.errors import ScenarioError
from formation_env.intervals import Interval
from formation_env.scenario import CostEntry, SensorTable

EXACT_TOLERANCE = 1e-3
"""Nats: rates from 10^8 frames, rounded to whole detections (the continuity
correction and the rounding move a log rate by at most about 1 / (n p), below
1e-4 for the smallest p, exp(-8), of these tables)."""

NOISY_SIGMAS = 4.0
"""With binomial counts, every fitted sum is within this many times the largest standard
error of one cell's log rate, ``sqrt((1 - p) / (n p))`` at the lowest ``p``, of the true
sum (the fit pools cells, and an error in one row moves the others' through the fit)."""

costs = st.lists(st.floats(0.0, 2.0), min_size=1, max_size=3)


def _grid(tables: list[list[float]], frames: int, rng: np.random.Generator | None, repeats: int):
    """Every combination of rows (``repeats`` cells each) with p = exp(-sum of costs)."""
    cells, truth = [], []
    for combo in itertools.product(*(range(len(t)) for t in tables)):
        total = sum(t[r] for t, r in zip(tables, combo, strict=True))
        for _ in range(repeats):
            cells.append(combo)
            truth.append(total)
    p = np.exp(-np.array(truth))
    n = np.full(len(cells), float(frames))
    detected = np.round(p * frames) if rng is None else rng.binomial(frames, p).astype(float)
    return np.array(cells), detected, n, np.array(truth)


def _check_convention(fit):
    for name in ("field_of_view", "pan", "marker"):
        assert np.nanmin(fit.factor(name)) == pytest.approx(0.0, abs=1e-12)
    for name in ("distance", "field_of_view", "pan", "marker"):
        assert (fit.factor(name)[~np.isnan(fit.factor(name))] >= 0).all()


@settings(max_examples=60, deadline=None)
@given(costs, costs, costs, costs)
def test_exact_rates_give_back_every_row_sum(d, f, p, m):
    tables = [d, f, p, m]
    cells, detected, n, truth = _grid(tables, 10**8, None, 2)
    fit = fit_sensor(cells, detected, n, [len(t) for t in tables])
    assert np.abs(fit.predict(cells) - truth).max() < EXACT_TOLERANCE
    _check_convention(fit)
    # The convention puts the level on distance: the cheapest rows of the others cost 0.
    assert fit.distance.min() == pytest.approx(min(d) + min(f) + min(p) + min(m), abs=1e-3)


@settings(max_examples=20, deadline=None)
@given(costs, costs, costs, costs, st.integers(0, 2**32 - 1))
def test_binomial_counts_give_back_row_sums_within_noise(d, f, p, m, seed):
    tables = [d, f, p, m]
    cells, detected, n, truth = _grid(tables, 2000, np.random.default_rng(seed), 2)
    fit = fit_sensor(cells, detected, n, [len(t) for t in tables])
    rate = np.exp(-truth)
    error = np.sqrt((1 - rate) / (n * rate))
    assert np.abs(fit.predict(cells) - truth).max() <= NOISY_SIGMAS * error.max() + 1e-3
    _check_convention(fit)


def test_rows_without_cells_stay_unfitted_and_never_detected_rows_are_listed():
    cells = np.array([[0, 0, 0, 0], [1, 0, 0, 0]])
    fit = fit_sensor(cells, np.array([50.0, 0.0]), np.array([50.0, 50.0]), (3, 1, 1, 1))
    assert math.isnan(fit.distance[2])
    assert fit.never_detected["distance"] == (1,)
    # No detection in 50 frames: the corrected rate 0.5 / 51, a large finite cost.
    assert fit.distance[1] == pytest.approx(math.log(102), abs=1e-9)
    assert fit.distance[0] == pytest.approx(-math.log(50.5 / 51), abs=1e-9)


def test_a_sensor_that_never_misses_costs_nearly_nothing():
    cells = np.array([[0, 0, r, 0] for r in range(3)])
    fit = fit_sensor(cells, np.full(3, 200.0), np.full(3, 200.0), (1, 1, 3, 1))
    assert fit.distance[0] == pytest.approx(-math.log(200.5 / 201))
    assert exact_cost(float(fit.distance[0])) == Decimal("0.002")
    assert fit.pan == pytest.approx([0, 0, 0], abs=1e-12)


def test_corrected_rate_and_weight():
    assert corrected_rate(0, 9) == pytest.approx(0.05)
    assert corrected_rate(9, 9) == pytest.approx(0.95)
    assert log_rate_weight(9, 9) == pytest.approx(10 * 0.95 / 0.05)


@pytest.mark.parametrize(
    ("cells", "detected", "frames", "sizes"),
    [
        ([[0, 0, 0]], [1], [1], (1, 1, 1, 1)),
        ([[0, 0, 0, 1]], [1], [1], (1, 1, 1, 1)),
        ([[0, 0, 0, 0]], [2], [1], (1, 1, 1, 1)),
        ([[0, 0, 0, 0]], [1], [1], (1, 1, 1)),
    ],
)
def test_bad_cells_are_refused(cells, detected, frames, sizes):
    with pytest.raises(ScenarioError):
        fit_sensor(np.array(cells), np.array(detected), np.array(frames), sizes)


def test_sample_points_stay_inside_and_away_from_the_bounds():
    interval = Interval.parse("(40, 90]", "pan")
    points = sample_points(interval, 3)
    assert all(40 < v < 90 and v in interval for v in points)
    assert sample_points(Interval.parse("[0, 0]", "pan"), 3) == [0.0]


def test_only_finite_rows_of_finite_range_are_probed():
    table = SensorTable(
        "distance",
        (
            CostEntry("[0, 450]", Decimal("0.4")),
            CostEntry("(450, 600]", Decimal("inf")),
            CostEntry("(600, inf)", Decimal("0.9")),
        ),
    )
    assert probed_rows(table) == (0,)


@pytest.mark.parametrize(
    ("value", "text"), [(0.10536, "0.105"), (-0.01, "0"), (2.0, "2"), (120.0, "120")]
)
def test_exact_cost(value, text):
    assert str(exact_cost(value)) == text
