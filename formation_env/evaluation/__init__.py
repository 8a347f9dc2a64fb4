"""The evaluation of the thesis (Chapter 5): trials, their statistics and summaries.

* :mod:`~formation_env.evaluation.trials`: :class:`Trial` (one scripted episode,
  seed included) and :func:`run_trials` (serial, spawned processes or Ray; rows
  in trial order, identical for any worker count).
* :mod:`~formation_env.evaluation.stats`: :func:`mean_ci` (Student t interval)
  and :func:`welch` (two-tailed Welch t-test).
* :mod:`~formation_env.evaluation.summary`: :func:`summarise` (per-group means
  with intervals, pairwise Welch p-values per stratum and pooled) and
  :func:`write_csv`.
"""

from __future__ import annotations

from formation_env.evaluation.stats import mean_ci, welch
from formation_env.evaluation.summary import summarise, write_csv
from formation_env.evaluation.trials import (
    BACKENDS,
    PER_ROBOT_KEYS,
    TRIAL_COLUMNS,
    Trial,
    run_trial,
    run_trials,
)
from formation_env.jsonable import json_ready

__all__ = [
    "BACKENDS",
    "PER_ROBOT_KEYS",
    "TRIAL_COLUMNS",
    "Trial",
    "json_ready",
    "mean_ci",
    "run_trial",
    "run_trials",
    "summarise",
    "welch",
    "write_csv",
]
