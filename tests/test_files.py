"""Writing outputs: checked before work, parents created, normal modes, nothing left on failure."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from formation_env.errors import ScenarioError
from formation_env.files import check_output, new_directory, new_file, normal_mode


def test_normal_mode_follows_the_umask() -> None:
    old = os.umask(0o027)
    try:
        assert (normal_mode(directory=True), normal_mode(directory=False)) == (0o750, 0o640)
    finally:
        os.umask(old)


def test_new_directory_creates_parents_and_swaps_in(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "out"
    with new_directory(target, "out") as work:
        assert work.parent == target.parent and not target.exists()
        (work / "x.txt").write_text("x")
    assert (target / "x.txt").read_text() == "x"
    assert stat.S_IMODE(target.stat().st_mode) == normal_mode(directory=True)
    assert [p.name for p in target.parent.iterdir()] == ["out"]


def test_new_directory_leaves_nothing_on_failure(tmp_path: Path) -> None:
    with pytest.raises(KeyboardInterrupt), new_directory(tmp_path / "a" / "out", "out") as work:
        (work / "half.txt").write_text("x")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_new_directory_keeps_the_old_one_on_failure(tmp_path: Path) -> None:
    old = tmp_path / "out"
    old.mkdir()
    (old / "kept.txt").write_text("old")
    with pytest.raises(OSError), new_directory(old, "out"):
        raise OSError(28, "No space left on device")
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert (old / "kept.txt").read_text() == "old"


def test_new_file_keeps_the_suffix_and_gets_a_normal_mode(tmp_path: Path) -> None:
    target = tmp_path / "d" / "clip.gif"
    with new_file(target, "video") as temp:
        assert temp.suffix == ".gif" and temp.parent == target.parent
        temp.write_bytes(b"GIF89a")
    assert target.read_bytes() == b"GIF89a"
    assert stat.S_IMODE(target.stat().st_mode) == normal_mode(directory=False)
    with pytest.raises(ValueError), new_file(tmp_path / "e" / "f" / "x.png", "output"):
        raise ValueError("drawing failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


@pytest.mark.parametrize(
    ("name", "directory", "message"),
    [
        ("afile/out", True, "is a file"),
        ("afile", True, "exists and is not a directory"),
        ("folder", False, "is a directory"),
    ],
)
def test_check_output_names_the_argument(
    tmp_path: Path, name: str, directory: bool, message: str
) -> None:
    (tmp_path / "afile").write_text("")
    (tmp_path / "folder").mkdir()
    with pytest.raises(ScenarioError, match=message) as error:
        check_output(tmp_path / name, "--out", directory=directory)
    assert error.value.field == "--out"


def test_check_output_refuses_an_unwritable_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # as if not root
    with pytest.raises(ScenarioError, match="is not writable") as error:
        check_output(tmp_path / "new" / "out", "out", directory=True)
    assert error.value.field == "out"
