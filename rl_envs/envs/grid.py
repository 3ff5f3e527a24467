"""Room layouts written as FrozenLake-style ``desc`` strings, shared by the grid envs.

A layout turns rows of characters into states (row-major over the cells that are not
walls, from the top-left) and into deterministic moves. Each env decides which characters
it accepts and what they mean; this module only knows that ``#`` is a wall.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_int
from rl_envs.model import TabularModel, readonly

WALL = "#"
#: Grid actions, clockwise from up (gymnasium's CliffWalking order).
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
ACTION_NAMES = ("up", "right", "down", "left")
ARROWS = "↑→↓←"
_STEP = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])

#: A room's ``*_model`` builder refuses, before allocating anything, a ``desc`` whose build
#: it estimates to need more than this many bytes at its peak (4 GiB: a 10^6-cell room of
#: any of the shipped envs is far below it, a 3000 x 3000 CliffRoom above). Pass
#: ``max_bytes=`` to the builder or the env (a larger number, or ``None`` for no bound) to
#: build larger rooms.
MAX_BUILD_BYTES = 4 * 2**30
#: The build's peak memory is at most this many times the finished model's bytes
#: (``benchmarks/bench_memory.py`` measures it).
BUILD_PEAK_FACTOR = 3


def model_bytes(n_states: int, n_actions: int, outcomes: int) -> int:
    """An upper bound on the bytes of a sparse :class:`TabularModel` with ``outcomes``
    successors per pair: per transition ``P`` and ``R`` (8 + 8), the shared int32 column
    index (4) and the int64 one of :meth:`~TabularModel.transitions` (8); per pair the
    two row pointers (4 + 8), the expected reward (8) and the action mask (1); per state
    ``terminal`` and ``initial`` (1 + 8). Indices are int64 past 2**31 entries."""
    pairs = n_states * n_actions
    entries = pairs * outcomes
    wide = 4 if max(pairs, entries) >= 2**31 - 1 else 0
    return entries * (28 + wide) + pairs * (21 + wide) + (12 + 2 * wide) + n_states * 9


def _rows(desc: object, name: str) -> tuple[str, ...]:
    """The rows of ``desc`` as strings: a list (or tuple) of strings, of lists of
    one-character strings (``[['S', '.'], ['.', 'G']]``, as gymnasium's FrozenLake also
    takes), or a 2-D array of one-character strings."""
    if isinstance(desc, np.ndarray) and desc.ndim == 2 and desc.dtype.kind == "U":
        desc = desc.tolist()
    if isinstance(desc, (str, bytes)) or not isinstance(desc, (Sequence, np.ndarray)):
        raise ValueError(
            f"{name} must be a non-empty list of row strings (or of lists of one-character "
            f"strings), got {desc!r}"
        )
    if len(desc) == 0:
        raise ValueError(f"{name} must be a non-empty list of row strings, got {desc!r}")
    rows = []
    for i, row in enumerate(desc):
        if isinstance(row, str):
            rows.append(str(row))
        elif isinstance(row, (list, tuple)) and all(
            isinstance(c, str) and len(c) == 1 for c in row
        ):
            rows.append("".join(row))
        else:
            raise ValueError(
                f"{name}[{i}] must be a string of cells or a list of one-character strings, "
                f"got {row!r}"
            )
    return tuple(rows)


@dataclass(frozen=True, eq=False)
class GridLayout:
    """A rectangular room. ``state_of[r, c]`` is the state in cell (r, c), or -1 for a wall.

    Attributes:
        desc: the rows, as strings.
        state_of: ``(rows, cols)`` int array.
        cells: ``(S, 2)`` (row, col) of every state.
        chars: ``(S,)`` the character of every state's cell.

    The arrays are read-only (:class:`~rl_envs.model.ReadOnlyArray`).
    """

    desc: tuple[str, ...]
    state_of: NDArray[np.int64]
    cells: NDArray[np.int64]
    chars: NDArray[np.str_]

    @classmethod
    def parse(
        cls,
        desc: Sequence[str] | Sequence[Sequence[str]],
        *,
        allowed: str,
        name: str = "desc",
        outcomes: int | None = None,
        max_bytes: int | None = MAX_BUILD_BYTES,
    ) -> GridLayout:
        """Validate ``desc`` (non-empty, rectangular, only ``allowed`` characters).

        ``desc`` is a list of row strings, a list of lists of one-character strings, or a
        2-D array of them. With ``outcomes`` (the successors per state and action of the
        model to be built), the build's peak memory is first estimated from the rows alone,
        :data:`BUILD_PEAK_FACTOR` times :func:`model_bytes`, and a ``desc`` above
        ``max_bytes`` (default :data:`MAX_BUILD_BYTES`; ``None``: no bound) is refused
        before any array is made.
        """
        rows = _rows(desc, name)
        width = len(rows[0])
        if width == 0 or any(len(row) != width for row in rows):
            lengths = sorted({len(row) for row in rows})
            raise ValueError(
                f"{name} must be rectangular with non-empty rows; row lengths {lengths}"
            )
        unknown = sorted(set().union(*map(set, rows)) - set(allowed))
        if unknown:
            raise ValueError(
                f"{name} has unknown character(s) {unknown}; allowed: {sorted(allowed)}"
            )
        if outcomes is not None:
            _check_size(rows, outcomes, max_bytes, name)
        grid = np.array(rows).view("U1").reshape(len(rows), width)
        open_ = grid != WALL
        state_of = np.full(grid.shape, -1, dtype=np.int64)
        state_of[open_] = np.arange(int(open_.sum()))
        cells = np.argwhere(open_)
        return cls(
            desc=rows,
            state_of=readonly(state_of),
            cells=readonly(cells),
            chars=readonly(grid[open_]),
        )

    def __post_init__(self) -> None:
        for name in ("state_of", "cells", "chars"):  # shared if already read-only
            object.__setattr__(self, name, readonly(getattr(self, name)))

    def __reduce__(self) -> tuple:  # pickle and deepcopy rebuild it read-only, via __init__
        return (self.__class__, (self.desc, self.state_of, self.cells, self.chars))

    @property
    def shape(self) -> tuple[int, int]:
        return self.state_of.shape  # type: ignore[return-value]

    @property
    def n_states(self) -> int:
        return len(self.cells)

    def states_with(self, chars: str) -> NDArray[np.int64]:
        """Indices of the states whose cell character is one of ``chars``."""
        return np.flatnonzero(np.isin(self.chars, list(chars)))

    def moves(self) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """``(next, bumped)``, each ``(S, 4)``: the cell each action leads to, and whether the
        move hit the border or a wall (the agent then stays where it is)."""
        rows, cols = self.shape
        S = self.n_states
        flat = self.state_of.ravel()
        here = np.arange(S)
        nxt = np.empty((S, 4), np.int64)
        bumped = np.empty((S, 4), bool)
        for k, (dr, dc) in enumerate(_STEP):  # one action at a time: (S,) temporaries
            r = self.cells[:, 0] + dr
            c = self.cells[:, 1] + dc
            inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
            to = np.where(inside, flat[np.where(inside, r * cols + c, 0)], -1)
            bumped[:, k] = to < 0
            nxt[:, k] = np.where(to < 0, here, to)
        return nxt, bumped

    def model(
        self,
        next_state: NDArray[np.int64],
        prob: ArrayLike,
        reward: ArrayLike,
        *,
        terminal: NDArray[np.bool_],
        initial: NDArray[np.float64],
    ) -> TabularModel:
        """The room's :class:`TabularModel` from its ``(S, A, K)`` successor table: ``K``
        outcomes of every state and action, ``next_state`` with ``prob`` and ``reward``
        (:meth:`TabularModel.from_successor_table`).

        The table's rows of terminal states are replaced by the absorbing, reward-free rows
        the model requires. Storage is dense for small rooms and sparse for large ones, so
        a 1000x1000 room costs memory in proportion to its transitions, not to S².
        """
        n_actions = np.shape(next_state)[1]
        return TabularModel.from_successor_table(
            next_state,
            prob,
            reward,
            terminal=terminal,
            initial=initial,
            action_names=ACTION_NAMES if n_actions == 4 else None,
            absorbing_terminals=True,
        )

    def to_grid(self, values: ArrayLike) -> NDArray[np.float64]:
        """Per-state ``values`` ``(S,)`` as the picture: row 0 on top, NaN on walls."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (self.n_states,):
            raise ValueError(f"values must have shape ({self.n_states},), got {values.shape}")
        out = np.full(self.shape, np.nan)
        out[self.cells[:, 0], self.cells[:, 1]] = values
        return out

    def render_ansi(self, agent: int) -> str:
        """The desc with the agent's cell shown as ``x`` (walls ``#``), one line per row."""
        grid = np.array([list(row) for row in self.desc])
        r, c = self.cells[agent]
        grid[r, c] = "x"
        return "\n".join("".join(row) for row in grid) + "\n"

    def render_rgb(
        self, agent: int, colors: dict[str, tuple[int, int, int]], cell: int = 32
    ) -> NDArray[np.uint8]:
        """An ``(rows·cell, cols·cell, 3)`` uint8 picture: cells coloured by character, grid
        lines, and the agent as a dark disc. Pure numpy, no pygame."""
        rows, cols = self.shape
        palette = {WALL: (60, 60, 60), **colors}
        grid = np.array([list(row) for row in self.desc])
        img = np.zeros((rows, cols, 3), dtype=np.uint8)
        for ch, rgb in palette.items():
            img[grid == ch] = rgb
        img = np.repeat(np.repeat(img, cell, axis=0), cell, axis=1)
        img[::cell, :] = img[-1, :] = 0
        img[:, ::cell] = img[:, -1] = 0
        r, c = self.cells[agent]
        yy, xx = np.ogrid[:cell, :cell]
        disc = (yy - cell / 2 + 0.5) ** 2 + (xx - cell / 2 + 0.5) ** 2 <= (cell * 0.3) ** 2
        img[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell][disc] = (30, 30, 120)
        return img


