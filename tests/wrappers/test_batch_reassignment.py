"""BatchReassignment: team b decides exactly as the one-team Reassignment with its seed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.wrappers.batch_reassignment import BatchReassignment
from formation_env.wrappers.reassignment import Reassignment, choose

SETTINGS: dict[str, Any] = {"max_cycles": 400, "decision_interval": 60}
SEEDS = [0, 4, 9]


def _single(name: str, seed: int) -> dict[str, Any]:
    p = Reassignment("aibo-diamond", **SETTINGS)
    rng = np.random.default_rng(seed + 100)
    rewards = [p.reset(seed)]
    decisions = []
    while not p.done:
        obs, mask = p.observation(), p.mask()
        slot = choose(name, p, rng)
        decisions.append((p.robot, p.pending[0][1], obs, mask, slot))
        p.apply(slot)
        if not p.pending:
            rewards.append(p.advance())
    return {
        "decisions": decisions,
        "rewards": rewards,
        "metrics": p.metrics(),
        "per_robot": p.per_robot(),
        "finished": p.finished,
        "truncated": p.truncated,
        "steps": p.steps,
    }


def _batch(name: str, seeds: list[int]) -> list[dict[str, Any]]:
    process = BatchReassignment(len(seeds), "aibo-diamond", **SETTINGS)
    rngs = [np.random.default_rng(s + 100) for s in seeds]
    process.reset(seeds)
    process.advance()
    taken = process.take_rewards()
    out: list[dict[str, Any]] = [{"decisions": [], "rewards": [r]} for r in taken.tolist()]
    while not process.done.all():
        ready = []
        for t, team in enumerate(process.teams):
            while team.pending:
                obs, mask = team.observation(), team.mask()
                slot = choose(name, team, rngs[t])
                out[t]["decisions"].append((team.robot, team.pending[0][1], obs, mask, slot))
                team.apply(slot)
            if not team.done:
                ready.append(t)
        process.advance()
        rewards = process.take_rewards()
        for t in ready:
            out[t]["rewards"].append(float(rewards[t]))
    for t, team in enumerate(process.teams):
        out[t].update(
            metrics=team.metrics(),
            per_robot=team.per_robot(),
            finished=team.finished,
            truncated=team.truncated,
            steps=team.steps,
        )
    return out


@pytest.mark.parametrize("name", ["nearest", "cost", "random"])
def test_each_team_of_the_batch_decides_as_the_single_process(name: str) -> None:
    batch = _batch(name, SEEDS)
    for t, seed in enumerate(SEEDS):
        single = _single(name, seed)
        got = batch[t]
        assert len(got["decisions"]) == len(single["decisions"]) > 0, seed
        for k, (a, c) in enumerate(zip(got["decisions"], single["decisions"], strict=True)):
            assert a[0] == c[0] and a[1] == c[1] and a[4] == c[4], (seed, k)
            assert np.array_equal(a[2], c[2]), (seed, k)  # observations, bit for bit
            assert np.array_equal(a[3], c[3]), (seed, k)
        assert got["rewards"] == single["rewards"]
        assert got["metrics"] == single["metrics"]
        assert got["per_robot"] == single["per_robot"]
        for key in ("finished", "truncated", "steps"):
            assert got[key] == single[key], key


def test_a_reset_team_starts_over_while_the_others_wait() -> None:
    process = BatchReassignment(2, "aibo-diamond", max_cycles=300)
    process.reset([1, 2])
    process.advance()
    steps = [team.steps for team in process.teams]
    process.reset([1], [0])
    assert process.teams[0].steps == 0 and process.teams[1].steps == steps[1]
    assert not process.teams[0].pending and process.rewards[0] == 0.0
    process.advance()
    assert process.teams[0].steps == steps[0]  # the same seed, the same first decision
    assert process.teams[1].steps == steps[1]  # team 1 waited for its choice


def test_several_thresholds_are_refused() -> None:
    with pytest.raises(ScenarioError, match=r"^big_loss:"):
        BatchReassignment(2, big_loss=[8, 11])


def test_deciding_as_soon_as_a_team_is_ready_changes_no_team() -> None:
    # every=False: the ready teams decide while the others run on (an asynchronous driver)
    process = BatchReassignment(len(SEEDS), "aibo-diamond", **SETTINGS)
    process.reset(SEEDS)
    got: list[list[tuple[int, int]]] = [[] for _ in SEEDS]
    while not process.done.all():
        process.advance(every=False)
        ready = [t for t, team in enumerate(process.teams) if team.pending]
        assert ready or process.done.all()
        for t in ready:
            team = process.teams[t]
            while team.pending:
                slot = choose("nearest", team, np.random.default_rng(0))
                got[t].append((team.steps, slot))
                team.apply(slot)
    for t, seed in enumerate(SEEDS):
        p = Reassignment("aibo-diamond", **SETTINGS)
        p.reset(seed)
        want = []
        while not p.done:
            slot = choose("nearest", p, np.random.default_rng(0))
            want.append((p.steps, slot))
            p.apply(slot)
            if not p.pending:
                p.advance()
        assert got[t] == want
        assert process.teams[t].metrics() == p.metrics()
