"""Rigid-body physics of the robots: unicycles with circular bodies in a pymunk space.

A :class:`World` holds one fresh :class:`pymunk.Space` (no gravity) with a
dynamic disc per robot and static shapes for obstacles and the arena walls.
Each :meth:`World.step` clips the commanded forward speed and turn rate to the
robot's limits, rate-limits them by its accelerations, and drives the bodies
as unicycles. Before every physics substep each robot's angular velocity is
set to its turn rate, and the velocity of its *drive*, a kinematic body tied
to the robot by a pivot joint, to its heading times its speed. The joint pulls
the robot's velocity to the drive's inside the solver, together with the
contacts: setting the robot's own velocity would be undone, since pymunk moves
bodies before it solves contacts, and robots would sink into each other. A
collision can thus stop a robot or make it slide along what it hit, but
sideways motion is cancelled again at the next substep (up to the joint's
force, :data:`DRIVE_ACCELERATION` times the mass). The joint makes a velocity
take effect one substep (``dt / substeps``) later.

A robot that cannot reverse (its scenario robot type says ``reverse: false``)
has 0 as its lowest speed: commanded backwards, it stops. A collision may still
push it back; that is not driving.

Everything is deterministic: the same inputs and the same command sequence
give bit-identical floats (the space is built afresh and in a fixed order).
Units are SI throughout (metres, radians, seconds).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk
import pymunk.batch as batch_io  # pymunk >= 7.4 (the pin in pyproject.toml)

from formation_env.errors import ScenarioError
from formation_env.kernels.drive import drive_rows, limit
from formation_env.world.angles import wrap_angle
from formation_env.world.config import Dynamics, Obstacle

__all__ = ["COLLISION_SLOP", "DRIVE_ACCELERATION", "WALL_THICKNESS", "World"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

COLLISION_SLOP = 1e-3
"""Overlap in metres that pymunk tolerates between shapes (its default, 0.1, is for pixels)."""

DRIVE_ACCELERATION = 20.0
"""Largest acceleration in m/s^2 with which a robot's drive holds it to its heading and speed."""

WALL_THICKNESS = 0.1
"""Thickness in metres of the arena walls; their inner faces lie on the arena bounds."""

_ROBOT = 1
_STATIC = 2


