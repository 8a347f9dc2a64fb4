"""Episode metrics, the fault syntax and `formation-env run`."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import formation_env
from formation_env.baselines import make_policy
from formation_env.baselines.episode import METRIC_KEYS, EpisodeRecorder, run_episode
from formation_env.cli import main
from formation_env.errors import ScenarioError
from formation_env.world.config import Fault


def _info(target, position, distance, angle, in_d, in_a, little=0, big=0, connected=True, **counts):
    """One agent's infos; ``counts``: further keys (``hidden_target_steps``)."""
    return {
        "target": target,
        "position_error_m": position,
        "distance_error_m": distance,
        "angle_error_deg": angle,
        "in_distance": in_d,
        "in_angle": in_a,
        "little_losses": little,
        "big_losses": big,
        **counts,
        "team": {"connected": connected},
    }


def test_recorder_means_and_percentages_by_hand() -> None:
    recorder = EpisodeRecorder(dt=0.1)
    recorder.record(
        {
            "L": _info(None, 0.0, 0.0, 0.0, True, True),
            "A": _info("L", 0.1, 0.05, 4.0, True, True),
            "B": _info("L", 0.3, 0.25, 12.0, False, False, little=1),
        }
    )
    recorder.record(
        {
            "L": _info(None, 0.0, 0.0, 0.0, True, True, connected=False),
            "A": _info("L", 0.2, 0.10, 8.0, True, True),
            "B": _info("A", 0.2, 0.10, 11.0, True, False, little=2, big=1, connected=False),
        }
    )
    m = recorder.metrics(SimpleNamespace(switches=3, cycle_steps=1, disagreements=0))
    assert list(m) != [] and set(m) == set(METRIC_KEYS)
    assert m["position_error_mm"] == pytest.approx(1000 * (0.1 + 0.3 + 0.2 + 0.2) / 4)
    assert m["distance_error_mm"] == pytest.approx(1000 * 0.5 / 4)
    assert m["angle_error_deg"] == pytest.approx(35.0 / 4)
    assert m["formation_pct_distance"] == pytest.approx(75.0)
    assert m["formation_pct_angle"] == pytest.approx(50.0)
    assert m["formation_pct_both"] == pytest.approx(50.0)
    assert m["connected_pct"] == pytest.approx(50.0)
    assert m["course_time_s"] == pytest.approx(0.2)
    assert (m["little_losses"], m["big_losses"]) == (2.0, 1.0)
    assert (m["switches"], m["cycle_steps"], m["disagreements"]) == (3.0, 1.0, 0.0)
    per = recorder.per_robot()
    assert set(per) == {"A", "B"}
    assert per["B"]["formation_pct_both"] == pytest.approx(0.0)
    assert per["A"]["formation_pct_both"] == pytest.approx(100.0)


def test_recorder_reports_the_last_hidden_target_and_collision_counts() -> None:
    recorder = EpisodeRecorder(dt=0.1)
    counts = [  # cumulative, as the env reports them: (L, A, B) hidden, team collisions
        ((0, 1, 0), 1),
        ((0, 1, 2), 1),
        ((0, 3, 2), 4),
    ]
    for hidden, collisions in counts:
        team = {"connected": True, "collisions": collisions}  # one dict, shared by every agent
        recorder.record(
            {
                name: _info(target, 0.1, 0.0, 0.0, True, True, hidden_target_steps=h)
                | {"team": team}
                for name, target, h in zip("LAB", (None, "L", "A"), hidden, strict=True)
            }
        )
    m = recorder.metrics()
    assert (m["hidden_target_steps"], m["collisions"]) == (5.0, 4.0)
    assert list(m)[-2:] == ["hidden_target_steps", "collisions"] == list(METRIC_KEYS[-2:])
    per = recorder.per_robot()
    assert (per["A"]["hidden_target_steps"], per["B"]["hidden_target_steps"]) == (3.0, 2.0)
    # Infos that do not count them (hand-made, older) count none.
    bare = EpisodeRecorder(dt=0.1)
    bare.record({"L": _info(None, 0, 0, 0, True, True), "A": _info("L", 0, 0, 0, True, True)})
    assert (bare.metrics()["hidden_target_steps"], bare.metrics()["collisions"]) == (0.0, 0.0)


class _Still:
    """Followers stand still; the leader drives the course on its own."""

    def __init__(self, env):
        self.env = env
        self.resets = 0

    def reset(self):
        self.resets += 1

    def act(self, observations):
        return {a: np.zeros(3, dtype=np.float32) for a in observations}


def test_run_episode_finishes_the_course_and_scores_standing_still_badly() -> None:
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m", max_cycles=1500)
    policy = _Still(env)
    result = run_episode(env, policy, seed=0)
    assert policy.resets == 1
    assert result.finished and result.steps < 1500
    assert result.metrics["course_time_s"] == pytest.approx(result.steps * 0.1)
    # 6 m at 0.12 m/s is 50 s; followers left behind are far from their places.
    assert 45.0 < result.metrics["course_time_s"] < 60.0
    assert result.metrics["position_error_mm"] > 1000.0
    assert result.metrics["formation_pct_both"] < 20.0
    assert result.metrics["switches"] == 0.0
    data = json.loads(json.dumps(result.to_json()))
    assert set(data["metrics"]) == set(METRIC_KEYS)


