from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.intervals import Interval
from formation_env.presets import line, preset
from formation_env.scenario import (
    CostEntry,
    Formation,
    Robot,
    RobotType,
    Scenario,
    Sensor,
    SensorTable,
)
from formation_env.world.config import DetectionModel
from formation_env.world.sensing import (
    Readings,
    SensorGeometry,
    clip_pan,
    line_of_sight,
    marker_visibility,
    sense,
    wrap_angle,
)

FOV = math.radians(35)
NO_WALLS = np.zeros((0, 2, 2))
SURE = DetectionModel(base_probability=1.0, knee=100.0, distance_noise=0.0, bearing_noise=0.0)


def aibo_geometry(n: int, body_radius: float = 0.0) -> SensorGeometry:
    return SensorGeometry.uniform(
        n, pan=(-math.pi / 2, math.pi / 2), fov=(-FOV, FOV), range_=(0.2, 1.5),
        body_radius=body_radius,
    )  # fmt: skip


def pair(
    target: tuple[float, float],
    *,
    heading: float = 0.0,
    pan: float = 0.0,
    working: bool = True,
    model: DetectionModel = SURE,
    seed: int = 0,
) -> Readings:
    """Robot 0 at the origin looks at robot 1 at ``target``."""
    return sense(
        np.array([[0.0, 0.0], list(target)]),
        np.array([heading, 0.0]),
        np.array([pan, 0.0]),
        aibo_geometry(2),
        np.array([1, -1]),
        NO_WALLS,
        np.array([working, True]),
        np.ones(2),
        model,
        np.random.default_rng(seed),
    )


def polar(distance: float, angle: float) -> tuple[float, float]:
    return distance * math.cos(angle), distance * math.sin(angle)


def test_wrap_angle_range() -> None:
    angles = np.linspace(-20, 20, 1001)
    wrapped = wrap_angle(angles)
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    assert np.allclose(np.sin(wrapped), np.sin(angles)) and np.allclose(
        np.cos(wrapped), np.cos(angles)
    )
    assert wrap_angle(np.array([-math.pi]))[0] == math.pi


# ---------------------------------------------------------------- geometry


def test_geometry_from_aibo_preset_is_in_si_units() -> None:
    scenario = preset("aibo-diamond")
    g = SensorGeometry.from_scenario(scenario, [0, 0, 0, 0])
    assert np.allclose(g.pan_min, -math.pi / 2) and np.allclose(g.pan_max, math.pi / 2)
    assert np.allclose(g.fov_min, -FOV) and np.allclose(g.fov_max, FOV)
    assert np.allclose(g.range_min, 0.2) and np.allclose(g.range_max, 1.5)
    assert np.allclose(g.body_radius, 0.15)
    assert g.n == 4


def test_geometry_picks_the_named_sensor_of_each_robot() -> None:
    scenario = line(3)  # type4: eight sensors with different pans
    g = SensorGeometry.from_scenario(scenario, [0, 6, 7])
    # Table 5.8's pans mirrored into the format's frame: s1 [-10, 0], s7 [-118, -108], ...
    assert np.allclose(np.degrees(g.pan_min), [-10, -118, -124])
    assert np.allclose(np.degrees(g.pan_max), [0, -108, -114])
    assert np.allclose(g.range_max, 0.9) and np.allclose(g.body_radius, 0.1)


def one_robot(sensor: Sensor, unit: str = "m") -> Scenario:
    return Scenario(
        "one",
        {"t": RobotType((sensor,))},
        Formation((Robot("r", "t", (Decimal(0), Decimal(0))),)),
        unit,
    )


def table(attribute: str, *rows: tuple[str, str]) -> SensorTable:
    entries = tuple(CostEntry(Interval.parse(r, attribute), Decimal(c)) for r, c in rows)
    return SensorTable(attribute, entries)


