"""Paths of the ordered protocol variants that ordinary runs seldom take.

A robot that waits for its new target's APPLIED (its edge is *deferred*), a
switch's message reaching such a robot, and a coordinator that found no legal
graph left. Each state is reached through the real env, with faults, edited
observations, or (as message loss would) dropped copies of chosen messages.
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from test_ack_losses import _count_declarations
from test_protocol import ZERO, drive, make

import formation_env as fe
from formation_env.baselines import protocol_team
from formation_env.baselines.messages import (
    Ack,
    Applied,
    Commit,
    GraphUpdate,
    LostEdge,
    ProtocolConfig,
    Ready,
    Wait,
)
from formation_env.baselines.protocol import SwitchingProtocol
from formation_env.baselines.robot_protocol import MOVING
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.world.config import ChannelConfig, Fault

FRAMES_LOST = layout.obs_index("frames_lost")
INBOX = layout.obs_index("inbox")


def _run(
    env: Any, protocol: SwitchingProtocol, obs: dict[str, np.ndarray], steps: int
) -> list[dict[str, int]]:
    """Drive ``steps`` steps; the env's loss count of every robot after each step."""
    counts = []
    for _ in range(steps):
        protocol.step(obs)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
        counts.append({a: int(o[FRAMES_LOST]) for a, o in obs.items()})
    return counts


# ------------------------------------------------------- a deferred edge re-taken
@pytest.mark.parametrize(("variant", "blind"), [("dynamic-ack", 2.5), ("centralized", 3.0)])
def test_a_deferred_edge_of_a_relost_robot_is_retaken_when_its_target_applied(
    variant: str, blind: float
) -> None:
    """In line-5-type4 r0 follows r1, which follows the leader r2; r0's only edge is to r1.

    Both go blind at once and declare together. r0 keeps its edge (it has no
    other) but must wait for r1, affected too, to take its own: r0's edge is
    deferred until r1's APPLIED. Its own loss was part of the switch, so it then
    re-takes the unchanged edge, which restarts the env's loss count: the blind
    spell ends within ``big_loss`` steps of the re-take, so no second loss is
    declared. The APPLIED is acknowledged, so r1 stops retransmitting it.
    """
    faults = [Fault("blind", "r0", 1.0, blind), Fault("blind", "r1", 1.0, blind)]
    env, protocol, obs = make(variant, scenario="line-5-type4-printed", faults=faults)
    initial = dict(env.assignment)
    declared = _count_declarations(protocol)
    deferred: list[bool] = []  # per message r0 received: whether its edge was deferred
    r0 = protocol.robots["r0"]
    handle = r0.handle

    def noting(message: Any) -> None:
        deferred.append(r0._deferred is not None)
        handle(message)

    r0.handle = noting  # type: ignore[method-assign]
    counts = _run(env, protocol, obs, 80)
    assert any(deferred)  # r0 did wait for r1's APPLIED
    assert declared == {"r0": 1, "r1": 1, "r2": 0, "r3": 0, "r4": 0}
    stats = protocol.stats
    assert stats.switches == 1 and sorted(stats.events[0].initiators) == ["r0", "r1"]
    assert dict(env.assignment) == initial  # both re-took the edges they had lost
    peak = max(c["r0"] for c in counts)
    assert peak > 11 and counts[-1]["r0"] == 0
    assert protocol.graphs_agree() and not any(r.waiting for r in protocol.robots.values())
    assert not any(r.outbox for r in protocol.robots.values()) and not protocol.active


def _recording(env: Any, protocol: SwitchingProtocol) -> list[tuple[int, str, Any]]:
    """Wrap ``env.broadcast``: every payload sent, with its step and sender."""
    sent: list[tuple[int, str, Any]] = []
    broadcast = env.broadcast

    def record(sender: str, payload: Any) -> None:
        sent.append((protocol._team.step, sender, payload))
        broadcast(sender, payload)

    env.broadcast = record
    return sent


# ------------------------------------------------------------- retransmission
def _muted_poli() -> tuple[SwitchingProtocol, list[tuple[int, Any]], list[bool]]:
    """Poli is muted (it hears everything, nobody hears it); Shayke goes blind. Every
    payload sent with its step, and per step whether the protocol was active."""
    faults = [Fault("mute", "Poli", start=0.0), Fault("blind", "Shayke", 1.0, 1.5)]
    env, protocol, obs = make("dynamic-ack", faults=faults, retransmit=4, give_up=30)
    sent = _recording(env, protocol)
    active = []
    for _ in range(110):
        protocol.step(obs)
        active.append(protocol.active)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    return protocol, [(step, payload) for step, _, payload in sent], active


def test_an_unacknowledged_wait_is_retransmitted_every_retransmit_steps_until_give_up() -> None:
    """Poli never acknowledges Shayke's WAIT: Shayke sends it to Poli alone every
    ``retransmit`` steps after the first broadcast, until ``give_up``."""
    protocol, sent, _ = _muted_poli()
    waits = [(step, p) for step, p in sent if isinstance(p, Wait)]
    first = waits[0][0]
    assert [step - first for step, _ in waits] == list(range(0, 30, 4))
    assert all(p.sender == "Shayke" for _, p in waits)
    assert all(p.to == frozenset({"Poli"}) for _, p in waits[1:])
    assert protocol.stats.switches == 1 and protocol.graphs_agree()
    # a robot answers the copies meant for it, and only those: Gavri and Ubu the first
    # broadcast, Poli (whose answers are lost) every copy
    acks = [p.sender for _, p in sent if isinstance(p, Ack) and (p.kind, p.epoch) == ("wait", 0)]
    assert sorted(acks) == sorted(["Gavri", "Ubu"] + ["Poli"] * len(waits))


