"""The small step kernels agree with the numpy expressions they replace, bit for bit."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from formation_env.core.leaders import LeaderPaths
from formation_env.kernels.drive import in_unit_box, read_rows, split_commands
from formation_env.world.angles import wrap_angle
from formation_env.world.courses import PathFollower, course

angles = st.one_of(
    st.floats(-1e4, 1e4),
    st.sampled_from([0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -3 * math.pi, 1e-300]),
)


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, (2, 7, 6), elements=angles))
def test_read_rows_wraps_as_wrap_angle(got: np.ndarray) -> None:
    n, position, angle = 3, 1, 4
    positions, raw, headings = np.empty((2, n, 2)), np.empty((2, n)), np.empty((2, n))
    read_rows(got, n, position, angle, positions, raw, headings)
    np.testing.assert_array_equal(positions, got[:, :n, position : position + 2])
    np.testing.assert_array_equal(raw, got[:, :n, angle])
    want = wrap_angle(got[:, :n, angle])
    assert want.tobytes() == headings.tobytes()  # also the sign of zero


@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, (3, 4, 3), elements=st.floats(-1, 1)),
    arrays(np.float64, (3, 4), elements=st.floats(0.0, 10.0)),
)
def test_split_commands_is_the_broadcast_product(commands: np.ndarray, tops: np.ndarray) -> None:
    out = [np.empty((3, 4)) for _ in range(3)]
    split_commands(commands, tops[0], tops[1], tops[2], *out)
    for k in range(3):
        assert out[k].tobytes() == (commands[:, :, k] * tops[k]).tobytes()


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, (4, 3), elements=st.floats(allow_nan=True, allow_infinity=True)))
def test_in_unit_box_is_numpys_check(values: np.ndarray) -> None:
    want = bool(np.isfinite(values).all() and (np.abs(values) <= 1.0).all())
    assert in_unit_box(values) == want


def test_in_unit_box_edges() -> None:
    assert in_unit_box(np.array([[1.0, -1.0, 0.0]]))
    assert not in_unit_box(np.array([[np.nextafter(1.0, 2.0), 0.0, 0.0]]))
    assert not in_unit_box(np.array([[np.nan, 0.0, 0.0]]))
    assert not in_unit_box(np.array([[-np.inf, 0.0, 0.0]]))


def test_progress_of_one_team_is_the_batch_progress() -> None:
    turns = course("turns")
    paths = LeaderPaths(turns, 3)
    follower = PathFollower(turns, np.zeros(2), 0.0)
    follower.skip_to(np.array([1.5, 0.2]))
    paths.set(1, follower)
    paths._done[2] = True
    whole = paths.progress
    assert whole[1] > 0.0 and whole[2] == 1.0
    assert [paths.progress_of(t) for t in range(3)] == whole.tolist()
