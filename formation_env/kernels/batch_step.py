"""One step of the teams of a batch that run, in one compiled call: drive, physics, sensing, events.

:func:`step_core` does what :meth:`formation_env.core.teams.TeamBatch._advance`
does for a step of the teams ``running`` when nothing event-driven is under
way (no faults, no message in flight, no detection factor from cost tables):
the commands scaled to each robot's limits, the leaders' path following
(:func:`~formation_env.kernels.pursuit.pursue`, scaled by each team's leader
speed), the pans (:func:`~formation_env.kernels.drive.move_pans`), the speed
and turn limits and the pymunk substeps (what
:func:`~formation_env.world.spaces.step_spaces` does, through its C entry
points), the poses read back, the
step counters, each team's draws and readings
(:func:`~formation_env.kernels.sensing.sense_all`), the loss counts and the
episode events. It calls the same kernels in the same order on the same
arrays, so the floats are those of ``_advance``; but it writes the state in
place (``_advance`` replaces some arrays by new ones), so the caller copies
what a reader may still hold before the first call
(:func:`~formation_env.core.fused.fused_state`). The teams not
running are left as they are, and cost nothing but a test of their flag.

The arguments come packed in the tuples :func:`~formation_env.core.fused.fused_state` builds
(their order is documented there). numba's on-disk cache of this kernel is
invalidated by a change of this file only, not of the kernels it calls: after
changing one of those, drop the caches (``find formation_env -name '*.nb[ic]' -delete``).
Units are SI (m, rad, s).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.drive import (
    drive_team,
    limit_team,
    pan_team,
    read_team,
    split_team,
)
from formation_env.kernels.events import record_events
from formation_env.kernels.pursuit import pursue
from formation_env.kernels.sensing import sense_all
from formation_env.kernels.steps import count_losses, draw_noise
from formation_env.world.spaces import (
    _EACH,
    _GET,
    _SET,
    _STEP,
    _clear_count,
    _each_body,
    _space_step,
)

__all__ = ["step_core"]

F = npt.NDArray[np.float64]
B = npt.NDArray[np.bool_]


@njit(cache=True)
def step_core(
    running: B, commands: F, rngs: Any, drive: Any, world: Any, sensing: Any, events: Any
) -> None:
    """Advance the teams ``running`` (``(B,)`` bool) one step under ``commands`` (``(B, N, 3)``).

    ``rngs`` are the teams' sensing generators (``TeamBatch._sense_rngs()``);
    ``drive``, ``world``, ``sensing`` and ``events`` the tuples of
    :func:`formation_env.core.fused.fused_state`. Every array in them is
    updated in place, for the running teams only.
    """
    (max_speed, max_turn, max_pan_rate, forward, turn, rates, leader_agent, paused, scale,
     leader, points, cum, length, s, segment, done, lookahead, lead_turn, slow, speed,
     tolerance, pans, dt, pan_min, pan_max, stuck, steps) = drive  # fmt: skip
    (functions, spaces, set_data, set_num, get_data, get_num, substeps, h, got, set_rows,
     lead, pa, pp, pv, sv, sw, speeds, turns, dv, dw, w_max_speed, w_min_speed, w_max_turn,
     positions, angles, headings) = world  # fmt: skip
    teams, n = forward.shape
    for b in range(teams):
        if running[b]:
            split_team(b, commands, max_speed, max_turn, max_pan_rate, forward, turn, rates)
    if not leader_agent:
        pursue(
            points, cum, length, s, segment, done, running & ~paused, positions, headings,
            leader, lookahead, lead_turn, slow, speed, tolerance, forward, turn,
        )  # fmt: skip
        scaled = False
        for b in range(teams):
            if scale[b] != 1.0:
                scaled = True
        if scaled:  # both scaled: the path's curvature is kept
            for b in range(teams):
                forward[b, leader[b]] *= scale[b]
                turn[b, leader[b]] *= scale[b]
    for b in range(teams):
        if running[b]:
            pan_team(b, pans, rates, max_pan_rate, dt, pan_min, pan_max, stuck, pans)
            limit_team(b, forward, turn, speeds, turns, dv, dw, w_max_speed, w_min_speed,
                       w_max_turn)  # fmt: skip
            for i in range(n):
                speeds[b, i] = forward[b, i]
                turns[b, i] = turn[b, i]
    # What step_spaces does, for the running teams only.
    step, each = functions[_STEP], functions[_EACH]
    get_fn, set_fn = functions[_GET], functions[_SET]
    for k in range(substeps):
        for b in range(teams):
            if running[b] and k:
                _clear_count(get_num[b])
                _each_body(each, spaces[b], get_fn, get_data[b])
        for b in range(teams):
            if running[b]:
                drive_team(b, got, set_rows, forward, turn, lead, pa, pv, sv, sw)
        for b in range(teams):
            if running[b]:
                _clear_count(set_num[b])
                _each_body(each, spaces[b], set_fn, set_data[b])
                _space_step(step, spaces[b], h)
    for b in range(teams):
        if running[b]:
            _clear_count(get_num[b])
            _each_body(each, spaces[b], get_fn, get_data[b])
            read_team(b, got, n, pp, pa, positions, angles, headings)
            steps[b] += 1
    (draws, noise, targets, working, fov_min, fov_max, range_min, range_max, radii,
     visibility, segments, model, detector, flags, values, frames_lost, little, big, last,
     little_loss, big_loss) = sensing  # fmt: skip
    draw_noise(rngs, running, draws, noise)
    sense_all(
        positions, headings, pans, targets, working, fov_min, fov_max, range_min, range_max,
        radii, visibility, segments, model, detector, running, draws, noise, flags, values,
    )  # fmt: skip
    count_losses(
        flags, values, targets, running, frames_lost, little, big, last, little_loss, big_loss
    )
    body, edges, parts, boxes, tol, touching, counts = events
    record_events(positions, body, flags, edges, parts, boxes, tol, running, True, touching, counts)
