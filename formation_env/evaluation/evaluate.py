"""Run experiments and write their results: what ``formation-env evaluate`` does.

For each experiment, :func:`evaluate` runs its trials and writes
``<out>/<experiment>/``:

* ``trials.csv``: one row per trial, every metric and the seed;
* ``summary.json``: per condition the mean and 95% interval of every metric
  (the keys of ``formation-env run --json``, and the per-robot columns), the
  Welch p-value of every compared pair per stratum and in total, and the
  verdicts against the thesis;
* ``figures/*.png``: the analogues of the thesis's figures;
* ``graphs/`` (``heterogeneous``): each team's control graph as JSON and PNG;
* ``animations/*.gif``: per condition, a short animation of its trial nearest
  the median of the experiment's main metric (:mod:`.animations`; not with
  ``videos=False``);
* ``report.md``: the tables, the figures, the animations and the verdicts.

The directory is written under a temporary name and renamed when complete, so
an interrupted run leaves the previous results intact and nothing half-way.
``summary.json`` and ``trials.csv`` depend only on the experiment, the trial
count and the seed, not on the worker count or backend.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from formation_env.arguments import check_seed, check_whole
from formation_env.baselines import METRIC_KEYS
from formation_env.errors import ScenarioError
from formation_env.evaluation.experiments import EXPERIMENTS, experiment
from formation_env.evaluation.graph_report import graphs_section
from formation_env.evaluation.report import means_table, p_table, verdict_table, verdicts
from formation_env.evaluation.spec import Experiment
from formation_env.evaluation.stats import detectable_effect
from formation_env.evaluation.summary import summarise, write_csv
from formation_env.evaluation.sweep import SWEEPS, add_robustness, describe_models, swept_trials
from formation_env.evaluation.trials import PER_ROBOT_KEYS, Trial, check_backend, run_trials
from formation_env.files import check_output, new_directory
from formation_env.jsonable import json_ready
from formation_env.world.noise import NOISE_FAMILY

__all__ = ["evaluate", "experiment_names", "run_experiment"]

THESIS_TRIALS = 15
"""Trials per condition of the thesis's experiments (Sections 5.1 and 5.2), the default."""

_REPORT_METRICS = (
    "course_time_s",
    "connected_pct",
    "formation_pct_both",
    "position_error_mm",
    "switches",
    "disagreements",
)


def experiment_names(spec: str | Sequence[str]) -> list[str]:
    """Experiment names from ``"all"``, one name, a comma-separated list or a sequence.

    Raises:
        ScenarioError: An unknown name (field ``experiment``).
    """
    names = spec.split(",") if isinstance(spec, str) else list(spec)
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise ScenarioError("experiment", "names no experiment")
    if "all" in names:
        return list(EXPERIMENTS)
    for name in names:
        experiment(name)
    return list(dict.fromkeys(names))


def evaluate(
    experiments: str | Sequence[str] = "all",
    *,
    trials: int = THESIS_TRIALS,
    seed: int = 0,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    out: str | Path = "results",
    progress: bool | None = True,
    figures: bool = True,
    sweep: str | None = None,
    videos: bool = True,
) -> dict[str, Path]:
    """Run experiments and write each one's results to ``out/<name>/``.

    With ``sweep="noise"`` every trial runs once under each model of the
    pre-registered family (:data:`~formation_env.world.noise.NOISE_FAMILY`):
    ``trials.csv`` holds every row (column ``noise``), the tables and verdicts
    are those of the default model, and each verdict gains ``robustness``
    (the share of the models under which it agrees) and ``by_noise`` (its
    verdict, effect and adjusted p under each model).

    Args:
        experiments: ``"all"``, a name of :data:`~.experiments.EXPERIMENTS`,
            a comma-separated list or a sequence of names.
        trials: Trials per condition (the thesis ran 15).
        seed: Seed of each condition's first trial.
        workers: Processes (or Ray CPUs) running trials.
        backend: ``"local"`` or ``"ray"`` (see :func:`~.trials.run_trials`).
        ray_address: A Ray cluster to join (``None``: start a local one).
        out: Results directory (created if missing).
        progress: Show a progress bar over trials (``None``: only on a terminal).
        figures: Draw the PNG figures (needs matplotlib, the ``viz`` extra).
        sweep: ``None``, or ``"noise"``: run under every model of the family.
        videos: Write each condition's animation (needs pygame and pillow,
            the ``viz`` extra).

    Returns:
        Per experiment, the path of its ``report.md``.

    Raises:
        ScenarioError: A bad argument, named; nothing is written then.
    """
    names = experiment_names(experiments)
    check_whole(trials, "trials")
    check_backend(workers, backend)
    if sweep not in SWEEPS:
        raise ScenarioError("sweep", f"expected one of {[s for s in SWEEPS if s]}, got {sweep!r}")
    models = NOISE_FAMILY if sweep == "noise" else ()
    check_seed(seed)
    plans = {name: swept_trials(EXPERIMENTS[name].trials(trials, seed), models) for name in names}
    root = check_output(out, "out", directory=True)
    reports = {}
    for name in names:
        started = time.perf_counter()
        rows = run_trials(plans[name], workers, backend, progress=progress, ray_address=ray_address)
        elapsed = time.perf_counter() - started
        reports[name] = run_experiment(
            EXPERIMENTS[name],
            rows,
            root,
            trials=trials,
            seed=seed,
            figures=figures,
            elapsed=elapsed,
            workers=workers,
            backend=backend,
            noise_models=models,
            plan=plans[name] if videos else (),
        )
    return reports


