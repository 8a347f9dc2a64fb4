"""A team reset with seed s draws its sensing stream from default_rng(s).spawn(3)[0]."""

from __future__ import annotations

import numpy as np

from formation_env.core.teams import TeamBatch
from formation_env.envs.options import resolve_options


def test_a_reset_team_draws_the_stream_of_its_new_seed() -> None:
    core = TeamBatch(resolve_options("aibo-diamond", None, None, 300, {}), 2)
    core.reset([1, 2])
    for _ in range(3):
        core.advance(np.zeros((2, core.n, 3)))
    n = core.n
    for seed in (7, 11):
        core.reset([seed], [0])  # its first readings draw once
        core.advance(np.zeros((2, core.n, 3)), np.array([True, False]))
        ref = np.random.default_rng(seed).spawn(3)[0]
        ref.random(n), ref.standard_normal(2 * n)
        assert np.array_equal(core.sensing._draws[0], ref.random(n))
        assert np.array_equal(core.sensing._noise[0], ref.standard_normal(2 * n))
