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

WALL = "#"
#: Grid actions, clockwise from up (gymnasium's CliffWalking order).
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
ACTION_NAMES = ("up", "right", "down", "left")
ARROWS = "↑→↓←"
_STEP = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])
#: Largest dense P plus R a grid builder will allocate (bytes).
DENSE_LIMIT_BYTES = 2 * 2**30


@dataclass(frozen=True, eq=False)
class GridLayout:
    """A rectangular room. ``state_of[r, c]`` is the state in cell (r, c), or -1 for a wall.

    Attributes:
        desc: the rows, as given.
        state_of: ``(rows, cols)`` int array.
        cells: ``(S, 2)`` (row, col) of every state.
        chars: ``(S,)`` the character of every state's cell.
    """

    desc: tuple[str, ...]
    state_of: NDArray[np.int64]
    cells: NDArray[np.int64]
    chars: NDArray[np.str_]

    @classmethod
    def parse(cls, desc: Sequence[str], *, allowed: str, name: str = "desc") -> GridLayout:
        """Validate ``desc`` (non-empty, rectangular, only ``allowed`` characters)."""
        if isinstance(desc, str) or not isinstance(desc, Sequence) or len(desc) == 0:
            raise ValueError(f"{name} must be a non-empty list of row strings, got {desc!r}")
        rows = tuple(str(row) for row in desc)
        width = len(rows[0])
        if width == 0 or any(len(row) != width for row in rows):
            lengths = sorted({len(row) for row in rows})
            raise ValueError(
                f"{name} must be rectangular with non-empty rows; row lengths {lengths}"
            )
        grid = np.array([list(row) for row in rows])
        unknown = sorted(set("".join(rows)) - set(allowed))
        if unknown:
            raise ValueError(
                f"{name} has unknown character(s) {unknown}; allowed: {sorted(allowed)}"
            )
        open_ = grid != WALL
        state_of = np.full(grid.shape, -1, dtype=np.int64)
        state_of[open_] = np.arange(int(open_.sum()))
        cells = np.argwhere(open_)
        for arr in (state_of, cells):
            arr.setflags(write=False)
        return cls(desc=rows, state_of=state_of, cells=cells, chars=grid[open_])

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
        target = self.cells[:, None, :] + _STEP[None, :, :]  # (S, 4, 2)
        rows, cols = self.shape
        inside = (
            (target[..., 0] >= 0)
            & (target[..., 0] < rows)
            & (target[..., 1] >= 0)
            & (target[..., 1] < cols)
        )
        nxt = np.full(inside.shape, -1, dtype=np.int64)
        nxt[inside] = self.state_of[target[inside][:, 0], target[inside][:, 1]]
        bumped = nxt < 0
        stay = np.broadcast_to(np.arange(self.n_states)[:, None], nxt.shape)
        return np.where(bumped, stay, nxt), bumped

    def dense_arrays(self, n_actions: int = 4) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Zeroed ``(P, R)`` of shape ``(S, A, S)`` for this room.

        Models are dense for now, so their size grows as S²: a room whose P and R would
        exceed :data:`DENSE_LIMIT_BYTES` (about 5,800 free cells) is refused with a clear
        error instead of exhausting memory.
        """
        S = self.n_states
        need = 2 * S * n_actions * S * 8
        if need > DENSE_LIMIT_BYTES:
            raise ValueError(
                f"desc has {S} free cells: its dense model would need {need / 2**30:.1f} GiB "
                f"(limit {DENSE_LIMIT_BYTES / 2**30:.0f} GiB, about 5,800 cells)"
            )
        return np.zeros((S, n_actions, S)), np.zeros((S, n_actions, S))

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
