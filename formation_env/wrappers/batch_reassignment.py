"""Learned target reassignment for ``B`` teams at once: one core, one controller.

:class:`BatchReassignment` is the decision process of
:class:`~formation_env.wrappers.reassignment.Reassignment` for ``B`` teams of
the same settings sharing one :class:`~formation_env.core.TeamBatch` and one
:class:`~formation_env.baselines.batch_controller.BatchFormationController`.
Each team has its own decisions (:class:`TeamDecisions`: pending queue,
impossible-monitoring table, counts; the masks, slots, observations and
:meth:`~TeamDecisions.apply` of the one-team process, the same code),
its own rows of one :class:`~formation_env.baselines.batch.BatchRecorder`
(metrics) and its own reward accumulator.

:meth:`BatchReassignment.advance` steps the teams without a pending decision,
and only them (``TeamBatch.advance``'s ``running`` mask: a decision takes no
simulated time, so a waiting team stands still), until every team has a
decision or has ended. Team ``b`` reset with seed ``s`` makes, for the same
choices, exactly the decisions of the one-team process reset with ``s``: the
same observations, masks, rewards and final metrics, bit for bit (the tests
check it with the scripted choosers).

Differences from the one-team process: one ``big_loss`` threshold (a
sequence of several is refused: a batch shares its options), no
``on_step`` hook and no rendering.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.batch import BatchRecorder
from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.batch_loop import run_fused
from formation_env.baselines.messages import ProtocolStats
from formation_env.core.fused import fusable
from formation_env.core.observe import observations, states
from formation_env.core.team import TeamView
from formation_env.core.teams import TeamBatch
from formation_env.envs.options import resolve_options
from formation_env.errors import ScenarioError
from formation_env.graphs.switching import Update
from formation_env.kernels.decisions import FINISHED, TRUNCATED, scan_decisions
from formation_env.scenario import Scenario
from formation_env.wrappers.decisions import DecisionPoints
from formation_env.wrappers.reassignment import check_settings

__all__ = ["BatchReassignment", "TeamDecisions"]

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]


class _TeamEnv(TeamView):
    """Team ``team`` of a batch through the env API the decisions read (``scenario``, ``state``)."""

    @property
    def scenario(self) -> Scenario:
        """The scenario every team shares."""
        return self._core.options.scenario

    def state(self) -> npt.NDArray[np.float32]:
        """This team's global state, as ``formation_v0``'s ``state()`` (float32)."""
        state: npt.NDArray[np.float32] = states(self._core)[self._team]
        return state


class TeamDecisions(DecisionPoints):
    """Team ``team``'s decisions in a :class:`BatchReassignment` (see the module docstring).

    ``infos`` holds, from the step that made its decisions due, each robot's
    ``frames_lost`` and ``big_losses`` and the team's ``progress`` (what the
    features read); ``steps`` counts the team's env steps.
    """

    def __init__(self, core: TeamBatch, team: int, update: Update, recorder: BatchRecorder) -> None:
        self.env = _TeamEnv(core, team)
        self.team = team
        self._recorder = recorder
        self._set_up(update)
        self.infos = {}
        self.finished = False
        self.truncated = False
        self.done = True

    @property
    def steps(self) -> int:
        """Env steps of this team's episode."""
        return int(self.env._core.steps[self.team])

    def metrics(self) -> dict[str, float]:
        """The episode's metrics (keys of :data:`~formation_env.baselines.METRIC_KEYS`)."""
        self._require_episode()
        rec = self._recorder.recorder(self.team)
        return rec.metrics(ProtocolStats(switches=self.switches))

    def per_robot(self) -> dict[str, dict[str, float]]:
        """Per-robot measures of the episode, as ``EpisodeResult.per_robot``."""
        self._require_episode()
        return self._recorder.recorder(self.team).per_robot()


