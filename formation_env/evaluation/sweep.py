"""Running an experiment under a family of noise models, and how robust each verdict is.

``formation-env evaluate --sweep noise`` runs every trial of an experiment
once under each model of the pre-registered family
(:data:`~formation_env.world.noise.NOISE_FAMILY`); :func:`add_robustness`
judges the findings under each model separately and gives each verdict of
the default model its ``robustness``: the share of the models under which
it agrees.

>>> round(robustness_of({"one": "agrees", "two": "inconclusive", "three": "agrees"}), 3)
0.667
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from formation_env.evaluation.report import verdicts
from formation_env.evaluation.spec import Experiment
from formation_env.evaluation.trials import Trial
from formation_env.jsonable import json_ready
from formation_env.world.noise import noise_model

__all__ = ["SWEEPS", "add_robustness", "describe_models", "robustness_of", "swept_trials"]

SWEEPS: tuple[str | None, ...] = (None, "noise")
"""What ``sweep`` may be."""


def swept_trials(plan: list[Trial], models: Sequence[str]) -> list[Trial]:
    """``plan`` once per noise model (the plan itself without a sweep)."""
    if not models:
        return plan
    return [dataclasses.replace(t, noise=m) for m in models for t in plan]


def robustness_of(verdict_by_model: Mapping[str, str]) -> float:
    """The share of the models whose verdict is ``agrees``."""
    return sum(v == "agrees" for v in verdict_by_model.values()) / len(verdict_by_model)


def _key(v: dict[str, Any]) -> tuple[Any, ...]:
    """What identifies a verdict entry across runs of the same experiment."""
    return (v["metric"], v["a"], v["b"], v["thesis"], repr(v["where"]), repr(v["stratum"]))


def add_robustness(
    found: list[dict[str, Any]],
    rows: Sequence[dict[str, Any]],
    spec: Experiment,
    models: Sequence[str],
) -> None:
    """Give each entry of ``found`` its verdict under every model, and the share that agrees.

    ``found`` are the verdicts of the first model's rows; ``rows`` hold every
    model's rows (column ``noise``). Each other model's verdicts are computed
    on its own rows, Holm-adjusted over its own table. An entry whose finding
    has no data under a model counts as not agreeing there.
    """
    per_model = {models[0]: {_key(v): v for v in found}}
    for model in models[1:]:
        judged = verdicts([r for r in rows if r.get("noise") == model], spec)
        per_model[model] = {_key(v): v for v in judged}
    for entry in found:
        by_noise: dict[str, dict[str, Any]] = {}
        verdict_by_model: dict[str, str] = {}
        for model in models:
            v = per_model[model].get(_key(entry))
            by_noise[model] = {
                "verdict": "no data" if v is None else v["verdict"],
                "effect": None if v is None else v["effect"],
                "hedges_g": None if v is None else v["hedges_g"],
                "p_holm": None if v is None else v["p_holm"],
            }
            verdict_by_model[model] = by_noise[model]["verdict"]
        entry["by_noise"] = by_noise
        entry["robustness"] = robustness_of(verdict_by_model)


def describe_models(models: Sequence[str]) -> list[dict[str, Any]]:
    """Each model's name and parameters, for ``summary.json``."""
    out = []
    for name in models:
        model = noise_model(name)
        params = {} if model is None else dataclasses.asdict(model)
        out.append({"name": name, "default": name == models[0], "parameters": params})
    described: list[dict[str, Any]] = json_ready(out)
    return described
