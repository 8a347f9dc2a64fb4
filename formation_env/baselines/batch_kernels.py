"""The numba kernels of the batched scripted runner (:mod:`formation_env.baselines.batch`).

Each replaces a handful of numpy calls per env step on ``(B, N)`` arrays, whose
fixed cost (a few microseconds a call) was most of the runner's bookkeeping
time, by one loop over teams and robots that performs the same float
operations in the same order: the sums it keeps are bit for bit those of the
numpy code (``tests/baselines/test_batch_kernels.py`` checks it against that
code). Compiled as :func:`formation_env.baselines.tracker_kernels.jit` compiles
(cached on disk, no fastmath); this file imports nothing else that numba
compiles, so its cache stays valid as long as this file is unchanged.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from formation_env.baselines.tracker_kernels import jit

__all__ = ["FLOAT_SUMS", "INT_SUMS", "TEAM_SUMS", "record_step", "scan_protocols"]

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Counts = npt.NDArray[np.int64]
Floats32 = npt.NDArray[np.float32]

TEAM_SUMS = ("steps", "connected")
"""Columns of the ``(B, 2)`` int64 per-team counts."""
INT_SUMS = ("follow_steps", "in_distance", "in_angle", "in_both", "little", "big")
"""Columns of the ``(B, N, 6)`` int64 per-robot counts (``little``, ``big``: the last values)."""
FLOAT_SUMS = ("position", "distance", "angle")
"""Columns of the ``(B, N, 3)`` float64 per-robot sums: errors in m, m and degrees."""

_DEGREES = 180.0 / math.pi  # numpy's degrees() multiplies by this same double


@jit
def record_step(
    running: Flags, connected: Flags, follows: Flags, position: Floats, distance: Floats,
    angle: Floats, in_distance: Flags, in_angle: Flags, little: Counts, big: Counts,
    team_sums: Counts, int_sums: Counts, float_sums: Floats,
) -> None:  # fmt: skip
    """Add one step of every team where ``running`` is set to its episode's sums.

    Args:
        running: ``(B,)`` teams whose step counts.
        connected: ``(B,)`` whether each team's graph reaches every robot.
        follows: ``(B, N)`` robots that follow a target (their errors count).
        position: ``(B, N)`` position errors, m.
        distance: ``(B, N)`` distance errors, m.
        angle: ``(B, N)`` angle errors, rad (summed in degrees).
        in_distance: ``(B, N)`` distance errors within tolerance.
        in_angle: ``(B, N)`` angle errors within tolerance.
        little: ``(B, N)`` little losses so far.
        big: ``(B, N)`` big losses so far.
        team_sums: ``(B, 2)`` counts, columns :data:`TEAM_SUMS`; updated in place.
        int_sums: ``(B, N, 6)`` counts, columns :data:`INT_SUMS`; updated in place.
        float_sums: ``(B, N, 3)`` sums, columns :data:`FLOAT_SUMS`; updated in place.
    """
    for b in range(running.shape[0]):
        if not running[b]:
            continue
        team_sums[b, 0] += 1
        if connected[b]:
            team_sums[b, 1] += 1
        for i in range(follows.shape[1]):
            counts = int_sums[b, i]
            counts[4] = little[b, i]
            counts[5] = big[b, i]
            if not follows[b, i]:
                continue
            counts[0] += 1
            d, a = in_distance[b, i], in_angle[b, i]
            if d:
                counts[1] += 1
            if a:
                counts[2] += 1
            if d and a:
                counts[3] += 1
            sums = float_sums[b, i]
            sums[0] += position[b, i]
            sums[1] += distance[b, i]
            sums[2] += angle[b, i] * _DEGREES


@jit
def scan_protocols(
    obs: Floats32, frames_lost: int, has_target: int, inbox: int, big: Counts,
    active: Flags, running: Flags, cyclic: Flags, idle: Counts, idle_cycles: Counts,
    lost: Flags, mail: Flags, busy: Counts,
) -> int:  # fmt: skip
    """Find the teams whose protocol has work this step; count the others' idle steps.

    A team is busy when it runs and some robot has mail, some robot's lost
    frames pass its team's big-loss threshold while it has a target, or its
    protocol is ``active`` (a switch under way). A running team that is not
    busy gets one more idle step (and one more idle step with a cycle of
    targets if ``cyclic``).

    Args:
        obs: ``(B, N, F)`` float32 observations.
        frames_lost: Index of the ``frames_lost`` field in an observation.
        has_target: Index of ``has_target``.
        inbox: Index of ``inbox`` (messages waiting).
        big: ``(B,)`` each team's big-loss threshold, frames.
        active: ``(B,)`` teams with a switch under way.
        running: ``(B,)`` teams still in their episode.
        cyclic: ``(B,)`` teams whose targets hold a cycle.
        idle: ``(B,)`` idle steps not yet handed to the protocols; updated in place.
        idle_cycles: ``(B,)`` those of them with a cycle; updated in place.
        lost: ``(B, N)`` written: whether each robot declares its target lost.
        mail: ``(B, N)`` written: whether each robot's inbox holds messages.
        busy: ``(B,)`` written: the busy teams' indices, ascending, first.

    Returns:
        The number of busy teams.
    """
    count = 0
    for b in range(obs.shape[0]):
        any_work = active[b]
        threshold = big[b]
        for i in range(obs.shape[1]):
            o = obs[b, i]
            gone = o[frames_lost] > threshold and o[has_target] > 0.5
            heard = o[inbox] > 0
            lost[b, i] = gone
            mail[b, i] = heard
            if gone or heard:
                any_work = True
        if not running[b]:
            continue
        if any_work:
            busy[count] = b
            count += 1
        else:
            idle[b] += 1
            if cyclic[b]:
                idle_cycles[b] += 1
    return count
