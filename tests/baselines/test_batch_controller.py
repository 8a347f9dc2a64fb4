"""The compiled, batched controller against the pure-Python reference, bit for bit."""

from __future__ import annotations

import copy
import math
import pickle

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_controller import ReferenceController, ReferenceTracker

import formation_env
from formation_env.baselines import kernels
from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.controller import FormationController
from formation_env.baselines.estimator import TargetTracker
from formation_env.envs import layout
from formation_env.world.angles import wrap
from formation_env.world.noise import noise_model

_I = {f.name: layout.obs_index(f.name) for f in layout.OBSERVATION}
_TRACKER_FIELDS = (
    "x", "y", "theta", "speed", "has_track", "px", "py", "ux", "uy", "heading",
    "turn_rate", "course", "course_rate", "course_speed", "lost_time", "updates",
)  # fmt: skip


def same(a, b):
    """Equal arrays, NaN equal to any NaN and -0.0 told from 0.0."""
    a, b = np.asarray(a), np.asarray(b)
    if not np.array_equal(a, b, equal_nan=True):
        return False
    a, b = np.atleast_1d(a), np.atleast_1d(b)
    numbers = ~np.isnan(a.astype(np.float64))
    return np.array_equal(np.signbit(a[numbers]), np.signbit(b[numbers]))


# --- Scalar semantics the kernels rely on -----------------------------------------------------


@numba.njit
def _mod(a, b):
    return a % b


@numba.njit
def _ops(a, b):
    return min(a, b), max(a, b), math.copysign(a, b), abs(a), math.atan2(a, b)


_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-20.0, 20.0),
    st.sampled_from([0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi]),
)


@settings(max_examples=2000, deadline=None)
@given(a=_FLOATS, b=_FLOATS)
def test_numba_scalar_ops_follow_python(a, b):
    assert same(kernels.wrap(a), wrap(a))
    assert same(kernels.hypot(a, b), kernels.hypot_py(a, b))
    assert same(kernels.finite(a), a if math.isfinite(a) else 0.0)
    assert same(_ops(a, b), (min(a, b), max(a, b), math.copysign(a, b), abs(a), math.atan2(a, b)))
    for m in (2 * math.pi, 1.5, -1.5):  # Python's float % takes the divisor's sign
        assert same(_mod(a, m), a % m)


def test_float_modulo_of_negative_operands():
    values = np.array([-7.5, -2 * math.pi, -1e-300, -0.0, 0.0, 1e-300, 7.5, -1e17, 1e17])
    for a in values:
        for m in (2 * math.pi, -2 * math.pi, 0.75):
            assert same(_mod(a, m), a % m)
    assert _mod(-1.0, 2 * math.pi) > 0.0  # C's fmod would give -1.0


# --- Real episodes ------------------------------------------------------------------------------

_EPISODES = [("aibo-diamond", "turns", (0, 1)), ("stairs-9-mixed", None, (1,))]


