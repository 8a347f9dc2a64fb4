"""Ctrl-C that is never lost, even when it lands in a C callback.

Python delivers Ctrl-C as a :class:`KeyboardInterrupt` raised in whatever
Python code runs at that moment. When that code is a callback called from C
(pymunk frees its bodies from cffi's garbage-collection hooks), the exception
cannot propagate: Python prints it as "Exception ignored ..." and goes on, so
the interrupt is lost and the command keeps running.

Inside :func:`kept_interrupts`, such a swallowed interrupt is recorded instead
of printed, and :func:`raise_if_interrupted`, called by long loops between
their items (trials, training steps), raises it again where it can propagate.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["kept_interrupts", "raise_if_interrupted"]

_swallowed = False


def _hook(previous: Any) -> Any:
    def record(unraisable: Any) -> None:
        global _swallowed
        if issubclass(unraisable.exc_type, KeyboardInterrupt):
            _swallowed = True
            return
        previous(unraisable)

    return record


@contextmanager
def kept_interrupts() -> Iterator[None]:
    """Within the block, record a Ctrl-C that a C callback swallowed (nothing is printed)."""
    previous = sys.unraisablehook
    sys.unraisablehook = _hook(previous)
    try:
        yield
    finally:
        sys.unraisablehook = previous


def raise_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` if a Ctrl-C was swallowed since the last call.

    Example:
        >>> raise_if_interrupted()  # nothing was swallowed: no-op
    """
    global _swallowed
    if _swallowed:
        _swallowed = False
        raise KeyboardInterrupt
