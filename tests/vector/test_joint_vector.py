"""JointControlVectorEnv: team b is JointControlEnv with seed s + b, in each autoreset mode."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import formation_env
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.vector.joint import JointControlVectorEnv
from formation_env.world.config import Course
from formation_env.wrappers.joint import JointControlEnv

ENV_ID = "formation_env/JointControl-v0"
# A 0.4 m course: an unheld leader finishes it (termination) after 37 steps.
SHORT = Course("short-0.4m", ((0.4, 0.0),))
MAX_CYCLES = 60
STEPS = 130
SEED = 5
# Team b's leader is held for its first HOLD[b] steps: team 0 terminates at
# step 37, team 1 at 57, team 2 is truncated at 60; then they go on unheld.
HOLD = (0, 20, 40)
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP]


def _actions(shape: tuple[int, ...], seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (STEPS, *shape)).astype(np.float32)


def _hold(t: int, pause: Any) -> None:
    """Apply HOLD at step ``t``: ``pause(b, held)`` for the teams whose hold starts or ends."""
    for b, steps in enumerate(HOLD):
        if steps and t in (0, steps):
            pause(b, t == 0)


def _reference(mode: AutoresetMode, scenario: str, actions: np.ndarray) -> dict[str, Any]:
    """Each team alone in a JointControlEnv, following ``mode`` as Gymnasium documents it."""
    b_count = actions.shape[1]
    envs = [JointControlEnv(scenario, course=SHORT, max_cycles=MAX_CYCLES) for _ in range(b_count)]
    first = np.stack([env.reset(seed=SEED + b)[0] for b, env in enumerate(envs)])
    out: dict[str, list[Any]] = {k: [] for k in ("obs", "reward", "term", "trunc", "final")}
    ended = [False] * b_count
    for t in range(STEPS):
        _hold(t, lambda b, held: envs[b].parallel_env.pause_leader(held))
        row: dict[str, list[Any]] = {k: [] for k in out}
        for b, env in enumerate(envs):
            final = None
            if mode is AutoresetMode.NEXT_STEP and ended[b]:
                # The step after the end: action ignored, first obs, reward 0, no flags.
                obs, _ = env.reset()
                reward, term, trunc = 0.0, False, False
            else:
                obs, reward, term, trunc, _ = env.step(actions[t, b])
                if mode is AutoresetMode.SAME_STEP and (term or trunc):
                    final = obs
                    obs, _ = env.reset()
            ended[b] = term or trunc
            for key, value in zip(out, (obs, reward, term, trunc, final), strict=True):
                row[key].append(value)
        for key in out:
            out[key].append(row[key])
    return {"first": first, **out}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scenario", ["aibo-diamond", "stairs-9"])
def test_team_b_is_joint_control_env_with_seed_s_plus_b(mode: AutoresetMode, scenario: str) -> None:
    venv = JointControlVectorEnv(
        scenario, num_envs=3, course=SHORT, max_cycles=MAX_CYCLES, autoreset_mode=mode
    )
    n = len(venv.possible_agents)
    actions = _actions((3, 3 * n))
    ref = _reference(mode, scenario, actions)
    obs, infos = venv.reset(seed=SEED)
    np.testing.assert_array_equal(obs, ref["first"])
    assert venv.observation_space.contains(obs)
    ends = np.zeros((3, 2), dtype=np.int64)  # per team: terminations, truncations
    for t in range(STEPS):
        _hold(t, venv.venv.core.set_paused)
        obs, rewards, terms, truncs, infos = venv.step(actions[t])
        assert obs.dtype == np.float32 and obs.shape == (3, layout.OBSERVATION_SIZE * n)
        assert rewards.dtype == np.float64 and terms.dtype == truncs.dtype == np.bool_
        assert venv.observation_space.contains(obs)
        np.testing.assert_array_equal(obs, np.stack(ref["obs"][t]), err_msg=f"step {t}")
        # Bit for bit: the mean of the robots' float64 rewards, as JointControlEnv.
        assert rewards.tolist() == ref["reward"][t], f"step {t}"
        assert terms.tolist() == ref["term"][t] and truncs.tolist() == ref["trunc"][t]
        ended = terms | truncs
        if mode is AutoresetMode.SAME_STEP and ended.any():
            assert infos["_final_obs"].tolist() == ended.tolist()
            assert infos["_final_info"].tolist() == ended.tolist()
            for b in range(3):
                if ended[b]:
                    np.testing.assert_array_equal(infos["final_obs"][b], ref["final"][t][b])
                    # infos are the new episode's, final_info the ending step's.
                    assert infos["step"][b] == 0 and infos["final_info"]["step"][b] > 0
                else:
                    assert infos["final_obs"][b] is None
        else:
            assert "final_obs" not in infos
        ends += np.stack([terms, truncs], axis=1)
    # Staggered ends of both kinds, each followed by an autoreset.
    assert (ends[:, 0] >= 1).sum() >= 2 and ends[2, 1] >= 1


@pytest.mark.parametrize("mode", MODES)
def test_matches_gymnasiums_sync_vector_env(mode: AutoresetMode) -> None:
    """SyncVectorEnv of JointControlEnv is Gymnasium's reference for each mode."""
    kwargs = {"scenario": "aibo-diamond", "course": SHORT, "max_cycles": MAX_CYCLES}
    sync = gymnasium.make_vec(
        ENV_ID,
        num_envs=3,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )
    assert isinstance(sync, SyncVectorEnv)
    ours = gymnasium.make_vec(ENV_ID, num_envs=3, autoreset_mode=mode, **kwargs)
    assert isinstance(ours, JointControlVectorEnv)
    assert ours.metadata["autoreset_mode"] is sync.metadata["autoreset_mode"] is mode
    assert ours.single_observation_space == sync.single_observation_space
    assert ours.single_action_space == sync.single_action_space
    assert ours.observation_space == sync.observation_space
    assert ours.action_space == sync.action_space
    np.testing.assert_array_equal(ours.reset(seed=SEED)[0], sync.reset(seed=SEED)[0])
    ends = 0
    for t, action in enumerate(_actions((3, 12), seed=2)):
        _hold(t, ours.venv.core.set_paused)
        _hold(t, lambda b, held: sync.envs[b].unwrapped.parallel_env.pause_leader(held))
        mine, theirs = ours.step(action), sync.step(action)
        for a, b in zip(mine[:4], theirs[:4], strict=True):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b, err_msg=f"step {t}")
        if "final_obs" in theirs[4]:
            ends += 1
            mask = theirs[4]["_final_obs"]
            np.testing.assert_array_equal(mine[4]["_final_obs"], mask)
            np.testing.assert_array_equal(
                np.stack(mine[4]["final_obs"][mask]), np.stack(theirs[4]["final_obs"][mask])
            )
    assert ends >= (3 if mode is AutoresetMode.SAME_STEP else 0)