def _metrics(rows: Sequence[dict[str, Any]]) -> list[str]:
    """METRIC_KEYS, then every per-robot column present in ``rows``, in row order."""
    extra = dict.fromkeys(
        c for r in rows for c in r if any(c.endswith(f"_{k}") for k in PER_ROBOT_KEYS)
    )
    return [*METRIC_KEYS, *(c for c in extra if c not in METRIC_KEYS)]


def run_experiment(
    spec: Experiment,
    rows: list[dict[str, Any]],
    out: Path,
    *,
    trials: int,
    seed: int,
    figures: bool = True,
    elapsed: float = math.nan,
    workers: int = 1,
    backend: str = "local",
    noise_models: Sequence[str] = (),
    plan: Sequence[Trial] = (),
) -> Path:
    """Summarise, judge, draw and report ``rows`` of ``spec`` into ``out/<name>/``.

    With ``noise_models`` (a sweep), ``rows`` hold every model's rows: the
    tables and verdicts are the first model's, and every verdict gains
    ``robustness`` and ``by_noise`` (see :func:`evaluate`). With ``plan``, the
    trials of ``rows`` in their order, each condition gets its animation.

    Returns:
        The path of ``report.md``.
    """
    every = rows
    trials_of = list(plan)
    if noise_models:
        kept = [k for k, r in enumerate(every) if r.get("noise") == noise_models[0]]
        rows = [every[k] for k in kept]
        trials_of = [trials_of[k] for k in kept] if trials_of else []
    metrics = _metrics(rows)
    summary = summarise(rows, by=spec.by, compare=spec.compare, metrics=metrics)
    found = verdicts(rows, spec)
    if noise_models:
        add_robustness(found, every, spec, noise_models)
    found = json_ready(found)
    with new_directory(out / spec.name, "out") as work:
        write_csv(every, work / "trials.csv")
        document = {
            "experiment": spec.name,
            "trials_per_condition": trials,
            "seed": seed,
            **summary,
            **({"noise_models": describe_models(noise_models)} if noise_models else {}),
            "verdicts": found,
        }
        (work / "summary.json").write_text(json.dumps(document, indent=1, allow_nan=False) + "\n")
        drawn: list[tuple[str, str]] = []
        if figures:
            drawn = _draw(spec, rows, summary, work / "figures")
            if noise_models and found:
                from formation_env.evaluation.figures import sensitivity_chart

                path = sensitivity_chart(found, noise_models, work / "figures" / "sensitivity.png")
                drawn.append(("Sensitivity to the noise model", f"figures/{path.name}"))
        graphs = ""
        if spec.graphs:
            graphs = graphs_section(spec.graphs, work / "graphs", figures)
        if trials_of:
            from formation_env.evaluation.animations import experiment_animations

            graphs += "\n" + experiment_animations(spec, rows, trials_of, work)
        text = _report(
            spec, summary, found, drawn, graphs, trials, seed, elapsed, workers, backend, len(rows)
        )
        (work / "report.md").write_text(text)
    return out / spec.name / "report.md"


def _draw(
    spec: Experiment, rows: list[dict[str, Any]], summary: dict[str, Any], folder: Path
) -> list[tuple[str, str]]:
    """Draw the experiment's figures; return ``(title, relative path)`` pairs."""
    from formation_env.evaluation.figures import bar_chart, formation_chart
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.multigraph import monitoring_multigraph
    from formation_env.presets import preset

    folder.mkdir(parents=True, exist_ok=True)
    drawn = []
    for bar in spec.bars:
        if not any(bar.metric in r for r in rows):
            continue
        path = folder / f"{bar.stem}.png"
        bar_chart(
            summary,
            bar.metric,
            path,
            x=bar.x,
            hue=spec.compare,
            title=bar.title,
            ylabel=bar.ylabel,
            filter=dict(bar.where) or None,
        )
        drawn.append((bar.title, f"figures/{path.name}"))
    for plot in spec.formations:
        scenario = preset(plot.scenario)
        names = scenario.names
        xy = {r.name: (float(r.position[0]), float(r.position[1])) for r in scenario.robots}
        lead = control_graph(monitoring_multigraph(scenario)).leader_name
        ideal = {n: (xy[n][0] - xy[lead][0], xy[n][1] - xy[lead][1]) for n in names}
        kept = [r for r in rows if all(r.get(c) == v for c, v in plot.where)]
        path = folder / f"{plot.stem}.png"
        formation_chart(
            kept,
            list(plot.robots or names),
            ideal,
            path,
            by=plot.by,
            panels=plot.panels,
            title=plot.title,
        )
        drawn.append((plot.title, f"figures/{path.name}"))
    return drawn


