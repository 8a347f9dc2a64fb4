"""Writing results so that a reader never sees them half-way: whole directories swapped in.

Every writer of formation-env follows one rule: missing parent directories are
created, an output that cannot be written is a :class:`ScenarioError` naming
the argument (checked before any work, see :func:`check_output`), and a
failure or an interruption leaves nothing behind: no partial file, no
temporary directory, no parent directory created for the output. Results get
the modes of a normal write (``0o666`` for files and ``0o777`` for
directories, less the umask), not the private ``0o600``/``0o700`` of
:mod:`tempfile`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from formation_env.errors import ScenarioError

__all__ = [
    "check_output",
    "new_directory",
    "new_file",
    "normal_mode",
    "replace_directory",
    "replaced_file",
    "save_figure_file",
]


def normal_mode(directory: bool) -> int:
    """The mode of a normal write: ``0o777`` (a directory) or ``0o666`` (a file) less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def _existing_ancestor(path: Path) -> Path:
    ancestor = path.absolute()
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    return ancestor


def check_output(path: str | Path, field: str, *, directory: bool) -> Path:
    """Check that ``path`` can be written, before any work is done.

    Args:
        path: The output directory (``directory=True``) or file.
        field: The argument to name in the error (e.g. ``--out``).
        directory: Whether ``path`` is to be a directory.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ScenarioError: ``path`` exists as the wrong kind of entry, or its
            nearest existing ancestor is not a writable directory (field ``field``).
    """
    target = Path(path)
    if directory and target.exists() and not target.is_dir():
        raise ScenarioError(field, f"{str(target)!r} exists and is not a directory")
    if not directory and target.is_dir():
        raise ScenarioError(field, f"{str(target)!r} is a directory")
    ancestor = _existing_ancestor(target.parent)
    if not ancestor.is_dir():
        raise ScenarioError(field, f"cannot write {str(target)!r}: {str(ancestor)!r} is a file")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ScenarioError(
            field, f"cannot write {str(target)!r}: {str(ancestor)!r} is not writable"
        )
    return target


def _make_parents(path: Path, field: str) -> list[Path]:
    """Create the missing parents of ``path``; return the ones created, outermost first."""
    missing = []
    parent = path.absolute().parent
    while not parent.exists():
        missing.append(parent)
        parent = parent.parent
    missing.reverse()
    for i, folder in enumerate(missing):
        try:
            folder.mkdir()
        except OSError as error:
            _remove_created(missing[:i])
            raise ScenarioError(field, f"cannot create {str(folder)!r}: {error.strerror}") from None
    return missing


def _remove_created(folders: list[Path]) -> None:
    for folder in reversed(folders):
        try:
            folder.rmdir()
        except OSError:
            return


@contextmanager
def new_directory(folder: str | Path, field: str) -> Iterator[Path]:
    """Build a directory under a temporary sibling name and swap it in as ``folder`` when done.

    Yields the temporary directory to fill. When the block succeeds it
    replaces ``folder`` (:func:`replace_directory`); when it fails or is
    interrupted, the temporary directory and any parent created for it are
    removed and the exception propagates.

    Raises:
        ScenarioError: ``folder`` cannot be written (field ``field``).
    """
    target = Path(folder)
    check_output(target, field, directory=True)
    created = _make_parents(target, field)
    try:
        work = Path(
            tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent)
        )
    except OSError as error:
        _remove_created(created)
        raise ScenarioError(field, f"cannot write {str(target)!r}: {error.strerror}") from None
    try:
        os.chmod(work, normal_mode(directory=True))
        yield work
        replace_directory(work, target)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        _remove_created(created)
        raise


@contextmanager
def new_file(path: str | Path, field: str) -> Iterator[Path]:
    """Write a file under a temporary sibling name and rename it to ``path`` when done.

    Yields the temporary path to write (its suffix is ``path``'s, so writers
    that pick a format by suffix still work). On failure or interruption the
    temporary file and any parent created for it are removed.

    Raises:
        ScenarioError: ``path`` cannot be written (field ``field``).
    """
    target = Path(path)
    check_output(target, field, directory=False)
    created = _make_parents(target, field)
    try:
        with replaced_file(target, field) as temp:
            yield temp
    except BaseException:
        _remove_created(created)
        raise


@contextmanager
def replaced_file(path: str | Path, field: str | None = None) -> Iterator[Path]:
    """Yield a temporary sibling of ``path``; rename it to ``path`` when the block succeeds.

    The temporary file has ``path``'s suffix (writers that pick a format by
    suffix still work) and gets the mode of a normal write
    (:func:`normal_mode`) before the rename, so a reader never sees a
    half-written file. On failure or interruption it is removed. The
    directory of ``path`` must exist.

    Raises:
        ScenarioError: The temporary file cannot be created, when ``field``
            is given (named by it); otherwise the ``OSError`` propagates.
    """
    target = Path(path)
    try:
        handle, name = tempfile.mkstemp(
            prefix=f".{target.stem}.", suffix=f".partial{target.suffix}", dir=target.parent
        )
    except OSError as error:
        if field is None:
            raise
        raise ScenarioError(field, f"cannot write {str(target)!r}: {error.strerror}") from None
    os.close(handle)
    temp = Path(name)
    try:
        yield temp
        os.chmod(temp, normal_mode(directory=False))
        os.replace(temp, target)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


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

    A reader never sees a half-written image; the file gets the mode of a
    normal write (:func:`normal_mode`; a temporary file is created ``0o600``).
    ``savefig`` is passed to :meth:`matplotlib.figure.Figure.savefig`
    (``format``, ``dpi``, ...).
    """
    with replaced_file(path) as temp, open(temp, "wb") as stream:
        figure.savefig(stream, **savefig)
    return path
