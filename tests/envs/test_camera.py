"""Tests for the follow camera: the team stays in the frame, the view eases, frames repeat."""

from __future__ import annotations

import numpy as np
import pytest

import formation_env
from formation_env.baselines.policy import make_policy
from formation_env.envs.camera import MIN_SPAN, Camera
from formation_env.envs.rendering import Renderer
from formation_env.errors import ScenarioError
from formation_env.world.courses import COURSES

AREA = (0, 22, 640, 458)


def episode_views(scenario: str, course: str, max_cycles: int = 3000):
    """Every step's snapshot and the follow camera's view of it, over a scripted episode."""
    env = formation_env.parallel_env(scenario, course, max_cycles=max_cycles)
    policy = make_policy("dynamic", env)
    camera = Camera("follow", AREA)
    observations, _ = env.reset(seed=0)
    policy.reset()
    out = []
    while True:
        snap = env.snapshot()
        out.append((snap, camera.view(snap)))
        if not env.agents:
            break
        observations, *_ = env.step(policy.act(observations))
    env.close()
    return out


@pytest.mark.parametrize("course", list(COURSES))
def test_follow_keeps_every_body_inside_the_frame_all_episode(course):
    views = episode_views("stairs-9-mixed", course)
    assert len(views) > 50
    x, y, w, h = AREA
    scales, fills, arena_fills = [], [], []
    arena = Camera("arena", AREA)
    for snap, view in views:
        px = view.project(snap.positions)
        r = view.scale * snap.radii
        assert (px[:, 0] - r >= x).all() and (px[:, 0] + r <= x + w).all(), snap.step
        assert (px[:, 1] - r >= y).all() and (px[:, 1] + r <= y + h).all(), snap.step
        scales.append(view.scale)
        size = np.ptp(snap.positions, axis=0) + 2 * snap.radii.max()
        fills.append(max(size[0] * view.scale / w, size[1] * view.scale / h))
        arena_fills.append(max(size * arena.view(snap).scale / np.array([w, h])))
    scales = np.array(scales)
    # zoomed in: the team spans over half the frame in its longer direction,
    # and more of it than in the arena view
    assert np.median(fills) > 0.5
    assert np.median(fills) > np.median(arena_fills)
    # smooth: the zoom never changes by more than 10% from one frame to the next
    assert np.max(np.abs(np.diff(np.log(scales)))) < np.log(1.1)


def test_follow_eases_instead_of_jumping():
    views = episode_views("aibo-diamond", "turns", max_cycles=200)
    centres = np.array([v.world_box(AREA) for _, v in views])
    mids = (centres[:, :2] + centres[:, 2:]) / 2
    steps = np.hypot(*np.diff(mids, axis=0).T)
    # the view's centre moves at most a little faster than the robots (0.5 m/s at 0.1 s)
    assert steps.max() < 0.08
    width = centres[:, 2] - centres[:, 0]
    assert width.min() >= MIN_SPAN - 1e-9


def test_same_step_same_view_and_a_new_episode_starts_afresh():
    env = formation_env.parallel_env("aibo-diamond", "turns", max_cycles=40)
    camera = Camera("follow", AREA)
    env.reset(seed=0)
    first = camera.view(env.snapshot())
    assert camera.view(env.snapshot()) == first
    for _ in range(30):
        env.step({a: np.array([1.0, 0.5, 0.0]) for a in env.agents})
        camera.view(env.snapshot())
    env.reset(seed=0)
    assert camera.view(env.snapshot()) == first


def frames(seed: int, camera: str, count: int = 25) -> list[np.ndarray]:
    env = formation_env.parallel_env(
        "stairs-9-mixed", "turns", render_mode="rgb_array", render_camera=camera
    )
    policy = make_policy("dynamic", env)
    observations, _ = env.reset(seed=seed)
    policy.reset()
    out = [env.render()]
    for _ in range(count):
        observations, *_ = env.step(policy.act(observations))
        out.append(env.render())
    env.close()
    return out


