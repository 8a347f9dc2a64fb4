"""What the agents of every team observe, and the global state, as batch arrays.

The per-agent observation layout is :data:`formation_env.envs.layout.OBSERVATION`
(18 float32 values); the state's per-robot block is
:data:`formation_env.envs.layout.STATE_PER_ROBOT` (10 values, then the leader's id).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from formation_env.envs import layout

if TYPE_CHECKING:
    from formation_env.core.teams import TeamBatch

__all__ = ["observations", "states"]

_OBS = {f.name: i for i, f in enumerate(layout.OBSERVATION)}


def observations(batch: TeamBatch) -> npt.NDArray[np.float32]:
    """``(B, N, 18)`` float32: every agent's observation of this step."""
    r = batch.readings
    seen = r.detected
    obs = batch.graphs.static_obs.copy()
    obs[..., _OBS["detected"]] = seen
    obs[..., _OBS["separation"]] = np.where(seen, r.distance, 0.0)
    obs[..., _OBS["bearing"]] = np.where(seen, r.bearing, 0.0)
    obs[..., _OBS["pan"]] = batch.pans
    obs[..., _OBS["frames_lost"]] = batch.frames_lost
    obs[..., _OBS["speed"]] = batch.world.speeds
    obs[..., _OBS["turn_rate"]] = batch.world.turn_rates
    obs[..., _OBS["inbox"]] = batch.inbox_counts()
    last = batch.last_reading
    obs[..., _OBS["last_separation"]] = last[..., 0]
    obs[..., _OBS["last_bearing"]] = last[..., 1]
    return obs.astype(np.float32)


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
