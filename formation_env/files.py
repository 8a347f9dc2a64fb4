"""Writing results so that a reader never sees them half-way: whole directories swapped in."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["replace_directory", "save_figure_file"]


def replace_directory(new: Path, folder: Path) -> None:
    """Move the finished directory ``new`` to ``folder``, replacing what was there.

    The old ``folder`` is first renamed aside (and restored if the move
    fails), then deleted, so ``folder`` is at every moment either the old
    complete directory or the new one. ``new`` must be on the same file system
    (a sibling made with :func:`tempfile.mkdtemp` in ``folder.parent``).
    """
    if folder.is_symlink() or folder.is_file():
        folder.unlink()
    if not folder.exists():
        new.rename(folder)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".old", dir=folder.parent))
    old.rmdir()
    folder.rename(old)
    try:
        new.rename(folder)
    except OSError:
        old.rename(folder)
        raise
    shutil.rmtree(old, ignore_errors=True)


def save_figure_file(figure: Any, path: Path, **savefig: Any) -> Path:
    """Save a matplotlib ``figure`` to ``path`` atomically: a temporary file beside it, a replace.

    A reader never sees a half-written image; the file gets the usual
    ``0o644`` mode (a temporary file is created ``0o600``). ``savefig`` is
    passed to :meth:`matplotlib.figure.Figure.savefig` (``format``, ``dpi``, ...).
    """
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            figure.savefig(stream, **savefig)
        os.chmod(temp, 0o644)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise
    return path
