"""What the agents of every team observe, and the global state, as batch arrays.

The per-agent observation layout is :data:`formation_env.envs.layout.OBSERVATION`
(22 float32 values: the sensor's reading, the control graph's edge, the
proximity ring's gaps); the state's per-robot block is
:data:`formation_env.envs.layout.STATE_PER_ROBOT` (10 values, then the leader's id).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from formation_env.envs import layout
from formation_env.kernels.events import fill_proximity
from formation_env.kernels.steps import fill_observations

if TYPE_CHECKING:
    from formation_env.core.teams import TeamBatch

__all__ = ["observations", "states"]

_COLUMNS = np.array(
    [
        layout.obs_index(name)
        for name in (
            "detected",
            "separation",
            "bearing",
            "pan",
            "frames_lost",
            "speed",
            "turn_rate",
            "inbox",
            "last_separation",
            "last_bearing",
        )
    ],
    dtype=np.int64,
)

_PROXIMITY = np.array(
    [
        layout.obs_index(name)
        for name in ("obstacle_gap", "obstacle_bearing", "robot_gap", "robot_bearing")
    ],
    dtype=np.int64,
)


def observations(batch: TeamBatch) -> npt.NDArray[np.float32]:
    """``(B, N, 22)`` float32: every agent's observation of this step."""
    out = np.empty(batch.graphs.static_obs.shape, dtype=np.float32)
    fill_observations(
        batch.graphs.static_obs,
        batch.sensing.flags,
        batch.sensing.values,
        batch._pans,
        batch.sensing.frames_lost,
        batch.world._speeds,
        batch.world._turns,
        batch.inbox_counts(),
        batch.sensing.last,
        _COLUMNS,
        out,
    )
    w, shapes = batch.world, batch.events.shapes
    fill_proximity(
        w._positions, w._headings, batch.radii, shapes.edges, shapes.parts, shapes.boxes,
        layout.PROXIMITY_RANGE, _PROXIMITY, out,
    )  # fmt: skip
    return out


def states(batch: TeamBatch) -> npt.NDArray[np.float32]:
    """``(B, 10 N + 1)`` float32: every team's global state for centralised training."""
    w = batch.world
    pos, head = w.positions, w.headings
    blocks = np.stack(
        [
            pos[..., 0],
            pos[..., 1],
            np.cos(head),
            np.sin(head),
            w.speeds,
            w.turn_rates,
            batch.pans,
            batch.readings.detected.astype(np.float64),
            batch.frames_lost,
            batch.graphs.targets,
        ],
        axis=-1,
    )
    b = blocks.shape[0]
    flat = blocks.reshape(b, -1)
    return np.concatenate([flat, batch.graphs.leader[:, None]], axis=1).astype(np.float32)
