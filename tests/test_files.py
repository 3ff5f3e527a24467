"""The one writer of baselines (baselines/files.py): whole or absent, flushed to disk."""

from __future__ import annotations

import importlib
import os
import stat

import pytest

from baselines import sweep
from baselines.files import atomic_write, check_writable, write_text


def test_every_writer_of_baselines_is_the_one_writer():
    # compare, report and sweep used to keep two writers, one of them without fsync
    compare = importlib.import_module("baselines.compare")  # (baselines.compare is a function)
    assert compare.atomic_write is atomic_write
    assert sweep.write_text is write_text


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names open files via /proc")
def test_the_file_and_its_folder_are_flushed_before_and_after_the_rename(tmp_path, monkeypatch):
    target = tmp_path / "row.json"
    flushed = []
    real = os.fsync

    def fsync(fd: int) -> None:
        path = os.readlink(f"/proc/self/fd/{fd}")
        flushed.append((os.path.basename(path), target.exists()))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    write_text(target, '{"a": 1}\n', temp_suffix=".tmp")
    (name, existed), (folder, exists) = flushed
    assert name.startswith(".row.json.") and name.endswith(".tmp") and not existed
    assert folder == tmp_path.name and exists
    assert target.read_text() == '{"a": 1}\n'
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~_umask()  # not mkstemp's 0600


def test_a_failed_flush_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "report.txt"
    target.write_text("old\n")

    def full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError, match="No space left"):
        atomic_write(target, lambda p: p.write_text("new\n"))
    assert [p.name for p in tmp_path.iterdir()] == ["report.txt"]
    assert target.read_text() == "old\n"


def test_check_writable_names_the_folder(tmp_path):
    (tmp_path / "a-file").write_text("")
    with pytest.raises(OSError, match=r"--out '.*a-file/x' is not a writable directory"):
        check_writable(tmp_path / "a-file" / "x")
    assert check_writable(tmp_path / "new") == tmp_path / "new"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
