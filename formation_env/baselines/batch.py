"""Scripted episodes of many teams at once, scored as single episodes are.

:func:`run_scripted_batch` runs one scripted policy on ``B`` teams of the same
settings with different seeds in one :class:`~formation_env.core.TeamBatch`:
the follower law, tracker and pan control for all teams in one call of the
batched controller, the switching protocol per team (it works only when a
loss or a message happens; idle teams cost nothing; with the formation aids
every team exchanges messages every step, and its aids and protocol run every
step as :class:`~formation_env.baselines.policy.ScriptedPolicy` runs them),
and the scores
accumulated on arrays. Team ``b``'s :class:`EpisodeResult` is exactly the one
:func:`~formation_env.baselines.run.run_scripted` gives for its seed: the
same floats, the same switch events.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines import kernels as k
from formation_env.baselines.aids import FormationAids, aids_on, uses_feed
from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.batch_kernels import (
    FLOAT_SUMS,
    INT_SUMS,
    TEAM_SUMS,
    record_step,
    scan_protocols,
)
from formation_env.baselines.diagnosis import DIAGNOSE, PanWatch
from formation_env.baselines.episode import EpisodeRecorder, EpisodeResult
from formation_env.baselines.episode_metrics import _LeaderSums, _Sums
from formation_env.baselines.policy import split_params
from formation_env.baselines.protocol import SwitchingProtocol
from formation_env.baselines.protocol_team import ReassignMemo
from formation_env.core.observe import observations
from formation_env.core.team import TeamView
from formation_env.core.teams import TeamBatch
from formation_env.envs import layout
from formation_env.envs.options import resolve_options
from formation_env.errors import ScenarioError
from formation_env.interrupts import raise_if_interrupted
from formation_env.kernels.measures import add_leader_measures
from formation_env.world.config import ChannelConfig, Fault

__all__ = ["BatchRecorder", "ScriptedTeams", "run_scripted_batch"]

_INBOX = layout.obs_index("inbox")
_FRAMES_LOST = layout.obs_index("frames_lost")
_HAS_TARGET = layout.obs_index("has_target")


class BatchRecorder:
    """:class:`EpisodeRecorder`'s sums for ``B`` teams, as ``(B, N)`` arrays.

    Every step adds, per team still running, the same floats in the same
    order as the single recorder does, so :meth:`recorder` can hand back an
    :class:`EpisodeRecorder` of team ``b`` whose metrics are bit for bit the
    single episode's.
    """

    def __init__(self, core: TeamBatch) -> None:
        b, n = core.num_teams, core.n
        self.core = core
        # The sums live in three arrays (one kernel call a step); the
        # attributes below are views of their columns.
        self._teams = np.zeros((b, len(TEAM_SUMS)), dtype=np.int64)
        self._counts = np.zeros((b, n, len(INT_SUMS)), dtype=np.int64)
        self._sums = np.zeros((b, n, len(FLOAT_SUMS)))
        self.steps, self.connected = (self._teams[:, k] for k in range(len(TEAM_SUMS)))
        counts = (self._counts[..., k] for k in range(len(INT_SUMS)))
        self.follow_steps, self.in_distance, self.in_angle, self.in_both, self.little, self.big = (
            counts
        )
        self.position, self.distance, self.angle = (
            self._sums[..., k] for k in range(len(FLOAT_SUMS))
        )
        self.leader_sums = np.zeros((b, n, 6))
        # The core's episode counters as they stood at each team's last recorded step.
        self.hidden = np.zeros((b, n), dtype=np.int64)
        self.collisions = np.zeros(b, dtype=np.int64)
        self.slowdown = np.zeros(b)  # sum over steps of 1 - the leader's speed fraction
        self._formation = np.ascontiguousarray(core.start)

    def record(self, running: np.ndarray) -> None:
        """Add this step of the teams where ``running`` (``(B,)`` bool) is set."""
        core = self.core
        m = core.metrics
        add_leader_measures(
            np.ascontiguousarray(m.leader_offset_m),
            self._formation,
            core.graphs.leader,
            running,
            self.leader_sums,
        )
        record_step(
            running, m.connected, core.graphs.follows, m.position_error_m, m.distance_error_m,
            m.angle_error_rad, m.in_distance, m.in_angle, core.little_losses, core.big_losses,
            self._teams, self._counts, self._sums,
        )  # fmt: skip
        events = core.events
        np.copyto(self.hidden, events.hidden_target_steps, where=running[:, None])
        np.copyto(self.collisions, events.collisions, where=running)
        speed = core.leader_speed
        slow = running & (speed != 1.0)
        self.slowdown[slow] += 1.0 - speed[slow]

    def restart(self, teams: Sequence[int]) -> None:
        """Zero the sums of ``teams`` (their episodes start again)."""
        rows = np.asarray(teams, dtype=np.intp)
        for sums in (self._teams, self._counts, self._sums, self.leader_sums, self.hidden):
            sums[rows] = 0
        self.collisions[rows] = 0
        self.slowdown[rows] = 0.0

    def recorder(self, team: int) -> EpisodeRecorder:
        """Team ``team``'s sums as an :class:`EpisodeRecorder` (for its metrics)."""
        names = self.core.names
        formation = {
            n: (float(x), float(y)) for n, (x, y) in zip(names, self._formation, strict=True)
        }
        rec = EpisodeRecorder(self.core.options.dt, formation)
        rec.steps = int(self.steps[team])
        rec.connected_steps = int(self.connected[team])
        rec.collisions = int(self.collisions[team])
        rec.slowdown = float(self.slowdown[team])
        b = team
        for i, name in enumerate(names):
            rec._robots[name] = _Sums(
                int(self.follow_steps[b, i]),
                float(self.position[b, i]),
                float(self.distance[b, i]),
                float(self.angle[b, i]),
                int(self.in_distance[b, i]),
                int(self.in_angle[b, i]),
                int(self.in_both[b, i]),
            )
            s = self.leader_sums[b, i]
            if s[0] > 0:
                rec._leader[name] = _LeaderSums(int(s[0]), *(float(v) for v in s[1:]))
        rec._last = {
            name: {
                "little_losses": int(self.little[b, i]),
                "big_losses": int(self.big[b, i]),
                "hidden_target_steps": int(self.hidden[b, i]),
            }
            for i, name in enumerate(names)
        }
        return rec


