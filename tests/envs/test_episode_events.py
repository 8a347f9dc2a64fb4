"""Hidden-target steps and collisions in the env's infos, checked against poses by hand."""

from __future__ import annotations

import numpy as np
import pytest

import formation_env
from formation_env.world.config import Course, Obstacle
from formation_env.world.sensing import line_of_sight

TOL = 1e-3  # formation_env.world.contacts.CONTACT_TOLERANCE, in metres
BOX = Obstacle(((0.6, -0.4), (0.8, -0.4), (0.8, 0.4), (0.6, 0.4)))


def _robot_contacts(positions: np.ndarray, radii: np.ndarray) -> set[tuple[int, int]]:
    """Robot pairs ``(i, j)``, ``i > j``, whose surfaces are at most TOL apart."""
    gaps = np.hypot(*(positions[:, None] - positions[None]).transpose(2, 0, 1))
    gaps -= radii[:, None] + radii[None]
    return {(i, j) for i in range(len(radii)) for j in range(i) if gaps[i, j] <= TOL}


def _push(env, velocity: float) -> dict[str, np.ndarray]:
    """Every robot stands still but r1, which drives straight at ``velocity`` (of its top speed)."""
    actions = {a: np.zeros(3, np.float32) for a in env.possible_agents}
    actions["r1"] = np.array([velocity, 0.0, 0.0], np.float32)
    return actions


def test_robots_driven_into_each_other_count_each_contact_once() -> None:
    # r1 starts 0.1 m behind r0 and drives into it, pushes, backs off and comes back.
    env = formation_env.parallel_env("stairs-9-mixed", course="straight-6m", leader_agent=True)
    env.reset(seed=0)
    core = env._core
    before = _robot_contacts(core.world.positions[0], core.radii)
    assert (2, 1) in before and (1, 0) not in before  # r1 and r2 start side by side, touching
    plan = [1.0] * 12 + [0.0] * 6 + [-1.0] * 4 + [0.0] * 6 + [1.0] * 8
    by_hand, counted, held = 0, [], []
    for velocity in plan:
        *_, infos = env.step(_push(env, velocity))
        now = _robot_contacts(core.world.positions[0], core.radii)
        by_hand += len(now - before)
        before = now
        counted.append(infos["r0"]["team"]["collisions"])
        assert all(info["team"]["collisions"] == by_hand for info in infos.values())
        held.append((1, 0) in now)
        # Every contact the physics itself reports is one the count sees.
        assert set(core.world.worlds[0].contact_pairs) <= now
    assert held[:4] == [False] * 4 and all(held[5:18]) and not any(held[18:33])
    assert counted[:5] == [0] * 5 and set(counted[5:33]) == {1} and counted[-1] == 2
    assert core.events.touching[0, 0, 1]  # r0 touches r1 at the end


def test_a_robot_driving_into_an_obstacle_is_one_collision() -> None:
    course = Course("box-ahead", ((3.0, 0.0),), obstacles=(BOX,))
    env = formation_env.parallel_env("aibo-diamond", course=course)
    env.reset(seed=0)
    still = {a: np.zeros(3, np.float32) for a in env.possible_agents}
    counts, gaps = [], []
    for _ in range(80):
        *_, infos = env.step(still)  # the leader's path runs into the box
        counts.append(infos["Gavri"]["team"]["collisions"])
        gaps.append(0.6 - env._core.world.positions[0, 0, 0] - 0.15)  # leader to the box, m
    first = next(k for k, gap in enumerate(gaps) if gap <= TOL)
    assert 20 < first < 60 and min(gaps) > -2 * TOL  # it rests against the box
    assert counts == [0] * first + [1] * (80 - first)
    assert (0, -1) in env._core.world.worlds[0].contact_pairs  # the physics agrees


def _hidden_by_hand(core) -> np.ndarray:
    """Per robot: target within range and field of view, and the sight line blocked."""
    positions, headings = core.world.positions[0], core.world.headings[0]
    targets, limits = core.graphs.targets[0], core.graphs.limits
    follows = targets >= 0
    ahead = positions[np.where(follows, targets, 0)] - positions
    distance = np.hypot(ahead[:, 0], ahead[:, 1])
    bearing = np.arctan2(ahead[:, 1], ahead[:, 0]) - headings - core.pans[0]
    axis = np.angle(np.exp(1j * bearing))  # wrapped to (-pi, pi]
    in_view = (limits.fov_min[0] <= axis) & (axis <= limits.fov_max[0])
    in_range = (limits.range_min[0] <= distance) & (distance <= limits.range_max[0])
    clear = line_of_sight(positions, core.radii, targets, core.segments)
    return follows & in_view & in_range & ~clear


def test_hidden_target_steps_count_follower_steps_with_a_hidden_target() -> None:
    # The leader drives the obstacle course; the followers stand still and
    # lose it behind the first box, then behind each other.
    env = formation_env.parallel_env("aibo-diamond", course="obstacles")
    env.reset(seed=1)
    still = {a: np.zeros(3, np.float32) for a in env.possible_agents}
    total = np.zeros(4, dtype=np.int64)
    for _ in range(300):
        *_, infos = env.step(still)
        total += _hidden_by_hand(env._core)
        assert [infos[a]["hidden_target_steps"] for a in env.possible_agents] == total.tolist()
    assert total[0] == 0 and total.sum() > 20  # the leader never counts; the others did


def test_vector_teams_count_as_single_envs_with_their_seeds() -> None:
    seeds = [5, 0, 5]
    kw = {"course": "obstacles", "max_cycles": 500}
    venv = formation_env.vector_env("stairs-9-mixed", num_envs=3, **kw)
    actions = np.random.default_rng(1).uniform(-1, 1, (120, 3, 9, 3))
    actions[:, 2] = actions[:, 0]  # teams 0 and 2: the same seed, the same actions
    venv.reset(seed=seeds)
    got = []
    for t in range(120):
        *_, infos = venv.step(actions[t])
        got.append((infos["hidden_target_steps"].copy(), infos["collisions"].copy()))
    for b, seed in enumerate(seeds):
        env = formation_env.parallel_env("stairs-9-mixed", **kw)
        env.reset(seed=seed)
        agents = env.possible_agents
        for t in range(120):
            *_, infos = env.step({a: actions[t, b, i] for i, a in enumerate(agents)})
            hidden = [infos[a]["hidden_target_steps"] for a in agents]
            assert hidden == got[t][0][b].tolist(), (b, t)
            assert infos["r0"]["team"]["collisions"] == got[t][1][b], (b, t)
    last_hidden, last_collisions = got[-1]
    assert (last_collisions > 0).all() and (last_hidden.sum(axis=1) > 0).all()
    assert np.array_equal(got[-1][1][0], got[-1][1][2])
    assert not np.array_equal(last_hidden[0], last_hidden[1])


@pytest.mark.parametrize("preset", ["aibo-diamond", "stairs-9-mixed"])
def test_a_reset_zeroes_the_counters(preset: str) -> None:
    env = formation_env.parallel_env(preset, course="obstacles", leader_agent=True)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(80):
        *_, infos = env.step({a: rng.uniform(-1, 1, 3) for a in env.possible_agents})
    assert infos[env.possible_agents[0]]["team"]["collisions"] > 0
    _, infos = env.reset(seed=3)
    assert all(i["hidden_target_steps"] == 0 for i in infos.values())
    assert all(i["team"]["collisions"] == 0 for i in infos.values())
