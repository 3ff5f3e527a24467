"""The 12-position room with red penalty cells from the TUM lecture (deck 001)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from rl_envs.envs.base import TabularEnv, check_reward
from rl_envs.envs.grid import ARROWS, MAX_BUILD_BYTES, GridLayout
from rl_envs.model import TabularModel

#: A reconstruction of the deck's lost figure; see :class:`CliffRoomEnv`.
CLIFF_ROOM_DESC = (
    "#...",
    "..R.",
    ".#R.",
    "S##G",
)
_ALLOWED = ".#SGR"


def cliff_room_model(
    desc: Sequence[str] = CLIFF_ROOM_DESC,
    *,
    step_reward: float = -1.0,
    red_reward: float = -2.0,
    max_bytes: int | None = MAX_BUILD_BYTES,
) -> TabularModel:
    """The exact model of a room with deterministic moves.

    A move pays for the cell it ends in: ``red_reward`` for a red cell ``R``, ``step_reward``
    for any other (``.``, ``S``, ``G``). A move into a wall or off the grid stays, and pays
    for the cell it stays in. Goal cells ``G`` are absorbing and end the episode.

    ``desc`` is a list of row strings (or of lists of one-character strings). A room whose
    build would need more than ``max_bytes`` of memory (default
    :data:`~rl_envs.envs.grid.MAX_BUILD_BYTES`, 4 GiB; ``None``: no bound) is refused
    before anything is allocated (:meth:`~rl_envs.envs.grid.GridLayout.parse`).
    """
    return _cliff_room(desc, step_reward=step_reward, red_reward=red_reward, max_bytes=max_bytes)[0]


def _cliff_room(
    desc: Sequence[str], *, step_reward: float, red_reward: float, max_bytes: int | None
) -> tuple[TabularModel, GridLayout]:
    """:func:`cliff_room_model` and the layout it parsed ``desc`` into (the env keeps both)."""
    step_reward = check_reward("step_reward", step_reward)
    red_reward = check_reward("red_reward", red_reward)
    layout = GridLayout.parse(desc, allowed=_ALLOWED, outcomes=1, max_bytes=max_bytes)
    n_start, n_goal = len(layout.states_with("S")), len(layout.states_with("G"))
    if n_start != 1 or n_goal < 1:
        raise ValueError(
            f"desc must have exactly one start 'S' and at least one goal 'G'; "
            f"got {n_start} 'S' and {n_goal} 'G'"
        )
    nxt, _ = layout.moves()
    cost = np.where(layout.chars == "R", red_reward, step_reward)
    initial = (layout.chars == "S").astype(float)
    model = layout.model(
        nxt[:, :, None], 1.0, cost[nxt][:, :, None], terminal=layout.chars == "G", initial=initial
    )
    return model, layout


class CliffRoomEnv(TabularEnv):
    """A room of 12 positions with red cells that cost double (TUM lecture 11, section 2).

    ## Description
    Deterministic moves up, right, down, left in a room with walls. Moving into a normal
    (grey) cell or the goal (green) costs 1, moving into a red cell costs 2; hitting a wall
    means no movement and pays for the cell the agent stays in. The agent always starts in
    x0 (``S``); x11 (``G``) is absorbing. The deck evaluates the uniform random policy π1
    by the linear Bellman system and iteratively (γ = 1), improves it greedily to π2, and
    tabulates Q^π2.

    The deck's figure is lost. The default room is the layout found by searching all rooms
    of up to 20 cells with 12 positions for one that reproduces every number the deck
    prints, and it does so exactly (``tests/test_cliff_room_deck001.py``):
    V^π1(x0) = -126.5, V^π1(x1) = -122.5, V^π1(x10) = -52, and the Q^π2 rows
    x0 = (-9, -10, -10, -10), x1 = (-8, -9, -10, -9), x10 = (-3, -4, -1, -2) in the deck's
    order (up, left, down, right), where π2 is greedy with respect to V^π1. It also fits the
    deck's Bellman equations: x0 is walled on three sides, x1 on two, and x10 neighbours
    red x9, x7, the goal and a wall::

        # . . .        deck labels: x0 = S (state 10), x1 = state 7, x10 = state 9,
        . . R .                     x11 = G (state 11), x9 = state 8 (red), x7 = state 6
        . # R .
        S # # G

    The deck's equation for x10 writes the move into x11 as paying 0, but its own values
    (and its rule "-1 when moving to a grey or green state") need -1: we follow the
    values. Any rectangular ``desc`` works, from two cells to very large rooms.

    ## Action Space
    ``Discrete(4)``: 0 = up, 1 = right, 2 = down, 3 = left (the deck lists ↑ ← ↓ →).

    ## Observation Space
    ``Discrete(12)`` for the default room: the free cells numbered row-major from the
    top-left; in general ``Discrete(number of non-wall cells)``.

    ## Rewards
    ``step_reward`` (-1) for a move that ends in a normal, start or goal cell;
    ``red_reward`` (-2) for one that ends in a red cell.

    ## Starting State
    Always the start cell ``S`` (the deck's x0).

    ## Episode End
    Terminates on entering a goal ``G``. ``gymnasium.make`` truncates after 200 steps.

    ## Arguments
    ``desc``, ``step_reward=-1``, ``red_reward=-2``, ``gamma=1.0``, ``render_mode``,
    ``max_bytes`` (the largest build allowed, see :func:`cliff_room_model`).

    ## References
    Technical University of Munich, "Artificial Intelligence in Automotive Technology",
    lecture 11 "Reinforcement Learning" (deck 001), sections 2.1 ("Example: Grid World") and
    2.2 (value function, policy improvement, action-value function). Sutton & Barto (2018),
    sections 4.1–4.3, for policy evaluation and improvement.

    ## Version History
    * v0: initial version.
    """

    source = "TUM lecture 11 (deck 001), sections 2.1-2.2, 12-position grid world"
    action_symbols = ARROWS
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {
        ".": (200, 200, 200),
        "S": (220, 220, 160),
        "G": (120, 200, 120),
        "R": (220, 110, 110),
    }

    def __init__(
        self,
        desc: Sequence[str] = CLIFF_ROOM_DESC,
        *,
        step_reward: float = -1.0,
        red_reward: float = -2.0,
        gamma: float = 1.0,
        render_mode: str | None = None,
        max_bytes: int | None = MAX_BUILD_BYTES,
    ) -> None:
        model, layout = _cliff_room(
            desc, step_reward=step_reward, red_reward=red_reward, max_bytes=max_bytes
        )
        super().__init__(model, layout, gamma=gamma, render_mode=render_mode)
