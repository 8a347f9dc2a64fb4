"""The parallel runner: Ctrl-C in the parent ends the workers at once and leaves no process."""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Iterator
from typing import Any

import pytest

from formation_env.evaluation import workers


def test_an_interrupt_ends_the_workers_now(monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(rows: Iterator[Any], *args: Any, **kwargs: Any) -> Iterator[Any]:
        raise KeyboardInterrupt

    monkeypatch.setattr(workers, "_progress", interrupted)
    before = set(multiprocessing.active_children())
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        workers.map_rows(time.sleep, [30.0] * 4, workers=2, progress=False)
    assert time.perf_counter() - start < 20  # not the 60 s the sleeps would take
    assert set(multiprocessing.active_children()) == before


def test_rows_come_back_in_order_from_processes() -> None:
    assert workers.map_rows(abs, [-3, 2, -1], workers=2, progress=False) == [3, 2, 1]
