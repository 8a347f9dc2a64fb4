"""Where the renderer writes robot names: beside each body, away from the team, never overlapping.

In the bigger formations (``stairs-9-mixed``, ``square-8-mixed``) the robots
are a few pixels apart on screen, and names written at a fixed offset cover
each other and the neighbouring bodies. :func:`place_labels` tries, for each
robot, the side facing away from the team's centre first, then the sides
next to it, and keeps the first box that overlaps no name already placed, no
other body and stays in the frame; a robot with no such place goes unnamed
rather than drawn over. Which robots are named is the env option
``render_labels`` (:data:`LABEL_MODES`).

Everything here is in pixels (screen x to the right, y down); pygame is not needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

__all__ = ["LABEL_MODES", "Box", "label_order", "place_labels"]

LABEL_MODES: Final[tuple[str, ...]] = ("all", "key", "none")
"""``all``: every robot's name where it fits; ``key``: the leader's and those of
robots that lost their target or have a fault; ``none``: no names."""

_GAP: Final = 3  # px between a body and its name
_TURNS: Final = (0, 1, -1, 2, -2, 3, -3, 4)  # eighths of a turn from the preferred side
_SIDEWAYS: Final = math.sin(math.pi / 8)  # a direction this close to an axis centres the box


class Box(NamedTuple):
    """A label's rectangle: top-left corner and size, px."""

    x: int
    y: int
    w: int
    h: int

    def overlaps(self, other: Box) -> bool:
        """Whether the two boxes share area (touching edges do not count)."""
        return (
            self.x < other.x + other.w
            and other.x < self.x + self.w
            and self.y < other.y + other.h
            and other.y < self.y + self.h
        )

    def hits_circle(self, cx: float, cy: float, r: float) -> bool:
        """Whether the box reaches into the circle of centre ``(cx, cy)`` and radius ``r``."""
        nx = min(max(cx, self.x), self.x + self.w)
        ny = min(max(cy, self.y), self.y + self.h)
        return (nx - cx) ** 2 + (ny - cy) ** 2 < r * r


def _share(u: float) -> float:
    """How much of the box lies back toward the body along an axis, for direction ``u``."""
    return 0.0 if u > _SIDEWAYS else 1.0 if u < -_SIDEWAYS else 0.5


def label_order(
    mode: str,
    leader: int,
    notable: npt.NDArray[np.bool_],
) -> list[int]:
    """Robots to name under ``mode``, most important first (who keeps a contested place).

    Args:
        mode: One of :data:`LABEL_MODES`.
        leader: Leader id.
        notable: ``(N,)`` robots that lost their target or have a fault.
    """
    n = len(notable)
    if mode == "none":
        return []
    first = [leader, *(i for i in range(n) if notable[i] and i != leader)]
    if mode == "key":
        return first
    return first + [i for i in range(n) if i not in first]


def place_labels(
    centres: npt.NDArray[np.int64] | npt.NDArray[np.float64],
    radii: Sequence[float] | npt.NDArray[np.float64],
    sizes: Sequence[tuple[int, int]],
    order: Sequence[int],
    frame: tuple[int, int, int, int],
    blocked: Sequence[Box] = (),
) -> dict[int, Box]:
    """A box for each robot of ``order`` that can have one.

    Args:
        centres: ``(N, 2)`` robot centres, px.
        radii: Body radius of each robot, px.
        sizes: ``(width, height)`` of each robot's label, px.
        order: Robots to place, in priority order.
        frame: ``(x, y, w, h)`` the labels must stay inside.
        blocked: Boxes no label may overlap (the mini-map).

    Returns:
        Robot id to its label's box; robots whose label fits nowhere are left out.
    """
    pts = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    middle = pts.mean(axis=0) if len(pts) else np.zeros(2)
    fx, fy, fw, fh = frame
    placed: dict[int, Box] = {}
    fixed = list(blocked)
    for i in order:
        (cx, cy), r = pts[i], float(radii[i])
        w, h = sizes[i]
        away = pts[i] - middle
        # Straight up and to the right when the robot is the centre (one robot).
        base = math.atan2(away[1], away[0]) if np.hypot(*away) > 1e-9 else -math.pi / 4
        for turn in _TURNS:
            angle = base + turn * math.pi / 4
            ux, uy = math.cos(angle), math.sin(angle)
            # The box's near corner (or the middle of its near edge, straight
            # along an axis) touches the point _GAP beyond the body that way.
            ax, ay = cx + (r + _GAP) * ux, cy + (r + _GAP) * uy
            box = Box(round(ax - _share(ux) * w), round(ay - _share(uy) * h), w, h)
            inside = fx <= box.x and fy <= box.y and box.x + w <= fx + fw and box.y + h <= fy + fh
            if (
                inside
                and not any(box.overlaps(other) for other in [*placed.values(), *fixed])
                and not any(
                    box.hits_circle(float(pts[j, 0]), float(pts[j, 1]), float(radii[j]))
                    for j in range(len(pts))
                )
            ):
                placed[i] = box
                break
    return placed
