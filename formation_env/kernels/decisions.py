"""After each step of a batch of reassignment teams: rewards, big losses and ends, in one loop.

:func:`scan_decisions` does for every team that stepped what
:meth:`formation_env.wrappers.reassignment.Reassignment.advance` does after
its env step, with the same floating-point operations in the same order (so
the rewards are bit for bit the one-team process's): the step's reward
``connected_weight * connected + formation_weight * share of followers within
both tolerances``, the followers whose loss run completes a big loss now, and
whether a periodic decision is due, the leader has finished or the episode
is out of steps.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = ["DUE", "FINISHED", "TRUNCATED", "scan_decisions"]

DUE, FINISHED, TRUNCATED = 1, 2, 4
"""Bits of a team's ``flags``: decisions due, leader at the course's end, out of steps."""

F = npt.NDArray[np.float64]
I = npt.NDArray[np.int64]  # noqa: E741
B = npt.NDArray[np.bool_]


@njit(cache=True)
def scan_decisions(  # type: ignore[no-untyped-def]
    running, connected, in_distance, in_angle, targets, frames_lost, steps, finished,
    big, interval, max_cycles, wc, wf, rewards, hit, flags, teams,
):  # fmt: skip
    """Score the step of every ``running`` team; return how many teams it flagged.

    Args: ``running`` (``(B,)`` bool, the teams that stepped); the step's
    ``connected`` (``(B,)``), ``in_distance``, ``in_angle`` (``(B, N)`` bool);
    ``targets`` (``(B, N)`` int, -1: none), ``frames_lost`` (``(B, N)``),
    ``steps`` (``(B,)`` steps since reset), ``finished`` (``(B,)`` bool);
    ``big`` (the big-loss threshold, frames), ``interval`` (periodic decisions
    every this many steps, 0: none), ``max_cycles``; the reward weights
    ``wc``, ``wf``. Writes: ``rewards`` (``(B,)``, the step's reward added),
    ``hit`` (``(B, N)`` bool, a big loss completes now), ``flags`` (``(B,)``
    int, bits :data:`DUE`, :data:`FINISHED`, :data:`TRUNCATED`) and the
    flagged teams' indices in order into ``teams[:count]``.
    """
    b, n = targets.shape
    count = 0
    for t in range(b):
        flags[t] = 0
        if not running[t]:
            for i in range(n):
                hit[t, i] = False
            continue
        followers = 0
        both = 0
        due = False
        for i in range(n):
            h = False
            if targets[t, i] >= 0:
                followers += 1
                if in_distance[t, i] and in_angle[t, i]:
                    both += 1
                lost = frames_lost[t, i]
                h = lost > big and (lost - big - 1) % (big + 1) == 0
            hit[t, i] = h
            due = due or h
        share = both / followers if followers > 0 else 0.0
        rewards[t] += wc * (1.0 if connected[t] else 0.0) + wf * share
        if interval > 0 and steps[t] % interval == 0:
            due = True
        code = 0
        if due:
            code |= DUE
        if finished[t]:
            code |= FINISHED
        elif steps[t] >= max_cycles:
            code |= TRUNCATED
        flags[t] = code
        if code:
            teams[count] = t
            count += 1
    return count
