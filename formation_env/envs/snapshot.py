"""What the renderer draws: a snapshot of the world plus the env's overlays.

The env builds a :class:`Snapshot` from its state on every ``render()`` call
(as VMAS hands ``extra_render`` geometry to its viewer); the renderer knows
nothing of pymunk or of the env. SI units: metres and radians, world frame
(x forward at the start, y to the left).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Snapshot"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Snapshot:
    """One frame's worth of state.

    Attributes:
        names: Robot names in id order.
        positions: ``(N, 2)`` robot centres, m.
        headings: ``(N,)`` headings, rad.
        radii: ``(N,)`` body radii, m.
        pans: ``(N,)`` pan of each robot's active sensor, rad relative to its heading.
        fov: ``(N, 2)`` field of view (min, max) of the active sensor, rad from its axis.
        ranges: ``(N, 2)`` distance limits (min, max) of the active sensor, m
            (``inf`` max drawn to a fixed length).
        targets: ``(N,)`` target id of each robot, -1 for the leader / none.
        leader: Leader id.
        detected: ``(N,)`` whether each robot detected its target this step.
        lost: ``(N,)`` whether each robot has lost its target (past the
            little-loss threshold).
        faulty: ``(N,)`` whether a fault is active on each robot.
        obstacles: Obstacle outlines, each ``(K, 2)`` m (K = 2: a wall segment).
        course: ``(W, 2)`` the leader's course polyline in world coordinates, m.
        trails: ``(N, T, 2)`` recent positions (oldest first), m; T may be 0.
        arena: ``(xmin, ymin, xmax, ymax)`` of the walls, m.
        time: Simulated time, s.
        step: Step count.
        title: A short caption (scenario and course names).
        sensors: Name of each robot's active sensor (``""``: none), which
            colours its control-graph edge; empty: every edge in one colour.
        sensor_names: The team's sensor names in a fixed order, which gives
            each its colour (the same in every frame).
        waiting: Per robot, whether it waits for a switch of the control
            graph (what the switching protocol says; empty: nobody).
        switches: Switches of the control graph so far (``None``: not known,
            not shown).
    """

    names: tuple[str, ...]
    positions: FloatArray
    headings: FloatArray
    radii: FloatArray
    pans: FloatArray
    fov: FloatArray
    ranges: FloatArray
    targets: npt.NDArray[np.int64]
    leader: int
    detected: npt.NDArray[np.bool_]
    lost: npt.NDArray[np.bool_]
    faulty: npt.NDArray[np.bool_]
    obstacles: tuple[FloatArray, ...]
    course: FloatArray
    trails: FloatArray
    arena: tuple[float, float, float, float]
    time: float
    step: int
    title: str = ""
    sensors: tuple[str, ...] = ()
    sensor_names: tuple[str, ...] = ()
    waiting: tuple[bool, ...] = ()
    switches: int | None = None
