"""Running items in parallel for the evaluation: serially, in spawned processes or as Ray tasks.

:func:`map_rows` is ``[function(item) for item in items]`` with a progress bar
(drawn only when standard error is a terminal, unless asked for or off) and a
clean Ctrl-C: workers ignore SIGINT, and the parent, on
:class:`KeyboardInterrupt`, cancels what is queued, ends the workers and
re-raises, so the caller removes what it had half-written.
"""

from __future__ import annotations

import importlib
import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

from formation_env.errors import ScenarioError
from formation_env.interrupts import kept_interrupts, raise_if_interrupted

__all__ = ["BACKENDS", "check_backend", "map_rows"]

BACKENDS: tuple[str, ...] = ("local", "ray")
"""Values of ``backend`` in :func:`run_trials`."""


def check_backend(workers: Any, backend: Any) -> None:
    """Check the ``workers`` and ``backend`` arguments of :func:`run_trials`.

    Raises:
        ScenarioError: ``workers`` is not a whole number >= 1 or ``backend`` is unknown.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError("workers", f"must be an integer of at least 1, got {workers!r}")
    if backend not in BACKENDS:
        raise ScenarioError("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")


def map_rows(
    function: Callable[[Any], Any],
    items: Sequence[Any],
    workers: int = 1,
    backend: str = "local",
    progress: bool | None = True,
    *,
    ray_address: str | None = None,
    unit: str = "trial",
) -> list[Any]:
    """``[function(item) for item in items]``, serially, in spawned processes or as Ray tasks.

    What :func:`run_trials` does for :func:`run_trial`, for any picklable,
    module-level ``function`` whose result depends only on its item (so the
    rows are the same whatever ``workers`` and ``backend``).

    Raises:
        ScenarioError: ``workers`` below 1 or an unknown ``backend``.
    """
    check_backend(workers, backend)
    items = list(items)
    if not items:
        return []
    if backend == "ray":
        return _run_ray(function, items, workers, progress, ray_address, unit)
    with kept_interrupts():
        if workers == 1:
            return list(_progress(_serial(function, items), len(items), progress, unit))
        others = set(multiprocessing.active_children())
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(items)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_ignore_interrupts,
        )
        try:
            futures = [pool.submit(function, item) for item in items]
            rows = list(_progress(_in_order(futures), len(items), progress, unit))
        except BaseException:
            _stop(pool, others)
            raise
        pool.shutdown()
        return rows


def _serial(function: Callable[[Any], Any], items: list[Any]) -> Iterator[Any]:
    """``map(function, items)``, raising a Ctrl-C that a C callback swallowed after each item."""
    for item in items:
        yield function(item)
        raise_if_interrupted()


def _in_order(futures: list[Future[Any]]) -> Iterator[Any]:
    """The results of ``futures`` in order, raising a swallowed Ctrl-C while waiting.

    The parent waits in short slices: a Ctrl-C that a C callback of this
    process swallowed (pymunk frees its bodies from cffi's garbage-collection
    hooks) is raised within half a second instead of after the last item.
    """
    for future in futures:
        while True:
            try:
                yield future.result(timeout=0.5)
                break
            except FutureTimeout:
                raise_if_interrupted()


def _ignore_interrupts() -> None:
    """Make a worker ignore Ctrl-C: the parent stops the workers (and reports it once)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop(pool: ProcessPoolExecutor, others: set[Any]) -> None:
    """Stop ``pool`` now: drop the queued items and end its worker processes.

    The workers are ended from the pool's own table of its processes and, once
    the pool's manager thread (the only thing that starts workers) has ended,
    once more from the children of this process that are not ``others``: on a
    loaded machine the first sweep can miss a worker started meanwhile.
    Python 3.14's :meth:`ProcessPoolExecutor.terminate_workers` would do the
    first sweep; this works before it too.
    """
    manager = getattr(pool, "_executor_manager_thread", None)
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    _end(processes)
    if manager is not None:
        manager.join(timeout=10)
    _end([p for p in multiprocessing.active_children() if p not in others])


def _end(processes: list[Any]) -> None:
    """Terminate ``processes`` and wait for them."""
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()


def _progress(
    rows: Iterator[Any], total: int, show: bool | None, unit: str = "trial"
) -> Iterator[Any]:
    """``rows``, with a tqdm bar over ``total`` items unless ``show`` is false.

    ``show=None`` draws the bar only when standard error is a terminal.
    """
    if show is False:
        return rows
    bar: Iterator[Any] = _tqdm()(
        rows, total=total, desc=_plural(unit), unit=unit, disable=None if show is None else False
    )
    return bar


def _plural(unit: str) -> str:
    return f"{unit}es" if unit.endswith("h") else f"{unit}s"


def _tqdm() -> Any:
    """The progress bar class of tqdm, untyped (tqdm ships no type information)."""
    return importlib.import_module("tqdm.auto").tqdm


def _run_ray(
    function: Callable[[Any], Any],
    items: list[Any],
    workers: int,
    progress: bool | None,
    address: str | None,
    unit: str = "trial",
) -> list[Any]:
    """Run ``function`` on ``items`` as Ray tasks and gather the rows in order."""
    ray: Any = importlib.import_module("ray")
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address)
    remote = ray.remote(num_cpus=1)(function)
    refs = [remote.remote(item) for item in items]
    try:
        if progress is not False:
            disable = None if progress is None else False
            with _tqdm()(total=len(refs), desc=_plural(unit), unit=unit, disable=disable) as bar:
                pending = list(refs)
                while pending:
                    done, pending = ray.wait(pending, num_returns=1)
                    bar.update(len(done))
        rows: list[Any] = ray.get(refs)
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    return rows