def test_spaces_are_joint_control_envs_batched() -> None:
    single = JointControlEnv("triangle-7-type4")
    venv = JointControlVectorEnv("triangle-7-type4", num_envs=5)
    assert venv.num_envs == 5
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, 5)
    assert venv.action_space == batch_space(single.action_space, 5)
    assert venv.observation_space.shape == (
        5,
        7 * layout.OBSERVATION_SIZE,
    ) and venv.action_space.shape == (5, 21)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert venv.render_mode is None and venv.render() is None
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert venv.state().shape == (5, 10 * 7 + 1)
    venv.close()
    assert venv.closed


@pytest.mark.parametrize(
    ("given", "mode"),
    [
        ("next_step", AutoresetMode.NEXT_STEP),
        ("SameStep", AutoresetMode.SAME_STEP),
        (AutoresetMode.DISABLED, AutoresetMode.DISABLED),
    ],
)
def test_autoreset_mode_spellings(given: Any, mode: AutoresetMode) -> None:
    venv = JointControlVectorEnv(num_envs=2, autoreset_mode=given)
    assert venv.metadata["autoreset_mode"] is mode


def test_make_vec_builds_it_through_the_vector_entry_point() -> None:
    envs = gymnasium.make_vec(
        ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", scenario="aibo-diamond"
    )
    assert isinstance(envs, JointControlVectorEnv)
    assert envs.num_envs == 4 and envs.spec is not None and envs.spec.id == ENV_ID
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 4 * layout.OBSERVATION_SIZE) and envs.observation_space.contains(obs)
    envs.action_space.seed(0)
    obs, rewards, terms, truncs, _ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert rewards.shape == terms.shape == truncs.shape == (4,)
    assert (rewards <= 0).all()
    prefixed = gymnasium.make_vec(f"formation_env:{ENV_ID}", num_envs=2)
    assert isinstance(prefixed, JointControlVectorEnv)


