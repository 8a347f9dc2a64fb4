"""Score reassignment policies on the task suite: what ``formation-env leaderboard`` writes.

Every policy (a scripted protocol, a chooser of the reassignment wrapper or a
trained model) runs every task of :mod:`formation_env.tasks` on the same
held-out seeds. Per task and policy the table gives the time connected and
the formation kept, with 95% intervals, and each policy's Welch p-value
against the task's *best scripted* policy (the scripted protocol or chooser
with the highest mean time connected on that task; ties go to the first
listed), Holm-adjusted over the whole table. A learned policy beats the
scripted ones on a task when its mean is higher and its adjusted p is below
the level; the table says so per row.

A model directory containing ``{task}`` names one model per task: on task
``T`` the policy is that path with ``{task}`` replaced by ``T`` (for the
models ``formation-env train --task T`` writes), and the table lists it
under the name given.

Written to ``out`` (replaced when complete): ``trials.csv`` (one row per
episode), ``leaderboard.json``, ``leaderboard.md`` and, with figures,
``leaderboard.png`` (time connected per task and policy).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from formation_env.arguments import check_seed, check_whole
from formation_env.errors import ScenarioError
from formation_env.evaluation.compare import HELD_OUT_SEED, policy_kind, run_policy
from formation_env.evaluation.report import markdown_table
from formation_env.evaluation.stats import holm, mean_ci, welch
from formation_env.evaluation.summary import summarise, write_csv
from formation_env.evaluation.trials import check_backend, map_rows
from formation_env.files import check_output, new_directory
from formation_env.jsonable import json_ready
from formation_env.tasks import task, task_names

__all__ = [
    "DEFAULT_POLICIES",
    "LEVEL",
    "METRICS",
    "LeaderboardTrial",
    "leaderboard",
    "run_leaderboard_trial",
]

DEFAULT_POLICIES: tuple[str, ...] = (
    "static",
    "dynamic",
    "dynamic-diagnose",
    "cost",
    "nearest",
    "random",
)
"""The scripted policies a leaderboard runs when none are named."""

METRICS: tuple[tuple[str, str], ...] = (
    ("connected_pct", "time connected %"),
    ("formation_pct_both", "formation kept %"),
)
"""The leaderboard's metrics (row column, heading); the first ranks the scripted policies."""

LEVEL = 0.01
"""Holm-adjusted p below which a policy counts as beating the best scripted one."""


@dataclass(frozen=True)
class LeaderboardTrial:
    """One episode: ``policy`` on task ``task`` with ``seed``."""

    task: str
    policy: str
    seed: int


TASK_FIELD = "{task}"
"""The part of a model path that stands for each task's name (one model per task)."""


def resolve(policy: str, name: str) -> str:
    """The policy that ``policy`` stands for on task ``name`` (a ``{task}`` path filled in)."""
    return policy.replace(TASK_FIELD, name)


def run_leaderboard_trial(trial: LeaderboardTrial) -> dict[str, Any]:
    """Run one episode of the leaderboard and flatten it into a row (with a ``task`` column)."""
    spec = task(trial.task)
    row = run_policy(
        resolve(trial.policy, trial.task),
        spec.build_scenario(),
        spec.course,
        trial.seed,
        big_loss=spec.big_loss,
        noise=spec.noise,
        max_cycles=spec.max_cycles,
        faults=spec.faults,
        message_loss=spec.message_loss,
        trained_on=spec.scenario,
    )
    return {"task": trial.task, **row, "policy": trial.policy}


def leaderboard(
    tasks: str | Sequence[str] = "all",
    policies: Sequence[str] = DEFAULT_POLICIES,
    *,
    trials: int = 30,
    seed: int = HELD_OUT_SEED,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    out: str | Path = "results/leaderboard",
    progress: bool | None = True,
    figures: bool = True,
) -> Path:
    """Run every policy on every task on the same seeds; write the table, its data and a figure.

    Args:
        tasks: Task names, a comma-separated string of them, or ``"all"``.
        policies: Scripted policies, choosers and model directories.
        trials: Episodes per task and policy (seeds ``seed`` ... ``seed + trials - 1``).
        seed: First held-out seed (training draws its seeds elsewhere).
        workers: Parallel processes (or Ray CPUs).
        backend: ``local`` or ``ray``.
        ray_address: A Ray cluster to join (``None``: start one).
        out: Output directory.
        progress: Show a progress bar (``None``: only on a terminal).
        figures: Draw ``leaderboard.png``.

    Returns:
        The path of ``leaderboard.md`` in ``out``.

    Raises:
        ScenarioError: A bad argument (an unknown task or policy, no trials,
            ...), named; nothing is written then.
    """
    names = task_names(tasks) if isinstance(tasks, str) else task_names(",".join(tasks))
    chosen = [p.strip() for p in policies if p.strip()]
    if not chosen:
        raise ScenarioError("policies", "names no policy")
    if len(set(chosen)) != len(chosen):
        raise ScenarioError("policies", f"names a policy twice: {chosen}")
    kinds = {p: _kind(p, names) for p in chosen}
    if all(k == "model" for k in kinds.values()):
        raise ScenarioError("policies", "names no scripted policy or chooser to compare with")
    check_whole(trials, "trials", minimum=2)
    check_seed(seed)
    check_backend(workers, backend)
    root = check_output(out, "out", directory=True)
    plan = [
        LeaderboardTrial(name, p, seed + k) for name in names for p in chosen for k in range(trials)
    ]
    rows = map_rows(
        run_leaderboard_trial, plan, workers, backend, progress, ray_address=ray_address
    )
    table = _table(rows, names, chosen, kinds)
    with new_directory(root, "out") as work:
        write_csv(rows, work / "trials.csv")
        document = {
            "tasks": names,
            "policies": chosen,
            "trials": trials,
            "seed": seed,
            "level": LEVEL,
            "rows": table,
        }
        text = json.dumps(json_ready(document), indent=1, allow_nan=False)
        (work / "leaderboard.json").write_text(text + "\n")
        figure = None
        if figures:
            figure = _figure(rows, work / "leaderboard.png")
        (work / "leaderboard.md").write_text(_markdown(table, names, chosen, trials, seed, figure))
    return root / "leaderboard.md"


