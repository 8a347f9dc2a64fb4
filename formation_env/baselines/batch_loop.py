"""The scripted teams of a batch run to their next decision point in one compiled loop.

What :meth:`formation_env.wrappers.batch_reassignment.BatchReassignment.advance`
does at each step (the batched controller acts on each team's last
observations, the core steps, the observations, metrics and episode sums
are taken, and :func:`~formation_env.kernels.decisions.scan_decisions` scores
the step and looks for decisions due) costs a dozen kernel calls and their
Python glue per step, far more than the compiled work for a few teams.
:func:`run_to_event` is that step in a numba loop, repeated until some
running team is flagged (a decision due, its leader at the end, or out of
steps): Python then runs once per event, not once per step.

The kernel calls the same kernels in the same order on the same arrays as
the per-step code, so every float is the same (the batched process's tests
compare it with the one-team process, bit for bit). :func:`run_fused` packs
the arguments; it applies only where
:func:`formation_env.core.fused.fusable` holds (the caller falls back to the
per-step code elsewhere).

numba's on-disk cache of this kernel is invalidated by a change of this file
only, not of the kernels it calls: after changing one of those, drop the
caches (``find formation_env -name '*.nb[ic]' -delete``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.batch_kernels import record_step
from formation_env.baselines.kernels import act_all
from formation_env.baselines.tracker_kernels import jit
from formation_env.core.fused import fused_done, fused_state
from formation_env.core.observe import _COLUMNS, _PROXIMITY
from formation_env.envs import layout
from formation_env.kernels.batch_step import step_core
from formation_env.kernels.decisions import scan_decisions
from formation_env.kernels.events import proximity_team
from formation_env.kernels.measures import add_leader_measures
from formation_env.kernels.metrics import errors_team, flags_team
from formation_env.kernels.steps import observe_team

if TYPE_CHECKING:
    from formation_env.baselines.batch import BatchRecorder
    from formation_env.baselines.batch_controller import BatchFormationController
    from formation_env.core.teams import TeamBatch

__all__ = ["run_fused", "run_to_event"]

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Counts = npt.NDArray[np.int64]
Floats32 = npt.NDArray[np.float32]


@jit
def run_to_event(
    running: Flags, obs: Floats32, control: Any, rngs: Any, core: Any, seen: Any,
    measure: Any, record: Any, decide: Any,
) -> tuple[int, int]:  # fmt: skip
    """Step the teams ``running`` until a step flags one of them; return the steps, the flagged.

    Args:
        running: ``(B,)`` the teams to step (the others stand still).
        obs: ``(B, N, 22)`` float32, each team's observations of its last
            step (what its controller acts on); the running teams' rows are
            updated at each step.
        control: The controller's arrays (see :func:`run_fused`).
        rngs: The teams' sensing generators (a numba typed list).
        core: The ``drive``, ``world``, ``sensing`` and ``events`` tuples of
            :func:`~formation_env.core.fused.fused_state`.
        seen: What the observations read.
        measure: What the formation metrics read and write.
        record: The episode sums (:class:`~formation_env.baselines.batch.BatchRecorder`'s arrays).
        decide: The arguments of :func:`~formation_env.kernels.decisions.scan_decisions`
            after its first four, its outputs last.

    Returns:
        The steps taken (>= 1) and the number of teams the last step flagged
        (>= 1; their indices and flags are in ``decide``'s outputs ``teams``, ``flags``).
    """
    (obs64, halt, live, fields, law, gains, limits, params, state, track, updates, edges,
     has_edge, feed, out, commands) = control  # fmt: skip
    drive, world, sensing, events = core
    (static, flags, values, pans, frames_lost, speeds, turns, inbox, last, columns, positions,
     headings, radii, obstacle_edges, parts, boxes, reach, proximity) = seen  # fmt: skip
    (leader, target_or_self, follows, offsets, desired, errors, legal, big_loss, distance_tol,
     angle_tol, within, connected) = measure  # fmt: skip
    formation, leader_sums, little, big, team_sums, int_sums, float_sums, scale, slowdown = record
    (targets, steps, done, threshold, interval, max_cycles, wc, wf, rewards, hit, codes,
     flagged) = decide  # fmt: skip
    teams, n, width = obs.shape
    taken = 0
    while True:
        for b in range(teams):
            if running[b]:
                for i in range(n):
                    for k in range(width):
                        obs64[b, i, k] = obs[b, i, k]
                    for k in range(3):
                        out[b, i, k] = 0.0
        act_all(
            obs64, halt, live, fields, law, gains, limits, params, state, track, updates,
            edges, has_edge, feed, out,
        )  # fmt: skip
        for b in range(teams):
            if running[b]:
                for i in range(n):
                    for k in range(3):
                        commands[b, i, k] = np.float64(out[b, i, k])
        step_core(running, commands, rngs, drive, world, sensing, events)
        taken += 1
        for b in range(teams):
            if not running[b]:
                continue
            observe_team(b, static, flags, values, pans, frames_lost, speeds, turns, inbox,
                         last, columns, obs)  # fmt: skip
            proximity_team(b, positions, headings, radii, obstacle_edges, parts, boxes, reach,
                           proximity, obs)  # fmt: skip
            errors_team(b, positions, headings, leader, target_or_self, follows, offsets,
                        desired, errors)  # fmt: skip
            flags_team(b, errors, frames_lost, follows, legal, big_loss, distance_tol,
                       angle_tol, within, connected)  # fmt: skip
        add_leader_measures(errors[:, :, 3:5], formation, leader, running, leader_sums)
        record_step(
            running, connected, follows, errors[:, :, 0], errors[:, :, 1], errors[:, :, 2],
            within[:, :, 0], within[:, :, 1], little, big, team_sums, int_sums, float_sums,
        )  # fmt: skip
        for b in range(teams):
            if running[b] and scale[b] != 1.0:
                slowdown[b] += 1.0 - scale[b]
        count = scan_decisions(
            running, connected, within[:, :, 0], within[:, :, 1], targets, frames_lost, steps,
            done, threshold, interval, max_cycles, wc, wf, rewards, hit, codes, flagged,
        )  # fmt: skip
        if count:
            return taken, count


def run_fused(
    core: TeamBatch,
    controller: BatchFormationController,
    recorder: BatchRecorder,
    obs: Floats32,
    running: Flags,
    decide: tuple[Any, ...],
) -> int:
    """Run :func:`run_to_event` on the teams ``running`` of ``core``; return the teams flagged.

    Args:
        core: The batch (:func:`~formation_env.core.fused.fusable` must hold).
        controller: Its controller (no halted robots, no feed).
        recorder: Its episode sums (hidden-target and collision counts
            copied after the run).
        obs: ``(B, N, 22)`` float32, each team's last observations; updated.
        running: ``(B,)`` the teams to step.
        decide: ``scan_decisions``'s arguments after ``in_angle``, in order:
            ``targets`` .. ``flags``, ``teams`` (its outputs are written).
    """
    b, n = core.num_teams, core.n
    live = np.repeat(running[:, None], n, axis=1)
    bank = controller.bank
    control = (
        np.empty(obs.shape), controller._none, live, controller._fields, controller._law,
        controller._gains, controller._limits, bank.params, bank.state, bank.has_track,
        bank.updates, controller.edges, controller.has_edge, controller._no_feed,
        np.empty((b, n, 3), dtype=np.float32), np.empty((b, n, 3)),
    )  # fmt: skip
    state = fused_state(core)
    w, g, sense, shapes = core.world, core.graphs, core.sensing, core.events.shapes
    seen = (
        g.static_obs, sense.flags, sense.values, core._pans, sense.frames_lost, w._speeds,
        w._turns, core._no_messages, sense.last, _COLUMNS, w._positions, w._headings,
        core.radii, shapes.edges, shapes.parts, shapes.boxes, float(layout.PROXIMITY_RANGE),
        _PROXIMITY,
    )  # fmt: skip
    o = core.options
    measure = (
        g.leader, g.target_or_self, g.follows, g.offsets, g.desired, np.empty((b, n, 5)),
        g.legal, int(o.big_loss), float(o.distance_tolerance), float(o.angle_tolerance),
        np.empty((b, n, 2), dtype=np.bool_), np.empty(b, dtype=np.bool_),
    )  # fmt: skip
    r = recorder
    record = (
        r._formation, r.leader_sums, sense.little, sense.big, r._teams, r._counts, r._sums,
        core._speed_scale, r.slowdown,
    )  # fmt: skip
    rngs = core._sense_rngs()
    steps, count = run_to_event(running, obs, control, rngs, state, seen, measure, record, decide)
    fused_done(core, running, steps)
    events = core.events
    np.copyto(r.hidden, events.hidden_target_steps, where=running[:, None])
    np.copyto(r.collisions, events.collisions, where=running)
    return int(count)
