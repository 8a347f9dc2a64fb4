"""Where the renderer looks: the world-to-pixel transform of each frame.

Two modes (:data:`CAMERA_MODES`, env option ``render_camera``):

* ``follow`` (the default): the view tracks the team's bounding box (bodies
  included) plus a margin, zoomed so that the team fills most of the frame.
  The view eases towards that box (an exponential filter with time constant
  :data:`EASE_STEPS` steps), so it neither jumps nor jitters from frame to
  frame; whenever easing would leave a body outside the frame, the view is
  widened just enough to hold it. The view never shows less than
  :data:`MIN_SPAN` metres, so that a lone robot is not blown up to the frame.
* ``arena``: the whole arena at a fixed scale (the content plus 1 m when the
  arena is unbounded), as before the follow camera existed.

The camera's state is the view of the previous frame and its step; a frame
of the same step gets the same view (rendering twice changes nothing), a
frame of an earlier step (a new episode) starts afresh, and skipped steps
are eased over at once. So the same episode gives the same views, frame for frame.

Everything here is numpy; pygame is not needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from formation_env.envs.snapshot import Snapshot

__all__ = ["CAMERA_MODES", "EASE_STEPS", "MIN_SPAN", "Camera", "View", "content_box"]

CAMERA_MODES: Final[tuple[str, ...]] = ("follow", "arena")
"""``follow``: track the team, zoomed in; ``arena``: the whole arena, fixed."""

EASE_STEPS: Final = 6.0
"""Time constant of the follow camera's easing, in steps."""

MIN_SPAN: Final = 1.8
"""Smallest width and height the follow camera shows, m."""

_MARGIN_SHARE: Final = 0.35  # follow: margin on each side, as a share of the team's size
_MARGIN_MIN: Final = 0.45  # m: at least this much around the team (room for wedges)
_INSET: Final = 4  # px: a body must stay this far inside the frame
_ARENA_MARGIN: Final = 12  # px round the arena in the ``arena`` view