def _kind(policy: str, names: Sequence[str]) -> str:
    """:func:`~formation_env.evaluation.compare.policy_kind`, for every task a template names."""
    if TASK_FIELD not in policy:
        return policy_kind(policy)
    for name in names:
        if policy_kind(resolve(policy, name)) != "model":
            raise ScenarioError("policies", f"{policy!r} names no model directory for task {name}")
    return "model"


def _table(
    rows: list[dict[str, Any]], names: list[str], policies: list[str], kinds: dict[str, str]
) -> list[dict[str, Any]]:
    """Per task and policy: means and intervals, the best scripted policy, raw p-values, Holm."""
    values = {
        (name, p, metric): [r[metric] for r in rows if r["task"] == name and r["policy"] == p]
        for name in names
        for p in policies
        for metric, _ in METRICS
    }
    ranking = METRICS[0][0]
    out = []
    for name in names:
        scripted = [p for p in policies if kinds[p] != "model"]
        means = {p: mean_ci(values[name, p, ranking])[0] for p in scripted}
        best = max(scripted, key=lambda p: (_finite_or(means[p]), -scripted.index(p)))
        for p in policies:
            entry: dict[str, Any] = {"task": name, "policy": p, "kind": kinds[p], "best": best}
            for metric, _ in METRICS:
                mean, low, high = mean_ci(values[name, p, metric])
                entry[metric] = {"mean": mean, "low": low, "high": high}
                entry[f"p_{metric}"] = (
                    None
                    if p == best
                    else welch(values[name, best, metric], values[name, p, metric])
                )
            out.append(entry)
    keys = [(k, metric) for k, e in enumerate(out) for metric, _ in METRICS]
    raw = [out[k][f"p_{metric}"] for k, metric in keys]
    adjusted = holm(raw)
    for (k, metric), q in zip(keys, adjusted, strict=True):
        out[k][f"holm_{metric}"] = None if out[k][f"p_{metric}"] is None else q
    for e in out:
        e["verdict"] = _verdict(e, out)
    return out


def _verdict(entry: dict[str, Any], table: list[dict[str, Any]]) -> str:
    """``best scripted``, ``beats``, ``worse`` or ``no detectable difference`` (time connected)."""
    metric = METRICS[0][0]
    if entry["policy"] == entry["best"]:
        return "best scripted"
    best = next(e for e in table if e["task"] == entry["task"] and e["policy"] == entry["best"])
    p = entry[f"holm_{metric}"]
    if p is None or not math.isfinite(p) or p >= LEVEL:
        return "no detectable difference"
    return "beats" if entry[metric]["mean"] > best[metric]["mean"] else "worse"


def _finite_or(value: float, default: float = -math.inf) -> float:
    return value if math.isfinite(value) else default


def _cell(summary: dict[str, float]) -> str:
    mean, low, high = summary["mean"], summary["low"], summary["high"]
    if not math.isfinite(mean):
        return "n/a"
    if not (math.isfinite(low) and math.isfinite(high)):
        return f"{mean:.1f}"
    return f"{mean:.1f} [{low:.1f}, {high:.1f}]"


def _p(value: float | None) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3g}"


def _markdown(
    table: list[dict[str, Any]],
    names: list[str],
    policies: list[str],
    trials: int,
    seed: int,
    figure: str | None,
) -> str:
    headers = ["task", "policy", "kind"]
    for _, title in METRICS:
        headers += [f"{title} [95% CI]", f"p vs best (Holm) {title.split()[0]}"]
    headers.append("verdict")
    body = []
    for e in table:
        row = [e["task"], f"**{e['policy']}**" if e["verdict"] == "beats" else e["policy"]]
        row.append(e["kind"])
        for metric, _ in METRICS:
            row += [_cell(e[metric]), _p(e[f"holm_{metric}"])]
        row.append(e["verdict"])
        body.append(row)
    lines = [
        "# Leaderboard: target reassignment on the task suite",
        "",
        f"Tasks {', '.join(names)}; policies {', '.join(policies)}; {trials} episodes each on "
        f"seeds {seed}-{seed + trials - 1} (held out from training). Each policy is compared "
        "with the task's best scripted policy (highest mean time connected among the scripted "
        "protocols and choosers) by Welch tests, Holm-adjusted over the table; a policy "
        f"*beats* it when it is higher on time connected at adjusted p < {LEVEL}.",
        "",
        markdown_table(headers, body),
        "",
    ]
    if figure is not None:
        lines += [f"![Time connected per task and policy]({figure})", ""]
    return "\n".join(lines)


def _figure(rows: list[dict[str, Any]], path: Path) -> str:
    from formation_env.evaluation.figures import bar_chart

    summary = summarise(rows, by=("task", "policy"), compare="policy", metrics=["connected_pct"])
    bar_chart(
        summary,
        "connected_pct",
        path,
        x="task",
        hue="policy",
        title="Time connected per task",
        ylabel="%",
    )
    return path.name
