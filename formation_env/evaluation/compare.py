"""Compare learned and scripted target reassignment: what ``formation-env compare`` does.

Each policy runs the same held-out seeds under the conditions of the
evaluation's ``switching`` experiment (noise ``blob-bursts``, big-loss
threshold 4, 20 and 40 frames) and is scored with the same metrics, 95%
intervals and Welch tests; ``summary.json`` has the evaluation's format (the
same metric keys), so one tool reads both.

A policy is one of

* a scripted baseline of :data:`~formation_env.baselines.POLICIES` (``static``,
  ``dynamic``, ...): the thesis's distributed protocol, team stops and waits;
* a chooser of :data:`~formation_env.wrappers.reassignment.CHOOSERS`
  (``keep``, ``random``, ``nearest``, ``cost``): the reassignment wrapper's
  mechanics (centralised, instantaneous, nobody waits), a scripted choice;
* a model directory written by :func:`formation_env.learning.train`: the same
  mechanics, the learned choice.

Choosers and models decide at the same decision points, after big losses
only (a model trained with a ``decision_interval`` is not given its periodic
decisions here), so their differences are the choices alone.
``cost`` is the thesis's choice under the wrapper's mechanics, so comparing a
model with ``cost`` isolates the choice, and with ``dynamic`` the whole method.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from formation_env.arguments import check_seed, check_whole
from formation_env.baselines import METRIC_KEYS, POLICIES
from formation_env.errors import ScenarioError
from formation_env.evaluation.animations import (
    FOLDER,
    animations_section,
    keep_frames,
    render_options,
    write_animations,
)
from formation_env.evaluation.experiments import THRESHOLDS
from formation_env.evaluation.report import markdown_table, means_table, p_table
from formation_env.evaluation.summary import summarise, write_csv
from formation_env.evaluation.trials import (
    Trial,
    check_backend,
    map_rows,
    robot_columns,
    run_trial,
)
from formation_env.files import check_output, new_directory
from formation_env.scenario import Scenario
from formation_env.world.config import ChannelConfig, Fault
from formation_env.world.noise import noise_model
from formation_env.wrappers.choosers import CHOOSERS

__all__ = [
    "CHOOSERS",
    "HELD_OUT_SEED",
    "CompareTrial",
    "compare",
    "policy_kind",
    "run_compare_trial",
    "run_policy",
]

HELD_OUT_SEED = 1_000_000
"""First seed of the comparison (training draws its episode seeds from its own generator)."""


@dataclass(frozen=True)
class CompareTrial:
    """One episode of the comparison.

    Attributes:
        policy: Scripted policy, chooser name or model directory.
        scenario: Preset name or scenario file.
        course: Course name (``None``: the scenario's).
        seed: Episode seed.
        big_loss: Big-loss threshold, frames.
        noise: Detection-noise name.
        max_cycles: Env steps before truncation.
        focus: Robot whose per-robot measures get columns (``None``: none).
    """

    policy: str
    scenario: str
    course: str | None
    seed: int
    big_loss: int
    noise: str = "blob-bursts"
    max_cycles: int = 3000
    focus: str | None = None


def policy_kind(policy: str) -> str:
    """``scripted``, ``chooser`` or ``model``: what ``policy`` names.

    Raises:
        ScenarioError: None of them (field ``policies``).
    """
    if policy in POLICIES:
        return "scripted"
    if policy in CHOOSERS:
        return "chooser"
    from formation_env.learning import model_directory

    if model_directory(policy) is not None:
        return "model"
    raise ScenarioError(
        "policies",
        f"{policy!r} is not a scripted policy ({', '.join(POLICIES)}), a chooser "
        f"({', '.join(CHOOSERS)}), a model directory or its model.zip",
    )


def _check_model(policy: str, scenario: str) -> None:
    """A model ``policy`` must have been trained on ``scenario``."""
    from formation_env.learning import read_config

    trained = read_config(policy).scenario
    if trained != str(scenario):
        raise ScenarioError("policies", f"model {policy} was trained on {trained}, not {scenario}")


def run_compare_trial(trial: CompareTrial) -> dict[str, Any]:
    """Run one comparison episode and flatten it into a row (the evaluation's columns)."""
    return run_policy(
        trial.policy,
        trial.scenario,
        trial.course,
        trial.seed,
        big_loss=trial.big_loss,
        noise=trial.noise,
        max_cycles=trial.max_cycles,
        focus=trial.focus,
    )


def run_policy(
    policy: str,
    scenario: str | Scenario,
    course: str | None,
    seed: int,
    *,
    big_loss: int,
    noise: str,
    max_cycles: int,
    focus: str | None = None,
    faults: tuple[str, ...] = (),
    message_loss: float = 0.0,
    trained_on: str | None = None,
    **video: Any,
) -> dict[str, Any]:
    """One episode of a scripted policy, a chooser or a model, as a row (the evaluation's columns).

    A scripted policy runs the thesis's protocol (:func:`~.trials.run_trial`);
    a chooser or a model picks targets under the reassignment wrapper's
    mechanics, at the same decision points. ``faults`` (in the syntax of
    :meth:`~formation_env.world.config.Fault.from_spec`) and ``message_loss``
    apply to both. A model must have been trained on ``trained_on`` (default:
    ``scenario``). ``video`` (a path) and its options (``video_every``,
    ``video_fps``, ``render_width``, ``render_height``) draw the episode, the
    same with or without them.
    """
    kind = policy_kind(policy)
    condition = f"{policy}/{big_loss}"
    if kind == "scripted":
        row = run_trial(
            Trial(
                condition,
                policy,
                scenario,
                course,
                seed,
                big_loss=big_loss,
                faults=faults,
                message_loss=message_loss,
                noise=noise,
                max_cycles=max_cycles,
                focus=focus,
            ),
            **video,
        )
        return {"kind": kind, **row}
    from formation_env.wrappers.play import play
    from formation_env.wrappers.reassignment import Reassignment, choose

    process = Reassignment(
        scenario,
        course,
        big_loss=big_loss,
        noise=noise,
        max_cycles=max_cycles,
        faults=tuple(Fault.from_spec(f) for f in faults),
        channel=ChannelConfig(loss=message_loss),
        **render_options(video),
    )
    learned: Any = None
    if kind == "model":
        from formation_env.learning import load_policy

        _check_model(policy, trained_on or str(scenario))
        learned = load_policy(policy)
    rng = np.random.default_rng(seed)

    def pick(p: Reassignment) -> int:
        if learned is not None:
            return int(learned.choose(p.observation(), p.mask()))
        return int(choose(policy, p, rng))

    frames = keep_frames(process, int(video.get("video_every", 1))) if video else None
    play(process, pick, seed)
    if frames is not None:
        from formation_env.baselines.episode import write_video

        frames.append(process.env.render())
        write_video(video["video"], frames, int(video.get("video_fps") or 10))
    metrics = process.metrics()
    row = {
        "kind": kind,
        "condition": condition,
        "policy": policy,
        "scenario": scenario.name if isinstance(scenario, Scenario) else str(scenario),
        "course": course,
        "seed": seed,
        "big_loss": big_loss,
        "noise": noise,
        "max_cycles": max_cycles,
        **{key: float(metrics.get(key, math.nan)) for key in METRIC_KEYS},
        "finished": bool(process.finished),
        "steps": int(process.steps),
    }
    return row | robot_columns(process.per_robot(), [focus] if focus is not None else [])


def _check_focus(focus: str | None, scenario: str, course: str | None) -> None:
    """Check the scenario and course (by building one env) and that ``focus`` is a follower."""
    from formation_env.envs import parallel_env

    env = parallel_env(scenario, course, max_cycles=1)
    names = list(env.possible_agents)
    env.close()
    if focus is not None and focus not in names:
        raise ScenarioError("focus", f"no robot is called {focus!r}; robots are {names}")


def compare(
    policies: Sequence[str],
    scenario: str = "aibo-diamond",
    course: str | None = None,
    *,
    trials: int = 15,
    seed: int = HELD_OUT_SEED,
    thresholds: Sequence[int] = THRESHOLDS,
    noise: str = "blob-bursts",
    max_cycles: int = 3000,
    focus: str | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    out: str | Path = "results/compare",
    progress: bool | None = True,
    figures: bool = True,
    videos: bool = True,
) -> Path:
    """Run every policy on the same seeds and thresholds; write rows, summary, figures, report.

    With ``videos``, each condition (policy and threshold) gets the animation
    of its trial nearest the median ``connected_pct`` (:mod:`.animations`).

    Returns:
        The path of ``report.md`` in ``out``.

    Raises:
        ScenarioError: A bad argument (an unknown policy, no trials, ...), named;
            nothing is written then.
    """
    policies = [p.strip() for p in policies if p.strip()]
    if not policies:
        raise ScenarioError("policies", "names no policy")
    for policy in policies:
        if policy_kind(policy) == "model":
            _check_model(policy, scenario)
    check_whole(trials, "trials")
    check_backend(workers, backend)
    check_seed(seed)
    noise_model(noise)
    thresholds = [check_whole(b, "thresholds") for b in thresholds]
    if not thresholds:
        raise ScenarioError("thresholds", "names no threshold")
    _check_focus(focus, scenario, course)
    root = check_output(out, "out", directory=True)
    plan = [
        CompareTrial(p, scenario, course, seed + k, b, noise, max_cycles, focus)
        for b in thresholds
        for p in policies
        for k in range(trials)
    ]
    rows = map_rows(run_compare_trial, plan, workers, backend, progress, ray_address=ray_address)
    prefix = f"{focus.lower()}_" if focus else None
    extra = dict.fromkeys(c for r in rows for c in r if prefix and c.startswith(prefix))
    metrics = [*METRIC_KEYS, *extra]
    summary = summarise(rows, by=("policy", "big_loss"), compare="policy", metrics=metrics)
    with new_directory(root, "out") as work:
        write_csv(rows, work / "trials.csv")
        document = {
            "comparison": policies,
            "scenario": scenario,
            "course": course,
            "trials_per_condition": trials,
            "seed": seed,
            **summary,
        }
        text = json.dumps(document, indent=1, allow_nan=False)
        (work / "summary.json").write_text(text + "\n")
        drawn = _figures(summary, work / "figures") if figures else []
        text = _report(policies, scenario, course, trials, seed, summary, drawn)
        if videos:
            text += "\n" + _animations(rows, plan, work)
        (work / "report.md").write_text(text)
    return root / "report.md"


def _animations(rows: list[dict[str, Any]], plan: list[CompareTrial], work: Path) -> str:
    def run(index: int, path: Path, options: dict[str, Any]) -> None:
        t = plan[index]
        run_policy(
            t.policy,
            t.scenario,
            t.course,
            t.seed,
            big_loss=t.big_loss,
            noise=t.noise,
            max_cycles=t.max_cycles,
            focus=t.focus,
            video=path,
            **options,
        )

    made = write_animations(rows, ("policy", "big_loss"), _SHOWN[0], work / FOLDER, run)
    return animations_section(made, "policy")


_SHOWN = ("connected_pct", "formation_pct_both", "course_time_s", "position_error_mm", "switches")


def _figures(summary: dict[str, Any], folder: Path) -> list[tuple[str, str]]:
    from formation_env.evaluation.figures import bar_chart

    folder.mkdir(parents=True, exist_ok=True)
    titles = {
        "connected_pct": ("Time connected", "%"),
        "formation_pct_both": ("Formation kept (both)", "% of follower-steps"),
        "course_time_s": ("Time to complete the course", "s"),
    }
    drawn = []
    for metric, (title, unit) in titles.items():
        path = folder / f"{metric}.png"
        bar_chart(summary, metric, path, x="big_loss", hue="policy", title=title, ylabel=unit)
        drawn.append((title, f"figures/{path.name}"))
    return drawn


def _report(
    policies: list[str],
    scenario: str,
    course: str | None,
    trials: int,
    seed: int,
    summary: dict[str, Any],
    drawn: list[tuple[str, str]],
) -> str:
    pooled = [c for c in summary["comparisons"] if not c["within"]]
    thresholds = sorted({g["key"]["big_loss"] for g in summary["groups"]})
    rows = [[f"{c['a']} vs {c['b']}", *(c["p"].get(m) for m in _SHOWN)] for c in pooled]
    lines = [
        "# Learned vs scripted target reassignment",
        "",
        f"Policies {', '.join(policies)} on {scenario} / {course or 'default course'}, "
        f"noise blob-bursts, thresholds {thresholds}, "
        f"{trials} trials each on seeds {seed}-{seed + trials - 1} (held out from training).",
        "",
        "## Means and 95% intervals",
        "",
        means_table(summary, list(_SHOWN)),
        "",
        "## Welch p-values, all thresholds pooled",
        "",
        markdown_table(["pair", *_SHOWN], rows),
        "",
        "## Welch p-values per threshold",
        "",
        p_table(summary, list(_SHOWN)),
        "",
    ]
    for title, path in drawn:
        lines += [f"### {title}", "", f"![{title}]({path})", ""]
    return "\n".join(lines)
