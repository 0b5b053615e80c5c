"""Atomic writes: a failure names the file asked for and leaves it untouched."""

from __future__ import annotations

import errno
import os

import pytest

from surgpath import io_utils
from surgpath.errors import SurgpathInputError
from surgpath.io_utils import atomic_open, atomic_write_text


def _no_temp_left(folder) -> bool:
    return not [p for p in os.listdir(folder) if p.endswith(".tmp")]


def test_a_folder_that_refuses_the_temporary_file_names_the_destination(tmp_path, monkeypatch):
    dest = tmp_path / "out.json"

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / ".out.json.x.tmp"))

    monkeypatch.setattr(io_utils.tempfile, "mkstemp", refuse)
    with pytest.raises(PermissionError) as info:
        atomic_write_text(dest, "{}")
    assert info.value.filename == str(dest) and info.value.errno == errno.EACCES
    assert str(dest) in str(info.value) and ".tmp" not in str(info.value)


def test_a_failed_rename_names_the_destination_and_keeps_the_old_file(tmp_path, monkeypatch):
    dest = tmp_path / "out.txt"
    dest.write_text("old", encoding="utf-8")

    def refuse(src, dst):
        raise OSError(errno.EXDEV, "Invalid cross-device link", src, dst)

    monkeypatch.setattr(io_utils.os, "replace", refuse)
    with pytest.raises(OSError) as info:
        atomic_write_text(dest, "new")
    assert info.value.filename == str(dest) and info.value.errno == errno.EXDEV
    assert dest.read_text(encoding="utf-8") == "old"
    assert _no_temp_left(tmp_path)


def test_a_full_disk_at_the_flush_names_the_destination(tmp_path, monkeypatch):
    dest = tmp_path / "out.bin"

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(io_utils.os, "fsync", full)
    with pytest.raises(OSError) as info:
        with atomic_open(dest, "wb") as fh:
            fh.write(b"data")
    assert info.value.filename == str(dest) and info.value.errno == errno.ENOSPC
    assert not dest.exists() and _no_temp_left(tmp_path)


def test_an_error_of_the_callers_own_is_passed_on_unchanged(tmp_path):
    dest = tmp_path / "out.txt"
    other = tmp_path / "missing.csv"
    with pytest.raises(FileNotFoundError) as info:
        with atomic_open(dest) as fh:
            fh.write("partial")
            open(other, encoding="utf-8").close()
    assert info.value.filename == str(other)
    assert not dest.exists() and _no_temp_left(tmp_path)


def test_a_successful_write_replaces_the_file_with_the_usual_mode(tmp_path):
    dest = tmp_path / "out.txt"
    dest.write_text("old", encoding="utf-8")
    atomic_write_text(dest, "new")
    assert dest.read_text(encoding="utf-8") == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert dest.stat().st_mode & 0o777 == 0o666 & ~umask
    assert _no_temp_left(tmp_path)


def test_a_named_pipe_or_device_is_refused_and_left_as_it_is(tmp_path):
    """A rename onto ``/dev/null`` or a named pipe replaces the device or pipe itself
    (found when ``collect_results.py --out /dev/null`` made /dev/null a file)."""
    import stat

    pipe = tmp_path / "fifo"
    os.mkfifo(pipe)
    with pytest.raises(SurgpathInputError, match="not a regular file"):
        atomic_write_text(pipe, "x")
    assert stat.S_ISFIFO(os.stat(pipe).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["fifo"]  # no temporary file left
