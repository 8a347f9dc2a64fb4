"""Drawing primitives of the renderer: colours, the world-to-pixel map, dashes, arrows.

Split from :mod:`formation_env.envs.rendering`, which composes them into frames.
pygame is imported inside the functions that draw, so importing this module
does not need it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import pygame

__all__ = ["PALETTE", "RGB", "arrow", "blend", "dashed", "to_px"]

RGB = tuple[int, int, int]

PALETTE: Final[Mapping[str, RGB]] = {
    "background": (246, 246, 242),
    "caption": (226, 226, 220),
    "text": (30, 30, 30),
    "wall": (60, 60, 60),
    "obstacle": (120, 104, 90),
    "obstacle_edge": (80, 68, 58),
    "course": (120, 150, 200),
    "leader": (235, 150, 20),
    "follower": (60, 110, 200),
    "outline": (25, 25, 25),
    "heading": (20, 20, 20),
    "faulty": (215, 30, 30),
    "lost": (215, 30, 30),
    "seen": (40, 160, 70),
    "unseen": (200, 90, 90),
    "arrow": (95, 95, 95),
}
"""Colours (RGB) used for each element; ``leader``/``follower`` fill the robots."""


def blend(colour: RGB, share: float) -> RGB:
    """Mix ``colour`` with the background; ``share`` is the background's weight."""
    bg = PALETTE["background"]
    return (
        round(colour[0] * (1 - share) + bg[0] * share),
        round(colour[1] * (1 - share) + bg[1] * share),
        round(colour[2] * (1 - share) + bg[2] * share),
    )


def to_px(points: npt.ArrayLike, fit: tuple[float, float, float]) -> npt.NDArray[np.int64]:
    """World points ``(..., 2)`` to rounded pixels under ``fit = (scale, ox, oy)``."""
    scale, ox, oy = fit
    pts = np.asarray(points, dtype=np.float64)
    out = np.stack([ox + scale * pts[..., 0], oy - scale * pts[..., 1]], axis=-1)
    return np.rint(np.clip(out, -1e5, 1e5)).astype(np.int64)


def dashed(
    surf: pygame.Surface,
    colour: RGB,
    pts: npt.NDArray[np.int64] | npt.NDArray[np.float64],
    dash: float,
    gap: float,
    width: int,
) -> None:
    """Draw the polyline ``pts`` (pixels) dashed."""
    import pygame

    p = np.asarray(pts, dtype=np.float64)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if cum[-1] <= 0:
        return
    starts = np.arange(0.0, cum[-1], dash + gap)
    ends = np.minimum(starts + dash, cum[-1])
    xs = np.interp(np.stack([starts, ends]), cum, p[:, 0])
    ys = np.interp(np.stack([starts, ends]), cum, p[:, 1])
    for x0, y0, x1, y1 in zip(xs[0], ys[0], xs[1], ys[1], strict=True):
        pygame.draw.line(surf, colour, (x0, y0), (x1, y1), width)


def arrow(
    surf: pygame.Surface,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    ra: float,
    rb: float,
    colour: RGB | None = None,
    width: int = 1,
) -> None:
    """Control-graph arrow from circle ``a`` to circle ``b``, offset to the side.

    ``colour`` defaults to the palette's ``arrow``; the head grows with ``width``.
    """
    import pygame

    d = b - a
    length = float(np.hypot(*d))
    if length <= ra + rb + 4:
        return
    u = d / length
    ink = PALETTE["arrow"] if colour is None else colour
    n = np.array([-u[1], u[0]]) * (3.0 + width)  # shift off the sight line
    start, tip = a + u * (ra + 2) + n, b - u * (rb + 2) + n
    pygame.draw.line(surf, ink, start.tolist(), tip.tolist(), width)
    back = tip - u * (7 + 2 * width)
    wing = np.array([-u[1], u[0]]) * (3.0 + width)
    head = [tip.tolist(), (back + wing).tolist(), (back - wing).tolist()]
    pygame.draw.polygon(surf, ink, head)