def test_geometry_hull_of_usable_rows_and_infinite_range() -> None:
    sensor = Sensor(
        "s",
        table("distance", ("(0.5, 2]", "1"), ("(2, inf)", "3")),
        table("field_of_view", ("[-10, 10]", "1"), ("(10, 40]", "inf")),
        table("pan", ("[-90, -40)", "1"), ("[-40, 40]", "1"), ("(40, 60]", "1")),
    )
    g = SensorGeometry.from_scenario(one_robot(sensor), [0])
    assert g.range_min[0] == 0.5 and g.range_max[0] == math.inf
    assert np.allclose([g.fov_min[0], g.fov_max[0]], np.radians([-10, 10]))
    assert np.allclose([g.pan_min[0], g.pan_max[0]], np.radians([-90, 60]))


def test_geometry_rejects_bad_sensor_choices() -> None:
    scenario = preset("aibo-triangle")
    with pytest.raises(ScenarioError) as error:
        SensorGeometry.from_scenario(scenario, [0, 1, 0])
    assert error.value.field == "sensors[1]"
    with pytest.raises(ScenarioError, match="sensors"):
        SensorGeometry.from_scenario(scenario, [0, 0])
    dead = Sensor(
        "s", table("distance", ("[0, 1]", "inf")), table("field_of_view", ("[-10, 10]", "1")),
        table("pan", ("[0, 0]", "1")),
    )  # fmt: skip
    with pytest.raises(ScenarioError, match="distance table") as error:
        SensorGeometry.from_scenario(one_robot(dead), [0])
    assert error.value.field == "sensors[0]"


def test_geometry_validates_its_arrays() -> None:
    with pytest.raises(ScenarioError, match=r"geometry\.pan_min"):
        SensorGeometry.uniform(2, pan=(1.0, -1.0), fov=(-1, 1), range_=(0, 1))
    with pytest.raises(ScenarioError, match=r"geometry\.range_min"):
        SensorGeometry.uniform(2, pan=(0, 0), fov=(-1, 1), range_=(2, 1))
    with pytest.raises(ScenarioError, match=r"geometry\.fov_max"):
        SensorGeometry(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(3), np.zeros(2), np.ones(2))


# ---------------------------------------------------------- field of view


@pytest.mark.parametrize("pan", [0.0, 0.7, -1.2])
@pytest.mark.parametrize("heading", [0.0, 2.5, -3.0])
def test_field_of_view_edges(pan: float, heading: float) -> None:
    eps = 1e-6
    for side in (-1.0, 1.0):
        inside = pair(polar(1.0, heading + pan + side * (FOV - eps)), heading=heading, pan=pan)
        outside = pair(polar(1.0, heading + pan + side * (FOV + eps)), heading=heading, pan=pan)
        assert inside.in_view[0] and inside.visible[0] and inside.detected[0]
        assert not outside.in_view[0] and not outside.visible[0] and not outside.detected[0]
        assert outside.in_range[0] and outside.line_of_sight[0]
        assert np.isnan(outside.distance[0]) and np.isnan(outside.bearing[0])


@pytest.mark.parametrize(("pan_deg", "target_deg"), [(-175.0, 175.0), (175.0, -175.0)])
def test_field_of_view_wraps_across_the_back(pan_deg: float, target_deg: float) -> None:
    """A head panned to -175 deg sees a target at +175 deg: 10 deg apart, not 350."""
    geometry = SensorGeometry.uniform(
        2, pan=(-math.pi, math.pi), fov=(-FOV, FOV), range_=(0.2, 1.5)
    )
    r = sense(
        np.array([[0.0, 0.0], list(polar(1.0, math.radians(target_deg)))]),
        np.zeros(2),
        np.array([math.radians(pan_deg), 0.0]),
        geometry,
        np.array([1, -1]),
        NO_WALLS,
        np.ones(2, dtype=bool),
        np.ones(2),
        SURE,
        np.random.default_rng(0),
    )
    assert r.in_view[0] and r.detected[0]
    assert r.bearing[0] == pytest.approx(math.radians(target_deg))


def test_bearing_is_relative_to_heading_and_wrapped() -> None:
    r = pair(polar(1.0, 3.0), heading=-3.0, pan=0.0)
    assert r.true_bearing[0] == pytest.approx(wrap_angle(np.array([6.0]))[0])
    assert -math.pi < r.true_bearing[0] <= math.pi
    assert r.true_distance[0] == pytest.approx(1.0)


