"""Sutton & Barto's 5x5 gridworld with the A → A' and B → B' teleports."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from rl_envs.envs.base import TabularEnv, check_reward
from rl_envs.envs.grid import ARROWS, MAX_BUILD_BYTES, GridLayout
from rl_envs.model import TabularModel

#: Example 3.5: A in row 0, col 1 jumps to A' (``a``) in row 4; B in col 3 to B' (``b``) in row 2.
GRIDWORLD_DESC = (
    ".A.B.",
    ".....",
    "...b.",
    ".....",
    ".a...",
)


def gridworld_model(
    desc: Sequence[str] = GRIDWORLD_DESC,
    *,
    a_reward: float = 10.0,
    b_reward: float = 5.0,
    off_grid_reward: float = -1.0,
    max_bytes: int | None = MAX_BUILD_BYTES,
) -> TabularModel:
    """The exact model of the gridworld (a continuing task: no terminal state).

    Every action in ``A`` moves to ``a`` (A') paying ``a_reward``, every action in ``B`` to
    ``b`` (B') paying ``b_reward``; elsewhere a move off the grid (or into ``#``) leaves the
    state unchanged and pays ``off_grid_reward``, and every other move pays 0.

    ``desc`` is a list of row strings (or of lists of one-character strings). A room whose
    build would need more than ``max_bytes`` of memory (default
    :data:`~rl_envs.envs.grid.MAX_BUILD_BYTES`, 4 GiB; ``None``: no bound) is refused
    before anything is allocated (:meth:`~rl_envs.envs.grid.GridLayout.parse`).
    """
    return _gridworld(
        desc,
        a_reward=a_reward,
        b_reward=b_reward,
        off_grid_reward=off_grid_reward,
        max_bytes=max_bytes,
    )[0]


def _gridworld(
    desc: Sequence[str],
    *,
    a_reward: float,
    b_reward: float,
    off_grid_reward: float,
    max_bytes: int | None,
) -> tuple[TabularModel, GridLayout]:
    """:func:`gridworld_model` and the layout it parsed ``desc`` into (the env keeps both)."""
    a_reward = check_reward("a_reward", a_reward)
    b_reward = check_reward("b_reward", b_reward)
    off_grid_reward = check_reward("off_grid_reward", off_grid_reward)
    layout = GridLayout.parse(desc, allowed=".#AaBb", outcomes=1, max_bytes=max_bytes)
    for src, dst in (("A", "a"), ("B", "b")):
        n_src, n_dst = len(layout.states_with(src)), len(layout.states_with(dst))
        if n_src > 1 or n_dst > 1 or n_src != n_dst:
            raise ValueError(
                f"desc must hold {src!r} and its destination {dst!r} exactly once each, or "
                f"neither; got {n_src} {src!r} and {n_dst} {dst!r}"
            )
    S = layout.n_states
    nxt, bumped = layout.moves()
    rew = np.where(bumped, float(off_grid_reward), 0.0)
    for src, dst, value in (("A", "a", a_reward), ("B", "b", b_reward)):
        for s, t in zip(layout.states_with(src), layout.states_with(dst), strict=True):
            nxt[s] = t
            rew[s] = float(value)
    model = layout.model(
        nxt[:, :, None],
        1.0,
        rew[:, :, None],
        terminal=np.zeros(S, bool),
        initial=np.full(S, 1.0 / S),
    )
    return model, layout


class GridWorldEnv(TabularEnv):
    """Sutton & Barto's gridworld with two special states (Example 3.5, Figure 3.2).

    ## Description
    A 5x5 grid. From state A every action moves the agent to A' and pays +10; from B every
    action moves it to B' and pays +5. Elsewhere the four moves are deterministic; a move
    that would leave the grid leaves the agent where it is and pays -1. The task is
    continuing (it never ends), discounted with γ = 0.9. Under the equiprobable random
    policy its values are Figure 3.2's; its optimal values are Figure 3.5's, with
    v*(A) = 10 / (1 - 0.9⁵) ≈ 24.419 (A → A' and back to A in four steps).

    The layout is ``desc``: ``.`` a cell, ``A``/``B`` the special states, ``a``/``b`` their
    destinations A'/B', ``#`` a blocked cell (a move into it is a move off the grid).

    ## Action Space
    ``Discrete(4)``: 0 = up (north), 1 = right (east), 2 = down (south), 3 = left (west).

    ## Observation Space
    ``Discrete(25)``: the state ``row * 5 + col``, numbered from the top-left
    (``env.unwrapped.to_grid(v)`` turns a vector of per-state values back into the picture).

    ## Rewards
    +10 on leaving A, +5 on leaving B, -1 for a move off the grid, 0 otherwise.

    ## Starting State
    Uniform over all 25 states, so that every state's value is learned.

    ## Episode End
    Never terminates. ``gymnasium.make`` truncates after 100 steps (γ¹⁰⁰ ≈ 2.7e-5), and
    learners that bootstrap on truncation learn the infinite-horizon values.

    ## Arguments
    ``desc``, ``a_reward=10``, ``b_reward=5``, ``off_grid_reward=-1``, ``gamma=0.9``,
    ``render_mode`` (``"ansi"``, ``"rgb_array"`` or ``"human"``), ``max_bytes`` (the largest build
    allowed, see :func:`gridworld_model`).

    ## References
    Sutton & Barto, *Reinforcement Learning: An Introduction*, 2nd ed. (2018), Example 3.5
    (Figure 3.2) and Example 3.8 (Figure 3.5). Lecture decks: CS6482 "RL: the basics"
    (000), Marquette "Reinforcement Learning" (002), Sutton's slides (003).

    ## Version History
    * v0: initial version.
    """

    source = "Sutton & Barto (2018), Example 3.5 / 3.8, Figures 3.2 and 3.5"
    action_symbols = ARROWS
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {
        ".": (235, 235, 235),
        "A": (120, 200, 120),
        "a": (190, 230, 190),
        "B": (120, 160, 220),
        "b": (190, 210, 240),
    }

    def __init__(
        self,
        desc: Sequence[str] = GRIDWORLD_DESC,
        *,
        a_reward: float = 10.0,
        b_reward: float = 5.0,
        off_grid_reward: float = -1.0,
        gamma: float = 0.9,
        render_mode: str | None = None,
        max_bytes: int | None = MAX_BUILD_BYTES,
    ) -> None:
        model, layout = _gridworld(
            desc,
            a_reward=a_reward,
            b_reward=b_reward,
            off_grid_reward=off_grid_reward,
            max_bytes=max_bytes,
        )
        super().__init__(model, layout, gamma=gamma, render_mode=render_mode)