@dataclass(frozen=True)
class View:
    """A world-to-pixel transform: ``px = (ox + scale x, oy - scale y)``.

    Attributes:
        scale: Pixels per metre.
        ox: Column of the world origin, px.
        oy: Row of the world origin, px (world y points up, rows down).
    """

    scale: float
    ox: float
    oy: float

    @property
    def fit(self) -> tuple[float, float, float]:
        """``(scale, ox, oy)``, as :func:`~formation_env.envs.primitives.to_px` takes it."""
        return (self.scale, self.ox, self.oy)

    def project(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Unrounded pixel coordinates ``(..., 2)`` of world points ``(..., 2)``, m."""
        pts = np.asarray(points, dtype=np.float64)
        return np.stack(
            [self.ox + self.scale * pts[..., 0], self.oy - self.scale * pts[..., 1]], -1
        )

    def world_box(self, area: tuple[int, int, int, int]) -> tuple[float, float, float, float]:
        """The world box ``(xmin, ymin, xmax, ymax)`` the pixels ``area`` ``(x, y, w, h)`` show."""
        x, y, w, h = area
        return (
            (x - self.ox) / self.scale,
            (self.oy - (y + h)) / self.scale,
            (x + w - self.ox) / self.scale,
            (self.oy - y) / self.scale,
        )


def content_box(snapshot: Snapshot) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The world box the ``arena`` view shows: the walls, or the content plus 1 m."""
    if all(math.isfinite(v) for v in snapshot.arena):
        return np.array(snapshot.arena[:2], dtype=np.float64), np.array(snapshot.arena[2:])
    parts = [snapshot.positions, snapshot.course, *snapshot.obstacles]
    pts = np.concatenate([np.reshape(np.asarray(p, dtype=np.float64), (-1, 2)) for p in parts])
    pts = pts[np.isfinite(pts).all(axis=1)]
    pts = pts if len(pts) else np.zeros((1, 2))
    return pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0


def fit_box(
    lo: npt.NDArray[np.float64], hi: npt.NDArray[np.float64], area: tuple[int, int, int, int]
) -> View:
    """The view fitting the world box ``lo``..``hi`` into the pixels ``area``, centred."""
    x, y, w, h = area
    span = np.maximum(hi - lo, 1e-6)
    scale = max(float(min(w / span[0], h / span[1])), 1e-6)
    ox = x + (w - scale * span[0]) / 2 - scale * lo[0]
    oy = y + (h - scale * span[1]) / 2 + scale * (lo[1] + span[1])
    return View(scale, float(ox), float(oy))


def _bodies(snapshot: Snapshot) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The team's bounding box, bodies included, m."""
    pos = np.asarray(snapshot.positions, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(snapshot.radii, dtype=np.float64).reshape(-1, 1)
    if not len(pos):
        return np.zeros(2), np.zeros(2)
    return (pos - r).min(axis=0), (pos + r).max(axis=0)


class Camera:
    """The view of each frame (module docstring).

    Args:
        mode: One of :data:`CAMERA_MODES`.
        area: ``(x, y, w, h)`` of the frame's drawing area, px (below the caption).

    Raises:
        ValueError: An unknown ``mode``.

    Example:
        >>> Camera("follow", (0, 22, 640, 458)).mode
        'follow'
    """

    def __init__(self, mode: str, area: tuple[int, int, int, int]) -> None:
        if mode not in CAMERA_MODES:
            raise ValueError(f"camera must be one of {CAMERA_MODES}, got {mode!r}")
        self.mode = mode
        self.area = area
        self._step: int | None = None
        self._centre = np.zeros(2)
        self._span = np.ones(2)  # world width and height shown, m (the area's aspect)
        self._view: View | None = None

    def reset(self) -> None:
        """Forget the previous frame: the next view jumps to its target."""
        self._step, self._view = None, None

    def view(self, snapshot: Snapshot) -> View:
        """The view of ``snapshot``'s frame (advancing the camera to its step)."""
        if self.mode == "arena":
            x, y, w, h = self.area
            m = _ARENA_MARGIN
            return fit_box(*content_box(snapshot), (x + m, y + m, w - 2 * m, h - 2 * m))
        step = int(snapshot.step)
        if self._view is not None and self._step == step:
            return self._view
        centre, span = self._target(snapshot)
        if self._step is None or step < self._step:
            self._centre, self._span = centre, span
        else:
            keep = math.exp(-(step - self._step) / EASE_STEPS)
            self._centre = keep * self._centre + (1 - keep) * centre
            # ease the zoom on a log scale: zooming in and out feel alike
            self._span = np.exp(keep * np.log(self._span) + (1 - keep) * np.log(span))
        self._contain(snapshot)
        self._step = step
        self._view = fit_box(
            self._centre - self._span / 2, self._centre + self._span / 2, self.area
        )
        return self._view

    def _target(
        self, snapshot: Snapshot
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Centre and span (with the area's aspect) of the box the camera eases to."""
        lo, hi = _bodies(snapshot)
        size = hi - lo
        margin = max(_MARGIN_MIN, _MARGIN_SHARE * float(size.max()))
        span = np.maximum(size + 2 * margin, MIN_SPAN)
        return (lo + hi) / 2, self._aspect(span)

    def _aspect(self, span: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``span`` widened in one direction to the area's aspect ratio."""
        _, _, w, h = self.area
        ratio = w / h
        return np.array([max(span[0], span[1] * ratio), max(span[1], span[0] / ratio)])

    def _contain(self, snapshot: Snapshot) -> None:
        """Widen and shift the view as little as needed to hold every body inside."""
        lo, hi = _bodies(snapshot)
        _, _, w, _ = self.area
        inset = _INSET * self._span[0] / w  # px inset in metres at the current zoom
        lo, hi = lo - inset, hi + inset
        vlo, vhi = self._centre - self._span / 2, self._centre + self._span / 2
        if (lo >= vlo).all() and (hi <= vhi).all():
            return
        need = np.maximum(self._span, hi - lo)
        self._span = self._aspect(need)
        half = self._span / 2
        # shift the centre just enough to bring the box in
        self._centre = np.clip(self._centre, hi - half, lo + half)