def run_scripted_batch(
    policy: str,
    scenario: Any,
    course: Any,
    seeds: Sequence[int],
    *,
    faults: Sequence[Fault | str] = (),
    message_loss: float = 0.0,
    latency: int = 1,
    big_loss: int | None = None,
    max_cycles: int = 1500,
    policy_params: dict[str, Any] | None = None,
    **env_options: Any,
) -> list[EpisodeResult]:
    """One episode of the scripted ``policy`` per seed, all teams stepped together.

    The arguments are those of :func:`~formation_env.baselines.run.run_scripted`
    (without ``video``), with one seed per team. Returns one
    :class:`EpisodeResult` per seed, in order, each equal to ``run_scripted``'s.

    Raises:
        ScenarioError: A bad setting, named; ``seeds`` empty.
    """
    if not seeds:
        raise ScenarioError("seeds", "expected at least one seed")
    options = dict(env_options)
    if big_loss is not None:
        options["big_loss"] = big_loss
    options["faults"] = tuple(f if isinstance(f, Fault) else Fault.from_spec(f) for f in faults)
    options["channel"] = ChannelConfig(latency=latency, loss=message_loss)
    resolved = resolve_options(scenario, course, None, max_cycles, options)
    core = TeamBatch(resolved, len(seeds))
    core.reset(list(seeds))
    teams = ScriptedTeams(core, policy, policy_params or {})
    recorder = BatchRecorder(core)
    running = np.ones(core.num_teams, dtype=np.bool_)
    finished = np.zeros(core.num_teams, dtype=np.bool_)
    while running.any():
        raise_if_interrupted()  # a Ctrl-C that pymunk's callbacks swallowed: stop here
        teams.step(running)
        recorder.record(running)
        done = core.finished & running
        finished |= done
        running &= ~(done | core.truncated)
    teams.settle()
    protocols, views = teams.protocols, teams.views
    results = []
    for t, view in enumerate(views):
        stats = protocols[t].stats if protocols is not None else None
        rec = recorder.recorder(t)
        results.append(
            EpisodeResult(
                metrics=rec.metrics(stats),
                per_robot=rec.per_robot(),
                finished=bool(finished[t]),
                steps=rec.steps,
                seed=seeds[t],
                events=tuple(getattr(stats, "events", ())),
                final_assignment=dict(view.assignment),
                leader=view.leader,
            )
        )
    return results