def _check_size(rows: tuple[str, ...], outcomes: int, max_bytes: int | None, name: str) -> None:
    """Refuse a room whose build would need more than ``max_bytes`` at its peak.

    Not :func:`rl_envs.checks.check_size`: its message ("more than its bound of N bytes")
    has no room for the cells, states and transitions, or the model's size beside the
    build's peak, which this one names (and tests pin: "more than max_bytes=N")."""
    if max_bytes is None:
        return
    max_bytes = check_int("max_bytes", max_bytes, low=1)
    states = sum(len(row) - row.count(WALL) for row in rows)
    model = model_bytes(states, 4, outcomes)
    peak = BUILD_PEAK_FACTOR * model
    if peak > max_bytes:
        raise ValueError(
            f"{name} of {len(rows)} x {len(rows[0])} cells ({states:,} states, up to "
            f"{states * 4 * outcomes:,} transitions) needs about {model / 2**30:.2f} GiB for its "
            f"model and up to {peak / 2**30:.2f} GiB while building it, more than "
            f"max_bytes={max_bytes:,} ({max_bytes / 2**30:.2f} GiB; the default is "
            "rl_envs.envs.grid.MAX_BUILD_BYTES): pass a larger max_bytes=, or max_bytes=None "
            "for no bound, to build it anyway"
        )
