"""Sensing's argument checks and plumbing: named errors, batched pans, the kernel's layouts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel
from formation_env.world.sensing import (
    SensorGeometry,
    clip_pan,
    detection_parameters,
    marker_visibility,
    readings_of,
    sense,
)

NO_WALLS = np.zeros((0, 2, 2))
SURE = DetectionModel(base_probability=1.0, knee=100.0, distance_noise=0.0, bearing_noise=0.0)


def _geometry(n: int) -> SensorGeometry:
    return SensorGeometry.uniform(n, pan=(-1.0, 1.0), fov=(-0.5, 0.5), range_=(0.0, 2.0))


def _sense_args(n: int = 3) -> dict[str, Any]:
    return {
        "positions": np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])[:n],
        "headings": np.zeros(n),
        "pans": np.zeros(n),
        "geometry": _geometry(n),
        "targets": np.array([1, 2, -1])[:n],
        "segments": NO_WALLS,
        "working": np.ones(n, bool),
        "visibility": np.ones(n),
        "model": SURE,
        "rng": np.random.default_rng(0),
    }


def _error(call: Any, **kwargs: Any) -> ScenarioError:
    with pytest.raises(ScenarioError) as error:
        call(**kwargs)
    return error.value


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("headings", np.zeros(2)),
        ("pans", np.zeros(4)),
        ("working", np.ones((3, 1), bool)),
        ("visibility", np.ones(2)),
        ("radii", np.zeros(2)),
        ("previous", np.ones(2, bool)),
    ],
)
def test_sense_names_the_misshapen_argument(name: str, bad: np.ndarray) -> None:
    error = _error(sense, **{**_sense_args(), name: bad})
    assert error.field == name
    assert f"expected an array of shape (3,), got shape {bad.shape}" in str(error)


def test_sense_positions_geometry_targets_segments() -> None:
    error = _error(sense, **{**_sense_args(), "positions": np.zeros((3, 3))})
    assert error.field == "positions" and "got (3, 3)" in str(error)
    error = _error(sense, **{**_sense_args(), "geometry": _geometry(2)})
    assert error.field == "geometry" and "has 2 robots, positions have 3" in str(error)
    assert _error(sense, **{**_sense_args(), "targets": np.array([3, 0, 0])}).field == "targets"
    assert _error(sense, **{**_sense_args(), "segments": np.zeros((2, 2))}).field == "segments"
    # the defaults: no history, geometry's body radius; all readings of shape (3,)
    readings = sense(**_sense_args())
    assert readings.detected.tolist() == [True, True, False]
    assert readings.true_distance[:2].tolist() == [1.0, 1.0]
    assert readings.distance[:2].tolist() == [1.0, 1.0] and math.isnan(readings.distance[2])


@pytest.mark.parametrize("dt", [0.0, -0.1, math.inf, math.nan, "0.1", None])
def test_clip_pan_rejects_a_bad_step(dt: Any) -> None:
    error = _error(
        clip_pan, pans=np.zeros(2), rate_cmd=np.zeros(2), dt=dt, geometry=_geometry(2),
        max_rate=np.ones(2),
    )  # fmt: skip
    assert error.field == "dt"
    assert f"expected a positive finite step in seconds, got {dt!r}" in str(error)


def test_clip_pan_names_each_misshapen_array() -> None:
    good = {
        "pans": np.zeros(2),
        "rate_cmd": np.zeros(2),
        "dt": 1,  # an int step is fine
        "geometry": _geometry(2),
        "max_rate": np.ones(2),
    }
    assert clip_pan(**{**good, "rate_cmd": np.full(2, 5.0)}).tolist() == [1.0, 1.0]
    for name in ("pans", "rate_cmd", "max_rate", "stuck"):
        error = _error(clip_pan, **{**good, name: np.zeros(3)})
        assert error.field == name
        assert "expected an array of shape (2,), got shape (3,)" in str(error)


def test_clip_pan_moves_a_batch_of_teams_as_each_alone() -> None:
    # (B, N) = (2, 3) limits; max_rate is per robot, (N,)
    pan_min = np.array([[-1.0, -1.0, -0.5], [-1.0, -0.2, -1.0]])
    pan_max = -pan_min
    batch = type("Limits", (), {"pan_min": pan_min, "pan_max": pan_max})()
    pans = np.array([[0.0, 0.5, 0.4], [0.9, 0.0, -0.9]])
    rates = np.array([[3.0, -3.0, 1.0], [3.0, -5.0, -3.0]])
    max_rate = np.array([2.0, 1.0, 0.5])
    stuck = np.array([[math.nan, math.nan, 0.1], [math.nan, math.nan, math.nan]])
    out = clip_pan(pans, rates, 0.1, batch, max_rate, stuck)
    # by hand: rate clipped to +-max_rate, times 0.1 s, then the pan limits; (0, 2) stuck at 0.1
    assert out == pytest.approx(np.array([[0.2, 0.4, 0.1], [1.0, -0.1, -0.95]]))
    for b in range(2):
        one = type("Limits", (), {"pan_min": pan_min[b], "pan_max": pan_max[b]})()
        alone = clip_pan(pans[b], rates[b], 0.1, one, max_rate, stuck[b])
        assert alone.tolist() == out[b].tolist()
    error = _error(
        clip_pan, pans=pans, rate_cmd=rates, dt=0.1, geometry=batch, max_rate=np.ones((2, 3))
    )
    assert error.field == "max_rate" and "expected an array of shape (3,)" in str(error)


def test_detection_parameters_order() -> None:
    model = DetectionModel(
        base_probability=0.9,
        knee=0.7,
        falloff=1.3,
        distance_noise=0.05,
        bearing_noise=0.02,
        miss_correlation=0.4,
        edge_width=0.1,
        pan_limit=0.6,
        pan_factor=0.5,
    )
    assert detection_parameters(model, bursts=True).tolist() == [
        0.7,
        1.3,
        0.9,
        0.4,
        0.05,
        0.02,
        1.0,
        0.1,
        0.6,
        0.5,
    ]
    assert detection_parameters(model, bursts=False)[6] == 0.0


def test_readings_of_maps_the_kernel_channels() -> None:
    flags = np.zeros((2, 3, 6), dtype=np.bool_)
    values = np.arange(2 * 3 * 5, dtype=float).reshape(2, 3, 5)
    for channel in range(6):
        flags[1, channel % 3, channel] = True
    r = readings_of(flags, values)
    named = [r.in_range, r.in_view, r.line_of_sight, r.visible, r.detected, r.detector]
    for channel, array in enumerate(named):
        assert array.shape == (2, 3) and np.flatnonzero(array).tolist() == [3 + channel % 3]
    floats = [r.probability, r.distance, r.bearing, r.true_distance, r.true_bearing]
    for channel, array in enumerate(floats):
        assert array.tolist() == values[:, :, channel].tolist()


def test_marker_visibility_table_and_default() -> None:
    model = DetectionModel(marker_visibility={"Poli": 0.25}, default_visibility=0.75)
    assert marker_visibility(model, ["Gavri", "Poli", "Ubu"]).tolist() == [0.75, 0.25, 0.75]
    assert marker_visibility(model, []).shape == (0,)
