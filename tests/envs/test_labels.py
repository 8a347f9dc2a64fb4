"""Robot names in rendered frames: where they go, that they never overlap, and turning them off."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import render_test

import formation_env
from formation_env.envs.labels import Box, label_order, place_labels
from formation_env.errors import ScenarioError

FRAME = (0, 0, 640, 480)


def test_boxes_overlap_only_when_they_share_area():
    a = Box(0, 0, 10, 10)
    assert a.overlaps(Box(5, 5, 10, 10))
    assert not a.overlaps(Box(10, 0, 10, 10))  # touching edges
    assert a.hits_circle(15, 5, 6) and not a.hits_circle(15, 5, 5)


def test_a_label_goes_on_the_side_away_from_the_team():
    centres = np.array([[100, 100], [200, 100]])
    boxes = place_labels(centres, [10, 10], [(20, 12)] * 2, [0, 1], FRAME)
    assert boxes[0].x + boxes[0].w <= 100 - 10  # left of the left robot
    assert boxes[1].x >= 200 + 10  # right of the right robot


def test_crowded_labels_never_overlap_and_skip_rather_than_cover():
    rng = np.random.default_rng(3)
    centres = rng.uniform(40, 90, size=(30, 2))  # 30 robots in a 50 px square
    boxes = place_labels(centres, [4.0] * 30, [(14, 12)] * 30, list(range(30)), FRAME)
    assert 0 < len(boxes) < 30
    placed = list(boxes.values())
    assert not any(a.overlaps(b) for k, a in enumerate(placed) for b in placed[:k])
    assert not any(box.hits_circle(float(x), float(y), 4.0) for box in placed for x, y in centres)


def test_a_label_that_fits_nowhere_is_left_out():
    boxes = place_labels(np.array([[5, 5]]), [4], [(635, 475)], [0], FRAME)
    assert boxes == {}


def test_label_modes_choose_who_is_named():
    notable = np.array([False, False, True, False])
    assert label_order("all", 1, notable) == [1, 2, 0, 3]
    assert label_order("key", 1, notable) == [1, 2]
    assert label_order("none", 1, notable) == []


def frame(scenario, labels, steps=5):
    env = formation_env.parallel_env(scenario, render_mode="rgb_array", render_labels=labels)
    env.reset(seed=0)
    for _ in range(steps):
        env.step({a: np.zeros(3) for a in env.agents})
    image = env.render()
    boxes = dict(env._renderer.label_boxes)
    env.close()
    return image, boxes


@pytest.mark.parametrize("scenario", ["stairs-9-mixed", "square-8-mixed", "aibo-diamond"])
def test_every_robot_of_the_presets_is_named_without_overlaps(scenario):
    _, boxes = frame(scenario, "all")
    names = formation_env.preset(scenario).names
    assert sorted(boxes) == sorted(names)
    placed = list(boxes.values())
    assert not any(a.overlaps(b) for k, a in enumerate(placed) for b in placed[:k])


def test_none_draws_no_names_and_nothing_else_changes():
    named, boxes = frame("stairs-9-mixed", "all")
    bare, none_boxes = frame("stairs-9-mixed", "none")
    assert none_boxes == {}
    assert not np.array_equal(named, bare)
    outside = np.ones(named.shape[:2], dtype=bool)
    for box in boxes.values():
        outside[box.y : box.y + box.h, box.x : box.x + box.w] = False
    assert np.array_equal(named[outside], bare[outside])


def test_key_names_the_leader_only_when_nobody_is_lost():
    _, boxes = frame("square-8-mixed", "key", steps=1)
    env = formation_env.parallel_env("square-8-mixed")
    env.reset(seed=0)
    assert list(boxes) == [env.leader]


@pytest.mark.parametrize("labels", ["none", "key"])
def test_pettingzoo_render_test_passes_with_label_options(labels):
    render_test(
        lambda render_mode=None: formation_env.env(
            render_mode=render_mode, max_cycles=10, render_labels=labels
        )
    )


def test_an_unknown_label_mode_names_the_option():
    with pytest.raises(
        ScenarioError, match=r"^render_labels: must be one of \['all', 'key', 'none'\]"
    ):
        formation_env.parallel_env(render_labels="some")
