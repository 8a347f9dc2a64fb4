"""Where the target lies in the image: detection near the view's edges and at large pans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_env
from formation_env.core.teams import TeamBatch
from formation_env.envs.options import resolve_options
from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel
from formation_env.world.noise import DEFAULT_NOISE, NOISE_FAMILY, NOISE_MODELS, noise_model
from formation_env.world.sensing import Readings, SensorGeometry, sense

FOV = math.radians(35)
EDGE = math.radians(10)


def pair(target: tuple[float, float], *, pan: float = 0.0, model: DetectionModel) -> Readings:
    """Robot 0 at the origin, heading 0, looks at robot 1 at ``target`` (AIBO-like sensor)."""
    geometry = SensorGeometry.uniform(2, pan=(-math.pi / 2, math.pi / 2), fov=(-FOV, FOV),
                                      range_=(0.2, 1.5))  # fmt: skip
    return sense(
        np.array([[0.0, 0.0], list(target)]), np.zeros(2), np.array([pan, 0.0]), geometry,
        np.array([1, -1]), np.zeros((0, 2, 2)), np.ones(2, dtype=bool), np.ones(2), model,
        np.random.default_rng(0),
    )  # fmt: skip


def polar(distance: float, angle: float) -> tuple[float, float]:
    return distance * math.cos(angle), distance * math.sin(angle)


def test_edge_band_falls_linearly_to_zero_at_the_edge() -> None:
    model = DetectionModel(base_probability=1.0, knee=100.0, edge_width=EDGE)
    for inside_deg, expected in ((0.0, 0.0), (2.5, 0.25), (5.0, 0.5), (10.0, 1.0), (20.0, 1.0)):
        angle = FOV - math.radians(inside_deg)
        for side in (1.0, -1.0):
            r = pair(polar(0.5, side * angle), model=model)
            assert r.probability[0] == pytest.approx(expected, abs=1e-9)


def test_the_edge_band_moves_with_the_pan() -> None:
    model = DetectionModel(base_probability=1.0, knee=100.0, edge_width=EDGE)
    pan = math.radians(30)
    centred = pair(polar(0.5, pan), pan=pan, model=model)
    edge = pair(polar(0.5, pan + FOV - math.radians(5)), pan=pan, model=model)
    assert centred.probability[0] == pytest.approx(1.0)
    assert edge.probability[0] == pytest.approx(0.5)


def test_pans_beyond_the_limit_scale_detection() -> None:
    model = DetectionModel(base_probability=1.0, knee=100.0, pan_limit=math.radians(40),
                           pan_factor=0.5)  # fmt: skip
    for pan_deg, expected in ((0, 1.0), (39, 1.0), (-39, 1.0), (41, 0.5), (-60, 0.5)):
        pan = math.radians(pan_deg)
        assert pair(polar(0.5, pan), pan=pan, model=model).probability[0] == expected


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.25, 1.4),
    st.floats(-1.2, 1.2),
    st.floats(-1.5, 1.5),
    st.floats(0.0, 0.6),
    st.floats(0.0, 1.5),
    st.floats(0.0, 1.0),
)
def test_the_kernel_computes_what_the_model_says(d, angle, pan, edge, limit, factor) -> None:
    model = DetectionModel(base_probability=0.9, knee=0.5, falloff=0.4, edge_width=edge,
                           pan_limit=limit, pan_factor=factor)  # fmt: skip
    r = pair(polar(d, angle), pan=pan, model=model)
    axis = math.remainder(angle - pan, 2 * math.pi)
    if not -FOV <= axis <= FOV:
        assert r.probability[0] == 0.0
        return
    gap = min(axis + FOV, FOV - axis)
    assert r.probability[0] == pytest.approx(model.probability(d, 1.0, gap, pan), abs=1e-9)


@pytest.mark.parametrize(
    ("field", "value"),
    [("edge_width", -0.1), ("pan_limit", math.nan), ("pan_factor", 1.5), ("pan_factor", -0.1)],
)
def test_bad_factors_are_named(field: str, value: float) -> None:
    with pytest.raises(ScenarioError) as err:
        DetectionModel(**{field: value})
    assert err.value.field == f"detection.{field}"


def test_the_family_is_five_named_models_with_the_default_first() -> None:
    assert len(NOISE_FAMILY) == 5 and NOISE_FAMILY[0] == DEFAULT_NOISE == "blob-bursts"
    models = [noise_model(name) for name in NOISE_FAMILY]
    assert all(isinstance(m, DetectionModel) for m in models)
    assert len({repr(m) for m in models}) == 5  # no two alike
    assert set(NOISE_FAMILY) <= set(NOISE_MODELS)


def _streams(noise: str, steps: int) -> list[object]:
    options = resolve_options(
        "aibo-diamond", "straight-6m", None, 200, {"detection": NOISE_MODELS[noise]}
    )
    core = TeamBatch(options, 2)
    core.reset([7, 8])
    actions = np.zeros((2, core.n, 3))
    for _ in range(steps):
        core.advance(actions)
    return [[g.bit_generator.state for g in (r.sense, r.fault, r.channel)] for r in core._random]


def test_a_noise_model_leaves_every_random_stream_where_it_was() -> None:
    """Sensing draws the same numbers whatever the model: only their reading changes."""
    base = _streams("blob-bursts", 30)
    for name in NOISE_FAMILY[1:]:
        assert _streams(name, 30) == base


def test_a_model_changes_what_the_robots_see() -> None:
    env_a = formation_env.parallel_env("aibo-diamond", detection=NOISE_MODELS["blob-bursts"])
    env_b = formation_env.parallel_env("aibo-diamond", detection=NOISE_MODELS["blob-near"])
    a, _ = env_a.reset(seed=3)
    b, _ = env_b.reset(seed=3)
    for _ in range(40):
        act = {n: np.zeros(env_a.action_space(n).shape) for n in env_a.agents}
        a, *_ = env_a.step(act)
        b, *_ = env_b.step(act)
    assert any(not np.array_equal(a[n], b[n]) for n in a)
