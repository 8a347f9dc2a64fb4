"""The distributed switching protocol (thesis Algorithm 7) against the real env.

The controller is replaced by a stand-in: the leader is paused and every robot
stands still, so targets are lost only through the faults each test schedules
(or through observations a test edits).
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

import networkx as nx
import numpy as np
import pytest

import formation_env as fe
from formation_env.baselines.messages import VARIANTS, LostEdge, ProtocolConfig
from formation_env.baselines.protocol import SwitchingProtocol
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.graphs.control import control_graph
from formation_env.graphs.switching import (
    ImpossibleMonitoringTable,
    additive_update,
    reassign_targets,
)
from formation_env.world.config import ChannelConfig, Fault

FRAMES_LOST = layout.obs_index("frames_lost")
ZERO = np.zeros(3, dtype=np.float32)


def make(
    variant: str,
    *,
    faults: list[Fault] | None = None,
    loss: float = 0.0,
    latency: int = 1,
    seed: int = 0,
    scenario: str = "aibo-diamond",
    steps: int = 300,
    **params: Any,
) -> tuple[Any, SwitchingProtocol, dict[str, np.ndarray]]:
    env = fe.parallel_env(
        scenario,
        course="straight-6m",
        max_cycles=steps + 10,
        channel=ChannelConfig(latency=latency, loss=loss),
        faults=list(faults or []),
        big_loss=11,
    )
    observations, _ = env.reset(seed=seed)
    env.pause_leader(True)
    return env, SwitchingProtocol(env, variant=variant, **params), observations


def drive(
    env: Any,
    protocol: SwitchingProtocol,
    observations: dict[str, np.ndarray],
    steps: int,
    each: Callable[[int, frozenset[str]], None] | None = None,
    edit: Callable[[int, dict[str, np.ndarray]], None] | None = None,
) -> dict[str, np.ndarray]:
    for step in range(steps):
        if edit is not None:
            observations = {a: o.copy() for a, o in observations.items()}
            edit(step, observations)
        waiting = protocol.step(observations)
        if each is not None:
            each(step, waiting)
        observations, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    return observations


def view(robot: Any) -> tuple[Any, ...]:
    g = robot.graph
    return (g.leader, g.target, g.sensor)


def same(a: Any, b: Any) -> bool:
    return (a.leader, a.target, a.sensor) == (b.leader, b.target, b.sensor)


def independent_cycle(assignment: dict[str, tuple[str, str] | None]) -> bool:
    graph = nx.DiGraph([(v, e[0]) for v, e in assignment.items() if e is not None])
    return not nx.is_directed_acyclic_graph(graph)


# --------------------------------------------------------------------- dynamic
def test_dynamic_switch_matches_central_recomputation_and_is_optimal():
    env, protocol, obs = make("dynamic", faults=[Fault("dead-sensor", "Shayke", start=1.0)])
    mg = env.monitoring_multigraph
    names = env.possible_agents
    central = protocol.robots["Gavri"].graph
    table = ImpossibleMonitoringTable(update=additive_update(Fraction(1, 4)))
    before: list[Any] = [central]
    checked = 0
    edges_seen = {env.assignment["Shayke"]}

    def each(step: int, waiting: frozenset[str]) -> None:
        nonlocal central, table, checked
        if len(protocol.stats.events) == checked:
            return
        event = protocol.stats.events[checked]
        checked += 1
        assert event.initiators == ("Shayke",) and event.agreed
        lost = [names.index(n) for n in event.initiators]
        for v in lost:
            table = table.record_loss(v, central.target[v], central.sensor[v])
        central = reassign_targets(mg, central, lost, table)
        for robot in protocol.robots.values():
            assert same(robot.graph, central), robot.name
            assert robot.table == table
        assert same(central, control_graph(table.apply(mg), central.leader))
        assert protocol.graphs_agree()
        edge = env.assignment["Shayke"]
        assert edge == (names[central.target[3]], mg.sensor_name(3, central.sensor[3]))
        edges_seen.add(edge)
        before.append(central)

    drive(env, protocol, obs, 120, each)
    assert checked >= 3
    assert len(edges_seen) >= 2  # Shayke left Gavri for another target
    assert protocol.stats.disagreements == 0 and protocol.stats.cycle_steps == 0
    assert env.control_graph().legal


def test_leader_is_paused_while_it_waits_and_released_after():
    env, protocol, obs = make("dynamic", faults=[Fault("blind", "Shayke", 1.0, 1.5)])
    env.pause_leader(False)
    paused: list[tuple[bool, bool]] = []
    drive(env, protocol, obs, 40, lambda s, w: paused.append(("Gavri" in w, env.leader_paused)))
    assert protocol.stats.switches == 1
    assert all(w == p for w, p in paused)
    assert any(w for w, _ in paused) and not env.leader_paused


# ---------------------------------------------------------------------- static
def test_static_regenerates_the_same_graph_while_the_fault_lasts():
    # the thesis's bare timer (adoption off): its timing is derived below
    stuck = [Fault("stuck-pan", "Shayke", start=1.0, angle_deg=30.0)]
    env, protocol, obs = make("static", faults=stuck, adoption=False)
    initial = dict(env.assignment)
    drive(env, protocol, obs, 300)
    stats = protocol.stats
    # Derived, not fitted: the head sticks at step 10 (1.0 s); a loss is declared once
    # big_loss = 11 frames are exceeded, the switch comes timeout = 10 steps later and
    # settles when its last WAIT is delivered (latency 1 + 1); the re-taken edge
    # restarts the count, so the next loss follows big_loss + 1 + timeout steps on.
    period = 11 + 1 + 10
    assert [e.start_step for e in stats.events] == list(range(10 + 12, 300, period))
    assert all(e.step - e.start_step == 10 + 1 + 1 for e in stats.events)
    assert all(dict(e.assignment) == initial and e.agreed for e in stats.events)
    assert all(not r.table.entries for r in protocol.robots.values())
    assert all(same(r.graph, protocol.robots["Gavri"].graph) for r in protocol.robots.values())
    # dynamic switching gives up the edge the stuck pan cannot keep, and settles
    env, dynamic, obs = make("dynamic", faults=stuck, adoption=False)
    drive(env, dynamic, obs, 300)
    assert dynamic.stats.switches < stats.switches // 3
    assert env.assignment["Shayke"] != initial["Shayke"]


# ---------------------------------------------------------- leader re-selection
@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack", "centralized"])
def test_follower_without_edges_becomes_the_leader(variant):
    # in line-5-type4 r0 has one edge (to r1); losing it leaves only r0 able to lead
    env, protocol, obs = make(
        variant, scenario="line-5-type4-printed", faults=[Fault("dead-sensor", "r0", start=1.0)]
    )
    assert env.leader == "r2"
    drive(env, protocol, obs, 150)
    assert env.leader == "r0"
    assert env.control_graph().legal
    assert protocol.graphs_agree()
    assert all(r.graph.leader == 0 and r.graph.legal for r in protocol.robots.values())
    assert protocol.stats.events[-1].leader == "r0"
    assert protocol.stats.cycle_steps == 0


# ------------------------------------------------------------ acknowledged
def _ack_faults(seed: int) -> list[Fault]:
    faults = [Fault("blind", "Shayke", start=1.0, duration=3.0)]
    if seed % 2:  # a second robot loses its target at nearly the same time
        faults.append(Fault("blind", "Ubu", start=1.0 + 0.1 * (seed % 3), duration=3.0))
    return faults


def ack_bound(loss: float, latency: int) -> int:
    """Steps from the first robot stopping until no robot waits.

    Without loss: WAIT, ACK, COMMIT and one APPLIED, each ``latency + 1`` steps.
    With loss, observed maxima over 30 seeds (latency 1-3) were 28, 35 and 84
    steps at 10%, 30% and 50% loss; the bounds leave room.
    """
    return 4 * (latency + 1) if loss == 0 else {0.1: 60, 0.3: 100, 0.5: 200}[loss]


@pytest.mark.parametrize("loss", [0.0, 0.1, 0.3, 0.5])
@pytest.mark.parametrize("seed", range(6))
def test_ack_variant_never_disagrees_and_settles(loss, seed):
    latency = 1 + seed % 3
    env, protocol, obs = make(
        "dynamic-ack", faults=_ack_faults(seed), loss=loss, latency=latency, seed=seed
    )
    cycles = 0

    def each(step: int, waiting: frozenset[str]) -> None:
        nonlocal cycles
        cycles += independent_cycle(env.assignment)

    drive(env, protocol, obs, 300, each)
    stats = protocol.stats
    assert stats.switches >= 1
    assert stats.disagreements == 0 and all(e.agreed for e in stats.events)
    assert stats.cycle_steps == 0 == cycles
    assert all(e.step - e.start_step <= ack_bound(loss, latency) for e in stats.events)
    assert not any(r.waiting for r in protocol.robots.values())
    assert protocol.graphs_agree()
    epochs = {r.epoch for r in protocol.robots.values()}
    assert len(epochs) == 1
    assert all(not r.outbox for r in protocol.robots.values())


def test_ack_variant_gives_up_on_a_muted_robot():
    faults = [Fault("mute", "Poli", start=0.0), Fault("blind", "Shayke", 1.0, 1.5)]
    env, protocol, obs = make("dynamic-ack", faults=faults, give_up=40)
    drive(env, protocol, obs, 200)
    assert protocol.stats.switches == 1
    assert not any(r.waiting for r in protocol.robots.values())
    assert protocol.graphs_agree()  # the muted robot still hears the commit


# ------------------------------------------------- timeout under message loss
def _count_independently(made: tuple[Any, SwitchingProtocol, dict[str, np.ndarray]]) -> int:
    env, protocol, obs = made
    settled = differing = cycles = 0
    busy = False

    def each(step: int, waiting: frozenset[str]) -> None:
        nonlocal busy, settled, differing, cycles
        cycles += independent_cycle(env.assignment)
        if busy and not waiting:
            settled += 1
            differing += len({view(r) for r in protocol.robots.values()}) > 1
        busy = bool(waiting)

    drive(env, protocol, obs, 300, each)
    stats = protocol.stats
    assert stats.switches == settled == len(stats.events)
    assert stats.disagreements == differing == sum(not e.agreed for e in stats.events)
    assert stats.cycle_steps == cycles
    return stats.disagreements


@pytest.mark.parametrize("loss", [0.3, 0.5])
def test_dynamic_disagreements_are_counted(loss):
    total = 0
    for seed in range(6):
        faults = [*_ack_faults(seed), Fault("blind", "Poli", start=6.0, duration=4.0)]
        # with 3/4 per loss, every switch changes the graph of those who hear of it
        made = make("dynamic", faults=faults, loss=loss, seed=seed, table_step=Fraction(3, 4))
        total += _count_independently(made)
    if loss == 0.5:
        assert total > 0


# ---------------------------------------------------------------- centralized
@pytest.mark.parametrize(("coordinator", "loss"), [(None, 0.0), ("Ubu", 0.0), ("Poli", 0.3)])
def test_centralized_everyone_adopts_the_coordinators_graph(coordinator, loss):
    faults = [Fault("blind", "Shayke", start=1.0, duration=10.0)]
    env, protocol, obs = make("centralized", faults=faults, loss=loss, coordinator=coordinator)
    lead = coordinator or "Gavri"
    agreed_at_rest = []

    def each(step: int, waiting: frozenset[str]) -> None:
        if not waiting and not any(r.outbox for r in protocol.robots.values()):
            agreed_at_rest.append(protocol.graphs_agree())

    drive(env, protocol, obs, 200, each)
    assert protocol.stats.switches >= 3
    assert all(agreed_at_rest) and len(agreed_at_rest) > 50
    assert protocol.stats.disagreements == 0
    chief = protocol.robots[lead]
    assert all(same(r.graph, chief.graph) for r in protocol.robots.values())
    assert all(r.table == chief.table for r in protocol.robots.values())
    assert env.assignment["Shayke"] == (
        env.possible_agents[chief.graph.target[3]],
        "head",
    )


# --------------------------------------------------------------------- config
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("variant", "gossip"),
        ("timeout", 0),
        ("timeout", 2.5),
        ("timeout", True),
        ("retransmit", 0),
        ("give_up", -3),
        ("big_loss", -1),
        ("table_step", Fraction(0)),
        ("table_step", Fraction(3, 2)),
        ("table_step", 0.25),
        ("weight_map", 5),
        ("coordinator", ""),
    ],
)
def test_bad_config_values_name_the_field(field, value):
    with pytest.raises(ScenarioError) as info:
        ProtocolConfig(**{field: value})
    assert info.value.field == field


def test_bad_protocol_arguments_name_the_field():
    env = fe.parallel_env("aibo-diamond", channel=ChannelConfig(latency=3))
    for kwargs, field in [
        ({"timeout": 3}, "timeout"),
        ({"variant": "centralized", "coordinator": "Nobody", "timeout": 5}, "coordinator"),
        ({"speed": 3}, "speed"),
        ({"variant": "nope"}, "variant"),
    ]:
        with pytest.raises(ScenarioError) as info:
            SwitchingProtocol(env, **kwargs)
        assert info.value.field == field
    assert SwitchingProtocol(env, ProtocolConfig(variant="dynamic-ack", timeout=1)).config.timeout


def test_variants_and_defaults():
    assert VARIANTS == ("static", "dynamic", "dynamic-diagnose", "dynamic-ack", "centralized")
    c = ProtocolConfig()
    assert (c.variant, c.timeout, c.retransmit, c.give_up, c.big_loss) == (
        "dynamic",
        10,
        3,
        300,
        None,
    )
    assert c.table_step == Fraction(1, 4) and c.coordinator is None
    assert LostEdge(1, 0, 0) == (1, 0, 0)


# ---------------------------------------------------------------- determinism
@pytest.mark.parametrize("variant", VARIANTS)
def test_same_seed_same_stats(variant):
    def once() -> Any:
        env, protocol, obs = make(variant, faults=_ack_faults(1), loss=0.3, seed=7)
        drive(env, protocol, obs, 150)
        return protocol.stats, env.assignment

    assert once() == once()


def test_quiet_step_is_an_early_exit():
    _, protocol, obs = make("dynamic-ack")
    for _ in range(20):
        assert protocol.step(obs) == frozenset()
    assert protocol.stats.waiting_steps == 0 and protocol.stats.switches == 0
    assert all(r.epoch == 0 and not r.outbox for r in protocol.robots.values())


@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack"])
def test_cycles_are_measured_and_the_ack_variant_avoids_them(variant):
    # Ubu and Poli lose Gavri on the same step; with 3/4 per loss each then prefers the
    # other. Under total loss the dynamic instances never hear each other: a cycle.
    loss = 1.0 if variant == "dynamic" else 0.5
    timed = {"adoption": False} if variant in ("static", "dynamic") else {}
    env, protocol, obs = make(variant, loss=loss, table_step=Fraction(3, 4), give_up=60, **timed)
    cycles = 0

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Ubu"][FRAMES_LOST] = 12
            observations["Poli"][FRAMES_LOST] = 12

    def each(step: int, waiting: frozenset[str]) -> None:
        nonlocal cycles
        cycles += independent_cycle(env.assignment)

    drive(env, protocol, obs, 100, each, edit)
    stats = protocol.stats
    assert stats.cycle_steps == cycles
    if variant == "dynamic":
        first = stats.events[0]
        assert first.assignment["Ubu"][0] == "Poli" and first.assignment["Poli"][0] == "Ubu"
        assert not first.agreed and stats.disagreements >= 1
        # Derived, not fitted: the cycle holds from the first switch (step 5 + timeout 10)
        # until their pans, still aimed at Gavri, lose each other (big_loss + 1 = 12
        # frames) and the next switch comes timeout steps later.
        second = stats.events[1]
        assert (first.step, second.start_step, second.step) == (15, 15 + 12, 15 + 12 + 10)
        assert cycles == second.step - first.step
    else:
        assert cycles == 0 and stats.disagreements == 0 and protocol.graphs_agree()