def run_episode(preset, course, law, seed=0, max_cycles=1500):
    """Drive an episode with the compiled controller, checking every action against the reference.

    Returns the steps, how often a target was lost and found again, and the stale steps.
    """
    env = formation_env.parallel_env(
        preset, course=course, max_cycles=max_cycles, detection=noise_model("blob-bursts")
    )
    controller, reference = FormationController(env, law=law), ReferenceController(env, law=law)
    obs, _ = env.reset(seed=seed)
    controller.reset()
    agents = env.possible_agents
    step, lost, found, stale, was = 0, 0, 0, 0, {}
    while env.agents:
        if preset == "aibo-diamond" and step == 300:
            env.set_target("Shayke", "Ubu")  # a new edge restarts an estimate
        halted = {agents[1 + step // 40 % (len(agents) - 1)]} if step % 40 < 4 else set()
        actions = controller.act(obs, halted)
        expected = reference.act(obs, halted)
        assert list(actions) == list(expected)
        for agent in actions:
            assert actions[agent].tobytes() == expected[agent].tobytes(), (step, agent)
            detected = float(obs[agent][_I["detected"]])
            lost += detected < was.get(agent, detected)
            found += detected > was.get(agent, detected)
            was[agent] = detected
            stale += controller.trackers[agent].stale
        for agent in agents:
            got, want = controller.trackers[agent], reference.trackers[agent]
            for name in _TRACKER_FIELDS:
                assert same(getattr(got, name), getattr(want, name)), (step, agent, name)
        obs, *_ = env.step(actions)
        step += 1
    return step, lost, found, stale


@pytest.mark.parametrize("law", ["l-psi", "vtp", "align"])
@pytest.mark.parametrize(("preset", "course", "seeds"), _EPISODES)
def test_episode_actions_equal_reference(preset, course, seeds, law):
    runs = np.array([run_episode(preset, course, law, seed) for seed in seeds])
    steps, lost, found, stale = runs.sum(axis=0)
    assert steps > 400 * len(seeds)
    assert lost >= 2 and found >= 1 and stale > 0  # targets were lost (for long) and found again


# --- Hypothesis-generated observation sequences ------------------------------------------------

_ODD = st.sampled_from([0.0, -0.0, 1e-30, 1e6, -1e6, 3e38, math.nan, math.inf, -math.inf])
_FIELD_RANGES = {
    "separation": (0.0, 3.0),
    "bearing": (-3.2, 3.2),
    "pan": (-2.0, 2.0),
    "speed": (-0.4, 0.4),
    "turn_rate": (-2.0, 2.0),
    "fov_min": (-1.0, 0.0),
    "fov_max": (0.0, 1.0),
}
_EDGE_RANGES = {
    "desired_separation": (0.0, 1.0),
    "desired_bearing": (-3.2, 3.2),
    "pan_min": (-2.0, 0.5),
    "pan_max": (-0.5, 2.0),
}


def _real(low, high):
    return st.floats(float(np.float32(low)), float(np.float32(high)), width=32)


@st.composite
def sequences(draw, agents, max_steps=45):
    """Observation dicts (some agents missing at some steps) and halted sets, step by step."""
    edge = st.fixed_dictionaries(
        {
            **{k: _real(*r) for k, r in _EDGE_RANGES.items()},
            "has_target": st.sampled_from([1.0, 1.0, 1.0, 0.0, 0.7, math.nan]),
            "is_leader": st.sampled_from([0.0, 0.0, 0.0, 1.0, 0.2]),
        }
    )
    pool = draw(st.lists(edge, min_size=1, max_size=3))
    detect = draw(st.sampled_from([2, 6, 7]))  # detected when a draw from 0-7 is below it
    base = {a: (draw(_real(0.2, 1.5)), draw(_real(-3.0, 3.0))) for a in agents}
    current = dict.fromkeys(agents, 0)
    steps = []
    for _ in range(draw(st.integers(1, max_steps))):
        obs, halted = {}, set()
        for agent in agents:
            kind = draw(st.integers(0, 19))
            if kind == 0:
                continue  # not in this step's observations
            if kind == 1:
                current[agent] = draw(st.integers(0, len(pool) - 1))
            o = np.zeros(len(layout.OBSERVATION), dtype=np.float32)
            for name, value in pool[current[agent]].items():
                o[_I[name]] = value
            detected = draw(st.integers(0, 7)) < detect
            o[_I["detected"]] = float(detected)
            if detected:
                s0, b0 = base[agent]
                o[_I["separation"]] = s0 + draw(_real(-0.03, 0.03))
                o[_I["bearing"]] = b0 + draw(_real(-0.03, 0.03))
            for name in ("pan", "speed", "turn_rate", "fov_min", "fov_max"):
                o[_I[name]] = draw(_real(*_FIELD_RANGES[name]))
            if kind == 2:  # an odd value anywhere
                o[draw(st.integers(0, len(o) - 1))] = draw(_ODD)
            if kind == 3:
                halted.add(agent)
            obs[agent] = o
        steps.append((obs, halted))
    return steps


_ENV = formation_env.parallel_env("aibo-diamond", course="straight-6m")


_GAIN_CHOICES = st.fixed_dictionaries(
    {},
    optional={
        "max_reverse": st.sampled_from([0.0, 0.5, 1.0]),
        "coast_time": st.sampled_from([0.3, 2.0]),
        "view_margin": st.sampled_from([0.0, 0.12, 1.5]),
        "offset": st.sampled_from([0.05, 0.12, 0.5]),
        "max_turn": st.sampled_from([0.2, 1.0]),
    },
)


@pytest.fixture(scope="module")
def forward_env(forward_diamond):
    """``_ENV`` with followers that cannot reverse."""
    return formation_env.parallel_env(forward_diamond, course="straight-6m")


@pytest.mark.parametrize("reverse", [True, False])
@pytest.mark.parametrize("law", ["align", "l-psi", "vtp"])
@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_generated_sequences_equal_reference(law, reverse, forward_env, data):
    env = _ENV if reverse else forward_env
    gains = data.draw(_GAIN_CHOICES)
    controller = FormationController(env, law=law, **gains)
    reference = ReferenceController(env, law=law, **gains)
    for obs, halted in data.draw(sequences(_ENV.possible_agents)):
        actions, expected = controller.act(obs, halted), reference.act(obs, halted)
        assert list(actions) == list(expected)
        for agent in actions:
            assert same(actions[agent], expected[agent])
            assert actions[agent].dtype == np.float32 and actions[agent].shape == (3,)
        for agent in _ENV.possible_agents:
            for name in _TRACKER_FIELDS:
                got = getattr(controller.trackers[agent], name)
                assert same(got, getattr(reference.trackers[agent], name)), (agent, name)


_OPS = st.lists(
    st.one_of(
        st.tuples(st.just("step"), _real(-0.4, 0.4), _real(-2.0, 2.0)),
        st.tuples(st.just("update"), _real(0.0, 2.0), _real(-3.2, 3.2)),
        st.tuples(st.just("update"), _real(0.0, 2.0), _real(-3.2, 3.2)),
        st.tuples(st.just("restart"), st.just(0.0), st.just(0.0)),
    ),
    max_size=60,
)


@settings(max_examples=200, deadline=None)
@given(ops=_OPS, window=st.tuples(_real(-2.0, 2.0), _real(-2.0, 2.0)), heading=_real(-4.0, 4.0))
def test_tracker_equals_reference(ops, window, heading):
    params = (0.1, 0.15, 0.03, 0.04, 0.15, 2.0, 1.0, 0.4, 0.15, 0.01, 0.05, 0.12)
    tracker, reference = TargetTracker(*params), ReferenceTracker(*params)
    for op, a, b in ops:
        if op == "step":
            tracker.step(float(a), float(b))
            reference.step(float(a), float(b))
        elif op == "update":
            tracker.update(float(a), float(b))
            reference.update(float(a), float(b))
        else:
            tracker.restart()
            reference.restart()
        for name in (*_TRACKER_FIELDS, "stale", "target_speed"):
            assert same(getattr(tracker, name), getattr(reference, name)), name
        assert same(tracker.relative(), reference.relative())
        kept, want = (
            tracker.view_heading(heading, *window),
            reference.view_heading(heading, *window),
        )
        assert (kept is None) == (want is None)
        assert kept is None or same(kept, want)


# --- Batches ------------------------------------------------------------------------------------


def recorded(course, seed, law="l-psi"):
    """Observations and actions of one episode driven by the one-team controller."""
    env = formation_env.parallel_env(
        "aibo-diamond", course=course, max_cycles=300, detection=noise_model("blob-bursts")
    )
    controller = FormationController(env, law=law)
    obs, _ = env.reset(seed=seed)
    agents, rows, acts = env.possible_agents, [], []
    while env.agents:
        actions = controller.act(obs)
        rows.append(np.stack([obs[a] for a in agents]))
        acts.append(np.stack([actions[a] for a in agents]))
        obs, *_ = env.step(actions)
    return env, np.stack(rows), np.stack(acts)


_BATCH = [("turns", 0), ("turns", 1), ("straight-6m", 2), ("obstacles", 3), ("turns", 4)]


def test_batch_of_teams_equals_one_team_each():
    episodes = [recorded(course, seed) for course, seed in _BATCH]
    env = episodes[0][0]
    batch = BatchFormationController.from_env(env, num_teams=len(episodes))
    steps = max(len(obs) for _, obs, _ in episodes)
    n = len(env.possible_agents)
    for t in range(steps):
        obs = np.zeros((len(episodes), n, len(layout.OBSERVATION)), dtype=np.float32)
        active = np.zeros((len(episodes), n), dtype=bool)
        for b, (_, rows, _) in enumerate(episodes):
            if t < len(rows):  # episodes of different lengths
                obs[b], active[b] = rows[t], True
        out = batch.act(obs, active=active)
        for b, (_, rows, acts) in enumerate(episodes):
            if t < len(rows):
                assert out[b].tobytes() == acts[t].tobytes(), (t, b)
            else:
                assert not out[b].any()


def test_reset_of_one_team_forgets_only_that_team():
    episodes = [recorded(course, seed) for course, seed in _BATCH[:4]]
    env = episodes[0][0]
    batch = BatchFormationController.from_env(env, num_teams=4)
    prefix = 40  # team 2 first drives another episode's start, then starts its own
    for t in range(prefix):
        obs = np.stack([rows[t] for _, rows, _ in episodes])
        obs[2] = episodes[3][1][t]
        out = batch.act(obs)
        for b in (0, 1, 3):
            assert out[b].tobytes() == episodes[b][2][t].tobytes()
    before = batch.bank.state.copy()
    batch.reset(teams=[2])
    assert not batch.bank.state[2].any() and not batch.has_edge[2].any()
    assert not batch.bank.has_track[2].any() and not batch.bank.updates[2].any()
    assert np.array_equal(np.delete(batch.bank.state, 2, 0), np.delete(before, 2, 0))
    assert batch.has_edge[[0, 1, 3]].all()
    steps = min(len(rows) for _, rows, _ in episodes) - prefix
    for t in range(steps):
        obs = np.stack([rows[t + prefix] for _, rows, _ in episodes])
        obs[2] = episodes[2][1][t]
        out = batch.act(obs)
        for b in (0, 1, 3):
            assert out[b].tobytes() == episodes[b][2][t + prefix].tobytes()
        assert out[2].tobytes() == episodes[2][2][t].tobytes()


def test_batch_halted_and_shapes():
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    batch = BatchFormationController.from_env(env, num_teams=3, law="vtp")
    obs, _ = env.reset(seed=0)
    row = np.stack([obs[a] for a in env.possible_agents])
    halted = np.zeros((3, 4), dtype=bool)
    halted[1] = True
    for _ in range(3):
        out = batch.act(np.stack([row] * 3), halted)
    assert out.shape == (3, 4, 3) and out.dtype == np.float32
    assert not out[1, :, :2].any() and out[1, 1:, 2].any()  # halted: pan only
    assert np.array_equal(out[0], out[2]) and out[0, 1:, :2].any()
    assert batch.tracker(0, "Ubu").has_track
    with pytest.raises(ValueError, match="observations"):
        batch.act(np.zeros((2, 4, 18), dtype=np.float32))
    with pytest.raises(ValueError, match="halted"):
        batch.act(np.stack([row] * 3), np.zeros((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="num_teams"):
        BatchFormationController.from_env(env, num_teams=0)


def test_controller_survives_pickle_and_copy():
    # Vector envs pickle the wrappers that hold a controller.
    env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
    controller = FormationController(env)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(controller.act(obs))
    clones = [pickle.loads(pickle.dumps(controller)), copy.deepcopy(controller)]
    for clone in clones:
        assert clone.trackers["Ubu"].px == controller.trackers["Ubu"].px
    expected = controller.act(obs)
    for clone in clones:
        actions = clone.act(obs)
        assert all(actions[a].tobytes() == expected[a].tobytes() for a in expected)
        assert clone.trackers["Ubu"].updates == controller.trackers["Ubu"].updates
