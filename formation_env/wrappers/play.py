"""One episode of a reassignment process under a chooser: :func:`play`.

Scoring a policy on :class:`~formation_env.wrappers.reassignment.Reassignment`
is the same loop wherever it is done (the learning curves' held-out scores,
``compare``'s chooser and model rows, ``formation-env run --policy MODEL``):
reset to the first decision point, then apply the chooser's slot and run the
scripted team to the next one until the episode ends. Keeping that loop in
one place keeps what is scored the same in all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from formation_env.interrupts import raise_if_interrupted

if TYPE_CHECKING:
    from formation_env.wrappers.reassignment import Reassignment

__all__ = ["play"]


def play(process: Reassignment, choose: Callable[[Reassignment], int], seed: int | None) -> float:
    """Run one episode of ``process`` seeded ``seed``, ``choose`` picking every decision's slot.

    ``choose`` is given the process at each decision point (its
    ``observation()``, ``mask()``, ``robot``, ...) and returns the slot to
    apply. The process is left at the episode's end, for its ``metrics()``.

    Returns:
        The episode's return: the reward of all its env steps.
    """
    total = process.reset(seed)
    while not process.done:
        raise_if_interrupted()  # a Ctrl-C that pymunk's callbacks swallowed: stop here
        process.apply(choose(process))
        total += process.advance()
    return total
