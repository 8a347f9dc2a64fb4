"""Learned target reassignment: decision points, masks, table, choosers, rewards, APIs."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from formation_env.errors import NoLegalControlGraphError, ScenarioError
from formation_env.graphs.control import control_graph
from formation_env.wrappers.features import true_geometry
from formation_env.wrappers.reassignment import (
    CHOOSERS,
    ROBOT_FEATURES,
    SLOT_FEATURES,
    Reassignment,
    choose,
)
from formation_env.wrappers.target_reassignment import (
    ParallelTargetReassignmentEnv,
    TargetReassignmentEnv,
)

ENV_ID = "formation_env/TargetReassignment-v0"
BIG = 4
F = {name: i for i, name in enumerate(SLOT_FEATURES)}
R = {name: i for i, name in enumerate(ROBOT_FEATURES)}
# aibo-diamond: one sensor each, Shayke loses Gavri; stairs-9-type4: eight sensors each
# and a deep tree; stairs-9-mixed: robots with 1 and with 8 sensors.
SCENARIOS = ("aibo-diamond", "stairs-9-type4", "stairs-9-mixed")

Check = Callable[[Reassignment], None]


# ---------------------------------------------------------------------------- helpers
def _process(scenario: str = "aibo-diamond", **options: Any) -> Reassignment:
    options.setdefault("max_cycles", 450)
    return Reassignment(scenario, big_loss=BIG, **options)


def _run(
    process: Reassignment,
    seed: int,
    chooser: str = "random",
    before: Check | None = None,
    after: Check | None = None,
) -> tuple[int, float]:
    """One episode with ``chooser``, calling ``before``/``after`` at each decision.

    Returns the number of decisions and the reward of the whole episode.
    """
    rng = np.random.default_rng(seed)
    total = process.reset(seed)
    decisions = 0
    while process.pending:
        if before is not None:
            before(process)
        process.apply(choose(chooser, process, rng))
        decisions += 1
        if after is not None:
            after(process)
        if not process.pending:
            total += process.advance()
    assert process.done
    return decisions, total


def _rows(process: Reassignment, obs: np.ndarray) -> np.ndarray:
    return obs[: process.num_slots * len(SLOT_FEATURES)].reshape(
        process.num_slots, len(SLOT_FEATURES)
    )


def _robot_part(process: Reassignment, obs: np.ndarray) -> np.ndarray:
    return obs[process.num_slots * len(SLOT_FEATURES) :]


def _sensor_names(process: Reassignment, v: int) -> list[str]:
    return [s.name for s in process.env.scenario.robot_type(v).sensors]


def _slot_of(process: Reassignment, robot: str, target: str, sensor: str) -> int:
    v = process.names.index(robot)
    k = _sensor_names(process, v).index(sensor)
    return process.names.index(target) * process.sensors + k


def _targets(process: Reassignment) -> dict[str, str | None]:
    return {a: None if e is None else e[0] for a, e in process.env.assignment.items()}


def _reaches(targets: dict[str, str | None], start: str, leader: str, avoid: str | None) -> bool:
    u: str | None = start
    seen: set[str] = set()
    while u != leader:
        if u is None or u == avoid or u in seen:
            return False
        seen.add(u)
        u = targets[u]
    return True


def _all_reach(targets: dict[str, str | None], leader: str) -> bool:
    return targets[leader] is None and all(_reaches(targets, a, leader, None) for a in targets)


def _brute_force_legal(process: Reassignment, v: int) -> set[int]:
    """Slots of edges of the current multi-graph from ``v`` that keep every follower led."""
    name, leader = process.names[v], process.env.leader
    now = _targets(process)
    out: set[int] = set()
    if name == leader:
        return out
    for edge in process.current.edges():
        if edge.source != name:
            continue
        # the two readings of legality agree: the target avoids v, and everyone still reaches
        avoids = _reaches(now, edge.target, leader, name)
        everyone = _all_reach({**now, name: edge.target}, leader)
        assert avoids == everyone
        if everyone:
            out.add(_slot_of(process, name, edge.target, edge.sensor))
    return out


def _graph_is_legal(process: Reassignment) -> None:
    assert process.env.control_graph().legal
    assert not process.env.has_cycle
    assert _all_reach(_targets(process), process.env.leader)


# ------------------------------------------------------------------- 1. Gymnasium / SB3
def test_gymnasium_env_checker() -> None:
    # check_env steps with an unseeded ``action_space.sample()``: with the default
    # invalid_action="raise" that is a masked action about one time in five here.
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400, invalid_action="keep")
    check_env(env, skip_render_check=True)


def test_registered_id_builds() -> None:
    env = gymnasium.make(ENV_ID, big_loss=BIG, max_cycles=400)
    assert ENV_ID in gymnasium.registry
    assert isinstance(env.unwrapped, TargetReassignmentEnv)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["robot"] in env.unwrapped.process.names
    assert env.unwrapped.action_masks()[env.unwrapped.process.keep]
    env.close()


def test_stable_baselines3_env_checker() -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400, invalid_action="keep")
    sb3_checker.check_env(env, warn=True)


def test_spaces_match_the_process() -> None:
    env = TargetReassignmentEnv("stairs-9-type4", big_loss=BIG, max_cycles=400)
    p = env.process
    assert (p.n, p.sensors) == (9, 8)
    assert p.num_slots == 9 * 8 + 1 and p.keep == 72
    assert env.action_space == gymnasium.spaces.Discrete(73)
    size = 73 * len(SLOT_FEATURES) + len(ROBOT_FEATURES)
    assert env.observation_space.shape == (size,) and p.observation_size == size
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (size,)


def test_masked_action_raises_naming_slot_and_robot() -> None:
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    _, info = env.reset(seed=0)
    p = env.process
    robot = info["robot"]
    v = p.names.index(robot)
    own = v * p.sensors  # following oneself is never legal
    assert not env.action_masks()[own]
    before = (list(p.pending), p.decisions, p.switches, dict(p.env.assignment))
    with pytest.raises(ScenarioError, match=rf"slot {own} \({robot} -> {robot} ") as err:
        env.step(own)
    assert err.value.field == "action"
    assert "is masked" in str(err.value)
    # nothing happened: the decision is still pending
    assert (list(p.pending), p.decisions, p.switches, dict(p.env.assignment)) == before
    for bad in (p.num_slots, -1, 1.5, True):
        with pytest.raises(ScenarioError, match="action"):
            env.step(bad)
    env.step(p.keep)  # a legal action still works afterwards


def test_masked_action_with_keep_keeps_the_edge() -> None:
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400, invalid_action="keep")
    _, info = env.reset(seed=0)
    p = env.process
    robot = info["robot"]
    edge = p.env.assignment[robot]
    own = p.names.index(robot) * p.sensors
    *_, info = env.step(own)
    assert info["invalid"] is True
    assert info["switches"] == 0 and info["decisions"] == 1
    assert p.env.assignment[robot] == edge


def test_step_after_the_episode_raises_and_masks_only_keep() -> None:
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(env.process.keep)
    assert "metrics" in info and "robot" not in info
    mask = env.action_masks()
    assert mask[env.process.keep] and mask.sum() == 1
    with pytest.raises(ScenarioError, match="reset"):
        env.step(env.process.keep)


# ---------------------------------------------------------------------- 2. PettingZoo
def test_parallel_api() -> None:
    env = ParallelTargetReassignmentEnv(big_loss=BIG, max_cycles=400, invalid_action="keep")
    parallel_api_test(env, num_cycles=60)


def test_parallel_spaces_are_shared_and_masks_only_let_deciders_choose() -> None:
    env = ParallelTargetReassignmentEnv("stairs-9-type4", big_loss=BIG, max_cycles=400)
    p = env.process
    first = env.possible_agents[0]
    for agent in env.possible_agents:
        assert env.observation_space(agent) == env.observation_space(first)
        assert env.action_space(agent) == env.action_space(first)
    keep_only = np.zeros(p.num_slots, dtype=np.int8)
    keep_only[p.keep] = 1
    rng = np.random.default_rng(0)
    observations, _ = env.reset(seed=1)
    steps = 0
    while env.agents:
        deciding = {p.names[v] for v, _ in p.pending}
        assert deciding
        actions = {}
        for v, agent in enumerate(env.possible_agents):
            obs = observations[agent]
            assert env.observation_space(agent).contains(obs)
            np.testing.assert_array_equal(obs["observation"], p.observation(v))
            if agent in deciding:
                np.testing.assert_array_equal(obs["action_mask"], p.mask(v).astype(np.int8))
            else:
                np.testing.assert_array_equal(obs["action_mask"], keep_only)
            actions[agent] = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        observations, rewards, _, _, _ = env.step(actions)
        assert len(set(rewards.values())) == 1
        _graph_is_legal(p)
        steps += 1
    assert steps >= 2


def test_parallel_choices_apply_in_id_order_and_a_later_cycle_is_a_conflict() -> None:
    env = ParallelTargetReassignmentEnv("grid-16-type4", big_loss=BIG, max_cycles=400)
    p = env.process
    env.reset(seed=1)
    pair = None
    while env.agents and pair is None:
        deciding = sorted({v for v, _ in p.pending})
        for a in deciding:
            for b in deciding:
                if a < b:  # a -> b and b -> a are each legal alone, not together
                    ab = [s for s in np.flatnonzero(p.mask(a)[: p.keep]) if s // p.sensors == b]
                    ba = [s for s in np.flatnonzero(p.mask(b)[: p.keep]) if s // p.sensors == a]
                    if ab and ba and pair is None:
                        pair = (a, b, int(ab[0]), int(ba[0]))
        if pair is None:
            env.step(dict.fromkeys(env.agents, p.keep))
    assert pair is not None
    a, b, ab, ba = pair
    name_a, name_b = p.names[a], p.names[b]
    edge_b = p.env.assignment[name_b]
    decisions = p.decisions
    actions = {**dict.fromkeys(env.agents, p.keep), name_a: ab, name_b: ba}
    *_, infos = env.step(actions)
    assert p.env.assignment[name_a] == p.decode(ab, a)
    assert p.env.assignment[name_b] == edge_b
    assert infos[name_b].get("conflict") is True and not infos[name_a].get("conflict")
    assert p.decisions >= decisions + 2
    _graph_is_legal(p)


def test_parallel_masked_action_raises_naming_the_agent() -> None:
    env = ParallelTargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    env.reset(seed=0)
    p = env.process
    deciding = p.names[p.robot]
    idle = p.env.leader  # the leader never decides
    assert idle != deciding
    actions = dict.fromkeys(env.agents, p.keep)
    with pytest.raises(ScenarioError, match=rf"actions\['{idle}'\].*masked") as err:
        env.step({**actions, idle: 0 if p.names.index(idle) else 1})
    assert err.value.field == f"actions[{idle!r}]"
    own = p.names.index(deciding) * p.sensors
    with pytest.raises(ScenarioError, match=rf"actions\['{deciding}'\].*masked"):
        env.step({**actions, deciding: own})
    with pytest.raises(ScenarioError, match="missing"):
        env.step({a: p.keep for a in env.agents if a != idle})
    # nothing was applied: the decision is still there
    assert p.names[p.robot] == deciding and p.decisions == 0


def test_parallel_invalid_keep_flags_the_agent() -> None:
    env = ParallelTargetReassignmentEnv(big_loss=BIG, max_cycles=400, invalid_action="keep")
    env.reset(seed=0)
    p = env.process
    deciding = p.names[p.robot]
    edge = p.env.assignment[deciding]
    own = p.names.index(deciding) * p.sensors
    actions = dict.fromkeys(env.agents, p.keep)
    *_, infos = env.step({**actions, deciding: own})
    assert infos[deciding].get("invalid") is True
    assert not any(infos[a].get("invalid") for a in env.possible_agents if a != deciding)
    assert p.env.assignment[deciding] == edge and p.switches == 0


# ----------------------------------------------------------------------------- 3. masks
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_masks_are_exactly_the_legal_edges(scenario: str) -> None:
    p = _process(scenario)
    seen = Counter[str]()

    def before(process: Reassignment) -> None:
        _graph_is_legal(process)
        leader = process.names.index(process.env.leader)
        for v in range(process.n):
            mask = process.mask(v)
            assert mask.shape == (process.num_slots,) and mask.dtype == np.bool_
            assert mask[process.keep]  # (c)
            allowed = set(np.flatnonzero(mask[: process.keep]).tolist())
            if v == leader:
                assert not allowed
                continue
            for slot in allowed:  # (a) an edge of the re-weighted multi-graph ...
                u, k = divmod(slot, process.sensors)
                assert k < len(_sensor_names(process, v))
                assert process.current.find_edge(v, u, k) is not None
            assert allowed == _brute_force_legal(process, v)  # (a) legal and (b) all of them
        np.testing.assert_array_equal(process.mask(), process.mask(process.robot))
        rows = _rows(process, process.observation())
        np.testing.assert_array_equal(rows[:, F["legal"]], process.mask().astype(np.float32))
        seen["decisions"] += 1
        seen["choices"] += len(np.flatnonzero(process.mask())) - 1

    for seed in range(3):
        _run(p, seed, "random", before=before, after=_graph_is_legal)
        seen["switches"] += p.switches
    assert seen["decisions"] >= 3 and seen["choices"] >= 3
    assert seen["switches"] >= 1


def test_an_edge_whose_entry_reaches_one_is_masked() -> None:
    p = _process("stairs-9-type4", table_step=1.0)
    removed = 0

    def before(process: Reassignment) -> None:
        nonlocal removed
        for (v, u, k), entry in process.table.entries.items():
            if entry == 1:
                assert process.current.find_edge(v, u, k) is None
                assert process.base.find_edge(v, u, k) is not None
                assert not process.mask(v)[u * process.sensors + k]
                removed += 1

    for seed in range(2):
        _run(p, seed, "keep", before=before)
    assert removed >= 1


# --------------------------------------------------------------------- 4. decision points
def _completes(frames_lost: int) -> bool:
    """A big loss completes at BIG + 1 lost frames and every BIG + 1 frames more of the run."""
    return frames_lost in range(BIG + 1, 10**6, BIG + 1)


def test_a_run_that_goes_on_is_decided_again() -> None:
    # keep never brings the lost target back: the same run must come back for a decision
    p = _process("aibo-diamond")
    p.reset(0)
    seen = []
    while not p.done and len(seen) < 3:
        seen.append((p.names[p.robot], p.infos[p.names[p.robot]]["frames_lost"]))
        p.apply(p.keep)
        p.advance()
    robots = {name for name, _ in seen}
    assert len(seen) == 3 and len(robots) == 1
    assert [f for _, f in seen][:2] == [BIG + 1, 2 * (BIG + 1)]


@pytest.mark.parametrize("scenario", ["aibo-diamond", "stairs-9-type4"])
def test_a_decision_comes_exactly_when_a_loss_run_reaches_big_loss_plus_one(
    scenario: str,
) -> None:
    p = _process(scenario)
    hits: dict[int, set[str]] = {}
    step = p.env.step

    def recording_step(actions: Any) -> Any:
        out = step(actions)
        lost = {
            a for a, i in out[4].items() if i["target"] is not None and _completes(i["frames_lost"])
        }
        if lost:
            hits[p.steps + 1] = lost
        return out

    p.env.step = recording_step
    decided: dict[int, set[str]] = {}

    def before(process: Reassignment) -> None:
        robot, periodic = process.pending[0]
        name = process.names[robot]
        assert not periodic
        info = process.infos[name]
        assert _completes(info["frames_lost"])
        assert info["target"] is not None
        own = _robot_part(process, process.observation())
        assert own[R["frames_lost"]] == pytest.approx(info["frames_lost"] / BIG)
        assert own[R["interval"]] == 0.0
        decided.setdefault(process.steps, set()).add(name)

    total = 0
    for seed in range(3):
        hits.clear()
        decided.clear()
        _run(p, seed, "random", before=before)
        hits.pop(p.steps, None)  # a loss on the very last step has nothing to decide
        assert decided == hits
        total += sum(len(names) for names in decided.values())
    assert total >= 3


def test_periodic_decisions_every_interval_steps() -> None:
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=600, decision_interval=50)
    rng = np.random.default_rng(0)
    for seed in range(2):
        obs, info = env.reset(seed=seed)
        p = env.process
        periodic_steps: list[int] = []
        done = False
        while not done:
            assert info["env_steps"] == p.steps
            interval = _robot_part(p, obs)[R["interval"]]
            if info["periodic"]:
                assert p.steps % 50 == 0
                assert interval == 1.0
                periodic_steps.append(p.steps)
                pending = {p.names[v] for v, _ in list(p.pending)[1:]}
                runs = [
                    (p.infos[a]["frames_lost"], -v)
                    for v, a in enumerate(p.names)
                    if p.infos[a]["target"] is not None and a not in pending
                ]
                assert p.names.index(info["robot"]) == -max(runs)[1]
            else:
                assert interval == 0.0
                assert _completes(p.infos[info["robot"]]["frames_lost"])
            action = int(rng.choice(np.flatnonzero(env.action_masks())))
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        # one periodic decision per interval, except at the very last step (nothing follows)
        assert periodic_steps == list(range(50, p.steps, 50))


# --------------------------------------------------------------- 5. impossible-monitoring
@pytest.mark.parametrize(("scenario", "step"), [("aibo-diamond", 0.25), ("stairs-9-type4", 0.5)])
def test_big_losses_grow_the_table_and_the_observation_shows_it(scenario: str, step: float) -> None:
    options = {} if step == 0.25 else {"table_step": step}  # 0.25 is the default
    p = _process(scenario, **options)
    losses = Counter[tuple[int, int, int]]()
    last_step = [-1]

    def before(process: Reassignment) -> None:
        if process.steps != last_step[0]:  # losses of this env step (maybe several robots)
            last_step[0] = process.steps
            for v, periodic in process.pending:
                assert not periodic
                info = process.infos[process.names[v]]
                u = process.names.index(info["target"])
                k = _sensor_names(process, v).index(info["sensor"])
                losses[(v, u, k)] += 1
        expected = {key: min(Fraction(1), n * Fraction(step)) for key, n in losses.items()}
        assert dict(process.table.entries) == expected
        v = process.robot
        info = process.infos[process.names[v]]
        u = process.names.index(info["target"])
        k = _sensor_names(process, v).index(info["sensor"])
        rows = _rows(process, process.observation())
        slot = u * process.sensors + k
        assert rows[slot, F["table"]] == np.float32(process.table.entry(v, u, k))
        assert rows[slot, F["table"]] == pytest.approx(min(1.0, losses[(v, u, k)] * step))
        assert rows[slot, F["edge"]] == 1.0 and rows[slot, F["current"]] == 1.0
        np.testing.assert_array_equal(
            rows[process.keep, [F["table"], F["weight"]]], rows[slot, [F["table"], F["weight"]]]
        )
        e = process.current.find_edge(v, u, k)
        entry = process.table.entry(v, u, k)
        if entry < 1:
            assert e is not None
            base = process.base.edge_weight(process.base.find_edge(v, u, k))
            weight = process.current.edge_weight(e)
            assert float(weight) == pytest.approx(float(base / (1 - entry)), rel=1e-6)
            assert rows[slot, F["weight"]] == pytest.approx(float(weight), rel=1e-6)
        else:
            assert e is None and rows[slot, F["weight"]] == 0.0
        for (a, b, c), value in process.table.entries.items():
            if a == v:
                assert rows[b * process.sensors + c, F["table"]] == np.float32(value)

    total = 0
    for seed in range(3):
        losses.clear()
        last_step[0] = -1
        _run(p, seed, "random", before=before)
        # the env counts runs; the table counts every big loss, also of a run that goes on
        assert sum(losses.values()) >= p.metrics()["big_losses"]
        total += sum(losses.values())
    assert total >= 3


# ------------------------------------------------------------------------ 6. determinism
def _episode(
    env: TargetReassignmentEnv, seed: int | None
) -> tuple[list[np.ndarray], list[float], dict[str, Any]]:
    rng = np.random.default_rng(123)
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    done = False
    while not done:
        action = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        done = terminated or truncated
    return observations, rewards, info


def test_same_seed_same_episode() -> None:
    a = TargetReassignmentEnv("stairs-9-type4", big_loss=BIG, max_cycles=400)
    b = TargetReassignmentEnv("stairs-9-type4", big_loss=BIG, max_cycles=400)
    obs_a, rew_a, _ = _episode(a, 5)
    obs_b, rew_b, _ = _episode(b, 5)
    assert len(obs_a) == len(obs_b) >= 3
    for x, y in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert rew_a == rew_b
    # again on a used env: reset(seed) starts over
    obs_c, rew_c, _ = _episode(a, 5)
    assert rew_c == rew_a
    np.testing.assert_array_equal(obs_c[-2], obs_a[-2])


def test_reset_without_seed() -> None:
    env = TargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    obs, info = env.reset()
    assert env.observation_space.contains(obs) and "robot" in info
    env.step(env.process.keep)
    obs, info = env.reset(seed=None)
    assert env.observation_space.contains(obs) and info["decisions"] == 0
    # after a seeded reset, unseeded ones follow the env's generator: reproducible
    a = TargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    b = TargetReassignmentEnv(big_loss=BIG, max_cycles=400)
    a.reset(seed=11)
    b.reset(seed=11)
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])


def test_parallel_same_seed_same_episode() -> None:
    def episode() -> list[float]:
        env = ParallelTargetReassignmentEnv(big_loss=BIG, max_cycles=400)
        observations, _ = env.reset(seed=3)
        out = []
        while env.agents:
            actions = {a: int(np.flatnonzero(o["action_mask"])[0]) for a, o in observations.items()}
            observations, rewards, _, _, _ = env.step(actions)
            out.append(rewards[env.possible_agents[0]])
        return out

    assert episode() == episode()


# ----------------------------------------------------------------------------- 7. choosers
def test_keep_never_switches() -> None:
    p = _process("stairs-9-type4")
    start: dict[str, Any] = {}

    def before(process: Reassignment) -> None:
        if not start:  # nobody has chosen yet: the initial assignment
            start.update(process.env.assignment)
        assert choose("keep", process, np.random.default_rng()) == process.keep

    for seed in range(2):
        start.clear()
        decisions, _ = _run(p, seed, "keep", before=before)
        assert decisions >= 1
        assert p.switches == 0 and p.metrics()["switches"] == 0
        assert p.env.assignment == start


@pytest.mark.parametrize("scenario", ["aibo-diamond", "stairs-9-type4"])
def test_cost_is_the_individually_optimal_edge(scenario: str) -> None:
    """Against an independent oracle: Dijkstra from scratch on the re-weighted multi-graph.

    Driven by ``cost`` itself, the graph stays individually optimal for the
    table, so whenever the full recomputation changes nobody but the deciding
    robot, ``cost`` must pick the full recomputation's edge for it.
    """
    p = _process(scenario)
    checked = switched = 0

    def before(process: Reassignment) -> None:
        nonlocal checked, switched
        v = process.robot
        slot = choose("cost", process, np.random.default_rng())
        mask = process.mask()
        assert mask[slot]
        current = process.env.control_graph()
        try:
            full = control_graph(process.table.apply(process.base), current.leader)
        except NoLegalControlGraphError:
            return  # the leader changes: a decision of the whole team, not of v
        others = [w for w in range(process.n) if w != v]
        if any(
            (full.target[w], full.sensor[w]) != (current.target[w], current.sensor[w])
            for w in others
        ):
            return
        u, k = full.target[v], full.sensor[v]
        assert u is not None and k is not None
        best = int(u) * process.sensors + int(k)
        assert slot == (best if mask[best] else process.keep)
        checked += 1
        switched += (u, k) != (current.target[v], current.sensor[v])

    for seed in range(3):
        _run(p, seed, "cost", before=before)
    assert checked >= 2 and switched >= 1


def test_nearest_picks_the_nearest_legal_slot() -> None:
    p = _process("stairs-9-type4")
    checked = 0

    def before(process: Reassignment) -> None:
        nonlocal checked
        slot = choose("nearest", process, np.random.default_rng())
        mask = process.mask()
        assert mask[slot]
        legal = np.flatnonzero(mask[: process.keep])
        if legal.size == 0:
            assert slot == process.keep
            return
        _, reachable = true_geometry(process, process.robot)
        reach = legal[reachable[legal]]
        pool = reach if reach.size else legal
        assert slot in pool
        # the distances from the true state, recomputed here
        xy = process.env.state()[:-1].reshape(process.n, -1)[:, :2]
        far = np.hypot(*(xy - xy[process.robot]).T)
        targets = pool // process.sensors
        assert far[slot // process.sensors] == pytest.approx(far[targets].min(), abs=1e-6)
        checked += 1

    for seed in range(2):
        _run(p, seed, "nearest", before=before)
    assert checked >= 2


def test_every_chooser_picks_a_legal_slot() -> None:
    p = _process()
    for name in CHOOSERS:
        decisions, _ = _run(p, 0, name, after=_graph_is_legal)
        assert decisions >= 1


def test_unknown_chooser_raises() -> None:
    p = _process()
    p.reset(0)
    with pytest.raises(ScenarioError, match=r"policy.*'nope'") as err:
        choose("nope", p, np.random.default_rng())
    assert err.value.field == "policy"


# ------------------------------------------------------------------------------ 8. reward
def _expected_return(process: Reassignment) -> float:
    m = process.metrics()
    wc, wf = process.weights
    return process.steps * (wc * m["connected_pct"] + wf * m["formation_pct_both"]) / 100


@pytest.mark.parametrize("scenario", ["aibo-diamond", "stairs-9-type4"])
def test_process_reward_is_connectivity_plus_formation(scenario: str) -> None:
    p = _process(scenario)
    leader = p.env.leader
    for seed in range(2):
        _, total = _run(p, seed, "random")
        assert p.env.leader == leader  # a constant set of followers
        assert math.isclose(total, _expected_return(p), rel_tol=1e-6, abs_tol=1e-9)


@pytest.mark.parametrize(("wc", "wf"), [(0.5, 0.5), (1.0, 0.0), (0.0, 2.0)])
def test_env_return_is_connectivity_plus_formation(wc: float, wf: float) -> None:
    options = {"big_loss": BIG, "max_cycles": 600, "connected_weight": wc, "formation_weight": wf}
    for seed in (1,) if wc == wf else (2,):
        env = TargetReassignmentEnv(**options)
        _, rewards, info = _episode(env, seed)
        # the team's reward before the first decision point is paid with the first step's
        total = sum(rewards)
        assert math.isclose(total, _expected_return(env.process), rel_tol=1e-6, abs_tol=1e-9)
        assert info["metrics"] == env.process.metrics()
        assert info["env_steps"] == env.process.steps


def test_parallel_return_is_connectivity_plus_formation() -> None:
    options = {"big_loss": BIG, "max_cycles": 600}
    env = ParallelTargetReassignmentEnv(**options)
    observations, _ = env.reset(seed=2)
    total = 0.0
    while env.agents:
        actions = {a: int(np.flatnonzero(o["action_mask"])[0]) for a, o in observations.items()}
        observations, rewards, _, _, _ = env.step(actions)
        total += rewards[env.possible_agents[0]]
    assert math.isclose(total, _expected_return(env.process), rel_tol=1e-6, abs_tol=1e-9)


# ------------------------------------------------------------------------ 9. bad options
@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"decision_interval": 0}, "decision_interval"),
        ({"decision_interval": True}, "decision_interval"),
        ({"decision_interval": 2.5}, "decision_interval"),
        ({"table_step": 0}, "table_step"),
        ({"table_step": 1.5}, "table_step"),
        ({"noise": "nope"}, "noise"),
        ({"connected_weight": math.nan}, "connected_weight"),
        ({"formation_weight": math.inf}, "formation_weight"),
        ({"invalid_action": "x"}, "invalid_action"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
@pytest.mark.parametrize("cls", [TargetReassignmentEnv, ParallelTargetReassignmentEnv])
def test_bad_options_are_named(cls: Any, options: dict[str, Any], field: str) -> None:
    with pytest.raises(ScenarioError) as err:
        cls(big_loss=BIG, max_cycles=400, **options)
    assert err.value.field == field


def test_a_list_of_thresholds_draws_one_per_episode_from_the_seed() -> None:
    p = Reassignment("aibo-diamond", big_loss=(4, 20, 40), max_cycles=200)
    drawn = []
    for seed in range(12):
        p.reset(seed)
        drawn.append(p.env.options.big_loss)
    assert set(drawn) == {4, 20, 40}
    again = []
    for seed in range(12):
        p.reset(seed)
        again.append(p.env.options.big_loss)
    assert again == drawn
    with pytest.raises(ScenarioError, match="big_loss"):
        Reassignment("aibo-diamond", big_loss=())


# ------------------------------------------------------------------------ 10. rendering
@pytest.mark.parametrize("cls", [TargetReassignmentEnv, ParallelTargetReassignmentEnv])
def test_renders_through_the_underlying_env(cls: Any) -> None:
    pytest.importorskip("pygame")
    env = cls(big_loss=BIG, max_cycles=400, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert env.render_mode == "rgb_array" and "rgb_array" in env.metadata["render_modes"]
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.any()
    assert cls(big_loss=BIG, max_cycles=400).render() is None


def test_gymnasium_make_passes_the_render_mode() -> None:
    pytest.importorskip("pygame")
    import gymnasium

    env = gymnasium.make("formation_env/TargetReassignment-v0", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().ndim == 3


def test_only_deciding_observes_the_deciders_and_pays_each_its_own_reward() -> None:
    options: dict[str, Any] = {"big_loss": BIG, "max_cycles": 400}
    full = ParallelTargetReassignmentEnv("stairs-9-type4", **options)
    lean = ParallelTargetReassignmentEnv("stairs-9-type4", only_deciding=True, **options)
    seen, _ = full.reset(seed=1)
    observations, infos = lean.reset(seed=1)
    keep = full.process.keep
    rng = np.random.default_rng(0)
    team: list[float] = []
    since: dict[str, int] = {}  # the step of each agent's last decision
    paid = Counter[str]()
    while full.agents:
        pending = {full.process.names[v] for v, _ in full.process.pending}
        deciding = [a for a in full.possible_agents if a in pending]
        assert list(observations) == deciding == lean.acting and list(infos) == deciding
        for agent in deciding:
            for key in ("observation", "action_mask"):
                np.testing.assert_array_equal(observations[agent][key], seen[agent][key])
        masks = {a: np.flatnonzero(observations[a]["action_mask"]) for a in deciding}
        choice = {a: int(rng.choice(masks[a])) for a in deciding}
        seen, team_rewards, *_ = full.step({**dict.fromkeys(full.agents, keep), **choice})
        observations, rewards, terminations, truncations, infos = lean.step(choice)
        team.append(next(iter(team_rewards.values())))
        since.update(dict.fromkeys(deciding, len(team) - 1))
        assert set(rewards) == set(observations)
        for agent, reward in rewards.items():
            owed = sum(team[since[agent] :]) if agent in since else 0.0
            assert reward == pytest.approx(owed), agent
            paid[agent] += reward
    # the end: a last observation for every agent that decided; everyone is named done
    assert not lean.agents and set(observations) == set(since)
    assert set(terminations) == set(truncations) == set(infos) == set(lean.possible_agents)
    assert all(truncations.values()) or all(terminations.values())
    assert all(observations[a]["action_mask"][keep] == 1 for a in observations)
    assert full.process.metrics() == lean.process.metrics()
    assert len(since) >= 2 and sum(paid.values()) != 0.0


def test_only_deciding_wants_actions_from_the_deciders_alone() -> None:
    env = ParallelTargetReassignmentEnv(big_loss=BIG, max_cycles=400, only_deciding=True)
    observations, _ = env.reset(seed=0)
    p = env.process
    (deciding,) = observations
    idle = p.env.leader  # the leader never decides
    with pytest.raises(ScenarioError, match="missing"):
        env.step({})
    with pytest.raises(ScenarioError, match=rf"actions\['{idle}'\].*masked"):
        env.step({deciding: p.keep, idle: 0 if p.names.index(idle) else 1})
    assert p.decisions == 0
    env.step({deciding: p.keep, idle: p.keep})  # an idle agent may say keep
    assert p.decisions == 1
    with pytest.raises(ScenarioError) as error:
        ParallelTargetReassignmentEnv(only_deciding="yes")
    assert error.value.field == "only_deciding"


def test_play_runs_an_episode_and_returns_the_envs_return() -> None:
    from formation_env.wrappers.play import play

    process = _process("aibo-diamond")
    chosen: list[int] = []

    def first_legal(p: Reassignment) -> int:
        chosen.append(int(np.flatnonzero(p.mask())[0]))
        return chosen[-1]

    total = play(process, first_legal, 3)
    assert process.done and chosen
    env = TargetReassignmentEnv("aibo-diamond", big_loss=BIG, max_cycles=450)
    env.reset(seed=3)
    returns, done = 0.0, False
    for slot in chosen:
        assert not done
        _, reward, terminated, truncated, _ = env.step(slot)
        returns += reward
        done = terminated or truncated
    assert done and total == pytest.approx(returns)


def test_auto_keep_asks_no_robot_that_has_nothing_to_choose() -> None:
    options: dict[str, Any] = {"big_loss": BIG, "max_cycles": 400, "noise": "blob-bursts"}

    def first(obs: dict[str, np.ndarray]) -> int:  # deterministic, and keep when that is all
        return int(np.flatnonzero(obs["action_mask"])[0])

    full = ParallelTargetReassignmentEnv("stairs-9-type4", **options)
    seen, _ = full.reset(seed=0)
    forced = 0
    while full.agents:
        pending = {full.process.names[v] for v, _ in full.process.pending}
        forced += sum(int(seen[a]["action_mask"].sum() == 1) for a in pending)
        seen, *_ = full.step({a: first(seen[a]) for a in full.agents})
    lean = ParallelTargetReassignmentEnv(
        "stairs-9-type4", only_deciding=True, auto_keep=True, **options
    )
    observations, _ = lean.reset(seed=0)
    asked = 0
    while lean.agents:
        assert observations and all(o["action_mask"].sum() > 1 for o in observations.values())
        asked += len(observations)
        observations, *_ = lean.step({a: first(o) for a, o in observations.items()})
    # the same choices, so the same episode; the forced ones were made without asking
    assert forced > 0 and asked > 0
    assert lean.process.decisions == full.process.decisions
    assert lean.process.metrics() == full.process.metrics()
    with pytest.raises(ScenarioError) as error:
        ParallelTargetReassignmentEnv(auto_keep=True)
    assert error.value.field == "auto_keep"
