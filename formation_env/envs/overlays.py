"""What the renderer draws over the world: scale bar, grid, mini-map, legend and marks.

Split from :mod:`formation_env.envs.rendering`, which calls these after the
world is drawn. The control graph's edges are coloured by the sensor that
keeps them (:func:`sensor_colour`, the same sensor name the same colour in
every frame of a team); robots waiting for a switch carry an amber pause
badge, robots that lost their target a red cross and their lost target a
dashed red ring. pygame is imported inside the functions that draw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Final

import numpy as np

from formation_env.envs.camera import View, content_box, fit_box
from formation_env.envs.primitives import PALETTE, RGB, blend, dashed, to_px
from formation_env.envs.snapshot import Snapshot

if TYPE_CHECKING:
    import pygame

__all__ = [
    "SENSOR_COLOURS",
    "caption",
    "draw_grid",
    "draw_legend",
    "draw_lost_target",
    "draw_minimap",
    "draw_scale_bar",
    "draw_trails",
    "draw_waiting",
    "minimap_rect",
    "nice_length",
    "sensor_colour",
    "waiting_badge",
]

SENSOR_COLOURS: Final[tuple[RGB, ...]] = (
    (0, 114, 178),  # blue
    (190, 90, 150),  # reddish purple
    (213, 94, 0),  # vermilion
    (150, 100, 40),  # brown
    (70, 160, 220),  # sky blue
    (120, 120, 120),  # grey
    (200, 140, 0),  # orange
    (20, 20, 20),  # black
)
"""Edge colours, given to a team's sensor names in sorted order (after Okabe and
Ito; none is the green or red of the sight lines)."""

WAITING: Final[RGB] = (235, 170, 0)
_MINIMAP_SHARE: Final = 0.2  # of the frame width
_PAD: Final = 6  # px from the frame's edges
_TRAIL_FADE: Final = (0.8, 0.65, 0.5, 0.35)  # background share per trail chunk, oldest first


def sensor_colour(sensor: str, names: Sequence[str]) -> RGB:
    """The colour of edges kept by ``sensor``, by its place among the team's ``names``."""
    if sensor in names:
        return SENSOR_COLOURS[list(names).index(sensor) % len(SENSOR_COLOURS)]
    return PALETTE["arrow"]


