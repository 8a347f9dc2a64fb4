from __future__ import annotations

import math
from typing import Any

import pytest

from formation_env.baselines import METRIC_KEYS
from formation_env.errors import ScenarioError
from formation_env.evaluation import PER_ROBOT_KEYS, TRIAL_COLUMNS, Trial, run_trial, run_trials


def _trials() -> list[Trial]:
    out = []
    for policy in ("static", "dynamic"):
        for seed in (0, 1, 2):
            out.append(
                Trial(
                    f"{policy}-5",
                    policy,
                    "aibo-diamond",
                    None,
                    seed=seed,
                    big_loss=5,
                    message_loss=0.2,
                    max_cycles=60,
                    focus="Shayke",
                )
            )
    return out


def _same(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Rows equal, NaN equal to NaN."""

    def norm(v: Any) -> Any:
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return [{k: norm(v) for k, v in r.items()} for r in a] == [
        {k: norm(v) for k, v in r.items()} for r in b
    ]


@pytest.fixture(scope="module")
def serial() -> list[dict[str, Any]]:
    return run_trials(_trials(), progress=False)


def test_row_columns(serial: list[dict[str, Any]]) -> None:
    row = serial[0]
    focus = [f"shayke_{k}" for k in PER_ROBOT_KEYS]
    assert list(row) == [*TRIAL_COLUMNS, *METRIC_KEYS, "finished", "steps", *focus]
    assert row["condition"] == "static-5" and row["policy"] == "static"
    assert row["big_loss"] == 5 and row["steps"] == 60 and row["finished"] is False
    assert all(isinstance(row[k], float) for k in (*METRIC_KEYS, *focus))
    assert not math.isnan(row["shayke_position_error_mm"])


def test_order_and_seeds(serial: list[dict[str, Any]]) -> None:
    trials = _trials()
    assert [(r["policy"], r["seed"]) for r in serial] == [(t.policy, t.seed) for t in trials]
    # same trial, same row; seeds matter
    assert _same([run_trial(trials[4])], [serial[4]])
    assert serial[0]["position_error_mm"] != serial[1]["position_error_mm"]


def test_workers_give_identical_rows(serial: list[dict[str, Any]]) -> None:
    assert _same(run_trials(_trials(), workers=2, progress=True), serial)


def test_no_focus_and_unknown_focus() -> None:
    base = Trial("c", "dynamic", "aibo-diamond", None, seed=0, max_cycles=20)
    assert not any(
        k.endswith("_position_error_mm") and k != "position_error_mm" for k in run_trial(base)
    )
    row = run_trial(
        Trial(
            "c",
            "dynamic",
            "aibo-diamond",
            None,
            seed=0,
            max_cycles=20,
            focus="Nobody",
            policy_params=(),
        )
    )
    assert math.isnan(row["nobody_position_error_mm"])


def test_faults_and_params_in_row() -> None:
    trial = Trial(
        "f", "dynamic", "aibo-diamond", None, seed=0, max_cycles=20, faults=("stuck-pan:Shayke:5",)
    )
    row = run_trial(trial)
    assert row["faults"] == "stuck-pan:Shayke:5" and row["policy_params"] == "{}"


def test_empty() -> None:
    assert run_trials([], workers=3) == []


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"workers": 0}, "workers"),
        ({"workers": 1.5}, "workers"),
        ({"workers": True}, "workers"),
        ({"backend": "dask"}, "backend"),
    ],
)
def test_bad_arguments(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(ScenarioError) as err:
        run_trials(_trials()[:1], **kwargs)
    assert err.value.field == field


def test_bad_trial() -> None:
    with pytest.raises(ScenarioError) as err:
        bad: list[Any] = [_trials()[0], {"policy": "x"}]
        run_trials(bad)
    assert err.value.field == "trials[1]"


# Ray's local start takes ~8-10 s here, under the 15 s that would make this a slow test.
def test_ray_matches_local(serial: list[dict[str, Any]]) -> None:
    ray = pytest.importorskip("ray")
    try:
        rows = run_trials(_trials(), workers=2, backend="ray", progress=True)
    finally:
        ray.shutdown()
    assert _same(rows, serial)


def test_batched_rows_equal_the_rows_of_trials_run_alone() -> None:
    from formation_env.evaluation.trials import run_trial_batch

    trials = [
        Trial(
            "burst",
            policy,
            "aibo-diamond",
            "turns",
            seed=seed,
            big_loss=4,
            noise="blob-bursts",
            message_loss=0.1,
            max_cycles=250,
            focus="Shayke",
            all_robots=True,
            labels=(("arm", policy),),
        )
        for policy in ("dynamic", "fixed", "dynamic")
        for seed in (3, 0, 8)
    ]
    alone = run_trials(trials, progress=False, batch_size=1)
    assert _same(run_trials(trials, progress=False, batch_size=4), alone)
    assert _same(run_trials(trials, progress=False, batch_size=2, workers=2), alone)
    assert _same(run_trial_batch(trials[:3]), alone[:3])
    assert any(r["switches"] > 0 for r in alone)  # the protocol had work to do
    with pytest.raises(ScenarioError, match=r"^trials: a batch must share"):
        run_trial_batch(trials[2:4])
    with pytest.raises(ScenarioError, match=r"^batch_size:"):
        run_trials(trials, batch_size=0)


def test_rows_count_hidden_targets_and_collisions_batched_as_alone() -> None:
    from formation_env.evaluation.trials import run_trial_batch

    trials = [Trial("stairs", "dynamic", "stairs-9-mixed", "obstacles", seed=s) for s in (2, 1)]
    alone = [run_trial(t) for t in trials]
    if alone[0]["steps"] < alone[1]["steps"]:  # the longer episode first
        trials, alone = trials[::-1], alone[::-1]
    # the batch goes on stepping the shorter episode's finished team
    assert alone[0]["steps"] > alone[1]["steps"]
    assert _same(run_trial_batch(trials), alone)
    for row in alone:
        assert list(row)[len(TRIAL_COLUMNS) :][-4:] == [
            "hidden_target_steps",
            "collisions",
            "finished",
            "steps",
        ]
        assert row["hidden_target_steps"] > 0 and row["collisions"] > 0
        assert row["hidden_target_steps"].is_integer() and row["collisions"].is_integer()


def test_switching_trials_with_adoption_batched_as_alone() -> None:
    """The switching experiment's trials (protocol with adoption) give one row whether batched."""
    from formation_env.evaluation.experiments import EXPERIMENTS
    from formation_env.evaluation.trials import run_trial_batch

    trials = [t for t in EXPERIMENTS["switching"].trials(2) if t.big_loss == 4]
    assert all(dict(t.policy_params) == {"adoption": True} for t in trials)
    for policy in ("static", "dynamic"):
        chosen = [t for t in trials if t.policy == policy]
        alone = [run_trial(t) for t in chosen]
        assert any(r["switches"] > 0 for r in alone)
        assert _same(run_trial_batch(chosen), alone)
