"""The scripted baseline's formation aids: feed-forward, formation feedback, turn-aware slots."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import formation_env
from formation_env.baselines import make_policy
from formation_env.baselines.aids import LagReport, LeaderState
from formation_env.baselines.batch import run_scripted_batch
from formation_env.baselines.episode import METRIC_KEYS, run_episode
from formation_env.baselines.gains import SWITCHES, ControllerGains
from formation_env.baselines.run import run_scripted
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, Fault


def _env(steps: int, course: str = "turns", loss: float = 0.0, **options: object) -> object:
    return formation_env.parallel_env(
        "aibo-diamond",
        course,
        max_cycles=steps,
        channel=ChannelConfig(latency=1, loss=loss),
        **options,  # type: ignore[arg-type]
    )


def _actions(env: object, steps: int, seed: int = 3, **params: object) -> list[np.ndarray]:
    """Every step's actions (stacked in agent order) of ``make_policy("dynamic", **params)``."""
    policy = make_policy("dynamic", env, **params)
    obs, _ = env.reset(seed=seed)  # type: ignore[attr-defined]
    policy.reset()
    out = []
    for _ in range(steps):
        actions = policy.act(obs)
        out.append(np.stack([actions[a] for a in sorted(actions)]))
        obs, *_ = env.step(actions)  # type: ignore[attr-defined]
        if not env.agents:  # type: ignore[attr-defined]
            break
    return out


def test_switches_default_off() -> None:
    gains = ControllerGains()
    assert all(getattr(gains, name) is False for name in SWITCHES)
    assert make_policy("dynamic", _env(10)).aids is None
    bundle = make_policy("dynamic", _env(10), formation_aids=True)
    assert bundle.aids is not None and all(getattr(bundle.controller.gains, n) for n in SWITCHES)
    # a switch named beside the bundle wins over it
    mixed = make_policy("dynamic", _env(10), formation_aids=True, turn_aware=False)
    assert not mixed.controller.gains.turn_aware and mixed.controller.gains.feed_forward


def test_switches_off_are_bit_identical_to_the_plain_controller() -> None:
    """Explicitly off: the same bytes every step as the default; a zero feed changes nothing."""
    plain = _actions(_env(120), 120)
    off = _actions(_env(120), 120, feed_forward=False, formation_feedback=False, turn_aware=False)
    assert len(plain) == len(off) == 120
    assert all(a.tobytes() == b.tobytes() for a, b in zip(plain, off, strict=True))
    env = _env(5)
    obs, _ = env.reset(seed=1)
    one = make_policy("dynamic", env).controller
    two = make_policy("dynamic", env).controller
    unflagged = np.zeros((1, len(env.possible_agents), 6))
    unflagged[..., 1:] = 7.0  # values without the flag are ignored
    a, b = one.act(obs), two.act(obs, feed=unflagged)
    assert all(a[k].tobytes() == b[k].tobytes() for k in a)


def test_feed_forward_changes_actions_and_lowers_the_error_on_turns() -> None:
    """Through the first 90-degree turn the followers stay nearer their places with it on."""
    errors = {}
    for on in (False, True):
        env = _env(260)
        policy = make_policy("dynamic", env, feed_forward=on)
        result = run_episode(env, policy, seed=2)
        errors[on] = result.metrics["position_error_mm"]
        if on:
            assert policy.aids is not None and policy.aids.feed[0, :, 0].sum() == 3  # followers
    assert errors[True] < 0.8 * errors[False]


def test_turn_aware_slots_keep_the_diamond_in_formation_through_a_turn() -> None:
    """The slot turning with the formation removes the lag feed-forward alone leaves."""
    both = {}
    for turn_aware in (False, True):
        env = _env(260)
        policy = make_policy(
            "dynamic", env, feed_forward=True, turn_aware=turn_aware, slot_heading=turn_aware
        )
        both[turn_aware] = run_episode(env, policy, seed=2).metrics["formation_pct_both"]
    assert both[True] >= 95.0 and both[True] > both[False] + 5.0