class BatchReassignment:
    """The reassignment decision process of ``num_teams`` teams (see the module docstring).

    Args:
        num_teams: ``B`` (>= 1).
        scenario: Preset name, scenario file or Scenario.
        course: Course name (``None``: the scenario's).
        big_loss: Consecutive lost frames that make a decision point (frames);
            one threshold (a one-element sequence is accepted).
        noise: A detection-noise name of :data:`~formation_env.world.noise.NOISE_MODELS`.
        decision_interval: Also decide every this many steps (``None``: only after losses).
        table_step: Impossible-monitoring entry added per big loss of an edge.
        max_cycles: Env steps before an episode is truncated.
        connected_weight: Reward per step the team is connected.
        formation_weight: Reward per step for the share of followers in formation.
        **env_options: Further options of ``formation_v0``.

    Raises:
        ScenarioError: A bad setting, named.

    Attributes:
        teams: Each team's :class:`TeamDecisions`.
        core: The batch of teams.
        rewards: ``(B,)`` reward accrued by each team since :meth:`take_rewards` last took it.

    Example:
        >>> process = BatchReassignment(2, "aibo-diamond", max_cycles=300)
        >>> process.reset([0, 1])
        >>> process.advance()
        >>> all(t.pending or t.done for t in process.teams)
        True
    """

    def __init__(
        self,
        num_teams: int,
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
        update, options = check_settings(
            decision_interval, table_step, connected_weight, formation_weight, noise, env_options
        )
        thresholds = (big_loss,) if isinstance(big_loss, int | np.integer) else tuple(big_loss)
        if len(set(thresholds)) != 1:
            raise ScenarioError(
                "big_loss",
                f"the batched process takes one threshold, got {list(thresholds)} "
                "(a batch shares its options; use one process per threshold)",
            )
        options["big_loss"] = thresholds[0]
        resolved = resolve_options(scenario, course, None, max_cycles, options)
        self.core = core = TeamBatch(resolved, num_teams)
        self.num_teams = b = core.num_teams
        self.controller = BatchFormationController(
            list(core.names), resolved.dt, resolved.dynamics, b
        )
        self.recorder = BatchRecorder(core)
        self.teams = [TeamDecisions(core, t, update, self.recorder) for t in range(b)]
        first = self.teams[0]
        self.names, self.n = first.names, first.n
        self.num_slots, self.keep = first.num_slots, first.keep
        self.observation_size = first.observation_size
        self.decision_interval = decision_interval
        self.weights = (float(connected_weight), float(formation_weight))
        self.big_loss = int(resolved.big_loss)
        self.rewards = np.zeros(b)
        self._done = np.ones(b, dtype=np.bool_)
        self._waiting = np.zeros(b, dtype=np.bool_)
        # What the controller acts on: each team's observations of its last
        # step (as the one-team process keeps them), not of its edits since.
        self._obs = np.zeros((b, self.n, self.controller.observation_size), dtype=np.float32)

    # ------------------------------------------------------------------ episodes
    def reset(
        self, seeds: Sequence[int | None] | None = None, teams: Sequence[int] | None = None
    ) -> None:
        """Start a new episode in ``teams`` (default: all), team ``teams[k]`` with ``seeds[k]``.

        The teams then stand at their start, with nothing pending and no
        reward: :meth:`advance` runs them to their first decision point.
        Seeds as :meth:`TeamBatch.reset` takes them.
        """
        rows = list(range(self.num_teams)) if teams is None else [int(t) for t in teams]
        self.core.reset(seeds, rows)
        self.controller.reset(rows)
        self.recorder.restart(rows)
        for t in rows:
            team = self.teams[t]
            team._new_episode()
            team.finished = team.truncated = team.done = False
        self.rewards[rows] = 0.0
        self._done[rows] = False
        self._waiting[rows] = False
        self._obs[rows] = observations(self.core)[rows]

    def take_rewards(self) -> FloatArray:
        """``(B,)`` reward accrued by each team since the last call, then zeroed."""
        out = self.rewards.copy()
        self.rewards[:] = 0.0
        return out

    @property
    def done(self) -> BoolArray:
        """``(B,)`` whether each team's episode has ended (finished or truncated)."""
        done = self._done.copy()
        return done

    # ------------------------------------------------------------------ stepping
    def advance(
        self, restart: Callable[[int], int | None] | None = None, *, every: bool = True
    ) -> None:
        """Step the teams with nothing pending until every team has a decision or has ended.

        Only those teams step (the others stand still); each step's reward
        goes to :attr:`rewards`.

        Args:
            restart: Called with a team's index when its episode ends (its
                metrics and :attr:`rewards` still those of the episode):
                the seed of its next episode, which then starts at once and
                runs on with the others to its first decision (its reward
                zeroed: take it in the call), or ``None`` to leave it ended.
                Restarting inside the loop spares a vector env a second run
                of the restarted teams alone.
            every: Run until every team waits (``True``), or only until some
                team does (``False``: for callers that decide for the ready
                teams while the others run on).
        """
        for t, team in enumerate(self.teams):
            self._waiting[t] = bool(team._pending)
        running = ~(self._done | self._waiting)
        core, controller = self.core, self.controller
        wc, wf = self.weights
        big, interval = self.big_loss, self.decision_interval or 0
        max_cycles = core.options.max_cycles
        b, n = self.num_teams, self.n
        hit = np.zeros((b, n), dtype=np.bool_)
        flags = np.zeros(b, dtype=np.int64)
        flagged = np.zeros(b, dtype=np.int64)
        live = np.empty((b, n), dtype=np.bool_)
        decide = (
            core.graphs.targets, core._steps, core.leaders.done, big, interval, max_cycles,
            wc, wf, self.rewards, hit, flags, flagged,
        )  # fmt: skip
        while running.any():
            if fusable(core, running):  # to the next flagged step in one compiled call
                count = run_fused(core, controller, self.recorder, self._obs, running, decide)
            else:
                live[:] = running[:, None]
                actions = controller.act(self._obs, None, live)
                core._advance(actions.astype(np.float64), running)
                np.copyto(self._obs, observations(core), where=live[..., None])
                self.recorder.record(running)
                m = core.metrics
                count = scan_decisions(
                    running, m.connected, m.in_distance, m.in_angle, core.graphs.targets,
                    core.sensing.frames_lost, core._steps, core.leaders.done, big, interval,
                    max_cycles, wc, wf, self.rewards, hit, flags, flagged,
                )  # fmt: skip
            if count:
                ended = []
                for t in flagged[:count].tolist():
                    code = int(flags[t])
                    finished, truncated = bool(code & FINISHED), bool(code & TRUNCATED)
                    self._note(t, hit[t], finished, truncated)
                    if finished or truncated:
                        ended.append(t)
                if restart is not None:
                    for t in ended:
                        seed = restart(t)
                        if seed is not None:
                            self.reset([seed], [t])
                running = ~(self._done | self._waiting)
                if not every and not running.all():
                    return

    def _note(self, t: int, hit: BoolArray, finished: bool, truncated: bool) -> None:
        """Team ``t``'s decisions due after its step, and whether its episode ended."""
        team = self.teams[t]
        core = self.core
        pending = team.pending
        if hit.any():
            assignment = team.env.assignment
            for v in np.flatnonzero(hit).tolist():
                edge = assignment[self.names[v]]
                assert edge is not None
                team._record_loss(v, edge[0], edge[1])
                pending.append((v, False))
        if self.decision_interval and team.steps % self.decision_interval == 0:
            waiting = {v for v, _ in pending}
            lost = core.frames_lost[t].tolist()
            targets = core.graphs.targets[t].tolist()
            candidates = [
                (lost[v], -v) for v in range(self.n) if targets[v] >= 0 and v not in waiting
            ]
            if candidates:
                pending.append((-max(candidates)[1], True))
        if finished or truncated:
            team.finished, team.truncated, team.done = finished, truncated, True
            self._done[t] = True
            pending.clear()
            return
        if pending:
            self._waiting[t] = True
            team.infos = self._infos(t)

    def _infos(self, t: int) -> dict[str, dict[str, Any]]:
        """What the features read of team ``t``'s step infos (see :class:`TeamDecisions`)."""
        core = self.core
        shared = {"progress": core.leaders.progress_of(t)}
        lost, big = core.frames_lost[t].tolist(), core.big_losses[t].tolist()
        return {
            name: {"frames_lost": lost[i], "big_losses": big[i], "team": shared}
            for i, name in enumerate(self.names)
        }