class ScriptedTeams:
    """The scripted policy driving every team of a started batch.

    Args:
        core: The batch (reset before use).
        policy: A name of :data:`~formation_env.baselines.policy.POLICIES`.
        params: Controller gains and protocol settings by name.

    Attributes:
        views: Each team through the one-team API (what its protocol sees).
        controller: The batched follower controller.
        protocols: Each team's switching protocol (``None`` for ``fixed``).
        aids: Each team's formation aids (``None`` when every aid is off).

    Raises:
        ScenarioError: An unknown policy or parameter, or a bad value.
    """

    def __init__(self, core: TeamBatch, policy: str, params: Mapping[str, Any]) -> None:
        gains, config = split_params(policy, params)
        options = core.options
        self.core = core
        self.views = [TeamView(core, t) for t in range(core.num_teams)]
        memo: ReassignMemo = {}  # every team's Algorithm 9 results (one multi-graph)
        # dynamic-diagnose: every team's commanded and measured pans, fed here
        self._watch = (
            PanWatch(core.max_pan_rate, options.dt, core.num_teams) if policy == DIAGNOSE else None
        )
        self.controller = BatchFormationController(
            list(core.names), options.dt, options.dynamics, core.num_teams,
            reverse=options.can_reverse, **gains,
        )  # fmt: skip
        b, n = core.num_teams, core.n
        g = self.controller.gains
        # The formation aids, per team; they write their feed rows into one array.
        self._feed = np.zeros((b, n, k.NUM_FEED))
        self._fed = uses_feed(g)
        self.aids: list[FormationAids] | None = (
            [
                FormationAids(v, self.controller, t, self._feed[t : t + 1])
                for t, v in enumerate(self.views)
            ]
            if aids_on(g)
            else None
        )
        self.protocols: list[SwitchingProtocol] | None = (
            None
            if policy == "fixed"
            else [
                SwitchingProtocol(
                    view,
                    variant=policy,
                    reassign_memo=memo,
                    pan_watch=None if self._watch is None else (self._watch, t),
                    **config,
                )
                for t, view in enumerate(self.views)
            ]
        )
        self._names = list(core.names)
        self._halted = np.zeros((b, n), dtype=np.bool_)
        # Idle steps are only counted here and handed to a team's protocol
        # before its next busy step (or when its stats are read).
        self._active = np.zeros(b, dtype=np.bool_)
        self._idle = np.zeros(b, dtype=np.int64)
        self._idle_cycles = np.zeros(b, dtype=np.int64)
        self._big = np.array([p.big_loss for p in self.protocols or ()], dtype=np.int64)
        self._lost = np.zeros((b, core.n), dtype=np.bool_)
        self._mail = np.zeros((b, core.n), dtype=np.bool_)
        self._busy = np.zeros(b, dtype=np.int64)

    def restart(self, teams: Sequence[int]) -> None:
        """Forget ``teams``' estimates and protocol state (call after resetting them)."""
        self.controller.reset(teams)
        if self.aids is not None:
            for t in teams:
                self.aids[t].reset()
        if self._watch is not None:
            self._watch.reset(teams)
        if self.protocols is not None:
            for t in teams:
                self.protocols[t].reset()
                self._big[t] = self.protocols[t].big_loss
            rows = list(teams)
            self._active[rows] = False
            self._idle[rows] = 0
            self._idle_cycles[rows] = 0

    def settle(self) -> None:
        """Hand every team's counted idle steps to its protocol (before reading its stats)."""
        for t in np.flatnonzero(self._idle).tolist():
            self._settle(t)

    def _settle(self, t: int) -> None:
        assert self.protocols is not None
        self.protocols[t].idle_steps(int(self._idle[t]), int(self._idle_cycles[t]))
        self._idle[t] = 0
        self._idle_cycles[t] = 0

    def step(self, running: npt.NDArray[np.bool_]) -> None:
        """One step of every team in ``running``; the others stand still, untouched."""
        core = self.core
        obs = observations(core)
        halted = self._halted
        live = np.repeat(running[:, None], core.n, axis=1)
        if self._watch is not None:
            self._watch.observe(obs)
        if self.aids is not None:
            self._step_aided(obs, running, live)
            return
        if self.protocols is not None:
            halted[:] = False
            self._step_protocols(obs, running)
        actions = self.controller.act(obs, halted, live)
        if self._watch is not None:
            self._watch.command(actions[..., 2])
        core.advance(actions.astype(np.float64))

    def _step_aided(
        self,
        obs: npt.NDArray[np.float32],
        running: npt.NDArray[np.bool_],
        live: npt.NDArray[np.bool_],
    ) -> None:
        """One step with the formation aids: per team as :class:`ScriptedPolicy.act` does it.

        The aids' messages go out every step, so every running team runs its
        aids and its protocol's full step (no idle teams); the controller still
        acts for all teams in one call.
        """
        assert self.aids is not None
        halted, names = self._halted, self._names
        halted[:] = False
        teams = np.flatnonzero(running).tolist()
        rows = [{name: obs[t, i] for i, name in enumerate(names)} for t in teams]
        for t, row in zip(teams, rows, strict=True):
            aids = self.aids[t]
            inboxes = aids.exchange(row)
            if self.protocols is not None:
                for name in self.protocols[t].step(row, inboxes):
                    halted[t, aids._index[name]] = True
            aids.prepare(row)
        actions = self.controller.act(obs, halted, live, self._feed if self._fed else None)
        if self._watch is not None:
            self._watch.command(actions[..., 2])
        for t, row in zip(teams, rows, strict=True):
            self.aids[t].send(row)
        self.core.advance(actions.astype(np.float64))

    def _step_protocols(self, obs: npt.NDArray[np.float32], running: npt.NDArray[np.bool_]) -> None:
        """Run the protocol of every running team with a loss, a message or a switch under way."""
        assert self.protocols is not None
        count = scan_protocols(
            obs, _FRAMES_LOST, _HAS_TARGET, _INBOX, self._big, self._active, running,
            self.core.graphs.cyclic, self._idle, self._idle_cycles, self._lost, self._mail,
            self._busy,
        )  # fmt: skip
        if not count:
            return
        # The observations were taken just now, so their inbox sizes are the
        # channels' (messages reach inboxes only when the core advances).
        lost_rows, mail_rows = self._lost.tolist(), self._mail.tolist()
        idle_counts = self._idle.tolist()
        halted, protocols, active = self._halted, self.protocols, self._active
        for t in self._busy[:count].tolist():
            if idle_counts[t]:
                self._settle(t)
            protocol = protocols[t]
            for i in protocol.busy_step(lost_rows[t], mail_rows[t]):
                halted[t, i] = True
            active[t] = protocol.active
