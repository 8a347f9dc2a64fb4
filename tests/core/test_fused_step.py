"""step_core (the compiled step of the running teams) equals TeamBatch.advance, bit for bit."""

from __future__ import annotations

import numpy as np

from formation_env.core.fused import fusable, fused_done, fused_state
from formation_env.core.teams import TeamBatch
from formation_env.envs.options import resolve_options
from formation_env.kernels.batch_step import step_core
from formation_env.world.noise import noise_model


def _batch() -> TeamBatch:
    detection = noise_model("blob-bursts")
    options = resolve_options("aibo-diamond", None, None, 400, {"detection": detection})
    core = TeamBatch(options, 3)
    core.reset([3, 5, 8])
    return core


def _state(core: TeamBatch) -> list[np.ndarray]:
    s, w = core.sensing, core.world
    return [
        w.positions, w.headings, w.speeds, w.turn_rates, core.pans, core.steps, s.frames_lost,
        s.little, s.big, s.last, s.flags, s.values, s.detector, core.events.hidden_target_steps,
        core.events.collisions, core.leaders._s, core.leaders.done,
    ]  # fmt: skip


def test_the_compiled_step_is_the_python_step() -> None:
    a, b = _batch(), _batch()
    for core in (a, b):
        core.set_leader_speed(2, 0.5)
    rng = np.random.default_rng(0)
    for k in range(120):
        running = rng.random(3) < 0.7
        if not running.any():
            continue
        if k == 40:
            for core in (a, b):
                core.set_paused(1, True)
        commands = rng.uniform(-1.0, 1.0, (3, a.n, 3))
        a.advance(commands, running)
        assert fusable(b, running)
        drive, world, sensing, events = fused_state(b)
        step_core(running, commands, b._sense_rngs(), drive, world, sensing, events)
        fused_done(b, running, 1)
        for x, y in zip(_state(a), _state(b), strict=True):
            assert np.array_equal(x, y, equal_nan=True), k
    assert [w._steps for w in a.world.worlds] == [w._steps for w in b.world.worlds]
    assert [c.clock for c in a.channels] == [c.clock for c in b.channels]
    assert np.array_equal(a.metrics.position_error_m, b.metrics.position_error_m)