def test_seeds_per_team() -> None:
    venv = JointControlVectorEnv(num_envs=3)
    listed, _ = venv.reset(seed=[7, 9, 7])
    np.testing.assert_array_equal(listed[0], listed[2])
    assert not np.array_equal(listed[0], listed[1])
    single, _ = JointControlEnv().reset(seed=9)
    np.testing.assert_array_equal(listed[1], single)
    np.testing.assert_array_equal(venv.reset(seed=8)[0][1], single)
    assert venv.np_random_seed == 8


def test_disabled_mode_waits_for_a_masked_reset() -> None:
    venv = JointControlVectorEnv(
        num_envs=2, course=SHORT, max_cycles=5, autoreset_mode=AutoresetMode.DISABLED
    )
    single = JointControlEnv(course=SHORT, max_cycles=5)
    venv.reset(seed=3)
    single.reset(seed=4)
    for _ in range(5):
        _, _, _, truncs, _ = venv.step(np.zeros((2, 12)))
        single.step(np.zeros(12))
    assert truncs.all()
    with pytest.raises(ScenarioError, match="ended"):
        venv.step(np.zeros((2, 12)))
    obs, _ = venv.reset(options={"reset_mask": np.array([False, True])})
    np.testing.assert_array_equal(obs[1], single.reset()[0])


@pytest.mark.parametrize("shape", [(12,), (2, 11), (2, 4, 3), (3, 12)])
def test_bad_action_shape_raises(shape: tuple[int, ...]) -> None:
    venv = JointControlVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ScenarioError, match="shape"):
        venv.step(np.zeros(shape))


def test_bad_actions_and_arguments_raise() -> None:
    venv = JointControlVectorEnv(num_envs=2)
    with pytest.raises(ScenarioError, match="reset"):
        venv.step(np.zeros((2, 12)))
    venv.reset(seed=0)
    action = np.zeros((2, 12))
    action[1, 4] = 1.5
    with pytest.raises(
        ScenarioError, match=r"^actions\[1, 1, 1\]: robot Ubu of team 1: the turn rate"
    ):
        venv.step(action)
    with pytest.raises(ScenarioError, match="numbers"):
        venv.step([["x"] * 12] * 2)
    with pytest.raises(ScenarioError, match="autoreset_mode"):
        JointControlVectorEnv(autoreset_mode="sometimes")
    with pytest.raises(ScenarioError, match="render_mode"):
        JointControlVectorEnv(render_mode="human")
    with pytest.raises(ScenarioError, match="num_envs"):
        JointControlVectorEnv(num_envs=0)


def test_the_registry_has_the_vector_entry_point() -> None:
    spec = gymnasium.spec(ENV_ID)
    assert spec.vector_entry_point == "formation_env.vector.joint:JointControlVectorEnv"
    assert formation_env.registration.VECTOR_ENTRY_POINTS[ENV_ID] == spec.vector_entry_point
