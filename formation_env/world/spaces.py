"""Every team's pymunk space stepped from one compiled loop.

:class:`~formation_env.world.batch_physics.BatchWorld` drives ``B`` spaces per
substep with three calls into Chipmunk each (write the bodies' velocities,
step, read the bodies back). Made from Python, a call costs more than the
Chipmunk work it starts. :func:`make_stepper` compiles (once per process, not
cached on disk: the functions' addresses are the process's) a numba loop that
makes the same calls, in the same order, through their C entry points, with
the drive arithmetic of :func:`formation_env.kernels.drive.drive_rows` in
between, so the floats are those of the Python loop.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import Any

from numba import njit

from formation_env.kernels.drive import drive_rows

__all__ = ["make_stepper"]


def _address(cdata: Any) -> int:
    from pymunk._chipmunk import ffi

    return int(ffi.cast("uintptr_t", cdata))


@functools.cache
def make_stepper() -> Callable[..., None]:
    """The compiled substep loop (see the module docstring).

    Its arguments: ``spaces``, ``set_data``, ``set_num``, ``get_data``,
    ``get_num`` (``(B,)`` int64 addresses: each space, its batch records and
    the address of each record's fill count), ``substeps``, ``h`` (s), then
    the arguments of :func:`drive_rows`.
    """
    from pymunk._chipmunk import ffi, lib

    c_void, c_double = ctypes.c_void_p, ctypes.c_double
    step = ctypes.CFUNCTYPE(None, c_void, c_double)(_address(ffi.addressof(lib, "cpSpaceStep")))
    each = ctypes.CFUNCTYPE(None, c_void, c_void, c_void)(
        _address(ffi.addressof(lib, "cpSpaceEachBody"))
    )
    libc = ctypes.CDLL(None)
    memset_address = ctypes.cast(libc.memset, c_void).value
    assert memset_address is not None
    memset = ctypes.CFUNCTYPE(c_void, c_void, ctypes.c_int, ctypes.c_size_t)(memset_address)
    get_fn = _address(ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched"))
    set_fn = _address(ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched"))

    @njit(cache=False)
    def stepper(  # type: ignore[no-untyped-def]
        spaces, set_data, set_num, get_data, get_num, substeps, h,
        got, out, forward, turn, lead, angle, velocity, set_velocity, set_spin,
    ):  # fmt: skip
        teams = spaces.shape[0]
        for k in range(substeps):
            if k:
                for b in range(teams):
                    memset(get_num[b], 0, 4)
                    each(spaces[b], get_fn, get_data[b])
            drive_rows(got, out, forward, turn, lead, angle, velocity, set_velocity, set_spin)
            for b in range(teams):
                memset(set_num[b], 0, 4)
                each(spaces[b], set_fn, set_data[b])
                step(spaces[b], h)
        for b in range(teams):
            memset(get_num[b], 0, 4)
            each(spaces[b], get_fn, get_data[b])

    result: Callable[..., None] = stepper
    return result
