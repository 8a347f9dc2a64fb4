"""Tests for the pygame renderer, on hand-built snapshots (no env needed)."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled

from formation_env.envs.rendering import PALETTE, Renderer
from formation_env.envs.snapshot import Snapshot

pytest.importorskip("pygame")

OBSTACLE_CENTRE = (-0.5, 1.3)


def make_snapshot(step: int = 7) -> Snapshot:
    """A diamond: leader 0 ahead, 1 and 2 on its flanks, 3 trailing."""
    positions = np.array([[3.0, 0.0], [2.0, 0.7], [2.0, -0.7], [1.0, 0.0]])
    n = len(positions)
    # straight-line trails 1.5 m behind each robot, oldest first
    back = np.linspace(1.5, 0.0, 12)
    trails = np.stack(
        [np.stack([p[0] - back, np.full_like(back, p[1])], axis=1) for p in positions]
    )
    cx, cy = OBSTACLE_CENTRE
    square = np.array(
        [[cx - 0.3, cy - 0.3], [cx + 0.3, cy - 0.3], [cx + 0.3, cy + 0.3], [cx - 0.3, cy + 0.3]]
    )
    wall = np.array([[4.5, -1.5], [4.5, -0.8]])
    course = np.stack(
        [np.linspace(-0.5, 5.5, 40), 0.4 * np.sin(np.linspace(0, math.pi, 40))], axis=1
    )
    return Snapshot(
        names=("Gavri", "Poly", "Shayke", "Dina"),
        positions=positions,
        headings=np.zeros(n),
        radii=np.full(n, 0.15),
        pans=np.array([0.0, -0.6, 0.6, 0.5]),
        fov=np.tile([-math.radians(35), math.radians(35)], (n, 1)),
        ranges=np.array([[0.2, 1.5], [0.2, 1.5], [0.2, math.inf], [0.2, 1.5]]),
        targets=np.array([-1, 0, 0, 1], dtype=np.int64),
        leader=0,
        detected=np.array([False, False, True, True]),
        lost=np.array([False, True, False, False]),
        faulty=np.array([False, False, True, False]),
        obstacles=(square, wall),
        course=course,
        trails=trails,
        arena=(-1.0, -2.0, 6.0, 2.0),
        time=step * 0.1,
        step=step,
        title="diamond / sine",
    )


@pytest.fixture
def renderer() -> Iterator[Renderer]:
    r = Renderer("rgb_array", camera="arena")
    yield r
    r.close()


def pixel(
    frame: np.ndarray, r: Renderer, snap: Snapshot, xy: tuple[float, float]
) -> tuple[int, ...]:
    col, row = r.world_to_screen(snap, xy)
    return tuple(int(v) for v in frame[row, col])


def test_rgb_array_shape_dtype_and_content(renderer: Renderer) -> None:
    screens = [renderer.screen]
    frame = renderer.render(make_snapshot())
    screens.append(renderer.screen)
    assert screens[0] is None and screens[1] is not None
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (480, 640, 3)
    assert frame.dtype == np.uint8
    assert frame.min() < frame.max()
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5


def test_deterministic(renderer: Renderer) -> None:
    snap = make_snapshot()
    a = renderer.render(snap)
    b = renderer.render(snap)
    other = Renderer("rgb_array", camera="arena")
    try:
        c = other.render(snap)
    finally:
        other.close()
    assert a is not None and b is not None and c is not None
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)


def test_changes_between_frames(renderer: Renderer) -> None:
    a = renderer.render(make_snapshot(step=1))
    b = renderer.render(make_snapshot(step=2))
    assert a is not None and b is not None
    if renderer._font is not None:  # the caption differs only when text is drawn
        assert not np.array_equal(a, b)


def test_leader_and_obstacle_colours(renderer: Renderer) -> None:
    snap = make_snapshot()
    frame = renderer.render(snap)
    assert frame is not None
    assert pixel(frame, renderer, snap, tuple(snap.positions[0])) == PALETTE["leader"]
    assert pixel(frame, renderer, snap, tuple(snap.positions[3])) == PALETTE["follower"]
    assert pixel(frame, renderer, snap, OBSTACLE_CENTRE) == PALETTE["obstacle"]
    assert PALETTE["leader"] != PALETTE["follower"]


def test_transform_keeps_aspect_and_y_up(renderer: Renderer) -> None:
    snap = make_snapshot()
    o, x, y = renderer.world_to_screen(snap, [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert x[0] > o[0] and x[1] == o[1]  # world x to the right
    assert y[1] < o[1] and y[0] == o[0]  # world y up
    assert x[0] - o[0] == o[1] - y[1]  # same scale both ways
    corners = renderer.world_to_screen(snap, [[-1.0, -2.0], [6.0, 2.0]])
    assert (corners >= 0).all() and (corners[:, 0] < 640).all() and (corners[:, 1] < 480).all()


def test_unbounded_arena_fits_content(renderer: Renderer) -> None:
    snap = make_snapshot()
    unbounded = Snapshot(**{**snap.__dict__, "arena": (-math.inf, -math.inf, math.inf, math.inf)})
    frame = renderer.render(unbounded)
    assert frame is not None and frame.shape == (480, 640, 3)
    assert pixel(frame, renderer, unbounded, tuple(snap.positions[0])) == PALETTE["leader"]


def test_empty_trails_and_no_obstacles(renderer: Renderer) -> None:
    snap = make_snapshot()
    bare = Snapshot(**{**snap.__dict__, "trails": np.zeros((4, 0, 2)), "obstacles": ()})
    frame = renderer.render(bare)
    assert frame is not None and frame.shape == (480, 640, 3)


@pytest.mark.parametrize(("width", "height", "name"), [(630, 480, "width"), (640, 470, "height")])
def test_size_must_be_multiple_of_16(width: int, height: int, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        Renderer("rgb_array", width=width, height=height)


def test_unknown_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        Renderer("ansi")


def test_custom_size() -> None:
    r = Renderer("rgb_array", width=320, height=240)
    try:
        frame = r.render(make_snapshot())
    finally:
        r.close()
    assert frame is not None and frame.shape == (240, 320, 3)


def test_missing_pygame_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pygame", None)
    r = Renderer("rgb_array")  # construction never imports pygame
    with pytest.raises(DependencyNotInstalled, match=r'pip install "formation-env\[viz\]"'):
        r.render(make_snapshot())
    assert r.screen is None


def test_human_mode_headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    r = Renderer("human", fps=1000)
    try:
        for step in range(3):
            assert r.render(make_snapshot(step)) is None
        opened = r.screen is not None and r.clock is not None
    finally:
        r.close()
    assert opened
    assert r.screen is None
    r.close()  # idempotent


def test_nine_robots_with_trails(renderer: Renderer) -> None:
    rng = np.random.default_rng(0)
    snap = make_snapshot()
    n = 9
    nine = Snapshot(
        **{
            **snap.__dict__,
            "names": tuple(f"r{i}" for i in range(n)),
            "positions": rng.uniform([0, -1.5], [5, 1.5], (n, 2)),
            "headings": rng.uniform(-1, 1, n),
            "radii": np.full(n, 0.15),
            "pans": rng.uniform(-1, 1, n),
            "fov": np.tile([-0.6, 0.6], (n, 1)),
            "ranges": np.tile([0.2, 1.5], (n, 1)),
            "targets": np.array([-1, 0, 0, 1, 1, 2, 3, 4, 5], dtype=np.int64),
            "detected": rng.random(n) < 0.5,
            "lost": rng.random(n) < 0.2,
            "faulty": rng.random(n) < 0.2,
            "trails": np.repeat(rng.uniform(0, 1, (n, 1, 2)), 50, axis=1),
        }
    )
    first = renderer.render(nine)
    again = renderer.render(nine)
    assert first is not None and again is not None
    assert first.shape == (480, 640, 3) and np.array_equal(first, again)
    # Speed is measured in benchmarks/bench_env.py, not asserted here.


def _frames(renderer: Renderer, count: int = 10) -> list[np.ndarray]:
    frames = [renderer.render(make_snapshot(step)) for step in range(count)]
    assert all(f is not None for f in frames)
    return frames  # type: ignore[return-value]


def test_write_gif(renderer: Renderer, tmp_path: Path) -> None:
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("PIL", reason="GIF writing needs pillow")
    path = tmp_path / "episode.gif"
    iio.imwrite(path, np.stack(_frames(renderer)), extension=".gif", duration=100, loop=0)
    back = iio.imread(path, index=None)
    assert back.shape[0] == 10 and back.shape[1:3] == (480, 640)


def test_write_mp4(renderer: Renderer, tmp_path: Path) -> None:
    imageio = pytest.importorskip("imageio")
    pytest.importorskip(
        "imageio_ffmpeg", reason="imageio's ffmpeg plugin (imageio-ffmpeg) is not installed"
    )
    path = tmp_path / "episode.mp4"
    imageio.mimwrite(path, _frames(renderer), fps=10, macro_block_size=16)
    assert path.stat().st_size > 0
