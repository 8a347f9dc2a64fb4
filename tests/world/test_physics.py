from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.world.config import Dynamics, Obstacle
from formation_env.world.physics import World

R = 0.15
DYN = Dynamics()  # max_speed 0.3, max_turn_rate 1.5, accelerations 0.6 and 6.0
SLOP = 0.003


def sink(closing_speed: float, w: World) -> float:
    """How deep a robot may sink into what it hits: one substep of closing, plus slop."""
    return closing_speed * w.dt / 2 + SLOP


def world(positions, headings=None, *, radii=None, dynamics=None, **kwargs) -> World:
    p = np.asarray(positions, dtype=float)
    n = len(p)
    h = np.zeros(n) if headings is None else headings
    r = np.full(n, R) if radii is None else radii
    return World(p, h, r, dynamics or [DYN] * n, **kwargs)


def drive(w: World, forward, turn, steps: int) -> Iterator[np.ndarray]:
    """Step ``w`` ``steps`` times, yielding the positions after each step."""
    f, t = np.broadcast_to(forward, (w.n,)), np.broadcast_to(turn, (w.n,))
    for _ in range(steps):
        w.step(f, t)
        yield w.positions


def run(w: World, forward, turn, steps: int) -> None:
    for _ in drive(w, forward, turn, steps):
        pass


def test_forward_at_steady_state_moves_speed_times_dt_along_heading():
    heading = 0.7
    w = world([[1.0, -2.0]], [heading])
    run(w, 0.2, 0.0, 10)  # ramp: 0.2 m/s at 0.6 m/s^2 takes 4 steps
    before = w.positions[0]
    w.step(np.array([0.2]), np.array([0.0]))
    delta = w.positions[0] - before
    expected = 0.2 * 0.1 * np.array([math.cos(heading), math.sin(heading)])
    np.testing.assert_allclose(delta, expected, atol=1e-12)
    assert w.speeds[0] == pytest.approx(0.2)
    assert w.headings[0] == pytest.approx(heading, abs=1e-12)
    assert w.time == pytest.approx(1.1)


