"""line_of_sight's argument checks: what it accepts, what it rejects and the field it names."""

from __future__ import annotations

import numpy as np
import pytest

from formation_env.errors import ScenarioError
from formation_env.world.sight import line_of_sight

NO_WALLS = np.zeros((0, 2, 2))
LINE = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.05]])  # robot 2 sits on the 0 -> 1 line


def _field(*args: object) -> tuple[str, str]:
    with pytest.raises(ScenarioError) as error:
        line_of_sight(*args)  # type: ignore[arg-type]
    return error.value.field, str(error.value)


def test_accepted_targets_and_the_result() -> None:
    radii = np.full(3, 0.1)
    # -1 (no target) and n - 1 are the ends of the valid range; unsigned indices are fine
    for targets in (np.array([1, -1, 0]), np.array([2, 2, 0])):
        out = line_of_sight(LINE, radii, targets, NO_WALLS)
        assert out.shape == (3,) and out.dtype == np.bool_
    assert line_of_sight(LINE, radii, np.array([1, -1, 0]), NO_WALLS).tolist() == [
        False,  # blocked by robot 2
        False,  # no target
        True,
    ]
    assert line_of_sight(LINE, radii, np.array([2, 2, 1], dtype=np.uint8), NO_WALLS).tolist() == [
        True,
        True,
        True,
    ]
    # lists work as well as arrays, and a wall across the line blocks it
    wall = [[[1.5, -1.0], [1.5, 1.0]]]
    assert line_of_sight(LINE.tolist(), [0.0] * 3, [1, -1, 0], wall).tolist() == [
        False,
        False,
        True,
    ]
    empty = line_of_sight(np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=int), NO_WALLS)
    assert empty.shape == (0,)


@pytest.mark.parametrize(
    ("targets", "fragment"),
    [
        (np.array([3, 0, 0]), "in [0, 3)"),  # == n
        (np.array([1, -2, 0]), "in [0, 3)"),
        (np.array([1, 0]), "expected 3 integer robot indices"),  # too few
        (np.array([[1, 0, 0]]), "expected 3 integer robot indices"),
        (np.array([1.0, 0.0, 0.0]), "expected 3 integer robot indices"),
        (np.array([True, False, True]), "expected 3 integer robot indices"),
    ],
)
def test_bad_targets(targets: np.ndarray, fragment: str) -> None:
    field, message = _field(LINE, np.zeros(3), targets, NO_WALLS)
    assert field == "targets"
    assert fragment in message and repr(targets) in message


def test_bad_shapes_name_their_argument() -> None:
    targets = np.array([1, 0, 0])
    field, message = _field(np.zeros((3, 3)), np.zeros(3), targets, NO_WALLS)
    assert field == "positions" and "expected shape (N, 2), got (3, 3)" in message
    field, message = _field(np.zeros(3), np.zeros(3), targets, NO_WALLS)
    assert field == "positions"
    field, message = _field(LINE, np.zeros(2), targets, NO_WALLS)
    assert field == "radii" and "expected an array of shape (3,), got shape (2,)" in message
    field, _ = _field(LINE, np.zeros((3, 1)), targets, NO_WALLS)
    assert field == "radii"
    for walls in (
        np.zeros((2, 2)),
        np.zeros((1, 2, 3)),
        np.zeros((1, 3, 2)),
        np.zeros((1, 1, 2, 2)),
    ):
        field, message = _field(LINE, np.zeros(3), targets, walls)
        assert field == "segments" and f"expected shape (S, 2, 2), got {walls.shape}" in message
