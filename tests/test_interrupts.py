"""A Ctrl-C swallowed by a C callback is kept and raised at the next checkpoint."""

from __future__ import annotations

import sys

import pytest

from formation_env.interrupts import kept_interrupts, raise_if_interrupted


class _Unraisable:
    def __init__(self, exc_type: type[BaseException]) -> None:
        self.exc_type = exc_type
        self.exc_value = exc_type()
        self.exc_traceback = None
        self.err_msg = "Exception ignored from callback"
        self.object = None


def test_a_swallowed_interrupt_is_kept_silently_and_raised_once(capsys):
    with kept_interrupts():
        sys.unraisablehook(_Unraisable(KeyboardInterrupt))
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
        raise_if_interrupted()  # raised once, then cleared
    assert capsys.readouterr().err == ""


def test_other_unraisable_errors_still_reach_the_previous_hook(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    with kept_interrupts():
        sys.unraisablehook(_Unraisable(ValueError))
    assert [u.exc_type for u in seen] == [ValueError]
    assert sys.unraisablehook == seen.append  # restored
    raise_if_interrupted()


def test_outside_the_block_nothing_is_kept(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    sys.unraisablehook(_Unraisable(KeyboardInterrupt))
    raise_if_interrupted()
    assert len(seen) == 1


def test_the_parallel_wait_raises_a_swallowed_interrupt_while_a_result_is_due():
    from concurrent.futures import Future

    from formation_env.evaluation.workers import _in_order

    done, pending = Future(), Future()
    done.set_result("first")
    rows = _in_order([done, pending])
    with kept_interrupts():
        assert next(rows) == "first"
        sys.unraisablehook(_Unraisable(KeyboardInterrupt))
        with pytest.raises(KeyboardInterrupt):
            next(rows)  # the second result never comes: the wait checks in slices
