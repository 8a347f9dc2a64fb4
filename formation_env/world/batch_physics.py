"""Many teams' physics at once: one pymunk space per team, stepped together.

:class:`BatchWorld` advances ``B`` :class:`~formation_env.world.physics.World`
spaces of ``N`` robots each with one set of ``(B, N)`` commands. The
arithmetic that :meth:`World.advance` does per team (speed and turn limits,
acceleration windows, the drives' velocities) is done here once on
``(B, N)`` arrays, element by element with the same operations, and the
spaces exchange their state with pymunk through one ``(B, rows, fields)``
buffer each way, so a substep costs per team three calls into Chipmunk and
nothing else in Python.

Why one space per team and not all teams in one space: a team's floats must
not depend on the other teams (team ``b`` of a batch equals the single env
with the same seed). Teams placed apart in one space would be computed at
other coordinates, hence other roundings, and Chipmunk's contact order within
a team would depend on the other teams' shapes in its spatial index. The
benchmarks measure what this costs (``benchmarks/bench_vector.py``).

Units are SI (metres, radians, seconds).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.kernels.drive import limit, read_rows
from formation_env.world.physics import World
from formation_env.world.spaces import chipmunk_functions, step_spaces

__all__ = ["BatchWorld"]

FloatArray = npt.NDArray[np.float64]


class BatchWorld:
    """``B`` worlds of the same robots, advanced together.

    Args:
        worlds: One freshly built :class:`World` per team, all with the same
            robots (radii, dynamics, which can reverse), ``dt`` and substeps. The batch takes
            them over: read their state here, not from them.

    Raises:
        ScenarioError: The worlds differ in robots, ``dt`` or substeps (field ``worlds``).
    """

    def __init__(self, worlds: Sequence[World]) -> None:
        if not worlds:
            raise ScenarioError("worlds", "expected at least one world")
        first = worlds[0]
        for w in worlds:
            if (
                w.n != first.n
                or w.dt != first.dt
                or w._substeps != first._substeps
                or not np.array_equal(w._radii, first._radii)
                or not np.array_equal(w._min_speed, first._min_speed)
            ):
                raise ScenarioError("worlds", "every world must have the same robots, dt, substeps")
        self._worlds = list(worlds)
        self._n = first.n
        self._dt = first.dt
        self._h = first._h
        self._substeps = first._substeps
        self._max_speed = first._max_speed
        self._min_speed = first._min_speed
        self._max_turn = first._max_turn
        self._dv = first._dv
        self._dw = first._dw
        b = len(self._worlds)
        self._speeds = np.zeros((b, self._n))
        self._turns = np.zeros((b, self._n))
        self._wire()
        self._read()

    # ------------------------------------------------------------------ set-up
    def _wire(self) -> None:
        """Point every space's batch buffers at rows of two shared numpy arrays."""
        from pymunk._chipmunk import ffi, lib

        first = self._worlds[0]
        b, rows = len(self._worlds), first._rows
        set_stride = first._set_buf.shape[1]
        get_layout = first._batch.get_body_layout(first._get_fields)
        get_stride = get_layout.float_stride
        # One spare float per team: pymunk grows a buffer that it fills to the brim.
        self._get_flat = np.zeros((b, rows * get_stride + 1))
        self._get_rows = self._get_flat[:, : rows * get_stride].reshape(b, rows, get_stride)
        self._set_flat = np.zeros((b, rows * set_stride))
        set_rows = self._set_flat.reshape(b, rows, set_stride)
        self._set_rows = set_rows
        self._sv, self._sw = first._set_fields_index
        self._pa, self._pp, self._pv = first._get_angle, first._get_pos, first._get_v
        batch = first._batch
        self._lib, self._batch = lib, batch
        self._get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        # Per team, what a read from Python needs (stepping goes through step_spaces).
        self._calls: list[tuple[Any, Any, Any]] = [None] * b  # type: ignore[list-item]
        self._keep: list[Any] = [None] * b
        # The same records by address, for the compiled loop (step_spaces).
        self._addresses = np.zeros((5, b), dtype=np.int64)
        for k in range(b):
            self._wire_team(k)

    def _wire_team(self, k: int) -> None:
        """Point team ``k``'s space at its rows of the shared buffers."""
        from pymunk._chipmunk import ffi

        world, batch = self._worlds[k], self._batch
        world._space._bodies_to_check.clear()  # what Space.step would assert first
        get_buf, set_buf = batch.Buffer(), batch.Buffer()
        get_buf.set_float_buf(self._get_flat[k])
        set_buf.set_float_buf(self._set_flat[k])
        get_data = ffi.new("pmBatchedData *")
        get_data.fields = world._get_fields.value
        get_data.floatArray = get_buf._float_arr
        get_data.intArray = get_buf._int_arr
        set_data = ffi.new("pmBatchedData *")
        set_data.fields = world._set_fields.value
        set_data.floatArray = set_buf._float_arr
        set_data.intArray = set_buf._int_arr
        self._keep[k] = (get_buf, set_buf, get_data, set_data)
        self._calls[k] = (world._space._space, get_data, get_buf._float_arr)
        # A record's fill count is the first field (an int) of its float array.
        for row, cdata in enumerate(
            (world._space._space, set_data, set_buf._float_arr, get_data, get_buf._float_arr)
        ):
            self._addresses[row, k] = int(ffi.cast("uintptr_t", cdata))

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the worlds and the state; the cffi wiring is rebuilt on load."""
        keep = {"_worlds", "_n", "_dt", "_h", "_substeps", "_max_speed", "_min_speed"}
        keep |= {"_max_turn", "_dv", "_dw"}
        state = {k: v for k, v in self.__dict__.items() if k in keep}
        state["_speeds"], state["_turns"] = self._speeds, self._turns
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._wire()
        self._read()

    # ------------------------------------------------------------------ stepping
    def _fetch(self, team: int | None = None) -> None:
        """Read every space's bodies (or team ``team``'s) into ``self._get_rows``."""
        lib, fn = self._lib, self._get_fn
        calls = self._calls if team is None else self._calls[team : team + 1]
        for space, get_data, get_arr in calls:
            get_arr.num = 0
            lib.cpSpaceEachBody(space, fn, get_data)

    def _read(self, team: int | None = None) -> None:
        """Read the bodies back (the other teams' rows are still those of their last step)."""
        self._fetch(team)
        self._take()

    def _take(self) -> None:
        """Positions and angles from the last read."""
        b, n = len(self._worlds), self._n
        self._positions = np.empty((b, n, 2))
        self._angles = np.empty((b, n))
        self._headings = np.empty((b, n))
        read_rows(
            self._get_rows, n, self._pp, self._pa, self._positions, self._angles, self._headings
        )

    def advance(
        self, forward: FloatArray, turn: FloatArray, rows: npt.NDArray[np.intp] | None = None
    ) -> None:
        """Advance every team (or the teams ``rows``) by ``dt`` seconds.

        Args:
            forward: ``(B, N)`` finite float64 forward speeds, m/s.
            turn: ``(B, N)`` finite float64 turn rates, rad/s.
            rows: Indices of the teams to step (default: all); the others'
                spaces, speeds and turn rates are untouched (their commands ignored).

        The same limits as :meth:`World.step`, robot by robot.
        """
        f = np.array(forward, dtype=np.float64, order="C")
        w = np.array(turn, dtype=np.float64, order="C")
        limit(f, w, self._speeds, self._turns, self._dv, self._dw,
              self._max_speed, self._min_speed, self._max_turn)  # fmt: skip
        addresses = self._addresses
        if rows is not None:
            still = np.ones(len(self._worlds), dtype=np.bool_)
            still[rows] = False
            f[still], w[still] = self._speeds[still], self._turns[still]
            addresses = addresses[:, rows]
        self._speeds, self._turns = f, w
        spaces, set_data, set_num, get_data, get_num = addresses
        step_spaces(
            chipmunk_functions(), spaces, set_data, set_num, get_data, get_num,
            self._substeps, self._h, self._get_rows, self._set_rows, f, w, 1.5 * self._h,
            self._pa, self._pv, self._sv, self._sw,
        )  # fmt: skip
        self._take()
        for t in range(len(self._worlds)) if rows is None else rows.tolist():
            self._worlds[t]._steps += 1

    def fused(self) -> tuple[Any, ...]:
        """What :func:`~formation_env.kernels.batch_step.step_core` reads and writes of the worlds.

        The pose, speed and turn arrays are replaced
        by copies first (the kernel writes them in place, where
        :meth:`advance` makes new ones), so views handed out before stay as
        they were. Call :meth:`count_steps` after the kernel's steps.
        """
        self._positions = self._positions.copy()
        self._angles = self._angles.copy()
        self._headings = self._headings.copy()
        self._speeds = self._speeds.copy()
        self._turns = self._turns.copy()
        spaces, set_data, set_num, get_data, get_num = self._addresses
        return (
            chipmunk_functions(), spaces, set_data, set_num, get_data, get_num,
            self._substeps, self._h, self._get_rows, self._set_rows, 1.5 * self._h,
            self._pa, self._pp, self._pv, self._sv, self._sw, self._speeds, self._turns,
            self._dv, self._dw, self._max_speed, self._min_speed, self._max_turn,
            self._positions, self._angles, self._headings,
        )  # fmt: skip

    def count_steps(self, rows: npt.NDArray[np.intp], steps: int) -> None:
        """Teams ``rows`` have stepped ``steps`` times outside :meth:`advance` (their clocks)."""
        for t in rows.tolist():
            self._worlds[t]._steps += steps

    # ------------------------------------------------------------------ state
    @property
    def num_teams(self) -> int:
        """Number of teams ``B``."""
        return len(self._worlds)

    @property
    def worlds(self) -> tuple[World, ...]:
        """The teams' worlds, for contact queries (their own state readers are stale)."""
        return tuple(self._worlds)

    def replace(self, team: int, world: World) -> None:
        """Put a freshly built ``world`` in place of team ``team``'s (an episode restart)."""
        self._worlds[team] = world
        self._speeds[team] = 0.0
        self._turns[team] = 0.0
        self._wire_team(team)
        self._read(team)

    @property
    def positions(self) -> FloatArray:
        """``(B, N, 2)`` body centres, m (read-only view)."""
        return _frozen(self._positions)

    @property
    def headings(self) -> FloatArray:
        """``(B, N)`` headings wrapped to (-pi, pi], rad (read-only view)."""
        return _frozen(self._headings)

    @property
    def speeds(self) -> FloatArray:
        """``(B, N)`` forward speeds after limits, m/s (read-only view)."""
        return _frozen(self._speeds)

    @property
    def turn_rates(self) -> FloatArray:
        """``(B, N)`` turn rates after limits, rad/s (read-only view)."""
        return _frozen(self._turns)


def _frozen(array: FloatArray) -> FloatArray:
    view = array.view()
    view.flags.writeable = False
    return view