def test_a_commit_is_retransmitted_to_a_silent_robot_after_every_robot_moved_on() -> None:
    """Poli hears Shayke's COMMIT but its acknowledgement is lost: once every robot moves
    again, Shayke still sends the COMMIT to Poli every ``retransmit`` steps until
    ``give_up``, and the protocol stays active (it has messages to send) until then."""
    protocol, sent, active = _muted_poli()
    commits = [(step, p) for step, p in sent if isinstance(p, Commit)]
    first = commits[0][0]
    assert [step - first for step, _ in commits] == list(range(0, 30, 4))
    assert all(p.to == frozenset({"Poli"}) for _, p in commits[1:])
    event = protocol.stats.events[0]
    assert event.step < commits[-1][0]  # the robots moved on before the last copy
    assert all(active[first : first + 30]) and not any(active[first + 31 :])
    assert protocol.graphs_agree() and not any(r.waiting for r in protocol.robots.values())


# ------------------------------------------------- centralized: the whole graph
def _heavier(weight: Fraction, entry: Fraction) -> Fraction | None:
    """A weight map other than the default: each quarter of an entry adds the base weight."""
    return None if entry >= 1 else weight * (1 + 4 * entry)


def _costs(robot: Any) -> tuple[Any, ...]:
    g = robot.graph
    return (g.leader, g.target, g.sensor, g.weight, g.path_cost, g.hops, g.problems)


def test_centralized_robots_hold_the_coordinators_graph_costs_and_table_whole() -> None:
    """The robots adopt the coordinator's graph with its costs (weights and path costs on
    the multi-graph re-weighted by the table, with the configured weight map) and its
    table: same entries, and it weighs edges and records a loss as the coordinator's."""
    faults = [Fault("blind", "Shayke", start=1.0, duration=10.0)]
    env, protocol, obs = make("centralized", faults=faults, weight_map=_heavier)
    _run(env, protocol, obs, 200)
    assert protocol.stats.switches >= 3 and not protocol.active
    chief = protocol.robots["Gavri"]
    mg = env.monitoring_multigraph
    target, sensor = chief.graph.target[3], chief.graph.sensor[3]
    assert target is not None and sensor is not None
    assert chief.table.entry(3, target, sensor) > 0  # Shayke's edge costs more than its base
    assert chief.graph.weight_units[3] != mg.weight[mg.find_edge(3, target, sensor)]
    weights = np.asarray(chief.table.apply(mg).weight)
    for robot in protocol.robots.values():
        assert _costs(robot) == _costs(chief), robot.name
        assert robot.table == chief.table
        assert np.array_equal(np.asarray(robot.table.apply(mg).weight), weights)
        assert robot.table.record_loss(3, 1, 0) == chief.table.record_loss(3, 1, 0)


# ----------------------------------------- centralized: no legal graph was left
def test_centralized_robots_adopt_the_kept_graph_when_no_legal_graph_is_left() -> None:
    """With a table step of 1 a loss removes the edge. r0 and r4 lose their sensors: r0,
    whose only edge is gone, becomes the leader and r4 takes its last edge, to r3 with
    s7; once that is gone too no robot can lead a legal graph, so the coordinator keeps
    its graph, with an edge its table has removed. The others adopt that graph as it is
    (not the table's re-weighted view of it, which lacks r4's edge)."""
    faults = [Fault("dead-sensor", "r0", start=1.0), Fault("dead-sensor", "r4", start=1.0)]
    env, protocol, obs = make(
        "centralized", scenario="line-5-type4-printed", faults=faults, table_step=Fraction(1)
    )
    chief = protocol.robots["r2"]  # the coordinator: the leader at reset
    at_rest: list[bool] = []

    def each(step: int, waiting: frozenset[str]) -> None:
        if not waiting and not protocol.active:
            at_rest.append(all(_costs(r) == _costs(chief) for r in protocol.robots.values()))

    drive(env, protocol, obs, 85, each)
    assert len(protocol.stats.events) >= 2 and all(e.agreed for e in protocol.stats.events)
    assert at_rest and all(at_rest)
    g = chief.graph
    assert (g.leader, g.target, g.sensor[4]) == (0, (None, 0, 1, 2, 3), 6)
    assert chief.table.entry(4, 3, 6) == 1 and chief.table.entry(0, 1, 2) == 1  # removed
    assert env.assignment["r4"] == ("r3", "s7") and env.leader == "r0"
    for robot in protocol.robots.values():
        assert robot.table == chief.table and robot.graph.legal, robot.name