def test_truncated_episode_is_not_finished() -> None:
    env = formation_env.parallel_env("aibo-diamond", max_cycles=30)
    result = run_episode(env, _Still(env), seed=1)
    assert not result.finished and result.steps == 30


def test_video_needs_rgb_array() -> None:
    env = formation_env.parallel_env("aibo-diamond", max_cycles=5)
    with pytest.raises(ScenarioError, match=r"^video:"):
        run_episode(env, _Still(env), seed=0, video="x.gif")


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("stuck-pan:Shayke:60", Fault("stuck-pan", "Shayke", 0.0, None, 60.0)),
        ("stuck-pan:Shayke", Fault("stuck-pan", "Shayke")),
        ("blind:Poli@5+3", Fault("blind", "Poli", 5.0, 3.0)),
        ("dead-sensor:Ubu/head@10", Fault("dead-sensor", "Ubu", 10.0, sensor="head")),
        ("mute:Gavri@2.5", Fault("mute", "Gavri", 2.5)),
    ],
)
def test_fault_specs(spec: str, expected: Fault) -> None:
    assert Fault.from_spec(spec) == expected


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ("stuck-pan", "fault"),
        ("stuck:Shayke", "fault.kind"),
        ("blind:Poli@5", "fault.duration"),
        ("stuck-pan:Shayke:sixty", "fault"),
        ("mute:Gavri:30", "fault.angle_deg"),
        ("blind:Poli@-1+2", "fault.start"),
    ],
)
def test_bad_fault_specs_name_the_field(spec: str, field: str) -> None:
    with pytest.raises(ScenarioError) as info:
        Fault.from_spec(spec)
    assert str(info.value).startswith(f"{field}:")


def _cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_run_json_prints_one_object_with_every_metric(capsys) -> None:
    status, out, err = _cli(
        capsys,
        "run",
        "--policy",
        "dynamic",
        "--scenario",
        "aibo-diamond",
        "--course",
        "straight-6m",
        "--fault",
        "stuck-pan:Shayke:30@2",
        "--message-loss",
        "0.1",
        "--seed",
        "3",
        "--max-cycles",
        "200",
        "--json",
    )
    assert status == 0, err
    data = json.loads(out)
    assert data["policy"] == "dynamic" and data["seed"] == 3 and data["steps"] == 200
    assert set(METRIC_KEYS) <= set(data["metrics"])
    assert all(v is None or math.isfinite(v) for v in data["metrics"].values())


def test_run_json_counts_hidden_targets_and_collisions_as_the_env_reports_them(capsys) -> None:
    args = ("stairs-9-mixed", "obstacles", 150)
    status, out, err = _cli(
        capsys, "run", "--scenario", args[0], "--course", args[1], "--max-cycles", str(args[2]),
        "--seed", "1", "--json",
    )  # fmt: skip
    assert status == 0, err
    data = json.loads(out)
    # The same episode by hand: the env's counters after its last step.
    env = formation_env.parallel_env(args[0], course=args[1], max_cycles=args[2])
    policy = make_policy("dynamic", env)
    observations, _ = env.reset(seed=1)
    policy.reset()
    while env.agents:
        observations, *_, infos = env.step(policy.act(observations))
    hidden = {name: info["hidden_target_steps"] for name, info in infos.items()}
    collisions = infos["r0"]["team"]["collisions"]
    assert sum(hidden.values()) > 0 and collisions > 0 and hidden["r0"] == 0
    assert data["metrics"]["hidden_target_steps"] == sum(hidden.values())
    assert data["metrics"]["collisions"] == collisions
    assert {r: m["hidden_target_steps"] for r, m in data["per_robot"].items()} == {
        r: h for r, h in hidden.items() if r != "r0"
    }
    status, out, err = _cli(capsys, "run", "--scenario", args[0], "--max-cycles", "5")
    assert status == 0, err
    assert "hidden_target_steps" in out and "collisions" in out  # the table's rows


def test_run_table_and_gif(capsys, tmp_path) -> None:
    pytest.importorskip("imageio")
    video = tmp_path / "episode.gif"
    status, out, err = _cli(
        capsys, "run", "--policy", "fixed", "--max-cycles", "12", "--video", str(video)
    )
    assert status == 0, err
    assert "formation_pct_both" in out and "truncated after 12 steps" in out
    assert video.stat().st_size > 0
    assert not list(tmp_path.glob(".*partial*"))


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--policy", "clever"], "policy"),
        (["--fault", "stuck-pan:Nobody:30"], "fault"),
        (["--message-loss", "1.5"], "channel"),
        (["--scenario", "no-such-preset"], "preset"),
        (["--video", "out.avi"], "--video"),
        (["--param", "gain_of_nothing=3"], "gain_of_nothing"),
    ],
)
def test_run_bad_input_is_one_line_and_status_2(capsys, argv, field) -> None:
    status, out, err = _cli(capsys, "run", "--max-cycles", "3", *argv)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and field in err


def test_a_video_keeps_one_frame_in_every_and_shows_who_waits(tmp_path):
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("pygame")
    from formation_env.baselines import run_scripted

    path = tmp_path / "x.gif"
    result = run_scripted(
        "dynamic", "aibo-diamond", max_cycles=25, video=path, video_every=10, video_fps=4
    )
    assert result.steps == 25
    frames = iio.imread(path, index=None)
    assert frames.shape[0] == 4  # steps 0, 10, 20 and the last, 25
