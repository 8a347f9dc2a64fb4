"""``dynamic-ack`` learns of every loss: the tables count every declaration, and no loss is dropped.

A robot declares a loss when it moves; a loss it sees while it waits is
declared as soon as it moves again, if it still follows the edge it lost (a
loss of an edge it gave up is moot). Losses are injected as one-step pulses of
the observed lost frames, so a pulse can fall in any phase of a switch.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_protocol import FRAMES_LOST, ZERO, drive, make

from formation_env.baselines.messages import Ack, LostEdge, Wait
from formation_env.baselines.protocol import SwitchingProtocol

NAMES = ("Gavri", "Ubu", "Poli", "Shayke")
STEPS = 300


def _count_declarations(protocol: SwitchingProtocol) -> dict[str, int]:
    """Wrap every robot's ``lose`` to count the losses it declares."""
    counts = dict.fromkeys(protocol.robots, 0)
    for name, robot in protocol.robots.items():
        lose = robot.lose

        def counted(edge: Any, name: str = name, lose: Callable[[Any], None] = lose) -> None:
            counts[name] += 1
            lose(edge)

        robot.lose = counted  # type: ignore[method-assign]
    return counts


def _run(seed: int, loss: float, latency: int, pulses: dict[int, set[str]]) -> None:
    env, protocol, obs = make("dynamic-ack", loss=loss, latency=latency, seed=seed, steps=STEPS)
    declared = _count_declarations(protocol)
    owed: dict[str, tuple[str, str]] = {}  # robot -> the edge over which it saw a loss
    for step in range(STEPS):
        obs = {a: o.copy() for a, o in obs.items()}
        before = dict(declared)
        for name in pulses.get(step, ()):
            edge = env.assignment[name]
            if edge is not None:  # the leader follows no one and cannot lose a target
                obs[name][FRAMES_LOST] = 12
                if name not in pulses.get(step - 1, ()):  # consecutive steps: one loss
                    owed[name] = edge
        protocol.step(obs)
        for name in list(owed):
            robot = protocol.robots[name]
            if declared[name] > before[name]:
                del owed[name]
            elif not robot.waiting:
                # Moving again without declaring: only a loss of an edge it gave up may go.
                assert env.assignment[name] != owed[name], (step, name, owed[name])
                del owed[name]
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    stats = protocol.stats
    assert stats.disagreements == 0 and stats.cycle_steps == 0
    if any(r.waiting or r.outbox for r in protocol.robots.values()):
        return  # the episode ended in the middle of a switch
    assert protocol.graphs_agree()
    tables = [r.table for r in protocol.robots.values()]
    assert all(t == tables[0] for t in tables)
    # every declaration of the episode is in every table (1/4 each, none saturated)
    assert sum(tables[0].entries.values()) == Fraction(sum(declared.values()), 4)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    loss=st.sampled_from([0.0, 0.1, 0.3, 0.5]),
    latency=st.integers(1, 3),
    schedule=st.lists(
        st.tuples(st.integers(2, 120), st.sampled_from(NAMES[1:])), min_size=1, max_size=6
    ),
)
def test_no_loss_is_dropped_whatever_the_schedule(
    seed: int, loss: float, latency: int, schedule: list[tuple[int, str]]
) -> None:
    per_robot: dict[str, int] = {}
    pulses: dict[int, set[str]] = {}
    for step, name in schedule:
        if per_robot.get(name, 0) < 3:  # at most 3 losses per robot: no entry reaches 1
            per_robot[name] = per_robot.get(name, 0) + 1
            pulses.setdefault(step, set()).add(name)
    _run(seed, loss, latency, pulses)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), loss=st.sampled_from([0.0, 0.3, 0.5]))
def test_simultaneous_losses_all_reach_every_table(seed: int, loss: float) -> None:
    # Ubu and Shayke lose their targets on the same step, twice; Poli once, a step later.
    env, protocol, obs = make("dynamic-ack", loss=loss, latency=2, seed=seed)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step in (5, 40):
            observations["Ubu"][FRAMES_LOST] = 12
            observations["Shayke"][FRAMES_LOST] = 12
        if step == 41:
            observations["Poli"][FRAMES_LOST] = 12

    drive(env, protocol, obs, 300, edit=edit)
    stats = protocol.stats
    assert stats.disagreements == 0 and stats.cycle_steps == 0
    assert protocol.graphs_agree()
    table = protocol.robots["Gavri"].table
    assert sum(table.entries.values()) == Fraction(5, 4)
    assert all(r.table == table for r in protocol.robots.values())
    # the first switch starts with both (it may run on into the second under loss)
    assert sorted(stats.events[0].initiators[:2]) == ["Shayke", "Ubu"]
    assert env.possible_agents[protocol.robots["Poli"].graph.leader] == "Gavri"


def test_a_wait_of_an_earlier_switch_is_acknowledged_with_that_switch_loss() -> None:
    """Late copies are acknowledged (so their sender stops retransmitting), carrying the
    receiver's own loss of that switch."""
    env, protocol, obs = make("dynamic-ack", latency=1)

    def edit(step: int, observations: dict[str, np.ndarray]) -> None:
        if step == 5:
            observations["Shayke"][FRAMES_LOST] = 12

    obs = drive(env, protocol, obs, 60, edit=edit)
    assert all(r.epoch == 1 and not r.waiting for r in protocol.robots.values())
    shayke = protocol.robots["Shayke"]
    lost = protocol.stats.events[0]
    assert lost.initiators == ("Shayke",)
    stale = Wait(0, "Poli", LostEdge(2, 0, 0), frozenset({"Shayke", "Ubu"}))
    poli = protocol.robots["Poli"]
    heard: list[Any] = []
    handle = poli.handle
    poli.handle = lambda message: (heard.append(message.payload), handle(message))  # type: ignore[method-assign]
    env.broadcast("Poli", stale)
    for _ in range(6):  # deliver the copy (2 steps), let both answer, deliver the answers
        protocol.step(obs)
        obs, *_ = env.step(dict.fromkeys(env.agents, ZERO))
    acks = [p for p in heard if isinstance(p, Ack)]
    by_sender = {a.sender: a for a in acks if (a.kind, a.epoch, a.to) == ("wait", 0, "Poli")}
    assert set(by_sender) == {"Shayke", "Ubu"}
    assert by_sender["Shayke"].edge == shayke._history[0]  # its own loss of switch 0
    assert by_sender["Ubu"].edge is None
    assert all(r.epoch == 1 and not r.waiting for r in protocol.robots.values())
