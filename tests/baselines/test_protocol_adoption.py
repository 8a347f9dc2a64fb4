"""The team's wait comes from the protocol: timers, latency and lost messages (adoption)."""

from __future__ import annotations

import pytest

import formation_env
from formation_env.baselines.messages import ProtocolConfig
from formation_env.baselines.policy import make_policy
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, Fault

BLIND = (Fault.from_spec("blind:Shayke@5+3"),)  # Shayke loses the leader once, for 3 s


def _held(latency: int, loss: float, seed: int, **params: object) -> tuple[int, int]:
    """Steps the leader stood still for the protocol, and the switches, in one episode."""
    env = formation_env.parallel_env(
        "aibo-diamond", "straight-6m", faults=BLIND,
        channel=ChannelConfig(latency=latency, loss=loss), max_cycles=600,
    )  # fmt: skip
    policy = make_policy("dynamic", env, **{"adoption": True, **params})
    obs, _ = env.reset(seed=seed)
    policy.reset()
    held = 0
    while env.agents:
        obs, *_ = env.step(policy.act(obs))
        held += env.leader_paused
    return held, policy.protocol.stats.switches


def test_the_wait_grows_with_the_latency() -> None:
    # one switch: the leader hears the "wait" a latency late, waits its timer (10 steps),
    # then for the reports, which take another latency
    holds = [_held(latency, 0.0, seed=1) for latency in (1, 2, 3)]
    assert [switches for _, switches in holds] == [1, 1, 1]
    steps = [held for held, _ in holds]
    assert steps[0] > 10 and steps[0] < steps[1] < steps[2]


def test_the_bare_timer_costs_the_same_whatever_the_latency() -> None:
    assert [_held(latency, 0.0, 1, adoption=False) for latency in (1, 2, 3)] == [(10, 1)] * 3


def test_a_lost_report_keeps_the_leader_waiting_until_the_adoption_timeout() -> None:
    config = ProtocolConfig()
    runs = [_held(1, 0.3, seed) for seed in range(6)]
    per_switch = [held / switches for held, switches in runs if held]
    assert max(per_switch) >= config.timeout + config.adoption_timeout
    bare = [_held(1, 0.3, seed, adoption=False) for seed in range(6)]
    assert max(h / s for h, s in bare if h) <= config.timeout


@pytest.mark.parametrize(("field", "value"), [("adoption", "yes"), ("adoption_timeout", 0)])
def test_bad_adoption_settings_are_named(field: str, value: object) -> None:
    with pytest.raises(ScenarioError) as err:
        ProtocolConfig(**{field: value})  # type: ignore[arg-type]
    assert err.value.field == field


def test_adoption_is_off_by_default() -> None:
    assert ProtocolConfig().adoption is False