# ---------------------------------------- the next switch reaches a deferred edge
def _deferred_hears_the_next_switch(variant: str) -> None:
    """Two robots of a line lose their targets together; the one that follows the other
    (``late``, whose only edge that is) keeps its edge and defers it to its target's
    APPLIED, and every copy
    of that APPLIED is lost. It is still deferred when the next switch (a loss of
    ``other``) reaches it: it first re-takes its deferred edge (its own loss was part of
    that switch, so the env's loss count restarts: its blind spell ends within
    ``big_loss`` steps of the re-take and it declares nothing more), then switches with
    the others. ``centralized``: the coordinator r2 publishes the next graph once it gives
    up on the deferred robot's acknowledgement. ``dynamic-ack``: the deferred robot got
    the first COMMIT late (its first copies were lost), after ``other`` had declared,
    so ``other`` gives up on its acknowledgement and commits without it."""
    give_up = 30
    # the leader r2 between r0 -> r1 and r3 -> r4; r0 (line), r4 (column) have one edge each
    if variant == "centralized":  # r0 defers; the coordinator r2 drives the switches
        scenario, late, early, other, at = "line-5-type4-printed", "r0", "r1", "r3", 45
    else:  # r4 defers: r3 (the smaller id) commits the first switch
        scenario, late, early, other, at = "column-5-type4", "r4", "r3", "r1", 32
    faults = [Fault("blind", late, 1.0, 6.0), Fault("blind", early, 1.0, 2.5)]
    env, protocol, obs = make(variant, scenario=scenario, faults=faults, give_up=give_up)
    initial = env.assignment[late]
    declared = _count_declarations(protocol)
    robot = protocol.robots[late]
    handle = robot.handle
    first_copy = {"graph": True}
    heard: list[tuple[str, int, bool]] = []  # kind, epoch, deferred when it arrived

    def lossy(message: Any) -> None:
        p, step = message.payload, protocol._team.step
        if isinstance(p, Applied):
            return
        if isinstance(p, GraphUpdate) and p.epoch == 1 and first_copy["graph"]:
            first_copy["graph"] = False
            return
        if isinstance(p, Commit) and p.epoch == 0 and step < 40:
            return
        if isinstance(p, GraphUpdate | Commit):
            heard.append((type(p).__name__, p.epoch, robot._deferred is not None))
        handle(message)

    robot.handle = lossy  # type: ignore[method-assign]
    first_sent: dict[tuple[str, int], int] = {}  # (kind, epoch) -> step of its first copy
    broadcast = env.broadcast

    def record(sender: str, payload: Any) -> None:
        if not isinstance(payload, Ack):
            first_sent.setdefault((type(payload).__name__, payload.epoch), protocol._team.step)
        broadcast(sender, payload)

    env.broadcast = record
    for step in range(110):
        obs = {a: o.copy() for a, o in obs.items()}
        if step == at:
            obs[other][FRAMES_LOST] = 12
        protocol.step(obs)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    if variant == "centralized":
        assert ("GraphUpdate", 2, True) in heard
        # no next graph before the last is held by all: r0 never acknowledged graph 1
        assert first_sent[("GraphUpdate", 2)] - first_sent[("GraphUpdate", 1)] == give_up
    else:
        assert ("Commit", 1, True) in heard
        # r1 committed only once it gave up on r4's acknowledgement of its WAIT
        assert first_sent[("Commit", 1)] - first_sent[("Wait", 1)] == give_up
    assert declared == {n: int(n in (late, early, other)) for n in protocol.robots}
    assert sorted(protocol.stats.events[0].initiators) == sorted([late, early, other])
    assert all(e.agreed for e in protocol.stats.events) and protocol.graphs_agree()
    tables = [r.table for r in protocol.robots.values()]
    assert all(t == tables[0] for t in tables) and sum(tables[0].entries.values()) > 0
    assert not any(r.waiting or r.outbox for r in protocol.robots.values())
    assert len({r.epoch for r in protocol.robots.values()}) == 1
    assert env.assignment[late] == initial  # it re-took the edge it had lost


def test_centralized_a_graph_reaching_a_deferred_edge_has_it_retaken_first() -> None:
    _deferred_hears_the_next_switch("centralized")


def test_ack_a_commit_reaching_a_deferred_edge_has_it_retaken_first() -> None:
    _deferred_hears_the_next_switch("dynamic-ack")


# ------------------------------------------------------------------ busy steps
@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack"])
def test_a_busy_step_asks_only_the_robots_flagged_with_mail(variant: str) -> None:
    """``busy_step``'s caller vouches for the inboxes it flags empty: those robots are
    not asked for messages, which wait in their inboxes for a step that reads them."""
    env, protocol, obs = make(variant)
    others = frozenset({"Gavri", "Ubu", "Poli"})
    env.broadcast("Shayke", Wait(0, "Shayke", LostEdge(3, 0, 0), others))
    for _ in range(5):
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
        if obs["Gavri"][INBOX] > 0:
            break
    assert all(obs[name][INBOX] > 0 for name in others)
    none = [False] * 4
    assert protocol.busy_step(none, none) == []  # nobody read the WAIT
    assert not any(r.waiting or r.pending for r in protocol.robots.values())
    assert protocol.busy_step(none, [True, False, True, False]) == [0, 2]
    assert protocol.busy_step(none, [True] * 4) == [0, 1, 2]  # Ubu's copy was still there
    assert set(protocol.robots["Ubu"].pending) == {"Shayke"}


