"""The reassignment process before its first reset: a clear ResetNeeded, not an AttributeError."""

from __future__ import annotations

import gymnasium
import pytest

import formation_env  # noqa: F401 (registers the envs)
from formation_env.errors import ResetNeededError
from formation_env.wrappers.reassignment import Reassignment


@pytest.mark.parametrize("call", ["mask", "observation", "metrics", "per_robot", "apply"])
def test_reading_the_episode_before_reset_says_to_call_reset(call):
    process = Reassignment()
    args = (0,) if call == "apply" else ()
    with pytest.raises(ResetNeededError, match=r"call reset\(\) first"):
        getattr(process, call)(*args)


def test_action_masks_before_reset_is_gymnasiums_reset_needed():
    env = gymnasium.make("formation_env/TargetReassignment-v0").unwrapped
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.action_masks()
    env.reset(seed=0)
    assert env.action_masks().any()
