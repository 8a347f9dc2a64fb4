"""The array-first simulation core: many teams of one scenario, stepped together.

:class:`TeamBatch` advances ``B`` teams on ``(B, N, ...)`` arrays; every front
end (the PettingZoo ``formation_v0`` env, :func:`formation_env.vector_env`,
the Gymnasium and stable-baselines3 vector envs, the scripted controller's
batched runs) is a view of it. This package imports neither Gymnasium nor
PettingZoo.
"""

from formation_env.core.graphs import BatchLimits, TeamGraphs
from formation_env.core.measures import StepMetrics, TeamMetrics, team_metrics
from formation_env.core.teams import TeamBatch, TeamRandom

__all__ = [
    "BatchLimits",
    "StepMetrics",
    "TeamBatch",
    "TeamGraphs",
    "TeamMetrics",
    "TeamRandom",
    "team_metrics",
]
