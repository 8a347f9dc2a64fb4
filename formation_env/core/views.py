"""The read-only views of a :class:`~formation_env.core.teams.TeamBatch`'s state.

What the front ends (the PettingZoo env, the vector envs, the scripted and
learned runners) read of a batch, as ``(B, ...)`` arrays they cannot write
through: pans, loss counts, step counters, the leaders' state, the channel's
inboxes, and the formation metrics computed from the poses when first asked.
Kept apart from the class that changes the state, so that what may be read
and what may be changed are two lists.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.core.graphs import TeamGraphs
from formation_env.core.leaders import LeaderPaths
from formation_env.core.measures import TeamMetrics, team_metrics
from formation_env.core.sensing import BatchSensing
from formation_env.envs.options import EnvOptions
from formation_env.world.batch_physics import BatchWorld
from formation_env.world.channel import BroadcastChannel
from formation_env.world.sensing import Readings

__all__ = ["BatchViews"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _frozen(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    view = array.view()
    view.flags.writeable = False
    return view


class BatchViews:
    """Read-only properties over the state a :class:`~formation_env.core.teams.TeamBatch` keeps."""

    options: EnvOptions
    num_teams: int
    n: int
    graphs: TeamGraphs
    sensing: BatchSensing
    world: BatchWorld
    leaders: LeaderPaths
    channels: list[BroadcastChannel]
    _built: bool
    _metrics: TeamMetrics | None
    _pans: FloatArray
    _steps: IntArray
    _paused: BoolArray
    _speed_scale: FloatArray
    _no_messages: IntArray

    @property
    def readings(self) -> Readings:
        """This step's readings of every team: ``(B, N)`` views (built when first asked)."""
        return self.sensing.readings

    @property
    def metrics(self) -> TeamMetrics:
        """This step's formation metrics of every team (computed when first asked)."""
        if self._metrics is None:
            g = self.graphs
            self._metrics = team_metrics(
                self.world._positions,
                self.world.headings,
                g,
                self.sensing.frames_lost,
                self.options,
            )
        return self._metrics

    @property
    def started(self) -> bool:
        """Whether :meth:`reset` has been called (the episode state exists)."""
        return self._built

    @property
    def pans(self) -> FloatArray:
        """``(B, N)`` pan of each active sensor from the heading, rad."""
        return _frozen(self._pans)

    @property
    def frames_lost(self) -> IntArray:
        """``(B, N)`` consecutive steps each follower has not detected its target."""
        return _frozen(self.sensing.frames_lost)

    @property
    def little_losses(self) -> IntArray:
        """``(B, N)`` losses that reached ``little_loss + 1`` frames, this episode."""
        return _frozen(self.sensing.little)

    @property
    def big_losses(self) -> IntArray:
        """``(B, N)`` losses that reached ``big_loss + 1`` frames, this episode."""
        return _frozen(self.sensing.big)

    @property
    def last_reading(self) -> FloatArray:
        """``(B, N, 2)`` last measured separation (m) and bearing (rad), held while lost."""
        return _frozen(self.sensing.last)

    @property
    def steps(self) -> IntArray:
        """``(B,)`` steps since each team's reset."""
        return _frozen(self._steps)

    @property
    def paused(self) -> BoolArray:
        """``(B,)`` whether each team's leader is held."""
        return _frozen(self._paused)

    @property
    def leader_speed(self) -> FloatArray:
        """``(B,)`` fraction of the course speed each team's leader drives at (1 after a reset)."""
        return _frozen(self._speed_scale)

    @property
    def finished(self) -> BoolArray:
        """``(B,)`` whether each team's leader has finished the course."""
        return _frozen(self.leaders.done)

    @property
    def truncated(self) -> BoolArray:
        """``(B,)`` whether each team has used up ``max_cycles`` steps."""
        return self._steps >= self.options.max_cycles

    def inbox_counts(self) -> IntArray:
        """``(B, N)`` messages waiting in each robot's inbox."""
        counts = None
        for t, channel in enumerate(self.channels):
            if channel.waiting:
                if counts is None:
                    counts = np.zeros((self.num_teams, self.n), dtype=np.int64)
                counts[t] = channel.pending_counts()
        return _frozen(self._no_messages) if counts is None else counts