# ------------------------------------------------- a deferred edge given up on
@pytest.mark.parametrize(("variant", "blind"), [("dynamic-ack", 5.0), ("centralized", 6.0)])
def test_a_deferred_edge_is_taken_after_give_up_when_no_applied_comes(
    variant: str, blind: float
) -> None:
    """As in the first test r0 defers its edge to r1's APPLIED, but every copy of it is
    lost: after ``give_up`` steps r0 stops waiting and takes its edge all the same,
    re-taking it (its own loss was part of the switch), so the env's loss count restarts
    and the blind spell, ending within ``big_loss`` steps of that, costs no second loss."""
    give_up = 30
    faults = [Fault("blind", "r0", 1.0, blind), Fault("blind", "r1", 1.0, 2.5)]
    env, protocol, obs = make(
        variant, scenario="line-5-type4-printed", faults=faults, give_up=give_up
    )
    initial = dict(env.assignment)
    declared = _count_declarations(protocol)
    r0 = protocol.robots["r0"]
    handle = r0.handle
    deferred_steps: list[int] = []

    def lossy(message: Any) -> None:
        if not isinstance(message.payload, Applied):
            handle(message)

    r0.handle = lossy  # type: ignore[method-assign]
    for step in range(100):
        protocol.step(obs)
        if r0._deferred is not None:
            deferred_steps.append(step)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    assert len(deferred_steps) == give_up  # from the switch until it gave up
    assert declared == {"r0": 1, "r1": 1, "r2": 0, "r3": 0, "r4": 0}
    assert dict(env.assignment) == initial
    assert protocol.stats.switches == 1 and protocol.graphs_agree()
    assert not any(r.waiting for r in protocol.robots.values())


# ------------------------------------------------ centralized acknowledgements
def test_centralized_each_robot_acknowledges_the_graph_once_it_holds_its_edge() -> None:
    """Every robot acknowledges the coordinator's graph as soon as it holds its edge, so
    with ``retransmit`` longer than a round trip the graph goes out once, and the switch
    settles when the last acknowledgement is in (no robot waits for a second copy)."""
    env, protocol, obs = make(
        "centralized", faults=[Fault("blind", "Shayke", 1.0, 1.5)], retransmit=6
    )
    sent = _recording(env, protocol)
    _run(env, protocol, obs, 60)
    graphs = [(step, p) for step, _, p in sent if isinstance(p, GraphUpdate)]
    assert len(graphs) == 1
    published = graphs[0][0]
    (wait,) = [step for step, s, p in sent if isinstance(p, Wait)]
    assert published == wait + 2 + 10  # delivered (latency 1), then the timeout
    acks = [(step, s, p) for step, s, p in sent if isinstance(p, Ack) and p.kind == "graph"]
    # one acknowledgement from each other robot, for the graph's epoch, to the coordinator
    assert sorted(s for _, s, _ in acks) == ["Poli", "Shayke", "Ubu"]
    assert all((p.epoch, p.to) == (1, "Gavri") for _, _, p in acks)
    assert all(step == published + 2 for step, _, _ in acks)  # on delivery (latency 1)
    (event,) = protocol.stats.events
    assert event.step == published + 4 and event.agreed  # once the acknowledgements are in
    assert not any(isinstance(p, Ack) and p.kind == "graph" for _, s, p in sent if s == "Gavri")


# ------------------------------------------- dynamic-ack: a loss known from an ack
def test_ack_an_initiator_learns_a_loss_from_its_acknowledgement_alone() -> None:
    """Ubu and Poli lose Gavri on the same step, and every copy of Poli's WAIT to Ubu is
    lost. Ubu learns Poli's loss from Poli's acknowledgement of Ubu's WAIT (it carries
    the edge Poli lost), so Ubu's COMMIT holds both losses and every table records both.
    Poli stops sending its WAIT, never acknowledged by Ubu, once it has switched."""
    env, protocol, obs = make("dynamic-ack")
    sent = _recording(env, protocol)
    ubu, poli = protocol.robots["Ubu"], protocol.robots["Poli"]
    handle = ubu.handle

    def lossy(message: Any) -> None:
        if not (isinstance(message.payload, Wait) and message.payload.sender == "Poli"):
            handle(message)

    ubu.handle = lossy  # type: ignore[method-assign]
    switched_at = None
    for step in range(60):
        obs = {a: o.copy() for a, o in obs.items()}
        if step == 5:
            obs["Ubu"][FRAMES_LOST] = obs["Poli"][FRAMES_LOST] = 12
        protocol.step(obs)
        if switched_at is None and poli.epoch == 1:
            switched_at = step
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    lost = (LostEdge(1, 0, 0), LostEdge(2, 0, 0))
    acks = [p for _, s, p in sent if s == "Poli" and isinstance(p, Ack) and p.to == "Ubu"]
    assert any(p.kind == "wait" and p.edge == lost[1] for p in acks)
    commits = [p for _, s, p in sent if isinstance(p, Commit)]
    assert commits and all(p.sender == "Ubu" and p.losses == lost for p in commits)
    for robot in protocol.robots.values():
        assert robot.epoch == 1 and not robot.waiting
        assert {k for k, v in robot.table.entries.items() if v} == set(lost)
    assert switched_at is not None
    assert not [
        step for step, s, p in sent if s == "Poli" and isinstance(p, Wait) and step > switched_at
    ]
    assert protocol.stats.switches == 1 and protocol.graphs_agree()