def _array(name: str, value: Any, shape: tuple[int, ...]) -> FloatArray:
    """Return ``value`` as a finite float64 array of ``shape`` (-1: any length >= 1).

    Raises:
        ScenarioError: It is not, naming ``name``.
    """
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(name, f"expected numbers, got {value!r}") from exc
    if len(array.shape) != len(shape) or any(
        s != k and not (k == -1 and s >= 1) for s, k in zip(array.shape, shape, strict=True)
    ):
        raise ScenarioError(name, f"expected shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ScenarioError(name, f"expected finite numbers, got {array.tolist()!r}")
    return array


def _flags(name: str, value: npt.ArrayLike | None, n: int) -> BoolArray:
    """``value`` as ``(n,)`` booleans (``None``: all true).

    Raises:
        ScenarioError: It is not ``n`` booleans, naming ``name``.
    """
    if value is None:
        return np.ones(n, dtype=np.bool_)
    array = np.asarray(value)
    if array.shape != (n,) or array.dtype != np.bool_:
        raise ScenarioError(name, f"expected {n} booleans, got {value!r}")
    return array.copy()


def _convex(points: Sequence[tuple[float, float]]) -> bool:
    """Whether the polygon through ``points`` is convex (either orientation)."""
    signs = set()
    n = len(points)
    for k in range(n):
        (ax, ay), (bx, by), (cx, cy) = points[k], points[(k + 1) % n], points[(k + 2) % n]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if cross != 0.0:
            signs.add(cross > 0.0)
    return len(signs) <= 1


def _static_shapes(body: Any, obstacle: Obstacle) -> list[Any]:
    """Pymunk shapes of one obstacle attached to the static ``body``."""
    v = obstacle.vertices
    if len(v) == 2:
        return [pymunk.Segment(body, v[0], v[1], obstacle.thickness / 2.0)]
    if _convex(v):
        return [pymunk.Poly(body, v)]
    import pymunk.autogeometry as autogeometry

    parts = autogeometry.convex_decomposition([*v, v[0]], 1e-9)
    return [pymunk.Poly(body, [(float(x), float(y)) for x, y in part]) for part in parts]


class World:
    """A pymunk space of ``N`` unicycle robots with circular bodies.

    Args:
        positions: ``(N, 2)`` start positions of the body centres, m.
        headings: ``(N,)`` start headings, rad (counter-clockwise from +x).
        radii: ``(N,)`` body radii, m (> 0).
        dynamics: One :class:`~formation_env.world.config.Dynamics` per robot.
        obstacles: Static obstacles; a 2-vertex obstacle is a wall segment of
            its thickness, three or more vertices a solid polygon.
        arena: ``(xmin, ymin, xmax, ymax)`` in metres, enclosed by static walls;
            ``None`` for no walls.
        dt: Seconds per :meth:`step` (> 0).
        substeps: Physics substeps per step (>= 1). A robot may sink into
            what it runs into by up to its closing speed times ``dt / substeps``
            before the contact pushes it back out.
        reverse: ``(N,)`` whether each robot can drive backwards (its robot
            type's ``reverse``); ``None``: every robot can. The speed of one
            that cannot is kept in ``[0, max_speed]``.

    Raises:
        ScenarioError: An argument is malformed (the field names the argument).
    """

    def __init__(
        self,
        positions: npt.ArrayLike,
        headings: npt.ArrayLike,
        radii: npt.ArrayLike,
        dynamics: Sequence[Dynamics],
        obstacles: Sequence[Obstacle] = (),
        arena: tuple[float, float, float, float] | None = None,
        dt: float = 0.1,
        substeps: int = 2,
        *,
        reverse: npt.ArrayLike | None = None,
    ) -> None:
        p = _array("positions", positions, (-1, 2))
        n = len(p)
        h = _array("headings", headings, (n,))
        r = _array("radii", radii, (n,))
        if (r <= 0.0).any():
            raise ScenarioError("radii", f"must be > 0, got {r.tolist()!r}")
        if len(dynamics) != n or not all(isinstance(d, Dynamics) for d in dynamics):
            raise ScenarioError("dynamics", f"expected {n} Dynamics, got {dynamics!r}")
        if not all(isinstance(o, Obstacle) for o in obstacles):
            raise ScenarioError("obstacles", f"expected Obstacle objects, got {obstacles!r}")
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not 0.0 < dt < math.inf:
            raise ScenarioError("dt", f"expected a finite number > 0, got {dt!r}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ScenarioError("substeps", f"expected a whole number >= 1, got {substeps!r}")
        backwards = _flags("reverse", reverse, n)
        box = None
        if arena is not None:
            box = _array("arena", arena, (4,))
            if not (box[0] < box[2] and box[1] < box[3]):
                raise ScenarioError("arena", f"expected xmin < xmax and ymin < ymax, got {arena!r}")

        self._n = n
        self._dt = float(dt)
        self._substeps = substeps
        self._h = self._dt / substeps
        self._radii = r
        self._max_speed = np.array([d.max_speed for d in dynamics])
        self._min_speed = np.where(backwards, -self._max_speed, 0.0)
        self._max_turn = np.array([d.max_turn_rate for d in dynamics])
        self._dv = np.array([d.max_acceleration for d in dynamics]) * self._dt
        self._dw = np.array([d.max_turn_acceleration for d in dynamics]) * self._dt
        self._speeds = np.zeros(n)
        self._turns = np.zeros(n)
        self._steps = 0
        self._build(p, h, r, dynamics, obstacles, box)
        self._setup_batch()
        self._headings: FloatArray | None = None
        self._read()

    def _build(
        self,
        p: FloatArray,
        h: FloatArray,
        r: FloatArray,
        dynamics: Sequence[Dynamics],
        obstacles: Sequence[Obstacle],
        box: FloatArray | None,
    ) -> None:
        """Build the space: robots, then their drives, then the static shapes."""
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = COLLISION_SLOP
        self._space: Any = space
        self._bodies: list[Any] = []
        self._drives: list[Any] = []
        self._robot_of: dict[Any, int] = {}
        for i in range(self._n):
            mass = dynamics[i].mass
            body = pymunk.Body(mass, pymunk.moment_for_circle(mass, 0.0, float(r[i])))
            body.position = (float(p[i, 0]), float(p[i, 1]))
            body.angle = float(h[i])
            shape = pymunk.Circle(body, float(r[i]))
            shape.friction = 0.0
            shape.elasticity = 0.0
            shape.collision_type = _ROBOT
            space.add(body, shape)
            self._bodies.append(body)
            self._robot_of[shape] = i
        for i, body in enumerate(self._bodies):
            drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            drive.position = body.position
            joint = pymunk.PivotJoint(drive, body, (0.0, 0.0), (0.0, 0.0))
            joint.max_bias = 0.0  # match velocities only, never pull back to the drive
            joint.max_force = dynamics[i].mass * DRIVE_ACCELERATION
            space.add(drive, joint)
            self._drives.append(drive)
        # pymunk creates the static body on first access; it then takes part in
        # body iteration (and batch records), so create it now, always.
        static = space.static_body
        statics: list[Any] = []
        for obstacle in obstacles:
            statics.extend(_static_shapes(static, obstacle))
        if box is not None:
            statics.extend(self._walls(static, *(float(b) for b in box)))
        for shape in statics:
            shape.friction = 0.0
            shape.elasticity = 0.0
            shape.collision_type = _STATIC
        space.add(*statics)
        # No collision handlers: a space with callbacks cannot be pickled. Contacts
        # are read from the bodies' arbiters when asked for.

    @staticmethod
    def _walls(body: Any, x0: float, y0: float, x1: float, y1: float) -> list[Any]:
        """Four wall segments whose inner faces lie on the rectangle's sides."""
        t = WALL_THICKNESS / 2.0
        a, b, c, d = (x0 - t, y0 - t), (x1 + t, y0 - t), (x1 + t, y1 + t), (x0 - t, y1 + t)
        return [pymunk.Segment(body, u, v, t) for u, v in ((a, b), (b, c), (c, d), (d, a))]

    def _setup_batch(self) -> None:
        """Prepare buffers for pymunk's batch API (bodies come in the order they were added)."""
        fields = batch_io.BodyFields
        ids = batch_io.Buffer()
        batch_io.get_space_bodies(self._space, fields.BODY_ID, ids)
        # Records come in the space's own order: robots, drives, the static body.
        order = list(memoryview(ids.int_buf()).cast("P"))
        bodies = [*self._bodies, *self._drives, self._space.static_body]
        if order != [b.id for b in bodies]:  # pragma: no cover - not seen in pymunk 7.4
            raise RuntimeError("pymunk iterates the bodies out of order; the batch I/O needs it")
        self._rows = len(order)
        vel, ang, pos = fields.VELOCITY, fields.ANGULAR_VELOCITY, fields.POSITION
        self._set_fields = vel | ang
        layout = batch_io.get_body_layout(self._set_fields)
        self._set_buf = np.zeros((self._rows, layout.float_stride))
        v, w = layout[vel][0], layout[ang][0]
        self._set_fields_index = (v, w)
        self._set = batch_io.Buffer()
        self._set.set_float_buf(self._set_buf)
        # One layout serves every read: the heading and velocity before a substep
        # and the position and heading after it.
        self._get_fields = fields.ANGLE | pos | vel
        layout = batch_io.get_body_layout(self._get_fields)
        self._get_angle, self._get_pos = layout[fields.ANGLE][0], layout[pos][0]
        self._get_v = layout[vel][0]
        self._get = batch_io.Buffer()
        self._batch: Any = batch_io

    def _touching(self) -> set[tuple[int, int]]:
        """Touching pairs ``(i, j)``, ``i > j``, from the arbiters of the last step (-1: static)."""
        pairs: set[tuple[int, int]] = set()

        def record(arbiter: Any) -> None:
            a, b = arbiter.shapes
            i, j = self._robot_of.get(a, -1), self._robot_of.get(b, -1)
            pairs.add((i, j) if i > j else (j, i))

        for body in self._bodies:
            body.each_arbiter(record)
        return pairs

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the space and state; the batch buffers are rebuilt on load."""
        state = {k: v for k, v in self.__dict__.items() if not k.startswith(("_set", "_get"))}
        state["_batch"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._setup_batch()

    def _fetch(self, fields: Any) -> FloatArray:
        """Batch-read ``fields`` of the robots: a view of ``(N, stride)`` floats."""
        get = self._get
        get.clear()
        self._batch.get_space_bodies(self._space, fields, get)
        data = np.frombuffer(get.float_buf(), dtype=np.float64)
        return data.reshape(self._rows, -1)[: self._n]

    def _read(self) -> None:
        """Read positions and angles of every robot back from the space."""
        data = self._fetch(self._get_fields)
        self._rows_after = data.copy()
        self._positions = data[:, self._get_pos : self._get_pos + 2].copy()
        self._angles = data[:, self._get_angle].copy()
        self._headings = None

    def _command(self, name: str, value: npt.ArrayLike) -> FloatArray:
        """Validate one command vector, fast on the common path (a float64 array)."""
        array = value
        if not (isinstance(array, np.ndarray) and array.dtype == np.float64):
            try:
                array = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ScenarioError(name, f"expected numbers, got {value!r}") from exc
        if array.shape != (self._n,):
            raise ScenarioError(name, f"expected shape {(self._n,)}, got {array.shape}")
        if not all(map(math.isfinite, array.tolist())):
            raise ScenarioError(name, f"expected finite numbers, got {array.tolist()!r}")
        return array

    def step(self, forward: npt.ArrayLike, turn: npt.ArrayLike) -> None:
        """Advance the world by ``dt`` seconds.

        Args:
            forward: ``(N,)`` commanded forward speeds, m/s (negative: backwards;
                a robot that cannot reverse stops instead).
            turn: ``(N,)`` commanded turn rates, rad/s (positive: counter-clockwise).

        The commands are clipped to each robot's speed window (``[-max_speed,
        max_speed]``, or ``[0, max_speed]`` if it cannot reverse) and maximum
        turn rate, then moved at most ``max_acceleration * dt`` (``max_turn_acceleration *
        dt``) away from the current speed (turn rate).

        Raises:
            ScenarioError: A command has the wrong shape or is not finite
                (field ``forward`` or ``turn``).
        """
        self.advance(self._command("forward", forward), self._command("turn", turn))

    def advance(self, forward: FloatArray, turn: FloatArray) -> None:
        """:meth:`step` without argument checks, for callers that built the commands.

        Args:
            forward: ``(N,)`` finite float64 forward speeds, m/s.
            turn: ``(N,)`` finite float64 turn rates, rad/s.
        """
        # The same compiled arithmetic as the batched world's, for a batch of one.
        f = np.array(forward, dtype=np.float64, order="C")[None]
        w = np.array(turn, dtype=np.float64, order="C")[None]
        limit(f, w, self._speeds[None], self._turns[None], self._dv, self._dw,
              self._max_speed, self._min_speed, self._max_turn)  # fmt: skip
        self._speeds, self._turns = f[0], w[0]
        space, h, batch = self._space, self._h, self._batch
        sv, sw = self._set_fields_index
        # Nothing touches the space between steps without reading it back
        # (see :meth:`_read`), so the first substep starts from the last read.
        data = self._rows_after
        for k in range(self._substeps):
            if k:
                data = self._fetch(self._get_fields)
            # A drive velocity set now moves the robot during the next substep, while
            # the heading turns from angle + w h to angle + 2 w h: aim at the middle.
            drive_rows(data[None], self._set_buf[None], f, w, 1.5 * h,
                       self._get_angle, self._get_v, sv, sw)  # fmt: skip
            batch.set_space_bodies(space, self._set_fields, self._set)
            space.step(h)
        self._read()
        self._steps += 1

    def teleport(self, i: int, position: tuple[float, float], heading: float) -> None:
        """Move robot ``i`` to ``position`` (m) facing ``heading`` (rad), at rest.

        Its commanded speed and turn rate are reset to zero. Meant for tests and
        scripted set-ups; nothing checks that the new place is free.
        """
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < self._n:
            raise ScenarioError("i", f"expected a robot index in [0, {self._n}), got {i!r}")
        xy = _array("position", position, (2,))
        angle = float(_array("heading", heading, ())[()])
        body = self._bodies[i]
        body.position = (float(xy[0]), float(xy[1]))
        body.angle = angle
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self._drives[i].velocity = (0.0, 0.0)
        self._space.reindex_shapes_for_body(body)
        self._speeds[i] = 0.0
        self._turns[i] = 0.0
        self._read()

    @property
    def n(self) -> int:
        """Number of robots."""
        return self._n

    @property
    def dt(self) -> float:
        """Seconds per step."""
        return self._dt

    @property
    def radii(self) -> FloatArray:
        """``(N,)`` body radii, m."""
        return self._radii.copy()

    @property
    def positions(self) -> FloatArray:
        """``(N, 2)`` positions of the body centres, m."""
        return self._positions.copy()

    @property
    def headings(self) -> FloatArray:
        """``(N,)`` headings wrapped to (-pi, pi], rad."""
        if self._headings is None:
            self._headings = wrap_angle(self._angles)
        return self._headings.copy()

    @property
    def speeds(self) -> FloatArray:
        """``(N,)`` forward speeds after limits (the commanded state), m/s."""
        return self._speeds.copy()

    @property
    def turn_rates(self) -> FloatArray:
        """``(N,)`` turn rates after limits (the commanded state), rad/s."""
        return self._turns.copy()

    @property
    def time(self) -> float:
        """Simulated seconds since the world was built."""
        return self._steps * self._dt

    @property
    def contact_pairs(self) -> list[tuple[int, int]]:
        """Touching pairs ``(i, j)``, ``i > j``, after the last step; ``j = -1``: static."""
        return sorted(self._touching())

    @property
    def contacts(self) -> int:
        """Number of touching robot-robot and robot-obstacle (or wall) pairs after the last step."""
        return len(self._touching())

    @property
    def colliding(self) -> BoolArray:
        """``(N,)`` whether each robot touches a robot, obstacle or wall after the last step."""
        hit = np.zeros(self._n, dtype=np.bool_)
        for i, j in self._touching():
            hit[i] = True
            if j >= 0:
                hit[j] = True
        return hit
