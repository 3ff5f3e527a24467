"""Files the learners write: one atomic, durable writer and one check of an output folder.

A leaf of :mod:`baselines` (it imports nothing from it), so that ``compare``, ``report``,
``sweep`` and the CLI share one writer instead of each keeping its own.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "check_writable", "write_text"]


def check_writable(out: str | Path) -> Path:
    """Create ``out`` and prove a file can be written there, before any training."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise OSError(f"--out {str(out)!r} is not a writable directory: {exc}") from None
    return out


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync(path: str | Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(
    path: Path, write: Callable[[Path], None], *, temp_suffix: str | None = None
) -> None:
    """``write(tmp)`` into a temporary file beside ``path``, flush it to disk, then rename it
    over ``path``: readers see the old file or the whole new one, never a part, and a power
    cut after the return keeps the new one (the folder's entry is flushed too).

    The temporary is ``.<name>.<random><temp_suffix>`` (default: ``path``'s own suffix, for
    writers such as ``np.savez`` or SB3's ``save`` that append theirs when it is missing);
    it is removed if ``write`` or the flush fails (a full disk), and the error propagates.
    """
    suffix = path.suffix if temp_suffix is None else temp_suffix
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        _fsync(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    with contextlib.suppress(OSError):  # the rename itself survives a power cut
        _fsync(path.parent)


def write_text(path: Path, text: str, *, temp_suffix: str | None = None) -> None:
    """:func:`atomic_write` of ``text`` (UTF-8)."""
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"), temp_suffix=temp_suffix)