def test_ack_a_loss_known_from_its_wait_alone_is_committed_after_give_up() -> None:
    """Ubu and Poli lose Gavri on the same step, and every acknowledgement Poli sends Ubu
    is lost. Ubu gives up on Poli after ``give_up`` steps and commits with the loss it
    knows from Poli's WAIT: both losses reach every table."""
    env, protocol, obs = make("dynamic-ack", give_up=20)
    sent = _recording(env, protocol)
    ubu = protocol.robots["Ubu"]
    handle = ubu.handle

    def lossy(message: Any) -> None:
        if not (isinstance(message.payload, Ack) and message.payload.sender == "Poli"):
            handle(message)

    ubu.handle = lossy  # type: ignore[method-assign]

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Ubu"][FRAMES_LOST] = observations["Poli"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 60, edit=edit)
    lost = (LostEdge(1, 0, 0), LostEdge(2, 0, 0))
    commits = [(step, p) for step, _, p in sent if isinstance(p, Commit)]
    assert commits and all(p.sender == "Ubu" and p.losses == lost for _, p in commits)
    assert commits[0][0] == 5 + 20  # once Ubu gave up on Poli's acknowledgement
    for robot in protocol.robots.values():
        assert {k for k, v in robot.table.entries.items() if v} == set(lost), robot.name
    assert protocol.stats.disagreements == 0 and protocol.graphs_agree()


def test_ack_a_late_wait_is_answered_with_the_receivers_loss_of_that_switch() -> None:
    """A copy of a WAIT of switch 0 reaching robots at epoch 1 is acknowledged with the
    edge each lost in switch 0 (Shayke's, to Gavri over its head), or none."""
    env, protocol, obs = make("dynamic-ack")
    sent = _recording(env, protocol)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Shayke"][FRAMES_LOST] = 12

    obs = drive(env, protocol, obs, 40, edit=edit)
    assert all(r.epoch == 1 and not r.waiting for r in protocol.robots.values())
    env.broadcast("Poli", Wait(0, "Poli", LostEdge(2, 0, 0), frozenset({"Shayke", "Ubu"})))
    _run(env, protocol, obs, 6)
    late = {
        s: p.edge
        for _, s, p in sent
        if isinstance(p, Ack) and (p.kind, p.epoch, p.to) == ("wait", 0, "Poli")
    }
    assert late == {"Shayke": LostEdge(3, 0, 0), "Ubu": None}


# ------------------------------------------------------- APPLIED lost or early
@pytest.mark.parametrize(
    ("variant", "lose"),
    [("dynamic-ack", "first APPLIED"), ("centralized", "first graph")],
)
def test_a_follower_takes_its_edge_on_a_retransmitted_or_early_applied(
    variant: str, lose: str
) -> None:
    """r0 and r1 of line-5-type4 lose their targets together and r0's edge waits for
    r1's APPLIED. If r0 misses the first APPLIED it takes its edge on the retransmitted
    copy, ``retransmit`` steps later. If it misses the first copy of the graph, r1's
    APPLIED comes before the graph does, and r0 takes its edge on the graph at once."""
    faults = [Fault("blind", "r0", 1.0, 3.0), Fault("blind", "r1", 1.0, 2.5)]
    env, protocol, obs = make(variant, scenario="line-5-type4-printed", faults=faults)
    declared = _count_declarations(protocol)
    r0 = protocol.robots["r0"]
    handle = r0.handle
    missed: list[Any] = []

    def lossy(message: Any) -> None:
        p = message.payload
        wanted = Applied if lose == "first APPLIED" else GraphUpdate
        if isinstance(p, wanted) and not missed:
            missed.append(p)
            return
        handle(message)

    r0.handle = lossy  # type: ignore[method-assign]
    deferred = []
    for _ in range(60):
        protocol.step(obs)
        deferred.append(r0._deferred is not None)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    assert missed
    if lose == "first APPLIED":
        assert sum(deferred) == 4 + 3  # the first copy's wait, then one retransmission
    else:
        assert not any(deferred)
    assert declared == {"r0": 1, "r1": 1, "r2": 0, "r3": 0, "r4": 0}
    assert protocol.stats.switches == 1 and protocol.graphs_agree()
    assert not any(r.waiting or r.outbox for r in protocol.robots.values())


# --------------------------------------------------------- shared results
@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack"])
def test_robots_that_saw_the_same_losses_share_one_table_and_graph(variant: str) -> None:
    """Instances that start a switch from the same graph and table and know the same
    losses get the same result objects (the team computes the switch once)."""
    timed = {"adoption": False} if variant in ("static", "dynamic") else {}
    env, protocol, obs = make(variant, **timed)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step in (5, 40):
            observations["Shayke"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 80, edit=edit)
    robots = list(protocol.robots.values())
    assert protocol.stats.switches == 2 and all(r.epoch == 2 for r in robots)
    assert sum(robots[0].table.entries.values()) == Fraction(2, 4)
    assert all(r.table is robots[0].table and r.graph is robots[0].graph for r in robots)


