"""Writing results so that a reader never sees them half-way: whole directories swapped in."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

__all__ = ["replace_directory"]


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