def test_total_message_loss_falls_back_to_the_own_estimate() -> None:
    """No leader message ever arrives: the episode is the plain controller's, bit for bit."""
    plain = run_scripted("dynamic", "aibo-diamond", "turns", message_loss=1.0, seed=4)
    aided = run_scripted(
        "dynamic",
        "aibo-diamond",
        "turns",
        message_loss=1.0,
        seed=4,
        policy_params={"feed_forward": True, "turn_aware": True},
    )
    assert aided.finished and aided.metrics == plain.metrics
    assert aided.metrics["connected_pct"] == 100.0


def test_feed_falls_back_when_the_leader_goes_quiet() -> None:
    """A muted leader: its followers use its state while fresh, their own estimate after."""
    env = _env(200, faults=(Fault.from_spec("mute:Gavri@0.5"),))  # muted from step 6 on
    policy = make_policy("dynamic", env, feed_forward=True, feed_timeout=0.5)
    obs, _ = env.reset(seed=0)
    policy.reset()
    flags = []
    for _ in range(30):
        actions = policy.act(obs)
        assert policy.aids is not None
        flags.append(policy.aids.feed[0, :, 0].sum())
        obs, *_ = env.step(actions)
    # sent from step 0, read two steps later (latency 1); the last one, sent at
    # step 5, is usable for 2 steps + 0.5 s (5 steps): up to step 12
    assert flags[:2] == [0, 0] and all(f == 3 for f in flags[2:13])
    assert all(f == 0 for f in flags[13:])


def test_a_follower_without_an_estimate_faces_the_broadcast_course() -> None:
    """Not detecting its target: it stands still, or with a feed turns in place to the course."""
    env = _env(5)
    obs, _ = env.reset(seed=1)
    detected = formation_env.envs.layout.obs_index("detected")
    blind = {a: o.copy() for a, o in obs.items()}
    blind["Ubu"][detected] = 0.0
    ubu = env.possible_agents.index("Ubu")
    feed = np.zeros((1, len(env.possible_agents), 6))
    feed[0, ubu, :2] = (1.0, 0.5)  # the formation has turned 0.5 rad to the left
    plain = make_policy("dynamic", env).controller.act(blind)["Ubu"]
    fed = make_policy("dynamic", env).controller.act(blind, feed=feed)["Ubu"]
    assert plain[0] == plain[1] == 0.0
    limit = env.options.dynamics[ubu].max_turn_rate
    assert fed[0] == 0.0 and fed[1] == pytest.approx(min(1.0, 2.0 * 0.5 / limit), rel=1e-6)
    feed[0, ubu, 1] = -0.2
    assert make_policy("dynamic", env).controller.act(blind, feed=feed)["Ubu"][1] < 0.0


def test_exchange_keeps_the_protocols_messages() -> None:
    env = _env(20)
    policy = make_policy("dynamic", env, feed_forward=True)
    obs, _ = env.reset(seed=0)
    policy.reset()
    env.broadcast("Ubu", "not the aids'")
    env.broadcast("Gavri", LeaderState(0.1, 0.12, 0.0))
    obs, *_ = env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    obs, *_ = env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    assert policy.aids is not None
    rest = policy.aids.exchange(obs)
    assert [m.payload for m in rest["Poli"]] == ["not the aids'"]
    assert "Ubu" not in rest or all(m.sender != "Ubu" for m in rest["Ubu"])
    assert policy.aids._leader[env.possible_agents.index("Poli"), 2] == 0.1
    assert env.receive("Poli") == []  # read once, by the aids


def test_formation_feedback_slows_the_leader_only_while_followers_lag() -> None:
    env = _env(400, course="straight-6m")
    policy = make_policy(
        "dynamic", env, formation_feedback=True, min_leader_speed=0.5, leader_rate=1.0
    )
    obs, _ = env.reset(seed=0)
    policy.reset()
    speeds = []
    for step in range(90):
        actions = policy.act(obs)
        if 30 <= step < 50:  # Ubu claims to lag 0.5 m (beyond tolerance and span),
            env.broadcast("Ubu", LagReport(0.5))  # after its own report: this one counts
        speeds.append(env.leader_speed)
        obs, *_ = env.step(actions)
    assert all(s == 1.0 for s in speeds[:30])  # the real team keeps its places on a straight
    assert min(speeds[30:55]) == pytest.approx(0.5)  # bounded by min_leader_speed
    assert all(a >= b for a, b in itertools.pairwise(speeds[30:41]))
    assert speeds[-1] == 1.0  # caught up: back to the course speed
    lead = env.possible_agents.index(env.leader)
    assert obs[env.leader][formation_env.envs.layout.obs_index("speed")] == pytest.approx(0.12)
    assert lead == 0


