"""The evaluation of the thesis (Chapter 5): trials, their statistics and summaries.

* :mod:`~formation_env.evaluation.trials`: :class:`Trial` (one scripted episode,
  seed included) and :func:`run_trials` (serial, spawned processes or Ray; rows
  in trial order, identical for any worker count).
* :mod:`~formation_env.evaluation.stats`: :func:`mean_ci` (Student t interval)
  and :func:`welch` (two-tailed Welch t-test).
* :mod:`~formation_env.evaluation.summary`: :func:`summarise` (per-group means
  with intervals, pairwise Welch p-values per stratum and pooled) and
  :func:`write_csv`.
* :mod:`~formation_env.evaluation.experiments`: the experiments of Chapter 5
  (:data:`EXPERIMENTS`: ``fixed``, ``switching``, ``courses``,
  ``heterogeneous``), built from :mod:`~formation_env.evaluation.spec`, the
  thesis's findings (:mod:`~formation_env.evaluation.findings`) and the
  forced sensor tables of Section 5.1 (:mod:`~formation_env.evaluation.variants`).
* :mod:`~formation_env.evaluation.evaluate`: :func:`evaluate`, which runs them
  and writes rows, ``summary.json``, figures
  (:mod:`~formation_env.evaluation.figures`) and ``report.md``
  (:mod:`~formation_env.evaluation.report`).
"""

from __future__ import annotations

from formation_env.evaluation.evaluate import evaluate
from formation_env.evaluation.experiments import EXPERIMENTS, experiment
from formation_env.evaluation.stats import mean_ci, welch
from formation_env.evaluation.summary import summarise, write_csv
from formation_env.evaluation.trials import (
    BACKENDS,
    NOISE_MODELS,
    PER_ROBOT_KEYS,
    TRIAL_COLUMNS,
    Trial,
    run_trial,
    run_trials,
)
from formation_env.jsonable import json_ready

__all__ = [
    "BACKENDS",
    "EXPERIMENTS",
    "NOISE_MODELS",
    "PER_ROBOT_KEYS",
    "TRIAL_COLUMNS",
    "Trial",
    "evaluate",
    "experiment",
    "json_ready",
    "mean_ci",
    "run_trial",
    "run_trials",
    "summarise",
    "welch",
    "write_csv",
]