def test_limits_clip_and_acceleration_ramps():
    w = world([[0.0, 0.0], [5.0, 0.0]])
    speeds, turns = [], []
    for _ in range(8):
        w.step(np.array([10.0, -10.0]), np.array([100.0, -100.0]))
        speeds.append(w.speeds)
        turns.append(w.turn_rates)
    s, t = np.array(speeds), np.array(turns)
    np.testing.assert_allclose(s[:, 0], [0.06, 0.12, 0.18, 0.24, 0.3, 0.3, 0.3, 0.3])
    np.testing.assert_allclose(s[:, 1], -s[:, 0])
    np.testing.assert_allclose(t[:, 0], [0.6, 1.2, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5])
    np.testing.assert_allclose(t[:, 1], -t[:, 0])
    # Braking is rate-limited too.
    w.step(np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(w.speeds, [0.24, -0.24])
    np.testing.assert_allclose(w.turn_rates, [0.9, -0.9])


def test_per_robot_dynamics():
    slow = Dynamics(max_speed=0.1, max_acceleration=10.0)
    w = world([[0.0, 0.0], [2.0, 0.0]], dynamics=[slow, DYN])
    w.step(np.array([1.0, 1.0]), np.zeros(2))
    np.testing.assert_allclose(w.speeds, [0.1, 0.06])


def test_turning_on_the_spot_and_heading_wrap():
    w = world([[0.0, 0.0]], [3.0])
    run(w, 0.0, 1.0, 5)  # turn rate reaches 1.0 rad/s after 2 steps
    np.testing.assert_allclose(w.positions[0], [0.0, 0.0], atol=1e-12)
    h = w.headings[0]
    assert -math.pi < h <= math.pi
    assert h == pytest.approx(3.0 + 0.06 + 0.1 * 4 - 2.0 * math.pi, abs=1e-9)


def test_forward_and_turn_follow_a_circle():
    v, omega = 0.2, 0.5
    w = world([[0.0, 0.0]], [0.0], substeps=8)
    run(w, v, omega, 10)  # past the ramps: steady state
    radius = v / omega
    centres = []
    for _ in range(130):  # about a whole circle (2 pi / 0.05 per step)
        w.step(np.array([v]), np.array([omega]))
        p, h = w.positions[0], w.headings[0]
        centres.append(p + radius * np.array([-math.sin(h), math.cos(h)]))
    centres = np.array(centres)
    # The instantaneous centre of curvature stays put (Euler drift is tiny).
    dists = np.linalg.norm(centres - centres[0], axis=1)
    assert dists.max() < 0.01


@pytest.mark.parametrize("offset", [0.0, 0.02], ids=["head-on", "glancing"])
def test_robots_driven_into_each_other_do_not_overlap(offset):
    w = world([[0.0, 0.0], [1.0, offset]], [0.0, math.pi])
    distances, pairs = [], set()
    for p in drive(w, 0.3, 0.0, 60):
        distances.append(np.linalg.norm(p[0] - p[1]))
        pairs.update(w.contact_pairs)
        assert w.colliding.tolist() == [w.contacts > 0] * 2
    assert pairs == {(1, 0)}
    assert min(distances) >= 2 * R - sink(0.6, w)
    if offset:  # they slide past each other
        assert distances[-1] > 1.0
    else:  # they stop, pushed back out and held
        assert min(distances[-20:]) >= 2 * R - SLOP
        assert w.contacts == 1
        assert abs(w.positions[:, 1]).max() < 1e-9


def test_no_contacts_when_apart():
    w = world([[0.0, 0.0], [3.0, 0.0]], arena=(-1.0, -1.0, 4.0, 1.0))
    for _ in drive(w, 0.1, 0.0, 3):
        assert w.contacts == 0
        assert w.contact_pairs == []
        assert not w.colliding.any()


def test_robot_pushes_a_stopped_robot():
    w = world([[0.0, 0.0], [0.5, 0.0]])
    f = np.array([0.3, 0.0])
    distances = []
    for _ in range(60):
        w.step(f, np.zeros(2))
        p = w.positions
        distances.append(np.linalg.norm(p[0] - p[1]))
    assert min(distances) >= 2 * R - sink(0.3, w)
    assert min(distances[-20:]) >= 2 * R - SLOP
    assert w.positions[1, 0] > 0.8  # shoved along, more slowly than the pusher drives
    assert abs(w.positions[:, 1]).max() < 1e-9
    assert w.colliding.all()


def test_no_sideways_drift_after_a_push():
    # Robot 1 rams robot 0 from the side, then backs off; robot 0 then drives on
    # along its heading with no sideways velocity left over.
    w = world([[0.0, 0.0], [0.0, -0.6]], [0.0, math.pi / 2])
    for _ in range(30):
        w.step(np.array([0.0, 0.3]), np.zeros(2))
    assert w.positions[0, 1] > 0.1  # pushed sideways
    for _ in range(10):
        w.step(np.array([0.0, -0.3]), np.zeros(2))
    run(w, [0.2, 0.0], 0.0, 10)
    before = w.positions[0]
    w.step(np.array([0.2, 0.0]), np.zeros(2))
    np.testing.assert_allclose(w.positions[0] - before, [0.02, 0.0], atol=1e-9)
    assert w.headings[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "obstacle",
    [
        Obstacle(((1.0, -1.0), (1.0, 1.0)), thickness=0.02),
        Obstacle(((1.0, -1.0), (2.0, -1.0), (2.0, 1.0), (1.0, 1.0))),
        # Non-convex (an L): split into convex parts.
        Obstacle(((1.0, -1.0), (3.0, -1.0), (3.0, -0.5), (1.5, -0.5), (1.5, 1.0), (1.0, 1.0))),
    ],
    ids=["wall", "box", "l-shape"],
)
@pytest.mark.parametrize("heading", [0.0, 0.3], ids=["square", "oblique"])
def test_robot_does_not_pass_through_an_obstacle(obstacle, heading):
    w = world([[0.0, 0.0]], [heading], obstacles=[obstacle])
    face = 1.0 - (obstacle.thickness / 2 if len(obstacle.vertices) == 2 else 0.0)
    xs, hit = [], False
    for p in drive(w, 0.3, 0.0, 80):
        xs.append(p[0, 0])
        hit |= w.contacts > 0
    assert hit
    assert max(xs) <= face - R + sink(0.3, w)
    assert max(xs[-20:]) <= face - R + SLOP
    assert w.contact_pairs == [(0, -1)]
    if heading:  # it slides along the face, still facing the way it was
        assert w.positions[0, 1] > 0.3
        assert w.headings[0] == pytest.approx(heading, abs=1e-9)


def test_arena_walls_hold_robots_in():
    starts = [[0, 0], [0.4, 0], [-0.4, 0], [0, 0.4], [0, -0.4]]
    w = world(starts, [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.8], arena=(-1, -1, 1, 1))
    limit = 1.0 - R + sink(0.3, w)
    for p in drive(w, 0.3, 0.0, 100):
        assert (np.abs(p) <= limit).all()
    assert (np.abs(w.positions) <= 1.0 - R + SLOP).all()


def _scene(n, rng):
    return world(
        rng.uniform(-0.8, 0.8, size=(n, 2)) * [1.0, 0.3] + np.arange(n)[:, None] * [0.0, 0.35],
        rng.uniform(-math.pi, math.pi, size=n),
        obstacles=[Obstacle(((0.0, 2.5), (0.5, 2.0), (1.0, 2.5))), Obstacle(((-1, -1), (1, -1)))],
        arena=(-2.0, -2.0, 2.0, 3.0),
    )


def _episode(n=5, steps=200):
    rng = np.random.default_rng(7)
    w = _scene(n, rng)
    for _ in range(steps):
        w.step(rng.uniform(-0.4, 0.4, size=n), rng.uniform(-2.0, 2.0, size=n))
    return w


def test_determinism_bit_identical():
    a, b = _episode(), _episode()
    assert a.positions.tobytes() == b.positions.tobytes()
    assert a.headings.tobytes() == b.headings.tobytes()
    assert a.speeds.tobytes() == b.speeds.tobytes()


def test_a_batch_of_worlds_steps_each_as_it_steps_alone():
    from formation_env.world.batch_physics import BatchWorld

    alone = _episode()
    rng = np.random.default_rng(7)
    teams = [_scene(5, rng)] + [_scene(5, np.random.default_rng(k)) for k in (1, 2)]
    batch = BatchWorld(teams)
    others = np.random.default_rng(3)
    for _ in range(200):
        forward = others.uniform(-0.4, 0.4, size=(3, 5))
        turn = others.uniform(-2.0, 2.0, size=(3, 5))
        forward[0], turn[0] = rng.uniform(-0.4, 0.4, size=5), rng.uniform(-2.0, 2.0, size=5)
        batch.advance(forward, turn)
    assert batch.positions[0].tobytes() == alone.positions.tobytes()
    assert batch.headings[0].tobytes() == alone.headings.tobytes()
    assert batch.speeds[0].tobytes() == alone.speeds.tobytes()


def test_determinism_across_processes():
    script = (
        "import sys; sys.path.insert(0, {path!r}); "
        "from test_physics import _episode; print(_episode().positions.tobytes().hex())"
    ).format(path=str(__import__("pathlib").Path(__file__).parent))
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=60
    ).stdout.strip()
    assert out == _episode().positions.tobytes().hex()