# ------------------------------------------------------ loss counts kept
@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack", "centralized"])
def test_a_switch_that_keeps_a_robots_edge_keeps_its_loss_count(variant: str) -> None:
    """Only a robot whose own loss was part of a switch re-takes an unchanged edge. Ubu
    goes blind while Shayke's switch is under way, keeps its edge, and its loss count
    runs on through the switch (one more frame each step) until its spell ends."""
    faults = [Fault("blind", "Shayke", 1.0, 1.5), Fault("blind", "Ubu", 2.7, 1.0)]
    env, protocol, obs = make(variant, faults=faults)
    initial = env.assignment["Ubu"]
    counts = _run(env, protocol, obs, 60)
    ubu = [c["Ubu"] for c in counts]
    start = next(i for i in range(len(ubu) - 1) if ubu[i : i + 2] == [1, 2])  # not noise
    spell = ubu[start : start + 10]
    assert spell == list(range(1, 11)), ubu
    (event,) = protocol.stats.events
    assert event.initiators == ("Shayke",)
    # Ubu stopped for the switch and moved on (taking its edge) within its spell
    assert start <= protocol.robots["Ubu"].resumed_at < start + 10
    assert env.assignment["Ubu"] == initial


@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack"])
def test_a_quiet_step_reads_a_single_message(variant: str) -> None:
    """No switch is under way and nobody is lost, but a robot's inbox holds a message (a
    WAIT, one for each receiver): the step reads it, so the receivers stop at once."""
    env, protocol, obs = make(variant)
    others = frozenset({"Gavri", "Ubu", "Poli"})
    env.broadcast("Shayke", Wait(0, "Shayke", LostEdge(3, 0, 0), others))
    for _ in range(5):
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
        if obs["Gavri"][INBOX] > 0:
            break
    assert [obs[name][INBOX] for name in sorted(others)] == [1, 1, 1]
    assert not protocol.active
    assert protocol.step(obs) == others
    assert all(set(protocol.robots[name].pending) == {"Shayke"} for name in others)


# -------------------------------------------------------------- configuration
def test_the_protocol_runs_with_the_config_given_and_its_overrides() -> None:
    env, _, _ = make("dynamic")
    config = ProtocolConfig(variant="dynamic-ack", timeout=4, retransmit=2, give_up=50)
    assert SwitchingProtocol(env, config).config == config
    changed = SwitchingProtocol(env, config, give_up=7, coordinator="Ubu").config
    assert changed == dataclasses.replace(config, give_up=7, coordinator="Ubu")
    assert SwitchingProtocol(env, config, big_loss=5).big_loss == 5


# --------------------------------------- dynamic-ack: the reset leader loses too
def test_ack_the_reset_leader_collects_acknowledgements_once_it_follows() -> None:
    """In line-5-type4 r0 loses its only edge (a table step of 1 removes it) and takes the
    lead from r2, which now follows r1. Then r2 and r3 lose their targets on the same
    step. r2, the leader at reset, is a robot like any other in ``dynamic-ack``: its WAIT
    is retransmitted until acknowledged and it decides only on every acknowledgement, so
    the switch holds both losses and every table records both."""
    faults = [Fault("dead-sensor", "r0", start=1.0)]
    env, protocol, obs = make(
        "dynamic-ack", scenario="line-5-type4-printed", faults=faults, table_step=Fraction(1)
    )
    sent = _recording(env, protocol)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 60:
            observations["r2"][FRAMES_LOST] = observations["r3"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 100, edit=edit)
    first, second = protocol.stats.events
    assert first.leader == "r0" and sorted(second.initiators) == ["r2", "r3"]
    commits = {(p.epoch, p.losses) for _, _, p in sent if isinstance(p, Commit)}
    lost = (LostEdge(2, 1, 5), LostEdge(3, 2, 5))
    assert commits == {(0, (LostEdge(0, 1, 2),)), (1, lost)}
    for robot in protocol.robots.values():
        assert all(robot.table.entry(*edge) == 1 for edge in lost), robot.name
    assert protocol.stats.disagreements == 0 and protocol.graphs_agree()


# ---------------------------------------------------- timeout variants' traffic
@pytest.mark.parametrize("variant", ["static", "dynamic"])
def test_timeout_variants_send_each_wait_once_and_nothing_else(variant: str) -> None:
    """Nothing is acknowledged in the timeout variants: with the thesis's bare timer every
    message is a WAIT, sent once, even in switches that re-select the leader (every robot
    affected); with adoption each robot also reports READY once per switch it computed."""
    faults = [Fault("dead-sensor", "r0", start=1.0), Fault("blind", "r3", 1.0, 3.0)]
    env, protocol, obs = make(
        variant, scenario="line-5-type4-printed", faults=faults, adoption=False
    )
    sent = _recording(env, protocol)
    _run(env, protocol, obs, 150)
    assert protocol.stats.switches >= 2
    if variant == "dynamic":
        assert env.leader == "r0" and set(protocol.stats.events[-1].affected) == set(env.agents)
    assert sent and all(isinstance(p, Wait) for _, _, p in sent)
    copies = [(p.sender, p.epoch, step) for step, _, p in sent]
    assert len({(s, e) for s, e, _ in copies}) == len(copies)  # one copy each
    assert not any(r.outbox for r in protocol.robots.values())
    env, protocol, obs = make(
        variant, scenario="line-5-type4-printed", faults=faults, adoption=True
    )
    sent = _recording(env, protocol)
    _run(env, protocol, obs, 150)
    ready = [(p.sender, p.epoch) for _, _, p in sent if isinstance(p, Ready)]
    assert all(isinstance(p, Wait | Ready) for _, _, p in sent)
    assert ready and len(set(ready)) == len(ready)  # one report per robot and switch
    assert not any(r.outbox for r in protocol.robots.values())


