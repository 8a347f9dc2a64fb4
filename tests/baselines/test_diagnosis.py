"""Failure diagnosis: exactly the ruled-out edges, on constructed cases and in the protocol."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import formation_env
from formation_env.baselines import make_policy
from formation_env.baselines.batch import run_scripted_batch
from formation_env.baselines.diagnosis import (
    PAN_TOLERANCE,
    STUCK_STEPS,
    Diagnosis,
    PanWatch,
    colour_ruled_out,
    colour_run_complete,
    outside_stuck_view,
    rule_out,
)
from formation_env.baselines.messages import LostEdge
from formation_env.baselines.run import run_scripted
from formation_env.envs import layout
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.graphs.switching import ImpossibleMonitoringTable
from formation_env.presets import preset
from formation_env.world.config import Fault

# aibo-diamond: Gavri 0, Ubu 1, Poli 2, Shayke 3 (at the back). Seen from Shayke, in
# the formation: Gavri at -20 deg, Ubu at +10 deg, Poli at -50 deg; one sensor (head),
# field of view +-35 deg.
MG = monitoring_multigraph(preset("aibo-diamond"))
FOV = (-math.radians(35), math.radians(35))
SHAYKE = 3


def edges(robot: int, *targets: int) -> tuple[LostEdge, ...]:
    return tuple(LostEdge(robot, u, 0) for u in targets)


@pytest.mark.parametrize(
    ("pan_deg", "ruled"),
    [
        (60.0, (0, 1, 2)),  # view [25, 95]: nobody
        (30.0, (0, 2)),  # view [-5, 65]: Ubu only
        (0.0, (2,)),  # view [-35, 35]: Gavri and Ubu
        (-40.0, (1,)),  # view [-75, -5]: Gavri and Poli
        (-20.0, ()),  # view [-55, 15]: all three
    ],
)
def test_stuck_pan_rules_out_exactly_the_targets_outside_its_view(pan_deg, ruled) -> None:
    assert outside_stuck_view(MG, SHAYKE, 0, math.radians(pan_deg), FOV) == edges(SHAYKE, *ruled)


def test_stuck_pan_wraps_the_bearing() -> None:
    # a head stuck backwards (180 deg) with a field of view around it sees nobody ahead
    assert outside_stuck_view(MG, SHAYKE, 0, math.pi, FOV) == edges(SHAYKE, 0, 1, 2)
    # Ubu's edges: to Gavri and Poli, both ahead-right of it
    assert outside_stuck_view(MG, 1, 0, -math.pi, (-math.pi, math.pi)) == ()


def test_colour_rules_out_exactly_the_edges_to_that_colour() -> None:
    markers = ("red", "blue", "red", "blue")
    assert colour_ruled_out(MG, SHAYKE, 0, "red", markers) == edges(SHAYKE, 0, 2)
    assert colour_ruled_out(MG, SHAYKE, 0, "blue", markers) == edges(SHAYKE, 1)  # not itself
    assert colour_ruled_out(MG, SHAYKE, 0, "green", markers) == ()
    assert colour_ruled_out(MG, SHAYKE, 1, "red", markers) == ()  # it has no sensor 1


def test_colour_run_needs_two_losses_on_two_targets_when_there_are_two() -> None:
    assert not colour_run_complete([], 1)
    assert not colour_run_complete([0], 1)
    assert colour_run_complete([0, 0], 1)
    assert not colour_run_complete([0, 0, 0], 2)
    assert colour_run_complete([0, 2], 2)
    assert colour_run_complete([0, 2], 5)


def test_rule_out_sets_exactly_those_entries_to_one() -> None:
    table = ImpossibleMonitoringTable({(1, 0, 0): Fraction(1, 4), (3, 0, 0): Fraction(1, 2)})
    new = rule_out(table, edges(SHAYKE, 0, 2))
    assert dict(new.entries) == {
        (1, 0, 0): Fraction(1, 4),
        (3, 0, 0): Fraction(1),
        (3, 2, 0): Fraction(1),
    }
    assert new.weight_map is table.weight_map and new.update is table.update


def _obs(pan: float, low: float = -1.5, high: float = 1.5) -> np.ndarray:
    row = np.zeros((1, 1, layout.OBSERVATION_SIZE), np.float32)
    row[..., layout.obs_index("pan")] = pan
    row[..., layout.obs_index("pan_min")] = low
    row[..., layout.obs_index("pan_max")] = high
    return row


def test_pan_watch_counts_disagreements_in_a_row() -> None:
    watch = PanWatch(np.array([1.0]), 0.1)  # 0.1 rad per step at full rate
    pan = 0.0
    for _ in range(3):  # a free head follows its command: no disagreement
        watch.observe(_obs(pan))
        watch.command(np.array([[1.0]]))
        pan += 0.1
    watch.observe(_obs(pan))
    assert watch.stuck_steps.tolist() == [[0]]
    for k in range(1, 4):  # the head stops: every commanded step disagrees
        watch.command(np.array([[1.0]]))
        watch.observe(_obs(pan))
        assert watch.stuck_steps.tolist() == [[k]]
    watch.command(np.array([[0.0]]))  # no movement commanded: nothing learnt
    watch.observe(_obs(pan))
    assert watch.stuck_steps.tolist() == [[3]]
    watch.command(np.array([[0.5 * PAN_TOLERANCE / 0.1]]))  # below the tolerance: nothing
    watch.observe(_obs(pan))
    assert watch.stuck_steps.tolist() == [[3]]
    watch.command(np.array([[-1.0]]))  # moving again as commanded: reset
    watch.observe(_obs(pan - 0.1))
    assert watch.stuck_steps.tolist() == [[0]]


def test_pan_watch_expects_the_pan_limits() -> None:
    watch = PanWatch(np.array([1.0]), 0.1)
    watch.observe(_obs(1.45, high=1.5))
    watch.command(np.array([[1.0]]))  # expected: clipped at 1.5
    watch.observe(_obs(1.5, high=1.5))
    assert watch.stuck_steps.tolist() == [[0]]
    watch.command(np.array([[1.0]]))  # at the limit: nothing commanded moves it
    watch.observe(_obs(1.5, high=1.5))
    assert watch.stuck_steps.tolist() == [[0]]


def _diagnosis(markers: tuple[str, ...]) -> Diagnosis:
    watch = PanWatch(np.ones(4), 0.1)
    watch.observation = np.zeros((1, 4, layout.OBSERVATION_SIZE), np.float32)
    watch.observation[0, :, layout.obs_index("fov_min")] = FOV[0]
    watch.observation[0, :, layout.obs_index("fov_max")] = FOV[1]
    return Diagnosis(MG, markers, watch, 0)


def _loss(d: Diagnosis, target: int, *, seen: bool, pan_deg: float = 0.0) -> tuple:
    row = d.watch.observation[0, SHAYKE]
    row[layout.obs_index("last_separation")] = 0.5 if seen else 0.0
    row[layout.obs_index("pan")] = math.radians(pan_deg)
    return d.diagnose(LostEdge(SHAYKE, target, 0))


def test_diagnose_stuck_pan_only_after_enough_disagreements() -> None:
    d = _diagnosis(("a", "b", "c", "d"))
    d.watch.stuck_steps[0, SHAYKE] = STUCK_STEPS - 1
    assert _loss(d, 0, seen=True, pan_deg=30.0) == ()
    d.watch.stuck_steps[0, SHAYKE] = STUCK_STEPS
    assert _loss(d, 0, seen=True, pan_deg=30.0) == edges(SHAYKE, 0, 2)
    # unseen losses the stuck pan explains do not count towards a colour
    for _ in range(3):
        assert _loss(d, 1, seen=False, pan_deg=30.0) == edges(SHAYKE, 0, 2)
    d.watch.stuck_steps[0, SHAYKE] = 0
    assert _loss(d, 1, seen=False) == ()  # a run of one


def test_diagnose_colour_from_runs_of_unseen_losses() -> None:
    d = _diagnosis(("red", "blue", "red", "blue"))  # Shayke's red targets: Gavri, Poli
    assert _loss(d, 0, seen=True) == ()  # a run of one
    assert _loss(d, 0, seen=False) == ()  # two losses, one target of two
    assert _loss(d, 2, seen=False) == edges(SHAYKE, 0, 2)  # two red targets lost, unseen
    assert _loss(d, 2, seen=True) == ()  # seen: the run starts again
    assert _loss(d, 1, seen=True) == ()  # blue has one carrier: one loss is not enough
    assert _loss(d, 1, seen=False) == edges(SHAYKE, 1)
    d.reset()
    assert _loss(d, 1, seen=False) == ()


def test_protocol_records_the_diagnosis_in_every_table() -> None:
    # Shayke's head sticks at 30 deg at 1 s: only Ubu stays in view
    env = formation_env.parallel_env(
        "aibo-diamond", faults=[Fault("stuck-pan", "Shayke", start=1.0, angle_deg=30.0)]
    )
    obs, _ = env.reset(seed=0)
    policy = make_policy("dynamic-diagnose", env)
    policy.reset()
    while policy.stats.switches == 0:
        obs, *_ = env.step(policy.act(obs))
    expected = {(3, 0, 0): Fraction(1), (3, 2, 0): Fraction(1)}
    for robot in policy.protocol.robots.values():  # type: ignore[union-attr]
        assert dict(robot.table.entries) == expected
    assert env.assignment["Shayke"] == ("Ubu", "head")
    # dynamic adds 1/4 to the lost edge only
    env = formation_env.parallel_env(
        "aibo-diamond", faults=[Fault("stuck-pan", "Shayke", start=1.0, angle_deg=30.0)]
    )
    obs, _ = env.reset(seed=0)
    policy = make_policy("dynamic", env)
    policy.reset()
    while policy.stats.switches == 0:
        obs, *_ = env.step(policy.act(obs))
    robot = policy.protocol.robots["Gavri"]  # type: ignore[union-attr]
    assert dict(robot.table.entries) == {(3, 0, 0): Fraction(1, 4)}


@pytest.mark.parametrize("fault", ["stuck-pan:Shayke:30@1", "colour-blind:Shayke:orange@1"])
def test_batched_runner_matches_the_single_episodes(fault) -> None:
    seeds = [0, 1]
    batch = run_scripted_batch("dynamic-diagnose", "aibo-diamond", None, seeds, faults=[fault])
    for seed, result in zip(seeds, batch, strict=True):
        single = run_scripted("dynamic-diagnose", faults=[fault], seed=seed)
        assert result.metrics == single.metrics
        assert result.events == single.events