def test_read_backs_are_fresh_arrays():
    w = world([[0.0, 0.0], [1.0, 0.0]])
    w.step(np.array([0.1, 0.1]), np.array([0.5, 0.0]))
    for name in ("positions", "headings", "speeds", "turn_rates", "radii"):
        a = getattr(w, name)
        a[...] = 99.0
        assert not (getattr(w, name) == 99.0).any()
    assert w.positions.shape == (2, 2)
    assert w.headings.shape == w.speeds.shape == w.turn_rates.shape == (2,)


def test_teleport():
    w = world([[0.0, 0.0], [1.0, 0.0]])
    run(w, 0.2, 0.3, 5)
    w.teleport(1, (3.0, 4.0), 7.0)
    np.testing.assert_array_equal(w.positions[1], [3.0, 4.0])
    assert w.headings[1] == pytest.approx(7.0 - 2 * math.pi)
    assert w.speeds[1] == 0.0 and w.turn_rates[1] == 0.0
    with pytest.raises(ScenarioError, match=r"^i:"):
        w.teleport(2, (0.0, 0.0), 0.0)


@pytest.mark.parametrize(
    ("forward", "turn", "field"),
    [
        ([0.1], [0.0, 0.0], "forward"),
        ([0.1, 0.1], [0.0], "turn"),
        ([0.1, np.nan], [0.0, 0.0], "forward"),
        ([0.1, 0.1], [np.nan, 0.0], "turn"),
        ([np.inf, 0.1], [0.0, 0.0], "forward"),
        ([0.1, 0.1], [0.0, -np.inf], "turn"),
        ("fast", [0.0, 0.0], "forward"),
        ([[0.1, 0.1]], [0.0, 0.0], "forward"),
        (0.1, [0.0, 0.0], "forward"),
    ],
)
def test_bad_commands_raise_naming_the_argument(forward, turn, field):
    w = world([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ScenarioError) as info:
        w.step(forward, turn)
    assert info.value.field == field


def test_commands_accept_lists_and_integers():
    w = world([[0.0, 0.0], [1.0, 0.0]])
    w.step([1, 0], [0, 0])
    np.testing.assert_allclose(w.speeds, [0.06, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"positions": [[0.0, 0.0, 0.0]]}, "positions"),
        ({"positions": []}, "positions"),
        ({"positions": [[0.0, np.nan]]}, "positions"),
        ({"headings": [0.0, 0.0]}, "headings"),
        ({"radii": [0.0]}, "radii"),
        ({"radii": [-0.1]}, "radii"),
        ({"dynamics": []}, "dynamics"),
        ({"dynamics": ["fast"]}, "dynamics"),
        ({"obstacles": [((0, 0), (1, 1))]}, "obstacles"),
        ({"arena": (1.0, 0.0, 0.0, 1.0)}, "arena"),
        ({"arena": (0.0, 0.0, 1.0)}, "arena"),
        ({"dt": 0.0}, "dt"),
        ({"dt": math.inf}, "dt"),
        ({"substeps": 0}, "substeps"),
        ({"substeps": 1.5}, "substeps"),
    ],
)
def test_bad_world_arguments_raise_naming_the_argument(kwargs, field):
    args = {
        "positions": [[0.0, 0.0]],
        "headings": [0.0],
        "radii": [R],
        "dynamics": [DYN],
    } | kwargs
    with pytest.raises(ScenarioError) as info:
        World(**args)
    assert info.value.field == field
