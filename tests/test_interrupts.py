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
