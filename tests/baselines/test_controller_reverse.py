"""The scripted controller never commands a backward speed to a robot that cannot reverse."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import without_reverse
from hypothesis import given, settings
from hypothesis import strategies as st

import formation_env
from formation_env.baselines.batch import run_scripted_batch
from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.controller import FormationController
from formation_env.baselines.run import run_scripted
from formation_env.envs.layout import obs_index
from formation_env.presets import preset
from formation_env.scenario import Scenario
from formation_env.world.angles import wrap

LAWS = ("l-psi", "vtp", "align")


@pytest.fixture(scope="module")
def envs(forward_diamond: Scenario) -> dict[bool, object]:
    """The diamond whose followers can reverse (True) and whose followers cannot (False)."""
    return {
        True: formation_env.parallel_env("aibo-diamond", course="straight-6m"),
        False: formation_env.parallel_env(forward_diamond, course="straight-6m"),
    }


def _seen_at(
    env, separation: float, bearing: float, pan: float = 0.0, turned: bool = False
) -> dict[str, np.ndarray]:
    """The start's observations, with every follower seeing its target at ``bearing``.

    With ``turned`` the bearing is measured from the opposite of where the
    edge wants the target (``desired_bearing + pi``).
    """
    obs, _ = env.reset(seed=0)
    for agent, o in obs.items():
        if agent == env.leader:
            continue
        if turned:
            bearing = wrap(float(o[obs_index("desired_bearing")]) + math.pi + bearing)
        o[obs_index("detected")] = 1.0
        o[obs_index("separation")] = separation
        o[obs_index("bearing")] = bearing
        o[obs_index("pan")] = pan
    return obs


def _actions(env, obs, law: str, steps: int, **gains) -> list[dict[str, np.ndarray]]:
    controller = FormationController(env, law=law, **gains)
    controller.reset()
    return [controller.act(obs) for _ in range(steps)]


@pytest.mark.parametrize("law", LAWS)
def test_with_its_target_behind_it_stands_and_turns(envs, law):
    # Behind (0.6 rad off the opposite of where the edge wants it): the robot
    # that can reverse backs up, the one that cannot turns on the spot instead.
    for reverse in (True, False):
        env = envs[reverse]
        last = _actions(env, _seen_at(env, 0.5, -0.6, turned=True), law, 5)[-1]
        for agent in ("Ubu", "Poli", "Shayke"):
            forward, turn, _ = last[agent]
            if reverse:
                assert forward < 0.0
            else:
                assert forward == 0.0 and abs(turn) > 0.1


@pytest.mark.parametrize("law", LAWS)
@settings(max_examples=60, deadline=None)
@given(
    bearing=st.floats(-math.pi, math.pi),
    separation=st.floats(0.05, 2.0),
    pan=st.floats(-1.5, 1.5),
    gains=st.fixed_dictionaries(
        {},
        optional={
            "max_reverse": st.sampled_from([0.0, 0.5, 1.0]),
            "avoidance": st.booleans(),
            "view_margin": st.sampled_from([0.0, 0.12]),
        },
    ),
)
def test_never_a_backward_command_at_any_target_bearing(envs, law, bearing, separation, pan, gains):
    env = envs[False]
    for actions in _actions(env, _seen_at(env, separation, bearing, pan), law, 6, **gains):
        for agent in ("Ubu", "Poli", "Shayke"):
            assert actions[agent][0] >= 0.0, (agent, actions[agent])
            assert np.all(np.abs(actions[agent]) <= 1.0)


def test_the_limits_row_carries_who_can_reverse(envs):
    batch = BatchFormationController.from_env(envs[False], 2)
    assert batch._limits[:, -1].tolist() == [1.0, 0.0, 0.0, 0.0]
    alone = BatchFormationController(["a", "b"], 0.1, envs[False].options.dynamics, 1)
    assert alone._limits[:, -1].tolist() == [1.0, 1.0]
    with pytest.raises(ValueError, match="reverse flags"):
        BatchFormationController(["a", "b"], 0.1, envs[False].options.dynamics, 1, reverse=[True])


@pytest.fixture(scope="module")
def forward_square() -> Scenario:
    """``square-8-mixed`` whose followers cannot reverse (its followers do back up at times)."""
    env = formation_env.parallel_env("square-8-mixed")
    env.reset(seed=0)
    return without_reverse(preset("square-8-mixed"), set(env.possible_agents) - {env.leader})


def test_followers_that_cannot_reverse_keep_the_formation(forward_square: Scenario):
    env = formation_env.parallel_env(forward_square, course="turns", max_cycles=1500)
    controller = FormationController(env)
    obs, _ = env.reset(seed=0)
    controller.reset()
    while env.agents:
        actions = controller.act(obs)
        assert all(a[0] >= 0.0 for a in actions.values())
        obs, *_ = env.step(actions)
    for course in ("straight-6m", "turns"):
        forward = run_scripted("fixed", forward_square, course, seed=0)
        backing = run_scripted("fixed", "square-8-mixed", course, seed=0)
        assert forward.finished
        connected = forward.metrics["connected_pct"]
        assert connected >= backing.metrics["connected_pct"] - 10.0
        # Measured (seed 0): 21 and 204 mm, as with reversing (21 and 204 mm).
        error, usual = forward.metrics["position_error_mm"], backing.metrics["position_error_mm"]
        assert error < 1.5 * usual + 20.0


def test_the_batched_runner_gives_the_same_episode(forward_square: Scenario):
    batch = run_scripted_batch("fixed", forward_square, "turns", [0, 1])
    assert batch[0].metrics == run_scripted("fixed", forward_square, "turns", seed=0).metrics
