"""The loss-history features of a decision against a replay of the episode's per-step infos."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_env.envs.options import team_markers
from formation_env.tasks import task
from formation_env.wrappers.decisions import big_loss_now
from formation_env.wrappers.features import FEATURE_INDEX, SLOT_FEATURES
from formation_env.wrappers.reassignment import Reassignment

HISTORY = ("target_losses", "colour_losses", "since_loss", "followed_min", "same_colour")


class Replay:
    """Counts, from each env step's infos alone, what the history features should say."""

    def __init__(self, p: Reassignment) -> None:
        self.p = p
        n = p.n
        self.losses = np.zeros((n, n), dtype=int)
        self.last = np.full((n, n), -1)
        self.followed = np.zeros((n, n), dtype=int)
        self.colours = team_markers(p.env.scenario)
        p.on_step = self.watch

    def watch(self) -> None:
        p, step = self.p, self.p.steps + 1  # called before the process counts the step
        for v, a in enumerate(p.names):
            info = p.infos[a]
            if info["target"] is None:
                continue
            u = p.names.index(info["target"])
            self.followed[v, u] += 1
            if big_loss_now(info["frames_lost"], p.env.options.big_loss):
                self.losses[v, u] += 1
                self.last[v, u] = step

    def expected(self, v: int) -> dict[str, np.ndarray]:
        p, dt, n = self.p, self.p.env.options.dt, self.p.n
        current = p.env.assignment[p.names[v]]
        c = None if current is None else p.names.index(current[0])
        out = {name: np.zeros(n) for name in HISTORY}
        for u in range(n):
            if u == v:
                continue
            same = [w for w in range(n) if self.colours[w] == self.colours[u]]
            out["target_losses"][u] = self.losses[v, u] / 10
            out["colour_losses"][u] = self.losses[v, same].sum() / 10
            if self.last[v, u] >= 0:
                out["since_loss"][u] = math.exp(-(p.steps - self.last[v, u]) * dt / 10)
            out["followed_min"][u] = self.followed[v, u] * dt / 60
            out["same_colour"][u] = float(c is not None and self.colours[u] == self.colours[c])
        return out


def _process(name: str, max_cycles: int = 900) -> Reassignment:
    t = task(name)
    return Reassignment(
        t.build_scenario(),
        t.course,
        noise=t.noise,
        big_loss=t.big_loss,
        max_cycles=max_cycles,
        **t.env_options(),
    )


@pytest.mark.parametrize(("name", "seed"), [("colour-blind", 1), ("stuck-pan", 4)])
def test_history_features_replay_the_episode(name: str, seed: int) -> None:
    p = _process(name)
    replay = Replay(p)
    rng = np.random.default_rng(seed)
    p.reset(seed=seed)
    width, decisions, lost = len(SLOT_FEATURES), 0, False
    while not p.done:
        v = p.robot
        rows = p.observation()[: p.num_slots * width].reshape(p.num_slots, width)
        want = replay.expected(v)
        for feature in HISTORY:
            got = rows[: p.n * p.sensors, FEATURE_INDEX[feature]].reshape(p.n, p.sensors)
            for k in range(p.sensors):
                np.testing.assert_allclose(got[:, k], want[feature], atol=1e-6, err_msg=feature)
        lost |= bool(want["target_losses"].any())
        p.apply(int(rng.choice(np.flatnonzero(p.mask()))))
        p.advance()
        decisions += 1
    assert decisions > 3 and lost
