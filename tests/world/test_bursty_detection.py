"""Bursty blob detection: ``DetectionModel.miss_correlation`` and ``sense(previous=...)``."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import formation_env
from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel
from formation_env.world.sensing import Readings, SensorGeometry, sense

NO_WALLS = np.zeros((0, 2, 2))
DISTANCE = 0.8  # past the knee of 0.6 m: p = exp(-0.2 / 0.3), about 0.51


def bursty(rho: float) -> DetectionModel:
    return DetectionModel(base_probability=1.0, knee=0.6, falloff=0.3, miss_correlation=rho)


def ring(k: int, distance: float = DISTANCE, facing: float = math.pi):
    """``k`` observers on a circle round one target (the last robot); ``facing`` pi: towards it."""
    angles = np.linspace(0.0, math.tau, k, endpoint=False)
    positions = np.vstack([distance * np.column_stack([np.cos(angles), np.sin(angles)]), [0, 0]])
    headings = np.append(angles + facing, 0.0)
    targets = np.append(np.full(k, k), -1)
    geometry = SensorGeometry.uniform(k + 1, pan=(-1.5, 1.5), fov=(-0.6, 0.6), range_=(0.2, 1.5))
    return positions, headings, geometry, targets


def frame(scene, model, rng, previous=None) -> Readings:
    positions, headings, geometry, targets = scene
    n = len(targets)
    return sense(
        positions, headings, np.zeros(n), geometry, targets, NO_WALLS,
        np.ones(n, bool), np.ones(n), model, rng, previous=previous,
    )  # fmt: skip


def chains(model, k: int, frames: int, seed: int = 0, facing: float = math.pi):
    """Detector and detected states, shape (frames, k), feeding ``detector`` back each frame."""
    scene = ring(k, facing=facing)
    rng = np.random.default_rng(seed)
    readings = frame(scene, model, rng)
    fired, seen = [], []
    for _ in range(frames):
        readings = frame(scene, model, rng, previous=readings.detector)
        fired.append(readings.detector[:k])
        seen.append(readings.detected[:k])
    return np.array(fired), np.array(seen)


def run_lengths(states: np.ndarray, value: bool) -> list[int]:
    """Lengths of the completed runs of ``value`` per column (runs cut by an end dropped)."""
    lengths = []
    for column in states.T:
        edges = np.flatnonzero(np.diff(column.astype(np.int8))) + 1
        for start, stop in itertools.pairwise(edges):
            if column[start] == value:
                lengths.append(int(stop - start))
    return lengths


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("rho", [0, 0.0, 0.5, 0.95, 0.999])
def test_valid_miss_correlation_is_kept(rho: float) -> None:
    assert DetectionModel(miss_correlation=rho).miss_correlation == rho
    assert DetectionModel().miss_correlation == 0.0


@pytest.mark.parametrize(
    "rho", [-0.1, -1e-12, 1.0, 1, 1.5, math.nan, math.inf, -math.inf, True, False, "0.5", None]
)
def test_invalid_miss_correlation_names_the_field(rho: object) -> None:
    with pytest.raises(ScenarioError) as caught:
        DetectionModel(miss_correlation=rho)  # type: ignore[arg-type]
    assert caught.value.field == "detection.miss_correlation"
    assert "detection.miss_correlation" in str(caught.value)


# ------------------------------------------------------------------- sensing
def test_rho_zero_ignores_previous() -> None:
    scene = ring(64)
    model = bursty(0.0)
    plain = frame(scene, model, np.random.default_rng(7))
    for previous in (np.zeros(65, bool), np.ones(65, bool), np.arange(65) % 3 == 0):
        fed = frame(scene, model, np.random.default_rng(7), previous=previous)
        for name in ("detected", "detector", "visible", "probability"):
            np.testing.assert_array_equal(getattr(fed, name), getattr(plain, name), err_msg=name)
        np.testing.assert_array_equal(fed.distance, plain.distance)  # NaN where not detected
        np.testing.assert_array_equal(fed.bearing, plain.bearing)
    assert 0 < plain.detected[:64].sum() < 64  # a real draw, not all-or-nothing


def test_no_previous_draws_independently_whatever_rho() -> None:
    scene = ring(64)
    plain = frame(scene, bursty(0.0), np.random.default_rng(3))
    sticky = frame(scene, bursty(0.9), np.random.default_rng(3))
    np.testing.assert_array_equal(sticky.detected, plain.detected)
    np.testing.assert_array_equal(sticky.distance, plain.distance)


def test_previous_shape_is_checked() -> None:
    with pytest.raises(ScenarioError) as caught:
        frame(ring(4), bursty(0.5), np.random.default_rng(0), previous=np.ones(4, bool))
    assert caught.value.field == "previous"


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_one_step_transition_probabilities(rho: float) -> None:
    """After a hit the detector fires with p (1 - rho) + rho, after a miss with p (1 - rho)."""
    k, repeats = 200, 100
    model = bursty(rho)
    p = model.probability(DISTANCE)
    scene = ring(k)
    rng = np.random.default_rng(11)
    after_hit = np.mean(
        [frame(scene, model, rng, np.ones(k + 1, bool)).detector[:k] for _ in range(repeats)]
    )
    after_miss = np.mean(
        [frame(scene, model, rng, np.zeros(k + 1, bool)).detector[:k] for _ in range(repeats)]
    )
    assert after_hit == pytest.approx(p * (1 - rho) + rho, abs=0.015)
    assert after_miss == pytest.approx(p * (1 - rho), abs=0.015)


@pytest.mark.parametrize("rho", [0.0, 0.9])
def test_stationary_rate_and_burst_lengths(rho: float) -> None:
    model = bursty(rho)
    p = model.probability(DISTANCE)
    assert 0.4 < p < 0.6
    fired, seen = chains(model, k=50, frames=4000, seed=1)
    np.testing.assert_array_equal(
        seen, fired
    )  # every observer sees its target: detected = detector
    assert seen.mean() == pytest.approx(p, abs=0.03)
    misses = run_lengths(seen, False)
    hits = run_lengths(seen, True)
    assert len(misses) > 1000
    assert np.mean(misses) == pytest.approx(1 / (p * (1 - rho)), rel=0.15)
    assert np.mean(hits) == pytest.approx(1 / ((1 - p) * (1 - rho)), rel=0.15)


def test_bursts_are_longer_than_independent_misses() -> None:
    independent = np.mean(run_lengths(chains(bursty(0.0), 20, 2000)[1], False))
    correlated = np.mean(run_lengths(chains(bursty(0.9), 20, 2000)[1], False))
    assert correlated > 5 * independent


def test_visibility_gates_a_firing_detector() -> None:
    """Observers facing away: the detector (p = 1 below the knee) fires, nothing is detected."""
    model = DetectionModel(base_probability=1.0, knee=2.0, miss_correlation=0.9)
    fired, seen = chains(model, k=8, frames=200, facing=0.0)
    assert fired.all()
    assert not seen.any()
    readings = frame(ring(8, facing=0.0), model, np.random.default_rng(0), np.ones(9, bool))
    assert not readings.in_view[:8].any() and not readings.visible[:8].any()
    assert np.isnan(readings.distance[:8]).all() and np.isnan(readings.bearing[:8]).all()
    assert (readings.probability[:8] == 0).all()


def test_visibility_gates_partially_firing_detector() -> None:
    model = bursty(0.9)
    fired, seen = chains(model, k=8, frames=500, facing=0.0)
    assert 0.2 < fired.mean() < 0.8  # the chain keeps running while out of view
    assert not seen.any()


def test_same_seed_same_detector_sequence() -> None:
    first = chains(bursty(0.9), k=10, frames=300, seed=5)
    second = chains(bursty(0.9), k=10, frames=300, seed=5)
    other = chains(bursty(0.9), k=10, frames=300, seed=6)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])
    assert not np.array_equal(first[0], other[0])


# ------------------------------------------------------------------ the env
SURE = DetectionModel(base_probability=1.0, knee=100.0)


def _episode(model: DetectionModel, seed: int, steps: int):
    env = formation_env.parallel_env("aibo-diamond", detection=model, max_cycles=400)
    observations, _ = env.reset(seed=seed)
    frames, seen = [observations], []
    for _ in range(steps):
        if not env.agents:
            break
        observations, _, _, _, infos = env.step({a: np.zeros(3, np.float32) for a in env.agents})
        frames.append(observations)
        seen.append(infos["Shayke"]["detected"])
    return frames, np.array(seen)


def _in_sight(seed: int, steps: int) -> int:
    """Leading steps in which Shayke can see the leader at all (a sure detector detects it).

    With zero actions the robots stand still while the leader drives off; Shayke's
    view is then only a matter of geometry, the same whatever the detection model.
    """
    sure = _episode(SURE, seed, steps)[1]
    return len(sure) if sure.all() else int(np.argmin(sure))


def test_env_same_seed_same_observations() -> None:
    model = bursty(0.95)
    first, seen = _episode(model, seed=3, steps=400)
    second, again = _episode(model, seed=3, steps=400)
    np.testing.assert_array_equal(seen, again)
    assert len(first) == len(second) > 1
    for a, b in zip(first, second, strict=True):
        assert a.keys() == b.keys()
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent])


def test_env_bursty_misses_come_in_fewer_longer_runs() -> None:
    """Shayke's misses of the leader (692.8 mm, past the knee) while in sight, 10 seeds.

    Far fewer and longer runs with rho 0.95; the totals stay of the same order
    (lower with rho, as the chain starts fired and forgets that over ~20 frames).
    """
    totals = {}
    for rho in (0.0, 0.95):
        missed = runs = 0
        for seed in range(10):
            sight = _in_sight(seed, 50)
            assert sight > 20
            seen = _episode(bursty(rho), seed, steps=50)[1][:sight]
            missed += int((~seen).sum())
            runs += int((np.diff(np.concatenate([[1], seen.astype(np.int8)])) == -1).sum())
        totals[rho] = missed, runs
    (missed_iid, runs_iid), (missed_bursty, runs_bursty) = totals[0.0], totals[0.95]
    assert runs_iid > 20 and runs_bursty > 0
    assert missed_iid / 8 < missed_bursty < missed_iid * 2
    assert runs_bursty * 3 < runs_iid
    assert missed_bursty / runs_bursty > 2 * missed_iid / runs_iid