@pytest.mark.parametrize("along", [False, True])
def test_lag_is_the_distance_from_the_slot_or_how_far_behind_it(along: bool) -> None:
    from formation_env.baselines import kernels as k

    env = _env(5)
    obs, _ = env.reset(seed=0)
    policy = make_policy("dynamic", env, formation_feedback=True, lag_along=along)
    assert policy.aids is not None
    i = env.possible_agents.index("Ubu")
    row = obs["Ubu"]
    layout = formation_env.envs.layout
    s_d, b_d = row[layout.obs_index("desired_separation")], row[layout.obs_index("desired_bearing")]
    bank = policy.controller.batch.bank
    bank.has_track[0, i] = True
    r = bank.state[0, i]
    for slot, expected in (((0.0, 0.2), (0.2, 0.0)), ((0.3, 0.0), (0.3, 0.3))):
        # own place (0, 0) facing the course (0 rad); the target where the slot is ``slot``
        r[k.X] = r[k.Y] = r[k.COURSE] = 0.0
        r[k.PX] = slot[0] + s_d * np.cos(b_d)
        r[k.PY] = slot[1] + s_d * np.sin(b_d)
        assert policy.aids._lag(i, row) == pytest.approx(expected[along], abs=1e-6)
    bank.has_track[0, i] = False
    assert policy.aids._lag(i, row) == 0.0


def test_leader_speed_api_scales_the_course_speed() -> None:
    env = _env(50, course="straight-6m")
    with pytest.raises(ScenarioError, match="set_leader_speed"):
        env.set_leader_speed(0.5)
    obs, _ = env.reset(seed=0)
    assert env.leader_speed == 1.0
    for bad in (1.5, -0.1, float("nan"), True, "0.5"):
        with pytest.raises(ScenarioError, match=r"^scale"):
            env.set_leader_speed(bad)
    env.set_leader_speed(0.25)
    speed = formation_env.envs.layout.obs_index("speed")
    for _ in range(3):
        obs, *_ = env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    assert obs[env.leader][speed] == pytest.approx(0.25 * 0.12)
    env.reset(seed=0)
    assert env.leader_speed == 1.0


def test_leader_slowdown_metric() -> None:
    assert "leader_slowdown" in METRIC_KEYS
    plain = run_scripted("dynamic", "aibo-diamond", "straight-6m", seed=0, max_cycles=60)
    assert plain.metrics["leader_slowdown"] == 0.0
    env = _env(60, course="straight-6m")
    policy = make_policy("dynamic", env, formation_feedback=True, min_leader_speed=0.5)

    class Lagging:
        stats = policy.stats

        def reset(self) -> None:
            policy.reset()

        def act(self, obs: dict) -> dict:
            actions = policy.act(obs)
            env.broadcast("Ubu", LagReport(1.0))
            return actions

    result = run_episode(env, Lagging(), seed=0)
    assert 0.3 < result.metrics["leader_slowdown"] <= 0.5


def test_bad_switch_values() -> None:
    with pytest.raises(ScenarioError, match=r"^feed_forward"):
        ControllerGains(feed_forward=1)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"^formation_aids"):
        make_policy("dynamic", _env(5), formation_aids="yes")
    with pytest.raises(ScenarioError, match=r"^min_leader_speed"):
        ControllerGains(min_leader_speed=1.5)