# ------------------------------------------------- centralized: lost WAITs, mute
def test_centralized_a_wait_reaches_the_coordinator_on_a_retransmitted_copy() -> None:
    """The first copy of Shayke's WAIT never reaches the coordinator; the copy sent
    ``retransmit`` steps later does, and the coordinator publishes ``timeout`` after it."""
    env, protocol, obs = make("centralized", faults=[Fault("blind", "Shayke", 1.0, 1.5)])
    sent = _recording(env, protocol)
    gavri = protocol.robots["Gavri"]
    handle = gavri.handle
    missed: list[Any] = []

    def lossy(message: Any) -> None:
        if isinstance(message.payload, Wait) and not missed:
            missed.append(message.payload)
            return
        handle(message)

    gavri.handle = lossy  # type: ignore[method-assign]
    _run(env, protocol, obs, 60)
    waits = [step for step, _, p in sent if isinstance(p, Wait)]
    graphs = [step for step, _, p in sent if isinstance(p, GraphUpdate)]
    assert missed and waits[1] - waits[0] == 3  # (a third copy crosses the acknowledgement)
    assert graphs[0] == waits[1] + 2 + 10
    (event,) = protocol.stats.events
    assert event.initiators == ("Shayke",) and event.agreed


def test_centralized_a_muted_coordinator_leaves_the_team_waiting_twice_give_up() -> None:
    """Nobody hears the coordinator: the robots that stopped for Shayke's loss wait
    ``2 * give_up`` steps for a graph that never comes, then move on unchanged."""
    give_up = 20
    faults = [Fault("mute", "Gavri", start=0.0), Fault("blind", "Shayke", 1.0, 1.5)]
    env, protocol, obs = make("centralized", faults=faults, give_up=give_up)
    initial = dict(env.assignment)
    waited = dict.fromkeys(env.agents, 0)

    def each(step: int, waiting: frozenset[str]) -> None:
        for name in waiting:
            waited[name] += 1

    drive(env, protocol, obs, 100, each)
    assert all(waited[name] == 2 * give_up for name in ("Ubu", "Poli", "Shayke")), waited
    assert protocol.stats.waiting_steps == sum(waited.values())  # robot-steps spent waiting
    assert dict(env.assignment) == initial
    assert not any(r.waiting for r in protocol.robots.values())


def test_bad_protocol_arguments_are_refused_with_what_would_do() -> None:
    env = fe.parallel_env("aibo-diamond", channel=ChannelConfig(latency=3))
    fields = sorted(f.name for f in dataclasses.fields(ProtocolConfig))
    robots = env.possible_agents
    cases: list[tuple[dict[str, Any], str]] = [
        ({"timeout": 3}, "timeout: must exceed the channel latency (3 steps), got 3"),
        ({"speed": 3}, f"speed: unknown protocol parameter; parameters are {fields}"),
        (
            {"timeout": 5, "coordinator": "Nobody"},
            f"coordinator: no robot is called 'Nobody'; robots are {robots}",
        ),
    ]
    for kwargs, message in cases:
        with pytest.raises(ScenarioError) as info:
            SwitchingProtocol(env, **kwargs)
        assert str(info.value) == message


@pytest.mark.parametrize("variant", ["dynamic", "dynamic-ack", "centralized"])
def test_every_instance_starts_moving_with_nothing_pending(variant: str) -> None:
    _, protocol, _ = make(variant)
    for robot in protocol.robots.values():
        assert robot.state == MOVING and not robot.waiting and robot.epoch == 0
        assert robot.pending == {} and robot.outbox == {}
        assert robot.timer is None and robot.late is None
    assert protocol.active is False and protocol.big_loss == 11  # the env's


@pytest.mark.parametrize("step", [0, 1])
def test_a_loss_is_declared_on_the_step_it_is_first_seen(step: int) -> None:
    env, protocol, obs = make("dynamic-ack")

    def edit(now: int, observations: dict[str, np.ndarray]) -> None:
        if now == step:
            observations["Shayke"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 30, edit=edit)
    (event,) = protocol.stats.events
    assert (event.start_step, event.initiators) == (step, ("Shayke",))


