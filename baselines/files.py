"""Files the learners write: one atomic, durable writer, one check of an output folder and
one JSON writer.

A leaf of :mod:`baselines` (it imports nothing from it), so that ``compare``, ``report``,
``sweep`` and the CLI share one writer instead of each keeping its own. (Importing it still
runs ``baselines/__init__``, which loads ``compare``'s path: gymnasium and the env layer.)
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "check_writable", "jsonable", "to_json", "write_text"]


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


def jsonable(value: Any) -> Any:
    """``value`` itself if JSON holds it as it is (str, int, float, bool, list, dict or
    None), else ``str(value)``: a hyperparameter such as a class, a function or a tuple is
    recorded as its text (``(4, 'step')``). Lists and dicts are not looked into."""
    return value if isinstance(value, str | int | float | bool | list | dict | None) else str(value)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {key: _finite(value) for key, value in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(value) for value in obj]
    return obj


def to_json(obj: Any, **dumps: Any) -> str:
    """``json.dumps(obj, **dumps)`` with every non-finite float (NaN, inf, -inf) in ``obj``,
    at any depth of its dicts, lists and tuples, written as ``null``. ``json.dumps`` alone
    writes ``NaN`` and ``Infinity``, which are not JSON: parsers other than Python's refuse
    them. numpy's float64 is a ``float``; arrays and other numpy scalars raise TypeError,
    as in ``json.dumps``: give their ``.tolist()``."""
    return json.dumps(_finite(obj), allow_nan=False, **dumps)
