"""Where a key of a sweep file is written, for its error messages: tomllib parses TOML but
keeps no line numbers, so :class:`LineFinder` finds the line again in the text.

It reads just enough TOML for a sweep file:

* **headers**: the ``[table]`` and ``[[grid]]`` lines (a line inside a list that spans lines,
  such as ``  [0.1, 0.2],``, is none); each header's table runs to the next header;
* **scopes**: the top level is every line outside ``[[grid]]`` tables and their sub-tables;
  the k-th grid is its ``[[grid]]`` table with the sub-tables after it
  (``[grid.hyperparams.q-learning]``);
* **key paths** such as ``("hyperparams", "q-learning", "alpha")``, which a file may write
  in several ways: :meth:`LineFinder.find` tries them in turn, then the path's parent.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

#: ``[name]`` or ``[[name]]``, a comment allowed after it; group 1 is "[" for an array.
_HEADER = re.compile(r"^\s*\[(\[?)\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")
#: The start of a ``key = value`` line (a bare, quoted or dotted key).
_ASSIGNMENT = re.compile(r"""^\s*["'\w.-]+\s*=""")


@dataclass(frozen=True)
class _Header:
    line: int  # 0-based
    name: str  # dotted, without quotes or spaces: "grid.hyperparams.q-learning"
    array: bool  # [[name]]


class LineFinder:
    """The lines of a TOML text, and where a key path is written in them (:meth:`find`).

    A *scope* (``where``) is the top level (None) or the where-th ``[[grid]]`` (0-based);
    line numbers are 1-based in what :meth:`find` returns, 0-based inside.
    """

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()
        self.headers = _headers(self.lines)

    def find(self, where: int | None, path: tuple[str, ...], value: Any = None) -> int:
        """1-based line of ``path`` in the top level or the where-th grid, the scope's first
        line for an empty path; the line of ``value`` if it is an item of a list that spans
        lines. A path not found is looked up without its last part, up to the scope's first
        line (1 if the scope has no line)."""
        scope = self._scope(where)
        if not scope:
            return 1
        if not path:
            return scope[0] + 1
        hit = self._locate(scope, where, path)
        if hit is None:
            return self.find(where, path[:-1])
        if value is not None:
            hit = self._item(scope, hit, value)
        return hit + 1

    # -------------------------------------------------------------------- scopes, tables
    def _scope(self, where: int | None) -> list[int]:
        """The line indices of the top level (``where`` None) or of the where-th ``[[grid]]``
        with its sub-tables, in order."""
        starts = [header.line for header in self.headers] + [len(self.lines)]
        owned = list(range(starts[0])) if where is None else []  # before any header: top level
        grid = -1  # the index of the last [[grid]] seen
        for header, end in zip(self.headers, starts[1:], strict=True):
            if header.name == "grid" and header.array:
                grid += 1
            in_grid = header.name == "grid" or header.name.startswith("grid.")
            if (not in_grid) if where is None else (in_grid and grid == where):
                owned += range(header.line, end)
        return owned

    def _table(self, scope: list[int], name: str) -> list[int]:
        """The lines of the first table headed ``[name]`` inside ``scope`` (empty if none),
        from its header to the next header."""
        starts = [h.line for h in self.headers if h.name == name and h.line in scope]
        if not starts:
            return []
        ends = [h.line for h in self.headers if h.line > starts[0]] + [len(self.lines)]
        return [i for i in scope if starts[0] <= i < ends[0]]

    def _own_table(self, scope: list[int], where: int | None) -> list[int]:
        """The scope's own table: at the top level what precedes any header, in a grid its
        ``[[grid]]`` header's table."""
        if where is not None:
            return self._table(scope, "grid")
        first = self.headers[0].line if self.headers else len(self.lines)
        return [i for i in scope if i < first]

    # -------------------------------------------------------------------- key paths
    def _locate(self, scope: list[int], where: int | None, path: tuple[str, ...]) -> int | None:
        """The line index where ``path`` is written in ``scope``, trying in turn: a key
        assignment (:meth:`_as_key`), a table header of its own (:meth:`_as_header`), the
        path's parts in order on one line (:meth:`_in_inline_table`); None if none."""
        for way in (self._as_key, self._as_header, self._in_inline_table):
            hit = way(scope, where, path)
            if hit is not None:
                return hit
        return None

    def _as_key(self, scope: list[int], where: int | None, path: tuple[str, ...]) -> int | None:
        """``path`` as a table, then the rest of it as a (dotted) key in that table, the
        longest table first: ``[grid.hyperparams.q-learning]`` with ``alpha = ...``, then
        ``[grid.hyperparams]`` with ``q-learning.alpha = ...``, then the scope's own table
        with ``hyperparams.q-learning.alpha = ...``."""
        for k in range(len(path) - 1, -1, -1):
            if k:
                table = self._table(scope, _table_name(where, path[:k]))
            else:
                table = self._own_table(scope, where)
            hit = self._first(table, rf"^\s*{_dotted_key(path[k:])}\s*=")
            if hit is not None:
                return hit
        return None

    def _as_header(self, scope: list[int], where: int | None, path: tuple[str, ...]) -> int | None:
        """The header of the table ``path`` names: ``[grid.hyperparams.q-learning]``."""
        table = self._table(scope, _table_name(where, path))
        return table[0] if table else None

    def _in_inline_table(
        self, scope: list[int], where: int | None, path: tuple[str, ...]
    ) -> int | None:
        """The first line with the path's parts in order, each a whole word: an inline
        table such as ``hyperparams = { q-learning = { alpha = 0.1 } }``."""
        words = r".*".join(rf"(?<![\w-]){re.escape(p)}(?![\w-])" for p in path)
        return self._first(scope, words)

    def _item(self, scope: list[int], start: int, value: Any) -> int:
        """The line of ``value`` in the list whose key is on line ``start`` (``start`` if
        the value is not found before the next key or header)."""
        if isinstance(value, str):
            pattern = "|".join(re.escape(f) for f in (json.dumps(value), f"'{value}'"))
        else:  # a whole number token: 1 is not in 10 or 0.1
            pattern = rf"(?<![\w.+-]){re.escape(json.dumps(value))}(?![\w.])"
        for i in (i for i in scope if i >= start):
            line = self.lines[i]
            if i > start and (_ASSIGNMENT.match(line) or _HEADER.match(line)):
                break
            if re.search(pattern, line.split("#", 1)[0]):
                return i
        return start

    def _first(self, lines: list[int], pattern: str) -> int | None:
        regex = re.compile(pattern)
        return next((i for i in lines if regex.search(self.lines[i])), None)


