"""The scripted policy end to end: controller and switching protocol in the env."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

import formation_env
from formation_env.baselines import make_policy
from formation_env.baselines.episode import run_episode
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, Fault

# Shayke sees Gavri at -20 deg, Ubu at +10 deg and Poli at -50 deg (env angles);
# its head stuck at +30 deg covers [-5, 65] deg: only Ubu stays in view.
STUCK = Fault("stuck-pan", "Shayke", start=2.0, angle_deg=30.0)


def _episode(policy: str, seed: int = 0, **options):
    env = formation_env.parallel_env(
        "aibo-diamond", course="straight-6m", max_cycles=1500, **options
    )
    return env, run_episode(env, make_policy(policy, env), seed=seed)


def test_dynamic_moves_shayke_to_a_target_it_can_see_and_recovers() -> None:
    _, result = _episode("dynamic", faults=[STUCK])
    assert result.final_assignment["Shayke"][0] == "Ubu"
    assert result.metrics["switches"] >= 1
    assert result.finished
    shayke = result.per_robot["Shayke"]
    # Once on Ubu it keeps it in view: few big losses after the last switch.
    assert result.metrics["big_losses"] <= result.metrics["switches"] + 1
    assert shayke["formation_pct_both"] > 50.0


def test_static_keeps_stopping_and_falls_behind_dynamic() -> None:
    _, static = _episode("static", faults=[STUCK])
    _, dynamic = _episode("dynamic", faults=[STUCK])
    assert static.final_assignment["Shayke"][0] == "Gavri"
    assert static.metrics["switches"] > 3 * dynamic.metrics["switches"]
    assert static.metrics["course_time_s"] > dynamic.metrics["course_time_s"] + 10.0
    assert static.metrics["connected_pct"] < dynamic.metrics["connected_pct"]


def test_a_follower_with_every_edge_gone_becomes_the_leader_and_the_team_goes_on() -> None:
    # In the AIBO diamond the leader monitors nobody, so a blind follower leaves no
    # legal graph at all; in diamond-5-type4 every robot can lead. One loss per
    # edge removes it (table_step=1), so r0 runs out of edges after a few switches.
    env = formation_env.parallel_env(
        "diamond-5-type4", max_cycles=3000, faults=[Fault("dead-sensor", "r0", start=2.0)]
    )
    policy = make_policy("dynamic", env, table_step=Fraction(1))
    result = run_episode(env, policy, seed=0)
    assert env.leader == result.leader == "r0"
    assert result.final_assignment["r0"] is None
    assert env.control_graph().legal
    assert result.finished
    assert any(e.leader == "r0" for e in result.events)


@pytest.mark.parametrize("policy", ["dynamic-ack", "centralized"])
def test_reliable_variants_agree_under_message_loss(policy: str) -> None:
    for seed in range(3):
        _, result = _episode(
            policy, seed=seed, faults=[STUCK], channel=ChannelConfig(latency=1, loss=0.3)
        )
        assert result.metrics["disagreements"] == 0.0
        assert result.metrics["cycle_steps"] == 0.0
        assert result.final_assignment["Shayke"][0] == "Ubu"


def test_same_seed_same_episode() -> None:
    a = _episode("dynamic", seed=4, faults=[STUCK], channel=ChannelConfig(loss=0.2))[1]
    b = _episode("dynamic", seed=4, faults=[STUCK], channel=ChannelConfig(loss=0.2))[1]
    assert a.to_json() == b.to_json()


def test_make_policy_errors_name_the_parameter() -> None:
    env = formation_env.parallel_env("aibo-diamond")
    with pytest.raises(ScenarioError, match=r"^policy:"):
        make_policy("clever", env)
    with pytest.raises(ScenarioError, match=r"^no_such_gain:"):
        make_policy("dynamic", env, no_such_gain=1.0)
    with pytest.raises(ScenarioError, match=r"^timeout:"):
        make_policy("fixed", env, timeout=3)


@pytest.mark.parametrize("scenario", ["stairs-9", "triangle-7-type4"])
@pytest.mark.parametrize("course", ["straight-6m", "turns", "obstacles"])
def test_larger_presets_finish_every_course(scenario: str, course: str) -> None:
    # Followers left standing end ~1.5 m (stairs-9) and ~1.1 m (triangle-7) off on
    # average; the controller stays well inside 0.8 m on every course (measured:
    # 0.09-0.57 m), though stairs-9 is its weakest preset.
    env = formation_env.parallel_env(scenario, course=course, max_cycles=3000)
    result = run_episode(env, make_policy("dynamic", env), seed=0)
    assert result.finished
    assert result.metrics["position_error_mm"] < 800.0
    assert np.isfinite(list(result.metrics.values())).all()


def test_switching_keeps_a_chain_formation_connected_where_the_fixed_graph_breaks() -> None:
    # stairs-9-mixed on the straight course: the fixed optimal graph loses targets it
    # never recovers; dynamic switching finds edges that hold (Section 5.2's point).
    results = {}
    for name in ("fixed", "dynamic"):
        env = formation_env.parallel_env("stairs-9-mixed", max_cycles=3000)
        results[name] = run_episode(env, make_policy(name, env), seed=0).metrics
    assert results["dynamic"]["connected_pct"] > results["fixed"]["connected_pct"] + 30.0
    assert results["dynamic"]["position_error_mm"] < 0.5 * results["fixed"]["position_error_mm"]
