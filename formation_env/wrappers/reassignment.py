"""Decision points, candidate edges, masks and features of learned target reassignment.

:class:`Reassignment` runs ``formation_v0`` with the thesis's scripted
controller driving every robot, and stops at *decision points*: when a
follower's loss run passes the big-loss threshold (where the thesis's
switching protocol would start), again each further ``big_loss + 1`` frames
that the same run goes on (a choice that did not bring the target back is
another big loss of that edge), and optionally every ``decision_interval``
steps for the follower that has lost its target longest. There someone (a
learned policy, or one of :data:`CHOOSERS`) picks the robot's new
``(target, sensor)``; the wrappers of this package expose that choice.

The team does not stop to wait (nobody broadcasts "wait for me"): the choice
is centralised and instantaneous, so every chooser, the thesis's own
(``cost``, Algorithm 9 on the impossible-monitoring table) included, works
under the same mechanics and only the choice differs.

Actions are *slots*: ``slot = target_id * S + sensor`` with ``S`` the most
sensors any robot has, and one last slot, ``keep`` (``N * S``), that leaves
the edge as it is. A slot is legal (:meth:`Reassignment.mask`) when its edge
is in the current monitoring multi-graph (the impossible-monitoring table
removes an edge whose entry reaches 1) and following it keeps the graph legal:
the target reaches the leader without passing through the deciding robot
(no cycle). ``keep`` is always legal.

Observation of the deciding robot (:meth:`Reassignment.observation`): per slot
the :data:`SLOT_FEATURES`, then :data:`ROBOT_FEATURES`; float32, flat, of
length ``(N * S + 1) * len(SLOT_FEATURES) + len(ROBOT_FEATURES)`` (the keep
slot's row describes the current edge).

Reward between two decision points: the sum over the env steps in between of
``connected_weight * connected + formation_weight * share of followers within
both tolerances`` (Section 5.2's connectivity and formation-maintenance
measures), so an episode's return is about
``steps * (connected_pct + formation_pct_both) / 200`` with the default weights.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from formation_env.baselines.controller import FormationController
from formation_env.baselines.episode import EpisodeRecorder
from formation_env.baselines.messages import ProtocolStats
from formation_env.errors import ScenarioError
from formation_env.graphs.switching import Update, additive_update
from formation_env.world.noise import noise_model
from formation_env.wrappers.choosers import CHOOSERS, choose
from formation_env.wrappers.decisions import DecisionPoints, as_slot, big_loss_now
from formation_env.wrappers.features import ROBOT_FEATURES, SLOT_FEATURES

__all__ = [
    "CHOOSERS",
    "ROBOT_FEATURES",
    "SLOT_FEATURES",
    "Reassignment",
    "as_slot",
    "check_settings",
    "choose",
]


def check_settings(
    decision_interval: int | None,
    table_step: float,
    connected_weight: float,
    formation_weight: float,
    noise: str,
    env_options: dict[str, Any],
) -> tuple[Update, dict[str, Any]]:
    """Check the process's own settings; return the table's update and the env's options.

    Shared by the one-team and the batched process (the arguments are theirs).

    Raises:
        ScenarioError: A bad setting, named.
    """
    if decision_interval is not None and (
        isinstance(decision_interval, bool)
        or not isinstance(decision_interval, int)
        or decision_interval < 1
    ):
        raise ScenarioError(
            "decision_interval",
            f"expected None or a whole number >= 1, got {decision_interval!r}",
        )
    if not 0.0 < table_step <= 1.0:
        raise ScenarioError("table_step", f"must be in (0, 1], got {table_step!r}")
    for name, w in (
        ("connected_weight", connected_weight),
        ("formation_weight", formation_weight),
    ):
        if not math.isfinite(w):
            raise ScenarioError(name, f"must be finite, got {w!r}")
    detection = noise_model(noise)
    options = dict(env_options)
    if detection is not None:
        options.setdefault("detection", detection)
    return additive_update(Fraction(table_step).limit_denominator(10**6)), options


class Reassignment(DecisionPoints):
    """The decision process behind the reassignment wrappers (see the module docstring).

    Args:
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        big_loss: Consecutive lost frames that make a decision point (frames);
            a sequence draws one of them per episode (from the episode's seed),
            to train one policy across thresholds.
        noise: A detection-noise name of :data:`~formation_env.world.noise.NOISE_MODELS`.
        decision_interval: Also decide every this many steps (``None``: only after losses).
        table_step: Impossible-monitoring entry added per big loss of an edge.
        max_cycles: Env steps before the episode is truncated.
        connected_weight: Reward per step the team is connected.
        formation_weight: Reward per step for the share of followers in formation.
        **env_options: Further options of ``formation_v0``.

    Raises:
        ScenarioError: A bad setting, named.
    """

    def __init__(
        self,
        scenario: Any = "aibo-diamond",
        course: Any = None,
        *,
        big_loss: int | Sequence[int] = 11,
        noise: str = "blob-bursts",
        decision_interval: int | None = None,
        table_step: float = 0.25,
        max_cycles: int = 3000,
        connected_weight: float = 0.5,
        formation_weight: float = 0.5,
        **env_options: Any,
    ) -> None:
        from formation_env.envs import parallel_env

        update, options = check_settings(
            decision_interval, table_step, connected_weight, formation_weight, noise, env_options
        )
        thresholds = (big_loss,) if isinstance(big_loss, int | np.integer) else tuple(big_loss)
        if not thresholds:
            raise ScenarioError("big_loss", "names no threshold")
        self._envs: dict[int, Any] = {}
        for threshold in thresholds:
            if threshold not in self._envs:
                self._envs[threshold] = parallel_env(
                    scenario, course, max_cycles=max_cycles, big_loss=threshold, **options
                )
        self.thresholds: tuple[int, ...] = tuple(self._envs)
        self.env: Any = self._envs[self.thresholds[0]]
        self._draw = np.random.default_rng()
        self.controller = FormationController(self.env)
        self.decision_interval = decision_interval
        self.on_step: Callable[[], None] | None = None
        """Called after every env step (e.g. to grab a rendered frame); ``None``: nothing."""
        self.weights = (float(connected_weight), float(formation_weight))
        self._set_up(update)
        self.done = True

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> float:
        """Start an episode and run to its first decision point; return the reward so far."""
        if len(self.thresholds) > 1:
            if seed is not None:
                self._draw = np.random.default_rng([seed, 7])
            self.env = self._envs[self.thresholds[int(self._draw.integers(len(self.thresholds)))]]
        self.observations, self.infos = self.env.reset(seed=seed)
        self.controller.reset()
        self._new_episode()
        self.recorder = EpisodeRecorder(
            self.env.options.dt,
            {
                a: (float(x), float(y))
                for a, (x, y) in zip(self.names, self.env.formation_positions, strict=True)
            },
        )
        self.finished = False
        self.truncated = False
        self.done = False
        self.steps = 0
        return self.advance()

    def advance(self) -> float:
        """Run the scripted team until a decision is pending or the episode ends.

        Returns:
            The reward accrued over the env steps run.
        """
        reward = 0.0
        big = self.env.options.big_loss
        wc, wf = self.weights
        while not self.pending and not self.done:
            actions = self.controller.act(self.observations)
            self.observations, _, terms, truncs, self.infos = self.env.step(actions)
            if self.on_step is not None:
                self.on_step()
            self.recorder.record(self.infos)
            self.steps += 1
            team = next(iter(self.infos.values()))["team"]
            followers = [i for i in self.infos.values() if i["target"] is not None]
            share = (
                sum(bool(i["in_distance"] and i["in_angle"]) for i in followers) / len(followers)
                if followers
                else 0.0
            )
            reward += wc * bool(team["connected"]) + wf * share
            for v, name in enumerate(self.names):
                info = self.infos[name]
                if info["target"] is not None and big_loss_now(info["frames_lost"], big):
                    self._record_loss(v, info["target"], info["sensor"])
                    self.pending.append((v, False))
            if self.decision_interval and self.steps % self.decision_interval == 0:
                self._periodic()
            self.finished = any(terms.values())
            self.truncated = any(truncs.values()) and not self.finished
            self.done = not self.env.agents
        if self.done:
            self.pending.clear()
        return reward

    def _periodic(self) -> None:
        pending = {v for v, _ in self.pending}
        lost = [
            (self.infos[a]["frames_lost"], -v)
            for v, a in enumerate(self.names)
            if self.infos[a]["target"] is not None and v not in pending
        ]
        if lost:
            self.pending.append((-max(lost)[1], True))

    # ----------------------------------------------------------------- metrics
    def metrics(self) -> dict[str, float]:
        """The episode's metrics (keys of :data:`~formation_env.baselines.METRIC_KEYS`)."""
        self._require_episode()
        return self.recorder.metrics(ProtocolStats(switches=self.switches))

    def per_robot(self) -> dict[str, dict[str, float]]:
        """Per-robot measures of the episode, as ``EpisodeResult.per_robot``."""
        self._require_episode()
        return self.recorder.per_robot()