_VERDICT_RULES = (
    "Each line tests one finding of the thesis in one stratum: `b - a` is the difference of "
    "means with its 95% Welch interval, Hedges' g the standardised difference with its 95% "
    "interval. p-values are two-tailed Welch tests, Holm-adjusted over this table (equivalence "
    "tests over the table's equivalence tests). A direction (`<`, `>`; `*` where the thesis "
    "found it significant) **agrees** when the adjusted p < 0.05 in that direction and "
    '**disagrees** when it is significant the other way. A "no difference" finding '
    "(`≈ ±margin`, a cell the thesis found not significant) agrees only when the equivalence "
    "test (TOST within the margin) shows it and disagrees when a difference is significant. "
    "Anything else is **inconclusive**: too few trials to tell."
)


def _power_note(found: list[dict[str, Any]]) -> list[str]:
    """A paragraph: the smallest effect this run detects, unadjusted and at Holm's first step."""
    sizes = [(v["n_a"], v["n_b"]) for v in found if v["n_a"] >= 2 and v["n_b"] >= 2]
    if not sizes:
        return []
    n_a, n_b = min(sizes, key=lambda ab: min(ab))
    m = sum(1 for v in found if v["p"] is not None and not math.isnan(v["p"]))
    plain = detectable_effect(n_a, n_b)
    strict = detectable_effect(n_a, n_b, 0.05 / max(m, 1))

    def g(value: float) -> str:
        return "beyond what can be computed" if math.isnan(value) else f"{value:.2f}"

    return [
        f"Power: with {n_a} and {n_b} trials on the two sides (the table's smallest), a "
        f"two-sided test at 5% detects a difference of g = {g(plain)} standard deviations "
        f"with 80% power; at Holm's strictest step over the {m} tests (5%/{m}), g = "
        f"{g(strict)}. Smaller true effects are likely to come out inconclusive.",
        "",
    ]


def _report(
    spec: Experiment,
    summary: dict[str, Any],
    found: list[dict[str, Any]],
    drawn: list[tuple[str, str]],
    graphs: str,
    trials: int,
    seed: int,
    elapsed: float,
    workers: int,
    backend: str,
    n_rows: int,
) -> str:
    tally: dict[str, int] = {}
    for v in found:
        tally[v["verdict"]] = tally.get(v["verdict"], 0) + 1
    focus = (
        [m for m in summary["groups"][0]["metrics"] if m.startswith("shayke_")]
        if (summary["groups"])
        else []
    )
    lines = [
        f"# {spec.title}",
        "",
        spec.about,
        "",
        f"{n_rows} trials ({trials} per condition, seeds {seed}-{seed + max(trials - 1, 0)}), "
        f"run in {elapsed:.1f} s with {workers} worker(s), backend {backend}. "
        "Rows: `trials.csv`; statistics: `summary.json`.",
        "",
        *(
            [
                f"**A reduced run**: {trials} trials per condition where the thesis ran "
                f"{THESIS_TRIALS}. Its verdicts are a smoke test; run `formation-env evaluate` "
                "without `--trials` for the thesis's size.",
                "",
            ]
            if trials < THESIS_TRIALS
            else []
        ),
        "## Against the thesis",
        "",
        "Verdict counts: " + ", ".join(f"{k} {n}" for k, n in sorted(tally.items())) + ".",
        "",
        _VERDICT_RULES,
        "",
        *_power_note(found),
        verdict_table(found) if found else "(no expectations)",
        "",
        "## Means and 95% intervals",
        "",
        means_table(summary, [m for m in _REPORT_METRICS]),
        "",
    ]
    if focus:
        shown = [m for m in focus if any(k in m for k in ("leader_", "position_error", "losses"))]
        lines += ["Shayke (the robot the thesis measured):", "", means_table(summary, shown), ""]
    lines += [
        "## Welch p-values",
        "",
        p_table(summary, [m for m in _REPORT_METRICS if m != "disagreements"]),
        "",
    ]
    if drawn:
        lines += ["## Figures", ""]
        lines += [f"### {title}\n\n![{title}]({path})\n" for title, path in drawn]
    if graphs:
        lines += [graphs]
    return "\n".join(lines)
