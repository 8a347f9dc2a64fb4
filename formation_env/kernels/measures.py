"""Each robot measured against the leader, for every team of a batch in one loop.

:func:`add_leader_measures` adds one step to the running sums that
:class:`formation_env.baselines.episode_metrics.EpisodeRecorder` keeps per robot
(Section 5.2 measured Shayke against the leader, whoever it followed), with
the same floating-point operations as its Python code, so a batched
evaluation scores a team exactly as a single episode does. Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from formation_env.kernels.scalar import hypot, remainder

__all__ = ["SUMS", "add_leader_measures"]

SUMS = ("steps", "distance", "angle", "position", "x", "y")
"""Columns of the sums array, in order (``steps`` counted as a float)."""


@njit(cache=True)
def add_leader_measures(
    offsets: npt.NDArray[np.float64],
    formation: npt.NDArray[np.float64],
    leader: npt.NDArray[np.int64],
    record: npt.NDArray[np.bool_],
    sums: npt.NDArray[np.float64],
) -> None:
    """Add this step's place of every robot relative to its team's leader to ``sums``.

    Args:
        offsets: ``(B, N, 2)`` each robot's place in its leader's frame, m.
        formation: ``(N, 2)`` formation positions, m.
        leader: ``(B,)`` leader id per team.
        record: ``(B,)`` teams whose step counts.
        sums: ``(B, N, 6)`` running sums, columns :data:`SUMS`; updated in place.
    """
    tau = 2.0 * math.pi
    for b in range(offsets.shape[0]):
        if not record[b]:
            continue
        lead = leader[b]
        lx = formation[lead, 0]
        ly = formation[lead, 1]
        for i in range(offsets.shape[1]):
            if i == lead:
                continue
            x = offsets[b, i, 0]
            y = offsets[b, i, 1]
            ix = formation[i, 0] - lx
            iy = formation[i, 1] - ly
            s = sums[b, i]
            s[0] += 1.0
            s[1] += abs(hypot(x, y) - hypot(ix, iy))
            turn = math.atan2(-y, -x) - math.atan2(-iy, -ix)
            s[2] += abs(remainder(turn, tau))
            s[3] += hypot(x - ix, y - iy)
            s[4] += x
            s[5] += y
