"""Formation metrics of every team of a batch at once.

Errors are measured as the thesis measured them (Section 5.1): against the
ideal place of each follower relative to its target, in the frame of the
direction of movement (the leader's heading). Rewards, infos and the
evaluation all read these, so their numbers agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from formation_env.kernels.metrics import formation_errors, formation_flags

if TYPE_CHECKING:
    from formation_env.core.graphs import TeamGraphs
    from formation_env.envs.options import EnvOptions

__all__ = ["StepMetrics", "TeamMetrics", "team_metrics"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class StepMetrics:
    """Formation metrics of one team and step; per robot arrays are 0 for the leader.

    Attributes:
        position_error_m: Distance from the follower's ideal place, m.
        distance_error_m: ``|separation - desired separation|``, m.
        angle_error_rad: ``|bearing - desired bearing|`` in the leader's frame, rad.
        in_distance: Distance error within the tolerance.
        in_angle: Angle error within the tolerance.
        leader_offset_m: ``(N, 2)`` each robot's place relative to the leader
            in the leader's frame (x ahead, y to the left), m: what the
            thesis's average-formation figures plot (Figures 5.6, 5.10).
        connected: The graph is legal and no follower is in a big loss.
        legal: Every follower has a path to the leader.
    """

    position_error_m: FloatArray
    distance_error_m: FloatArray
    angle_error_rad: FloatArray
    in_distance: BoolArray
    in_angle: BoolArray
    leader_offset_m: FloatArray
    connected: bool
    legal: bool


@dataclass(frozen=True)
class TeamMetrics:
    """:class:`StepMetrics` of every team: ``(B, N)`` arrays, ``(B,)`` flags."""

    position_error_m: FloatArray
    distance_error_m: FloatArray
    angle_error_rad: FloatArray
    in_distance: BoolArray
    in_angle: BoolArray
    leader_offset_m: FloatArray
    connected: BoolArray
    legal: BoolArray

    def team(self, b: int) -> StepMetrics:
        """Team ``b``'s metrics."""
        return StepMetrics(
            self.position_error_m[b],
            self.distance_error_m[b],
            self.angle_error_rad[b],
            self.in_distance[b],
            self.in_angle[b],
            self.leader_offset_m[b],
            bool(self.connected[b]),
            bool(self.legal[b]),
        )


def team_metrics(
    positions: FloatArray,
    headings: FloatArray,
    graphs: TeamGraphs,
    frames_lost: npt.NDArray[np.int64],
    options: EnvOptions,
) -> TeamMetrics:
    """Errors of every follower of every team against its current edge.

    Computed robot by robot in one compiled loop
    (:func:`formation_env.kernels.metrics.formation_errors`).

    Args:
        positions: ``(B, N, 2)`` robot positions, m.
        headings: ``(B, N)`` headings, rad.
        graphs: The teams' control graphs.
        frames_lost: ``(B, N)`` consecutive frames each follower has lost its target.
        options: Tolerances (``distance_tolerance`` m, ``angle_tolerance``
            rad) and ``big_loss`` (frames).
    """
    b, n = graphs.follows.shape
    values = np.empty((b, n, 5))
    formation_errors(
        np.ascontiguousarray(positions),
        np.ascontiguousarray(headings),
        graphs.leader,
        graphs.target_or_self,
        graphs.follows,
        graphs.offsets,
        graphs.desired,
        values,
    )
    within = np.empty((b, n, 2), dtype=np.bool_)
    connected = np.empty(b, dtype=np.bool_)
    formation_flags(
        values,
        frames_lost,
        graphs.follows,
        graphs.legal,
        int(options.big_loss),
        float(options.distance_tolerance),
        float(options.angle_tolerance),
        within,
        connected,
    )
    return TeamMetrics(
        position_error_m=values[..., 0],
        distance_error_m=values[..., 1],
        angle_error_rad=values[..., 2],
        in_distance=within[..., 0],
        in_angle=within[..., 1],
        leader_offset_m=values[..., 3:5],
        connected=connected,
        legal=graphs.legal.copy(),
    )
