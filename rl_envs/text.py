"""Plain-text grids of values and policies (the CLI's and the comparison reports' output)."""

from __future__ import annotations

import numpy as np

from rl_envs.envs.base import TabularEnv


def format_grid(grid: np.ndarray, fmt: str = "{:8.3f}", blank: str = "#") -> str:
    """A 2-D array as aligned text; NaN cells (walls) print as ``blank``."""
    width = len(fmt.format(0.0))
    lines = []
    for row in grid:
        cells = [
            blank.rjust(width) if isinstance(v, float) and np.isnan(v) else fmt.format(v)
            for v in row
        ]
        lines.append(" ".join(cells))
    return "\n".join(lines)


def policy_symbols(env: TabularEnv, optimal: np.ndarray) -> np.ndarray:
    """One string per cell: the symbols of every optimal action ('·' for terminal states)."""
    symbols = np.array(list(env.action_symbols))
    labels = ["".join(symbols[row]) for row in optimal]
    labels = ["·" if term else lab for lab, term in zip(labels, env.model.terminal, strict=True)]
    grid = np.full(env.layout.shape, "#", dtype=object)
    cells = env.layout.cells
    grid[cells[:, 0], cells[:, 1]] = labels
    return grid


#: Between the cells of a policy grid in which some cell holds several (tied) actions.
CELL_SEPARATOR = " │ "


def symbol_grid(grid: np.ndarray) -> str:
    """A grid of strings (from :func:`policy_symbols`) as right-aligned text, every cell
    as wide as the widest. When some cell holds several symbols (tied optimal actions),
    cells are separated by :data:`CELL_SEPARATOR`, so that ``→`` beside ``↑→↓←`` reads as
    two cells; with one symbol per cell they are separated by a space."""
    width = max(2, max(len(s) for s in grid.ravel()))
    sep = CELL_SEPARATOR if any(len(s) > 1 for s in grid.ravel()) else " "
    return "\n".join(sep.join(s.rjust(width) for s in row) for row in grid)
