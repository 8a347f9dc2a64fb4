"""The compiled sensing and metrics agree with the numpy implementation they replaced.

Up to the last bits of ``atan2``, ``exp`` and products (numpy's SIMD routines
round differently from the C library's): flags must agree exactly on random
scenes (a flip needs an input within an ulp of a boundary), values to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_sensing import reference_sense_teams, reference_team_metrics

from formation_env.core import TeamBatch
from formation_env.core.graphs import BatchLimits
from formation_env.envs.options import resolve_options
from formation_env.world.config import DetectionModel
from formation_env.world.sensing import SensingFrame, sense_teams

FLAGS = ("in_range", "in_view", "line_of_sight", "visible", "detected", "detector")
VALUES = ("probability", "distance", "bearing", "true_distance", "true_bearing")


def _scene(rng: np.random.Generator, b: int, n: int, s: int):
    positions = rng.uniform(-2.0, 2.0, (b, n, 2))
    targets = np.array(
        [[rng.choice([-1, *[j for j in range(n) if j != i]]) for i in range(n)] for _ in range(b)]
    )
    frame = SensingFrame(
        positions,
        rng.uniform(-np.pi, np.pi, (b, n)),
        rng.uniform(-1.5, 1.5, (b, n)),
        targets,
        rng.random((b, n)) > 0.1,
        rng.random((b, n)) > 0.5,
    )
    limits = BatchLimits(
        rng.uniform(-2, 0, (b, n)),
        rng.uniform(0, 2, (b, n)),
        rng.uniform(-1.0, -0.2, (b, n)),
        rng.uniform(0.2, 1.0, (b, n)),
        rng.uniform(0.0, 0.5, (b, n)),
        rng.uniform(1.5, 4.0, (b, n)),
    )
    radii = rng.uniform(0.05, 0.3, n)
    segments = rng.uniform(-2.0, 2.0, (s, 2, 2))
    return frame, limits, radii, segments


@pytest.mark.parametrize("rho", [0.0, 0.9])
@pytest.mark.parametrize(("b", "n", "s"), [(1, 4, 0), (7, 9, 3), (3, 20, 12)])
def test_sensing_kernel_agrees_with_numpy(rho: float, b: int, n: int, s: int) -> None:
    rng = np.random.default_rng(b * 100 + n + s)
    model = DetectionModel(
        base_probability=0.9, knee=1.0, falloff=0.5, miss_correlation=rho,
        distance_noise=0.02, bearing_noise=0.01,
    )  # fmt: skip
    for trial in range(20):
        frame, limits, radii, segments = _scene(rng, b, n, s)
        visibility = rng.uniform(0.5, 1.0, n)
        seeds = [trial * 31 + k for k in range(b)]
        got = sense_teams(frame, limits, radii, visibility, segments, model,
                          [np.random.default_rng(x) for x in seeds])  # fmt: skip
        want = reference_sense_teams(frame, limits, radii, visibility, segments, model,
                                     [np.random.default_rng(x) for x in seeds])  # fmt: skip
        for name in FLAGS:
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
        for name in VALUES:
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12,
                                       atol=1e-12, err_msg=name)  # fmt: skip
    assert got.visible.any() and not got.visible.all()


@pytest.mark.parametrize("scenario", ["aibo-diamond", "stairs-9-mixed"])
def test_metrics_kernel_agrees_with_numpy(scenario: str) -> None:
    core = TeamBatch(resolve_options(scenario, "turns", None, 1500, {}), 5)
    core.reset([0, 1, 2, 3, 4])
    rng = np.random.default_rng(0)
    core.set_leader(2, 1)
    for _ in range(60):
        core.advance(rng.uniform(-1, 1, (5, core.n, 3)))
        got = core.metrics
        want = reference_team_metrics(
            core.world.positions, core.world.headings, core.graphs, core.frames_lost, core.options
        )
        for name in ("position_error_m", "distance_error_m", "angle_error_rad", "leader_offset_m"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-12,
                                       atol=1e-12, err_msg=name)  # fmt: skip
        for name in ("in_distance", "in_angle", "connected", "legal"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