def nice_length(metres: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``metres`` (> 0)."""
    power = 10.0 ** math.floor(math.log10(metres))
    return max(s * power for s in (1.0, 2.0, 5.0) if s * power <= metres * (1 + 1e-9))


def _length_text(metres: float) -> str:
    return f"{metres * 100:g} cm" if metres < 1 else f"{metres:g} m"


def draw_grid(surf: pygame.Surface, view: View, area: tuple[int, int, int, int]) -> None:
    """Faint lines at the scale bar's spacing, so that the follow camera's motion shows."""
    import pygame

    x, y, w, h = area
    step = nice_length(0.22 * w / view.scale)
    xmin, ymin, xmax, ymax = view.world_box(area)
    colour = (232, 232, 226)
    for gx in np.arange(math.ceil(xmin / step), math.floor(xmax / step) + 1) * step:
        col = round(view.ox + view.scale * gx)
        pygame.draw.line(surf, colour, (col, y), (col, y + h), 1)
    for gy in np.arange(math.ceil(ymin / step), math.floor(ymax / step) + 1) * step:
        row = round(view.oy - view.scale * gy)
        pygame.draw.line(surf, colour, (x, row), (x + w, row), 1)


def draw_scale_bar(
    surf: pygame.Surface,
    font: pygame.font.Font | None,
    view: View,
    area: tuple[int, int, int, int],
) -> None:
    """A bar of a round length (about a fifth of the width) at the bottom left, labelled."""
    import pygame

    x, y, w, h = area
    metres = nice_length(0.22 * w / view.scale)
    length = round(metres * view.scale)
    left, base = x + _PAD + 4, y + h - _PAD - 4
    ink = PALETTE["text"]
    pygame.draw.rect(surf, (255, 255, 255), (left - 4, base - 22, length + 8, 26))
    pygame.draw.line(surf, ink, (left, base), (left + length, base), 3)
    for end in (left, left + length):
        pygame.draw.line(surf, ink, (end, base - 6), (end, base), 2)
    if font is not None:
        text = font.render(_length_text(metres), True, ink)
        surf.blit(text, (left + (length - text.get_width()) // 2, base - 6 - text.get_height()))


def minimap_rect(snapshot: Snapshot, area: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """Where the mini-map goes: the top right of ``area``, the arena's aspect kept."""
    x, y, w, h = area
    lo, hi = content_box(snapshot)
    span = np.maximum(hi - lo, 1e-6)
    mw = round(_MINIMAP_SHARE * w)
    mh = round(mw * span[1] / span[0])
    if mh > 0.3 * h:  # a tall arena: limit the height instead
        mh = round(0.3 * h)
        mw = round(mh * span[0] / span[1])
    return (x + w - mw - _PAD, y + _PAD, max(mw, 8), max(mh, 8))


def draw_minimap(
    surf: pygame.Surface, snapshot: Snapshot, view: View, area: tuple[int, int, int, int]
) -> tuple[int, int, int, int]:
    """The whole arena in a corner: course, obstacles, robots and the view's rectangle.

    Returns:
        The mini-map's rectangle ``(x, y, w, h)``, px (names are kept off it).
    """
    import pygame

    rect = minimap_rect(snapshot, area)
    inner = (rect[0] + 3, rect[1] + 3, rect[2] - 6, rect[3] - 6)
    small = fit_box(*content_box(snapshot), inner).fit
    pygame.draw.rect(surf, (255, 255, 255), rect)
    pygame.draw.rect(surf, PALETTE["wall"], rect, 1)
    for obstacle in snapshot.obstacles:
        pts = to_px(np.reshape(obstacle, (-1, 2)), small).tolist()
        if len(pts) >= 3:
            pygame.draw.polygon(surf, PALETTE["obstacle"], pts)
        elif len(pts) == 2:
            pygame.draw.line(surf, PALETTE["obstacle"], pts[0], pts[1], 2)
    if len(snapshot.course) >= 2:
        pygame.draw.lines(surf, PALETTE["course"], False, to_px(snapshot.course, small).tolist())
    for i, (cx, cy) in enumerate(to_px(snapshot.positions, small).tolist()):
        fill = PALETTE["leader"] if i == snapshot.leader else PALETTE["follower"]
        pygame.draw.circle(surf, fill, (cx, cy), 2)
    xmin, ymin, xmax, ymax = view.world_box(area)
    corners = to_px([(xmin, ymax), (xmax, ymin)], small)
    (c0, r0), (c1, r1) = np.clip(
        corners, [rect[0], rect[1]], [rect[0] + rect[2], rect[1] + rect[3]]
    )
    pygame.draw.rect(surf, PALETTE["text"], (c0, r0, max(c1 - c0, 2), max(r1 - r0, 2)), 1)
    return rect


def _gap(r: float) -> float:
    """Px between a body of radius ``r`` px and a ring round it: small bodies, thin gaps."""
    return min(4.0, max(2.0, 0.25 * r))


def waiting_badge(cx: int, cy: int, r: float) -> tuple[int, int, int]:
    """Centre and radius of the pause badge of a body at ``(cx, cy)`` of radius ``r``, px."""
    gap = _gap(r)
    return round(cx + 0.8 * r + gap), round(cy - 0.8 * r - gap), max(4, round(0.45 * r))


def draw_waiting(surf: pygame.Surface, cx: int, cy: int, r: float) -> None:
    """An amber ring round the body and a pause badge at its top right."""
    import pygame

    pygame.draw.circle(surf, WAITING, (cx, cy), round(r + _gap(r)), 2)
    bx, by, size = waiting_badge(cx, cy, r)
    pygame.draw.circle(surf, WAITING, (bx, by), size)
    bar_h = max(3, round(1.1 * size))
    for dx in (-size // 3 - 1, size // 3):
        pygame.draw.rect(
            surf, (255, 255, 255), (bx + dx, by - bar_h // 2, max(2, size // 4), bar_h)
        )


def draw_lost_target(surf: pygame.Surface, cx: int, cy: int, r: float) -> None:
    """A dashed red ring round a target some robot has lost."""
    ring = r + 2 * _gap(r)
    angles = np.linspace(0.0, 2 * math.pi, 40)
    pts = np.stack([cx + ring * np.cos(angles), cy + ring * np.sin(angles)], axis=1)
    dashed(surf, PALETTE["lost"], pts, dash=5, gap=4, width=2)


def draw_legend(
    surf: pygame.Surface,
    font: pygame.font.Font | None,
    sensors: Sequence[str],
    names: Sequence[str],
    area: tuple[int, int, int, int],
) -> None:
    """Colours of the ``sensors`` in use (of the team's ``names``) and the marks, bottom right."""
    import pygame

    if font is None:
        return
    x, y, w, h = area
    items: list[tuple[str, RGB, str]] = [
        (s, sensor_colour(s, names), "edge") for s in names if s in set(sensors)
    ]
    items += [("lost", PALETTE["lost"], "cross"), ("waiting", WAITING, "dot")]
    texts = [font.render(name, True, PALETTE["text"]) for name, _, _ in items]
    width = sum(t.get_width() + 22 for t in texts) + 4
    right, base = x + w - _PAD, y + h - _PAD
    left, top = right - width, base - 18
    if left < x + w // 2:  # too many sensors for one row: skip the legend
        return
    pygame.draw.rect(surf, (255, 255, 255), (left, top, width, 18))
    pos = left + 4
    for (_, colour, mark), text in zip(items, texts, strict=True):
        mid = top + 9
        if mark == "edge":
            pygame.draw.line(surf, colour, (pos, mid), (pos + 14, mid), 3)
        elif mark == "cross":
            pygame.draw.line(surf, colour, (pos + 3, mid - 5), (pos + 13, mid + 5), 3)
            pygame.draw.line(surf, colour, (pos + 3, mid + 5), (pos + 13, mid - 5), 3)
        else:
            pygame.draw.circle(surf, colour, (pos + 8, mid), 6)
        surf.blit(text, (pos + 18, mid - text.get_height() // 2))
        pos += text.get_width() + 22


def caption(snapshot: Snapshot, room: int = 90) -> str:
    """The caption: title, time, step, switches so far and who waits, in ``room`` characters.

    When it is too long, the step goes first, then the course from the title;
    waiting robots that do not fit are counted (``+3``) instead of named.
    """
    title = snapshot.title
    time, step = f"t = {snapshot.time:.1f} s", f"step {snapshot.step}"
    switches = [] if snapshot.switches is None else [f"switches {snapshot.switches}"]
    candidates = [
        [title, time, step, *switches],
        [title, time, *switches],
        [title.split(" / ")[0], time, *switches],
    ]
    waiting = [n for n, w in zip(snapshot.names, snapshot.waiting, strict=False) if w]
    line = ""
    for parts in candidates:
        text = "   ".join(p for p in parts if p)
        for shown in range(len(waiting), 0, -1):
            more = len(waiting) - shown
            line = f"{text}   waiting: {', '.join(waiting[:shown])}" + (f" +{more}" if more else "")
            if len(line) <= room:
                return line
        if not waiting and len(text) <= room:
            return text
    return line or text


def draw_trails(
    screen: pygame.Surface, snapshot: Snapshot, fit: tuple[float, float, float]
) -> None:
    """Each robot's recent path, fading towards its oldest point."""
    import pygame

    trails = np.asarray(snapshot.trails, dtype=np.float64)
    if trails.ndim != 3 or trails.shape[1] < 2:
        return
    px = to_px(trails, fit)
    chunks = np.array_split(np.arange(trails.shape[1]), len(_TRAIL_FADE))
    for i in range(trails.shape[0]):
        base = PALETTE["leader"] if i == snapshot.leader else PALETTE["follower"]
        for share, idx in zip(_TRAIL_FADE, chunks, strict=True):
            if len(idx) == 0:
                continue
            # include the previous point so chunks join up
            seg = px[i, max(int(idx[0]) - 1, 0) : int(idx[-1]) + 1].tolist()
            if len(seg) >= 2:
                pygame.draw.lines(screen, blend(base, share), False, seg, 2)