@pytest.mark.parametrize("camera", ["follow", "arena"])
def test_frames_are_deterministic_for_a_seed(camera):
    pytest.importorskip("pygame")
    a, b = frames(3, camera), frames(3, camera)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_follow_and_arena_differ():
    pytest.importorskip("pygame")
    assert not np.array_equal(frames(0, "follow", 2)[-1], frames(0, "arena", 2)[-1])


def test_an_unknown_camera_names_the_option():
    with pytest.raises(
        ScenarioError, match=r"^render_camera: must be one of \['follow', 'arena'\]"
    ):
        formation_env.parallel_env(render_camera="zoom")
    with pytest.raises(ValueError, match="camera"):
        Renderer("rgb_array", camera="zoom")
    with pytest.raises(ValueError, match="camera"):
        Camera("zoom", AREA)


def test_annotate_marks_waiting_robots_and_switches():
    env = formation_env.parallel_env("aibo-diamond")
    env.reset(seed=0)
    env.annotate(["Poli"], switches=2)
    snap = env.snapshot()
    assert snap.waiting == tuple(n == "Poli" for n in env.possible_agents)
    assert snap.switches == 2
    assert set(snap.sensors) <= {"", *snap.sensor_names}
    env.reset(seed=0)
    assert not any(env.snapshot().waiting) and env.snapshot().switches is None
    with pytest.raises(KeyError):
        env.annotate(["Nobody"])


@pytest.mark.parametrize("camera", ["follow", "arena"])
def test_pettingzoo_render_test_passes_with_either_camera(camera):
    from pettingzoo.test import render_test

    pytest.importorskip("pygame")
    render_test(
        lambda render_mode=None: formation_env.env(
            render_mode=render_mode, max_cycles=10, render_camera=camera
        )
    )


def test_the_caption_names_waiting_robots_and_fits_its_room():
    from dataclasses import replace

    from formation_env.envs.overlays import caption

    env = formation_env.parallel_env("stairs-9-mixed", "turns")
    env.reset(seed=0)
    env.annotate(env.possible_agents[:6], switches=3)
    snap = env.snapshot()
    wide = caption(snap, 200)
    assert "switches 3" in wide and "waiting: r0, r1, r2, r3, r4, r5" in wide
    narrow = caption(snap, 56)
    assert len(narrow) <= 56 and "switches 3" in narrow and narrow.endswith(("+5", "+4", "+3"))
    assert "step" not in narrow
    assert "waiting" not in caption(replace(snap, waiting=()), 56)


@pytest.mark.parametrize("scenario", ["stairs-9-mixed", "grid-16-type4"])
def test_names_never_overlap_each_other_or_the_minimap_over_an_episode(scenario):
    pytest.importorskip("pygame")
    from formation_env.envs.labels import Box
    from formation_env.envs.overlays import minimap_rect

    env = formation_env.parallel_env(scenario, "turns", render_mode="rgb_array", max_cycles=300)
    policy = make_policy("dynamic", env)
    observations, _ = env.reset(seed=0)
    policy.reset()
    named = 0
    while env.agents:
        observations, *_ = env.step(policy.act(observations))
        if env._core.steps[0] % 25:
            continue
        env.render()
        renderer = env._renderer
        boxes = list(renderer.label_boxes.values())
        minimap = Box(*minimap_rect(env.snapshot(), renderer.camera.area))
        assert not any(a.overlaps(b) for k, a in enumerate(boxes) for b in boxes[:k])
        assert not any(b.overlaps(minimap) for b in boxes)
        named += len(boxes)
    env.close()
    assert named > 0


def test_run_writes_a_video_with_the_chosen_camera(tmp_path, capsys):
    pytest.importorskip("pygame")
    iio = pytest.importorskip("imageio.v3")
    from formation_env.cli import main

    for camera in ("arena", "follow"):
        path = tmp_path / f"{camera}.gif"
        argv = ["run", "--max-cycles", "3", "--camera", camera, "--labels", "key"]
        assert main([*argv, "--video", str(path)]) == 0
        assert iio.imread(path, index=None).shape[0] == 4
    capsys.readouterr()
    arena, follow = (iio.imread(tmp_path / f"{c}.gif", index=0) for c in ("arena", "follow"))
    assert not np.array_equal(arena, follow)
