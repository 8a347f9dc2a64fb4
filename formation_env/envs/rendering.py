"""Top-down pygame renderer for the formation env.

The env hands a :class:`~formation_env.envs.snapshot.Snapshot` to
:meth:`Renderer.render`; the renderer's camera (:mod:`formation_env.envs.camera`)
fixes the view (world x to the right, world y up, aspect kept): ``follow``
tracks the team zoomed in, ``arena`` shows the whole arena. It draws, back to
front: a faint grid (``follow``), walls, obstacles, the leader's course
(dashed), trails, sensor field-of-view wedges, sight lines, control-graph
arrows (follower to target, coloured by sensor), robots with their marks
(lost target, waiting for a switch, fault), names (placed so that they do not
overlap, :mod:`formation_env.envs.labels`), the scale bar, the legend, the
mini-map of the whole arena (``follow``) and a caption with the time, the
switches so far and who waits (:mod:`formation_env.envs.overlays`).

pygame is imported lazily on the first :meth:`Renderer.render` call, following
Gymnasium's classic-control envs, so the env itself runs without it.
"""

from __future__ import annotations

import hashlib
import math
import os
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt
from gymnasium.error import DependencyNotInstalled

from formation_env.envs import overlays
from formation_env.envs.camera import CAMERA_MODES, Camera, View
from formation_env.envs.labels import LABEL_MODES, Box, label_order, place_labels
from formation_env.envs.primitives import PALETTE, arrow, dashed, to_px
from formation_env.envs.snapshot import Snapshot

if TYPE_CHECKING:
    import pygame

__all__ = ["CAMERA_MODES", "PALETTE", "RENDER_MODES", "Renderer"]


RENDER_MODES: Final[tuple[str, ...]] = ("human", "rgb_array")


_MARGIN: Final = 12  # px around the arena
_CAPTION_H: Final = 22  # px of the caption band at the top
_INF_RANGE: Final = 3.0  # m drawn for an unbounded sensor range
_WEDGE_ALPHA: Final = 48
_ARC_POINTS: Final = 17
_HINT: Final = 'pygame is not installed, run `pip install "formation-env[viz]"`'


