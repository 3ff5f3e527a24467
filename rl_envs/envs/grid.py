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

from rl_envs.model import TabularModel

WALL = "#"
#: Grid actions, clockwise from up (gymnasium's CliffWalking order).
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
ACTION_NAMES = ("up", "right", "down", "left")
ARROWS = "↑→↓←"
_STEP = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)])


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
        grid = np.array(rows).view("U1").reshape(len(rows), width)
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
        rows, cols = self.shape
        r = self.cells[:, 0, None] + _STEP[None, :, 0]  # (S, 4)
        c = self.cells[:, 1, None] + _STEP[None, :, 1]
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        nxt = np.where(inside, self.state_of.ravel()[np.where(inside, r * cols + c, 0)], -1)
        bumped = nxt < 0
        stay = np.broadcast_to(np.arange(self.n_states)[:, None], nxt.shape)
        return np.where(bumped, stay, nxt), bumped

    def model(
        self,
        s: NDArray[np.int64],
        a: NDArray[np.int64],
        t: NDArray[np.int64],
        p: ArrayLike,
        r: ArrayLike,
        *,
        terminal: NDArray[np.bool_],
        initial: NDArray[np.float64],
        n_actions: int = 4,
    ) -> TabularModel:
        """The room's :class:`TabularModel` from its transitions ``(s, a, t, p, r)``.

        Transitions out of terminal states are dropped and replaced by the absorbing,
        reward-free rows the model requires. Storage is dense for small rooms and sparse
        for large ones (:meth:`TabularModel.from_transitions`), so a 1000x1000 room costs
        memory in proportion to its transitions, not to S².
        """
        shape = np.shape(s)
        s, a, t = (np.asarray(x, np.int64).ravel() for x in (s, a, t))
        p, r = (np.broadcast_to(np.asarray(x, np.float64), shape).ravel() for x in (p, r))
        keep = ~terminal[s]
        ends = np.repeat(np.flatnonzero(terminal), n_actions)
        acts = np.tile(np.arange(n_actions), int(terminal.sum()))
        return TabularModel.from_transitions(
            self.n_states,
            n_actions,
            np.concatenate([s[keep], ends]),
            np.concatenate([a[keep], acts]),
            np.concatenate([t[keep], ends]),
            np.concatenate([p[keep], np.ones(ends.size)]),
            np.concatenate([r[keep], np.zeros(ends.size)]),
            terminal=terminal,
            initial=initial,
            action_names=ACTION_NAMES if n_actions == 4 else None,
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