def test_range_limits() -> None:
    eps = 1e-9
    for distance, expected in [
        (0.2 - eps, False), (0.2, True), (0.2 + eps, True), (1.0, True),
        (1.5 - eps, True), (1.5, True), (1.5 + eps, False), (3.0, False),
    ]:  # fmt: skip
        r = pair((distance, 0.0))
        assert r.in_range[0] == expected, distance
        assert r.visible[0] == expected and r.in_view[0]


def test_no_target_and_not_working() -> None:
    r = pair((1.0, 0.0), working=False)
    assert r.in_range[0] and r.in_view[0] and not r.visible[0] and not r.detected[0]
    assert r.probability[0] == 0.0 and np.isnan(r.distance[0])
    # robot 1 has no target: everything False, true values NaN
    assert not (r.in_range[1] or r.in_view[1] or r.visible[1] or r.line_of_sight[1])
    assert np.isnan(r.true_distance[1]) and np.isnan(r.true_bearing[1])


# --------------------------------------------------------------- occlusion


def brute_force_clear(
    positions: np.ndarray, radii: np.ndarray, targets: np.ndarray, segments: np.ndarray
) -> list[bool]:
    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    def on_segment(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> bool:
        return bool(min(p[0], q[0]) <= r[0] <= max(p[0], q[0])) and bool(
            min(p[1], q[1]) <= r[1] <= max(p[1], q[1])
        )

    def meets(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
        o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
        if o1 * o2 < 0 and o3 * o4 < 0:
            return True
        return any(
            o == 0 and on_segment(p, q, r)
            for o, p, q, r in [(o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b)]
        )

    result = []
    for i, t in enumerate(targets):
        if t < 0:
            result.append(False)
            continue
        a, b = positions[i], positions[t]
        ab = b - a
        clear = True
        for h, p in enumerate(positions):
            if h in (i, t):
                continue
            u = float(np.dot(p - a, ab)) / float(np.dot(ab, ab))
            distance = abs(float(ab[0] * (p - a)[1] - ab[1] * (p - a)[0])) / math.hypot(*ab)
            if 0 < u < 1 and distance < radii[h]:
                clear = False
        if any(meets(a, b, s[0], s[1]) for s in segments):
            clear = False
        result.append(clear)
    return result


def test_occlusion_by_a_third_robot() -> None:
    radii = np.full(3, 0.15)
    for third, blocked in [
        ((0.5, 0.1), True), ((0.5, -0.14), True), ((0.5, 0.2), False),
        ((1.1, 0.0), False), ((-0.1, 0.0), False), ((0.99, 0.05), True),
    ]:  # fmt: skip
        positions = np.array([[0.0, 0.0], [1.0, 0.0], list(third)])
        clear = line_of_sight(positions, radii, np.array([1, -1, 0]), NO_WALLS)
        assert clear[0] == (not blocked), third
        r = sense(
            positions, np.zeros(3), np.zeros(3), aibo_geometry(3, 0.15), np.array([1, -1, -1]),
            NO_WALLS, np.ones(3, bool), np.ones(3), SURE, np.random.default_rng(0),
        )  # fmt: skip
        assert r.visible[0] == (not blocked) and r.line_of_sight[0] == (not blocked)


def test_obstacle_segments() -> None:
    positions = np.array([[0.0, 0.0], [1.0, 0.0]])
    targets = np.array([1, 0])
    radii = np.zeros(2)
    for segment, blocked in [
        ([[0.5, -1.0], [0.5, 1.0]], True),  # crosses
        ([[0.5, 0.0], [0.5, 1.0]], True),  # touches with its end
        ([[1.0, -1.0], [1.0, 1.0]], True),  # passes through the target's centre
        ([[0.5, 0.01], [0.5, 1.0]], False),  # just misses
        ([[0.0, 0.1], [1.0, 0.1]], False),  # parallel
        ([[0.2, 0.0], [0.4, 0.0]], True),  # collinear, overlapping
        ([[1.2, 0.0], [2.0, 0.0]], False),  # collinear, beyond the target
        ([[-2.0, 0.0], [-0.5, 0.0]], False),  # collinear, behind the robot
        ([[0.3, 0.0], [0.3, 0.0]], True),  # a point on the line
    ]:  # fmt: skip
        clear = line_of_sight(positions, radii, targets, np.array([segment], dtype=float))
        assert (not clear[0]) == blocked and (not clear[1]) == blocked, segment


def test_line_of_sight_takes_integer_coordinates_as_floats() -> None:
    """Grid coordinates given as Python ints (or an int array) are positions in metres like
    any other: the answers equal those of the same coordinates as floats."""
    positions = [[0, 0], [4, 0], [2, 0], [0, 6]]
    targets = np.array([1, 0, -1, 1])
    radii = np.array([0.5, 0.5, 0.5, 0.5])
    segments = [[[3, -1], [3, 1]]]
    as_float = line_of_sight(
        np.array(positions, dtype=float), radii, targets, np.array(segments, dtype=float)
    )
    for given in (positions, np.array(positions)):
        got = line_of_sight(given, radii, targets, segments)  # type: ignore[arg-type]
        assert got.tolist() == as_float.tolist() == [False, False, False, True]


def test_line_of_sight_matches_brute_force() -> None:
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(2, 9))
        positions = rng.uniform(-2, 2, (n, 2))
        radii = rng.uniform(0, 0.5, n)
        targets = rng.integers(-1, n, n)
        targets[targets == np.arange(n)] = -1
        segments = rng.uniform(-2, 2, (int(rng.integers(0, 5)), 2, 2))
        expected = brute_force_clear(positions, radii, targets, segments)
        assert line_of_sight(positions, radii, targets, segments).tolist() == expected


def test_target_and_observer_never_hide_themselves() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        positions = rng.uniform(-1e3, 1e3, (2, 2))
        radii = rng.uniform(0, 1e4, 2)  # huge bodies
        assert line_of_sight(positions, radii, np.array([1, 0]), NO_WALLS).all()


def test_bad_arguments_raise() -> None:
    positions = np.zeros((2, 2))
    with pytest.raises(ScenarioError) as error:
        line_of_sight(positions, np.zeros(2), np.array([2, 0]), NO_WALLS)
    assert error.value.field == "targets"
    with pytest.raises(ScenarioError, match="targets"):
        line_of_sight(positions, np.zeros(2), np.array([0.5, 0.0]), NO_WALLS)
    with pytest.raises(ScenarioError, match="segments"):
        line_of_sight(positions, np.zeros(2), np.array([1, 0]), np.zeros((1, 2)))
    with pytest.raises(ScenarioError, match="radii"):
        line_of_sight(positions, np.zeros(3), np.array([1, 0]), NO_WALLS)
    with pytest.raises(ScenarioError, match="headings"):
        sense(
            positions, np.zeros(3), np.zeros(2), aibo_geometry(2), np.array([1, 0]), NO_WALLS,
            np.ones(2, bool), np.ones(2), SURE, np.random.default_rng(0),
        )  # fmt: skip


# ------------------------------------------------------- detection and noise


def many_pairs(distances: list[float], copies: int) -> tuple[np.ndarray, np.ndarray]:
    """Observer/target pairs on parallel lines 10 m apart: pair k at distance distances[k % m]."""
    count = len(distances) * copies
    positions = np.zeros((2 * count, 2))
    targets = np.full(2 * count, -1)
    for k in range(count):
        positions[2 * k] = (0.0, 10.0 * k)
        positions[2 * k + 1] = (distances[k % len(distances)], 10.0 * k)
        targets[2 * k] = 2 * k + 1
    return positions, targets


def run_pairs(
    distances: list[float], copies: int, model: DetectionModel, seed: int, visibility: float = 1.0
) -> list[Readings]:
    positions, targets = many_pairs(distances, copies)
    n = len(targets)
    rng = np.random.default_rng(seed)
    geometry = aibo_geometry(n)
    args = (np.zeros(n), np.zeros(n), geometry, targets, NO_WALLS, np.ones(n, bool))
    return [sense(positions, *args, np.full(n, visibility), model, rng) for _ in range(40)]


def test_detection_probability_falls_with_distance() -> None:
    model = DetectionModel()  # 0.98 up to 0.6 m, then exp(-(d - 0.6) / 1.2)
    distances = [0.4, 1.0, 1.45]
    for visibility in (1.0, 0.5):
        runs = run_pairs(distances, 50, model, seed=11, visibility=visibility)
        detected = np.array([r.detected[0::2] for r in runs]).reshape(-1, len(distances))
        rates = detected.mean(axis=0)  # 2000 trials per distance
        expected = np.array([model.probability(d, visibility) for d in distances])
        sigma = np.sqrt(expected * (1 - expected) / detected.shape[0])
        assert np.all(np.abs(rates - expected) < 5 * sigma + 1e-9), (rates, expected)
        assert rates[0] > rates[1] + 0.1 and rates[1] > rates[2] + 0.1
        assert np.allclose(runs[0].probability[0::2], np.tile(expected, 50))


def test_measurement_noise_statistics() -> None:
    model = DetectionModel(
        base_probability=1.0, knee=10.0, distance_noise=0.05, bearing_noise=math.radians(3)
    )
    runs = run_pairs([0.5, 1.0, 1.4], 50, model, seed=5)
    true = np.array([r.true_distance[0::2] for r in runs]).ravel()
    measured = np.array([r.distance[0::2] for r in runs]).ravel()
    bearing = np.array([r.bearing[0::2] for r in runs]).ravel()
    assert np.all(np.isfinite(measured))  # all detected
    relative = measured / true - 1
    n = relative.size  # 6000
    assert abs(relative.mean()) < 5 * 0.05 / math.sqrt(n)
    assert relative.std() == pytest.approx(0.05, rel=0.05)
    assert abs(bearing.mean()) < 5 * math.radians(3) / math.sqrt(n)
    assert bearing.std() == pytest.approx(math.radians(3), rel=0.05)


def test_same_seed_same_readings_and_fixed_draws() -> None:
    def run(seed: int, working: bool) -> tuple[Readings, float]:
        rng = np.random.default_rng(seed)
        positions = np.array([[0.0, 0.0], [1.0, 0.2], [1.9, 0.1], [0.5, -0.8]])
        readings = sense(
            positions, np.zeros(4), np.zeros(4), aibo_geometry(4, 0.1), np.array([1, 2, -1, 0]),
            NO_WALLS, np.full(4, working), np.ones(4), DetectionModel(), rng,
        )  # fmt: skip
        return readings, float(rng.random())

    (a, next_a), (b, next_b) = run(1, True), run(1, True)
    for name in Readings.__dataclass_fields__:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert next_a == next_b
    # Nobody visible: the same number of draws.
    _, next_blind = run(1, False)
    assert next_blind == next_a
    c, _ = run(2, True)
    assert not np.array_equal(a.distance, c.distance, equal_nan=True)


def test_marker_visibility() -> None:
    model = DetectionModel(marker_visibility={"b": 0.25}, default_visibility=0.5)
    assert marker_visibility(model, ["a", "b"]).tolist() == [0.5, 0.25]


# ------------------------------------------------------------------ panning


def test_clip_pan_rate_and_limits() -> None:
    g = SensorGeometry.uniform(4, pan=(-1.0, 1.0), fov=(-0.5, 0.5), range_=(0.0, 2.0))
    max_rate = np.array([2.0, 2.0, 0.5, 2.0])
    pans = clip_pan(
        np.array([0.0, 0.9, 0.0, -0.95]), np.array([1.0, 5.0, -5.0, -1.0]), 0.1, g, max_rate
    )
    assert np.allclose(pans, [0.1, 1.0, -0.05, -1.0])


def test_clip_pan_snaps_into_limits_and_holds_stuck_heads() -> None:
    g = SensorGeometry.uniform(3, pan=(-1.0, 1.0), fov=(-0.5, 0.5), range_=(0.0, 2.0))
    stuck = np.array([np.nan, 0.3, 1.7])
    pans = clip_pan(np.array([1.5, 0.0, 0.0]), np.ones(3), 0.1, g, np.ones(3), stuck)
    assert np.allclose(pans, [1.0, 0.3, 1.0])
    with pytest.raises(ScenarioError, match="dt"):
        clip_pan(np.zeros(3), np.zeros(3), 0.0, g, np.ones(3))
    with pytest.raises(ScenarioError, match="rate_cmd"):
        clip_pan(np.zeros(3), np.zeros(2), 0.1, g, np.ones(3))