def _headers(lines: list[str]) -> list[_Header]:
    """The table headers of ``lines``; a line inside a list that spans lines is none."""
    headers = []
    depth = 0  # of the brackets and braces open at the end of the line before
    for i, line in enumerate(lines):
        m = _HEADER.match(line) if depth == 0 else None
        if m:
            name = re.sub(r"\s*\.\s*", ".", m.group(2)).replace('"', "").replace("'", "")
            headers.append(_Header(i, name, bool(m.group(1))))
        else:
            depth = max(0, depth + _bracket_balance(line))
    return headers


def _bracket_balance(line: str) -> int:
    """Opening minus closing brackets and braces on a TOML line, outside strings and
    comments."""
    balance, quote, i = 0, "", 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1  # an escaped character in a basic string
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            break
        elif ch in "[{":
            balance += 1
        elif ch in "]}":
            balance -= 1
        i += 1
    return balance


def _table_name(where: int | None, parts: tuple[str, ...]) -> str:
    """The dotted header name of the table ``parts`` in a scope: in a grid ``grid.``-prefixed."""
    return ("grid." if where is not None else "") + ".".join(parts)


def _dotted_key(parts: tuple[str, ...]) -> str:
    """A regex for ``parts`` as a dotted key, each part bare or quoted: ``q-learning.alpha``,
    ``"q-learning" . alpha``."""
    return r"\s*\.\s*".join(rf"""["']?{re.escape(p)}["']?""" for p in parts)
