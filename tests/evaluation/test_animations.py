"""Tests for the reports' animations: which trial, the links, the frames."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import pytest

from formation_env.evaluation.animations import (
    FRAMES,
    SIZE,
    frame_every,
    main_metric,
    representatives,
)
from formation_env.evaluation.compare import compare
from formation_env.evaluation.evaluate import evaluate
from formation_env.evaluation.experiments import EXPERIMENTS, experiment
from formation_env.evaluation.trials import run_trial

pytest.importorskip("pygame")
iio = pytest.importorskip("imageio.v3")
pytest.importorskip("PIL")

LINK = re.compile(r"!\[[^\]]*\]\((animations/[^)]+\.gif)\)")


def test_the_representative_is_nearest_the_median_lowest_seed_on_a_tie():
    rows = [
        {"policy": "a", "seed": 0, "m": 1.0},
        {"policy": "a", "seed": 1, "m": 5.0},
        {"policy": "a", "seed": 2, "m": 3.2},
        {"policy": "b", "seed": 0, "m": 2.0},
        {"policy": "b", "seed": 1, "m": 4.0},
        {"policy": "a", "seed": 3, "m": math.nan},
        {"policy": "c", "seed": 0, "m": math.nan},
    ]
    chosen = representatives(rows, ("policy",), "m")
    assert [(c["policy"], k, m) for c, k, m in chosen] == [
        ("a", 2, 3.2),
        ("b", 3, 3.0),  # both 1.0 from the median 3.0: the lower seed
        ("c", 6, pytest.approx(math.nan, nan_ok=True)),
    ]


def test_every_experiment_has_a_main_metric_of_its_rows():
    for spec in EXPERIMENTS.values():
        assert main_metric(spec)


def test_frames_stay_few():
    assert frame_every(1) == 1 and frame_every(FRAMES) == 1
    assert math.ceil(3000 / frame_every(3000)) <= FRAMES


def linked(report: Path) -> list[Path]:
    """The animations ``report`` links, each checked to exist."""
    paths = [report.parent / link for link in LINK.findall(report.read_text())]
    assert paths and all(p.is_file() for p in paths), paths
    return paths


def test_evaluate_links_one_animation_per_condition_of_the_median_trial(tmp_path):
    reports = evaluate("fixed", trials=2, out=tmp_path, progress=False, figures=False)
    report = reports["fixed"]
    rows = list(csv.DictReader((report.parent / "trials.csv").open()))
    spec = experiment("fixed")
    conditions = {tuple(r[c] for c in spec.by) for r in rows}
    paths = linked(report)
    assert len(paths) == len(conditions)
    plan = spec.trials(2, 0)
    metric = main_metric(spec)
    for (_, index, _), path in zip(representatives(rows, spec.by, metric), paths, strict=True):
        row = rows[index]
        frames = iio.imread(path, index=None)
        steps = int(row["steps"])
        assert frames.shape[0] == math.ceil(steps / frame_every(steps)) + 1
        assert frames.shape[1:3] == (SIZE[1], SIZE[0])
        assert path.stat().st_size < 600_000
        # re-run by seed, the episode is the trial's: the same value
        again = run_trial(plan[index])
        assert again["seed"] == int(row["seed"])
        assert again[metric] == pytest.approx(float(row[metric]))
        assert f"seed {row['seed']}: {float(row[metric]):.4g}" in report.read_text()


def test_conditions_differing_in_the_compared_column_stand_side_by_side():
    from formation_env.evaluation.animations import Animation, animations_section

    made = [
        Animation({"policy": p, "big_loss": b}, f"animations/{p}-{b}.gif", 1, "m", 2.0, 2.0, 9)
        for b in (4, 20)
        for p in ("static", "dynamic")
    ]
    text = animations_section(made, "policy")
    assert "| | policy static | policy dynamic |" in text
    row = next(line for line in text.splitlines() if line.startswith("| big_loss 20 |"))
    assert row.index("static-20.gif") < row.index("dynamic-20.gif")
    assert "### " in animations_section(made)  # without a compared column: one by one


def test_no_videos_writes_none(tmp_path):
    report = evaluate("fixed", trials=1, out=tmp_path, progress=False, figures=False, videos=False)[
        "fixed"
    ]
    assert not (report.parent / "animations").exists()
    assert "animations/" not in report.read_text()


def test_compare_links_an_animation_per_policy_and_threshold(tmp_path):
    report = compare(
        ["dynamic", "keep"],
        trials=1,
        thresholds=[4],
        max_cycles=120,
        out=tmp_path / "c",
        progress=False,
        figures=False,
    )
    rows = list(csv.DictReader((report.parent / "trials.csv").open()))
    paths = linked(report)
    assert [p.name for p in paths] == ["dynamic-4.gif", "keep-4.gif"]
    for row, path in zip(rows, paths, strict=True):
        steps = int(row["steps"])
        assert iio.imread(path, index=None).shape[0] == math.ceil(steps / frame_every(steps)) + 1
