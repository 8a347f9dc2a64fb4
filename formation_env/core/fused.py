"""A :class:`~formation_env.core.teams.TeamBatch`'s state as the compiled step reads it.

:func:`~formation_env.kernels.batch_step.step_core` advances the running
teams of a batch one step inside compiled code, so that a caller can run
many steps without returning to Python (the batched decision process runs
to its next decision point so). It covers the steps where nothing
event-driven is under way: :func:`fusable` says when that holds,
:func:`fused_state` packs the arrays, and :func:`fused_done` does the
bookkeeping of the steps taken that lives in Python objects (the worlds'
clocks, the channels' clocks, the cached metrics and readings).

What ``step_core`` computes is what :meth:`TeamBatch.advance` computes, float
for float (the tests compare the two); only the arrays that ``advance``
replaces at every step are written in place, after :func:`fused_state` has
replaced them by copies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from formation_env.core.teams import TeamBatch

__all__ = ["fusable", "fused_done", "fused_state"]

BoolArray = npt.NDArray[np.bool_]


def fusable(core: TeamBatch, running: BoolArray) -> bool:
    """Whether ``step_core`` may step the teams ``running`` (``(B,)`` bool) of ``core``.

    It may when the batch has no faults, its detection factors are not
    read from cost tables, and no running team's channel has a message in
    flight or in an inbox (so a step of the channel is one tick of its
    clock, and the observations' inbox counts are 0).
    """
    if core.has_faults or core.sensing._cost_tables is not None:
        return False
    for t in np.flatnonzero(running).tolist():
        channel = core.channels[t]
        if channel._flights or channel.waiting:
            return False
    return True


def fused_state(core: TeamBatch) -> tuple[Any, Any, Any, Any]:
    """The ``drive``, ``world``, ``sensing`` and ``events`` tuples of ``step_core``.

    Valid until the batch is changed from Python (a reset, an edit of a
    graph): build them again then. The arrays ``advance`` replaces at each
    step (pans, poses, speeds, readings) are replaced by copies here, so
    views handed out before keep their values.

    ``drive``: max speed, turn and pan rates ``(N,)``; forward, turn and
    pan-rate scratch ``(B, N)``; whether the agents drive the leader;
    paused ``(B,)``; leader speed scale ``(B,)``; leader ``(B,)``; the path
    followers' points, cumulative lengths, lengths, progress, segments and
    done flags; lookahead (m), turn limit (rad/s), slow-down distance (m),
    course speed (m/s), tolerance (m); pans ``(B, N)``;
    ``dt`` (s); pan limits ``(B, N)``; stuck pans (none); step counters ``(B,)``.
    ``world``: :meth:`~formation_env.world.batch_physics.BatchWorld.fused`.
    ``sensing``: the draw and noise scratch, then what
    :func:`~formation_env.kernels.sensing.sense_all` and
    :func:`~formation_env.kernels.steps.count_losses` read and write.
    ``events``: what :func:`~formation_env.kernels.events.record_events` reads and writes.
    """
    b, n = core.num_teams, core.n
    opts, g, lead, sense = core.options, core.graphs, core.leaders, core.sensing
    core._pans = core._pans.copy()
    sense.flags = sense.flags.copy()
    sense.values = sense.values.copy()
    sense._readings = None
    core._metrics = None
    limits = g.limits
    c = lead.course
    drive = (
        core.max_speed, core.max_turn, core.max_pan_rate, np.empty((b, n)), np.empty((b, n)),
        np.empty((b, n)), bool(opts.leader_agent), core._paused, core._speed_scale, g.leader,
        lead._points, lead._cum, lead._length, lead._s, lead._segment, lead._done,
        float(lead._lookahead), float(lead._max_turn), float(lead._slow), float(c.speed),
        float(c.tolerance), core._pans, float(opts.dt), limits.pan_min,
        limits.pan_max, core._free, core._steps,
    )  # fmt: skip
    # The teams' generators are not in these tuples: a numba typed list has no
    # fast type check, and a tuple holding one is typed in Python at every call.
    sensing = (
        sense._draws, sense._noise, g.targets, sense.working,
        limits.fov_min, limits.fov_max, limits.range_min, limits.range_max, sense.radii,
        g.visibility, sense.segments, sense._model, sense.detector, sense.flags, sense.values,
        sense.frames_lost, sense.little, sense.big, sense.last, int(opts.little_loss),
        int(opts.big_loss),
    )  # fmt: skip
    ev, shapes = core.events, core.events.shapes
    events = (
        ev._radii, shapes.edges, shapes.parts, shapes.boxes, ev.tolerance, ev._touching,
        ev._counts,
    )  # fmt: skip
    return drive, core.world.fused(), sensing, events


def fused_done(core: TeamBatch, running: BoolArray, steps: int) -> None:
    """After ``step_core`` stepped the teams ``running`` ``steps`` times: the clocks kept in Python.

    The worlds' step counters and the channels' clocks move on (nothing was
    in flight, see :func:`fusable`); the metrics and readings cached from
    the last step are dropped.
    """
    rows = np.flatnonzero(running)
    core.world.count_steps(rows, steps)
    for t in rows.tolist():
        core.channels[t]._clock += steps
    core._metrics = None
    core.sensing._readings = None
