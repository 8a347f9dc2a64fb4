"""BatchRecorder keeps each team's episode counters as they stood at its last recorded step."""

from __future__ import annotations

import numpy as np

from formation_env.baselines.batch import BatchRecorder
from formation_env.core.teams import TeamBatch
from formation_env.envs.options import resolve_options


def test_a_stopped_team_keeps_the_counts_of_its_last_recorded_step() -> None:
    options = resolve_options("stairs-9-mixed", "obstacles", None, 500, {"leader_agent": True})
    core = TeamBatch(options, 2)
    core.reset([4, 4])
    recorder = BatchRecorder(core)
    rng = np.random.default_rng(0)
    running = np.ones(2, dtype=np.bool_)
    for step in range(160):
        if step == 80:
            running[1] = False  # team 1 stops being recorded; the core steps it on
            stopped = core.events.hidden_target_steps[1].copy(), int(core.events.collisions[1])
        core.advance(rng.uniform(-1.0, 1.0, (2, core.n, 3)))
        recorder.record(running)
    events = core.events
    assert recorder.hidden[0].tolist() == events.hidden_target_steps[0].tolist()
    assert recorder.collisions[0] == events.collisions[0] > 0
    assert recorder.hidden[1].tolist() == stopped[0].tolist()
    assert recorder.collisions[1] == stopped[1]
    # The core did count on for team 1, so the recorder's copy is not just the core's.
    assert events.collisions[1] > stopped[1] or (events.hidden_target_steps[1] > stopped[0]).any()
    metrics = recorder.recorder(1).metrics()
    assert metrics["hidden_target_steps"] == stopped[0].sum()
    assert metrics["collisions"] == stopped[1]
    assert recorder.recorder(1).per_robot()["r3"]["hidden_target_steps"] == stopped[0][3]