def test_a_loss_seen_while_waiting_in_the_first_steps_is_declared_later() -> None:
    """Shayke's loss at step 0 stops Ubu from step 2 on; Ubu's own loss at step 3 is
    seen while it waits, declared once it moves again, and recorded by every table."""
    env, protocol, obs = make("dynamic-ack")

    def edit(now: int, observations: dict[str, np.ndarray]) -> None:
        if now == 0:
            observations["Shayke"][FRAMES_LOST] = 12
        if now == 3:
            observations["Ubu"][FRAMES_LOST] = 12

    waiting: list[frozenset[str]] = []
    drive(env, protocol, obs, 60, lambda now, w: waiting.append(w), edit)
    assert "Ubu" in waiting[2]  # it waits when its loss is seen
    assert [n for e in protocol.stats.events for n in e.initiators] == ["Shayke", "Ubu"]
    # one stretch of waiting, two recomputations: the affected robots of both
    (event,) = protocol.stats.events
    assert event.affected == ("Ubu", "Shayke")
    for robot in protocol.robots.values():
        assert dict(robot.table.entries) == {(3, 0, 0): Fraction(1, 4), (1, 0, 0): Fraction(1, 4)}


def test_the_reassignment_memo_given_is_used_and_starts_afresh_when_full() -> None:
    """A memo passed as ``reassign_memo`` holds the team's Algorithm 9 results; one that
    holds ``_MEMO_SIZE`` entries is dropped before the next is added."""
    memo: dict[Any, Any] = {("earlier", i): None for i in range(protocol_team._MEMO_SIZE)}
    env, protocol, obs = make("dynamic", reassign_memo=memo)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Shayke"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 30, edit=edit)
    assert protocol.stats.switches == 1
    (graph,) = memo.values()
    assert all(r.graph is graph for r in protocol.robots.values())


def test_centralized_the_configured_coordinator_collects_and_publishes() -> None:
    """With ``coordinator="Poli"`` (not the leader) Poli collects Shayke's WAIT and alone
    publishes the graph, which the others acknowledge to it."""
    faults = [Fault("blind", "Shayke", 1.0, 1.5)]
    env, protocol, obs = make("centralized", faults=faults, coordinator="Poli")
    sent = _recording(env, protocol)
    _run(env, protocol, obs, 60)
    graphs = [(s, p) for _, s, p in sent if isinstance(p, GraphUpdate)]
    assert graphs and all(s == p.sender == "Poli" for s, p in graphs)
    acks = {(s, p.to) for _, s, p in sent if isinstance(p, Ack) and p.kind == "graph"}
    assert acks == {("Gavri", "Poli"), ("Ubu", "Poli"), ("Shayke", "Poli")}
    assert protocol.stats.switches == 1 and protocol.graphs_agree()


def test_a_stretch_of_waiting_without_recomputation_is_no_switch() -> None:
    """A WAIT no instance sent (injected, as from Shayke) stops the others; no COMMIT
    follows, so they move on unchanged after ``2 * give_up`` steps. No instance
    recomputed: the stretch is not counted as a switch, before or after a real one."""
    give_up = 10
    env, protocol, obs = make("dynamic-ack", give_up=give_up)
    others = frozenset({"Gavri", "Ubu", "Poli"})

    def stray(epoch: int) -> None:
        nonlocal obs
        waited = protocol.stats.waiting_steps
        env.broadcast("Shayke", Wait(epoch, "Shayke", LostEdge(3, 0, 0), others))
        obs = drive(env, protocol, obs, 30)
        assert protocol.stats.waiting_steps - waited == 3 * 2 * give_up
        assert not any(r.waiting for r in protocol.robots.values())

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Shayke"][FRAMES_LOST] = 12

    stray(0)
    assert protocol.stats.switches == 0 and not protocol.stats.events
    obs = drive(env, protocol, obs, 30, edit=edit)
    assert protocol.stats.switches == 1
    stray(1)
    assert protocol.stats.switches == 1 and len(protocol.stats.events) == 1


def test_centralized_a_loss_is_judged_before_the_steps_graph_moves_the_robot_on() -> None:
    """Ubu misses Shayke's WAIT and keeps moving. On the step the coordinator's graph
    reaches it, its observation shows a loss of the edge it still holds: the loss is
    judged on that edge, before the graph moves it on, so Ubu declares it."""
    env, protocol, obs = make("centralized", faults=[Fault("blind", "Shayke", 1.0, 1.5)])
    sent = _recording(env, protocol)
    ubu = protocol.robots["Ubu"]
    handle = ubu.handle

    def lossy(message: Any) -> None:
        if not isinstance(message.payload, Wait):
            handle(message)

    ubu.handle = lossy  # type: ignore[method-assign]
    declared = _count_declarations(protocol)
    pulse = None
    for step in range(40):
        obs = {a: o.copy() for a, o in obs.items()}
        if step == pulse:
            assert not ubu.waiting and ubu.epoch == 0
            obs["Ubu"][FRAMES_LOST] = 12
        protocol.step(obs)
        if pulse is None and any(isinstance(p, GraphUpdate) for _, _, p in sent):
            pulse = step + 2  # the graph reaches Ubu then (latency 1)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    assert pulse is not None and ubu.epoch == 1
    assert declared["Ubu"] == 1
    assert [(s, p.epoch) for step, s, p in sent if isinstance(p, Wait) and step == pulse] == [
        ("Ubu", 0)
    ]