@pytest.mark.parametrize(
    ("policy", "scenario", "params"),
    [
        ("dynamic", "square-8-mixed", {"formation_aids": True}),
        ("dynamic-ack", "stairs-9-mixed", {"formation_aids": True, "avoid_robots": True}),
        ("fixed", "triangle-7-type4", {"feed_forward": True, "formation_feedback": True}),
    ],
)
def test_the_batched_runner_runs_the_aids_as_single_episodes_do(policy, scenario, params) -> None:
    """Team ``b`` of a batch with the aids on is the single episode of its seed, bit for bit."""
    seeds = [2, 1, 2]
    settings = {"message_loss": 0.1, "max_cycles": 250, "policy_params": params}
    batch = run_scripted_batch(policy, scenario, "obstacles", seeds, **settings)
    for seed, result in zip(seeds, batch, strict=True):
        alone = run_scripted(policy, scenario, "obstacles", seed=seed, **settings)
        assert result.metrics == alone.metrics
        assert result.events == alone.events and result.per_robot == alone.per_robot
    assert batch[0].metrics == batch[2].metrics
    assert max(r.metrics["leader_slowdown"] for r in batch) > 0.0  # the feedback ran, recorded


def test_the_protocol_still_gets_its_messages_with_the_aids_on() -> None:
    """Leader states and lag reports share the channel; the switching protocol still switches."""
    runs = [
        run_scripted(
            "dynamic",
            "aibo-diamond",
            "straight-6m",
            faults=["stuck-pan:Shayke:30@2"],
            seed=0,
            max_cycles=300,
            policy_params=params,
        )
        for params in ({}, {"feed_forward": True, "formation_feedback": True})
    ]
    for result in runs:
        assert result.metrics["switches"] >= 1 and result.metrics["disagreements"] == 0
        assert result.final_assignment["Shayke"] == ("Ubu", "head")
    assert runs[0].metrics["leader_slowdown"] == 0.0 < runs[1].metrics["leader_slowdown"]


def test_dead_reckoning_predicts_a_seen_target_where_the_tracker_has_it() -> None:
    """The leader's pose and the formation's shape put each seen target within cm of its track."""
    from formation_env.baselines import kernels as k

    env = _env(300)
    policy = make_policy("dynamic", env, formation_aids=True)
    aids = policy.aids
    detected = formation_env.envs.layout.obs_index("detected")
    s_d = formation_env.envs.layout.obs_index("desired_separation")
    b_d = formation_env.envs.layout.obs_index("desired_bearing")
    obs, _ = env.reset(seed=1)
    policy.reset()
    errors = []
    while env.agents:
        actions = policy.act(obs)
        for name, row in obs.items():
            i = aids._index[name]
            if row[detected] < 0.5 or aids.feed[0, i, 0] < 0.5:
                continue
            lead = aids._leader[i]
            leader = int(lead[1])
            dx = aids._shape[i, 0] - aids._shape[leader, 0] + row[s_d] * np.cos(row[b_d])
            dy = aids._shape[i, 1] - aids._shape[leader, 1] + row[s_d] * np.sin(row[b_d])
            x, y, _, _ = aids.predicted(i, leader, lead, aids._step - 1 - lead[0], dx, dy)
            state = aids.bank.state[0, i]
            errors.append(np.hypot(x - state[k.PX], y - state[k.PY]))
        obs, *_ = env.step(actions)
    assert len(errors) > 500
    assert np.median(errors) < 0.01 and max(errors) < 0.05  # m, through the first turn


def test_dead_reckoning_keeps_a_blinded_follower_with_its_formation() -> None:
    """Ubu's sensor is blind for 6 s: reckoning on the leader's pose, it keeps its slot."""

    def run(on: bool):
        params = {"feed_forward": True, "dead_reckoning": on}
        return run_scripted(
            "dynamic", "aibo-diamond", "straight-6m", seed=1, faults=["blind:Ubu@3+6"],
            policy_params=params,
        )  # fmt: skip

    runs = {on: run(on) for on in (False, True)}
    plain, reckoned = runs[False].per_robot["Ubu"], runs[True].per_robot["Ubu"]
    assert reckoned["position_error_mm"] < 0.5 * plain["position_error_mm"]
    assert runs[True].metrics["formation_pct_both"] > runs[False].metrics["formation_pct_both"]