class Renderer:
    """Draws snapshots to a pygame window or to RGB arrays.

    Args:
        render_mode: ``"human"`` (a window, paced at ``fps``) or ``"rgb_array"``
            (:meth:`render` returns an ``(height, width, 3)`` uint8 array).
        width: Frame width in pixels, a positive multiple of 16.
        height: Frame height in pixels, a positive multiple of 16.
        fps: Frames per second a human-mode window is paced to
            (pass the env's ``metadata["render_fps"]``).
        labels: Which robots are named, one of
            :data:`~formation_env.envs.labels.LABEL_MODES`; names never cover
            each other or a body (a name that fits nowhere is left out).
        camera: The view, one of :data:`~formation_env.envs.camera.CAMERA_MODES`
            (``follow``: the team, zoomed in, with a mini-map of the arena;
            ``arena``: the whole arena).

    Attributes:
        label_boxes: The names drawn in the last frame, robot name to its box (px).

    Raises:
        ValueError: On an unknown mode, ``labels`` or ``camera``, a size not a multiple of
            16, or ``fps < 1``.

    Example:
        >>> r = Renderer("rgb_array", width=320, height=240)
        >>> r.screen is None
        True
        >>> r.close()
    """

    def __init__(
        self,
        render_mode: str,
        width: int = 640,
        height: int = 480,
        fps: int = 10,
        labels: str = "all",
        camera: str = "follow",
    ) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {RENDER_MODES}, got {render_mode!r}")
        if labels not in LABEL_MODES:
            raise ValueError(f"labels must be one of {LABEL_MODES}, got {labels!r}")
        if camera not in CAMERA_MODES:
            raise ValueError(f"camera must be one of {CAMERA_MODES}, got {camera!r}")
        self.labels = labels
        self.label_boxes: dict[str, Box] = {}
        for name, value in (("width", width), ("height", height)):
            if value <= 0 or value % 16:
                raise ValueError(f"{name} must be a positive multiple of 16, got {value}")
        if fps < 1:
            raise ValueError(f"fps must be at least 1, got {fps}")
        self.render_mode = render_mode
        self.width = width
        self.height = height
        self.fps = fps
        self.screen: pygame.Surface | None = None
        self.clock: pygame.time.Clock | None = None
        self._background: pygame.Surface | None = None
        self._background_key: bytes = b""
        self._overlay: pygame.Surface | None = None
        self._font: pygame.font.Font | None = None
        self._labels: dict[str, pygame.Surface] = {}
        self.camera = Camera(camera, (0, _CAPTION_H, width, height - _CAPTION_H))
        self._view: View | None = None

    # ------------------------------------------------------------------ transform

    def view(self, snapshot: Snapshot) -> View:
        """The camera's view of ``snapshot`` (the one its frame is, or will be, drawn with)."""
        return self.camera.view(snapshot)

    def world_to_screen(self, snapshot: Snapshot, points: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Pixel coordinates ``(..., 2)`` (column, row) of world points ``(..., 2)``, m.

        Args:
            snapshot: The frame whose view fixes the transform (see :meth:`view`).
            points: World coordinates, m.

        Returns:
            Rounded pixel coordinates, same leading shape as ``points``.
        """
        return to_px(points, self.view(snapshot).fit)

    # ------------------------------------------------------------------ lifecycle

    def _open(self) -> None:
        """Import pygame and create the surfaces (first render only)."""
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        if self.render_mode == "rgb_array" and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        try:
            import pygame
        except ImportError as e:
            raise DependencyNotInstalled(_HINT) from e
        size = (self.width, self.height)
        if self.render_mode == "human":
            pygame.display.init()
            pygame.display.set_caption("formation-env")
            self.screen = pygame.display.set_mode(size)
            self.clock = pygame.time.Clock()
        else:
            self.screen = pygame.Surface(size)
        self._overlay = pygame.Surface(size, pygame.SRCALPHA)
        self._overlay.fill((0, 0, 0, 0))
        try:
            pygame.font.init()
            self._font = pygame.font.Font(None, 18)
        except (pygame.error, OSError, ImportError, NotImplementedError):
            self._font = None  # headless without SDL_ttf: skip text

    def close(self) -> None:
        """Close the window (human mode) and drop the surfaces; safe to call twice."""
        if self.screen is not None and self.render_mode == "human":
            import pygame

            pygame.display.quit()
        self.screen = self.clock = self._background = self._overlay = self._font = None
        self._background_key = b""
        self._labels.clear()
        self.camera.reset()

    # ------------------------------------------------------------------ drawing

    def render(self, snapshot: Snapshot) -> npt.NDArray[np.uint8] | None:
        """Draw one frame.

        Args:
            snapshot: The world state and overlays to draw.

        Returns:
            An ``(height, width, 3)`` uint8 array in ``rgb_array`` mode, ``None``
            in ``human`` mode.

        Raises:
            gymnasium.error.DependencyNotInstalled: If pygame is missing.
        """
        if self.screen is None:
            self._open()
        import pygame

        screen = self.screen
        assert screen is not None
        view = self.view(snapshot)
        fit = view.fit
        area = self.camera.area
        screen.blit(self._static_layer(snapshot, view), (0, 0))
        overlays.draw_trails(screen, snapshot, fit)
        self._draw_sensors(screen, snapshot, fit)
        blocked = []
        if self.camera.mode == "follow":
            blocked.append(overlays.minimap_rect(snapshot, area))
        self._draw_robots(screen, snapshot, fit, blocked)
        overlays.draw_scale_bar(screen, self._font, view, area)
        if snapshot.sensor_names:
            overlays.draw_legend(screen, self._font, snapshot.sensors, snapshot.sensor_names, area)
        if self.camera.mode == "follow":
            overlays.draw_minimap(screen, snapshot, view, area)
        self._draw_caption(screen, snapshot)
        if self.render_mode == "human":
            assert self.clock is not None
            pygame.event.pump()
            self.clock.tick(self.fps)
            pygame.display.flip()
            return None
        # Rows of RGB bytes, as the array is laid out: an order of magnitude
        # faster than copying the transposed (W, H, 3) view of surfarray.
        data = bytearray(pygame.image.tobytes(screen, "RGB"))
        return np.frombuffer(data, dtype=np.uint8).reshape(self.height, self.width, 3)

    def _static_layer(self, snapshot: Snapshot, view: View) -> pygame.Surface:
        """Grid, walls, obstacles and course, redrawn only when they or the view change."""
        import pygame

        fit = view.fit
        digest = hashlib.blake2b(np.asarray(snapshot.arena, dtype=np.float64).tobytes())
        digest.update(np.asarray(fit, dtype=np.float64).tobytes())
        digest.update(np.ascontiguousarray(snapshot.course, dtype=np.float64).tobytes())
        for obstacle in snapshot.obstacles:
            digest.update(np.ascontiguousarray(obstacle, dtype=np.float64).tobytes() + b"|")
        key = digest.digest()
        if self._background is not None and key == self._background_key:
            return self._background
        surf = self._background or pygame.Surface((self.width, self.height))
        surf.fill(PALETTE["background"])
        pygame.draw.rect(surf, PALETTE["caption"], (0, 0, self.width, _CAPTION_H))
        if self.camera.mode == "follow":
            overlays.draw_grid(surf, view, self.camera.area)
        if all(math.isfinite(v) for v in snapshot.arena):
            xmin, ymin, xmax, ymax = snapshot.arena
            corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
            pygame.draw.polygon(surf, PALETTE["wall"], to_px(corners, fit).tolist(), 3)
        thick = max(3, round(0.05 * fit[0]))
        for obstacle in snapshot.obstacles:
            pts = to_px(np.reshape(obstacle, (-1, 2)), fit).tolist()
            if len(pts) >= 3:
                pygame.draw.polygon(surf, PALETTE["obstacle"], pts)
                pygame.draw.polygon(surf, PALETTE["obstacle_edge"], pts, 2)
            elif len(pts) == 2:
                pygame.draw.line(surf, PALETTE["obstacle"], pts[0], pts[1], thick)
        if len(snapshot.course) >= 2:
            dashed(surf, PALETTE["course"], to_px(snapshot.course, fit), dash=8, gap=6, width=2)
        self._background, self._background_key = surf, key
        return surf

    def _draw_sensors(
        self, screen: pygame.Surface, snapshot: Snapshot, fit: tuple[float, float, float]
    ) -> None:
        """FOV wedges (translucent), sight lines and control-graph arrows."""
        import pygame

        overlay = self._overlay
        assert overlay is not None
        scale = fit[0]
        pos = np.asarray(snapshot.positions, dtype=np.float64)
        px = to_px(pos, fit)
        radii_px = np.maximum(np.asarray(snapshot.radii) * scale, 3.0)
        lines: list[tuple[int, int, bool]] = []
        for i, target in enumerate(int(t) for t in snapshot.targets):
            if target < 0 or target >= len(pos) or target == i:
                continue
            seen = bool(snapshot.detected[i])
            colour = PALETTE["seen"] if seen else PALETTE["unseen"]
            axis = float(snapshot.headings[i] + snapshot.pans[i])
            lo, hi = (float(v) for v in snapshot.fov[i])
            rmin, rmax = (float(v) for v in snapshot.ranges[i])
            rmax = rmax if math.isfinite(rmax) else _INF_RANGE
            rmin = min(max(rmin, 0.0), rmax)
            angles = axis + np.linspace(lo, hi, _ARC_POINTS)
            ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
            wedge = np.concatenate([pos[i] + rmax * ring, pos[i] + rmin * ring[::-1]])
            # one wedge at a time through the overlay, so overlapping wedges blend
            rect = pygame.draw.polygon(overlay, (*colour, _WEDGE_ALPHA), to_px(wedge, fit).tolist())
            screen.blit(overlay, rect.topleft, area=rect)
            overlay.fill((0, 0, 0, 0), rect)
            lines.append((i, target, seen))
        width = 2 if scale >= 60 else 1
        for i, target, seen in lines:
            a, b = px[i].astype(np.float64), px[target].astype(np.float64)
            if seen:
                pygame.draw.line(screen, PALETTE["seen"], a.tolist(), b.tolist(), width)
            else:
                dashed(screen, PALETTE["unseen"], np.stack([a, b]), dash=5, gap=5, width=width)
            sensor = snapshot.sensors[i] if i < len(snapshot.sensors) else ""
            colour = overlays.sensor_colour(sensor, snapshot.sensor_names)
            arrow(screen, a, b, float(radii_px[i]), float(radii_px[target]), colour, width + 1)
            if bool(snapshot.lost[i]):
                tx, ty = px[target].tolist()
                overlays.draw_lost_target(screen, tx, ty, float(radii_px[target]))

    def _draw_robots(
        self,
        screen: pygame.Surface,
        snapshot: Snapshot,
        fit: tuple[float, float, float],
        blocked: list[tuple[int, int, int, int]],
    ) -> None:
        import pygame

        px = to_px(snapshot.positions, fit)
        for i, (cx, cy) in enumerate(px.tolist()):
            r = max(float(snapshot.radii[i]) * fit[0], 3.0)
            ri = round(r)
            fill = PALETTE["leader"] if i == snapshot.leader else PALETTE["follower"]
            pygame.draw.circle(screen, fill, (cx, cy), ri)
            if bool(snapshot.faulty[i]):
                pygame.draw.circle(screen, PALETTE["faulty"], (cx, cy), ri + 2, 3)
            else:
                pygame.draw.circle(screen, PALETTE["outline"], (cx, cy), ri, 1)
            h = float(snapshot.headings[i])
            c, s = math.cos(h), -math.sin(h)  # screen y points down
            pygame.draw.line(
                screen,
                PALETTE["heading"],
                (cx + 0.4 * r * c, cy + 0.4 * r * s),
                (cx + 1.5 * r * c, cy + 1.5 * r * s),
                2,
            )
            if bool(snapshot.lost[i]):
                d = 0.75 * r + 3
                pygame.draw.line(screen, PALETTE["lost"], (cx - d, cy - d), (cx + d, cy + d), 3)
                pygame.draw.line(screen, PALETTE["lost"], (cx - d, cy + d), (cx + d, cy - d), 3)
            if i < len(snapshot.waiting) and snapshot.waiting[i]:
                overlays.draw_waiting(screen, cx, cy, r)
                bx, by, size = overlays.waiting_badge(cx, cy, r)
                blocked.append((bx - size, by - size, 2 * size, 2 * size))
        self._draw_labels(screen, snapshot, px, fit[0], blocked)

    def _draw_labels(
        self,
        screen: pygame.Surface,
        snapshot: Snapshot,
        px: npt.NDArray[np.int64],
        scale: float,
        blocked: list[tuple[int, int, int, int]],
    ) -> None:
        """Robot names where they fit (see :mod:`formation_env.envs.labels`)."""
        self.label_boxes = {}
        order = label_order(
            self.labels, snapshot.leader, np.asarray(snapshot.lost) | np.asarray(snapshot.faulty)
        )
        surfaces: dict[int, pygame.Surface] = {}
        for i in order:
            surface = self._label(snapshot.names[i])
            if surface is None:
                return  # no font: no names
            surfaces[i] = surface
        sizes = [(0, 0)] * len(px)
        for i, surface in surfaces.items():
            sizes[i] = surface.get_size()
        radii = np.maximum(np.asarray(snapshot.radii, dtype=np.float64) * scale, 3.0)
        frame = (0, _CAPTION_H, self.width, self.height - _CAPTION_H)
        boxes = place_labels(px, radii, sizes, list(surfaces), frame, [Box(*b) for b in blocked])
        for i, box in boxes.items():
            screen.blit(surfaces[i], (box.x, box.y))
            self.label_boxes[snapshot.names[i]] = box

    def _draw_caption(self, screen: pygame.Surface, snapshot: Snapshot) -> None:
        if self._font is None:
            return
        text = self._font.render(
            overlays.caption(snapshot, self.width // 7), True, PALETTE["text"], PALETTE["caption"]
        )
        screen.blit(text, (6, (_CAPTION_H - text.get_height()) // 2))

    def _label(self, text: str) -> pygame.Surface | None:
        """A cached text surface, or ``None`` without a font."""
        if self._font is not None and text not in self._labels:
            self._labels[text] = self._font.render(text, True, PALETTE["text"])
        return self._labels.get(text)
