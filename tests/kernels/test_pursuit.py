"""The compiled pure pursuit steers exactly as PathFollower.command does."""

import numpy as np
import pytest

from formation_env.core.leaders import LeaderPaths
from formation_env.world.courses import COURSES, PathFollower


@pytest.mark.parametrize("name", list(COURSES))
def test_batched_pursuit_equals_the_python_follower(name: str) -> None:
    course = COURSES[name]
    rng = np.random.default_rng(7)
    teams = 6
    paths = LeaderPaths(course, teams)
    singles = []
    for t in range(teams):
        follower = PathFollower(course, rng.uniform(-1, 1, 2), 0.0)
        if t % 2:
            follower.skip_to(rng.uniform(0, 3, 2))
        paths.set(t, PathFollower(course, np.zeros(2), 0.0))
        paths.set(t, follower)
        singles.append(follower)
    # Random walks near the paths, with some teams paused on some steps.
    position = np.array([f.points[0] for f in singles], dtype=np.float64)
    heading = rng.uniform(-np.pi, np.pi, teams)
    for step in range(400):
        drive = rng.random(teams) > 0.1
        # The leader is robot 1 of 3 (the others' commands are not touched).
        forward = np.full((teams, 3), -1.0)
        turn = np.full((teams, 3), -1.0)
        pos3 = np.repeat(position[:, None, :], 3, axis=1)
        head3 = np.repeat(heading[:, None], 3, axis=1)
        paths.command(drive, pos3, head3, np.ones(teams, dtype=np.int64), forward, turn)
        assert (forward[:, [0, 2]] == -1.0).all() and (turn[:, [0, 2]] == -1.0).all()
        for t, follower in enumerate(singles):
            if drive[t]:
                want = follower.command(position[t], float(heading[t]))
                assert (forward[t, 1], turn[t, 1]) == want, (step, t)
                assert follower.done == paths.done[t]
                assert follower.progress == paths.progress[t]
            else:
                assert forward[t, 1] == 0.0 and turn[t, 1] == 0.0
        position += np.column_stack([np.cos(heading), np.sin(heading)]) * forward[:, 1:2] * 0.3
        position += rng.normal(0.0, 0.01, position.shape)
        heading += turn[:, 1] * 0.1 + rng.normal(0.0, 0.02, teams)
    assert paths.progress.max() > 0.2
