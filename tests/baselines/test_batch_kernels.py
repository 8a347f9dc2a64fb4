"""The batched runner's kernels against the numpy code they replace, bit for bit."""

from __future__ import annotations

import numpy as np

from formation_env.baselines.batch_kernels import record_step, scan_protocols
from formation_env.envs import layout

FRAMES_LOST = layout.obs_index("frames_lost")
HAS_TARGET = layout.obs_index("has_target")
INBOX = layout.obs_index("inbox")


def test_record_step_sums_as_numpy_does() -> None:
    rng = np.random.default_rng(3)
    b, n = 7, 5
    shape = (b, n)
    steps, connected_steps = np.zeros(b, np.int64), np.zeros(b, np.int64)
    follow, in_d, in_a, in_b = (np.zeros(shape, np.int64) for _ in range(4))
    position, distance, angle = (np.zeros(shape) for _ in range(3))
    little, big = np.zeros(shape, np.int64), np.zeros(shape, np.int64)
    teams = np.zeros((b, 2), np.int64)
    counts = np.zeros((b, n, 6), np.int64)
    sums = np.zeros((b, n, 3))
    for _ in range(300):
        running = rng.random(b) < 0.8
        connected = rng.random(b) < 0.7
        follows = rng.random(shape) < 0.75
        values = rng.normal(size=(b, n, 5)) * 10.0 ** rng.uniform(-3, 2)
        values[rng.random((b, n, 5)) < 0.02] = np.nan  # undefined errors stay undefined
        within = rng.random((b, n, 2)) < 0.5
        lows, bigs = rng.integers(0, 9, shape), rng.integers(0, 9, shape)
        # the numpy code of BatchRecorder.record before the kernel
        steps += running
        connected_steps += running & connected
        on = running[:, None] & follows
        follow += on
        position += np.where(on, values[..., 0], 0.0)
        distance += np.where(on, values[..., 1], 0.0)
        angle += np.where(on, np.degrees(values[..., 2]), 0.0)
        in_d += on & within[..., 0]
        in_a += on & within[..., 1]
        in_b += on & within[..., 0] & within[..., 1]
        little = np.where(running[:, None], lows, little)
        big = np.where(running[:, None], bigs, big)
        record_step(
            running, connected, follows, values[..., 0], values[..., 1], values[..., 2],
            within[..., 0], within[..., 1], lows, bigs, teams, counts, sums,
        )  # fmt: skip
    np.testing.assert_array_equal(teams, np.stack([steps, connected_steps], axis=1))
    np.testing.assert_array_equal(counts, np.stack([follow, in_d, in_a, in_b, little, big], -1))
    expected = np.stack([position, distance, angle], axis=-1)
    assert expected.tobytes() == sums.tobytes()  # the same bits, NaNs included


def test_scan_protocols_finds_busy_teams_as_numpy_does() -> None:
    rng = np.random.default_rng(4)
    b, n = 9, 4
    idle, idle_cycles = np.zeros(b, np.int64), np.zeros(b, np.int64)
    ref_idle, ref_cycles = idle.copy(), idle_cycles.copy()
    lost, mail = np.zeros((b, n), np.bool_), np.zeros((b, n), np.bool_)
    busy = np.zeros(b, np.int64)
    for _ in range(200):
        obs = rng.random((b, n, len(layout.OBSERVATION))).astype(np.float32)
        obs[..., FRAMES_LOST] = rng.integers(0, 8, (b, n))
        obs[..., HAS_TARGET] = rng.random((b, n)) < 0.8
        obs[..., INBOX] = rng.integers(0, 2, (b, n)) * (rng.random((b, n)) < 0.2)
        big = rng.integers(3, 7, b)
        active, running, cyclic = (rng.random(b) < p for p in (0.2, 0.85, 0.3))
        # the numpy code of ScriptedTeams._step_protocols before the kernel
        ref_lost = (obs[..., FRAMES_LOST] > big[:, None]) & (obs[..., HAS_TARGET] > 0.5)
        ref_mail = obs[..., INBOX] > 0
        ref_busy = ref_mail.any(axis=1) | ref_lost.any(axis=1) | active
        off = running & ~ref_busy
        ref_idle += off
        ref_cycles += off & cyclic
        count = scan_protocols(
            obs, FRAMES_LOST, HAS_TARGET, INBOX, big, active, running, cyclic,
            idle, idle_cycles, lost, mail, busy,
        )  # fmt: skip
        np.testing.assert_array_equal(busy[:count], np.flatnonzero(running & ref_busy))
        np.testing.assert_array_equal(lost, ref_lost)
        np.testing.assert_array_equal(mail, ref_mail)
        np.testing.assert_array_equal(idle, ref_idle)
        np.testing.assert_array_equal(idle_cycles, ref_cycles)


def test_batched_teams_share_one_reassignment_memo_and_match_single_runs() -> None:
    from formation_env.baselines.batch import ScriptedTeams, run_scripted_batch
    from formation_env.baselines.run import run_scripted
    from formation_env.core import TeamBatch
    from formation_env.envs.options import resolve_options
    from formation_env.world.noise import noise_model

    options = resolve_options(
        "aibo-diamond",
        "straight-6m",
        None,
        60,
        {"detection": noise_model("blob-bursts"), "big_loss": 4},
    )
    core = TeamBatch(options, 3)
    core.reset([0, 1, 2])
    teams = ScriptedTeams(core, "dynamic", {})
    assert teams.protocols is not None
    memos = {id(p._team.reassigned) for p in teams.protocols}
    assert len(memos) == 1
    seeds = [5, 1, 5]  # teams 0 and 2 see the same losses: the second computes nothing
    batch = run_scripted_batch(
        "dynamic", "aibo-diamond", "straight-6m", seeds, big_loss=4,
        detection=noise_model("blob-bursts"), max_cycles=300,
    )  # fmt: skip
    for seed, result in zip(seeds, batch, strict=True):
        alone = run_scripted(
            "dynamic", "aibo-diamond", "straight-6m", big_loss=4,
            detection=noise_model("blob-bursts"), max_cycles=300, seed=seed,
        )  # fmt: skip
        assert result.metrics == alone.metrics
        assert result.events == alone.events
    assert batch[0].events  # the protocol switched
