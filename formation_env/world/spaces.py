"""Every team's pymunk space stepped from one compiled loop.

:class:`~formation_env.world.batch_physics.BatchWorld` drives ``B`` spaces per
substep with three calls into Chipmunk each (write the bodies' velocities,
step, read the bodies back). Made from Python, a call costs more than the
Chipmunk work it starts. :func:`step_spaces` is a numba loop that makes the
same calls, in the same order, through their C entry points, with the drive
arithmetic of :func:`formation_env.kernels.drive.drive_rows` in between, so
the floats are those of the Python loop.

The entry points' addresses belong to the process, so they are arguments
(:func:`chipmunk_functions`), called through tiny LLVM intrinsics; the loop
itself holds no address and is cached on disk like the other kernels.
"""

from __future__ import annotations

import ctypes
import functools
from typing import Any

import numpy as np
import numpy.typing as npt
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from formation_env.kernels.drive import drive_rows

__all__ = ["chipmunk_functions", "step_spaces"]

_VOID_P = ir.IntType(8).as_pointer()

# Columns of chipmunk_functions().
_STEP, _EACH, _GET, _SET = range(4)


def _address(cdata: Any) -> int:
    from pymunk._chipmunk import ffi

    return int(ffi.cast("uintptr_t", cdata))


@functools.cache
def chipmunk_functions() -> npt.NDArray[np.int64]:
    """The C functions :func:`step_spaces` calls, as this process's addresses.

    In order: ``cpSpaceStep``, ``cpSpaceEachBody``, and pymunk's batched get
    and set body iterators.
    """
    from pymunk._chipmunk import ffi, lib

    names = (
        "cpSpaceStep",
        "cpSpaceEachBody",
        "pmSpaceBodyGetIteratorFuncBatched",
        "pmSpaceBodySetIteratorFuncBatched",
    )
    addresses = np.array([_address(ffi.addressof(lib, name)) for name in names], dtype=np.int64)
    addresses.flags.writeable = False
    return addresses


def _space_step_typed(typingctx: Any, function: Any, space: Any, h: Any) -> Any:
    """``cpSpaceStep(space, h)`` through its address ``function``."""
    signature = types.void(types.int64, types.int64, types.float64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        fn_type = ir.FunctionType(ir.VoidType(), [_VOID_P, ir.DoubleType()])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], _VOID_P), args[2]])
        return context.get_dummy_value()

    return signature, codegen


_space_step: Any = intrinsic(_space_step_typed)


def _each_body_typed(typingctx: Any, function: Any, space: Any, iterator: Any, data: Any) -> Any:
    """``cpSpaceEachBody(space, iterator, data)`` through its address ``function``."""
    signature = types.void(types.int64, types.int64, types.int64, types.int64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        fn_type = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P, _VOID_P])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        builder.call(fn, [builder.inttoptr(a, _VOID_P) for a in args[1:]])
        return context.get_dummy_value()

    return signature, codegen


_each_body: Any = intrinsic(_each_body_typed)


def _clear_count_typed(typingctx: Any, address: Any) -> Any:
    """Set the C ``int`` at ``address`` to 0 (a batch record's fill count)."""
    signature = types.void(types.int64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        int_type = ir.IntType(8 * ctypes.sizeof(ctypes.c_int))
        builder.store(ir.Constant(int_type, 0), builder.inttoptr(args[0], int_type.as_pointer()))
        return context.get_dummy_value()

    return signature, codegen


_clear_count: Any = intrinsic(_clear_count_typed)


@njit(cache=True)
def step_spaces(  # type: ignore[no-untyped-def]
    functions, spaces, set_data, set_num, get_data, get_num, substeps, h,
    got, out, forward, turn, lead, angle, velocity, set_velocity, set_spin,
):  # fmt: skip
    """Step every space ``substeps`` times by ``h`` seconds (see the module docstring).

    Args: ``functions`` (:func:`chipmunk_functions`); ``spaces``,
    ``set_data``, ``set_num``, ``get_data``, ``get_num`` (``(B,)`` int64
    addresses: each space, its batch records and the address of each
    record's fill count); ``substeps``, ``h`` (s); then the arguments of
    :func:`drive_rows`. Before each substep the bodies are read (the first
    read is the caller's), the drives written, and the space stepped; after
    the last, the bodies are read into ``got``.
    """
    step, each = functions[_STEP], functions[_EACH]
    get_fn, set_fn = functions[_GET], functions[_SET]
    teams = spaces.shape[0]
    for k in range(substeps):
        if k:
            for b in range(teams):
                _clear_count(get_num[b])
                _each_body(each, spaces[b], get_fn, get_data[b])
        drive_rows(got, out, forward, turn, lead, angle, velocity, set_velocity, set_spin)
        for b in range(teams):
            _clear_count(set_num[b])
            _each_body(each, spaces[b], set_fn, set_data[b])
            _space_step(step, spaces[b], h)
    for b in range(teams):
        _clear_count(get_num[b])
        _each_body(each, spaces[b], get_fn, get_data[b])
